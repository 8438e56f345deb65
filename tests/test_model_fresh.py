"""The second-level model functions on robots built inside each test (issue 10's mutation-testing
rule: mutmut maps a lazily built graph only to the first test that builds it, so the tests that
must see a mutant of the graph-building code build their own robot): armature in the derivatives
and the kinetic energy (PUMA 560), a floating branching tree with prismatic joints, one classical
acceleration function per frame, the functions' names, graph sizes, the linearisation."""

import numpy as np
import pinocchio as pin
import pytest
from helpers import TOL, rel_err

import symctl


def _sym(M):
    return np.triu(M) + np.triu(M, 1).T


def test_armature_enters_the_derivatives_and_the_kinetic_energy():
    r = symctl.load_robot("puma560")  # armature Jm G^2 from its metadata
    m, d = r.pin_model, r.pin_model.createData()
    rng = np.random.default_rng(11)
    errs = []
    for _ in range(3):
        q, dq, tau = rng.normal(size=(3, 6))
        qp = r.pin_q(q)
        pin.computeABADerivatives(m, d, qp, dq, tau)
        a, b, c = r.forward_dynamics_derivatives(q, dq, tau)
        errs += [rel_err(a, d.ddq_dq), rel_err(b, d.ddq_dv), rel_err(c, _sym(d.Minv)),
                 rel_err(r.kinetic_energy(q, dq), pin.computeKineticEnergy(m, d, qp, dq))]
    assert float(np.min(r.armature)) > 0
    assert max(errs) < TOL


def test_a_floating_branching_tree_with_prismatic_joints_equals_pinocchio(tmp_path):
    from helpers import floating_states, random_tree_urdf

    p = tmp_path / "tree.urdf"
    p.write_text(random_tree_urdf(seed=5, links=6))
    r = symctl.load_robot(p, floating_base=True)
    m, d = r.pin_model, r.pin_model.createData()
    errs = []
    prismatic = [k for k, j in enumerate(r.tree.joints) if j.kind == "prismatic"]
    below = f"l{prismatic[0] + 1}"  # the body frame of the first prismatic joint's child link
    for q, v, a, tau in floating_states(r, 3, seed=2):
        qp = r.pin_q(q)
        pin.computeJointJacobians(m, d, qp)
        pin.updateFramePlacements(m, d)
        errs += [rel_err(r.mass_matrix(q), _sym(pin.crba(m, d, qp))),
                 rel_err(r.forward_dynamics(q, v, tau), pin.aba(m, d, qp, v, tau)),
                 rel_err(r.kinetic_energy(q, v), pin.computeKineticEnergy(m, d, qp, v))]
        errs += [rel_err(r.jacobian_frame(f)(q), pin.getFrameJacobian(m, d, m.getFrameId(f), pin.LOCAL_WORLD_ALIGNED))
                 for f in (r.ee_frame, below)]
    assert len(prismatic) > 0
    assert max(errs) < TOL


def test_each_frame_has_its_own_classical_acceleration():
    r = symctl.load_robot("ur5")
    m, d = r.pin_model, r.pin_model.createData()
    q, dq, ddq = np.random.default_rng(2).normal(size=(3, 6))
    pin.forwardKinematics(m, d, r.pin_q(q), dq, ddq)
    pin.updateFramePlacements(m, d)
    errs = [rel_err(r.frame_classical_acceleration(q, dq, ddq, f),
                    pin.getFrameClassicalAcceleration(m, d, m.getFrameId(f), pin.LOCAL_WORLD_ALIGNED).vector)
            for f in ("tool0", "forearm_link", "tool0")]
    assert max(errs) < TOL


def test_every_function_names_its_inputs_and_outputs():
    r = symctl.load_robot("planar2dof")
    names = {k: (getattr(r, k).name_in(), getattr(r, k).name_out()) for k in
             ("mass_matrix", "rnea", "forward_dynamics", "friction", "forward_dynamics_derivatives", "rnea_derivatives",
              "regressor", "com", "com_jacobian", "kinetic_energy", "potential_energy")}
    assert names == {"mass_matrix": (["q"], ["M"]), "rnea": (["q", "dq", "ddq"], ["tau"]),
                     "forward_dynamics": (["q", "dq", "tau"], ["ddq"]), "friction": (["dq"], ["F"]),
                     "forward_dynamics_derivatives": (["q", "dq", "tau"], ["d_ddq_dq", "d_ddq_ddq", "d_ddq_dtau"]),
                     "rnea_derivatives": (["q", "dq", "ddq"], ["d_tau_dq", "d_tau_ddq", "d_tau_dddq"]),
                     "regressor": (["q", "dq", "ddq"], ["Y"]), "com": (["q"], ["com"]), "com_jacobian": (["q"], ["J_com"]),
                     "kinetic_energy": (["q", "dq"], ["T"]), "potential_energy": (["q"], ["V"])}


def test_axis_aligned_joints_keep_the_graphs_small():
    """A coordinate-axis joint rotation keeps its structural zeros and ones (Rodrigues on sparse
    constants folds to them): the UR5 mass matrix has 278 SX nodes (docs/benchmarks.md), ABA 1270."""
    r = symctl.load_robot("ur5")
    assert r.mass_matrix.n_nodes() == 278
    assert r.forward_dynamics.n_nodes() == 1270


@pytest.mark.parametrize("name", ["planar2dof", "ur5"])
def test_a_fresh_linearization_equals_central_differences(name):
    r = symctl.load_robot(name)
    n = r.nq
    rng = np.random.default_rng(8)
    q, dq, tau = rng.normal(size=(3, n))
    A, B = r.linearize(q, dq, tau)

    def f(x, u):
        return np.concatenate([x[n:], np.asarray(r.forward_dynamics(x[:n], x[n:], u - np.asarray(r.friction(x[n:])).ravel())).ravel()])
    x, h = np.concatenate([q, dq]), 1e-6
    Af = np.column_stack([(f(x + h * e, tau) - f(x - h * e, tau)) / (2 * h) for e in np.eye(2 * n)])
    assert rel_err(A, Af) < 1e-6 and rel_err(B[n:], np.asarray(r.forward_dynamics_derivatives(q, dq, tau)[2])) < 1e-12
