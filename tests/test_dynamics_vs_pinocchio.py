"""Every symbolic function against Pinocchio's C++ algorithms at 50 seeded random states.

One assertion per (robot, function): the worst error over all states, tolerance 1e-9
(relative to the magnitude of the reference when it exceeds 1).
"""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from helpers import ALL_ROBOTS, TOL, rel_err, robot, worst


def _sym(M):
    return np.triu(M) + np.triu(M, 1).T


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_mass_matrix_equals_crba(name):
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(r.mass_matrix(q), _sym(pin.crba(m, d, qp)))) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_rnea_equals_pinocchio_rnea(name):
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(r.rnea(q, dq, ddq), pin.rnea(m, d, qp, dq, ddq))) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_gravity_equals_generalized_gravity(name):
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(
        r.gravity(q), pin.computeGeneralizedGravity(m, d, qp))) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_coriolis_times_dq_equals_nle_minus_gravity(name):
    def f(r, m, d, q, qp, dq, ddq, tau):
        ref = pin.nonLinearEffects(m, d, qp, dq) - pin.computeGeneralizedGravity(m, d, qp)
        return rel_err(ca.mtimes(r.coriolis(q, dq), dq), ref)
    assert worst(name, f) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_forward_dynamics_equals_aba(name):
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(
        r.forward_dynamics(q, dq, tau), pin.aba(m, d, qp, dq, tau))) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_fk_equals_frame_placement(name):
    def f(r, m, d, q, qp, dq, ddq, tau):
        pin.framesForwardKinematics(m, d, qp)
        return rel_err(r.fk(q), d.oMf[m.getFrameId(r.ee_frame)].homogeneous)
    assert worst(name, f) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_jacobian_equals_local_world_aligned_frame_jacobian(name):
    def f(r, m, d, q, qp, dq, ddq, tau):
        pin.computeJointJacobians(m, d, qp)
        pin.updateFramePlacements(m, d)
        J = pin.getFrameJacobian(m, d, m.getFrameId(r.ee_frame), pin.LOCAL_WORLD_ALIGNED)
        return rel_err(r.jacobian(q), J)
    assert worst(name, f) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_friction_is_urdf_damping_and_coulomb(name):
    def f(r, m, d, q, qp, dq, ddq, tau):
        return rel_err(r.friction(dq), m.damping * dq + m.friction * np.sign(dq))
    assert worst(name, f) < TOL


def test_panda_has_prismatic_and_kinova_continuous_joints():
    # the reference set really exercises both joint kinds
    assert "prismatic" in robot("panda").joint_types and "continuous" in robot("kinova").joint_types


def test_kinova_continuous_joint_is_one_angle():
    r = robot("kinova")
    assert r.nq == 6
    assert r.pin_model.nq == 9
