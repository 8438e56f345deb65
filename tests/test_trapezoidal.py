"""symctl.traj.trapezoidal (issue 12, thesis 3.3.2a): velocity and acceleration limits, via points
reached on samples and held, the slowest joint time-optimal, the position the integral of the
velocity, triangular moves, and the refused inputs."""

import numpy as np
import pytest

from symctl import errors
from symctl.traj import segment_time, trapezoidal

VIA = [[0.0, 0.0, 0.0], [1.0, -0.2, 0.05], [0.5, 0.5, 0.05], [0.5, 0.5, -0.1]]
VM, AM, TS = [2.0, 1.0, 0.2], [4.0, 3.0, 1.0], 0.01


def test_no_joint_exceeds_its_velocity_or_acceleration_limit():
    r = trapezoidal(VIA, VM, AM, TS, dwell=0.1)
    assert bool(np.all(np.abs(r.dq) <= np.array(VM) * (1 + 1e-12)))
    assert bool(np.all(np.abs(r.ddq) <= np.array(AM) * (1 + 1e-12)))


def test_every_via_point_is_reached_on_a_sample_at_rest_and_held_for_the_dwell():
    r = trapezoidal(VIA, VM, AM, TS, dwell=0.1)
    hits = [np.flatnonzero(np.all(np.abs(r.q - p) < 1e-12, axis=1)) for p in np.array(VIA)]
    # the first via point is held for 10 samples before moving, each later one for 11 (reached + dwell)
    assert [len(h) for h in hits] == [11, 11, 11, 11]
    assert bool(np.all(r.dq[np.concatenate(hits)] == 0.0))


def test_the_position_is_the_integral_of_the_velocity_and_the_velocity_of_the_acceleration():
    """Sample to sample, the exact phase formulas give q(k+1) - q(k) = Ts (dq(k) + dq(k+1)) / 2 and
    dq(k+1) - dq(k) = Ts ddq(k) exactly, except in the intervals a phase boundary falls inside (at
    most two per joint and segment); there the position error is below a_max Ts^2."""
    r = trapezoidal(VIA, VM, AM, TS)
    dq_err = np.abs(np.diff(r.q, axis=0) - TS * 0.5 * (r.dq[1:] + r.dq[:-1]))
    a_err = np.abs(np.diff(r.dq, axis=0) - TS * r.ddq[:-1])
    segments = len(VIA) - 1
    assert float(dq_err.max()) <= max(AM) * TS ** 2
    assert int(np.sum(a_err > 1e-9, axis=0).max()) <= 2 * segments
    assert int(np.sum(dq_err > 1e-12, axis=0).max()) <= 2 * segments


def test_the_time_grid_name_and_metadata():
    r = trapezoidal(VIA, VM, AM, TS, dwell=0.05)
    assert r.t[:3].tolist() == [0.0, TS, 2 * TS]
    assert r.name == "trapezoidal"
    assert sorted(r.meta) == ["a_max", "arrival", "dwell", "kind", "segments", "v_max", "via_points"]
    assert r.meta["kind"] == "trapezoidal"
    assert r.meta["dwell"] == 0.05
    assert len(r.meta["segments"]) == 3
    assert sorted(r.meta["segments"][0]) == ["cruise", "duration", "minimum", "start"]


def test_deceleration_starts_on_the_sample_where_its_phase_begins():
    """d = 3, v = 1.5, a = 3: accelerate 0.5 s, cruise 1.5 s, decelerate from t = 2.0 s (sample 200)."""
    r = trapezoidal([[0.0], [3.0]], 1.5, 3.0, 0.01)
    assert r.ddq[49, 0] == 3.0
    assert r.ddq[50, 0] == 0.0
    assert r.ddq[199, 0] == 0.0
    assert r.ddq[200, 0] == -3.0


def test_the_cruise_threshold_is_v_squared_over_a():
    """v = 2, a = 2: v^2 / a = 2 <= d = 3 cruises (T = d / v + v / a = 2.5), d = 1 is a triangle."""
    assert float(segment_time(3.0, 2.0, 2.0)) == pytest.approx(2.5)
    assert float(segment_time(1.0, 2.0, 2.0)) == pytest.approx(2 * np.sqrt(0.5))


def test_a_move_shorter_than_a_sample_takes_one_sample():
    r = trapezoidal([[0.0], [1e-6]], 1.0, 1.0, 0.01)
    assert r.meta["segments"][0]["duration"] == 0.01
    assert len(r.t) == 2
    assert float(r.q[1, 0]) == 1e-6


def test_the_slowest_joint_of_each_segment_moves_in_its_least_time_and_the_others_finish_with_it():
    r = trapezoidal(VIA, VM, AM, TS)
    d = np.diff(np.array(VIA), axis=0)
    for seg, dk in zip(r.meta["segments"], d):
        T_min = max(abs(x) / v + v / a if abs(x) >= v * v / a else 2 * np.sqrt(abs(x) / a) for x, v, a in zip(dk, VM, AM))
        assert abs(seg["minimum"] - T_min) < 1e-12
        assert -1e-12 <= seg["duration"] - T_min < TS + 1e-12


def test_a_short_move_is_a_triangle_that_peaks_below_the_speed_limit():
    """d = 0.04, a = 4: v^2 / a = 1 > d, so no cruise; T = 2 sqrt(d / a) = 0.2 s (a whole number of
    samples: no rounding), the peak sqrt(a d) = 0.4 at T / 2."""
    d, v, a = 0.04, 2.0, 4.0
    r = trapezoidal([[0.0], [d]], v, a, 0.001)
    assert (float(segment_time(d, v, a)), float(np.abs(r.dq).max()), float(r.dq[100, 0])) == \
        (pytest.approx(0.2), pytest.approx(0.4, abs=4 * 0.001), pytest.approx(0.4, abs=1e-7))  # (the discriminant is 0 up to round-off: sqrt(1e-16))


def test_a_long_move_cruises_at_the_speed_limit():
    r = trapezoidal([[0.0], [3.0]], 1.5, 3.0, 0.01)
    cruising = np.isclose(r.dq[:, 0], 1.5, rtol=0, atol=1e-12)
    assert int(cruising.sum()) > 50
    assert float(segment_time(3.0, 1.5, 3.0)) == pytest.approx(3.0 / 1.5 + 1.5 / 3.0)


def test_a_joint_that_does_not_move_stays_at_rest():
    r = trapezoidal([[0.0, 0.3], [1.0, 0.3]], 1.0, 2.0, 0.01)
    assert bool(np.all(r.q[:, 1] == 0.3))
    assert bool(np.all(r.dq[:, 1] == 0.0))


@pytest.mark.parametrize("kw, field", [({"via_points": [[0.0]]}, "via_points"), ({"v_max": 0.0}, "v_max"),
                                       ({"a_max": [1.0, -1.0]}, "a_max"), ({"a_max": [1.0, 1.0, 1.0]}, "a_max"),
                                       ({"dwell": -0.1}, "dwell"), ({"via_points": [[0.0, np.nan], [1, 1]]}, "via_points")])
def test_bad_profiles_are_named(kw, field):
    args = dict(via_points=[[0.0, 0.0], [1.0, 1.0]], v_max=1.0, a_max=2.0, Ts=0.01)
    args.update(kw)
    with pytest.raises((errors.InputError, errors.ShapeError), match=rf"^{field}: got "):
        trapezoidal(**args)


# -- issue 28: Ts a real number; degenerate sizes named -------------------------------------------

@pytest.mark.parametrize("Ts", ["0.01", True, np.bool_(True), 0.01 + 0j, b"0.01"])
def test_a_sampling_time_that_is_not_a_real_number_is_refused(Ts):
    with pytest.raises(errors.InputError) as exc:
        trapezoidal([[0.0], [1.0]], 1.0, 2.0, Ts)
    assert exc.value.field == "Ts"


@pytest.mark.parametrize("Ts", [np.float32(0.01), np.int64(1), np.float64(0.02)])
def test_numpy_real_sampling_times_are_accepted(Ts):
    r = trapezoidal([[0.0], [1.0]], 1.0, 2.0, Ts)
    assert r.t[1] == pytest.approx(float(Ts))


def test_a_dwell_that_rounds_to_no_sample_warns():
    with pytest.warns(errors.SymctlWarning, match="dwell"):
        trapezoidal([[0.0], [1.0]], 1.0, 2.0, 0.01, dwell=0.004)


def test_a_move_shorter_than_ts_warns():
    with pytest.warns(errors.SymctlWarning, match="move 0"):
        trapezoidal([[0.0], [0.001]], 1.0, 2.0, 0.5)


def test_a_dwell_of_whole_samples_and_long_moves_do_not_warn():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", errors.SymctlWarning)
        r = trapezoidal([[0.0], [1.0]], 1.0, 2.0, 0.01, dwell=0.05)
    assert len(r.t) > 5
