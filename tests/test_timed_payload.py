"""A payload that attaches and detaches at given times (PayloadChange(during=...), issue 12's
electromagnet), overshoot bounds of ramps, and the trapezoidal profile's arrival times."""

from __future__ import annotations

import numpy as np
import pytest

import symctl
from symctl.control.nnmpc import overshoot_bounds
from symctl.errors import InputError
from symctl.sim import PayloadChange, Plant, Scenario, simulate
from symctl.traj import Reference, trapezoidal


class Hold:
    """A controller that applies a fixed torque (the payload is the only difference between runs)."""

    n = 2

    def reset(self, runs):
        pass

    def step(self, k, y, dy, reference):
        return np.tile([0.3, -0.2], (y.shape[0], 1))


@pytest.fixture(scope="module")
def arm():
    return symctl.load_robot("planar2dof")


def _ref(K=60, Ts=0.01):
    t = np.arange(K) * Ts
    z = np.zeros((K, 2))
    return Reference(t, z, z, z, name="rest")


def _sim(arm, *comps):
    return simulate(arm, Hold(), _ref(), scenario=Scenario(*comps), q0=[0.3, -0.4])


def test_a_payload_held_over_the_whole_run_equals_the_untimed_payload(arm):
    a = _sim(arm, PayloadChange(0.7, during=[(0.0, 10.0)]))
    b = _sim(arm, PayloadChange(0.7))
    assert np.array_equal(a.q, b.q)


def test_before_the_grip_the_run_is_the_nominal_one_and_after_it_is_not(arm):
    a = _sim(arm, PayloadChange(0.7, during=[(0.2, 0.4)]))
    nominal = _sim(arm)
    # the payload acts on the period starting at t = 0.2 (sample 20): q(21) is the first to differ
    assert np.array_equal(a.q[:, :21], nominal.q[:, :21])
    assert bool(np.all(a.q[0, 21] != nominal.q[0, 21]))


def test_the_payload_schedule_equals_a_hand_switched_plant(arm):
    """Sample by sample through the plant with the payload switched by hand (m on [0.2, 0.4)),
    then back to the nominal payload: the released load no longer acts."""
    a = _sim(arm, PayloadChange(0.7, during=[(0.2, 0.4)]), PayloadChange(1.5, during=[(0.45, 0.5)]))
    plant = Plant.cached(arm, 0.01)
    batch = plant.batch(1)
    q, dq = np.array([[0.3, -0.4]]), np.zeros((1, 2))
    out = [q]
    for t in _ref().t[:-1]:
        p = np.array([arm.nominal_parameters])
        if 0.2 <= t < 0.4:
            p[0, 0] = 0.7
        elif 0.45 <= t < 0.5:
            p[0, 0] = 1.5
        q, dq, _ = batch(q, dq, np.array([[0.3, -0.2]]), p)
        out.append(q)
    assert np.max(np.abs(a.q[0] - np.vstack(out))) <= 1e-12


def test_per_run_masses_of_a_timed_payload(arm):
    res = simulate(arm, Hold(), _ref(), runs=2, q0=[0.3, -0.4],
                   scenario=Scenario(PayloadChange([arm.payload, 0.9], during=[(0.1, 0.3)])))
    nominal = _sim(arm)
    assert float(np.max(np.abs(res.q[0] - nominal.q[0]))) <= 1e-13
    assert float(np.max(np.abs(res.q[1] - nominal.q[0]))) > 1e-6


@pytest.mark.parametrize("during", [[(0.3, 0.2)], [(0.0, 0.2), (0.1, 0.3)], [(0.2, 0.3), (0.0, 0.1)], [],
                                    [(0.0, float("nan"))], [0.1, 0.2], "soon", [(0.0, 0.1, 0.2)]])
def test_bad_intervals_are_named(arm, during):
    with pytest.raises(InputError) as raised:
        _sim(arm, PayloadChange(0.5, during=during))
    assert raised.value.field == "PayloadChange.during"
    assert "a list of (t_on, t_off)" in raised.value.expected


def test_two_loads_on_the_gripper_at_once_are_refused(arm):
    with pytest.raises(InputError) as raised:
        _sim(arm, PayloadChange(0.5, during=[(0.0, 0.3)]), PayloadChange(0.2, during=[(0.2, 0.4)]))
    assert raised.value.field == "PayloadChange.during"
    assert raised.value.value == [[0.0, 0.3], [0.2, 0.4]]


def test_a_timed_payload_is_described_with_its_intervals():
    assert PayloadChange(0.5, during=[(1, 2)]).describe() == {"type": "PayloadChange", "mass": 0.5,
                                                              "during": [[1.0, 2.0]]}


def test_negative_timed_masses_are_refused(arm):
    with pytest.raises(InputError) as raised:
        _sim(arm, PayloadChange(-0.5, during=[(0.0, 0.1)]))
    assert raised.value.field == "PayloadChange.mass"
    assert raised.value.value == -0.5


# ---------------------------------------------------------------- overshoot bounds of ramps
def test_overshoot_bounds_of_a_ramp_hold_the_move_target():
    """A ramp 0 -> 1 over samples 1..4 then held, and a ramp down 1 -> 0.5 from sample 8: the bound
    is the move's end value plus 5 % of the move, from its first sample to the next move."""
    q = np.array([0, 0.25, 0.5, 0.75, 1, 1, 1, 1, 0.9, 0.7, 0.5, 0.5], float)[:, None]
    t = np.arange(len(q)) * 0.1
    ref = Reference(t, q, 0 * q, 0 * q)
    lo, hi = overshoot_bounds(ref, 5.0, q0=[0.0])
    want_hi = np.r_[np.inf, np.full(7, 1.05), np.full(4, np.inf)]
    want_lo = np.r_[np.full(8, -np.inf), np.full(4, 0.5 - 0.025)]
    assert np.array_equal(hi[:, 0], want_hi)
    assert np.allclose(lo[:, 0], want_lo, rtol=0, atol=1e-15)


def test_overshoot_bounds_of_trapezoidal_moves_never_cut_the_reference():
    ref = trapezoidal([[0.0, 0.0], [1.0, -0.5], [0.2, -0.5]], 0.8, 2.0, 0.01, dwell=0.2)
    lo, hi = overshoot_bounds(ref, 5.0, q0=ref.q[0])
    assert bool(np.all((ref.q <= hi) & (ref.q >= lo))) is True


# ---------------------------------------------------------------- trapezoidal arrival times
def test_arrival_times_are_the_samples_the_via_points_are_reached():
    via = np.array([[0.0, 0.0, 0.0], [0.6, -0.3, 0.02], [0.6, -0.3, 0.0], [-0.2, 0.4, 0.0]])
    ref = trapezoidal(via, [0.6, 0.6, 0.01], [1.0, 1.0, 0.02], 0.02, dwell=0.5)
    ks = [int(round(a / 0.02)) for a in ref.meta["arrival"]]
    reached = [bool(np.allclose(ref.q[k], v, rtol=0, atol=1e-12)) for k, v in zip(ks, via)]
    before = [bool(np.any(np.abs(ref.q[k - 1] - v) > 1e-9)) for k, v in zip(ks[1:], via[1:])]
    assert reached == [True] * 4
    assert before == [True] * 3


def test_each_move_starts_after_the_dwell_at_its_via_point():
    via = np.array([[0.0], [0.5], [0.1]])
    ref = trapezoidal(via, 0.6, 1.0, 0.02, dwell=0.3)
    starts = [s["start"] for s in ref.meta["segments"]]
    arr = ref.meta["arrival"]
    held = [bool(np.all(ref.q[int(round(a / 0.02)):int(round(s / 0.02)) + 1, 0] == v[0]))
            for a, s, v in zip(arr, starts, via)]
    assert np.allclose(np.array(starts) - np.array(arr[:2]), 0.3)
    assert held == [True, True]


# ---------------------------------------------------------------- edges of the interval rules
def test_an_untimed_change_has_no_intervals():
    assert PayloadChange(0.5).intervals().shape == (0, 2)


@pytest.mark.parametrize("during", [[(0.3, 0.2)], [(0.0, 0.2), (0.1, 0.3)], [(0.0, 0.1), (0.2, 0.3), (0.25, 0.4)],
                                    [[0.0, float("inf")]], [("a", "b")]])
def test_the_refused_intervals_are_quoted_as_given(arm, during):
    with pytest.raises(InputError) as raised:
        _sim(arm, PayloadChange(0.5, during=during))
    assert raised.value.field == "PayloadChange.during"
    assert repr(raised.value.value) == repr(during)
    assert raised.value.expected.startswith("a list of")


def test_an_empty_interval_array_is_refused(arm):
    with pytest.raises(InputError) as raised:
        _sim(arm, PayloadChange(0.5, during=np.zeros((0, 2))))
    assert raised.value.field == "PayloadChange.during"


def test_an_empty_interval_holds_nothing_and_touching_intervals_join(arm):
    nominal, joined = _sim(arm), _sim(arm, PayloadChange(0.7, during=[(0.1, 0.3)]))
    empty = _sim(arm, PayloadChange(0.7, during=[(0.2, 0.2)]))
    touching = _sim(arm, PayloadChange(0.7, during=[(0.1, 0.2), (0.2, 0.3)]))
    assert np.array_equal(empty.q, nominal.q)
    assert np.array_equal(touching.q, joined.q)


def test_one_load_released_as_the_next_is_gripped_is_allowed(arm):
    a = _sim(arm, PayloadChange(0.7, during=[(0.1, 0.2)]), PayloadChange(1.5, during=[(0.2, 0.3)]))
    b = _sim(arm, PayloadChange(0.7, during=[(0.1, 0.2)]), PayloadChange(1.5, during=[(0.2001, 0.3)]))
    assert float(np.max(np.abs(a.q - b.q))) > 0  # the second load acts from its grip on (sample 20)


def test_the_overlap_message_says_what_is_expected(arm):
    with pytest.raises(InputError, match=r"expected intervals of different timed payload changes that do not overlap "
                                         r"\(one load on the gripper at a time\)$"):
        _sim(arm, PayloadChange(0.5, during=[(0.0, 0.3)]), PayloadChange(0.2, during=[(0.2, 0.4)]))


def test_described_intervals_are_floats():
    d = PayloadChange(0.5, during=[(1, 2)]).describe()["during"]
    assert [type(v) for v in d[0]] == [float, float]


def test_plant_parameters_of_an_unprepared_scenario_are_the_given_ones():
    p = np.ones((2, 3))
    assert Scenario(PayloadChange(0.5, during=[(0, 1)])).plant_parameters(0, 0.5, p) is p


def test_a_user_component_sees_the_sampling_time_and_the_nominal_parameters(arm):
    from symctl.sim.scenario import Component

    seen = {}

    class Probe(Component):
        def prepare(self, ctx):
            super().prepare(ctx)
            seen.update(Ts=ctx.Ts, p=np.array(ctx.nominal_parameters), lim=np.array(ctx.effort_limits))

    _sim(arm, Probe())
    assert seen["Ts"] == 0.01
    assert np.array_equal(seen["p"], arm.nominal_parameters)
    assert seen["p"].dtype == np.float64
    assert np.array_equal(seen["lim"], arm.effort_limits)


def test_overshoot_bounds_scale_with_the_move_not_its_end_value():
    """A ramp 0.2 -> 1.0 (a move of 0.8) from sample 1, then a step down to 0.6: bounds 1.0 + 5 % of
    0.8 and 0.6 - 5 % of 0.4; q0 (0.0) is not the value before a move that starts at sample 1."""
    q = np.array([0.2, 0.6, 1.0, 1.0, 0.6, 0.6])[:, None]
    ref = Reference(np.arange(6) * 0.1, q, 0 * q, 0 * q)
    lo, hi = overshoot_bounds(ref, 5.0, q0=[0.0])
    assert np.allclose(hi[:4, 0], [0.2 + 0.05 * 0.2, 1.04, 1.04, 1.04], rtol=0, atol=1e-15)
    assert np.allclose(lo[4:, 0], 0.6 - 0.05 * 0.4, rtol=0, atol=1e-15)
    assert bool(np.all(np.isinf(lo[:4, 0])) and np.all(np.isinf(hi[4:, 0])))


def test_overshoot_bounds_without_q0_start_unbounded_until_the_first_move():
    q = np.array([0.0, 0.5, 1.0, 1.0])[:, None]
    lo, hi = overshoot_bounds(Reference(np.arange(4) * 0.1, q, 0 * q, 0 * q), 5.0)
    assert float(hi[0, 0]) == np.inf
    assert float(lo[0, 0]) == -np.inf
    assert float(hi[1, 0]) == 1.05


def test_scenario_names():
    from symctl.sim import InputDisturbance

    assert Scenario().name == "nominal"
    assert Scenario(PayloadChange(1.0), InputDisturbance(0.1)).name == "PayloadChange+InputDisturbance"
    assert Scenario(PayloadChange(1.0), name="lab").name == "lab"
