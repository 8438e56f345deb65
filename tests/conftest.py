"""Shared fixtures: robots are built once per session (graph construction is the slow part)."""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest

import symctl

THESIS = ["planar2dof", "scara3dof", "mico4dof", "puma560"]
# >= 6 example-robot-data arms: panda has prismatic joints, kinova continuous ones.
ERD = ["ur5", "ur10", "panda", "kinova", "xarm7", "z1", "so101"]
ALL_ROBOTS = THESIS + ERD
N_STATES = 50
TOL = 1e-9


@functools.lru_cache(maxsize=None)
def robot(name: str, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # panda's mimic joint warning
        return symctl.load_robot(name, **kw)


def states(r, n=N_STATES, seed=0):
    """Seeded (q, dq, ddq, tau) arrays of shape (n, nq)."""
    from symctl.robots.verify import random_states

    return random_states(r, n, np.random.default_rng(seed))


def rel_err(ours, ref) -> float:
    """max |ours - ref| / max(1, max |ref|): absolute when small, relative when large."""
    ours = np.asarray(ours, dtype=float).reshape(np.shape(ref))
    return float(np.max(np.abs(ours - ref)) / max(1.0, float(np.max(np.abs(ref)))))


@pytest.fixture(params=ALL_ROBOTS)
def any_robot(request):
    return robot(request.param)
