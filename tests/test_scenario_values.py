"""Scenario components by value (issue 10): explicit parameter scales applied as given, payloads
of zero and one-instant intervals accepted, descriptions that name every setting, and results
whose metadata carries numpy values through save / load."""

import numpy as np
import pytest
from helpers import robot

from symctl.control import PID
from symctl import errors
from symctl.sim import (InputDisturbance, InputLimit, MeasurementNoise, OutputDisturbance, ParameterUncertainty,
                        PayloadChange, Scenario, SimResult, simulate)
from symctl.traj import multi_step


@pytest.fixture(scope="module")
def arm():
    return robot("planar2dof")


def _params(arm, *components, runs=3):
    sc = Scenario(*components)
    return sc.prepare(runs, arm.nq, 0.01, arm.effort_limits, arm.nominal_parameters, 0)


@pytest.mark.parametrize("scales", [1.5, [0.5, 2.0], [[0.5, 2.0], [1.0, 1.0], [3.0, 0.25]]])
def test_explicit_parameter_scales_multiply_the_link_parameters_as_given(arm, scales):
    p0 = np.asarray(arm.nominal_parameters, float)
    P = _params(arm, ParameterUncertainty(scales=scales))
    want = np.tile(p0, (3, 1))
    want[:, 1:] *= np.broadcast_to(np.asarray(scales, float), (3, 2))
    assert np.array_equal(P, want)


def test_zero_payload_and_an_instant_interval_are_accepted(arm):
    P = _params(arm, PayloadChange(0.0), InputDisturbance(1.0, "step", (0.5, 0.5)), OutputDisturbance(0.1, (0.2, 0.2)))
    assert P[:, 0].tolist() == [0.0, 0.0, 0.0]
    assert P.shape == (3, 3)


def test_payload_mass_per_run_is_used_per_run(arm):
    P = _params(arm, PayloadChange([0.1, 0.2, 0.3]))
    assert P[:, 0].tolist() == [0.1, 0.2, 0.3]


def test_descriptions_name_every_setting():
    sc = Scenario(PayloadChange([0.1, 0.2]), ParameterUncertainty(spread=0.2), ParameterUncertainty(scales=[1.0, 2.0]),
                  InputDisturbance(2.0, "sine", frequency=3.0, phase=0.5, joints=[1]),
                  MeasurementNoise(0.001, 1e-6, clip=0.01), name="all")
    d = sc.describe()
    assert d == {"name": "all", "components": [
        {"type": "PayloadChange", "mass": [0.1, 0.2]},
        {"type": "ParameterUncertainty", "spread": 0.2},
        {"type": "ParameterUncertainty", "spread": 0.1, "scales": [1.0, 2.0]},
        {"type": "InputDisturbance", "amplitude": 2.0, "kind": "sine", "interval": None, "frequency": 3.0, "phase": 0.5,
         "relative": False, "joints": [1]},
        {"type": "MeasurementNoise", "mean": 0.001, "variance": 1e-6, "clip": 0.01, "joints": None,
         "distribution": "gaussian"}]}


def test_result_metadata_with_numpy_values_survives_save_and_load(arm, tmp_path):
    ref = multi_step([[0.1, 0.2]], [0.05], 0.01)
    res = simulate(arm, PID(2, 10.0, 0.0, 1.0, 0.01), ref, scenario=Scenario(ParameterUncertainty(scales=np.array([1.0, 2.0]))))
    res.meta["extra"] = {"a": np.float64(1.5), "b": np.arange(3), "c": np.int64(7)}
    back = SimResult.load(res.save(tmp_path / "r.npz"))
    assert back.meta["extra"] == {"a": 1.5, "b": [0, 1, 2], "c": 7}
    assert back.meta["scenario"]["components"][0]["scales"] == [1.0, 2.0]
    assert np.array_equal(back.q, res.q)


def test_parameter_uncertainties_compound_and_record_what_they_drew(arm):
    a, b = ParameterUncertainty(scales=2.0), ParameterUncertainty(spread=0.3)
    P = _params(arm, a, b)
    p0 = np.asarray(arm.nominal_parameters, float)
    assert np.allclose(P[:, 1:], p0[1:] * 2.0 * b.drawn)
    assert a.drawn.tolist() == [[2.0, 2.0]] * 3
    assert bool(np.all((b.drawn >= 0.7) & (b.drawn <= 1.3)))


def _one_step_inputs(arm, component, t):
    sc = Scenario(component)
    sc.prepare(2, arm.nq, 0.01, arm.effort_limits, arm.nominal_parameters, 0)
    return sc.input(int(round(t / 0.01)), t, np.zeros((2, arm.nq)))


def test_input_disturbance_values_masked_joints_relative_and_sine_phase(arm):
    lim = np.asarray(arm.effort_limits, float)
    step = _one_step_inputs(arm, InputDisturbance(1.5, "step", (0.1, 0.2), joints=[1]), 0.15)
    before = _one_step_inputs(arm, InputDisturbance(1.5, "step", (0.1, 0.2)), 0.05)
    end = _one_step_inputs(arm, InputDisturbance(1.5, "step", (0.1, 0.2)), 0.2)
    rel = _one_step_inputs(arm, InputDisturbance(-0.2, "constant", relative=True), 0.0)
    sine = _one_step_inputs(arm, InputDisturbance(2.0, "sine", frequency=3.0, phase=0.4), 0.25)
    assert step.tolist() == [[0.0, 1.5], [0.0, 1.5]]
    assert float(np.abs(before).max()) == 0.0
    assert float(np.abs(end).max()) == 0.0
    assert np.allclose(rel, -0.2 * lim)
    assert np.allclose(sine, 2.0 * np.sin(3.0 * 0.25 + 0.4))


def test_output_disturbance_is_absolute_unless_relative_and_off_at_the_interval_end(arm):
    def out(c, t, y):
        sc = Scenario(c)
        sc.prepare(1, arm.nq, 0.01, arm.effort_limits, arm.nominal_parameters, 0)
        return sc.measure(int(round(t / 0.01)), t, y)

    y = np.array([[0.4, -0.2]])
    assert np.allclose(out(OutputDisturbance(0.1, (0.0, 0.5)), 0.1, y), [[0.5, -0.1]], atol=1e-15)
    assert np.allclose(out(OutputDisturbance(0.5, (0.0, 0.5), True), 0.1, y), [[0.6, -0.3]], atol=1e-15)
    assert out(OutputDisturbance(0.1, (0.0, 0.5)), 0.5, y).tolist() == [[0.4, -0.2]]


def test_noise_free_measurement_and_a_clip_of_half_a_radian_are_accepted(arm):
    y = np.array([[0.4, -0.2]])
    sc = Scenario(MeasurementNoise(0.0, 0.0), MeasurementNoise(0.0, 1.0, clip=0.5))
    sc.prepare(1, arm.nq, 0.01, arm.effort_limits, arm.nominal_parameters, 0)
    m = sc.measure(0, 0.0, y)
    assert bool(np.all(np.abs(m - y) <= 0.5)) and bool(np.any(m != y))


def test_results_are_saved_compressed(arm, tmp_path):
    import zipfile

    ref = multi_step([[0.1, 0.2]], [0.05], 0.01)
    path = simulate(arm, PID(2, 10.0, 0.0, 1.0, 0.01), ref).save(tmp_path / "r.npz")
    with zipfile.ZipFile(path) as zf:
        assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_DEFLATED}


def test_a_relative_disturbance_may_skip_an_unlimited_joint_but_not_act_on_it(tmp_path):
    """Relative amplitudes are fractions of the effort limit: a joint without one is refused only
    where the disturbance acts (masked out or zero amplitude is fine)."""
    import symctl
    from symctl import errors

    p = tmp_path / "u.urdf"
    p.write_text("""<?xml version="1.0"?><robot name="u"><link name="base"/>
<link name="a"><inertial><origin xyz="0.5 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<link name="b"><inertial><origin xyz="0.5 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
<joint name="j2" type="continuous"><parent link="a"/><child link="b"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
</robot>""")
    r = symctl.load_robot(p)

    def prep(c):
        sc = Scenario(c)
        sc.prepare(1, 2, 0.01, r.effort_limits, r.nominal_parameters, 0)
        return sc.input(0, 0.0, np.zeros((1, 2)))

    masked = prep(InputDisturbance(-0.2, "constant", relative=True, joints=[0]))
    zero = prep(InputDisturbance([-0.2, 0.0], "constant", relative=True))
    with pytest.raises(errors.InputError, match=r"InputDisturbance.relative: got True, expected joints with a finite "
                                                r"effort limit \(joints \[1\] have none"):
        prep(InputDisturbance(-0.2, "constant", relative=True))
    assert masked.tolist() == [[-2.0, 0.0]]
    assert zero.tolist() == [[-2.0, 0.0]]


def test_descriptions_after_a_run_hold_settings_only_and_plain_lists(arm, tmp_path):
    from pathlib import Path

    comps = (InputDisturbance(np.array([1.0, 2.0]), "constant", (0.5, 0.6)), ParameterUncertainty(spread=0.2))
    ref = multi_step([[0.1, 0.2]], [0.03], 0.01)
    res = simulate(arm, PID(2, 10.0, 0.0, 1.0, 0.01), ref, scenario=Scenario(*comps), backend="vm")
    d = [c.describe() for c in comps]
    res.meta["where"] = Path("some/dir")  # not JSON: saved as its text
    back = SimResult.load(res.save(tmp_path / "r.npz"))
    assert d[0] == ({"type": "InputDisturbance", "amplitude": [1.0, 2.0], "kind": "constant", "interval": (0.5, 0.6),
         "frequency": 1.0, "phase": 0.0, "relative": False, "joints": None})
    assert d[1] == {"type": "ParameterUncertainty", "spread": 0.2}
    assert back.meta["where"] == "some/dir"


def test_a_constant_disturbance_ignores_its_interval(arm):
    u = _one_step_inputs(arm, InputDisturbance(1.5, "constant", (0.5, 0.6)), 0.0)
    assert u.tolist() == [[1.5, 1.5], [1.5, 1.5]]


# -- uniform measurement noise (issue 27: section 2.4.4's "amplitude 5 degrees" read as a uniform draw) --

def _noise(arm, comp, runs=4000, samples=5):
    sc = Scenario(comp)
    sc.prepare(runs, arm.nq, 0.01, arm.effort_limits, arm.nominal_parameters, 0)
    return np.stack([sc.measure(k, 0.01 * k, np.zeros((runs, arm.nq))) for k in range(samples)])


def test_uniform_noise_stays_within_its_half_width_around_the_mean(arm):
    w = _noise(arm, MeasurementNoise(8.93e-4, clip=0.0873, distribution="uniform")) - 8.93e-4
    assert float(np.abs(w).max()) <= 0.0873
    assert float(np.abs(w).max()) > 0.087


def test_uniform_noise_has_variance_half_width_squared_over_three(arm):
    w = _noise(arm, MeasurementNoise(0.0, clip=0.0873, distribution="uniform"))
    assert float(w.var()) == pytest.approx(0.0873**2 / 3, rel=0.02)


def test_uniform_noise_acts_only_on_its_joints(arm):
    w = _noise(arm, MeasurementNoise(0.0, clip=0.1, joints=[1], distribution="uniform"), runs=10)
    assert float(np.abs(w[..., 0]).max()) == 0.0
    assert float(np.abs(w[..., 1]).max()) > 0


@pytest.mark.parametrize("kw, field", [({"distribution": "uniform"}, "MeasurementNoise.clip"),
                                       ({"distribution": "uniform", "clip": 0.1, "variance": 1e-3},
                                        "MeasurementNoise.variance"),
                                       ({"distribution": "laplace", "variance": 1e-3}, "MeasurementNoise.distribution")])
def test_bad_noise_distributions_are_named(kw, field):
    with pytest.raises(errors.InputError) as exc:
        MeasurementNoise(**kw)
    assert exc.value.field == field


# -- lowered torque limits (issue 27: "limited by adding -20 %" read as limits at 80 %) ------------

def _drive(arm, comp, t, u):
    sc = Scenario(comp)
    sc.prepare(1, arm.nq, 0.01, arm.effort_limits, arm.nominal_parameters, 0)
    return sc.drive(0, t, np.zeros((1, arm.nq)), np.atleast_2d(u))


def test_lowered_limits_saturate_the_torque_during_their_interval(arm):
    lim = np.asarray(arm.effort_limits, float)
    got = _drive(arm, InputLimit(0.8, (1.5, 2.5)), 2.0, 2 * lim)
    np.testing.assert_allclose(got[0], 0.8 * lim, rtol=1e-15)


def test_lowered_limits_leave_the_torque_alone_outside_their_interval(arm):
    u = 0.95 * np.asarray(arm.effort_limits, float)
    assert np.array_equal(_drive(arm, InputLimit(0.8, (1.5, 2.5)), 2.5, u)[0], u)


def test_lowered_limits_saturate_negative_torques_and_spare_other_joints(arm):
    lim = np.asarray(arm.effort_limits, float)
    got = _drive(arm, InputLimit(0.5, joints=[0]), 0.0, -0.9 * lim)
    np.testing.assert_allclose(got[0], [-0.5 * lim[0], -0.9 * lim[1]], rtol=1e-15)


def test_lowered_limits_in_closed_loop_bound_the_applied_torque(arm):
    ref = multi_step([[1.0, 1.0]], [1.0], 0.01)
    res = simulate(arm, PID(2, 400.0, 0.0, 5.0, 0.01), ref, scenario=Scenario(InputLimit(0.8, (0.2, 0.6))))
    lim = np.asarray(arm.effort_limits, float)
    during = (res.t[:-1] >= 0.2) & (res.t[:-1] < 0.6)
    assert float(np.abs(res.u[0, during]).max(axis=0)[0]) <= 0.8 * lim[0] * (1 + 1e-12)
    assert float(np.abs(res.u[0, ~during]).max(axis=0)[0]) > 0.8 * lim[0]


@pytest.mark.parametrize("scale", [0.0, 1.2, -0.5, "0.8", True])
def test_a_limit_scale_outside_0_1_is_named(scale):
    with pytest.raises(errors.InputError) as exc:
        InputLimit(scale)
    assert exc.value.field == "InputLimit.scale"


# -- every component checks what it can at construction --------------------------------------------

@pytest.mark.parametrize("make, field", [
    (lambda: PayloadChange(-1.0), "PayloadChange.mass"),
    (lambda: PayloadChange([[0.1, 0.2]]), "PayloadChange.mass"),
    (lambda: PayloadChange(np.nan), "PayloadChange.mass"),
    (lambda: PayloadChange("1 kg"), "PayloadChange.mass"),
    (lambda: PayloadChange(1.0, during=[(2.0, 1.0)]), "PayloadChange.during"),
    (lambda: PayloadChange(1.0, during=[(0.0, 2.0), (1.0, 3.0)]), "PayloadChange.during"),
    (lambda: PayloadChange(1.0, during="always"), "PayloadChange.during"),
    (lambda: ParameterUncertainty(spread=1.5), "ParameterUncertainty.spread"),
    (lambda: ParameterUncertainty(scales=[-1.0, 1.0]), "ParameterUncertainty.scales"),
    (lambda: ParameterUncertainty(scales=np.ones((2, 2, 2))), "ParameterUncertainty.scales"),
    (lambda: InputDisturbance(amplitude=np.nan), "InputDisturbance.amplitude"),
    (lambda: InputDisturbance(amplitude=[[1.0]]), "InputDisturbance.amplitude"),
    (lambda: InputDisturbance(1.0, relative="yes"), "InputDisturbance.relative"),
    (lambda: InputDisturbance(1.0, joints=[0, 0]), "InputDisturbance.joints"),
    (lambda: InputDisturbance(1.0, joints=[-1]), "InputDisturbance.joints"),
    (lambda: InputDisturbance(1.0, joints="0"), "InputDisturbance.joints"),
    (lambda: InputLimit(0.5, joints=[True]), "InputLimit.joints"),
    (lambda: OutputDisturbance(amplitude="big"), "OutputDisturbance.amplitude"),
    (lambda: OutputDisturbance(0.1, relative=1), "OutputDisturbance.relative"),
    (lambda: OutputDisturbance(0.1, joints=[]), "OutputDisturbance.joints"),
    (lambda: MeasurementNoise(mean=np.inf), "MeasurementNoise.mean"),
    (lambda: MeasurementNoise(variance=np.ones((2, 2))), "MeasurementNoise.variance"),
    (lambda: MeasurementNoise(variance=1e-4, joints=[1.5]), "MeasurementNoise.joints"),
])
def test_a_component_refuses_a_bad_setting_when_it_is_built(make, field):
    with pytest.raises(errors.InputError) as exc:
        make()
    assert exc.value.field == field


@pytest.mark.parametrize("component", [
    InputDisturbance(1.0, kind="step", interval=(5.0, 6.0)),
    InputDisturbance(1.0, kind="sine", interval=(-2.0, -1.0)),
    InputLimit(0.5, interval=(0.2, 0.3)),
    OutputDisturbance(0.1, interval=(0.105, 0.109)),
    PayloadChange(1.0, during=[(0.0, 0.05), (1.0, 2.0)]),
])
def test_an_interval_that_holds_no_sample_of_the_run_warns(arm, component):
    """The run: 11 samples, t = 0 .. 0.1 s (the payload's second interval is the one outside)."""
    sc = Scenario(component)
    with pytest.warns(errors.SymctlWarning, match=r"holds none of the run's samples"):
        sc.prepare(2, arm.nq, 0.01, arm.effort_limits, arm.nominal_parameters, 0, samples=11)


@pytest.mark.parametrize("component", [
    InputDisturbance(1.0, kind="step", interval=(0.1, 6.0)),
    InputDisturbance(1.0, kind="constant", interval=(5.0, 6.0)),
    OutputDisturbance(0.1, interval=(0.0, 0.0001)),
    InputLimit(0.5),
])
def test_an_interval_that_holds_a_sample_does_not_warn(arm, component):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Scenario(component).prepare(2, arm.nq, 0.01, arm.effort_limits, arm.nominal_parameters, 0, samples=11)


def test_simulate_warns_about_an_interval_after_the_run(arm):
    from symctl.sim import simulate

    ref = multi_step([[0.1, 0.1]], [0.1], 0.01)
    with pytest.warns(errors.SymctlWarning, match=r"InputDisturbance.interval: the interval \[5, 6\)"):
        simulate(arm, PID(2, 10.0, 0.0, 1.0, 0.01), ref, scenario=Scenario(InputDisturbance(1.0, interval=(5.0, 6.0))))


def test_two_untimed_payload_changes_warn_that_the_last_one_wins(arm):
    with pytest.warns(errors.SymctlWarning, match=r"components \[0, 2\] are untimed PayloadChange"):
        sc = Scenario(PayloadChange(1.0), InputDisturbance(0.0), PayloadChange(2.0))
    P = sc.prepare(2, arm.nq, 0.01, arm.effort_limits, arm.nominal_parameters, 0)
    assert P[:, 0].tolist() == [2.0, 2.0]


def test_an_untimed_and_a_timed_payload_change_do_not_warn():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Scenario(PayloadChange(1.0), PayloadChange(2.0, during=[(0.1, 0.2)]))
