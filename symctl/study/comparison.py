"""Running a :class:`~symctl.study.spec.Study`: its jobs, their records, its files.

The jobs come from the spec: a tuning job per tuned controller, then a row job per controller x
reference x scenario that some table shows, each split into chunks of ``chunk_runs`` runs by
:func:`~symctl.study.runner.run_jobs` (process pool, Dask LocalCluster or a remote scheduler;
resumable; records reused only under the same configuration).  A job receives only the part of
the spec it depends on (the robot, its reference, its scenario, its controller and, for NNMPC,
the predictor's cache key), so editing one controller recomputes that controller's rows alone.
Run r of every row draws from run r's own streams (:class:`symctl.streams.RunStreams`): every
controller sees the same noise, disturbance and uncertainty draws (common random numbers), which
makes the paired tests of :mod:`symctl.study.stats` apply.  A row without randomness (a
deterministic controller under a scenario without random draws) is simulated once; its run is
the value of every run.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symctl.errors import InputError

from .chunks import chunked, merge_chunk_records, per_run_stats
from .spec import TASK_METRICS, Study, metric_joint, optional_metric

__all__ = ["Job", "plan", "row_job", "tune_job", "row_config", "run_metrics", "PREDICTOR_FILE", "sim_file",
           "optional_metrics", "row_optional_metrics"]

PREDICTOR_FILE = "predictor.npz"


@dataclass(frozen=True)
class Job:
    """One row of the study: a controller on a reference under a scenario, ``runs`` runs."""

    key: str
    controller: str
    reference: str
    scenario: str
    runs: int  #: simulated runs (1 for a row without randomness)


def row_key(controller: str, reference: str, scenario: str) -> str:
    """The one place a row's record key is built."""
    return f"row/{controller}/{reference}/{scenario}"


def tune_key(controller: str) -> str:
    return f"tune/{controller}"


def sim_file(key: str) -> str:
    """Where run 0 of a row is saved (relative to the results directory)."""
    return "sims/" + key.replace("/", "__") + ".npz"


def plan(study: Study) -> list[Job]:
    """Every row job of the study's tables, each once, in table order."""
    jobs = {}
    for t in study.resolved_tables():
        for c in t.controllers:
            k = row_key(c, t.reference, t.scenario)
            if k not in jobs:
                jobs[k] = Job(k, c, t.reference, t.scenario,
                              study.runs if study.is_random(c, t.scenario) else 1)
    return list(jobs.values())


def _controller_specs(study, controller) -> dict:
    d = study.to_dict()["controllers"]
    out = {controller: d[controller]}
    inner = study.controllers[controller].inner
    if inner is not None:
        out[inner] = d[inner]
    return out


def row_config(study: Study, controller: str, reference: str, scenario: str) -> dict:
    """The part of the spec a row depends on (its job's arguments, hence its fingerprint)."""
    d = study.to_dict()
    refs, scens = [reference], [scenario]
    for c in (controller, study.controllers[controller].inner):
        t = study.controllers[c].tune if c is not None else None
        if t is not None:  # (the spec must stay valid: a tune table names its reference and scenario)
            refs.append(t.reference or next(iter(study.references)))
            scens.append(t.scenario)
    cfg = {"name": d["name"], "robot": d["robot"], "Ts": d["Ts"], "seed": d["seed"], "runs": d["runs"],
           **{k: d[k] for k in ("metric_joints", "metric_scale") if k in d},
           "references": {r: d["references"][r] for r in dict.fromkeys(refs)},
           "scenarios": {s: d["scenarios"][s] for s in dict.fromkeys(scens)},
           "controllers": _controller_specs(study, controller)}
    if study.uses_predictor(controller):
        cfg["predictor"] = d["predictor"]
    shown = row_optional_metrics(study, controller, reference, scenario)
    if shown:  # (only then: the rows of tables without them keep their fingerprints)
        cfg["metrics"] = list(shown)
    return cfg


def optional_metrics(study: Study) -> tuple:
    """The metrics computed only on demand (per-joint ``mae_q2``, summed ``mse_sum``, ...) that any
    table of the study shows, in a fixed order."""
    return tuple(sorted({m for t in study.resolved_tables() for m in t.metrics if optional_metric(m)}))


def row_optional_metrics(study: Study, controller: str, reference: str, scenario: str) -> tuple:
    """The on-demand metrics the tables showing this row ask for (a row's record computes them, so
    they are part of its fingerprint; another table's do not touch it)."""
    return tuple(sorted({m for t in study.resolved_tables() if (t.reference, t.scenario) == (reference, scenario)
                         and controller in t.controllers for m in t.metrics if optional_metric(m)}))


def tune_config(study: Study, controller: str) -> dict:
    """The part of the spec a tuning job depends on."""
    t = study.controllers[controller].tune
    ref = t.reference or next(iter(study.references))
    return row_config(study, controller, ref, t.scenario)


# -- per-run metrics -----------------------------------------------------------------------------


def _errors(st, suffix=""):
    return {f"mae{suffix}": st["mae"], f"mse{suffix}": st["mse"], f"rmse{suffix}": st["rmse_overall"],
            f"rmse_sum{suffix}": st["rmse_thesis"], f"mae_sum{suffix}": st["mae_joint"].sum(-1),
            f"max_abs{suffix}": st["max_abs"]}


def _optional(st, st_y, name, ids):
    """One on-demand metric (:func:`symctl.study.spec.optional_metric`) from error statistics."""
    s = st_y if name.endswith("_measured") else st
    base = name.removesuffix("_measured")
    if base == "mse_sum":
        return s["mse_joint"].sum(-1)
    if base == "rmse_sum_joints":
        return s["rmse_joint"].sum(-1)
    return s[f"{base.split('_q')[0]}_joint"][ids.index(metric_joint(base))]


def run_metrics(q_ref, q, y, u, u_cmd, limits, Ts, x_ref=None, x=None, scale=None, joint_metrics=(),
                joint_ids=None) -> dict:
    """Every metric of ``METRICS`` of :mod:`symctl.study.spec` of one run (arrays without a run axis);
    ``scale``: factors on each joint's error (units) before the joint-space metrics;
    ``joint_metrics``: the on-demand metrics (per-joint ``mae_q2``, summed ``mse_sum``) to add,
    ``joint_ids`` the 0-based joint of each column of ``q`` (absent: 0, 1, ...)."""
    from symctl.metrics import error_stats

    f = 1.0 if scale is None else scale
    st, st_y = error_stats((q_ref - q) * f), error_stats((q_ref - y) * f)
    out = {**_errors(st), **_errors(st_y, "_measured"),
           "energy": np.sum(u**2) * Ts, "saturation": np.count_nonzero(np.abs(u_cmd) >= limits * (1 - 1e-12)) / u_cmd.size}
    ids = list(range(q.shape[-1])) if joint_ids is None else list(joint_ids)
    for m in joint_metrics:
        out[m] = _optional(st, st_y, m, ids)
    if x is not None:
        ts = error_stats(x_ref - x)
        out.update(task_mae=ts["mae"], task_rmse=ts["rmse_overall"], task_rmse_sum=ts["rmse_thesis"],
                   task_max_abs=ts["max_abs"])
    return out


def _per_run(robot, res, limits, Ts, task: bool, joints=None, scale=None, joint_metrics=()) -> dict:
    from symctl.metrics import task_space_positions

    B = res.q.shape[0]
    J = slice(None) if joints is None else list(joints)
    arrays = [np.broadcast_to(res.q_ref[..., J], res.q[..., J].shape), res.q[..., J], res.y[..., J], res.u, res.u_cmd,
              np.broadcast_to(limits, (B, robot.nq))]
    kw = {"scale": None if scale is None else np.asarray(scale, float), "joint_metrics": joint_metrics,
          "joint_ids": None if joints is None else list(joints)}
    if not task:
        per = per_run_stats(lambda *a: run_metrics(*a, Ts, **kw), *arrays)
    else:
        xr = res.x_ref if res.x_ref is not None else task_space_positions(robot, res.q_ref)
        x = task_space_positions(robot, res.q)
        per = per_run_stats(lambda *a: run_metrics(*a[:6], Ts, *a[6:], **kw), *arrays,
                            np.broadcast_to(xr, x.shape), x)
    return {k: np.asarray(v, float).tolist() for k, v in per.items()}


def _merge_rows(chunks):
    return merge_chunk_records(chunks, lambda per: {"per_run": {k: v.tolist() for k, v in per.items()}},
                               timing=("ms_per_step",))


def _load_predictor(out: Path, expected_fp: str):
    from symctl.nn import NARXPredictor

    side = out / (PREDICTOR_FILE + ".config.json")
    recorded = json.loads(side.read_text()).get("fingerprint") if side.is_file() else None
    if recorded != expected_fp:
        raise InputError(str(out / PREDICTOR_FILE), recorded, f"the predictor trained under fingerprint {expected_fp}")
    return NARXPredictor.load(out / PREDICTOR_FILE)


def _job_objects(config, controller, reference, scenario, out, tuned):
    from .build import load, reference as build_reference, scenario as build_scenario
    from .build_control import controller as build_controller

    study = Study.from_dict(config)
    robot = load(study.robot)
    ref, q0 = build_reference(study.references[reference], robot, study.Ts, reference)
    scen = build_scenario(study.scenarios[scenario], robot, scenario)
    pred = None
    if study.uses_predictor(controller):
        from .build import predictor_fingerprint

        pred = _load_predictor(Path(out), predictor_fingerprint(study, robot))
    ctrl = build_controller(study, controller, robot, pred, ref, q0, tuned)
    return study, robot, ref, q0, scen, ctrl


@chunked(_merge_rows)
def row_job(config: dict, controller: str, reference: str, scenario: str, runs: int, out: str, tuned=None,
            task: bool = False, first_run: int = 0) -> dict:
    """Runs ``first_run .. first_run + runs - 1`` of one row; their per-run metrics (run 0's
    trajectory is saved for the figures)."""
    from .build import actuators, effort_limits
    from symctl.sim import simulate

    study, robot, ref, q0, scen, ctrl = _job_objects(config, controller, reference, scenario, out, tuned)
    motors, drives = actuators(study.robot, robot)
    res = simulate(robot, ctrl, ref, runs=runs, first_run=first_run, scenario=scen, seed=study.seed, q0=q0,
                   diverged="nan", actuators=motors, drives=drives)
    rec = {"controller": controller, "reference": reference, "scenario": scenario, "runs": runs,
           "first_run": first_run, "per_run": _per_run(robot, res, effort_limits(study.robot, robot), study.Ts, task,
                                                  study.metric_joints, study.metric_scale, optional_metrics(study)),
           "diverged": [int(d) for d in res.meta.get("diverged", [-1] * runs)],
           "ms_per_step": 1e3 * float(np.nanmean(res.compute_time)) / runs}
    if first_run == 0:
        from symctl.sim import SimResult

        key = row_key(controller, reference, scenario)
        first = SimResult(res.t, res.q[:1], res.dq[:1], res.y[:1], res.u[:1], res.u_cmd[:1], res.q_ref, res.dq_ref,
                          res.ddq_ref, res.x_ref, res.compute_time, res.meta)
        target = Path(out) / sim_file(key)
        target.parent.mkdir(parents=True, exist_ok=True)
        first.save(target)
        rec["sim_file"] = sim_file(key)
    return rec


def tune_job(config: dict, controller: str) -> dict:
    """The gains of one tuned controller (:func:`symctl.study.build_control.tune`)."""
    from .build import load
    from .build_control import tune

    study = Study.from_dict(config)
    return tune(study, controller, load(study.robot))


def needs_task(study: Study, reference: str) -> bool:
    """Whether a row on this reference computes the task-space metrics (a table shows one)."""
    return any(m in TASK_METRICS for t in study.resolved_tables() if t.reference == reference for m in t.metrics)
