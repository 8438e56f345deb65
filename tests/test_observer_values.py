"""Observers against independent references (issue 10): the Kalman observer's steady-state gain
against scipy's discrete algebraic Riccati solution, its ZOH model written out, reset states,
and the nonlinear ESO with per-run bandwidths against one observer per run."""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from symctl.observe import KalmanDisturbanceObserver, NonlinearESO


@pytest.mark.parametrize("b0, Ts, q, r", [(2.0, 0.01, (1e-8, 1e-6, 1.0), 1e-6), (0.5, 0.02, (0.0, 1e-4, 10.0), 1e-4)])
def test_kalman_gain_is_the_dare_steady_state_gain_of_the_zoh_model(b0, Ts, q, r):
    """x = (q, dq, f): F = expm(A Ts) with A = [[0,1,0],[0,0,1],[0,0,0]], G = (b0 Ts^2/2, b0 Ts, 0);
    Q = diag(q) Ts, R = r; the prior covariance P solves the DARE and K = P H' / (H P H' + R)."""
    obs = KalmanDisturbanceObserver([b0], Ts, q_process=q, r_meas=r)
    F = np.array([[1, Ts, Ts**2 / 2], [0, 1, Ts], [0, 0, 1.0]])
    G = np.array([b0 * Ts**2 / 2, b0 * Ts, 0.0])
    H = np.array([[1.0, 0, 0]])
    P = solve_discrete_are(F.T, H.T, np.diag(q) * Ts, np.array([[r]]))
    K = (P @ H.T / (H @ P @ H.T + r)).ravel()
    assert float(np.abs(obs.F[0] - F).max()) < 1e-14
    assert float(np.abs(obs.G[0] - G).max()) < 1e-15
    assert float(np.abs(obs.K[0] - K).max() / np.abs(K).max()) < 1e-8


@pytest.mark.parametrize("b0, Ts, q, r", [(2.0, 0.01, (1e-8, 1e-6, 1.0), 1e-6), (0.5, 0.02, (0.0, 1e-4, 10.0), 1e-4)])
def test_kalman_gain_is_where_filterpys_recursion_converges(b0, Ts, q, r):
    """The Kalman filter's own recursion (filterpy's predict / update), iterated to convergence."""
    from filterpy.kalman import KalmanFilter

    obs = KalmanDisturbanceObserver([b0], Ts, q_process=q, r_meas=r)
    kf = KalmanFilter(dim_x=3, dim_z=1, dim_u=1)
    kf.F = np.array([[1, Ts, Ts**2 / 2], [0, 1, Ts], [0, 0, 1.0]])
    kf.B = np.array([[b0 * Ts**2 / 2], [b0 * Ts], [0.0]])
    kf.H, kf.Q, kf.R = np.array([[1.0, 0, 0]]), np.diag(q) * Ts, np.array([[r]])
    for _ in range(3000):
        kf.predict(u=np.zeros((1, 1)))
        kf.update(np.zeros((1, 1)))
    assert float(np.abs(obs.K[0] - kf.K[:, 0]).max() / np.abs(kf.K).max()) < 1e-8


@pytest.mark.parametrize("q", [(1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)])
def test_kalman_refuses_noise_that_never_corrects_the_disturbance(q):
    """Without noise on the disturbance state its steady-state gain is 0: f would never be estimated."""
    from symctl.errors import InputError

    with pytest.raises(InputError) as raised:
        KalmanDisturbanceObserver([1.0], 0.01, q_process=q)
    assert raised.value.field == "q_process"


@pytest.mark.parametrize("dare, why", [("raise", "(no solution here)"), ("nan", "(the Riccati solution is not finite)")])
def test_kalman_names_a_riccati_equation_without_a_usable_solution(monkeypatch, dare, why):
    import scipy.linalg

    from symctl.errors import InputError

    def fake(*args):
        if dare == "raise":
            raise np.linalg.LinAlgError("no solution here")
        return np.full((3, 3), np.nan)

    monkeypatch.setattr(scipy.linalg, "solve_discrete_are", fake)
    with pytest.raises(InputError) as raised:
        KalmanDisturbanceObserver([1.0], 0.01)
    assert raised.value.field == "q_process"
    assert raised.value.value == [1e-08, 1e-06, 1.0]
    assert why in raised.value.expected


def test_kalman_reset_puts_the_measurement_in_the_position_and_zeros_elsewhere():
    obs = KalmanDisturbanceObserver([1.0, 2.0], 0.01)
    obs.reset(3, np.array([0.5, -0.25]))
    assert obs.x_hat.shape == (3, 2, 3)
    assert obs.x_hat[:, :, 0].tolist() == [[0.5, -0.25]] * 3
    assert float(np.abs(obs.x_hat[:, :, 1:]).max()) == 0.0


def test_kalman_update_is_the_fixed_gain_filter_written_out():
    obs = KalmanDisturbanceObserver([2.0], 0.01)
    obs.reset(1, [0.1])
    x0 = obs.x_hat[0, 0].copy()
    y, u = 0.13, 0.7
    xp = x0 + obs.K[0] * (y - x0[0])
    want = obs.F[0] @ xp + obs.G[0] * u
    got = obs.update(np.array([[y]]), np.array([[u]]))[0, 0]
    assert float(np.abs(got - want).max()) < 1e-15
    assert float(obs.disturbance[0, 0]) == float(want[2])


def test_nonlinear_eso_with_per_run_bandwidths_equals_one_observer_per_run():
    rng = np.random.default_rng(3)
    W = np.array([[20.0, 30.0], [45.0, 15.0], [60.0, 25.0]])
    b0, Ts = [2.0, 0.5], 0.005
    batch = NonlinearESO(W, b0, Ts, alpha=(1.0, 0.6, 0.3), d=0.02)
    singles = [NonlinearESO(W[r], b0, Ts, alpha=(1.0, 0.6, 0.3), d=0.02) for r in range(3)]
    y0 = np.array([0.1, -0.2])
    batch.reset(3, y0)
    for s in singles:
        s.reset(1, y0)
    for _ in range(40):
        y = y0 + rng.normal(scale=0.05, size=(3, 2))
        u = rng.normal(size=(3, 2))
        xb = batch.update(y, u).copy()
        xs = np.concatenate([s.update(y[r:r + 1], u[r:r + 1]) for r, s in enumerate(singles)])
    assert xb.shape == (3, 2, 3)
    assert batch.disturbance.shape == (3, 2)
    assert float(np.abs(xb - xs).max()) < 1e-12
