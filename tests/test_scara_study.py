"""The SCARA study's experiment definitions (studies/scara_nnmpc.py, thesis 2.5) against
independent references: the URDF's forward kinematics for eq. (2.27)'s via points, the timing of
the electromagnet against the reference, and the thesis-table checks that fix its units."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import symctl
from symctl.errors import IKError, InputError
from symctl.metrics.tracking import task_space_positions
from symctl.study.thesis import check_tables, load_tables

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
import scara_nnmpc as study  # noqa: E402


@pytest.fixture(scope="module")
def scara():
    return symctl.load_robot("scara3dof")


@pytest.mark.parametrize("reading", study.LOAD2_READINGS)
def test_every_via_point_of_table_2_16_is_where_the_urdf_puts_the_electromagnet(scara, reading):
    """Eq. (2.27) with Table 2.11's l1, l2 against the forward kinematics of urdf/scara3dof (its
    joint origins): x, y, and z = q3 (the URDF's d1 + d2 = l3 reading)."""
    pts = [(x, y, z) for _, a, b in study.load_positions(reading) for (x, y) in (a, b) for z in (0.02, 0.08)]
    q = np.array([study.joint_point(*p) for p in pts])
    got = task_space_positions(scara, q[None])[0]
    assert float(np.max(np.abs(got - np.array(pts)))) <= 1e-12


def test_load_2_readings():
    pub, mir = study.load_positions("published"), study.load_positions("mirrored")
    assert pub[1][1] == pub[1][2]
    assert mir[1][2] == (0.2, 0.15)
    assert [pub[i] == mir[i] for i in (0, 2)] == [True, True]


def test_an_unknown_load_2_reading_is_named():
    with pytest.raises(InputError) as raised:
        study.load_positions("swapped")
    assert raised.value.field == "load-2 reading"
    assert raised.value.value == "swapped"
    assert "one of" in raised.value.expected


def test_a_load_out_of_the_workspace_is_a_named_ik_error():
    with pytest.raises(IKError) as raised:
        study.joint_point(0.4, 0.1, 0.05)
    assert raised.value.point == 0
    assert raised.value.position == (0.4, 0.1)
    assert raised.value.problem == "is out of reach (|x,y| must lie in [0.0585, 0.3345] m)"


@pytest.mark.parametrize("reading", study.LOAD2_READINGS)
def test_the_magnet_grips_at_the_initial_and_releases_at_the_final_position(scara, reading):
    ref, comps, via, events = study.pick_and_place("quick", reading)
    loads = study.load_positions(reading)
    xyz = task_space_positions(scara, ref.q[None])[0]
    errs = []
    for e, (mass, a, b) in zip(events, loads):
        kg, kr = int(round(e["grip"] / ref.Ts)), int(round(e["release"] / ref.Ts))
        errs.append(np.abs(xyz[kg] - [a[0], a[1], study.Z_PICK]).max())
        errs.append(np.abs(xyz[kr] - [b[0], b[1], study.Z_PICK]).max())
        errs.append(abs(mass - e["mass"]))
    masses = [c.mass for c in comps]
    windows = [c.intervals().tolist() for c in comps]
    assert max(errs) <= 1e-12
    assert masses == [0.3, 0.4, 1.4]
    assert windows == [[[e["grip"], e["release"]]] for e in events]


def test_the_arm_is_still_at_the_grip_and_lifts_right_after_it():
    ref, _, _, events = study.pick_and_place("quick", "mirrored")
    kg = [int(round(e["grip"] / ref.Ts)) for e in events]
    assert [bool(np.all(ref.dq[k - 1] == 0)) for k in kg] == [True] * 3
    assert [bool(ref.dq[k + 1, 2] > 0) for k in kg] == [True] * 3


def test_the_pick_and_place_reference_respects_half_the_no_load_speeds():
    ref, _, _, _ = study.pick_and_place("quick", "mirrored")
    assert bool(np.all(np.max(np.abs(ref.dq), axis=0) <= np.array([0.63, 0.63, 0.0113]) * (1 + 1e-12))) is True


def test_the_sinusoid_experiment_of_section_2_5_4():
    ref, (dist,) = study.sinusoid_experiment("quick")
    assert ref.t[-1] == 40.0
    assert dist.interval == (9.0, 29.0)
    assert np.allclose(dist.amplitude, [-math.radians(30), -math.radians(30), 0.03])
    assert ref.Ts == 0.02
    assert dist.relative == False


def test_metrics_are_in_degrees_and_millimetres():
    from symctl.sim import SimResult

    K = 5
    t = np.arange(K) * 0.02
    qref = np.zeros((K, 3))
    q = np.tile([math.radians(2.0), math.radians(-4.0), 0.003], (1, K, 1))
    res = SimResult(t, q, 0 * q, q, np.zeros((1, K - 1, 3)), np.zeros((1, K - 1, 3)), qref, qref, qref, None,
                    np.zeros(K - 1), {})
    m = study.metrics(res, "q")
    assert (np.allclose(m["mae_joint"], [2.0, 4.0, 3.0]), math.isclose(m["mae"], 3.0), math.isclose(m["mae_sum"], 9.0),
            math.isclose(m["mse"], (4 + 16 + 9) / 3), math.isclose(m["rmse"], math.sqrt(29.0))) == (True,) * 5


def _spread(table, row, column=None):
    f = [x for x in check_tables(load_tables()) if x.table == table and x.row == row and x.check == "implied output spread"]
    return [x.message for x in f if column is None or x.message.startswith(column + ":")]


def test_table_2_12_implies_a_spread_of_48_degrees():
    want = 1.4366e-2 / math.sqrt(1 - 0.99999991106)
    (msg,) = _spread("2.12", "q1 NN model")
    assert f"[{want:.4g}, {want:.4g}]" in msg


def test_table_2_13_r2_read_as_rounded_contradicts_table_2_12_and_as_truncated_does_not():
    (msg,) = _spread("2.13", "1", "RMSE q1")
    lo, hi = 0.0144 / math.sqrt(1.5e-4), 0.0144 / math.sqrt(0.5e-4)  # rounded 0.9999: R^2 in [0.99985, 0.99995]
    assert f"R^2 rounded: [{lo:.4g}, {hi:.4g}]" in msg
    assert f"R^2 truncated: >= {0.0144 / math.sqrt(1e-4):.4g}" in msg
    assert hi < 48


def test_table_2_13_at_h_10_agrees_with_table_2_12():
    (msg,) = _spread("2.13", "10", "RMSE q1")
    lo, hi = 3.3354 / math.sqrt(1 - 0.99515), 3.3354 / math.sqrt(1 - 0.99525)
    assert f"R^2 rounded: [{lo:.4g}, {hi:.4g}]" in msg
    assert lo <= 48.17 <= hi


# ---------------------------------------------------------------- the implied-spread check itself
@pytest.mark.parametrize("x, places", [(0.9999, 4), (0.99999991106, 11), (1.4366e-2, 6), (3.0, 1), (2.5e-07, 8),
                                       (1e-05, 5), (120.5, 1), (1e20, -20), (1.25e3, 1)])
def test_decimal_places_of_a_transcribed_value(x, places):
    from symctl.study.thesis import _decimals

    assert _decimals(x) == places


def _table(rows, columns=("RMSE a", "R2 a", "RMSE b", "R2 b"), units="deg"):
    from symctl.study.thesis import ThesisTable

    return ThesisTable("9.9", "t", list(columns), 4, "prediction", [{"group": "g", "row": str(i), "values": v}
                                                                      for i, v in enumerate(rows)], units=units)


def test_implied_spread_rounded_and_truncated_ranges():
    from symctl.study.thesis import _implied_spread

    (m,) = [x.message for x in _implied_spread(_table([[0.3, 0.96]], columns=("RMSE", "R2")))]
    r = [0.3 / math.sqrt(g) for g in (0.045, 0.035, 0.04, 0.03)]
    assert m == (f"RMSE: std of the test outputs = RMSE / sqrt(1 - R^2) (deg): R^2 rounded: [{r[0]:.4g}, {r[1]:.4g}]; "
                 f"R^2 truncated: [{r[2]:.4g}, {r[3]:.4g}]")


def test_implied_spread_of_an_r2_at_the_printed_top():
    from symctl.study.thesis import _implied_spread

    (m,) = [x.message for x in _implied_spread(_table([[0.02, 0.9999]], columns=("RMSE", "R2")))]
    assert m == (f"RMSE: std of the test outputs = RMSE / sqrt(1 - R^2) (deg): R^2 rounded: "
                 f"[{0.02 / math.sqrt(1.5e-4):.4g}, {0.02 / math.sqrt(0.5e-4):.4g}]; R^2 truncated: >= {0.02 / math.sqrt(1e-4):.4g}")


@pytest.mark.parametrize("row", [[0.1, 1.25], [0.1, 1.2], [float("nan"), 0.9], [0.1, float("nan")],
                                 [float("inf"), 0.5]])
def test_rows_without_a_finite_spread_are_skipped_and_the_next_rows_still_checked(row):
    from symctl.study.thesis import _implied_spread

    f = _implied_spread(_table([row, [0.3, 0.96]], columns=("RMSE", "R2")))
    assert [x.row for x in f] == ["1"]


def test_columns_without_an_r2_partner_are_skipped_and_the_rest_checked():
    from symctl.study.thesis import _implied_spread

    f = _implied_spread(_table([[0.5, 0.1, 0.96]], columns=("RMSE x", "RMSE y", "R2 y")))
    assert [x.message.split(":")[0] for x in f] == ["RMSE y"]


def test_a_non_finite_pair_does_not_hide_the_next_pair_of_its_row():
    from symctl.study.thesis import _implied_spread

    f = _implied_spread(_table([[float("nan"), 0.9, 0.3, 0.96]]))
    assert [x.message.split(":")[0] for x in f] == ["RMSE b"]


def test_an_r2_of_one_has_a_rounded_reading_only():
    from symctl.study.thesis import _implied_spread

    (m,) = [x.message for x in _implied_spread(_table([[0.1, 1.0]], columns=("RMSE", "R2")))]
    assert m == (f"RMSE: std of the test outputs = RMSE / sqrt(1 - R^2) (deg): R^2 rounded: >= "
                 f"{0.1 / math.sqrt(0.05):.4g}")


def test_an_r2_above_one_does_not_hide_the_next_column_and_findings_name_their_row():
    from symctl.study.thesis import _implied_spread

    f = _implied_spread(_table([[0.1, 1.2, 0.3, 0.96]]))
    assert [(x.message.split(":")[0], x.table, x.group, x.row, x.check, x.violation) for x in f] == \
        [("RMSE b", "9.9", "g", "0", "implied output spread", False)]
