"""ESO, Kalman disturbance observer and ADRC."""

import numpy as np
import pytest
from helpers import robot

from symctl import errors
from symctl.control import Controller
from symctl.control.adrc import ADRC, PDAcceleration
from symctl.observe import KalmanDisturbanceObserver, LinearESO, NonlinearESO
from symctl.sim import InputDisturbance, Scenario, simulate
from symctl.stability import check_eso
from symctl.traj import point_to_point


def _double_integrator(obs, f, b0, Ts, K=3000, u=lambda k: np.sin(0.01 * k)):
    """Simulate x'' = f + b0 u exactly (ZOH) and run the observer on it; returns the x3 estimates."""
    q, v = 0.0, 0.0
    obs.reset(1, [q])
    est = []
    for k in range(K):
        uk = u(k)
        est.append(obs.x_hat[0, 0].copy())
        obs.update(np.array([[q]]), np.array([[uk]]))
        a = f + b0 * uk
        q, v = q + Ts * v + 0.5 * Ts**2 * a, v + Ts * a
    return np.array(est)


@pytest.mark.parametrize("make, tol", [(lambda: LinearESO(40.0, 2.0, 1e-3), 1e-9),
                                       (lambda: KalmanDisturbanceObserver(2.0, 1e-3), 1e-9),
                                       # ZOH of the observer holds y over the sample: O(w0 Ts) bias on a ramping y
                                       (lambda: LinearESO(40.0, 2.0, 1e-3, "zoh"), 0.025 * 3.0)])
def test_observer_converges_to_a_known_constant_disturbance(make, tol):
    est = _double_integrator(make(), f=-3.0, b0=2.0, Ts=1e-3, u=lambda k: 0.0)
    assert abs(est[-1, 2] - (-3.0)) < tol


def test_kalman_observer_is_unbiased_with_a_varying_input_and_euler_eso_nearly():
    kf = _double_integrator(KalmanDisturbanceObserver(2.0, 1e-3), f=-3.0, b0=2.0, Ts=1e-3, K=6000)
    eso = _double_integrator(LinearESO(40.0, 2.0, 1e-3), f=-3.0, b0=2.0, Ts=1e-3, K=6000)
    assert abs(kf[-1, 2] + 3.0) < 1e-6 and abs(eso[-1, 2] + 3.0) < 0.01


def test_euler_eso_diverges_beyond_the_checker_bound_and_converges_below():
    Ts = 0.01
    ok = _double_integrator(LinearESO(0.9 * 2 / Ts, 1.0, Ts), f=1.0, b0=1.0, Ts=Ts, K=400, u=lambda k: 0.0)
    bad = _double_integrator(LinearESO(1.1 * 2 / Ts, 1.0, Ts), f=1.0, b0=1.0, Ts=Ts, K=400, u=lambda k: 0.0)
    assert check_eso(3, w0=0.9 * 2 / Ts, Ts=Ts).discrete_stable == True
    assert check_eso(3, w0=1.1 * 2 / Ts, Ts=Ts).discrete_stable == False
    assert abs(ok[-1, 2] - 1.0) < 1e-6
    assert np.abs(bad[-1]).max() > 1e6


class _Torque(Controller):
    """The bare inner PD as a torque controller (same gains, scaled by 1 / b0)."""

    def __init__(self, inner, b0):
        super().__init__(inner.n)
        self.inner, self.b0 = inner, b0

    def reset(self, runs):
        self.inner.reset(runs)

    def step(self, k, y, dy, reference):
        return self.inner.step(k, y, dy, reference) / self.b0


def test_adrc_rejects_a_step_disturbance_better_than_the_bare_inner_controller():
    r = robot("planar2dof")
    Ts = 1e-3
    ref = point_to_point([0, 0], [0.5, 0.3], 1.0, Ts, hold=2.0)
    b0 = 1 / np.diag(np.array(r.mass_matrix([0.25, 0.15])))
    scen = Scenario(InputDisturbance([1.0, 0.5], "step", (1.5, 3.0)))
    bare = simulate(r, _Torque(PDAcceleration(2, 400.0, 40.0), b0), ref, scenario=scen)
    adrc = simulate(r, ADRC(PDAcceleration(2, 400.0, 40.0), LinearESO([80.0, 80.0], b0, Ts)), ref, scenario=scen)
    k = (ref.t > 2.5) & (ref.t < 3.0)
    assert np.abs(adrc.error[0][k]).max() < 0.05 * np.abs(bare.error[0][k]).max()


def test_nonlinear_eso_runs_and_estimates_a_constant_disturbance():
    nl = _double_integrator(NonlinearESO(40.0, 2.0, 1e-3, alpha=(1.0, 1.0, 1.0)), f=-3.0, b0=2.0, Ts=1e-3)
    lin = _double_integrator(LinearESO(40.0, 2.0, 1e-3), f=-3.0, b0=2.0, Ts=1e-3)
    assert np.allclose(nl, lin, rtol=1e-12, atol=1e-12)  # alpha = 1: fal(e) = e, the linear ESO


@pytest.mark.parametrize("kw, field", [({"w0": 0.0}, "w0"), ({"w0": 10.0, "b0": -1.0}, "b0"),
                                       ({"w0": 10.0, "Ts": 0.0}, "Ts")])
def test_bad_observer_parameters(kw, field):
    args = {"w0": 10.0, "b0": 1.0, "Ts": 0.01, **kw}
    with pytest.raises(errors.InputError) as raised:
        LinearESO(args["w0"], args["b0"], args["Ts"])
    assert raised.value.field == field


def test_observer_order_must_match_the_plant():
    with pytest.raises(errors.ShapeError) as raised:
        ADRC(PDAcceleration(2, 1.0, 1.0), LinearESO([10.0, 10.0, 10.0], 1.0, 0.01))
    assert raised.value.field == "observer"
    assert raised.value.value == "3 joints"


class _ConstTorque(Controller):
    def __init__(self, n, tau):
        super().__init__(n)
        self.tau = np.asarray(tau, float)

    def step(self, k, y, dy, reference):
        return np.broadcast_to(self.tau, y.shape).copy()


@pytest.mark.parametrize("law, expect", [("torque", lambda tau, x3, b0: tau - x3 / b0),
                                         ("torque-literal", lambda tau, x3, b0: (tau - x3) / b0)])
def test_adrc_torque_laws_are_the_documented_readings(law, expect):
    """u of the two readings of eq. 3.18 with a torque inner controller, at a known ESO state."""
    b0 = np.array([0.5, 4.0])
    eso = LinearESO([20.0, 30.0], b0, 0.01)
    adrc = ADRC(_ConstTorque(2, [1.5, -0.7]), eso, inner_output=law, velocity="measured")
    ref = point_to_point([0.0, 0.0], [0.1, 0.1], 0.2, 0.01)
    adrc.reset(3)
    for k in range(4):  # measurements that move the ESO state
        y = np.full((3, 2), 0.01 * k)
        adrc.step(k, y, y, ref)
    x3 = eso.x_hat[..., 2].copy()
    u = adrc.step(4, y, y, ref)
    assert np.any(x3 != 0) and np.allclose(u, expect(np.array([1.5, -0.7]), x3, b0), rtol=1e-14)


class _OffsetRecorder(_ConstTorque):
    """A torque controller that takes an NNMPC's output_offset, recording what it received."""

    class problem:
        Nh = 4

    def __init__(self, n, tau):
        super().__init__(n, tau)
        self.output_offset, self.seen = None, []

    def step(self, k, y, dy, reference):
        self.seen.append(None if self.output_offset is None else self.output_offset.copy())
        self.output_offset = None
        return super().step(k, y, dy, reference)


def test_algorithm_2_puts_the_estimate_in_the_prediction_and_applies_u_unchanged():
    eso = LinearESO([20.0, 30.0], np.array([0.5, 4.0]), 0.01)
    inner = _OffsetRecorder(2, [1.5, -0.7])
    adrc = ADRC(inner, eso, inner_output="prediction", velocity="measured")
    ref = point_to_point([0.0, 0.0], [0.1, 0.1], 0.2, 0.01)
    adrc.reset(3)
    for k in range(4):
        y = np.full((3, 2), 0.01 * k)
        adrc.step(k, y, y, ref)
    x3 = eso.x_hat[..., 2].copy()
    u = adrc.step(4, y, y, ref)
    i = np.arange(1, 5) * 0.01
    want = x3[:, None, :] * (i**2 / 2)[None, :, None]   # x3 held over the horizon: x3 (i Ts)^2 / 2
    assert bool(np.any(x3 != 0))
    assert np.allclose(inner.seen[-1], want, rtol=1e-14, atol=0)
    assert np.array_equal(u, np.broadcast_to([1.5, -0.7], (3, 2)))


def test_algorithm_2_needs_an_inner_controller_with_a_prediction():
    with pytest.raises(errors.InputError) as exc:
        ADRC(_ConstTorque(2, [0.0, 0.0]), LinearESO([20.0, 30.0], 1.0, 0.01), inner_output="prediction")
    assert exc.value.field == "inner"
    assert exc.value.value == "_ConstTorque"


def test_an_nnmpc_output_offset_shifts_its_reference_window(monkeypatch):
    """e = r - (y_hat + d): the offset d reaches the problem as the reference r - d, for one step."""
    from symctl.control.nnmpc import NNMPC

    got = []
    nn = NNMPC.__new__(NNMPC)

    class Stop(Exception):
        pass

    class P:
        Nh = 3

        def pack(self, u_hist, y_hist, ref, *a):
            got.append(np.array(ref))
            raise Stop

    nn.settings, nn.problem, nn.n, nn.output_bounds = type("S", (), {"prescribed": False})(), P(), 2, None
    nn.y_hist, nn.u_hist, nn.predictor = None, np.zeros((2, 2, 2)), type("Pr", (), {"n_y": 1})()
    ref = point_to_point([0.0, 0.0], [0.1, 0.2], 0.2, 0.01)
    d = np.arange(12, dtype=float).reshape(2, 3, 2)
    nn.output_offset = d
    with pytest.raises(Stop):
        nn.step(0, np.zeros((2, 2)), np.zeros((2, 2)), ref)
    assert np.allclose(got[0], ref.window(0, 3)[None] - d, rtol=0, atol=0)
    assert nn.output_offset == None


# --- fal and the nonlinear ESO with alpha < 1 (issue 10) ---------------------------------------

@pytest.mark.parametrize("e, alpha, d, expected", [
    (0.5, 0.5, 0.1, 0.5 ** 0.5),             # outside |e| <= d: |e|^alpha sgn(e)
    (-0.5, 0.25, 0.1, -(0.5 ** 0.25)),
    (2.0, 0.5, 0.1, 2.0 ** 0.5),
    (0.05, 0.5, 0.1, 0.05 / 0.1 ** 0.5),      # inside: e / d^(1 - alpha)
    (-0.02, 0.25, 0.1, -0.02 / 0.1 ** 0.75),
    (0.1, 0.5, 0.1, 0.1 / 0.1 ** 0.5),        # the boundary |e| = d belongs to the linear zone ...
    (0.0, 0.5, 0.1, 0.0),
])
def test_fal_in_both_zones_against_its_definition(e, alpha, d, expected):
    from symctl.observe.eso import fal
    assert float(fal(e, alpha, d)) == pytest.approx(expected, rel=1e-14, abs=1e-300)


def test_fal_is_continuous_at_the_zone_boundary():
    from symctl.observe.eso import fal
    d = 0.1
    # ... and both formulas agree there: d^alpha = d / d^(1 - alpha)
    assert abs(float(fal(d * (1 + 1e-12), 0.5, d)) - float(fal(d, 0.5, d))) < 1e-12


def test_nonlinear_eso_with_alpha_below_one_converges_to_the_disturbance():
    # alpha = (1, 0.5, 0.25), the default: the observer is not the linear one but still converges
    nl = _double_integrator(NonlinearESO(40.0, 2.0, 1e-3), f=-3.0, b0=2.0, Ts=1e-3, K=8000, u=lambda k: 0.0)
    lin = _double_integrator(LinearESO(40.0, 2.0, 1e-3), f=-3.0, b0=2.0, Ts=1e-3, K=8000, u=lambda k: 0.0)
    differs = np.abs(nl[:2000, 2] - lin[:2000, 2]).max()
    assert abs(nl[-1, 2] + 3.0) < 1e-3 and differs > 0.1


def test_nonlinear_eso_update_is_the_euler_step_of_its_equations():
    # x1' = x2 + d1 fal(e, a1, d), x2' = x3 + d2 fal(e, a2, d) + b0 u, x3' = d3 fal(e, a3, d), e = y - x1
    from symctl.observe.eso import fal
    w0, b0, Ts, a, d = 30.0, 2.0, 1e-3, (1.0, 0.5, 0.25), 0.01
    obs = NonlinearESO(w0, b0, Ts, alpha=a, d=d)
    obs.reset(1, [0.2])
    x = np.array([0.2, 0.0, 0.0])
    delta = [3 * w0, 3 * w0 ** 2, w0 ** 3]
    for y, u in [(0.25, 1.0), (0.3, -0.5), (0.1, 0.2)]:
        got = obs.update(np.array([[y]]), np.array([[u]]))[0, 0]
        e = y - x[0]
        g = [delta[i] * float(fal(e, a[i], d)) for i in range(3)]
        x = x + Ts * np.array([x[1] + g[0], x[2] + g[1] + b0 * u, g[2]])
        assert np.allclose(got, x, rtol=1e-13, atol=1e-13)


def test_zoh_eso_update_equals_scipy_discretisation_of_the_observer():
    # x' = (A - L C) x + [0, b0, 0]' u + L y, L = (3 w0, 3 w0^2, w0^3) (eq. 3.33), ZOH of (u, y)
    from scipy.signal import cont2discrete
    w0, b0, Ts = 25.0, 1.7, 0.01
    L = np.array([3 * w0, 3 * w0 ** 2, w0 ** 3])
    A = np.array([[0.0, 1, 0], [0, 0, 1], [0, 0, 0]]) - np.outer(L, [1.0, 0, 0])
    B = np.column_stack([[0.0, b0, 0.0], L])
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(3), np.zeros((3, 2))), Ts, method="zoh")
    obs = LinearESO(w0, b0, Ts, "zoh")
    obs.reset(1, [0.1])
    x = np.array([0.1, 0.0, 0.0])
    for y, u in [(0.12, 0.5), (0.15, -1.0), (0.13, 2.0)]:
        got = obs.update(np.array([[y]]), np.array([[u]]))[0, 0]
        x = Ad @ x + Bd @ np.array([u, y])
        assert np.allclose(got, x, rtol=1e-10, atol=1e-12)


def test_bandwidths_below_one_are_valid():
    assert LinearESO(0.5, 1.0, 0.01).w0.tolist() == [0.5]


@pytest.mark.parametrize("kw, message", [
    ({"w0": -1.0}, r"^w0: got \[-1.0\], expected positive observer bandwidths \(rad/s\)$"),
    ({"b0": 0.0}, r"^b0: got \[0.0\], expected positive input gains$"),
    ({"Ts": np.nan}, r"^Ts: got nan, expected a positive sampling time in seconds$"),
    ({"discretization": "tustin"}, r"^discretization: got 'tustin', expected 'euler' or 'zoh'$"),
    ({"w0": [[10.0], [20.0]], "discretization": "zoh"},
     r"^w0: got \(2, 1\), expected \(n,\) bandwidths for the ZOH observer \(per-run gains: euler\)$"),
])
def test_eso_parameter_messages(kw, message):
    args = {"w0": 10.0, "b0": 1.0, "Ts": 0.01, "discretization": "euler", **kw}
    with pytest.raises(errors.InputError, match=message):
        LinearESO(args["w0"], args["b0"], args["Ts"], args["discretization"])


def test_per_run_bandwidths_are_accepted_by_the_euler_observer():
    obs = LinearESO([[10.0], [20.0]], 1.0, 0.01)
    obs.reset(2, [0.0])
    x = obs.update(np.array([[1.0], [1.0]]), np.array([[0.0], [0.0]]))
    # first Euler step from 0 with e = 1: x1 = Ts 3 w0, x2 = Ts 3 w0^2, x3 = Ts w0^3 per run
    assert np.allclose(x[:, 0], [[0.3, 3.0, 10.0], [0.6, 12.0, 80.0]], rtol=1e-14)


def test_eso_describe_is_the_result_files_record():
    d = LinearESO([10.0, 20.0], [1.0, 2.0], 0.01, "zoh").describe()
    assert d == {"type": "LinearESO", "w0": [10.0, 20.0], "b0": [1.0, 2.0], "Ts": 0.01, "discretization": "zoh"}


def test_per_run_bandwidths_must_match_the_number_of_runs():
    obs = LinearESO([[10.0], [20.0]], 1.0, 0.01)
    with pytest.raises(errors.InputError) as raised:
        obs.reset(3, [0.0])
    assert raised.value.field == "w0"
    assert raised.value.value == (2, 1)
    assert "(3, 1) per-run bandwidths for 3 runs" in raised.value.expected


@pytest.mark.parametrize("alpha", [(1.0, 0.5), (1.0, 0.5, 0.0), (1.0, 0.5, 1.5), (1.0, 0.5, 0.25, 0.1)])
def test_nonlinear_eso_exponents_are_three_in_0_1(alpha):
    with pytest.raises(errors.InputError) as raised:
        NonlinearESO(10.0, 1.0, 0.01, alpha=alpha)
    assert raised.value.field == "alpha"
    assert "three exponents in (0, 1]" in raised.value.expected


@pytest.mark.parametrize("d", [0.0, -0.1])
def test_nonlinear_eso_linear_zone_width_is_positive(d):
    with pytest.raises(errors.InputError) as raised:
        NonlinearESO(10.0, 1.0, 0.01, d=d)
    assert raised.value.field == "d"
    assert "a positive linear-zone width" in raised.value.expected


def test_nonlinear_eso_with_per_run_bandwidths_matches_single_runs():
    a = NonlinearESO([[10.0], [30.0]], 1.0, 0.01)
    a.reset(2, [0.0])
    singles = []
    for w in (10.0, 30.0):
        s = NonlinearESO(w, 1.0, 0.01)
        s.reset(1, [0.0])
        singles.append(s)
    for y, u in [(0.2, 1.0), (0.5, -1.0), (0.1, 0.3)]:
        xa = a.update(np.array([[y], [y]]), np.array([[u], [u]]))
        xs = [s.update(np.array([[y]]), np.array([[u]]))[0] for s in singles]
    assert np.allclose(xa, np.stack(xs), rtol=1e-14)


def test_adrc_clips_its_command_at_the_limit_and_feeds_the_clipped_one_to_the_eso():
    b0 = np.array([0.5, 4.0])
    eso, free_eso = LinearESO([20.0, 30.0], b0, 0.01), LinearESO([20.0, 30.0], b0, 0.01)
    lim = np.array([1.0, 0.1])
    adrc = ADRC(_ConstTorque(2, [1.5, -0.7]), eso, inner_output="torque", velocity="measured", u_limit=lim)
    free = ADRC(_ConstTorque(2, [1.5, -0.7]), free_eso, inner_output="torque", velocity="measured")
    ref = point_to_point([0.0, 0.0], [0.1, 0.1], 0.2, 0.01)
    adrc.reset(1)
    free.reset(1)
    y = np.zeros((1, 2))
    u, uf = adrc.step(0, y, y, ref), free.step(0, y, y, ref)
    # the free command is (1.5, -0.7) (x3 = 0 at the start); the limited one is clipped to (1.0, -0.1),
    # and the ESO was updated with what the plant applies
    ref_eso = LinearESO([20.0, 30.0], b0, 0.01)
    ref_eso.reset(1, y)
    ref_eso.update(y, np.clip(uf, -lim, lim))
    assert uf.tolist() == [[1.5, -0.7]]
    assert u.tolist() == [[1.0, -0.1]]
    assert np.allclose(eso.x_hat, ref_eso.x_hat, rtol=0, atol=0)


_OBSERVERS = {"LinearESO": lambda Ts: LinearESO(10.0, 1.0, Ts), "NonlinearESO": lambda Ts: NonlinearESO(10.0, 1.0, Ts),
              "Kalman": lambda Ts: KalmanDisturbanceObserver(1.0, Ts)}


@pytest.mark.parametrize("kind", sorted(_OBSERVERS))
@pytest.mark.parametrize("Ts", [np.int64(1), np.float32(0.01), 0.01])
def test_an_observer_takes_any_real_sampling_time(kind, Ts):
    assert _OBSERVERS[kind](Ts).Ts == float(Ts)


@pytest.mark.parametrize("kind", sorted(_OBSERVERS))
@pytest.mark.parametrize("Ts", [True, np.True_, "0.01", None, 1j])
def test_an_observer_refuses_a_bool_string_or_none_sampling_time(kind, Ts):
    with pytest.raises(errors.InputError) as exc:
        _OBSERVERS[kind](Ts)
    assert exc.value.field == "Ts"


def test_the_zoh_matrices_are_copies_and_an_euler_observer_has_none():
    eso = LinearESO([30.0, 40.0], 2.0, 0.01, "zoh")
    Phi, Gu, Gy = eso.zoh_matrices
    Phi[0, 0, 0] = 99.0
    with pytest.raises(errors.InputError) as exc:
        LinearESO([30.0], 2.0, 0.01).zoh_matrices
    assert Phi.shape == (2, 3, 3)
    assert Gu.shape == (2, 3)
    assert Gy.shape == (2, 3)
    assert eso.zoh_matrices[0][0, 0, 0] != 99.0
    assert exc.value.field == "discretization"
