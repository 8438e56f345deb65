"""Prescribed performance functions and the transformed error (thesis section 4.2).

``eta(t) = (eta_0 - eta_inf) exp(-gamma t) + eta_inf`` (eq. 4.1) bounds the error,
``-eta < e < eta`` (eq. 4.2), and the transformed error is
``eps = S^-1(e / eta) = 1/2 ln((1 + e/eta) / (1 - e/eta)) = atanh(e / eta)`` (eq. 4.6-4.7, 4.9).

At the funnel boundary |e| >= eta the transform is undefined.  symctl's choice (documented, and
counted): inside the cost the ratio is clipped to +-(1 - margin) and the excess
``(|e/eta| - (1 - margin))^2`` is penalised with weight ``penalty``, so the cost stays finite and
pushes predictions back inside; every predicted and every measured violation is counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symctl.errors import InputError

__all__ = ["PPF", "THESIS_4_10", "transformed_error", "inverse_transform"]


@dataclass(frozen=True)
class PPF:
    """Per-joint funnel eta_j(t) = (eta0_j - etainf_j) exp(-gamma_j t) + etainf_j (eq. 4.1)."""

    eta0: tuple
    eta_inf: tuple
    gamma: tuple

    def __post_init__(self):
        e0, ei, g = (np.atleast_1d(np.asarray(v, float)) for v in (self.eta0, self.eta_inf, self.gamma))
        if not (e0.shape == ei.shape == g.shape):
            raise InputError("PPF", (e0.shape, ei.shape, g.shape), "eta0, eta_inf, gamma of equal length")
        if np.any(ei <= 0):
            raise InputError("PPF.eta_inf", ei.tolist(), "positive steady-state bounds")
        if np.any(e0 <= ei):
            raise InputError("PPF.eta0", e0.tolist(), f"eta0 > eta_inf = {ei.tolist()} per joint")
        if np.any(g <= 0):
            raise InputError("PPF.gamma", g.tolist(), "positive convergence rates")

    @property
    def n(self) -> int:
        return np.atleast_1d(self.eta0).size

    def __call__(self, t) -> np.ndarray:
        """eta at times t (...,) -> (..., n)."""
        t = np.asarray(t, float)[..., None]
        e0, ei, g = (np.atleast_1d(np.asarray(v, float)) for v in (self.eta0, self.eta_inf, self.gamma))
        return (e0 - ei) * np.exp(-g * t) + ei


#: Eq. (4.10): eta_1 = exp(-t/5) + 0.1, eta_2 = exp(-t/4) + 0.15, eta_3 = 1.2 exp(-t/5) + 0.2,
#: eta_4 = exp(-t/6) + 0.15 (t = k Ts)
THESIS_4_10 = PPF(eta0=(1.1, 1.15, 1.4, 1.15), eta_inf=(0.1, 0.15, 0.2, 0.15), gamma=(0.2, 0.25, 0.2, 1 / 6))


def transformed_error(e, eta):
    """eps = atanh(e / eta) (eq. 4.7); NaN-free only strictly inside the funnel."""
    x = np.asarray(e, float) / np.asarray(eta, float)
    if np.any(np.abs(x) >= 1):
        raise InputError("e / eta", float(np.max(np.abs(x))), "|e| < eta (inside the prescribed funnel)")
    return np.arctanh(x)


def inverse_transform(eps, eta):
    """e = eta tanh(eps) (eq. 4.5-4.6)."""
    return np.asarray(eta, float) * np.tanh(np.asarray(eps, float))
