"""Shared fixtures: robots are built once per session (graph construction is the slow part)."""

from __future__ import annotations

import functools
import os

# One BLAS / OpenMP thread per test worker, set before numpy, CasADi or torch load (the xdist
# workers inherit it): xdist already keeps every core busy (more threads only oversubscribe:
# 75 -> 67 s per worker measured), and the golden study values must not depend on the machine's
# core count (IPOPT's MUMPS on CasADi's OpenMP OpenBLAS changes its last bits with the threads).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import shutil  # noqa: E402
import tempfile  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import symctl  # noqa: E402

THESIS = ["planar2dof", "scara3dof", "mico4dof", "puma560"]
# >= 6 example-robot-data arms: panda has prismatic joints, kinova continuous ones.
ERD = ["ur5", "ur10", "panda", "kinova", "xarm7", "z1", "so101", "asr_twodof"]
ALL_ROBOTS = THESIS + ERD
N_STATES = 50
TOL = 1e-9


def pytest_configure(config):
    """The session compiles into its own, empty cache (shared by its xdist workers, which inherit
    the environment): no test depends on a warm cache left by an earlier run, and the run time
    measured is the cold-cache one (docs/testing.md)."""
    if "PYTEST_XDIST_WORKER" in os.environ:
        return
    shared = os.environ.get("SYMCTL_TEST_CACHE")
    if shared:  # tools/mutation.py: thousands of short sessions share one cache (kept, not deleted)
        os.makedirs(shared, mode=0o700, exist_ok=True)
        os.environ["SYMCTL_CACHE"] = shared
        return
    config._symctl_cache = tempfile.mkdtemp(prefix="symctl-test-cache-")
    os.environ["SYMCTL_CACHE"] = config._symctl_cache


#: xdist groups in the order they are handed out, longest first (seconds of a cold run, 2 cores):
#: with the groups at the end of the collection (test_studies.py sorts late), one worker would run
#: the last long group while the other idles; started first, the short tests fill the other worker.
GROUP_ORDER = ["study-puma", "study-chapter2", "study-mico", "torch", "study-planar"]


def pytest_collection_modifyitems(session, config, items):
    def rank(item):
        mark = item.get_closest_marker("xdist_group")
        name = (mark.args[0] if mark.args else mark.kwargs.get("name")) if mark else None
        return GROUP_ORDER.index(name) if name in GROUP_ORDER else len(GROUP_ORDER)

    items.sort(key=rank)  # stable: the order inside a group and among the other tests is kept


def pytest_unconfigure(config):
    d = getattr(config, "_symctl_cache", None)
    if d:
        shutil.rmtree(d, ignore_errors=True)


@functools.lru_cache(maxsize=None)
def robot(name: str, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # panda's mimic joint warning
        return symctl.load_robot(name, **kw)


def random_predictor(seed=0, n=2, hidden=6):
    """A NARX predictor (n_u = n_y = 1) with seeded random weights: the MPC tests' network."""
    from symctl.nn import MLP, NARXPredictor

    rng = np.random.default_rng(seed)
    I = 4 * n
    nets = [MLP(rng.normal(size=(hidden, I)), rng.normal(size=hidden), rng.normal(size=(1, hidden)), rng.normal(size=1),
                rng.normal(size=I), rng.uniform(0.5, 2, I), rng.normal(size=1), rng.uniform(0.5, 2, 1), outputs=(j,))
            for j in range(n)]
    return NARXPredictor(nets, n, 1, 1, 0.01)


def states(r, n=N_STATES, seed=0):
    """Seeded (q, dq, ddq, tau) arrays of shape (n, nq)."""
    from symctl.robots.verify import random_states

    return random_states(r, n, np.random.default_rng(seed))


def worst(name, fn, n=N_STATES):
    """max over n seeded states of fn(robot, pin model, pin data, q, pin q, dq, ddq, tau)."""
    r = robot(name)
    m = r.pin_model
    d = m.createData()
    Q, DQ, DDQ, TAU = states(r, n)
    return max(fn(r, m, d, q, r.pin_q(q), dq, ddq, tau) for q, dq, ddq, tau in zip(Q, DQ, DDQ, TAU))


def rel_err(ours, ref) -> float:
    """max |ours - ref| / max(1, max |ref|): absolute when small, relative when large."""
    ours = np.asarray(ours, dtype=float).reshape(np.shape(ref))
    return float(np.max(np.abs(ours - ref)) / max(1.0, float(np.max(np.abs(ref)))))


@pytest.fixture(params=ALL_ROBOTS)
def any_robot(request):
    return robot(request.param)


@functools.lru_cache(maxsize=None)
def load_tool(name: str):
    """The module ``tools/<name>.py`` (tools/ is not a package: the docs and publishing helpers)."""
    import importlib.util
    import sys
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(name, Path(__file__).resolve().parents[1] / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # (dataclasses resolve their module through sys.modules)
    spec.loader.exec_module(module)
    return module
