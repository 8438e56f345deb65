"""symctl.compare.closed_form: a published closed-form model as the model of a CTC law.

The reference is eq. (2.24) with Table 2.1 written out here in numpy (not through the spec's
expression parser), and the URDF model for the terms the thesis got right."""

import numpy as np
import pytest

import symctl
from symctl import errors
from symctl.compare.closed_form import closed_form_model

P = dict(m1=0.3929243, m2=0.0944039, mL=0.2, l1=0.2032, l2=0.1524, r1=0.104648, r2=0.081788, I1=0.00114111,
         I2=0.00202470, mu1=0.141231, mu2=0.353078, g=9.81)
STATES = np.random.default_rng(5).uniform(-np.pi, np.pi, size=(20, 4))


def _eq_2_24(q, dq, p=P):
    """M, V, F, G of eq. (2.24) by hand."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    h = p["m2"] * p["l1"] * p["r2"] + p["mL"] * p["l1"] * p["l2"]
    m22 = p["I2"] + p["m2"] * p["r2"] ** 2 + p["mL"] * p["l2"] ** 2
    m12 = m22 + h * c2
    m11 = p["I1"] + p["m1"] * p["r1"] ** 2 + (p["m2"] + p["mL"]) * p["l1"] ** 2 + 2 * h * c2 + m22
    M = np.array([[m11, m12], [m12, m22]])
    V = np.array([-h * (2 * dq[0] + dq[1]) * dq[1] * s2, h * dq[0] ** 2 * s2])
    F = np.array([p["mu1"] * dq[0], p["mu2"] * dq[1]])
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    G = np.array([(p["m1"] * p["r1"] + (p["m2"] + p["mL"]) * p["l1"]) * p["g"] * c1
                  + (p["m2"] * p["r2"] + p["mL"] * p["l2"]) * p["g"] * c12,
                  (p["m2"] + p["mL"]) * p["g"] * p["r2"] * c12])
    return M, V, F, G


@pytest.fixture(scope="module")
def model():
    return closed_form_model("planar2dof", 2)


@pytest.mark.parametrize("k", range(len(STATES)))
def test_the_closed_form_mass_matrix_equals_eq_2_24_by_hand(model, k):
    q = STATES[k, :2]
    np.testing.assert_allclose(np.array(model.mass_matrix(q)), _eq_2_24(q, STATES[k, 2:])[0], rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("k", range(len(STATES)))
def test_the_closed_form_bias_equals_eq_2_24_s_v_plus_g(model, k):
    q, dq = STATES[k, :2], STATES[k, 2:]
    _, V, _, G = _eq_2_24(q, dq)
    np.testing.assert_allclose(np.array(model.parametric.nle(q, dq)).ravel(), V + G, rtol=1e-12, atol=1e-14)


def test_the_closed_form_friction_is_viscous(model):
    dq = STATES[0, 2:]
    np.testing.assert_allclose(np.array(model.friction(dq)).ravel(), _eq_2_24(STATES[0, :2], dq)[2], rtol=1e-14)


def test_the_closed_form_g2_differs_from_the_urdf_model_by_the_tip_load_offset(model):
    robot = symctl.load_robot("planar2dof")
    gaps = [float(np.array(model.G(q))[1, 0] - np.array(robot.gravity(q))[1, 0]) / np.cos(q[0] + q[1])
            for q in STATES[:, :2]]
    # eq. 2.24 puts mL at r2 instead of l2: G2 is short by mL g (l2 - r2) cos(q1 + q2)
    np.testing.assert_allclose(gaps, -P["mL"] * P["g"] * (P["l2"] - P["r2"]), rtol=1e-6)


def test_a_parameter_override_reaches_every_term():
    m0 = closed_form_model("planar2dof", 2, {"mL": 0.0})
    q, dq = STATES[3, :2], STATES[3, 2:]
    M, V, _, G = _eq_2_24(q, dq, {**P, "mL": 0.0})
    got = (np.array(m0.mass_matrix(q)), np.array(m0.parametric.nle(q, dq)).ravel())
    np.testing.assert_allclose(np.concatenate([got[0].ravel(), got[1]]), np.concatenate([M.ravel(), V + G]), rtol=1e-12)


def test_an_unknown_parameter_override_is_named():
    with pytest.raises(errors.InputError) as exc:
        closed_form_model("planar2dof", 2, {"mass_L": 0.0})
    assert exc.value.field == "model parameters"
    assert exc.value.value == "mass_L"


def test_a_non_numeric_parameter_override_is_named():
    with pytest.raises(errors.InputError) as exc:
        closed_form_model("planar2dof", 2, {"mL": True})
    assert exc.value.field == "model parameters.mL"


def test_a_spec_missing_a_term_is_refused_with_the_missing_entries():
    spec = {"robot": "x", "parameters": {"a": 1.0},
            "terms": {"M11": {"expr": "a", "reference": "M[0,0]"}, "G1": {"expr": "a*cos(q1)", "reference": "G[0]"}}}
    with pytest.raises(errors.InputError) as exc:
        closed_form_model(spec, 1)
    assert "V[0]" in exc.value.expected and "F[0]" in exc.value.expected


def test_a_term_beyond_the_plant_s_joints_is_refused():
    with pytest.raises(errors.CompareSpecError):
        closed_form_model("planar2dof", 1)


def test_ctc_with_the_closed_form_model_computes_eq_2_26_with_eq_2_24(model):
    from symctl.control import CTC

    c = CTC(model, 651.4, 59.7)
    c.reset(1)
    q, dq = STATES[7, :2], STATES[7, 2:]

    class Ref:
        q, dq, ddq = (np.array([[0.2, 0.1]]), np.array([[0.0, 0.3]]), np.array([[1.0, -1.0]]))

    tau = np.asarray(c.step(0, q[None], dq[None], Ref)).ravel()
    M, V, F, G = _eq_2_24(q, dq)
    v = Ref.ddq[0] + 59.7 * (Ref.dq[0] - dq) + 651.4 * (Ref.q[0] - q)
    np.testing.assert_allclose(tau, M @ v + V + F + G, rtol=1e-10)
