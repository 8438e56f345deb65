"""Optimizer inputs and failures give named errors or an honest result (issue 9)."""

import numpy as np
import pytest

from symctl import errors
from symctl.optim import minimize, minimize_many

BOX = ([-1.0, -1.0], [1.0, 1.0])


def sphere(X):
    return np.sum(np.asarray(X) ** 2, axis=-1)


@pytest.mark.parametrize("method", ["aoa", "pso", "tlbo"])
def test_all_nan_cost_fails_loudly(method):
    with pytest.warns(errors.OptimizationWarning, match="no candidate had a finite cost"):
        res = minimize(lambda X: np.full(len(X), np.nan), *BOX, method=method)
    assert res.success == False
    assert res.fun == np.inf
    assert "problems [0]" in res.message


def test_all_nan_cost_can_raise():
    with pytest.raises(errors.OptimizationError, match="no candidate had a finite cost"):
        minimize(lambda X: np.full(len(X), np.nan), *BOX, on_failure="raise")


def test_many_names_the_failed_problems():
    def cost(X):  # problem 1 is NaN everywhere, problem 0 is a sphere
        f = sphere(X)
        f[1] = np.nan
        return f
    res = minimize_many(cost, *BOX, problems=2, on_failure="ignore")
    assert res.success == False
    assert res.info["failed"] == [1]
    assert bool(np.isfinite(res.fun[0]))


def test_a_normal_run_succeeds():
    res = minimize(sphere, *BOX, population=10, iterations=20)
    assert res.success == True
    assert res.message == ""


def test_partly_nan_cost_still_succeeds_and_counts():
    res = minimize(lambda X: np.where(np.asarray(X)[:, 0] > 0, np.nan, sphere(X)), *BOX, population=10)
    assert res.success and res.n_nan > 0 and np.isfinite(res.fun)


def test_minus_inf_cost_is_an_error():
    with pytest.raises(errors.InputError) as raised:
        minimize(lambda X: np.full(len(X), -np.inf), *BOX)
    assert raised.value.field == "cost(X) result"
    assert raised.value.value == "-inf"


@pytest.mark.parametrize("value", [["a"] * 8, [object()] * 8])
def test_non_numeric_cost_is_an_error(value):
    with pytest.raises(errors.InputError) as raised:
        minimize(lambda X: value, *BOX)
    assert raised.value.field == "cost(X) result"
    assert raised.value.value == "ndarray"


def test_complex_cost_is_an_error():
    with pytest.raises(errors.InputError) as raised:
        minimize(lambda X: sphere(X) + 1j, *BOX)
    assert raised.value.field == "cost(X) result"
    assert raised.value.value == "complex values"


def test_wrong_number_of_costs_is_a_shape_error():
    with pytest.raises(errors.ShapeError) as raised:
        minimize(lambda X: np.zeros(3), *BOX)
    assert raised.value.field == "cost(X) result"
    assert raised.value.value == (1, 3)


def test_user_exceptions_propagate_unchanged():
    class Mine(Exception):
        pass

    def cost(X):
        raise Mine("from the user")
    with pytest.raises(Mine, match="from the user"):
        minimize(cost, *BOX)


@pytest.mark.parametrize("lower, upper", [([], []), (np.zeros(0), np.zeros(0))])
def test_empty_bounds(lower, upper):
    with pytest.raises(errors.ShapeError) as raised:
        minimize(sphere, lower, upper)
    assert raised.value.field == "bounds"
    assert raised.value.value == ((0,), (0,))


@pytest.mark.parametrize("lower, upper, match", [(["a", 0], [1, 1], "bounds"), ([0, np.nan], [1, 1], "bounds"),
                                                 ([1, 0], [0, 1], r"bounds\[0\]"), ([0, 0, 0], [1, 1], "bounds")])
def test_bad_bounds(lower, upper, match):
    with pytest.raises(errors.InputError, match=match):
        minimize(sphere, lower, upper)


@pytest.mark.parametrize("seed", [1.5, "1", -1, True])
def test_seed_must_be_a_non_negative_int(seed):
    with pytest.raises(errors.InputError) as raised:
        minimize(sphere, *BOX, seed=seed)
    assert raised.value.field == "seed"


def test_same_seed_same_result():
    a, b = (minimize(sphere, *BOX, method="pso", seed=7) for _ in range(2))
    assert np.array_equal(a.x, b.x)


@pytest.mark.parametrize("method, bad", [("aoa", "c5"), ("pso", "inertia"), ("tlbo", "c1")])
def test_unknown_option_lists_the_valid_ones(method, bad):
    with pytest.raises(errors.InputError, match=f"options of {method}.*{bad}.*hyperparameters among"):
        minimize(sphere, *BOX, method=method, options={bad: 1.0})


def test_unknown_method_and_policy():
    with pytest.raises(errors.InputError) as raised:
        minimize(sphere, *BOX, method="ga")
    assert raised.value.field == "method"
    assert raised.value.value == "ga"
    with pytest.raises(errors.InputError) as raised:
        minimize(sphere, *BOX, on_failure="shout")
    assert raised.value.field == "on_failure"
    assert raised.value.value == "shout"


def test_cost_must_be_callable():
    with pytest.raises(errors.InputError) as raised:
        minimize(3.0, *BOX)
    assert raised.value.field == "cost"
    assert raised.value.value == "float"
