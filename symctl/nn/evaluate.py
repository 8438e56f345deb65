"""h-step-ahead recursive prediction quality (thesis Table 2.2): RMSE and R^2 per output."""

from __future__ import annotations

import numpy as np

__all__ = ["h_step_metrics"]


def h_step_metrics(predictor, U, Y, horizons=(1, 2, 3, 4, 6, 8, 10, 15)) -> dict:
    """For each h: RMSE and R^2 of y_hat(k+h | k) (predictions fed back) over all test starts k.

    U, Y: (R, K, n) held-out runs.  Returns {h: {"rmse": (n,), "r2": (n,)}}.
    """
    nu, ny = predictor.n_u, predictor.n_y
    H = max(horizons)
    lag = max(nu, ny)
    out = {}
    preds, truth = [], []
    for u, y in zip(U, Y):
        K = len(y)
        ks = np.arange(lag + 1, K - H)
        u_hist = np.stack([u[ks - 1 - d] for d in range(nu + 1)], axis=-1)  # u(k-1), u(k-2), ...
        y_hist = np.stack([y[ks - d] for d in range(ny + 1)], axis=-1)
        u_fut = np.stack([u[ks + i] for i in range(H)], axis=1)
        preds.append(predictor.rollout(u_hist, y_hist, u_fut))
        truth.append(np.stack([y[ks + 1 + i] for i in range(H)], axis=1))
    P, T = np.concatenate(preds), np.concatenate(truth)
    for h in horizons:
        e = T[:, h - 1] - P[:, h - 1]
        rmse = np.sqrt(np.mean(e**2, axis=0))
        r2 = 1 - np.sum(e**2, axis=0) / np.sum((T[:, h - 1] - T[:, h - 1].mean(0)) ** 2, axis=0)
        out[h] = {"rmse": rmse, "r2": r2}
    return out
