"""Kalman-filter disturbance observer (baseline against the ESO), built with filterpy.

Per joint the augmented model of eq. 3.16 (x = [q, dq, f], f a random walk) is discretised by
ZOH at Ts; filterpy's ``KalmanFilter`` is iterated to its steady state to obtain the gain, which
is then applied to the whole batch of runs at once (a fixed-gain, vectorised filter: the
steady-state Kalman filter).
"""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError

__all__ = ["KalmanDisturbanceObserver"]


class KalmanDisturbanceObserver:
    def __init__(self, b0, Ts, q_process=(1e-8, 1e-6, 1.0), r_meas=1e-6, n_iter=2000):
        from filterpy.kalman import KalmanFilter
        from scipy.linalg import expm

        self.b0 = np.atleast_1d(np.asarray(b0, float))
        self.n = self.b0.size
        if np.any(self.b0 <= 0):
            raise InputError("b0", self.b0.tolist(), "positive input gains")
        if not (np.isfinite(Ts) and Ts > 0):
            raise InputError("Ts", Ts, "a positive sampling time")
        if r_meas <= 0 or np.any(np.asarray(q_process) < 0):
            raise InputError("noise covariances", (q_process, r_meas), "r > 0 and q >= 0")
        self.Ts = float(Ts)
        self.F, self.G, self.K = [], [], []
        for j in range(self.n):
            A = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 0.0]])
            B = np.array([[0], [self.b0[j]], [0]])
            M = np.zeros((4, 4))
            M[:3, :3], M[:3, 3:] = A, B
            E = expm(M * self.Ts)
            kf = KalmanFilter(dim_x=3, dim_z=1, dim_u=1)
            kf.F, kf.B = E[:3, :3], E[:3, 3:]
            kf.H = np.array([[1.0, 0, 0]])
            kf.Q = np.diag(q_process) * self.Ts
            kf.R = np.array([[r_meas]])
            kf.P *= 1.0
            for _ in range(n_iter):  # converge the Riccati recursion
                kf.predict(u=np.zeros((1, 1)))
                kf.update(np.zeros((1, 1)))
            self.F.append(kf.F.copy())
            self.G.append(kf.B[:, 0].copy())
            self.K.append(kf.K[:, 0].copy())
        self.F, self.G, self.K = (np.array(a) for a in (self.F, self.G, self.K))

    def reset(self, runs, y0):
        self.x_hat = np.zeros((runs, self.n, 3))
        self.x_hat[:, :, 0] = np.broadcast_to(np.asarray(y0, float), (runs, self.n))

    def update(self, y, u):
        """Measurement update with y(k), then prediction with u(k) (estimate at k+1)."""
        innov = np.asarray(y, float) - self.x_hat[..., 0]
        x = self.x_hat + self.K[None] * innov[..., None]
        self.x_hat = np.einsum("jab,rjb->rja", self.F, x) + self.G[None] * np.asarray(u, float)[..., None]
        return self.x_hat

    @property
    def disturbance(self):
        return self.x_hat[..., 2]

    def describe(self):
        return {"type": "KalmanDisturbanceObserver", "b0": self.b0.tolist(), "Ts": self.Ts}
