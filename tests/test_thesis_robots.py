"""The four thesis robots: provenance, published parameters, independent models."""

import numpy as np
import pinocchio as pin
import pytest
from helpers import THESIS, rel_err, robot, states

from symctl.compare import compare_model
from symctl.robots import thesis
from symctl.traj import scara_ik


# DH references written out entry by entry (Craig 2005 eq. 3.6; Spong et al. eq. 3.10), independent
# of symctl.robots.urdf_writer, which composes elementary rotations to build the shipped URDFs.
def mdh_transform(alpha, a, d, theta=0.0):
    ca_, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array([[ct, -st, 0.0, a],
                     [st * ca_, ct * ca_, -sa, -sa * d],
                     [st * sa, ct * sa, ca_, ca_ * d],
                     [0.0, 0.0, 0.0, 1.0]])


def sdh_transform(theta, d, a, alpha):
    ca_, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array([[ct, -st * ca_, st * sa, a * ct],
                     [st, ct * ca_, -ct * sa, a * st],
                     [0.0, sa, ca_, d],
                     [0.0, 0.0, 0.0, 1.0]])


@pytest.mark.parametrize("name", THESIS)
def test_shipped_urdf_is_what_the_generator_writes(name):
    urdf, meta = thesis.build(name)
    r = robot(name)
    assert r.urdf_path.read_text() == urdf
    assert r.urdf_path.with_suffix(".json").read_text() == meta


def _puma_mdh_model(armature: bool):
    """PUMA 560 built numerically from the MDH table and the AKB parameters (no URDF)."""
    model = pin.Model()
    parent = 0
    for i, (alpha, a, d) in enumerate(thesis.PUMA_MDH):
        T = mdh_transform(alpha, a, d)
        jid = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(T[:3, :3], T[:3, 3]), f"j{i + 1}")
        I = pin.Inertia(thesis.PUMA_AKB["m"][i], np.array(thesis.PUMA_AKB["r"][i], dtype=float),
                        np.diag(thesis.PUMA_AKB["I"][i]).astype(float))
        model.appendBodyToJoint(jid, I, pin.SE3.Identity())
        parent = jid
    if armature:
        model.armature = np.array(thesis.puma_armature())
    return model


@pytest.mark.parametrize("armature", [True, False])
def test_puma_urdf_mass_matrix_equals_mdh_model(armature):
    import symctl

    r = robot("puma560") if armature else symctl.load_robot("puma560", armature=False)
    m = _puma_mdh_model(armature)
    d = m.createData()
    Q, _, _, _ = states(r)
    worst = max(rel_err(r.mass_matrix(q), np.triu(pin.crba(m, d, q)) + np.triu(pin.crba(m, d, q), 1).T) for q in Q)
    assert worst < 1e-12


def test_puma_urdf_gravity_equals_mdh_model():
    r = robot("puma560")
    m = _puma_mdh_model(True)
    d = m.createData()
    Q, _, _, _ = states(r)
    assert max(rel_err(r.gravity(q), pin.computeGeneralizedGravity(m, d, q)) for q in Q) < 1e-12


def test_puma_fk_equals_standard_dh_product_of_table_4_3():
    r = robot("puma560")
    Q, _, _, _ = states(r)
    def sdh(q):
        T = np.eye(4)
        for qi, (alpha, a, d) in zip(q, thesis.PUMA_SDH):
            T = T @ sdh_transform(qi, d, a, alpha)
        return T
    assert max(rel_err(r.fk(q), sdh(q)) for q in Q) < 1e-12


def test_puma_armature_is_jm_times_gear_ratio_squared():
    assert np.allclose(robot("puma560").armature,
                       np.array(thesis.PUMA_AKB["Jm"]) * np.array(thesis.PUMA_AKB["G"]) ** 2, rtol=1e-15)


def test_puma_rigid_body_masses_are_akb_except_documented_link1():
    assert np.allclose(robot("puma560").link_masses[1:], thesis.PUMA_AKB["m"][1:], rtol=1e-15)


def test_planar_torque_limits_are_section_2_4_3():
    assert robot("planar2dof").effort_limits.tolist() == [15.0, 7.0]


def test_planar_viscous_friction_is_table_2_1():
    r = robot("planar2dof")
    assert np.allclose(np.array(r.friction([1.0, 1.0])).ravel(), [0.141231, 0.353078], rtol=1e-15)


def test_planar_gravity_at_horizontal_is_physical_closed_form():
    """Angles from the horizontal: at q = 0 both links are horizontal; load at l2 (physics)."""
    p = thesis.PLANAR
    G = np.array(robot("planar2dof").gravity([0.0, 0.0])).ravel()
    G2 = (p["m2"] * p["r2"] + p["mL"] * p["l2"]) * p["g"]
    G1 = (p["m1"] * p["r1"] + (p["m2"] + p["mL"]) * p["l1"]) * p["g"] + G2
    assert np.allclose(G, [G1, G2], rtol=1e-13)


def test_scara_inverse_kinematics_eq_2_27_recovers_joint_angles():
    r = robot("scara3dof")
    p = thesis.SCARA
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(50):
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(0.1, np.pi - 0.1), rng.uniform(0, 0.1)])
        x, y, z = np.array(r.fk(q))[:3, 3]
        q1, q2 = scara_ik(x, y, p["l1"], p["l2"])
        dq1 = np.angle(np.exp(1j * (q1 - q[0])))
        worst = max(worst, abs(dq1), abs(q2 - q[1]), abs(z - q[2]))
    assert worst < 1e-12


def test_mico_end_effector_is_dh_frame_4_of_table_3_1():
    r = robot("mico4dof")
    Q, _, _, _ = states(r)
    def mdh(q):
        T = np.eye(4)
        for qi, (alpha, a, d) in zip(q, thesis.mico_mdh()):
            T = T @ mdh_transform(alpha, a, d, qi)
        return T
    assert max(rel_err(r.fk(q), mdh(q)) for q in Q) < 1e-12


# -- findings of the comparison toolkit (asserted as found) -----------------------------

def test_planar_eq_2_24_all_terms_but_g2_agree():
    rep = compare_model("planar2dof")
    assert [row.term for row in rep.rows if not row.agrees] == ["G2"]


def test_planar_eq_2_24_g2_error_is_load_lever_arm_r2_instead_of_l2():
    """Eq. 2.24 writes (m2 + mL) g r2 cos(q1+q2); physics gives (m2 r2 + mL l2) g cos(q1+q2).

    The difference is mL g (l2 - r2) cos(q1 + q2): its maximum over the samples is that
    amplitude times max |cos(q1 + q2)| (close to 1 with 200 states).
    """
    p = thesis.PLANAR
    rep = compare_model("planar2dof", samples=2000)
    g2 = next(row for row in rep.rows if row.term == "G2")
    assert g2.max_abs_error == pytest.approx(p["mL"] * p["g"] * (p["l2"] - p["r2"]), rel=1e-5)


def test_mico_eq_3_4_agrees_with_dh_frame_4():
    assert all(row.agrees for row in compare_model("mico4dof").rows)
