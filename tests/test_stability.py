"""Stability-condition checker (thesis section 3.5)."""

import json

import casadi as ca
import numpy as np
import pytest

from symctl import errors
from symctl.cli.main import main
from symctl.stability import (check_b0_mismatch, check_eso, check_terminal_constraint, eso_error_matrix,
                              is_hurwitz_routh, required_ns)
from symctl.stability.checks import _charpoly_sx


def test_thesis_worked_example_gives_ns_2():
    assert required_ns(n_y=1, n_u=1, N_u=1, N_2=5) == 2


@pytest.mark.parametrize("ny, nu, Nu, N2, expected", [(2, 1, 1, 5, 3), (1, 3, 4, 4, 4), (0, 0, 1, 1, 1)])
def test_required_ns_is_the_max_of_eq_3_26_and_3_28(ny, nu, Nu, N2, expected):
    assert required_ns(ny, nu, Nu, N2) == expected


def test_ns_below_requirement_is_a_violated_verdict_not_an_exception():
    v = check_terminal_constraint(1, 1, 1, 5, N_s=1, lam=0.0018)
    assert [x.holds for x in v] == [False, True] and "condition violated" in v[0].reason


def test_lambda_must_be_positive():
    assert check_terminal_constraint(1, 1, 1, 5, N_s=2, lam=0.0)[1].holds is False


@pytest.mark.parametrize("order", [2, 3, 4, 5])
def test_bandwidth_parametrisation_is_binomial_for_every_order(order):
    r = check_eso(order, w0=7.0)
    assert r.verdicts[0].holds and r.verdicts[1].holds and r.hurwitz


@pytest.mark.parametrize("seed", range(5))
def test_symbolic_characteristic_polynomial_equals_numpy_poly(seed):
    rng = np.random.default_rng(seed)
    g = rng.normal(size=4)
    s = ca.SX.sym("s")
    coeffs = [float(c) for c in _charpoly_sx(ca.SX(eso_error_matrix(list(g))), s, 4)]
    assert np.allclose(coeffs, np.poly(eso_error_matrix(list(g))), atol=1e-12)


def test_routh_hurwitz_agrees_with_numeric_roots_on_random_polynomials():
    rng = np.random.default_rng(0)
    agree = 0
    N = 400
    for _ in range(N):
        n = rng.integers(2, 7)
        c = np.concatenate([[1.0], rng.uniform(-1, 5, n)])
        agree += is_hurwitz_routh(c) == bool(np.all(np.roots(c).real < 0))
    assert agree == N


@pytest.mark.parametrize("order", [2, 3, 4, 5])
def test_euler_discretisation_boundary_is_w0_ts_equal_2(order):
    Ts = 0.01
    below, above = check_eso(order, w0=1.99 / Ts, Ts=Ts), check_eso(order, w0=2.01 / Ts, Ts=Ts)
    assert below.discrete_stable == True
    assert above.discrete_stable == False
    assert below.max_w0_for_Ts == 2 / Ts


def test_hurwitz_observer_unstable_once_discretised_is_reported():
    r = check_eso(3, w0=120.0, Ts=0.02)
    assert r.hurwitz and r.discrete_stable is False and "Hurwitz but the discretised one is not" in r.verdicts[-1].reason


def test_zoh_discretisation_stays_stable():
    assert check_eso(3, w0=500.0, Ts=0.02, discretization="zoh").discrete_stable


def test_non_hurwitz_gains():
    r = check_eso(3, gains=[1.0, 1.0, 5.0])  # s^3 + s^2 + s + 5: Routh 1 - 5 < 0
    assert r.hurwitz is False and r.verdicts[2].holds is False


@pytest.mark.parametrize("kw, field", [({"w0": -1.0}, "w0"), ({"w0": 0.0}, "w0"), ({"gains": [1.0, 2.0]}, "gains"),
                                       ({"w0": 1.0, "Ts": 0.0}, "Ts")])
def test_bad_eso_input(kw, field):
    with pytest.raises(errors.InputError) as raised:
        check_eso(3, **kw)
    assert raised.value.field == field


def test_b0_mismatch():
    assert check_b0_mismatch([1.0, 1.0], [0.8, 0.4]).holds is False and check_b0_mismatch(1.0, 0.8).holds
    with pytest.raises(errors.InputError) as raised:
        check_b0_mismatch(1.0, 0.0)
    assert raised.value.field == "b0"
    assert raised.value.value == [0.0]


def test_cli_check_json_and_strict(capsys):
    assert main(["check", "--N2", "5", "--Ns", "2", "--lambda", "0.0018", "--w0", "30", "50", "--Ts", "0.02",
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["lemma1"][0]["details"]["required"] == 2 and [e["discrete_stable"] for e in rep["eso"]] == [True, True]
    assert main(["check", "--w0", "120", "--Ts", "0.02", "--strict"]) == 1
