"""Issue 11, part 1: derivatives, regressor and inertial parameters, centre of mass, energies and
classical acceleration against Pinocchio's own algorithms at 50 seeded states per robot (one
assertion per robot and function, the worst error over the states), and identities that tie them
together (M = Hessian of T in dq, dE/dt = dq . (tau - friction), Y pi = rnea)."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from helpers import ALL_ROBOTS, TOL, rel_err, robot, worst


def _sym(M):
    return np.triu(M) + np.triu(M, 1).T


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_forward_dynamics_derivatives_equal_compute_aba_derivatives(name):
    def f(r, m, d, q, qp, dq, ddq, tau):
        a, b, c = r.forward_dynamics_derivatives(q, dq, tau)
        pin.computeABADerivatives(m, d, qp, dq, tau)
        return max(rel_err(a, d.ddq_dq), rel_err(b, d.ddq_dv), rel_err(c, _sym(d.Minv)))
    assert worst(name, f) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_rnea_derivatives_equal_compute_rnea_derivatives(name):
    def f(r, m, d, q, qp, dq, ddq, tau):
        a, b, c = r.rnea_derivatives(q, dq, ddq)
        pin.computeRNEADerivatives(m, d, qp, dq, ddq)
        return max(rel_err(a, d.dtau_dq), rel_err(b, d.dtau_dv), rel_err(c, _sym(d.M)))
    assert worst(name, f) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_regressor_equals_compute_joint_torque_regressor(name):
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(
        r.regressor(q, dq, ddq), pin.computeJointTorqueRegressor(m, d, qp, dq, ddq))) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_inertial_parameters_are_pinocchios_dynamic_parameters(name):
    r = robot(name)
    m = r.pin_model
    ref = np.concatenate([m.inertias[i].toDynamicParameters() for i in range(1, m.njoints)])
    assert rel_err(r.inertial_parameters(), ref) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_regressor_times_parameters_plus_armature_is_rnea(name):
    pi = robot(name).inertial_parameters()
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(
        np.asarray(r.regressor(q, dq, ddq)) @ pi + r.armature * ddq, np.asarray(r.rnea(q, dq, ddq)).ravel())) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_com_equals_center_of_mass(name):
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(r.com(q), pin.centerOfMass(m, d, qp))) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_com_jacobian_equals_jacobian_center_of_mass(name):
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(
        r.com_jacobian(q), pin.jacobianCenterOfMass(m, d, qp))) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_kinetic_energy_equals_compute_kinetic_energy(name):
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(
        r.kinetic_energy(q, dq), pin.computeKineticEnergy(m, d, qp, dq))) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_potential_energy_equals_compute_potential_energy(name):
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(
        r.potential_energy(q), pin.computePotentialEnergy(m, d, qp))) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_frame_classical_acceleration_equals_pinocchios(name):
    def f(r, m, d, q, qp, dq, ddq, tau):
        pin.forwardKinematics(m, d, qp, dq, ddq)
        pin.updateFramePlacements(m, d)
        ref = pin.getFrameClassicalAcceleration(m, d, m.getFrameId(r.ee_frame), pin.LOCAL_WORLD_ALIGNED).vector
        return rel_err(r.frame_classical_acceleration(q, dq, ddq), ref)
    assert worst(name, f) < TOL


# -- identities ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_mass_matrix_is_the_hessian_of_kinetic_energy_in_dq(name):
    r = robot(name)
    q, dq = ca.SX.sym("q", r.nq), ca.SX.sym("dq", r.nq)
    H = ca.Function("H", [q, dq], [ca.hessian(r.kinetic_energy(q, dq), dq)[0]])
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(H(q, dq), np.asarray(r.mass_matrix(q))), n=10) < TOL


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_energy_rate_is_the_power_of_torque_minus_friction(name):
    """d(T + V)/dt along ddq = FD(q, dq, tau - F(dq)) equals dq . (tau - F(dq))."""
    r = robot(name)
    q, dq, tau = (ca.SX.sym(s, r.nq) for s in ("q", "dq", "tau"))
    E = r.kinetic_energy(q, dq) + r.potential_energy(q)
    ddq = r.forward_dynamics(q, dq, tau - r.friction(dq))
    rate = ca.Function("rate", [q, dq, tau], [ca.jtimes(E, q, dq) + ca.jtimes(E, dq, ddq)])

    def f(r, m, d, q, qp, dq, ddq, tau):
        power = float(dq @ (tau - np.asarray(r.friction(dq)).ravel()))
        return abs(float(rate(q, dq, tau)) - power) / max(1.0, abs(power))
    assert worst(name, f, n=20) < TOL


def test_energy_balance_along_a_simulated_trajectory():
    """E(t_K) - E(0) = integral of dq . (u - F(dq)) dt along an RK4-simulated PD motion of the PUMA
    (trapezoid rule on the 2 ms samples; the 2-DoF arm's fast joint-2 friction mode would need a
    finer quadrature than its samples)."""
    from symctl.control import PID
    from symctl.sim import simulate
    from symctl.traj import sinusoid

    r = robot("puma560")
    ref = sinusoid(0.2, 0.5, 0.5, 0.002, offset=np.zeros(r.nq))
    res = simulate(r, PID(r.nq, 50.0, 0.0, 5.0, 0.002), ref, substeps=8, backend="vm")
    q, dq, u = res.q[0], res.dq[0], res.u[0]
    E = np.array([float(r.kinetic_energy(a, b)) + float(r.potential_energy(a)) for a, b in zip(q, dq)])
    F = [np.asarray(r.friction(v)).ravel() for v in dq]
    work = sum(0.001 * (dq[k] @ (u[k] - F[k]) + dq[k + 1] @ (u[k] - F[k + 1])) for k in range(len(u)))
    assert abs((E[-1] - E[0]) - work) < 1e-5 * np.abs(np.diff(E)).sum()


# -- base parameters ------------------------------------------------------------------------------

def test_planar_arm_base_parameters_are_the_hand_derived_six():
    """2R arm in a vertical plane (both axes z of their frames, joint 2 at l1 = 0.2032 m along x of
    frame 1): only ZZ1, MX1, MY1 (link 1) and ZZ2, MX2, MY2, m2 (link 2) enter the torques, and m2
    only through l1 (Khalil & Dombre's grouping rules): ZZ1R = ZZ1 + l1^2 m2, MX1R = MX1 + l1 m2,
    MY1, ZZ2, MX2, MY2 -- six base parameters."""
    r = robot("planar2dof")
    bp = r.base_parameters(samples=60, seed=1)
    names = r.inertial_parameter_names
    ix = {n: k for k, n in enumerate(names)}
    l1 = 0.2032

    def row(coef):
        c = np.zeros(len(names))
        for k, v in coef.items():
            c[ix[k]] = v
        return c
    hand = np.array([row({"I_zz[joint1]": 1.0, "m[joint2]": l1 ** 2}), row({"mc_x[joint1]": 1.0, "m[joint2]": l1}),
                     row({"mc_y[joint1]": 1.0}), row({"I_zz[joint2]": 1.0}), row({"mc_x[joint2]": 1.0}),
                     row({"mc_y[joint2]": 1.0})])
    # every hand combination lies in the row space of ours (and the dimensions agree)
    C = bp.combination
    resid = max(float(np.linalg.norm(h - np.linalg.lstsq(C.T, h, rcond=None)[0] @ C)) for h in hand)
    assert bp.rank == 6
    assert resid < 1e-9


@pytest.mark.parametrize("name, count", [("ur5", 36), ("planar2dof", 6)])
def test_the_number_of_base_parameters_is_the_known_one(name, count):
    """UR5: 36 (the count reported for UR-type 6R arms with a vertical first axis)."""
    assert robot(name).base_parameters(samples=60, seed=2).rank == count


@pytest.mark.parametrize("name", ["planar2dof", "scara3dof", "mico4dof", "puma560", "ur5", "panda"])
def test_the_base_regressor_reproduces_rnea_at_fresh_states(name):
    r = robot(name)
    bp = r.base_parameters(samples=60, seed=4)
    pib = bp.values(r.inertial_parameters())
    assert worst(name, lambda r, m, d, q, qp, dq, ddq, tau: rel_err(
        bp.regressor(np.asarray(r.regressor(q, dq, ddq))) @ pib + r.armature * ddq,
        np.asarray(r.rnea(q, dq, ddq)).ravel()), n=20) < TOL


def test_base_parameter_names_combine_the_standard_ones_with_their_coefficients():
    bp = robot("planar2dof").base_parameters(samples=60, seed=1)
    assert sorted(bp.names) == sorted(["mc_x[joint2]", "mc_y[joint2]", "mc_x[joint1] + 0.2032*m[joint2]",
                                       "mc_y[joint1]", "I_zz[joint2]", "I_zz[joint1] + 0.0412902*m[joint2]"])


@pytest.mark.parametrize("kw, field", [({"samples": 3}, "samples"), ({"seed": -1}, "seed"), ({"tol": 0.0}, "tol"),
                                       ({"samples": 2.5}, "samples")])
def test_base_parameter_options_are_checked(kw, field):
    from symctl.errors import InputError

    with pytest.raises(InputError, match=rf"^{field}: got "):
        robot("planar2dof").base_parameters(**kw)


@pytest.mark.parametrize("name", ["planar2dof", "scara3dof", "puma560"])
def test_a_tolerance_below_round_off_is_raised_to_the_floor_with_a_warning(name):
    from symctl.errors import SymctlWarning

    r = robot(name)
    with pytest.warns(SymctlWarning, match=r"below the round-off floor"):
        tiny = r.base_parameters(samples=60, seed=2, tol=1e-300)
    assert tiny.rank == r.base_parameters(samples=60, seed=2).rank


def test_a_tolerance_above_the_floor_is_used_without_a_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert robot("planar2dof").base_parameters(samples=60, seed=2, tol=1e-10).rank == 6


@pytest.mark.parametrize("pi, shape", [(np.ones(21), (21,)), (np.ones(19), (19,)), (np.ones((2, 20)), (2, 20)),
                                       (1.0, ())])
def test_base_values_of_a_wrong_length_vector_are_refused(pi, shape):
    from symctl.errors import ShapeError

    bp = robot("planar2dof").base_parameters(samples=60, seed=1)
    with pytest.raises(ShapeError) as exc:
        bp.values(pi)
    assert exc.value.field == "pi"
    assert exc.value.value == shape


def test_base_values_refuse_nan():
    from symctl.errors import NonFiniteError

    pi = np.ones(20)
    pi[3] = np.nan
    with pytest.raises(NonFiniteError) as exc:
        robot("planar2dof").base_parameters(samples=60, seed=1).values(pi)
    assert exc.value.field == "pi"


@pytest.mark.parametrize("Y, shape", [(np.ones((2, 21)), (2, 21)), (np.ones(20), (20,)), (np.ones((3, 2, 19)), (3, 2, 19))])
def test_a_base_regressor_of_the_wrong_shape_is_refused(Y, shape):
    from symctl.errors import ShapeError

    with pytest.raises(ShapeError) as exc:
        robot("planar2dof").base_parameters(samples=60, seed=1).regressor(Y)
    assert exc.value.field == "Y"
    assert exc.value.value == shape


def test_a_base_regressor_with_inf_is_refused():
    from symctl.errors import NonFiniteError

    Y = np.ones((2, 20))
    Y[1, 1] = np.inf
    with pytest.raises(NonFiniteError) as exc:
        robot("planar2dof").base_parameters(samples=60, seed=1).regressor(Y)
    assert exc.value.field == "Y"


def test_a_batch_of_regressors_keeps_its_leading_axes():
    bp = robot("planar2dof").base_parameters(samples=60, seed=1)
    assert bp.regressor(np.ones((5, 2, 20))).shape == (5, 2, 6)


# -- linearisation -----------------------------------------------------------------------------

def _fd_rhs(r, x, u):
    n = r.nq
    q, dq = x[:n], x[n:]
    return np.concatenate([dq, np.asarray(r.forward_dynamics(q, dq, u - np.asarray(r.friction(dq)).ravel())).ravel()])


@pytest.mark.parametrize("name", ["planar2dof", "puma560", "ur5"])
def test_linearization_equals_central_differences_of_the_plant(name):
    r = robot(name)
    rng = np.random.default_rng(5)
    q, dq, tau = rng.normal(size=(3, r.nq))
    A, B = r.linearize(q, dq, tau)
    x = np.concatenate([q, dq])
    h = 1e-6
    Af = np.column_stack([(_fd_rhs(r, x + h * e, tau) - _fd_rhs(r, x - h * e, tau)) / (2 * h) for e in np.eye(2 * r.nq)])
    Bf = np.column_stack([(_fd_rhs(r, x, tau + h * e) - _fd_rhs(r, x, tau - h * e)) / (2 * h) for e in np.eye(r.nq)])
    assert max(rel_err(A, Af), rel_err(B, Bf)) < 1e-6


def test_discrete_linearizations_are_scipys_zoh_and_forward_euler():
    from scipy.signal import cont2discrete

    r = robot("planar2dof")
    q, dq, tau = np.array([0.3, -0.2]), np.array([0.1, 0.4]), np.array([1.0, -0.5])
    A, B = r.linearize(q, dq, tau)
    Ad, Bd = r.linearize(q, dq, tau, Ts=0.01)
    Ae, Be = r.linearize(q, dq, tau, Ts=0.01, method="euler")
    Az, Bz, *_ = cont2discrete((A, B, np.eye(4), np.zeros((4, 2))), 0.01, method="zoh")
    assert (rel_err(Ad, Az) < 1e-12, rel_err(Bd, Bz) < 1e-12, rel_err(Ae, np.eye(4) + 0.01 * A) < 1e-15,
            rel_err(Be, 0.01 * B) < 1e-15) == (True,) * 4


def test_linearization_as_a_statespace_keeps_the_sampling_time():
    import control

    r = robot("planar2dof")
    sc = r.linearize([0.1, 0.2], [0.0, 0.0], [0.5, 0.1], as_statespace=True)
    sd = r.linearize([0.1, 0.2], [0.0, 0.0], [0.5, 0.1], Ts=0.005, as_statespace=True)
    A, _ = r.linearize([0.1, 0.2], [0.0, 0.0], [0.5, 0.1])
    assert isinstance(sc, control.StateSpace)
    assert sc.dt == 0
    assert sd.dt == 0.005
    assert np.array_equal(sc.A, A)
    assert sd.nstates == 4
    assert sd.ninputs == 2


@pytest.mark.parametrize("kw, field", [({"q": [0.1]}, "q"), ({"tau": [np.nan, 0.0]}, "tau"), ({"Ts": 0.0}, "Ts"),
                                       ({"method": "tustin"}, "method")])
def test_linearization_inputs_are_checked(kw, field):
    from symctl import errors

    args = dict(q=[0.1, 0.2], dq=[0.0, 0.0], tau=[0.5, 0.1])
    args.update(kw)
    with pytest.raises((errors.InputError, errors.ShapeError), match=rf"^{field}: got "):
        robot("planar2dof").linearize(**args)


def test_an_unknown_frame_is_named():
    from symctl.errors import InputError

    with pytest.raises(InputError) as raised:
        robot("planar2dof").frame_classical_acceleration([0, 0], [0, 0], [0, 0], "no_such_frame")
    assert raised.value.field == "frame"
    assert raised.value.value == "no_such_frame"
    assert "one of [" in raised.value.expected


def test_derivatives_of_a_robot_with_a_singular_mass_matrix_are_refused(tmp_path):
    """A massless link: M is singular, so forward dynamics and its derivatives are undefined."""
    import warnings

    import symctl
    from symctl import errors

    p = tmp_path / "s.urdf"
    p.write_text('<?xml version="1.0"?><robot name="s"><link name="base"/><link name="a"/>'
                 '<joint name="j" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>'
                 '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = symctl.load_robot(p)
    with pytest.raises(errors.InertiaError) as raised:
        r.forward_dynamics_derivatives([0.1], [0.0], [0.0])
    assert "mass matrix is singular" in raised.value.problem
    assert np.asarray(r.rnea_derivatives([0.1], [0.0], [0.0])[2]).tolist() == [[0.0]]


@pytest.mark.parametrize("method, Ts", [("zoh", 1e3), ("zoh", 1e200), ("euler", 1e306)])
def test_a_sampling_time_whose_discretisation_overflows_is_named(method, Ts):
    """At this point the arm has an unstable real mode (+1.17 1/s): exp(A 1000) overflows."""
    from symctl.errors import InputError

    with pytest.raises(InputError) as exc:
        robot("planar2dof").linearize([0.1, 0.2], [0.0, 0.0], [0.5, 0.1], Ts=Ts, method=method)
    assert exc.value.field == "Ts"
    assert exc.value.value == Ts


def test_zoh_of_an_overflowing_pair_is_named():
    from symctl.errors import InputError
    from symctl.symbolic.linearize import zoh

    with pytest.raises(InputError) as exc:
        zoh(np.array([[1.0]]), np.array([[1.0]]), 800.0)
    assert exc.value.field == "Ts"


@pytest.mark.parametrize("flag", [1, 0, "yes", "False", None, 1.0])
def test_as_statespace_accepts_only_booleans(flag):
    from symctl.errors import InputError

    with pytest.raises(InputError) as exc:
        robot("planar2dof").linearize([0.1, 0.2], [0.0, 0.0], [0.5, 0.1], as_statespace=flag)
    assert exc.value.field == "as_statespace"
    assert exc.value.value == flag


def test_as_statespace_accepts_a_numpy_bool():
    A, B = robot("planar2dof").linearize([0.1, 0.2], [0.0, 0.0], [0.5, 0.1], as_statespace=np.False_)
    assert A.shape == (4, 4)
