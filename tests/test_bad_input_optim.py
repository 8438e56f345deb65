"""Optimizer inputs and failures give named errors or an honest result (issue 9)."""

import numpy as np
import pytest

from symctl import errors
from symctl.optim import AOA, minimize, minimize_many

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


# --- every refusal of the solve loop names its field, value and expectation ---------------------------

@pytest.mark.parametrize("kw, field", [({"iterations": 0}, "iterations"), ({"population": 1}, "population"),
                                       ({"problems": 0}, "problems"), ({"seed": -1}, "seed")])
def test_a_solve_size_out_of_range_names_itself(kw, field):
    args = {"problems": 1, "population": 4, "iterations": 2, "seed": 0, **kw}
    with pytest.raises(errors.InputError) as raised:
        AOA().solve(lambda X: np.zeros(X.shape[:2]), -np.ones(2), np.ones(2), **args)
    assert raised.value.field == field


def test_a_cost_that_is_not_callable_is_named_with_its_type():
    with pytest.raises(errors.InputError) as raised:
        AOA().solve(3, -np.ones(2), np.ones(2), problems=1, population=4, iterations=2, seed=0)
    assert raised.value.field == "cost"
    assert raised.value.value == "int"
    assert raised.value.expected == "a callable cost(X) -> one value per member"


@pytest.mark.parametrize("result, value, expected", [
    (lambda X: sphere(X) + 1j, "complex values", "real costs"),
    (lambda X: ["a"] * len(X), "ndarray", "real numbers, one per member"),
    (lambda X: np.full(len(X), -np.inf), "-inf", "costs bounded below (a -inf cost makes every candidate comparison "
                                                  "meaningless; clip it to a finite value)"),
])
def test_a_cost_result_that_is_not_real_says_what_was_expected(result, value, expected):
    with pytest.raises(errors.InputError) as raised:
        minimize(result, *BOX)
    assert raised.value.field == "cost(X) result"
    assert raised.value.value == value
    assert raised.value.expected == expected


def test_a_ragged_cost_result_is_an_input_error():
    with pytest.raises(errors.InputError) as raised:
        minimize(lambda X: [[1.0, 2.0], [3.0]] + [[0.0]] * (len(X) - 2), *BOX)
    assert raised.value.field == "cost(X) result"


@pytest.mark.parametrize("failed, ellipsis", [(10, False), (11, True)])
def test_the_failure_message_lists_ten_problems_then_an_ellipsis(failed, ellipsis):
    def cost(X):
        f = sphere(X)
        f[:failed] = np.nan
        return f

    res = minimize_many(cost, *BOX, problems=12, population=4, iterations=1, on_failure="ignore")
    listed = "problems [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]" + (" ..." if ellipsis else "") + " of 12 ("
    assert listed in res.message


def test_a_run_stream_of_another_size_is_named():
    from symctl.streams import RunStreams

    with pytest.raises(errors.ShapeError) as raised:
        minimize_many(sphere, *BOX, problems=2, rng=RunStreams(0, 3))
    assert raised.value.field == "rng"
    assert raised.value.value == "RunStreams of 3 runs"
    assert raised.value.expected == "one stream per problem (2)"


def test_an_rng_of_another_kind_is_named():
    with pytest.raises(errors.InputError) as raised:
        minimize_many(sphere, *BOX, problems=2, rng=42)
    assert raised.value.field == "rng"
    assert raised.value.value == "int"
    assert raised.value.expected == "None, a numpy Generator or a symctl.streams.RunStreams"


def test_a_numpy_generator_is_taken_as_the_source_of_draws():
    a = minimize_many(sphere, *BOX, problems=2, rng=np.random.default_rng(5))
    b = minimize_many(sphere, *BOX, problems=2, rng=np.random.default_rng(5))
    np.testing.assert_array_equal(a.x, b.x, err_msg="the same generator state, the same solutions")


@pytest.mark.parametrize("lower, upper, field", [(["a", 0.0], [1.0, 1.0], "bounds (lower)"),
                                                 ([0.0, 0.0], [1.0, "b"], "bounds (upper)")])
def test_bounds_that_are_not_numbers_name_which_bound(lower, upper, field):
    with pytest.raises(errors.InputError) as raised:
        minimize(sphere, lower, upper)
    assert raised.value.field == field
    assert raised.value.expected == "real bounds (a rectangular array of numbers)"


def test_an_empty_lower_bound_is_refused_as_empty():
    with pytest.raises(errors.ShapeError) as raised:
        minimize(sphere, [], [1.0])
    assert raised.value.expected == "at least one decision variable (D >= 1)"
    assert raised.value.value == ((0,), (1,))


def test_bounds_of_different_shapes_are_named_with_both_shapes():
    with pytest.raises(errors.ShapeError) as raised:
        minimize(sphere, [0.0, 0.0], [1.0])
    assert raised.value.value == ((2,), (1,))
    assert raised.value.expected == "lower and upper of the same shape"


def test_per_problem_bounds_for_another_number_of_problems_are_named():
    with pytest.raises(errors.ShapeError) as raised:
        minimize_many(sphere, np.zeros((3, 2)), np.ones((3, 2)), problems=2)
    assert raised.value.field == "bounds"
    assert raised.value.value == (3, 2)
    assert raised.value.expected == "(D,) or (2, D)"


def test_a_lower_bound_above_the_upper_names_the_problem_of_a_batch():
    lo, hi = np.zeros((2, 2)), np.ones((2, 2))
    lo[1, 0] = 2.0
    with pytest.raises(errors.InputError) as raised:
        minimize_many(sphere, lo, hi, problems=2)
    assert raised.value.field == "bounds[0] of problem 1"
    assert raised.value.value == (2.0, 1.0)
    assert raised.value.expected == "lower <= upper"


def test_a_lower_bound_above_the_upper_of_one_problem_names_the_variable_only():
    with pytest.raises(errors.InputError) as raised:
        minimize(sphere, [0.0, 2.0], [1.0, 1.0])
    assert raised.value.field == "bounds[1]"


# --- what a failed problem does under each policy ------------------------------------------------------

def _half_nan(X):
    f = sphere(X)
    f[1] = np.nan
    return f


def test_ignore_stays_silent_on_a_failed_problem(recwarn):
    minimize_many(_half_nan, *BOX, problems=2, on_failure="ignore")
    assert [w for w in recwarn if issubclass(w.category, errors.OptimizationWarning)] == []


def test_raise_raises_on_a_failed_problem_of_a_batch():
    with pytest.raises(errors.OptimizationError):
        minimize_many(_half_nan, *BOX, problems=2, on_failure="raise")


def test_an_unknown_failure_policy_of_a_batch_is_named():
    with pytest.raises(errors.InputError) as raised:
        minimize_many(sphere, *BOX, problems=2, on_failure="shrug")
    assert raised.value.field == "on_failure"


def test_the_batch_passes_its_options_to_the_method():
    with pytest.raises(errors.InputError) as raised:
        minimize_many(sphere, *BOX, problems=2, options={"c9": 1.0})
    assert raised.value.field == "options of aoa"


def test_the_batch_s_default_seed_is_0():
    a, b = minimize_many(sphere, *BOX, problems=2), minimize_many(sphere, *BOX, problems=2, seed=0)
    np.testing.assert_array_equal(a.x, b.x, err_msg="default seed")


def test_every_method_is_registered_under_its_lower_case_name():
    from symctl.optim import PSO, TLBO
    from symctl.optim.base import REGISTRY

    assert REGISTRY == {"aoa": AOA, "pso": PSO, "tlbo": TLBO}


def test_minimize_names_a_cost_that_is_not_callable():
    with pytest.raises(errors.InputError) as raised:
        minimize("sphere", *BOX)
    assert raised.value.field == "cost"
    assert raised.value.value == "str"
    assert raised.value.expected == "a callable cost(X) -> one value per member"
