"""Pool workers never outlive the study (issue 9's guarantee, here without the study runs so
mutation testing sees it): each of the two mechanisms alone -- the kernel's parent-death signal
(Linux prctl) and the watchdog thread -- ends the worker within seconds of a SIGKILL of its
parent."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

CHILD = textwrap.dedent("""
    import os, sys, time, types
    import symctl.study.runner as R
    mode = sys.argv[1]
    if mode == "prctl-only":      # the runner's watchdog thread is not started (only its own name is patched)
        class NoThread:
            def __init__(self, *a, **k): pass
            def start(self): pass
        R.threading = types.SimpleNamespace(Thread=NoThread)
    elif mode == "watchdog-only":  # no parent-death signal
        R.sys = types.SimpleNamespace(platform="other")
    pool = R.worker_pool(1)
    pid = pool.submit(os.getpid).result()
    print(pid, flush=True)
    pool.submit(time.sleep, 60)
    time.sleep(60)
""")


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (dead, not yet reaped) counts as gone
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl and /proc are Linux")
@pytest.mark.parametrize("mode", ["prctl-only", "watchdog-only"])
def test_a_worker_dies_with_its_killed_parent(mode):
    parent = subprocess.Popen([sys.executable, "-c", CHILD, mode], stdout=subprocess.PIPE, text=True,
                              start_new_session=True)
    try:
        line = parent.stdout.readline()
        worker = int(line)
        alive_before = _alive(worker)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        t0 = time.time()
        while _alive(worker) and time.time() - t0 < 10:
            time.sleep(0.05)
        gone_after = not _alive(worker)
    finally:
        try:
            os.killpg(parent.pid, signal.SIGKILL)  # whatever is left of the group
        except ProcessLookupError:
            pass
    assert alive_before == True
    assert gone_after == True
