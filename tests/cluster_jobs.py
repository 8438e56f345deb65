"""Job functions of tests/test_cluster.py (importable by Dask workers: the tests directory is on
their sys.path, as spawned workers inherit it)."""

import os
import signal
from pathlib import Path


def read_and_write(out, name, value):
    """Reads ``input.txt`` from its directory, writes ``name`` there; returns where it ran."""
    d = Path(out)
    text = (d / "input.txt").read_text()
    (d / name).write_text(f"{text}:{value}")
    (d / "sub").mkdir(exist_ok=True)
    (d / "sub" / f"{name}.log").write_text("log")
    return {"value": value, "ran_in": str(d), "cache": os.environ.get("SYMCTL_CACHE", ""), "cwd": os.getcwd()}


def die_once(out, marker, value):
    """Kills its own worker process the first time (a marker file records that it did)."""
    m = Path(marker)
    if not m.exists():
        m.write_text("killed")
        os.kill(os.getpid(), signal.SIGKILL)
    return {"value": value}


def read_nested(out):
    """Reads a shipped input two directories deep."""
    return {"text": (Path(out) / "a" / "b" / "input.txt").read_text()}


def remove_own_directory(out):
    """Cleans up after itself: its directory is gone when run_shipped collects the outputs."""
    import shutil

    shutil.rmtree(out)
    return {"value": 1}
