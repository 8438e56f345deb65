"""Neural-network model predictive control (thesis section 2.3, Algorithm 1).

At every sample, for every run of the batch: measure y(k), shift the histories, build the
problem parameters (histories, reference window ref(k+1..k+N2), soft output bounds), solve with
the chosen solver warm-started from the previous solution, apply u(k).  With ``log=True`` every
step's problem is recorded (``problem_log()``) so any solver can be replayed on exactly the same
problems later (:mod:`symctl.study.solver_compare`).
"""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError, ShapeError

from .base import Controller
from symctl.mpc.problem import MPCProblem, MPCSettings
from symctl.mpc.solvers import make_solver

__all__ = ["NNMPC", "overshoot_bounds"]


def overshoot_bounds(reference, percent: float, q0=None, of: str = "step"):
    """Soft output bounds limiting the overshoot of every set-point change to ``percent`` %.

    A *move* of joint j is a maximal run of consecutive samples where its reference changes (one
    sample for a step, the whole ramp of a trapezoidal or polynomial segment); for a move r0 ->
    r1 (r0 the value before it, r1 the value it ends at) the bound on the overshoot side is
    ``r1 + percent/100 (r1 - r0)`` from the move's first sample until the next move, the other
    side unbounded.  ``of="setpoint"`` reads the percentage as one of the set-point instead of the
    step (thesis section 2.4.3, "the overshoot is limited to 1 %", says neither): the bound is then
    ``r1 + percent/100 |r1|`` on the same side.  ``q0`` is the initial output (the reference's first
    sample is a step from it).  Returns (y_lo, y_hi), each (K, n).
    """
    if of not in ("step", "setpoint"):
        raise InputError("overshoot_bounds.of", of, "'step' (a % of r1 - r0) or 'setpoint' (a % of |r1|)")
    q = np.asarray(reference.q, float)
    K, n = q.shape
    prev = np.asarray(q[0] if q0 is None else q0, float)
    k = np.arange(K)[:, None]
    changed = np.zeros((K, n), dtype=bool)  # sample k belongs to a move: q(k) != q(k-1)
    changed[1:] = q[1:] != q[:-1]
    # r1: a move's end value (the first sample at or after k that the next does not change) on
    # the move's samples, the held value elsewhere
    rest = np.ones((K, n), dtype=bool)
    rest[:-1] = ~changed[1:]
    end = np.minimum.accumulate(np.where(rest, k, K)[::-1], axis=0)[::-1]
    r1 = np.where(changed, np.take_along_axis(q, end, axis=0), q)
    # r0: the value before the latest move started (q0 before the first one)
    start = changed & ~np.vstack([np.zeros((1, n), dtype=bool), changed[:-1]])
    last = np.maximum.accumulate(np.where(start, k, 0), axis=0)
    r0 = np.where(last > 0, np.take_along_axis(q, last - 1, axis=0), prev)
    size = np.abs(r1 - r0) if of == "step" else np.abs(r1)
    hi = np.where(r1 > r0, r1 + percent / 100 * size, np.inf)
    lo = np.where(r1 < r0, r1 - percent / 100 * size, -np.inf)
    return lo, hi


class NNMPC(Controller):
    """NNMPC with a pluggable solver ('aoa', 'pso', 'tlbo', 'ipopt', 'sqp')."""

    def __init__(self, predictor, settings: MPCSettings | None = None, solver="aoa", *, u_min=None, u_max=None,
                 output_bounds=None, log=False, ppf=None, **solver_kw):
        super().__init__(predictor.n)
        self.predictor = predictor
        self.settings = settings or MPCSettings()
        self.problem = MPCProblem(predictor, self.settings, u_min=u_min, u_max=u_max)
        self.output_offset = None  # (B, Nh, n) added to the next step's predictions (ADRC inner_output="prediction")
        if self.settings.decomposition == "per-joint":
            self.problems = [MPCProblem(predictor, self.settings, u_min=u_min, u_max=u_max, joint=j)
                             for j in range(predictor.n)]
        else:
            self.problems = [self.problem]
        self.solver = make_solver(solver, **solver_kw) if isinstance(solver, str) else solver
        self.name = self.solver.name
        self.output_bounds = output_bounds  # (y_lo, y_hi) arrays (K, n) or None
        self.log = log
        self.ppf = ppf
        if self.settings.prescribed:
            if ppf is None:
                raise InputError("ppf", None, "a PPF (prescribed performance funnel) for a prescribed-performance NNMPC")
            if ppf.n != predictor.n:
                raise ShapeError("ppf", f"{ppf.n} joints", f"{predictor.n} joints")
            self.name = "PP-" + self.name

    def reset(self, runs, first_run=0):
        super().reset(runs, first_run)
        n = self.n
        if hasattr(self.solver, "bind_runs"):  # a metaheuristic: run r's draws from run r's own stream
            self.solver.bind_runs(range(self.first_run, self.first_run + self.runs))
        self.u_hist = np.zeros((runs, n, self.predictor.n_u + 1))
        self.y_hist = None
        self.x_prev = None
        self.records = {"p": [], "x0": [], "x": [], "J": [], "status": [], "seconds": [], "nfev": []}
        self.funnel_violations = 0  # measured |e| >= eta (samples x joints x runs)
        self.output_offset = None  # (B, Nh, n) added to the predictions of the next step (ADRC "prediction")
        if hasattr(self.solver, "prepare"):  # compile before the timed steps
            for prob in self.problems:
                self.solver.prepare(prob, runs)

    def _window(self, arr, k, N2):
        idx = np.minimum(np.arange(k + 1, k + N2 + 1), len(arr) - 1)
        return arr[idx]

    def step(self, k, y, dy, reference):
        s = self.settings
        if y.shape[1] != self.n:
            raise ShapeError("NNMPC measurement", y.shape, f"(B, {self.n})")
        if self.y_hist is None:
            self.y_hist = np.repeat(y[:, :, None], self.predictor.n_y + 1, axis=2)
        else:
            self.y_hist = np.concatenate([y[:, :, None], self.y_hist[:, :, :-1]], axis=2)
        ref = reference.window(k, self.problem.Nh)
        if self.output_offset is not None:  # e = r - (y_hat + d) = (r - d) - y_hat: the offset enters the prediction
            ref = ref[None] - self.output_offset
            self.output_offset = None
        eta = None
        if s.prescribed:
            t = reference.t[np.minimum(np.arange(k, k + s.N2 + 1), len(reference.t) - 1)] - reference.t[0]
            etas = self.ppf(t)
            e_now = reference.q[k] - y
            outside = np.abs(e_now) >= etas[0]
            if k == 0 and outside.any():
                b, j = np.argwhere(outside)[0]
                raise InputError(f"initial error of joint {j + 1} (run {b})", float(e_now[b, j]),
                                 f"|e(0)| < eta_{j + 1}(0) = {etas[0, j]:.6g} (inside the prescribed funnel)")
            self.funnel_violations += int(outside.sum())
            eta = etas[1:]
        lo = hi = None
        if self.output_bounds is not None:
            lo = self._window(self.output_bounds[0], k, s.N2)
            hi = self._window(self.output_bounds[1], k, s.N2)
        p = self.problem.pack(self.u_hist, self.y_hist, ref, lo, hi, eta)
        # x_prev / x0 are the concatenation of every problem's decision vector (coupled: one)
        if self.x_prev is None:
            x0 = np.concatenate([np.tile(self.u_hist[:, prob.joints, 0], s.Nu) for prob in self.problems], axis=1)
        else:  # shift each problem's previous solution by one move, repeating the last
            parts, o = [], 0
            for prob in self.problems:
                xp = self.x_prev[:, o:o + prob.D]
                parts.append(np.concatenate([xp[:, prob.m:], xp[:, -prob.m:]], axis=1))
                o += prob.D
            x0 = np.concatenate(parts, axis=1)
        reps, o = [], 0
        for prob in self.problems:
            reps.append(self.solver.solve(prob, p, x0[:, o:o + prob.D]))
            o += prob.D
        rep = reps[0] if len(reps) == 1 else _merge_reports(reps)
        self.x_prev = rep.x
        u = np.concatenate([r.x[:, :prob.m] for r, prob in zip(reps, self.problems)], axis=1)
        self.u_hist = np.concatenate([u[:, :, None], self.u_hist[:, :, :-1]], axis=2)
        self.last_report = rep
        if self.log:
            for key, val in (("p", p), ("x0", x0), ("x", rep.x), ("J", rep.J), ("status", rep.status), ("seconds", rep.seconds),
                             ("nfev", rep.nfev)):
                self.records[key].append(val)
        return u

    def c_code(self, precision: str = "double"):
        """The controller as C (:func:`symctl.codegen.export_controller`): the predictor, the MPC
        settings and the metaheuristic with run r's random stream (:mod:`symctl.control.nnmpc_c`);
        y = q, ref = the reference window (and the bounds / funnel windows it uses)."""
        from .nnmpc_c import nnmpc_c_code

        return nnmpc_c_code(self, precision)

    def problem_log(self) -> dict:
        """Logged problems: p (K, B, n_p), warm starts x0 and solutions x (K, B, D), J (K, B),
        status, seconds (K,): everything needed to replay any solver on the same problems.

        Per-joint decomposition: x0 / x hold the joints' decision vectors side by side
        (K, B, n Nu; joint j's slice is ``[j Nu, (j + 1) Nu)``) and J is (K, B, n); all of a
        sample's problems share p."""
        r = self.records
        return {"p": np.array(r["p"]), "x0": np.array(r["x0"]), "x": np.array(r["x"]), "J": np.array(r["J"]), "status": r["status"],
                "seconds": np.array(r["seconds"]), "nfev": np.array(r["nfev"])}

    def describe(self):
        s = self.settings
        return {"name": self.name, "decomposition": s.decomposition, "N1": s.N1, "N2": s.N2, "Nu": s.Nu, "Ns": s.Ns, "nu": s.nu,
                "prescribed": s.prescribed, "funnel_violations": getattr(self, "funnel_violations", 0), "Q": np.asarray(s.Q).tolist(),
                "R": np.asarray(s.R).tolist(), "eps": np.asarray(s.eps).tolist(),
                "u_min": self.problem.u_min.tolist(), "u_max": self.problem.u_max.tolist(),
                "solver": getattr(self.solver, "method", getattr(self.solver, "kind", "?")),
                "population": getattr(self.solver, "population", None),
                "iterations": getattr(self.solver, "iterations", None)}


def _merge_reports(reps):
    """One report for a sample's per-joint problems: x side by side, J (B, n), summed counts."""
    from symctl.mpc.solvers import SolveReport

    status = [";".join(st) if any(x != "ok" for x in st) else "ok" for st in zip(*(r.status for r in reps))]
    return SolveReport(np.concatenate([r.x for r in reps], axis=1), np.stack([r.J for r in reps], axis=1), status,
                       np.sum([r.nfev for r in reps], axis=0), float(sum(r.seconds for r in reps)),
                       {"per_joint": [r.info for r in reps]})
