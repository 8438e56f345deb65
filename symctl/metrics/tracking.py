"""Tracking metrics (thesis Tables 2.6, 3.6, 4.2, 4.6, 4.7).

Errors are ``e = reference - output`` over the samples k = 0..K-1 of each run.

* ``mae_j = mean_k |e_kj|``, ``mse_j = mean_k e_kj^2``, ``rmse_j = sqrt(mse_j)`` per joint
  (Table 3.6 and 4.2 report these per joint: there RMSE = sqrt(MSE) holds to the printed digits).
* Overall: ``MAE = mean_j mae_j``, ``MSE = mean_j mse_j``.  The overall RMSE has two
  conventions: ``rmse_overall = sqrt(MSE)`` (standard) and ``rmse_thesis = sqrt(sum_j mse_j) =
  sqrt(mean_k |e_k|^2)``, the RMS of the error-vector norm.  Table 2.6's RMSE lies 1-5 % below
  sqrt(2 MSE) (PID multi-step: 0.7066 printed, sqrt(2 * 0.2698) = 0.735), far above sqrt(MSE) =
  0.519.  The shortfall is not averaging over runs (that row is deterministic): it fits the
  reading "every metric summed over the joints", RMSE = sum_j rmse_j with MSE = sum_j mse_j,
  which symctl.study computes as ``rmse_sum_joints`` / ``mse_sum`` (docs/studies.md section 5).
* Task space: the same statistics of the end-effector position error (m); Tables 4.6 / 4.7's
  "RMSE of positions" is ``rmse_thesis`` of the 3-D position error.
* Overshoot (%) and 2 % settling time of a step from r0 to r1 starting at t_step.
* Control energy ``sum_k u_k^2 Ts`` per joint (N^2 m^2 s).
"""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError

__all__ = ["error_stats", "tracking_metrics", "task_space_positions", "overshoot", "settling_time",
           "control_energy", "step_metrics"]


def error_stats(e: np.ndarray) -> dict:
    """Statistics of errors e (..., K, n): per joint (..., n) and overall (...)."""
    e = np.asarray(e, float)
    mae_j = np.mean(np.abs(e), axis=-2)
    mse_j = np.mean(e**2, axis=-2)
    return {"mae_joint": mae_j, "mse_joint": mse_j, "rmse_joint": np.sqrt(mse_j), "mae": mae_j.mean(-1),
            "mse": mse_j.mean(-1), "rmse_overall": np.sqrt(mse_j.mean(-1)), "rmse_thesis": np.sqrt(mse_j.sum(-1)),
            "max_abs": np.max(np.abs(e), axis=(-2, -1))}


def task_space_positions(robot, q: np.ndarray) -> np.ndarray:
    """End-effector positions (..., K, 3) of joint trajectories q (..., K, n) (one mapped call)."""
    q = np.asarray(q, float)
    flat = q.reshape(-1, q.shape[-1])
    import casadi as ca

    qs = ca.SX.sym("q", robot.nq)
    f = ca.Function("pos", [qs], [robot.fk(qs)[0:3, 3]]).map(flat.shape[0])
    pos = np.asarray(f(ca.DM(flat.T))).T
    return pos.reshape(q.shape[:-1] + (3,))


def tracking_metrics(result, robot=None, output: str = "q") -> dict:
    """Per-run metrics of a :class:`~symctl.sim.SimResult` (arrays with a leading run axis).

    ``output="q"`` uses the true joint positions, ``"y"`` the measured ones (what the thesis's
    output-disturbance rows evaluate).  With ``robot`` the task-space position metrics are added
    (``task_*``, reference from ``result.x_ref`` or the FK of ``q_ref``).
    """
    if output not in ("q", "y"):
        raise InputError("output", output, "'q' or 'y'")
    out = result.q if output == "q" else result.y
    m = {"joint": error_stats(result.q_ref[None] - out)}
    m["control_energy"] = control_energy(result.u, result.meta.get("Ts", float(result.t[1] - result.t[0])))
    if result.compute_time is not None:
        # NaN after every run diverged (the simulation stopped there)
        m["compute_time_per_step"] = float(np.nanmean(result.compute_time))
        m["compute_time_per_run_step"] = float(np.nanmean(result.compute_time)) / result.runs
    if robot is not None:
        x = task_space_positions(robot, out)
        xr = result.x_ref if result.x_ref is not None else task_space_positions(robot, result.q_ref)
        m["task"] = error_stats(xr[None] - x)
    return m


def control_energy(u: np.ndarray, Ts: float) -> np.ndarray:
    """``sum_k u_k^2 Ts`` per joint, (..., n)."""
    return np.sum(np.asarray(u, float) ** 2, axis=-2) * Ts


def overshoot(t, y, r0, r1, t_step=0.0, t_end=None) -> float:
    """Percent overshoot of y past the new set-point r1 (step from r0 at t_step, until t_end)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    if r1 == r0:
        raise InputError("step", (r0, r1), "a step with r1 != r0")
    sel = (t >= t_step) & (t < (np.inf if t_end is None else t_end))
    excess = (y[sel] - r1) * np.sign(r1 - r0)
    return float(100.0 * max(0.0, excess.max(initial=0.0)) / abs(r1 - r0))


def settling_time(t, y, r0, r1, t_step=0.0, t_end=None, band: float = 0.02) -> float:
    """Time after t_step from which |y - r1| stays within band * |r1 - r0| (inf if never)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    if r1 == r0:
        raise InputError("step", (r0, r1), "a step with r1 != r0")
    sel = (t >= t_step) & (t < (np.inf if t_end is None else t_end))
    ts, ys = t[sel], y[sel]
    outside = np.abs(ys - r1) > band * abs(r1 - r0)
    if not outside.any():
        return 0.0
    last = np.flatnonzero(outside)[-1]
    return float("inf") if last == len(ys) - 1 else float(ts[last + 1] - t_step)


def step_metrics(result, run: int = 0, output: str = "q") -> list[dict]:
    """Overshoot and settling time of every set-point change of a multi-step reference."""
    y = (result.q if output == "q" else result.y)[run]
    rows = []
    for j in range(result.q_ref.shape[1]):
        r = result.q_ref[:, j]
        changes = np.flatnonzero(np.diff(r) != 0) + 1
        edges = list(changes) + [len(r)]
        for a, b in zip(edges[:-1], edges[1:]):
            r0, r1 = r[a - 1], r[a]
            rows.append({"joint": j, "t_step": float(result.t[a]), "from": float(r0), "to": float(r1),
                         "overshoot_pct": overshoot(result.t, y[:, j], r0, r1, result.t[a], result.t[b - 1] + 1e-12),
                         "settling_time_2pct": settling_time(result.t, y[:, j], r0, r1, result.t[a],
                                                             result.t[b - 1] + 1e-12)})
    return rows
