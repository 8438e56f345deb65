"""Every tracking metric against values computed by hand on small error arrays (issue 10).

The expected numbers are written out (not recomputed with the library's formulas): a mutation of
any axis, square, mean or root changes at least one of them.
"""

import numpy as np
import pytest

from symctl.metrics import control_energy, error_stats, overshoot, settling_time
from symctl.metrics.tracking import step_metrics, tracking_metrics
from symctl.sim import SimResult

# one run, K = 4 samples, n = 2 joints
E = np.array([[1.0, 0.0], [-1.0, 3.0], [2.0, 0.0], [0.0, -1.0]])
# joint 0: mae = (1+1+2+0)/4 = 1, mse = (1+1+4+0)/4 = 1.5 ; joint 1: mae = (0+3+0+1)/4 = 1, mse = (0+9+0+1)/4 = 2.5
HAND = {"mae_joint": [1.0, 1.0], "mse_joint": [1.5, 2.5], "rmse_joint": [1.5 ** 0.5, 2.5 ** 0.5],
        "mae": 1.0, "mse": 2.0, "rmse_overall": 2.0 ** 0.5, "rmse_thesis": 2.0, "max_abs": 3.0}


@pytest.mark.parametrize("key", list(HAND))
def test_error_stats_by_hand(key):
    assert np.allclose(error_stats(E)[key], HAND[key], rtol=1e-15, atol=0)


@pytest.mark.parametrize("key", list(HAND))
def test_error_stats_keep_the_run_axis(key):
    # run 2 is 2 E: absolute statistics double, squared ones quadruple
    scale = {"mse_joint": 4, "mse": 4}.get(key, 2)
    got = error_stats(np.stack([E, 2 * E]))[key]
    assert np.allclose(got, np.stack([np.asarray(HAND[key]), scale * np.asarray(HAND[key])]), rtol=1e-15, atol=0)


def test_control_energy_by_hand():
    u = np.array([[1.0, -2.0], [3.0, 0.0]])  # sum u^2 = [10, 4], Ts = 0.5
    assert np.allclose(control_energy(u, 0.5), [5.0, 2.0], rtol=1e-15, atol=0)


def _result(q, y=None, u=None, q_ref=None, Ts=0.1, ct=None):
    B, K, n = q.shape
    t = Ts * np.arange(K)
    q_ref = np.zeros((K, n)) if q_ref is None else q_ref
    u = np.zeros((B, K - 1, n)) if u is None else u
    return SimResult(t, q, np.zeros_like(q), q if y is None else y, u, u, q_ref, np.zeros((K, n)),
                     np.zeros((K, n)), None, ct, {"Ts": Ts})


def test_tracking_metrics_use_q_ref_minus_the_chosen_output():
    q = -E[None]                       # e = q_ref - q = E
    y = q + 1.0                        # measured output: e_y = E - 1
    u = np.array([[[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]]])   # sum u^2 = [2, 5], Ts = 0.1
    res = _result(q, y=y, u=u, ct=np.array([0.1, 0.2, 0.3]))
    mq, my = tracking_metrics(res), tracking_metrics(res, output="y")
    # e_y joint 0: [0, -2, 1, -1] -> mae 1, mse 1.5; joint 1: [-1, 2, -1, -2] -> mae 1.5, mse 2.5
    assert np.allclose(mq["joint"]["mae_joint"][0], [1.0, 1.0]) and np.allclose(mq["joint"]["mse_joint"][0], [1.5, 2.5])
    got = (mq["joint"]["mse"][0], my["joint"]["mae_joint"][0].tolist(), my["joint"]["mse_joint"][0].tolist(),
           mq["control_energy"][0].tolist(), mq["compute_time_per_step"], mq["compute_time_per_run_step"])
    assert np.allclose(np.hstack([np.ravel(g) for g in got]), [2.0, 1.0, 1.5, 1.5, 2.5, 0.2, 0.5, 0.2, 0.2])


def test_task_space_metrics_against_the_planar_closed_form():
    from helpers import robot

    arm = robot("planar2dof")
    K = 5
    q_ref = np.column_stack([np.linspace(0, 1, K), np.linspace(0.5, -0.5, K)])
    q = q_ref[None] + 0.05
    res = _result(q, q_ref=q_ref)
    # the arm moves in the base x-z plane (joint1 rotated by rpy = (pi/2, 0, 0)): l1 = 0.2032, l2 = 0.1524
    def tip(qq):
        a, b = qq[..., 0], qq[..., 0] + qq[..., 1]
        return np.stack([0.2032 * np.cos(a) + 0.1524 * np.cos(b), 0.2032 * np.sin(a) + 0.1524 * np.sin(b)], -1)
    d = tip(q_ref) - tip(q[0])
    expected = np.sqrt(np.mean(np.sum(d ** 2, axis=-1)))  # RMS of the position-error norm
    got = tracking_metrics(res, arm)["task"]["rmse_thesis"][0]
    assert abs(got - expected) < 1e-12


def test_overshoot_and_settling_by_hand():
    t = 0.1 * np.arange(10)
    y = np.array([0, 0, 0.5, 1.2, 1.05, 1.01, 1.0, 1.0, 1.0, 1.0])
    # step 0 -> 1 at t = 0.2: peak 1.2 = 20 %; |y - 1| > 0.02 last at index 4 -> settled from t = 0.5, 0.3 s after
    assert (overshoot(t, y, 0, 1, 0.2), settling_time(t, y, 0, 1, 0.2)) == pytest.approx((20.0, 0.3), abs=1e-12)


def test_downward_step_and_band():
    t = 0.1 * np.arange(8)
    y = np.array([2, 2, 1.0, -0.4, 0.1, -0.05, 0.0, 0.0])
    # step 2 -> 0 at t = 0.2: undershoot to -0.4 = 20 % of |r1 - r0| = 2; band 5 % = 0.1: outside last at 3
    assert (overshoot(t, y, 2, 0, 0.2), settling_time(t, y, 2, 0, 0.2, band=0.05)) == \
        pytest.approx((20.0, 0.2), abs=1e-12)


def test_never_settling_is_inf_and_no_overshoot_is_zero():
    t = 0.1 * np.arange(5)
    y = np.array([0, 0.2, 0.4, 0.6, 0.8])
    assert settling_time(t, y, 0, 1) == np.inf
    assert overshoot(t, y, 0, 1) == 0.0


def test_step_metrics_find_every_set_point_change():
    K = 10
    q_ref = np.zeros((K, 1))
    q_ref[3:7, 0] = 1.0                    # up at sample 3, down at sample 7
    y = q_ref.copy()
    y[4, 0] = 1.1                          # 10 % overshoot of the up-step, settled from sample 5
    y[8, 0] = -0.3                         # 30 % undershoot of the down-step, settled from sample 9
    rows = step_metrics(_result(y[None], q_ref=q_ref))
    got = [(r["t_step"], r["from"], r["to"], r["overshoot_pct"], r["settling_time_2pct"]) for r in rows]
    assert np.allclose(np.array(got), [[0.3, 0.0, 1.0, 10.0, 0.2], [0.7, 1.0, 0.0, 30.0, 0.2]], atol=1e-12)


# --- cases chosen so that no sign, offset or comparison slip is invisible (mutation testing) ---

def test_tracking_metrics_with_a_nonzero_reference_and_two_runs():
    K = 4
    q_ref = np.array([[0.5, -1.0], [0.7, -0.8], [0.9, -0.6], [1.1, -0.4]])
    q = np.stack([q_ref - E, q_ref - 2 * E])           # e = E and 2 E
    res = _result(q, q_ref=q_ref, ct=np.array([0.2, 0.4, 0.6]))
    m = tracking_metrics(res)
    got = np.concatenate([m["joint"]["mse"], m["joint"]["mae"], [m["compute_time_per_run_step"]]])
    assert np.allclose(got, [2.0, 8.0, 1.0, 2.0, 0.2], rtol=1e-14, atol=0)  # 0.4 s per step / 2 runs


def test_control_energy_falls_back_to_the_time_grid_when_meta_has_no_ts():
    q = np.zeros((1, 3, 1))
    res = SimResult(np.array([0.3, 0.55, 0.8]), q, q, q, np.ones((1, 2, 1)), np.ones((1, 2, 1)),
                    np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 1)), None, None, {})
    assert np.allclose(tracking_metrics(res)["control_energy"], [[0.5]], rtol=1e-14)  # 2 samples x 1^2 x 0.25 s


def test_task_space_metrics_use_x_ref_when_given():
    from helpers import robot

    arm = robot("planar2dof")
    q = np.zeros((1, 3, 2))
    x_ref = np.tile([0.3556 + 0.1, 0.0, 0.0], (3, 1))  # straight arm tip (l1 + l2 = 0.3556 m along x) + 10 cm
    res = SimResult(0.1 * np.arange(3), q, q, q, np.zeros((1, 2, 2)), np.zeros((1, 2, 2)), np.zeros((3, 2)),
                    np.zeros((3, 2)), np.zeros((3, 2)), x_ref, None, {"Ts": 0.1})
    task = tracking_metrics(res, arm)["task"]
    assert np.allclose([task["rmse_thesis"][0], task["mae_joint"][0, 0], task["mae_joint"][0, 2]], [0.1, 0.1, 0.0],
                       atol=1e-12)


def test_task_space_positions_keep_the_leading_axes():
    from helpers import robot

    from symctl.metrics import task_space_positions
    q = np.zeros((2, 3, 2))
    pos = task_space_positions(robot("planar2dof"), q)
    assert pos.shape == (2, 3, 3) and np.allclose(pos[..., 0], 0.3556, atol=1e-12)


def test_overshoot_window_bounds_are_inclusive_then_exclusive():
    t = 0.25 * np.arange(8)                  # exact binary times: the window bounds are hit exactly
    y = np.array([0.5, 3.0, 2.1, 2.0, 2.0, 2.0, 3.5, 2.0])
    # step 0.5 -> 2 at t = 0.25 (sample 1 is in the window, t_end = 1.5 = sample 6 is not): 1 / 1.5
    assert overshoot(t, y, 0.5, 2.0, t_step=0.25, t_end=1.5) == pytest.approx(100.0 / 1.5, abs=1e-9)
    # from t = 0.5 on, until the end (t_end None): the 3.5 at sample 6 counts -> 100 %
    assert overshoot(t, y, 0.5, 2.0, t_step=0.5) == pytest.approx(100.0, abs=1e-9)
    # an empty window (a step after the last sample) has no overshoot
    assert overshoot(t, y, 0.5, 2.0, t_step=5.0) == 0.0


def test_settling_window_bounds_and_band():
    t = 0.25 * np.arange(9)
    y = np.array([0.5, 1.0, 2.5, 2.02, 2.0, 2.0, 2.5, 2.0, 2.0])
    # band 2 % of |2 - 0.5| = 0.03: from t = 0.25 until t_end = 1.5 (sample 6, excluded) the last
    # sample outside is 2 (y = 2.5): settled from sample 3, 0.5 s after the step
    assert settling_time(t, y, 0.5, 2.0, t_step=0.25, t_end=1.5) == 0.5
    # a band of 1 % (0.015) makes sample 3 (2.02) outside too
    assert settling_time(t, y, 0.5, 2.0, t_step=0.25, t_end=1.5, band=0.01) == 0.75
    # the window starts at t_step inclusively: from t = 1.5 the sample at 1.5 (2.5) is outside
    assert settling_time(t, y, 0.5, 2.0, t_step=1.5) == 0.25
    # already inside from t_step on
    assert settling_time(t, y, 0.5, 2.0, t_step=1.75) == 0.0


@pytest.mark.parametrize("fn", [overshoot, settling_time])
def test_a_step_of_zero_height_names_the_step(fn):
    from symctl import errors
    with pytest.raises(errors.InputError) as raised:
        fn(np.arange(3.0), np.ones(3), 1.0, 1.0)
    assert raised.value.field == "step"
    assert raised.value.value == (1.0, 1.0)
    assert "a step with r1 != r0" in raised.value.expected


def test_tracking_metrics_output_choice_is_named():
    from symctl import errors
    res = _result(np.zeros((1, 3, 1)))
    with pytest.raises(errors.InputError) as raised:
        tracking_metrics(res, output="z")
    assert raised.value.field == "output"
    assert raised.value.value == "z"
    assert "'q' or 'y'" in raised.value.expected


def test_step_metrics_on_the_measured_output_and_a_later_run():
    K = 6
    q_ref = np.zeros((K, 1))
    q_ref[2:, 0] = 2.0
    q = np.repeat(q_ref[None], 2, 0)
    y = q.copy()
    y[1, 3, 0] = 2.5                       # run 1 measured: 25 % overshoot
    res = _result(q, y=y, q_ref=q_ref)
    rows = step_metrics(res, run=1, output="y")
    assert [(r["overshoot_pct"], r["settling_time_2pct"]) for r in rows] == [(25.0, pytest.approx(0.2))]


def test_step_metrics_windows_end_at_the_next_change_and_default_to_the_true_output():
    Ts = 0.25
    q_ref = np.zeros((12, 1))
    q_ref[3, 0] = 1.0                      # 0 -> 1 at sample 3 (a one-sample plateau), then
    q_ref[4:, 0] = 3.0                     # 1 -> 3 at sample 4: its "from" is r[3] = 1, not r[2] = 0
    q = q_ref.copy()
    q[3, 0] = 1.4                          # the first step's whole window is sample 3: 40 %
    q[6, 0] = 3.2                          # 10 % overshoot of the second step
    y = q + 5.0                            # the measured output is far off: the default must use q
    rows = step_metrics(_result(q[None], y=y[None], q_ref=q_ref, Ts=Ts))
    got = [(r["joint"], r["t_step"], r["from"], r["to"], r["overshoot_pct"]) for r in rows]
    assert np.allclose(np.array(got), [[0, 0.75, 0.0, 1.0, 40.0], [0, 1.0, 1.0, 3.0, 10.0]], atol=1e-9)
