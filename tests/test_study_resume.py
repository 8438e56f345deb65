"""A study killed with SIGKILL midway leaves no worker behind and resumes to the same tables (issue 9)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

STUDY = Path(__file__).resolve().parents[1] / "studies" / "mico_adrc_pp.py"


def _run(out, **kw):
    return subprocess.Popen([sys.executable, str(STUDY), "--preset", "smoke", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **kw)


def _lines(path):
    return path.read_text().splitlines() if path.is_file() else []


def _group_alive(pgid):
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


@pytest.mark.study
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals and process groups")
def test_sigkill_midway_then_resume_equals_an_uninterrupted_run(tmp_path):
    clean, killed = tmp_path / "clean", tmp_path / "killed"
    ref = _run(clean)
    victim = _run(killed, start_new_session=True)  # its own process group: the pool workers are in it
    t0 = time.time()
    while len(_lines(killed / "results.jsonl")) < 6 and victim.poll() is None and time.time() - t0 < 300:
        time.sleep(0.02)
    assert victim.poll() is None, "the study finished before it could be killed"
    victim.send_signal(signal.SIGKILL)  # the study process only, as `kill -9 <pid>` does
    victim.wait()
    t0 = time.time()
    while _group_alive(victim.pid) and time.time() - t0 < 10:
        time.sleep(0.05)
    orphans = _group_alive(victim.pid)
    files_after_kill = sorted(p.name for p in killed.iterdir())
    time.sleep(1.0)
    files_later = sorted(p.name for p in killed.iterdir())
    n_before = len(_lines(killed / "results.jsonl"))
    assert _run(killed).wait(timeout=600) == 0 and ref.wait(timeout=600) == 0
    lines = _lines(killed / "results.jsonl")
    keys = [json.loads(x)["key"] for x in lines]  # every line is valid JSON
    tables = sorted(p.name for p in clean.glob("*.csv"))
    same = [(killed / t).read_text() == (clean / t).read_text() for t in tables]
    assert (orphans, files_after_kill == files_later, 0 < n_before < len(lines), len(keys) == len(set(keys)),
            len(keys) == len(_lines(clean / "results.jsonl")), len(tables) >= 3, all(same)) == \
        (False, True, True, True, True, True, True)
