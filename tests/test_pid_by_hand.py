"""The discrete PID against its equations written out joint by joint and run by run (issue 10):
e_k = r_k - y_k, u = Kp e + Ki I + Kd (e_k - e_{k-1}) / Ts (de = 0 at the first sample),
saturation at u_limit, conditional integration (I frozen while saturated in the error's
direction) or plain integration without anti-windup; per-run gains."""

import numpy as np
import pytest

from symctl.control import PID
from symctl.traj import Reference


def _by_hand(kp, ki, kd, Ts, lim, aw, r, y):
    K, B, n = y.shape
    I = np.zeros((B, n))
    e_prev = [[None] * n for _ in range(B)]
    out = np.zeros((K, B, n))
    for k in range(K):
        for b in range(B):
            for j in range(n):
                e = r[k, j] - y[k, b, j]
                de = 0.0 if e_prev[b][j] is None else (e - e_prev[b][j]) / Ts
                e_prev[b][j] = e
                u = kp[b][j] * e + ki[b][j] * I[b, j] + kd[b][j] * de
                if lim is None:
                    I[b, j] += Ts * e
                else:
                    sat = abs(u) >= lim[j]
                    u = min(max(u, -lim[j]), lim[j])
                    if not (aw and sat and np.sign(e) == np.sign(u)):
                        I[b, j] += Ts * e
                out[k, b, j] = u
    return out


@pytest.mark.parametrize("lim, aw", [(None, True), ([2.0, 1.5], True), ([2.0, 1.5], False)])
def test_pid_equals_its_equations_over_twenty_steps(lim, aw):
    rng = np.random.default_rng(11)
    K, B, n, Ts = 20, 3, 2, 0.05
    kp = rng.uniform(1, 20, (B, n))
    ki, kd = rng.uniform(0, 30, (B, n)), rng.uniform(0, 0.5, (B, n))
    t = np.arange(K) * Ts
    r = np.stack([np.sin(t), 0.5 * np.cos(2 * t)], axis=1)
    y = r[:, None, :] + rng.normal(scale=0.3, size=(K, B, n))
    ref = Reference(t, r, np.zeros_like(r), np.zeros_like(r))
    pid = PID(n, kp, ki, kd, Ts, u_limit=lim, anti_windup=aw)
    pid.reset(B)
    got = np.stack([pid.step(k, y[k], np.zeros((B, n)), ref) for k in range(K)])
    want = _by_hand(kp.tolist(), ki.tolist(), kd.tolist(), Ts, lim, aw, r, y)
    saturated = 0 if lim is None else int(np.sum(np.abs(want) >= np.asarray(lim) - 1e-12))
    assert (float(np.abs(got - want).max()) < 1e-12, saturated > 0 or lim is None) == (True, True)


def test_pid_description():
    assert PID(2, [1.0, 2.0], 0.5, [0.1, 0.2], 0.01, anti_windup=False).describe() == \
        {"name": "PID", "kp": [1.0, 2.0], "ki": 0.5, "kd": [0.1, 0.2], "Ts": 0.01, "anti_windup": False}
