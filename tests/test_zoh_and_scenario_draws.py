"""ZOH discretisation against scipy, and the distribution of every scenario draw (issue 10)."""

import numpy as np
import pytest

from symctl.sim import MeasurementNoise, ParameterUncertainty, PayloadChange, Scenario
from symctl.symbolic.linearize import zoh


@pytest.mark.parametrize("seed", range(5))
def test_zoh_equals_scipy_cont2discrete(seed):
    rng = np.random.default_rng(seed)
    nx, nu = int(rng.integers(1, 6)), int(rng.integers(1, 3))
    A, B = rng.normal(size=(nx, nx)), rng.normal(size=(nx, nu))
    Ts = float(rng.uniform(1e-3, 0.2))
    Ad, Bd = zoh(A, B, Ts)
    from scipy.signal import cont2discrete  # (here: scipy.signal costs ~1 s to import at collection)

    Ad_ref, Bd_ref, *_ = cont2discrete((A, B, np.eye(nx), np.zeros((nx, nu))), Ts, method="zoh")
    assert np.allclose(Ad, Ad_ref, rtol=1e-12, atol=1e-13) and np.allclose(Bd, Bd_ref, rtol=1e-12, atol=1e-13)


def _prepare(scen, runs=20000, n=3, seed=0, limits=(10.0, 5.0, 2.0)):
    return scen.prepare(runs, n, 0.01, np.array(limits), np.array([0.0, 1.0, 1.0, 1.0]), seed)


def test_parameter_uncertainty_is_uniform_on_its_interval():
    spread = 0.2
    p = _prepare(Scenario(ParameterUncertainty(spread=spread)))
    s = p[:, 1:]
    # U(1 - s, 1 + s): mean 1, variance (2 s)^2 / 12, inside the interval, every quarter equally full
    quarters = np.histogram(s, bins=4, range=(1 - spread, 1 + spread))[0] / s.size
    assert abs(s.mean() - 1) < 3e-3
    assert abs(s.var() - (2 * spread) ** 2 / 12) < 3e-4
    assert s.min() >= 1 - spread and s.max() <= 1 + spread
    assert np.allclose(quarters, 0.25, atol=0.01)
    assert np.allclose(p[:, 0], 0.0)


def test_parameter_uncertainty_depends_on_the_seed_only():
    a = _prepare(Scenario(ParameterUncertainty(0.1)), runs=50, seed=1)
    b = _prepare(Scenario(ParameterUncertainty(0.1)), runs=50, seed=1)
    c = _prepare(Scenario(ParameterUncertainty(0.1)), runs=50, seed=2)
    assert np.array_equal(a, b) and not np.allclose(a, c)


def test_payload_change_sets_the_first_parameter_per_run():
    p = _prepare(Scenario(PayloadChange([0.1, 0.2, 0.3])), runs=3)
    assert np.allclose(p[:, 0], [0.1, 0.2, 0.3]) and np.allclose(p[:, 1:], 1.0)


def test_measurement_noise_mean_variance_clip_and_joints():
    scen = Scenario(MeasurementNoise(mean=[0.01, -0.02, 0.0], variance=[4e-4, 1e-4, 0.0], clip=0.03))
    _prepare(scen, runs=200000)
    w = scen.components[0].noise(0, 0.0)
    dev = w - np.array([0.01, -0.02, 0.0])
    # joint 0: sigma 0.02 clipped at +-0.03 (1.5 sigma): the clipped normal's variance
    # E[min(max(X, -c), c)^2] for X ~ N(0, s^2), c = 1.5 s: s^2 (1 - 2 (c/s) phi(c/s) - 2 (1 - (c/s)^2) Q(c/s))
    from scipy.stats import norm
    k = 1.5
    clipped_var = 0.02 ** 2 * (1 - 2 * k * norm.pdf(k) - 2 * (1 - k ** 2) * norm.sf(k))
    assert abs(dev[:, 0].var() - clipped_var) < 0.02 * clipped_var
    assert np.abs(dev).max() <= 0.03 + 1e-15
    assert abs(w[:, 1].mean() + 0.02) < 1e-4
    assert abs(dev[:, 1].std() - 0.01) < 1e-4
    assert np.all(w[:, 2] == 0.0)


def test_noise_restricted_to_joints():
    scen = Scenario(MeasurementNoise(variance=1e-2, joints=[1]))
    _prepare(scen, runs=1000)
    w = scen.components[0].noise(0, 0.0)
    assert np.all(w[:, [0, 2]] == 0.0) and w[:, 1].std() > 0.05


def test_components_draw_from_independent_streams():
    # one spawned stream per component position: changing another component leaves the draws alone
    c = Scenario(MeasurementNoise(variance=1e-4), ParameterUncertainty(0.1))
    d = Scenario(MeasurementNoise(variance=2e-4, mean=0.3), ParameterUncertainty(0.1))
    assert np.array_equal(_prepare(c, runs=10), _prepare(d, runs=10))
