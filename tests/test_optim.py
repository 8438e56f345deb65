"""AOA, PSO, TLBO: known optima, reproducibility, accounting, bounds, phases, bad input."""

import numpy as np
import pytest

from symctl import errors
from symctl.optim import AOA, minimize, minimize_many


def sphere(X):
    return np.sum(X**2, axis=-1)


def rosenbrock(X):
    return np.sum(100 * (X[..., 1:] - X[..., :-1] ** 2) ** 2 + (1 - X[..., :-1]) ** 2, axis=-1)


def rastrigin(X):
    return 10 * X.shape[-1] + np.sum(X**2 - 10 * np.cos(2 * np.pi * X), axis=-1)


def success_rate(f, D, bound, method, problems=50, population=30, iterations=200, tol=1e-3):
    res = minimize_many(f, np.full(D, -bound), np.full(D, bound), problems=problems, method=method,
                        population=population, iterations=iterations, seed=1)
    return float(np.mean(res.fun < tol))


@pytest.mark.parametrize("method", ["aoa", "pso", "tlbo"])
@pytest.mark.parametrize("D", [2, 5, 10])
def test_sphere_is_solved_in_every_run(method, D):
    assert success_rate(sphere, D, 5.0, method) == 1.0


# Measured success rates (50 problems, P = 30, 200 iterations, seed 1, tol 1e-3), asserted with
# margin: Rosenbrock-2D AOA 1.00, PSO 1.00, TLBO 1.00; Rastrigin-2D AOA 0.38, PSO 1.00, TLBO 1.00.
@pytest.mark.parametrize("method, minimum", [("aoa", 0.9), ("pso", 0.9), ("tlbo", 0.9)])
def test_rosenbrock_2d_success_rate(method, minimum):
    assert success_rate(rosenbrock, 2, 2.0, method) >= minimum


@pytest.mark.parametrize("method, minimum", [("aoa", 0.2), ("pso", 0.9), ("tlbo", 0.9)])
def test_rastrigin_2d_success_rate(method, minimum):
    assert success_rate(rastrigin, 2, 5.12, method) >= minimum


@pytest.mark.parametrize("method", ["aoa", "pso", "tlbo"])
def test_same_seed_same_result_different_seed_different_result(method):
    a, b, c = (minimize(rastrigin, [-5] * 3, [5] * 3, method, 8, 10, seed=s) for s in (7, 7, 8))
    assert np.array_equal(a.x, b.x) and not np.array_equal(a.x, c.x)


@pytest.mark.parametrize("method, per_iter", [("aoa", 1), ("pso", 1), ("tlbo", 2)])
def test_nfev_accounting(method, per_iter):
    calls = []
    res = minimize(lambda X: calls.append(len(X)) or sphere(X), [-1] * 2, [1] * 2, method, 8, 10, seed=0)
    assert res.nfev == sum(calls) == 8 + per_iter * 8 * 10


@pytest.mark.parametrize("method", ["aoa", "pso", "tlbo"])
def test_every_evaluated_point_is_inside_the_bounds(method):
    seen = []
    lo, hi = np.array([-1.0, 2.0, 0.0]), np.array([1.0, 3.0, 0.5])
    minimize(lambda X: seen.append(X.copy()) or -np.sum(X, axis=1), lo, hi, method, 10, 20, seed=3)
    X = np.concatenate(seen)
    assert np.all(X >= lo) and np.all(X <= hi)


def test_aoa_runs_exploration_then_exploitation_at_the_eq_2_16_switch():
    res = minimize(sphere, [-1] * 2, [1] * 2, "aoa", 8, 100, seed=0)
    phases = res.info["phases"]
    # TF = exp((s - s_max)/s_max) <= 0.5  <=>  s <= s_max (1 - ln 2) = 30.7
    assert phases == ["exploration"] * 30 + ["exploitation"] * 70


def test_aoa_initial_density_and_volume_in_unit_interval():
    opt = AOA()
    st = opt.init(np.random.default_rng(0), np.full((1, 3), -50.0), np.full((1, 3), 50.0), 1, 20, 3,
                  lambda X: sphere(X))
    assert st.den.min() >= 0
    assert st.den.max() <= 1
    assert st.vol.min() >= 0
    assert st.vol.max() <= 1


def test_nan_costs_are_treated_as_inf_and_counted():
    def f(X):
        out = sphere(X)
        out[::2] = np.nan
        return out
    res = minimize(f, [-1, -1], [1, 1], "pso", 8, 5, seed=0)
    assert res.n_nan == 4 * 6 and np.isfinite(res.fun)


def test_many_problems_have_their_own_bounds():
    lo = np.array([[1.0, 1.0], [-3.0, -3.0]])
    res = minimize_many(sphere, lo, lo + 1.0, problems=2, method="tlbo", population=10, iterations=30, seed=0)
    assert np.allclose(res.x, [[1.0, 1.0], [-2.0, -2.0]], atol=1e-6)


def test_lower_above_upper_is_an_error():
    with pytest.raises(errors.InputError) as raised:
        minimize(sphere, [0, 2], [1, 1])
    assert raised.value.field == "bounds[1]"


@pytest.mark.parametrize("kw", [{"c4": 1.5}, {"acc_low": -0.1}, {"c1": 0.0}])
def test_aoa_hyperparameters_are_range_checked(kw):
    with pytest.raises(errors.InputError):
        minimize(sphere, [0], [1], "aoa", options=kw)


def test_unknown_method_and_bad_population():
    with pytest.raises(errors.InputError) as raised:
        minimize(sphere, [0], [1], "nelder-mead")
    assert raised.value.field == "method"
    assert raised.value.value == "nelder-mead"
    with pytest.raises(errors.InputError) as raised:
        minimize(sphere, [0], [1], "pso", population=1)
    assert raised.value.field == "population"
    assert raised.value.value == 1


@pytest.mark.parametrize("method", ["aoa", "pso", "tlbo"])
def test_all_infinite_costs_still_return_a_point_inside_the_bounds(method):
    res = minimize(lambda X: np.full(len(X), np.nan), [1.0, 2.0], [3.0, 4.0], method, 6, 3, seed=0,
                   on_failure="ignore")
    per_iter = 2 if method == "tlbo" else 1
    assert np.all(res.x >= [1.0, 2.0]) and np.all(res.x <= [3.0, 4.0]) and res.n_nan == 6 * (1 + per_iter * 3)
