"""Parametric functions: payload mass and per-link inertia scales need no rebuild."""

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
from helpers import rel_err, robot, states

import symctl

M_L = 0.567


def _planar_with_load(tmp_path, mass):
    """Pinocchio model of the planar arm rebuilt from a URDF whose payload link has ``mass``."""
    text = robot("planar2dof").urdf_path.read_text()
    block = re.search(r'<link name="payload">.*?</link>', text, re.S).group(0)
    new = re.sub(r'<mass value="[^"]+"/>', f'<mass value="{mass!r}"/>', block)
    path = tmp_path / "planar_load.urdf"
    path.write_text(text.replace(block, new))
    return pin.buildModelFromUrdf(str(path))


def _worst(r, model, fn_ours, which):
    d = model.createData()
    Q, _, _, _ = states(r)
    out = 0.0
    for q in Q:
        qp = r.pin_q(q)
        ref = (np.triu(pin.crba(model, d, qp)) + np.triu(pin.crba(model, d, qp), 1).T if which == "M"
               else pin.computeGeneralizedGravity(model, d, qp))
        out = max(out, rel_err(fn_ours(q), ref))
    return out


def test_parametric_mass_matrix_at_payload_0567_equals_rebuilt_model(tmp_path):
    r = robot("planar2dof")
    p = np.array([M_L, 1.0, 1.0])
    assert _worst(r, _planar_with_load(tmp_path, M_L), lambda q: r.parametric.mass_matrix(q, p), "M") < 1e-12


def test_parametric_gravity_at_payload_0567_equals_rebuilt_model(tmp_path):
    r = robot("planar2dof")
    p = np.array([M_L, 1.0, 1.0])
    assert _worst(r, _planar_with_load(tmp_path, M_L), lambda q: r.parametric.gravity(q, p), "G") < 1e-12


def test_load_robot_payload_override_equals_rebuilt_model(tmp_path):
    r = symctl.load_robot("planar2dof", payload=M_L)
    assert _worst(r, _planar_with_load(tmp_path, M_L), r.gravity, "G") < 1e-12


def test_nominal_parameters_reproduce_nominal_functions():
    r = robot("puma560")
    Q, DQ, DDQ, _ = states(r)
    p = r.nominal_parameters
    assert max(rel_err(r.parametric.rnea(q, dq, ddq, p), np.array(r.rnea(q, dq, ddq))) for q, dq, ddq in zip(Q, DQ, DDQ)) < 1e-12


def test_planar_nominal_payload_is_table_2_1_value():
    assert robot("planar2dof").payload == 0.2 and robot("planar2dof").nominal_parameters[0] == 0.2


def _with_end_effector_payload(r):
    """(Pinocchio model with a point mass M_L appended at the end-effector frame, our parameters
    with payload M_L)."""
    model = r.pin_model.copy()
    fr = model.frames[model.getFrameId(r.ee_frame)]
    model.appendBodyToJoint(fr.parentJoint, pin.Inertia(M_L, np.zeros(3), np.zeros((3, 3))), fr.placement)
    p = r.nominal_parameters.copy()
    p[0] = M_L
    return model, p


@pytest.mark.parametrize("name", ["ur5", "kinova"])
def test_payload_at_end_effector_equals_pinocchio_appended_body(name):
    """Robots without a payload link carry the payload at the end-effector frame origin."""
    r = robot(name)
    model, p = _with_end_effector_payload(r)
    assert _worst(r, model, lambda q: r.parametric.gravity(q, p), "G") < 1e-9


def test_link_scale_parameters_equal_scaled_pinocchio_inertias():
    r = robot("ur5")
    rng = np.random.default_rng(7)
    s = rng.uniform(0.5, 1.5, r.nq)
    model = r.pin_model.copy()
    for j in range(1, model.njoints):
        model.inertias[j] = pin.Inertia.FromDynamicParameters(s[j - 1] * model.inertias[j].toDynamicParameters())
    p = np.concatenate([[0.0], s])
    assert _worst(r, model, lambda q: r.parametric.mass_matrix(q, p), "M") < 1e-9


def test_parametric_forward_dynamics_equals_aba_with_payload(tmp_path):
    r = robot("planar2dof")
    model = _planar_with_load(tmp_path, M_L)
    d = model.createData()
    Q, DQ, _, TAU = states(r)
    p = np.array([M_L, 1.0, 1.0])
    worst = max(rel_err(r.parametric.forward_dynamics(q, dq, tau, p), pin.aba(model, d, r.pin_q(q), dq, tau))
                for q, dq, tau in zip(Q, DQ, TAU))
    assert worst < 1e-9


def test_gravity_override_scales_gravity_torque():
    r0 = robot("mico4dof")
    with warnings.catch_warnings():
        r1 = symctl.load_robot("mico4dof", gravity=1.62)  # the Moon
    q = np.array([0.1, 0.7, -0.4, 0.3])
    assert np.allclose(np.array(r1.gravity(q)), np.array(r0.gravity(q)) * 1.62 / 9.81, rtol=1e-12, atol=1e-15)


def test_armature_false_removes_rotor_inertia_from_puma_mass_matrix():
    r_arm, r_rigid = robot("puma560"), symctl.load_robot("puma560", armature=False)
    q = np.array([0.3, -0.5, 0.9, 0.1, -0.2, 0.4])
    diff = np.array(r_arm.mass_matrix(q)) - np.array(r_rigid.mass_matrix(q))
    assert np.allclose(diff, np.diag(r_arm.armature), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["ur5", "kinova"])
def test_end_effector_payload_mass_matrix_equals_pinocchio_appended_body(name):
    """The payload's rotational inertia about the joint (parallel axis, -m [c]x [c]x) as well as its
    mass and lever: the gravity test above sees only m c."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = symctl.load_robot(name)  # a fresh robot: its functions are built inside this test (mutation runs map them)
    model, p = _with_end_effector_payload(r)
    assert _worst(r, model, lambda q: r.parametric.mass_matrix(q, p), "M") < 1e-9


def _pin_with_armature(r):
    model = r.pin_model.copy()
    model.armature = np.asarray(r.armature, float)
    return model


@pytest.mark.parametrize("fn", ["mass_matrix", "parametric mass_matrix", "rnea", "parametric rnea"])
def test_rotor_inertia_equals_pinocchio_armature(fn):
    """PUMA 560 with its armature against Pinocchio's model.armature (crba and rnea add it), the
    plain and the parametric functions (each its own reference: they share the builder)."""
    r = symctl.load_robot("puma560")  # fresh: the functions are built inside this test
    model = _pin_with_armature(r)
    d = model.createData()
    Q, DQ, DDQ, _ = states(r, 20, seed=4)
    p = r.nominal_parameters
    worst = 0.0
    for q, dq, ddq in zip(Q, DQ, DDQ):
        qp = r.pin_q(q)
        if fn.endswith("mass_matrix"):
            M = pin.crba(model, d, qp)
            ref = np.triu(M) + np.triu(M, 1).T
            ours = r.parametric.mass_matrix(q, p) if fn.startswith("parametric") else r.mass_matrix(q)
        else:
            ref = pin.rnea(model, d, qp, dq, ddq)
            ours = r.parametric.rnea(q, dq, ddq, p) if fn.startswith("parametric") else r.rnea(q, dq, ddq)
        worst = max(worst, rel_err(ours, ref))
    assert float(np.min(r.armature)) > 0
    assert worst < 1e-12
