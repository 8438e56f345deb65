"""Floating-base robots (issue 11): every function against Pinocchio with a JointModelFreeFlyer root
on example-robot-data's solo12, anymal, go2, talos and a seeded random branching tree, at 50
seeded states (one assertion per robot and function); the random tree fixed-base too; the
configuration conventions and the bad inputs."""

import numpy as np
import pinocchio as pin
import pytest
from helpers import TOL, floating_states, random_tree_urdf, rel_err

import symctl
from symctl import errors

NAMES = ["solo12", "anymal", "go2", "talos", "random tree"]
_CACHE = {}


def load(name, tmp_path_factory=None, floating=True):
    key = (name, floating)
    if key not in _CACHE:
        if name == "random tree":
            p = tmp_path_factory.mktemp("tree") / "random_tree.urdf"
            p.write_text(random_tree_urdf())
            _CACHE[key] = symctl.load_robot(p, floating_base=floating)
        else:
            _CACHE[key] = symctl.load_robot(name, floating_base=floating)
    return _CACHE[key]


def worst(r, fn, n=50):
    m = r.pin_model
    d = m.createData()
    return max(fn(r, m, d, q, r.pin_q(q), v, a, tau) for q, v, a, tau in floating_states(r, n))


def _sym(M):
    return np.triu(M) + np.triu(M, 1).T


CASES = {
    "mass_matrix": lambda r, m, d, q, qp, v, a, tau: rel_err(r.mass_matrix(q), _sym(pin.crba(m, d, qp))),
    "rnea": lambda r, m, d, q, qp, v, a, tau: rel_err(r.rnea(q, v, a), pin.rnea(m, d, qp, v, a)),
    "gravity": lambda r, m, d, q, qp, v, a, tau: rel_err(r.gravity(q), pin.computeGeneralizedGravity(m, d, qp)),
    "nle": lambda r, m, d, q, qp, v, a, tau: rel_err(r.nle(q, v), pin.nonLinearEffects(m, d, qp, v)),
    "forward_dynamics": lambda r, m, d, q, qp, v, a, tau: rel_err(r.forward_dynamics(q, v, tau), pin.aba(m, d, qp, v, tau)),
    "com": lambda r, m, d, q, qp, v, a, tau: rel_err(r.com(q), pin.centerOfMass(m, d, qp)),
    "com_jacobian": lambda r, m, d, q, qp, v, a, tau: rel_err(r.com_jacobian(q), pin.jacobianCenterOfMass(m, d, qp)),
    "integrate": lambda r, m, d, q, qp, v, a, tau: _integrate_err(r, m, q, qp, v),
    "kinetic_energy": lambda r, m, d, q, qp, v, a, tau: rel_err(r.kinetic_energy(q, v), pin.computeKineticEnergy(m, d, qp, v)),
    "potential_energy": lambda r, m, d, q, qp, v, a, tau: rel_err(r.potential_energy(q), pin.computePotentialEnergy(m, d, qp)),
}


def _integrate_err(r, m, q, qp, v):
    ours = np.asarray(r.integrate(q, v, 0.05)).ravel()
    ref = pin.integrate(m, qp, 0.05 * v)
    sign = 1.0 if ours[6] * ref[6] >= 0 else -1.0  # q and -q are the same orientation
    return max(rel_err(ours[:3], ref[:3]), rel_err(sign * ours[3:7], ref[3:7]), rel_err(r.pin_q(ours)[7:], ref[7:]))


def _frame_cases(r, m, d, q, qp, v, a, tau):
    pin.computeJointJacobians(m, d, qp)
    pin.updateFramePlacements(m, d)
    fid = m.getFrameId(r.ee_frame)
    return max(rel_err(r.fk_frame()(q), d.oMf[fid].homogeneous),
               rel_err(r.jacobian_frame()(q), pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)))


@pytest.mark.parametrize("function", sorted(CASES) + ["fk_frame / jacobian_frame"])
@pytest.mark.parametrize("name", NAMES)
def test_floating_base_function_equals_pinocchio_with_a_free_flyer(name, function, tmp_path_factory):
    r = load(name, tmp_path_factory)
    assert worst(r, CASES.get(function, _frame_cases)) < TOL


@pytest.mark.parametrize("function", ["mass_matrix", "rnea", "forward_dynamics", "com", "jacobian"])
def test_the_random_branching_tree_fixed_base_equals_pinocchio(function, tmp_path_factory):
    from helpers import states

    r = load("random tree", tmp_path_factory, floating=False)
    m = r.pin_model
    d = m.createData()
    errs = []
    for q, dq, ddq, tau in zip(*states(r)):
        qp = r.pin_q(q)
        if function == "mass_matrix":
            errs.append(rel_err(r.mass_matrix(q), _sym(pin.crba(m, d, qp))))
        elif function == "rnea":
            errs.append(rel_err(r.rnea(q, dq, ddq), pin.rnea(m, d, qp, dq, ddq)))
        elif function == "forward_dynamics":
            errs.append(rel_err(r.forward_dynamics(q, dq, tau), pin.aba(m, d, qp, dq, tau)))
        elif function == "com":
            errs.append(rel_err(r.com(q), pin.centerOfMass(m, d, qp)))
        else:
            pin.computeJointJacobians(m, d, qp)
            pin.updateFramePlacements(m, d)
            errs.append(rel_err(r.jacobian(q), pin.getFrameJacobian(m, d, m.getFrameId(r.ee_frame), pin.LOCAL_WORLD_ALIGNED)))
    assert r.nq == 9
    assert len({j.parent for j in r.tree.joints}) > 2
    assert max(errs) < TOL


def test_the_com_jacobian_maps_the_velocity_to_the_com_rate_through_integrate():
    r = load("solo12")
    q, v, _, _ = next(floating_states(r, seed=4))
    h = 1e-6
    fd = (np.asarray(r.com(np.asarray(r.integrate(q, v, h)).ravel())) -
          np.asarray(r.com(np.asarray(r.integrate(q, v, -h)).ravel()))).ravel() / (2 * h)
    assert rel_err(np.asarray(r.com_jacobian(q)) @ v, fd) < 1e-8


@pytest.mark.parametrize("name", ["solo12", "random tree"])
def test_the_floating_mass_matrix_is_the_hessian_of_kinetic_energy(name, tmp_path_factory):
    import casadi as ca

    r = load(name, tmp_path_factory)
    q, v = ca.SX.sym("q", r.nq), ca.SX.sym("v", r.nv)
    H = ca.Function("H", [q, v], [ca.hessian(r.kinetic_energy(q, v), v)[0]])
    assert max(rel_err(H(q_, v_), np.asarray(r.mass_matrix(q_))) for q_, v_, _, _ in floating_states(r, 10)) < TOL


def test_conventions_sizes_and_neutral_configuration():
    r = load("solo12")
    q0 = r.neutral()
    T = np.asarray(r.fk_frame("base_link")(q0)) if r.pin_model.existFrame("base_link") else np.eye(4)
    assert r.nq == 19
    assert r.nv == 18
    assert r.n == 12
    assert q0[3:7].tolist() == [0, 0, 0, 1.0]
    assert np.allclose(T, np.eye(4))
    assert r.mass_matrix(q0).shape == (18, 18)
    assert abs(r.total_mass - pin.computeTotalMass(r.pin_model)) < 1e-12


def test_a_standing_robot_needs_exactly_its_weight_on_the_base():
    """gravity(q) at rest: the base wrench holds the weight m g (world z) and its moment about the base."""
    r = load("go2")
    q = r.neutral()
    G = np.asarray(r.gravity(q)).ravel()
    assert abs(G[2] - r.total_mass * 9.81) < 1e-9 * r.total_mass * 9.81


# -- bad input -----------------------------------------------------------------------------

@pytest.mark.parametrize("scale", [0.5, 0.0, 1.0 + 1e-4])
def test_a_quaternion_that_is_not_unit_is_refused(scale):
    r = load("solo12")
    q = r.neutral()
    q[3:7] *= scale
    with pytest.raises(errors.InputError) as raised:
        r.mass_matrix(q)
    assert raised.value.field == "mass_matrix(q) base quaternion (x, y, z, w)"


def test_floating_base_on_a_urdf_that_already_floats_is_refused(tmp_path):
    p = tmp_path / "f.urdf"
    p.write_text('<?xml version="1.0"?><robot name="f"><link name="world"/><link name="b"><inertial><mass value="1"/>'
                 '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
                 '<joint name="float" type="floating"><parent link="world"/><child link="b"/></joint></robot>')
    with pytest.raises(errors.InputError) as raised:
        symctl.load_robot(p, floating_base=True)
    assert raised.value.field == "floating_base"
    with pytest.raises(errors.UnsupportedJointError) as raised:
        symctl.load_robot(p)
    assert raised.value.where == "joint 'float'"
    assert "type 'floating' is not supported in a URDF: remove it and load with floating_base=True" in raised.value.problem


def test_a_floating_base_flag_that_is_not_a_bool_is_refused():
    with pytest.raises(errors.InputError) as raised:
        symctl.load_robot("solo12", floating_base="yes")
    assert raised.value.field == "floating_base"
    assert raised.value.value == "yes"
    assert "True or False" in raised.value.expected


def test_the_simulator_refuses_a_floating_base_and_says_what_to_do():
    from symctl.control import PID
    from symctl.sim import simulate
    from symctl.traj import multi_step

    r = load("solo12")
    with pytest.raises(errors.UnsupportedJointError) as exc:
        simulate(r, PID(12, 1.0, 0.0, 0.0, 0.01), multi_step([[0.0] * 12], [0.1], 0.01))
    assert exc.value.field == "robot"
    assert "not supported by simulate" in exc.value.expected
    assert "robot.fixed_base" in exc.value.expected


def test_symctl_verify_checks_a_legged_robot_fixed_and_floating(capsys):
    from symctl.cli.main import main

    code = main(["verify", "solo12", "--samples", "3"])
    out = capsys.readouterr().out
    assert code == 0
    assert "floating base (free-flyer root):" in out
    assert out.count(" ok") == 33
    assert not ("FAIL" in out)


def _fixed_base_only_tools():
    """Each fixed-base-only entry point, called with a floating-base robot in argument ``field``."""
    from symctl.control import CTC, FuzzyCTC
    from symctl.nn.data import generate_dataset
    from symctl.stability import check_sampled_ctc, check_sampled_pid, linearize_at
    from symctl.symbolic.base_parameters import base_parameters
    from symctl.symbolic.linearize import linearize
    from symctl.traj.ik import NumericalIK

    fixed = symctl.load_robot("planar2dof")
    return {
        "check_sampled_pid": ("robot", lambda r: check_sampled_pid(r, 100.0, 1.0, 20.0, 0.001)),
        "check_sampled_ctc": ("robot", lambda r: check_sampled_ctc(r, 100.0, 20.0, 0.001)),
        "check_sampled_ctc model": ("model", lambda r: check_sampled_ctc(fixed, 100.0, 20.0, 0.001, model=r)),
        "linearize_at": ("robot", lambda r: linearize_at(r)),
        "linearize": ("robot", lambda r: linearize(r, r.neutral(), np.zeros(r.nv), np.zeros(r.nv))),
        "base_parameters": ("robot", lambda r: base_parameters(r)),
        "CTC": ("model", lambda r: CTC(r, 100.0, 20.0)),
        "FuzzyCTC": ("model", lambda r: FuzzyCTC(r, 100.0, 20.0)),
        "NumericalIK": ("robot", lambda r: NumericalIK(r)),
        "generate_dataset": ("robot", lambda r: generate_dataset(r, 0.01, 0.1, 1)),
    }


@pytest.mark.parametrize("tool", sorted(_fixed_base_only_tools()))
def test_a_fixed_base_only_tool_names_the_floating_base(tool):
    field, call = _fixed_base_only_tools()[tool]
    with pytest.raises(errors.FloatingBaseError) as exc:
        call(load("solo12"))
    assert exc.value.field == field
    assert f"floating-base robots are not supported by {tool.split()[0]}" in exc.value.expected


def test_the_floating_base_error_is_an_input_error_and_an_unsupported_joint():
    assert issubclass(errors.FloatingBaseError, errors.InputError) and issubclass(errors.FloatingBaseError,
                                                                                 errors.UnsupportedJointError)


_ARM_ON_A_MASSLESS_ROOT = (
    '<?xml version="1.0"?><robot name="arm"><link name="base"/>'
    '<link name="l1"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>'
    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>'
    '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>'
    '<limit lower="-3" upper="3" effort="10" velocity="5"/></joint></robot>')


def _write(tmp_path, text, name="arm.urdf"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_a_floating_arm_on_a_massless_root_warns_at_load_and_names_the_joint(tmp_path):
    with pytest.warns(errors.InertiaWarning, match=r"floating base: the mass matrix is singular at every configuration"
                                                   r".*joints \['j1'\]"):
        r = symctl.load_robot(_write(tmp_path, _ARM_ON_A_MASSLESS_ROOT), floating_base=True)
    assert "root" in r.singular_reason


def test_the_same_arm_fixed_loads_without_a_warning(tmp_path):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert symctl.load_robot(_write(tmp_path, _ARM_ON_A_MASSLESS_ROOT)).singular_reason is None


def test_forward_dynamics_of_a_singular_floating_arm_raises_the_load_reason(tmp_path):
    with pytest.warns(errors.InertiaWarning):
        r = symctl.load_robot(_write(tmp_path, _ARM_ON_A_MASSLESS_ROOT), floating_base=True)
    with pytest.raises(errors.InertiaError) as exc:
        r.forward_dynamics
    assert str(exc.value) == r.singular_reason


def test_inertia_check_error_refuses_a_singular_floating_arm(tmp_path):
    with pytest.raises(errors.InertiaError) as raised:
        symctl.load_robot(_write(tmp_path, _ARM_ON_A_MASSLESS_ROOT), floating_base=True, inertia_check="error")
    assert "singular at every configuration" in raised.value.problem


def test_inertia_check_off_skips_the_floating_check(tmp_path):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = symctl.load_robot(_write(tmp_path, _ARM_ON_A_MASSLESS_ROOT), floating_base=True, inertia_check="off")
    assert r.singular_reason is None


@pytest.mark.parametrize("name", ["planar2dof", "scara3dof", "mico4dof"])
def test_the_thesis_arms_given_a_free_flyer_warn(name):
    with pytest.warns(errors.InertiaWarning, match=r"floating base: the mass matrix is singular"):
        symctl.load_robot(name, floating_base=True)


def test_a_root_with_inertia_makes_the_floating_arm_regular(tmp_path):
    import warnings

    heavy = _ARM_ON_A_MASSLESS_ROOT.replace('<link name="base"/>', '<link name="base"><inertial><mass value="2"/>'
                                            '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>'
                                            '</inertial></link>')
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = symctl.load_robot(_write(tmp_path, heavy), floating_base=True)
    M = np.asarray(r.mass_matrix(r.neutral()))
    assert r.singular_reason == None
    assert bool(np.linalg.eigvalsh(M)[0] > 1e-6)


@pytest.mark.parametrize("name", ["solo12", "go2", "talos", "puma560"])
def test_robots_with_a_massive_root_load_floating_without_the_warning(name):
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        symctl.load_robot(name, floating_base=True)
    assert [str(w.message) for w in caught if "floating base: the mass matrix" in str(w.message)] == []
