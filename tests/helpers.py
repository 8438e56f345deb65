"""Builders the tests share (issue 30: tests import no other test module; conftest holds only the
pytest hooks and fixtures): robots, random predictors and MPC problems, the tools' modules, the
study scripts' runs and their golden values, the toy chunked job the cluster tests ship."""

from __future__ import annotations

import functools
import json
import math
import re
import runpy
import sys
import warnings
from pathlib import Path

import numpy as np

import symctl
from symctl.control import Controller
from symctl.mpc.problem import MPCProblem, MPCSettings
from symctl.nn import MLP, NARXPredictor
from symctl.nn.narx import regressor_size
from symctl.study.chunks import chunked, merge_chunk_records, per_run_stats

# ---- from conftest.py
THESIS = ["planar2dof", "scara3dof", "mico4dof", "puma560"]

# >= 6 example-robot-data arms: panda has prismatic joints, kinova continuous ones.
ERD = ["ur5", "ur10", "panda", "kinova", "xarm7", "z1", "so101", "asr_twodof"]

ALL_ROBOTS = THESIS + ERD

N_STATES = 50

TOL = 1e-9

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


# ---- from test_native_cost.py
def subset_predictor(seed=0, n=2, hidden=6, n_u=1, n_y=1, subsets=None):
    """Random networks, one per output (``subsets``: the regressor entries each reads)."""
    rng = np.random.default_rng(seed)
    I = regressor_size(n, n_u, n_y)
    nets = []
    for j in range(n):
        idx = None if subsets is None else subsets[j]
        k = I if idx is None else len(idx)
        h = hidden if np.isscalar(hidden) else hidden[j]
        nets.append(MLP(rng.normal(size=(h, k)), rng.normal(size=h), rng.normal(size=(1, h)), rng.normal(size=1),
                        rng.normal(size=k), rng.uniform(0.5, 2, k), rng.normal(size=1), rng.uniform(0.5, 2, 1),
                        outputs=(j,), inputs=idx))
    return NARXPredictor(nets, n, n_u, n_y, 0.01)

def mpc_params(prob, B, seed, bounds=True):
    rng = np.random.default_rng(seed)
    n, s = prob.n, prob.settings
    lo = rng.normal(scale=0.3, size=(B, s.N2, n)) - 0.2 if bounds else None
    hi = lo + 0.4 if bounds else None
    eta = rng.uniform(1.5, 4.0, (B, s.N2, n)) if s.prescribed else None
    return prob.pack(rng.normal(size=(B, n, prob.nu + 1)), rng.normal(size=(B, n, prob.ny + 1)),
                     rng.normal(size=(B, prob.Nh, n)), lo, hi, eta)


# ---- from test_control_contracts.py
def small_problem(Nu=1, du_max=np.inf):
    lim = robot("planar2dof").effort_limits
    return MPCProblem(random_predictor(), MPCSettings(Nu=Nu, du_max=du_max), u_min=-lim, u_max=lim)

def small_params(prob, B=3, seed=2):
    rng = np.random.default_rng(seed)
    lo = np.full((prob.settings.N2, 2), -0.1)
    return prob.pack(rng.normal(size=(B, 2, 2)), rng.normal(size=(B, 2, 2)), rng.normal(size=(prob.settings.N2, 2)),
                     lo, -lo)


# ---- from test_chunked_runs.py
def merge_toy_chunks(chunks):
    return merge_chunk_records(chunks, lambda per: {"mean": float(per["x"].mean()), "sq": per["x2"].sum(0).tolist()},
                               timing=("seconds",))


CALLS = []  # (seed, first_run, runs) of every toy_row run in this process

@chunked(merge_toy_chunks)
def toy_row(seed, runs, first_run=0, label="a", out=None):
    """Per-run values from the runs' own streams (a stand-in for a closed-loop row; ``out``: the
    directory a shipped job receives, unused)."""
    from symctl.streams import RunStreams

    CALLS.append((seed, first_run, runs))
    x = RunStreams(seed, range(first_run, first_run + runs)).standard_normal((runs, 50))
    per = per_run_stats(lambda v: {"x": v.mean(), "x2": np.array([np.sum(v**2), np.max(v)])}, x)
    return {"label": label, "runs": runs, "first_run": first_run, "seconds": 0.1 * runs,
            "per_run": {k: v.tolist() for k, v in per.items()}}


# ---- from test_solver_budget.py
STUDIES = Path(__file__).resolve().parent.parent / "studies"

def solver_budget_module():
    if str(STUDIES) not in sys.path:
        sys.path.insert(0, str(STUDIES))
    import solver_budget

    return solver_budget


# ---- from test_floating_base.py
def random_tree_urdf(seed=3, links=9) -> str:
    """A branching tree (each link's parent drawn among the earlier ones) of revolute (axis-aligned
    and not), continuous and prismatic joints, random placements and physical inertias."""
    rng = np.random.default_rng(seed)
    parts = ['<?xml version="1.0"?><robot name="random_tree">',
             '<link name="l0"><inertial><origin xyz="0.01 -0.02 0.03" rpy="0.1 0 0.2"/><mass value="3.0"/>'
             '<inertia ixx="0.05" ixy="0.001" ixz="0" iyy="0.06" iyz="0.002" izz="0.07"/></inertial></link>']
    for k in range(1, links + 1):
        m = rng.uniform(0.3, 2.0)
        a, b, c = rng.uniform(0.05, 0.3, 3)  # a box: principal moments that satisfy the triangle inequality
        I = m / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        xyz, rpy = rng.uniform(-0.2, 0.2, 3), rng.uniform(-1, 1, 3)
        parts.append(f'<link name="l{k}"><inertial><origin xyz="{" ".join(map(str, rng.uniform(-0.1, 0.1, 3)))}" '
                     f'rpy="{" ".join(map(str, rng.uniform(-1, 1, 3)))}"/><mass value="{m}"/><inertia ixx="{I[0]}" '
                     f'ixy="0" ixz="0" iyy="{I[1]}" iyz="0" izz="{I[2]}"/></inertial></link>')
        kind = ["revolute", "revolute", "continuous", "prismatic"][k % 4]
        axis = np.eye(3)[k % 3] if k % 2 else rng.normal(size=3)
        axis = axis / np.linalg.norm(axis)
        lim = '<limit effort="50" velocity="5"/>' if kind == "continuous" else \
            '<limit lower="-1.5" upper="1.5" effort="50" velocity="5"/>'
        parts.append(f'<joint name="j{k}" type="{kind}"><parent link="l{int(rng.integers(0, k))}"/><child link="l{k}"/>'
                     f'<origin xyz="{" ".join(map(str, xyz))}" rpy="{" ".join(map(str, rpy))}"/>'
                     f'<axis xyz="{" ".join(map(str, axis))}"/>{lim}</joint>')
    parts.append("</robot>")
    return "".join(parts)

def floating_states(r, n=50, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        quat = rng.normal(size=4)
        q = np.concatenate([rng.normal(size=3), quat / np.linalg.norm(quat), rng.uniform(-1.4, 1.4, r.n)])
        v, a, tau = rng.normal(scale=2.0, size=(3, r.nv))
        yield q, v, a, tau


# ---- from test_study_spec.py
ALL_CONTROLLERS = {
    "pid": {"kind": "pid", "gains": {"kp": 3, "kd": [0.1, 0.2]}},
    "pidt": {"kind": "pid", "tune": {"bounds": {"kp": [0, 100], "kd": [[0, 1], [0, 2]]}, "optimizer": "aoa",
                                     "population": 4, "iterations": 2, "cost": "mae", "scenario": "all"}},
    "ctc": {"kind": "ctc", "gains": {"kp": 100, "kv": 20}},
    "fctc": {"kind": "fctc", "gains": {"kp": 100, "kv": 20, "gu": 0.5}},
    "aoa": {"kind": "nnmpc", "solver": "aoa", "budget": {"population": 6, "iterations": 3}, "seed": 4,
            "mpc": {"N2": 5, "Nu": 2, "R": [1e-3, 2e-3], "eps": 0.5, "overshoot": 2.0}},
    "ipopt-ts": {"kind": "nnmpc", "solver": "ipopt", "mpc": {"Ns": 2, "nu": 3.0}},
    "pp": {"kind": "nnmpc", "solver": "sqp", "ppf": {"eta0": 1.0, "eta_inf": [0.01, 0.02], "gamma": 2.0}},
    "adrc": {"kind": "adrc", "inner": "ctc", "observer": {"w0": [30, 40], "b0": "model", "inner_output": "torque"}},
}


# ---- from test_study_run.py
PLANAR = {
    "name": "planar", "runs": 5, "robot": "planar2dof",
    "references": {"s": {"kind": "sinusoid", "amplitude": [0.3, 0.2], "frequency": 0.5, "duration": 0.5}},
    "scenarios": {"nominal": [], "noise": [{"type": "noise", "variance": 1e-5}, {"type": "uncertainty"}]},
    "controllers": {"pid": {"kind": "pid", "gains": {"kp": [40, 50], "ki": [12, 20], "kd": [0.03, 0.01]}},
                    "ctc": {"kind": "ctc", "gains": {"kp": 400, "kv": 40}}},
}


# ---- from test_studies.py
ROOT = Path(__file__).resolve().parents[1]

TIMING = re.compile(r"(^|_)(ms|us|time|seconds|wall)(_|$)|compute_time|ms_per|_us$")

RUNS = {
    "planar": ("planar_pid_ctc.py", ["--quick"]),
    "puma": ("puma_fctc.py", ["--quick", "--bounds", "thesis", "wide", "--budget", "4", "2"]),
    "chapter2": ("chapter2_nnmpc.py", ["--preset", "smoke"]),
    "mico": ("mico_adrc_pp.py", ["--preset", "smoke"]),
    "scara": ("scara_nnmpc.py", ["--preset", "smoke"]),
}

def run_study(script, argv):
    """Run a study script as ``python studies/SCRIPT ARGV`` does, in this process (the interpreter
    puts the script's directory first on ``sys.path``: runpy does not)."""
    old, old_path = sys.argv, list(sys.path)
    sys.argv = [script, *argv]
    sys.path.insert(0, str(STUDIES))
    try:
        runpy.run_path(str(STUDIES / script), run_name="__main__")
    finally:
        sys.argv, sys.path[:] = old, old_path

def snapshot(out: Path) -> dict:
    """{file name: text} of a study's tables, report and results (what the tests read)."""
    return {p.name: p.read_text() for p in sorted(out.iterdir()) if p.suffix in (".md", ".csv", ".jsonl")}

_STUDY_OUTPUTS = {}

#: the in-process runs execute their jobs in the test worker (``--workers 0``): pytest-xdist already
#: keeps both cores busy, and a pool would add process start-ups (the SIGKILL test below runs a pool)
IN_PROCESS = {"planar": [], "puma": ["--workers", "0"], "chapter2": ["--workers", "0"], "mico": ["--workers", "0"],
              "scara": ["--workers", "0"]}

def study_output(name, tmp_path_factory) -> dict:
    if name not in _STUDY_OUTPUTS:
        out = tmp_path_factory.mktemp(name)
        script, argv = RUNS[name]
        run_study(script, ["--out", str(out), *argv, *IN_PROCESS[name]])
        _STUDY_OUTPUTS[name] = {"out": out, "files": snapshot(out)}
    return _STUDY_OUTPUTS[name]

def records(files) -> dict:
    return {r["key"]: r for r in map(json.loads, files["results.jsonl"].splitlines())}

def numbers(rec, prefix="") -> dict:
    """{field path: number or 'nan' / 'inf' / '-inf'} of a record's numeric content, timing excluded."""
    out = {}
    items = rec.items() if isinstance(rec, dict) else enumerate(rec)
    for k, v in items:
        path = f"{prefix}{k}"
        if isinstance(k, str) and TIMING.search(k):
            continue
        if isinstance(v, bool) or v is None or isinstance(v, str):
            continue
        if isinstance(v, (int, float)):
            out[path] = v if math.isfinite(v) else str(v)
        elif isinstance(v, (list, dict)):
            out.update(numbers(v, path + "."))
    return out

def golden_values(files) -> dict:
    return {key: numbers({k: v for k, v in rec.items() if k not in ("key", "reused")})
            for key, rec in sorted(records(files).items())}


# ---- from test_sim_traj_survivors.py
class OneRow(Controller):
    """Returns the same (n,) command for every run."""

    name = "one row"

    def step(self, k, y, dy, reference):
        return np.array([0.5, -0.25])
