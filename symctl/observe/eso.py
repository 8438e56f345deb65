"""Extended state observers per joint (thesis eq. 3.16-3.17, 3.32-3.33).

Each joint is treated as ``x1' = x2, x2' = x3 + b0 u, x3' = Theta`` with the total disturbance
x3 = f.  The linear ESO uses g_i(e1) = delta_i e1 with bandwidth gains delta = [3 w0, 3 w0^2,
w0^3] (eq. 3.33); the nonlinear ESO (Han's fal functions, the thesis's future-work direction)
uses g_i = delta_i fal(e1, alpha_i, d).  The observer runs at Ts, discretised by forward Euler
(as observers are coded on controllers; stable iff w0 Ts < 2, see ``symctl check``) or by ZOH of
the linear error dynamics.  All arrays are (B runs, n joints).

Use: ``eso.reset(runs, y0)``; at each sample read ``eso.x_hat`` (estimates at k), compute the
control u(k), then ``eso.update(y(k), u(k))`` advances the estimates to k+1.
"""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError
from symctl.validate import check_sampling_time

__all__ = ["LinearESO", "NonlinearESO", "fal"]


def fal(e, alpha, d):
    """Han's fal(e, alpha, d): |e|^alpha sgn(e) outside |e| <= d, linear e / d^(1-alpha) inside."""
    e = np.asarray(e, float)
    return np.where(np.abs(e) > d, np.abs(e) ** alpha * np.sign(e), e / d ** (1 - alpha))


class LinearESO:
    """Third-order linear ESO per joint with bandwidth w0 (rad/s) and input gain b0."""

    def __init__(self, w0, b0, Ts, discretization: str = "euler"):
        # w0: (n,) per joint, or (B, n) per run and joint (a tuning population in one batch)
        self.w0 = np.atleast_1d(np.asarray(w0, float))
        self.n = self.w0.shape[-1]
        self.b0 = np.broadcast_to(np.asarray(b0, float), (self.n,)).copy()
        if np.any(self.w0 <= 0) or not np.all(np.isfinite(self.w0)):
            raise InputError("w0", self.w0.tolist(), "positive observer bandwidths (rad/s)")
        if np.any(self.b0 <= 0) or not np.all(np.isfinite(self.b0)):
            raise InputError("b0", self.b0.tolist(), "positive input gains")
        Ts = check_sampling_time(Ts)
        if discretization not in ("euler", "zoh"):
            raise InputError("discretization", discretization, "'euler' or 'zoh'")
        self.Ts, self.discretization = float(Ts), discretization
        self.delta = np.stack([3 * self.w0, 3 * self.w0**2, self.w0**3], axis=-1)  # (n, 3), eq. 3.33
        if discretization == "zoh" and self.w0.ndim > 1:
            raise InputError("w0", self.w0.shape, "(n,) bandwidths for the ZOH observer (per-run gains: euler)")
        if discretization == "zoh":
            from scipy.linalg import expm

            # observer x' = (A - L C) x + B b0 u + L y, discretised exactly per joint
            self._Phi, self._Gu, self._Gy = [], [], []
            for j in range(self.n):
                d1, d2, d3 = self.delta[j]
                A = np.array([[-d1, 1, 0], [-d2, 0, 1], [-d3, 0, 0]])
                Bu = np.array([0, self.b0[j], 0])
                By = np.array([d1, d2, d3])
                M = np.zeros((5, 5))
                M[:3, :3], M[:3, 3], M[:3, 4] = A, Bu, By
                E = expm(M * self.Ts)
                self._Phi.append(E[:3, :3])
                self._Gu.append(E[:3, 3])
                self._Gy.append(E[:3, 4])
            self._Phi, self._Gu, self._Gy = (np.array(a) for a in (self._Phi, self._Gu, self._Gy))

    def reset(self, runs: int, y0):
        if self.w0.ndim > 1 and self.w0.shape[0] != runs:
            raise InputError("w0", self.w0.shape, f"({runs}, {self.n}) per-run bandwidths for {runs} runs")
        self.x_hat = np.zeros((runs, self.n, 3))
        self.x_hat[:, :, 0] = np.broadcast_to(np.asarray(y0, float), (runs, self.n))

    def _g(self, e):
        d = self.delta if self.delta.ndim == 3 else self.delta[None]
        return d * e[..., None]

    def update(self, y, u):
        """Advance the estimates with the measurement y(k) and the applied input u(k)."""
        y, u = np.asarray(y, float), np.asarray(u, float)
        if self.discretization == "zoh":
            self.x_hat = (np.einsum("jab,rjb->rja", self._Phi, self.x_hat) + self._Gu[None] * u[..., None]
                          + self._Gy[None] * y[..., None])
            return self.x_hat
        x = self.x_hat
        e = y - x[..., 0]
        g = self._g(e)
        dx = np.stack([x[..., 1] + g[..., 0], x[..., 2] + g[..., 1] + self.b0 * u, g[..., 2]], axis=-1)
        self.x_hat = x + self.Ts * dx
        return self.x_hat

    @property
    def zoh_matrices(self) -> tuple:
        """(Phi (n, 3, 3), Gu (n, 3), Gy (n, 3)) of the ZOH observer ``x+ = Phi x + Gu u + Gy y``
        per joint (copies; ``discretization="zoh"`` only)."""
        if self.discretization != "zoh":
            raise InputError("discretization", self.discretization, "'zoh' for the ZOH matrices")
        return self._Phi.copy(), self._Gu.copy(), self._Gy.copy()

    @property
    def disturbance(self):
        """Estimated total disturbance x3_hat (B, n)."""
        return self.x_hat[..., 2]

    def describe(self):
        return {"type": type(self).__name__, "w0": self.w0.tolist(), "b0": self.b0.tolist(), "Ts": self.Ts,
                "discretization": self.discretization}


class NonlinearESO(LinearESO):
    """ESO with g_i = delta_i fal(e1, alpha_i, d) (forward Euler); alpha = (1, 0.5, 0.25) by default."""

    def __init__(self, w0, b0, Ts, alpha=(1.0, 0.5, 0.25), d=0.01):
        super().__init__(w0, b0, Ts, "euler")
        self.alpha = tuple(float(a) for a in alpha)
        if len(self.alpha) != 3 or not all(0 < a <= 1 for a in self.alpha):
            raise InputError("alpha", alpha, "three exponents in (0, 1]")
        if not d > 0:
            raise InputError("d", d, "a positive linear-zone width")
        self.d = float(d)

    def _g(self, e):
        d = self.delta if self.delta.ndim == 3 else self.delta[None]
        return np.stack([d[..., i] * fal(e, self.alpha[i], self.d) for i in range(3)], axis=-1)
