"""Kalman-filter disturbance observer (baseline against the ESO).

Per joint the augmented model of eq. 3.16 (x = [q, dq, f], f a random walk) is discretised by
ZOH at Ts; the steady-state gain comes from the discrete algebraic Riccati equation (the limit
the Kalman recursion converges to; the tests check it against filterpy's ``KalmanFilter``
iterated to convergence) and is applied to the whole batch of runs at once (a fixed-gain,
vectorised filter: the steady-state Kalman filter).
"""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError
from symctl.validate import check_sampling_time

__all__ = ["KalmanDisturbanceObserver"]


class KalmanDisturbanceObserver:
    def __init__(self, b0, Ts, q_process=(1e-8, 1e-6, 1.0), r_meas=1e-6):
        from scipy.linalg import expm, solve_discrete_are

        self.b0 = np.atleast_1d(np.asarray(b0, float))
        self.n = self.b0.size
        if np.any(self.b0 <= 0):
            raise InputError("b0", self.b0.tolist(), "positive input gains")
        Ts = check_sampling_time(Ts)
        try:
            q_arr, r_val = np.asarray(q_process, float), float(r_meas)
        except (TypeError, ValueError):
            raise InputError("noise covariances", (q_process, r_meas), "r > 0 and q >= 0 (numbers)") from None
        if q_arr.shape != (3,):
            raise InputError("q_process", q_process, "3 variances (position, velocity, disturbance random walk)")
        if not (np.isfinite(r_val) and r_val > 0 and np.all(np.isfinite(q_arr)) and np.all(q_arr >= 0)):
            raise InputError("noise covariances", (q_process, r_meas), "r > 0 and q >= 0")
        self.Ts = float(Ts)
        self.F, self.G, self.K = [], [], []
        for j in range(self.n):
            A = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 0.0]])
            B = np.array([[0], [self.b0[j]], [0]])
            M = np.zeros((4, 4))
            M[:3, :3], M[:3, 3:] = A, B
            E = expm(M * self.Ts)
            F, G, H = E[:3, :3], E[:3, 3], np.array([[1.0, 0, 0]])
            Q, R = np.diag(q_arr) * self.Ts, np.array([[r_val]])
            try:  # P: the steady-state prior covariance; K = P H' (H P H' + R)^-1
                P = solve_discrete_are(F.T, H.T, Q, R)
            except (np.linalg.LinAlgError, ValueError) as exc:
                P, why = None, str(exc)
            K = None if P is None else (P @ H.T / (H @ P @ H.T + R)).ravel()
            if K is not None and not np.all(np.isfinite(K)):
                K, why = None, "the Riccati solution is not finite"
            if K is not None:
                # the estimation error e(k+1) = F (I - K H) e(k) must decay; with no noise on the
                # disturbance state its gain is 0 and f is never corrected (spectral radius 1)
                rho = float(np.max(np.abs(np.linalg.eigvals(F @ (np.eye(3) - np.outer(K, H))))))
                why = f"the steady-state filter's error dynamics have spectral radius {rho:.6g}"
                K = K if rho < 1.0 - 1e-12 else None
            if K is None:
                raise InputError("q_process", q_arr.tolist(),
                                 "process noise that makes the steady-state filter converge, e.g. a positive "
                                 f"variance of the disturbance random walk ({why})")
            self.F.append(F)
            self.G.append(G)
            self.K.append(K)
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
