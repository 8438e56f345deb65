"""Numeric calls of the robot functions: batched layouts, types, domains (issue 9)."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from helpers import robot

from symctl import errors


N = 5


@pytest.fixture(scope="module")
def arm():
    return robot("puma560")


@pytest.fixture(scope="module")
def states(arm):
    rng = np.random.default_rng(11)
    return [rng.uniform(-1, 1, (N, arm.nq)) for _ in range(3)]


def _pin_rnea(arm, q, dq, ddq):
    m = arm.pin_model
    return np.array([pin.rnea(m, m.createData(), arm.pin_q(a), b, c) for a, b, c in zip(q, dq, ddq)]).T


def test_map_accepts_rows_per_sample(arm, states):
    out = np.array(arm.rnea.map(N)(*states))
    assert np.allclose(out, _pin_rnea(arm, *states), rtol=1e-10, atol=1e-10)


def test_map_accepts_columns_per_sample(arm, states):
    out = np.array(arm.rnea.map(N)(*[s.T for s in states]))
    assert np.allclose(out, _pin_rnea(arm, *states), rtol=1e-10, atol=1e-10)


def test_map_broadcasts_a_single_vector(arm, states):
    q, dq, ddq = states
    out = np.array(arm.rnea.map(N)(q[0], dq, ddq))
    ref = _pin_rnea(arm, np.repeat(q[:1], N, 0), dq, ddq)
    assert np.allclose(out, ref, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("shape", [(N, 5), (N * 6,), (N + 1, 6), (6, N, 1)])
def test_map_wrong_layout_says_which_it_wants(arm, shape):
    with pytest.raises(errors.ShapeError) as raised:
        arm.rnea.map(N)(np.zeros(shape), np.zeros((N, 6)), np.zeros((N, 6)))
    assert raised.value.field == "map5_rnea(q)"


def test_map_nan_names_the_input(arm, states):
    q = states[0].copy()
    q[2, 3] = np.nan
    with pytest.raises(errors.NonFiniteError) as raised:
        arm.rnea.map(N)(q, states[1], states[2])
    assert raised.value.field == "map5_rnea(q)"


@pytest.mark.parametrize("n", [2.5, 0, -1, True, "3"])
def test_map_needs_a_positive_int(arm, n):
    with pytest.raises(errors.InputError) as raised:
        arm.rnea.map(n)
    assert raised.value.field == "rnea.map(n)"


def test_map_of_a_map_stays_checked(arm):
    assert isinstance(arm.mass_matrix.map(3), type(arm.mass_matrix))


def test_complex_input_is_refused(arm):
    with pytest.raises(errors.InputError) as raised:
        arm.mass_matrix(np.zeros(6) + 1e-3j)
    assert raised.value.field == "mass_matrix(q)"


@pytest.mark.xdist_group("torch")  # one xdist worker imports torch (~2 s), see test_nn_and_nnmpc.py
def test_torch_tensor_requiring_grad_is_refused(arm):
    torch = pytest.importorskip("torch")  # torch is the optional extra symctl[nn]
    with pytest.raises(errors.InputError) as exc:
        arm.mass_matrix(torch.zeros(6, requires_grad=True))
    assert str(exc.value).startswith("mass_matrix(q): got 'a torch tensor with requires_grad=True', expected numbers "
                                     "in an array of shape (6, 1) (call .detach() first")


@pytest.mark.xdist_group("torch")
def test_plain_torch_tensor_is_accepted(arm):
    torch = pytest.importorskip("torch")
    q = np.linspace(-1, 1, 6)
    assert np.allclose(np.array(arm.mass_matrix(torch.tensor(q))), np.array(arm.mass_matrix(q)), rtol=0, atol=0)


@pytest.mark.parametrize("bad", ["abc", None, object(), [1, 2, "x", 4, 5, 6]])
def test_non_numeric_input_is_a_shape_error(arm, bad):
    with pytest.raises(errors.ShapeError) as raised:
        arm.mass_matrix(bad)
    assert raised.value.field == "mass_matrix(q)"


@pytest.mark.parametrize("sym", [ca.SX.sym("q", 5), ca.MX.sym("q", 7), ca.SX.sym("q", 6, 2)])
def test_symbolic_input_of_the_wrong_size(arm, sym):
    with pytest.raises(errors.ShapeError) as raised:
        arm.mass_matrix(sym)
    assert raised.value.field == "mass_matrix(q)"


def test_symbolic_row_vector_is_accepted(arm):
    assert arm.mass_matrix(ca.SX.sym("q", 1, 6)).shape == (6, 6)


@pytest.mark.parametrize("index, value, field", [(0, -0.1, "payload_mass"), (3, 0.0, "scale_"), (6, -2.0, "scale_")])
def test_parametric_domain(arm, index, value, field):
    p = arm.nominal_parameters.copy()
    p[index] = value
    with pytest.raises(errors.InputError, match=field):
        arm.parametric.mass_matrix(np.zeros(6), p)


def test_parametric_domain_is_checked_per_sample_when_batched(arm):
    P = np.tile(arm.nominal_parameters, (N, 1))
    P[3, 0] = -1.0
    with pytest.raises(errors.InputError) as raised:
        arm.parametric.gravity.map(N)(np.zeros((N, 6)), P)
    assert raised.value.field == "map5_gravity_p(p) payload_mass"
    assert raised.value.value == -1.0


@pytest.mark.parametrize("backend", ["native", "vm"])
@pytest.mark.parametrize("bad", [None, "ab", 3.0, [[1.0, 2.0]]], ids=["None", "text", "scalar for a vector", "wrong shape"])
def test_a_batch_function_refuses_what_is_not_its_input(backend, bad):
    """None used to become NaN broadcast to every run (np.asarray(None, float)), a scalar a broadcast."""
    import casadi as ca

    from symctl.codegen.native import BatchFunction

    x, y = ca.SX.sym("x", 3), ca.SX.sym("y", 1)
    bf = BatchFunction(ca.Function("f", [x, y], [x * y]), 2, backend)
    with pytest.raises((errors.InputError, errors.ShapeError)) as raised:
        bf(bad, 1.0)
    assert raised.value.field == "f input i0"
