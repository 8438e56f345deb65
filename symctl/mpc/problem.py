"""The NNMPC optimisation problem (thesis eq. 2.6, 2.7, 2.11-2.13), one definition for all solvers.

Decision vector ``x = [u(k), ..., u(k + Nu - 1)]`` (Nu x n, row by row); beyond Nu the input is
held (du = 0).  Parameters ``p`` of one problem: the input history u(k-1..k-1-n_u), the output
history y(k..k-n_y), the reference window ref(k+1..k+N2), and the soft output bounds window.
Cost::

    J = sum_{i=N1}^{N2} sum_j Gamma_j(y_hat_j(k+i)) (ref_j(k+i) - y_hat_j(k+i))^2      (2.6 / 2.11)
        + sum_{i=1}^{Nu} sum_j R_j du_j(k+i-1)^2
        + rho sum_{i=2}^{Nu} sum_j max(0, |du_j(k+i-1)| - du_max_j)^2

with ``Gamma_j(y) = Q_j [1 + eps_j (y - y_lo)^2]`` below the lower bound, ``Q_j`` inside,
``Q_j [1 + eps_j (y - y_hi)^2]`` above (2.12-2.13), and predictions by recursive rollout of the
NARX network (2.9).  Input bounds and |du(k)| <= du_max are box bounds on x; for Nu > 1 the
later |du| limits are hard linear constraints for IPOPT / SQP and the (exact, zero on the feasible
set) penalty rho for the metaheuristics: so every solver minimises the same function over the
same feasible set.

Decomposition (``MPCSettings.decomposition``, thesis section 2.4.3 writes ``D = N_u``):

* ``"coupled"`` (default): one problem, ``x`` holds every joint's inputs (D = Nu n).
* ``"per-joint"``: n problems, ``MPCProblem(..., joint=j)`` has D = Nu: joint j's input
  sequence only.  The other joints' inputs are held at their *previous applied values*
  u_i(k-1) over the whole horizon (a Jacobi split: every joint's problem sees the same
  parameters p), the predictions are the full network rollout (the regressor needs every
  output), and the cost keeps joint j's terms only (its tracking error against its own
  network's prediction, its R du^2, its terminal / funnel terms).

The CasADi graph (:meth:`MPCProblem.cost_function`) is what IPOPT differentiates; a vectorised
numpy twin (:meth:`MPCProblem.cost_batch`) evaluates whole populations of many runs at once;
the two agree to round-off (tested).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from symctl.errors import InputError, ShapeError

__all__ = ["MPCSettings", "MPCProblem"]

BIG = 1e10  # stands for an absent output bound


@dataclass(frozen=True)
class MPCSettings:
    """NNMPC parameters (defaults: thesis section 2.4.3 for the 2-DoF arm)."""

    N1: int = 1  #: first predicted sample in the cost
    N2: int = 4  #: prediction horizon
    Nu: int = 1  #: control horizon (du = 0 beyond)
    Q: float | tuple = 1.0  #: tracking weight per output (Gamma_y(0) of eq. 2.13)
    R: float | tuple = 4e-4  #: input-increment weight per input
    u_min: tuple | None = None  #: input lower bounds (default: -effort limits)
    u_max: tuple | None = None  #: input upper bounds (default: +effort limits)
    du_max: float | tuple = np.inf  #: |du| limit per input
    eps: float | tuple = 0.0  #: soft output-constraint factor epsilon_i of eq. 2.13 (0: no constraint)
    rho: float = 1e6  #: penalty weight for |du| > du_max beyond the first move (metaheuristics only)
    Ns: int = 0  #: terminal constraint horizon (eq. 3.15b in the penalty form 3.34); 0: none
    nu: float = 1.0  #: terminal penalty weight nu of eq. 3.34
    prescribed: bool = False  #: prescribed-performance cost (eq. 4.8): transformed errors eps = atanh(e / eta)
    pp_margin: float = 1e-6  #: |e / eta| is clipped to 1 - pp_margin inside the cost
    pp_penalty: float = 1e6  #: weight of the squared excess beyond the funnel (counted as a violation)
    decomposition: str = "coupled"  #: "coupled": one problem over all inputs (D = Nu n); "per-joint": one problem per joint (D = Nu), others held at u(k-1)

    DECOMPOSITIONS = ("coupled", "per-joint")

    def __post_init__(self):
        self._check_scalars()  # at construction: a bad setting is an error where it is written

    def validate(self, n: int) -> "MPCSettings":
        """Check every field, the per-joint ones (Q, R, du_max, eps) against ``n`` joints."""
        self._check_scalars()  # (the values of Q, R, du_max, eps were checked there; here their length)
        for name in ("Q", "R", "du_max", "eps"):
            shape = np.shape(getattr(self, name))
            if shape not in ((), (1,), (n,)):
                raise ShapeError(f"MPCSettings.{name}", shape, f"a scalar or {n} values (one per joint)")
        return self

    def _check_scalars(self):
        if self.decomposition not in self.DECOMPOSITIONS:
            raise InputError("MPCSettings.decomposition", self.decomposition, f"one of {self.DECOMPOSITIONS}")
        for name in ("N1", "N2", "Nu"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise InputError(f"MPCSettings.{name}", v, "a positive integer")
        if isinstance(self.Ns, bool) or not isinstance(self.Ns, (int, np.integer)) or self.Ns < 0:
            raise InputError("MPCSettings.Ns", self.Ns, "a non-negative integer (0: no terminal constraint)")
        if not (np.isfinite(self.nu) and self.nu >= 0):
            raise InputError("MPCSettings.nu", self.nu, "a non-negative terminal weight")
        if not (0 < self.pp_margin < 1) or not self.pp_penalty >= 0:
            raise InputError("MPCSettings.pp_margin / pp_penalty", (self.pp_margin, self.pp_penalty),
                             "0 < pp_margin < 1 and pp_penalty >= 0")
        if self.N1 > self.N2:
            raise InputError("MPCSettings.N1", self.N1, f"N1 <= N2 = {self.N2}")
        if self.Nu > self.N2:
            raise InputError("MPCSettings.Nu", self.Nu, f"Nu <= N2 = {self.N2}")
        for name in ("Q", "R", "du_max", "eps"):  # their length is checked by validate(n)
            try:
                a = np.asarray(getattr(self, name), float)
            except (TypeError, ValueError):
                raise InputError(f"MPCSettings.{name}", getattr(self, name), "real numbers") from None
            if np.any(np.isnan(a)) or np.any(a < 0) or (name == "du_max" and np.any(a == 0)):
                raise InputError(f"MPCSettings.{name}", getattr(self, name), "non-negative values (du_max > 0)")


@dataclass
class MPCProblem:
    """The NNMPC problem for a given predictor (shapes, parameter packing, cost)."""

    predictor: object
    settings: MPCSettings
    u_min: np.ndarray = field(default=None)
    u_max: np.ndarray = field(default=None)
    joint: int | None = None  #: per-joint problem of this joint (D = Nu); None: the coupled problem

    def __post_init__(self):
        n = self.predictor.n
        s = self.settings.validate(n)
        self.n = n
        if self.joint is not None:
            if isinstance(self.joint, bool) or not isinstance(self.joint, (int, np.integer)) or not 0 <= self.joint < n:
                raise InputError("MPCProblem.joint", self.joint, f"None or a joint index in [0, {n - 1}]")
            self.joint = int(self.joint)
        #: the joints whose inputs are decided and whose terms enter the cost
        self.joints = list(range(n)) if self.joint is None else [self.joint]
        self.nu, self.ny = self.predictor.n_u, self.predictor.n_y
        if self.u_min is None or self.u_max is None:
            raise InputError("MPCProblem bounds", (self.u_min, self.u_max), "u_min and u_max arrays")
        self.u_min = np.broadcast_to(np.asarray(self.u_min, float), (n,)).copy()
        self.u_max = np.broadcast_to(np.asarray(self.u_max, float), (n,)).copy()
        if np.any(self.u_min > self.u_max):
            raise InputError("u_min", self.u_min.tolist(), f"<= u_max = {self.u_max.tolist()}")
        self.Q = np.broadcast_to(np.asarray(s.Q, float), (n,)).copy()
        self.R = np.broadcast_to(np.asarray(s.R, float), (n,)).copy()
        self.du_max = np.broadcast_to(np.asarray(s.du_max, float), (n,)).copy()
        self.eps = np.broadcast_to(np.asarray(s.eps, float), (n,)).copy()
        self.m = len(self.joints)  # decided inputs per move
        self.D = s.Nu * self.m
        # parameter layout
        self.Nh = s.N2 + s.Ns  # rollout length: prediction horizon + terminal horizon
        self.sizes = {"u_hist": n * (self.nu + 1), "y_hist": n * (self.ny + 1), "ref": self.Nh * n,
                      "y_lo": s.N2 * n, "y_hi": s.N2 * n, "eta": s.N2 * n}
        self.n_p = sum(self.sizes.values())
        self._cost_fns = {}

    # -- parameters -----------------------------------------------------------------------
    def pack(self, u_hist, y_hist, ref, y_lo=None, y_hi=None, eta=None) -> np.ndarray:
        """p (B, n_p) from u_hist (B, n, nu+1), y_hist (B, n, ny+1), ref (N2+Ns, n) or (B, N2+Ns, n),
        soft output bounds and prescribed-performance bounds eta, each (N2, n) or (B, N2, n)."""
        B = u_hist.shape[0]
        N2, n = self.settings.N2, self.n
        ref = np.broadcast_to(ref, (B, self.Nh, n))
        lo = np.broadcast_to(-BIG if y_lo is None else np.clip(y_lo, -BIG, BIG), (B, N2, n))
        hi = np.broadcast_to(BIG if y_hi is None else np.clip(y_hi, -BIG, BIG), (B, N2, n))
        if self.settings.prescribed and eta is None:
            raise InputError("eta", None, "the prescribed-performance bounds (N2, n) of this step")
        et = np.broadcast_to(1.0 if eta is None else np.asarray(eta, float), (B, N2, n))
        return np.concatenate([u_hist.reshape(B, -1), y_hist.reshape(B, -1), ref.reshape(B, -1),
                               lo.reshape(B, -1), hi.reshape(B, -1), et.reshape(B, -1)], axis=1)

    def unpack(self, p):
        out, o = {}, 0
        for k, m in self.sizes.items():
            out[k] = p[..., o:o + m]
            o += m
        n, N2 = self.n, self.settings.N2
        lead = p.shape[:-1]
        return (out["u_hist"].reshape(lead + (n, self.nu + 1)), out["y_hist"].reshape(lead + (n, self.ny + 1)),
                out["ref"].reshape(lead + (self.Nh, n)), out["y_lo"].reshape(lead + (N2, n)),
                out["y_hi"].reshape(lead + (N2, n)), out["eta"].reshape(lead + (N2, n)))

    def box(self, p) -> tuple[np.ndarray, np.ndarray]:
        """Box bounds (B, D) on x: input bounds, and |u(k) - u(k-1)| <= du_max for the first move."""
        # (called once per solve: a one-problem solve in C takes ~0.1 ms, so this avoids numpy's
        # slower helpers; equal to the box's entry-by-entry definition, tests/test_mpc_decomposition.py)
        p = np.asarray(p)
        cols = np.tile(self.joints, self.settings.Nu)  # the joint of every decision entry
        lo = np.empty(p.shape[:-1] + (self.D,))
        hi = np.empty_like(lo)
        lo[...] = self.u_min[cols]
        hi[...] = self.u_max[cols]
        dmx = self.du_max[self.joints]
        fin = np.isfinite(dmx)
        if fin.any():  # the first move's rate bound around the previous input u_hist[j, 0]
            m = self.m
            u_prev = p[..., np.asarray(self.joints) * (self.nu + 1)]
            lo[..., :m] = np.where(fin, np.maximum(lo[..., :m], u_prev - dmx), lo[..., :m])
            hi[..., :m] = np.where(fin, np.minimum(hi[..., :m], u_prev + dmx), hi[..., :m])
        np.maximum(hi, lo, out=hi)  # an infeasible previous input: the box collapses to the nearest bound
        return lo, hi

    # -- CasADi cost ----------------------------------------------------------------------
    def cost_function(self, guarded: bool = True) -> ca.Function:
        """J(x, p) as an SX CasADi Function (with its derivatives available to IPOPT).

        ``guarded=False``: the same expression without the clip of the sigmoid's argument
        (:meth:`symctl.nn.narx.MLP.casadi`; values equal to < 4.3e-18 per neuron), for solvers that
        never differentiate (the compiled AOA)."""
        if guarded in self._cost_fns:
            return self._cost_fns[guarded]
        s, n = self.settings, self.n
        x = ca.SX.sym("x", self.D)
        p = ca.SX.sym("p", self.n_p)
        o = 0
        parts = {}
        for k, m in self.sizes.items():
            parts[k] = p[o:o + m]
            o += m
        uh = [parts["u_hist"][j * (self.nu + 1):(j + 1) * (self.nu + 1)] for j in range(n)]
        yh = [parts["y_hist"][j * (self.ny + 1):(j + 1) * (self.ny + 1)] for j in range(n)]
        net = self.predictor.casadi_step("SX", guarded)
        u_prev = ca.vertcat(*[parts["u_hist"][j * (self.nu + 1)] for j in range(n)])
        U = [self._full_input(x[i * self.m:(i + 1) * self.m], u_prev) for i in range(s.Nu)]
        J = 0
        lim = 1.0 - s.pp_margin
        for i in range(self.Nh):
            ui = U[min(i, s.Nu - 1)]
            uh = [ca.vertcat(ui[j], uh[j][:-1]) if self.nu > 0 else ui[j] for j in range(n)]
            chi = ca.vertcat(*uh, *yh)
            yhat = net(chi)
            yh = [ca.vertcat(yhat[j], yh[j][:-1]) if self.ny > 0 else yhat[j] for j in range(n)]
            for j in self.joints:
                r = parts["ref"][i * n + j]
                yj = yhat[j]
                if i + 1 > s.N2:  # terminal penalty, eq. 3.34
                    J = J + s.nu * self.Q[j] * (r - yj) ** 2
                elif i + 1 >= s.N1 and s.prescribed:  # eq. 4.8 with the boundary handling of ppf.py
                    ratio = (r - yj) / parts["eta"][i * n + j]
                    rc = ca.fmin(ca.fmax(ratio, -lim), lim)
                    J = J + self.Q[j] * ca.atanh(rc) ** 2 + s.pp_penalty * ca.fmax(ca.fabs(ratio) - lim, 0) ** 2
                elif i + 1 >= s.N1:
                    lo, hi = parts["y_lo"][i * n + j], parts["y_hi"][i * n + j]
                    gam = self.Q[j] * (1 + self.eps[j] * (ca.if_else(yj < lo, (yj - lo) ** 2, 0)
                                                         + ca.if_else(yj > hi, (yj - hi) ** 2, 0)))
                    J = J + gam * (r - yj) ** 2
        jj = self.joints
        prev = u_prev[jj]
        for i in range(s.Nu):
            du = U[i][jj] - prev
            J = J + ca.dot(ca.DM(self.R[jj]), du**2)
            if i > 0:
                viol = ca.fmax(ca.fabs(du) - ca.DM(np.where(np.isfinite(self.du_max[jj]), self.du_max[jj], BIG)), 0)
                J = J + s.rho * ca.sumsqr(viol)
            prev = U[i][jj]
        self._cost_fns[guarded] = ca.Function("nnmpc_cost", [x, p], [J], ["x", "p"], ["J"], {"cse": True})
        return self._cost_fns[guarded]

    def _full_input(self, xi, u_prev):
        """The n-vector input of one move: the decided entries from xi, the others held at u(k-1)."""
        if self.joint is None:
            return xi
        return ca.vertcat(*[xi[0] if j == self.joint else u_prev[j] for j in range(self.n)])

    @property
    def du_max_decided(self) -> np.ndarray:
        """|du| limits of the decided inputs (one move), (m,)."""
        return self.du_max[self.joints]

    def du_constraints(self, x):
        """Symbolic du(k+i), i = 1..Nu-1 (for the hard |du| <= du_max constraints)."""
        m = self.m
        return ca.vertcat(*[x[(i + 1) * m:(i + 2) * m] - x[i * m:(i + 1) * m] for i in range(self.settings.Nu - 1)])

    def full_inputs(self, X: np.ndarray, p: np.ndarray) -> np.ndarray:
        """(..., Nu, n) input moves of candidates X (..., D) of problems p (broadcastable, n_p)."""
        s, n = self.settings, self.n
        Xm = X.reshape(X.shape[:-1] + (s.Nu, self.m))
        if self.joint is None:
            return Xm
        u_prev = self.unpack(p)[0][..., 0]
        U = np.broadcast_to(u_prev[..., None, :], X.shape[:-1] + (s.Nu, n)).copy()
        U[..., self.joint] = Xm[..., 0]
        return U

    # -- numpy twin -----------------------------------------------------------------------
    def cost_batch(self, X: np.ndarray, p: np.ndarray) -> np.ndarray:
        """J for candidates X (M, P, D) of problems p (M, n_p) -> (M, P), vectorised."""
        s = self.settings
        M, P, _ = X.shape
        uh0, yh, ref, lo, hi, eta = self.unpack(p)
        uh = np.broadcast_to(uh0[:, None], (M, P) + uh0.shape[1:])
        yh = np.broadcast_to(yh[:, None], (M, P) + yh.shape[1:])
        U = self.full_inputs(X, p[:, None, :])
        # basic slices (views, no copies in this hot loop): all joints, or the decided one
        jj = slice(None) if self.joint is None else slice(self.joint, self.joint + 1)
        Qj, Rj, epsj = self.Q[jj], self.R[jj], self.eps[jj]
        soft = bool(np.any(epsj != 0))  # eps = 0: Gamma = Q (the CasADi graph drops the term too)
        J = np.zeros((M, P))
        lim = 1.0 - s.pp_margin
        for i in range(self.Nh):
            ui = U[:, :, min(i, s.Nu - 1)]
            uh = np.concatenate([ui[..., None], uh[..., :-1]], axis=-1)
            yhat = self.predictor.predict(self.predictor.regressor(uh, yh))
            yh = np.concatenate([yhat[..., None], yh[..., :-1]], axis=-1)
            yj, rj = yhat[..., jj], ref[:, None, i][..., jj]
            if i + 1 > s.N2:
                J += s.nu * np.sum(Qj * (rj - yj) ** 2, axis=-1)
            elif i + 1 >= s.N1 and s.prescribed:
                x = (rj - yj) / eta[:, None, i][..., jj]
                J += np.sum(Qj * np.arctanh(np.clip(x, -lim, lim)) ** 2
                            + s.pp_penalty * np.maximum(np.abs(x) - lim, 0.0) ** 2, axis=-1)
            elif i + 1 >= s.N1 and soft:
                l, h = lo[:, None, i][..., jj], hi[:, None, i][..., jj]
                gam = Qj * (1 + epsj * (np.where(yj < l, (yj - l) ** 2, 0.0)
                                        + np.where(yj > h, (yj - h) ** 2, 0.0)))
                J += np.sum(gam * (rj - yj) ** 2, axis=-1)
            elif i + 1 >= s.N1:
                J += np.sum(Qj * (rj - yj) ** 2, axis=-1)
        prev = uh0[:, None, jj, 0]
        dmax = np.where(np.isfinite(self.du_max[jj]), self.du_max[jj], BIG)
        for i in range(s.Nu):
            du = U[:, :, i][..., jj] - prev
            J += np.sum(Rj * du**2, axis=-1)
            if i > 0:
                J += s.rho * np.sum(np.maximum(np.abs(du) - dmax, 0.0) ** 2, axis=-1)
            prev = U[:, :, i][..., jj]
        return J
