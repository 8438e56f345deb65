"""The thesis's transcribed result tables and their consistency checker."""

import pytest

from symctl import errors
from symctl.study.thesis import ThesisTable, check_tables, load_tables, table_readings, thesis_row


def _table(rows, n=2, convention="combined", columns=("MAE", "MSE", "RMSE"), single=False, extra=None, group="g"):
    return {"T": ThesisTable("T", "t", list(columns), 4, convention,
                             [{"group": group, "row": str(i), "values": v, **({"single_run": True} if single else {})}
                              for i, v in enumerate(rows)], n, extra=extra or {})}


def _excluded(found):
    return {f.message.split(": ")[0] for f in found if f.check == "excluded reading"}


SQRT_SUM = "RMSE = sqrt(sum_j MSE_j), MAE = sum_j MAE_j"
ALL_SUMS = "all sums over joints (MAE, MSE = sum_j MSE_j, RMSE = sum_j RMSE_j)"


def _violations(found):
    return {(f.row, f.check) for f in found if f.violation}


def test_transcribed_tables_load_with_every_table_the_studies_read():
    t = load_tables()
    assert {"2.2", "2.6", "2.7", "2.8", "2.9", "2.10", "3.6", "3.8", "3.10", "4.2", "4.6", "4.7"} <= set(t) \
        and t["2.6"].value("multi-step", "NNMPC-AOA", "MAE") == 8.505e-2


def test_checker_flags_the_published_impossibilities_and_only_them():
    bad = {(f.table, f.group, f.row) for f in check_tables() if f.violation}
    assert bad == {("2.10", "multi-step", "+50% output"), ("3.10", "q2", "NNMPC"), ("3.10", "q3", "NNMPC-ADRC")}


def test_mae_above_n_sqrt_mse_is_impossible_under_every_reading():
    # 0.05 <= sqrt(1e-3) = 0.0316 fails the mean reading but passes the sum reading (2 * 0.0316)
    found = check_tables(_table([[0.07, 1e-3, 0.04], [0.05, 1.1e-3, 0.041]]))
    assert _violations(found) == {("0", "metric bounds")}


def test_rmse_above_sqrt_n_mse_is_impossible():
    found = check_tables(_table([[0.01, 1e-3, 0.0448], [0.012, 1.1e-3, 0.0468]]))
    assert _violations(found) == {("0", "metric bounds")}


def test_per_joint_rows_need_rmse_equal_sqrt_mse_at_most():
    found = check_tables(_table([[0.01, 1e-4, 0.0101], [0.009, 1.21e-4, 0.0110]], n=1, convention="per-joint"))
    assert _violations(found) == {("0", "metric bounds")}


def test_duplicated_pairs_across_rows_and_mae_equal_rmse_are_flagged():
    found = check_tables(_table([[0.01, 2e-4, 0.02], [0.011, 2e-4, 0.02], [0.03, 5e-4, 0.03]]))
    assert _violations(found) == {("0", "duplicated cells"), ("1", "duplicated cells"), ("2", "duplicated cells")}


def test_thesis_row_carries_the_flag():
    r = thesis_row("2.10", "multi-step", "+50% output")
    ok = thesis_row("2.6", "multi-step", "NNMPC-AOA")
    assert r["MAE"] == 0.4244 and "duplicated" in r["flag"] and ok["flag"] == ""


def test_bad_tables_file_names_the_problem(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text('[[table]]\nid = "9"\ntitle = "x"\ncolumns = ["MAE"]\ndigits = 4\nconvention = "per-joint"\n'
                 'rows = [ { group = "a", row = "b", values = [1.0, 2.0] } ]\n')
    with pytest.raises(errors.InputError) as raised:
        load_tables(p)
    assert raised.value.field == "thesis table 9 row a/b"
    assert raised.value.value == [1.0, 2.0]
    with pytest.raises(errors.InputError) as raised:
        thesis_row("2.6", "multi-step", "nope")
    assert raised.value.field == "thesis table 2.6 row"
    assert raised.value.value == ('multi-step', 'nope')


def test_consistency_script_runs(capsys):
    import runpy
    import sys
    from pathlib import Path

    sys.argv = ["thesis_consistency.py"]
    runpy.run_path(str(Path(__file__).resolve().parents[1] / "studies" / "thesis_consistency.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "3 violations" in out
    assert "Table 2.6: none common to all rows" in out
    assert f"Table 2.15: {ALL_SUMS}" in out


def test_transcribed_prediction_tables_3_4_and_4_1_have_every_horizon():
    t = load_tables()
    assert [r["row"] for r in t["3.4"].rows] == ["1", "2", "4", "7", "10", "15"]
    assert [r["row"] for r in t["4.1"].rows] == ["1", "2", "3", "5", "10"]
    assert t["4.1"].value("h", "10", "RMSE q4") == 0.168985


def test_a_single_run_row_must_reach_rmse2_equal_n_mse_under_the_sqrt_sum_reading():
    # RMSE^2 / MSE = 1.5: below n = 2, possible for averaged runs, not for a row that cannot vary
    row = [[0.02, 1e-3, 0.03873]]
    assert SQRT_SUM in _excluded(check_tables(_table(row, single=True)))
    assert not (SQRT_SUM in _excluded(check_tables(_table(row))))


def test_the_summed_reading_allows_a_single_run_ratio_between_1_and_n():
    found = check_tables(_table([[0.02, 1e-3, 0.03873]], single=True))
    possible = next(f.message for f in found if f.check == "readings")
    assert ALL_SUMS in possible
    assert not (SQRT_SUM in possible)


def test_the_summed_reading_needs_mae_at_most_rmse():
    # MAE = 0.0095 > RMSE = 0.0088 (Table 2.6 sinusoid NNMPC-PSO's shape): impossible when both are sums
    assert ALL_SUMS in _excluded(check_tables(_table([[0.0095, 4.2e-5, 0.0088]])))


def test_a_single_run_below_rmse2_equal_mse_is_impossible_under_every_reading():
    # (sum_j r_j)^2 >= sum_j r_j^2 and every other reading needs RMSE^2 / MSE = 1 or n: 0.9 fits none
    assert _violations(check_tables(_table([[0.01, 1e-3, 0.03]], single=True))) == {("0", "metric bounds")}


def test_table_readings_lists_the_rows_that_exclude_each_reading():
    tabs = _table([[0.02, 1e-3, 0.03873], [0.0095, 4.2e-5, 0.0088]])
    tabs["T"].rows[0]["single_run"] = True
    ex = table_readings(tabs["T"], check_tables(tabs))
    assert ex[SQRT_SUM] == ["g / 0"]
    assert ex[ALL_SUMS] == ["g / 1"]


def test_a_prediction_error_that_falls_with_the_horizon_is_reported():
    cols = ("RMSE z", "R2 z")
    found = check_tables({"T": ThesisTable("T", "t", list(cols), 3, "prediction",
                                           [{"group": "h", "row": "1", "values": [0.037, 0.9999]},
                                            {"group": "h", "row": "2", "values": [0.0354, 0.9999]},
                                            {"group": "h", "row": "3", "values": [0.0386, 0.9998]}])})
    hits = [(f.row, f.message.split(" ")[0]) for f in found if f.check == "horizon monotonicity"]
    assert hits == [("2", "RMSE")]


def test_a_rising_r2_is_reported_beyond_its_printed_digit_only():
    cols = ("RMSE z", "R2 z")
    found = check_tables({"T": ThesisTable("T", "t", list(cols), 3, "prediction",
                                           [{"group": "h", "row": "1", "values": [0.01, 0.9991]},
                                            {"group": "h", "row": "2", "values": [0.02, 0.9995]}])})
    assert [f.row for f in found if f.check == "horizon monotonicity"] == ["2"]


def test_table_4_2_s_peak_error_is_checked_against_e0_under_each_unit_reading():
    found = [f for f in check_tables() if f.table == "4.2" and f.check == "peak vs initial error"]
    joint3 = next(f.message for f in found if f.group == "3" and f.row == "PP-NNMPC")
    assert len(found) == 8
    assert "e(0) = +0.26 deg" in joint3
    assert joint3.endswith("fits q0 in rad, metrics in deg")


def test_the_peak_check_scales_the_bound_by_the_overshoot():
    # MSE / MAE = 0.8 > |e(0)| = 0.5, but 200 % overshoot allows a peak of 1.0
    cols = ("overshoot %", "MSE", "MAE")
    extra = {"initial_position": [-0.5], "initial_unit": "rad"}
    msg = [f.message for f in check_tables(_table([[200.0, 0.08, 0.1]], n=1, convention="per-joint", columns=cols,
                                                   extra=extra, group="1")) if f.check == "peak vs initial error"]
    assert "fits q0 and metrics in rad" in msg[0]


@pytest.mark.parametrize("key, value", [("initial_position", "0.5"), ("reference_start", [0.0, "x"]),
                                        ("initial_unit", "grad")])
def test_bad_optional_keys_name_the_table_and_key(tmp_path, key, value):
    p = tmp_path / "t.toml"
    v = f'"{value}"' if isinstance(value, str) else "[" + ", ".join(f'"{x}"' if isinstance(x, str) else str(x)
                                                                     for x in value) + "]"
    p.write_text(f'[[table]]\nid = "9"\ntitle = "x"\ncolumns = ["MAE"]\ndigits = 4\nconvention = "per-joint"\n'
                 f'{key} = {v}\nrows = [ {{ group = "1", row = "b", values = [1.0] }} ]\n')
    with pytest.raises(errors.InputError) as exc:
        load_tables(p)
    assert exc.value.field == f"thesis table 9 {key}"


def test_flag_notes_explain_each_flagged_row_of_the_tables_asked_for():
    from symctl.study.thesis import flag_notes

    found = check_tables()
    note = flag_notes(("2.10",), found)
    assert "Table 2.10 multi-step / +50% output is flagged (duplicated cells)" in note
    assert not ("3.10" in note)
    assert flag_notes(("2.6",), found) == ""


# -- horizon monotonicity, by its structured fields -------------------------------------------------

def _horizons(cols, rows, digits=3):
    return {"T": ThesisTable("T", "t", list(cols), digits, "prediction",
                             [{"group": "h", "row": str(h), "values": v} for h, v in rows])}


def _mono(found):
    return [f for f in found if f.check == "horizon monotonicity"]


def test_a_falling_rmse_is_reported_with_its_column_horizons_and_values():
    (f,) = _mono(check_tables(_horizons(["RMSE z"], [(1, [0.037]), (2, [0.0354]), (3, [0.0386])])))
    assert f.table == "T"
    assert f.group == "h"
    assert f.row == "2"
    assert f.violation == False
    assert f.data["column"] == "RMSE z"
    assert f.data["direction"] == "falls"
    assert f.data["h"] == ("1", "2")
    assert f.data["values"] == (0.037, 0.0354)


def test_a_rising_r2_is_reported_as_rising():
    (f,) = _mono(check_tables(_horizons(["R2 z"], [(1, [0.9981]), (2, [0.9995])])))
    assert f.data["direction"] == "rises"
    assert f.data["tolerance"] == pytest.approx(1e-4)


@pytest.mark.parametrize("cols, rows", [
    (["RMSE z"], [(1, [1.0]), (2, [0.991])]),          # falls by 0.009 < 1.0 * 10^(1 - 3): the printed precision
    (["RMSE z"], [(1, [3.3354]), (2, [3.3254])]),      # falls by 0.01 < 3.3354e-2 (not by the decimals' 1e-4)
    (["R2 z"], [(1, [0.9991]), (2, [0.99918])]),       # rises by 8e-5 < one unit of the 4th decimal
    (["R2 z"], [(1, [0.9991]), (2, [0.99916])]),       # 6e-5
    (["RMSE z"], [(1, [0.01]), (2, [0.02])]),          # grows: as expected
    (["R2 z"], [(1, [0.9995]), (2, [0.9990])]),        # falls: as expected
    (["time"], [(1, [5.0]), (2, [1.0])]),              # not a prediction metric
])
def test_changes_within_the_printed_precision_or_in_the_expected_direction_are_not_reported(cols, rows):
    assert _mono(check_tables(_horizons(cols, rows))) == []


def test_a_non_metric_column_does_not_stop_the_check_of_the_next():
    found = _mono(check_tables(_horizons(["time", "RMSE z"], [(1, [1.0, 0.037]), (2, [2.0, 0.0354])])))
    assert [f.data["column"] for f in found] == ["RMSE z"]


def test_a_fall_beyond_the_printed_precision_is_reported():
    found = _mono(check_tables(_horizons(["RMSE z"], [(1, [1.0]), (2, [0.985])])))
    assert [f.data["values"] for f in found] == [(1.0, 0.985)]


# -- Table 4.2's peak against e(0), by its structured fields ------------------------------------------

def _peak_table(unit="deg", q0=(-0.5,), ref=None, overshoot=None, mse=0.08, mae=0.2):
    cols = (["overshoot %"] if overshoot is not None else []) + ["MSE", "MAE"]
    vals = ([overshoot] if overshoot is not None else []) + [mse, mae]
    extra = {"initial_position": list(q0), "initial_unit": unit, **({"reference_start": ref} if ref else {})}
    return {"T": ThesisTable("T", "t", cols, 4, "per-joint", [{"group": "1", "row": "r", "values": vals}], 1,
                             extra=extra)}


def _peak(tables):
    (f,) = [f for f in check_tables(tables) if f.check == "peak vs initial error"]
    return f


def test_the_peak_check_bounds_each_unit_reading_of_a_degree_q0():
    import math

    f = _peak(_peak_table())
    assert f.data["e0"] == 0.5
    assert f.data["e0_rad"] == pytest.approx(0.5 * math.pi / 180)
    assert f.data["peak"] == pytest.approx(0.4)
    assert f.data["bounds"] == (pytest.approx({"q0 and metrics in one unit": 0.5, "q0 in deg, metrics in rad": 0.5 * math.pi / 180,
                        "q0 in rad, metrics in deg": 0.5 * 180 / math.pi}))


def test_the_peak_check_lists_the_readings_that_fit():
    assert _peak(_peak_table()).data["fits"] == ["q0 and metrics in one unit", "q0 in rad, metrics in deg"]


def test_the_peak_check_of_a_radian_q0_has_its_two_readings():
    import math

    f = _peak(_peak_table(unit="rad"))
    assert f.data["e0_rad"] == pytest.approx(0.5)
    assert f.data["bounds"] == pytest.approx({"q0 and metrics in rad": 0.5, "metrics in deg": 0.5 * 180 / math.pi})


def test_the_peak_check_measures_e0_from_the_reference_start():
    assert _peak(_peak_table(ref=[0.25])).data["e0"] == pytest.approx(0.75)


def test_without_an_overshoot_column_the_bound_is_e0_itself():
    assert _peak(_peak_table()).data["bounds"]["q0 and metrics in one unit"] == pytest.approx(0.5)


def test_an_overshoot_above_100_percent_widens_the_bound_and_one_below_does_not():
    wide = _peak(_peak_table(overshoot=150.0)).data["bounds"]["q0 and metrics in one unit"]
    small = _peak(_peak_table(overshoot=30.0)).data["bounds"]["q0 and metrics in one unit"]
    assert wide == pytest.approx(0.75)
    assert small == pytest.approx(0.5)


def test_a_missing_row_names_the_group_and_row_and_the_rows_there_are():
    t = load_tables()["2.6"]
    with pytest.raises(errors.InputError) as exc:
        t.value("multi-step", "LQR", "MAE")
    assert exc.value.value == ("multi-step", "LQR")
    assert "('multi-step', 'PID')" in exc.value.expected


# -- every reading's bounds at their boundaries (n = 2 joints, 4 printed digits: tol = 1e-3) ---------
# From the docstring's inequalities: per joint mean|e| <= sqrt(mean e^2); for per-joint RMSEs r >= 0,
# sqrt(sum r^2) <= sum r <= sqrt(n) sqrt(sum r^2).  (MAE <= a sqrt(MSE), MAE <= b RMSE,
# lo MSE <= RMSE^2 <= hi MSE with lo only for a single run.)
R2 = 2 ** 0.5
BOUNDS = {"all means over joints": (1.0, 1.0, 1.0, 1.0),
          "RMSE = sqrt(sum_j MSE_j), MAE a mean": (1.0, 1.0, 2.0, 2.0),
          SQRT_SUM: (2.0, R2, 2.0, 2.0),
          ALL_SUMS: (R2, 1.0, 1.0, 2.0),
          "MAE and MSE sums over joints, RMSE = sqrt(MSE)": (R2, R2, 1.0, 1.0)}
MSE = 1e-2
TOL = 1e-3


def _status(mae, rmse, single=False):
    """{reading: True if possible} of one row (2 joints)."""
    found = check_tables(_table([[mae, MSE, rmse]], single=single))
    excluded = _excluded(found)
    impossible = any(f.check == "metric bounds" for f in found)
    return {k: not impossible and k not in excluded for k in BOUNDS}


def _inside(a, b, lo, hi):
    """A row on the reading's boundaries, within the printed precision: RMSE^2 = hi MSE (1 + 1.5 tol),
    MAE = min(a sqrt(MSE), b RMSE) (1 + 0.5 tol)."""
    rmse = (hi * MSE * (1 + 1.5 * TOL)) ** 0.5
    return min(a * MSE ** 0.5, b * rmse) * (1 + 0.5 * TOL), rmse


@pytest.mark.parametrize("reading", list(BOUNDS))
def test_a_row_on_a_reading_s_boundaries_is_possible_under_it(reading):
    assert _status(*_inside(*BOUNDS[reading]))[reading] is True


@pytest.mark.parametrize("reading", list(BOUNDS))
def test_a_mae_beyond_a_sqrt_mse_excludes_the_reading(reading):
    a, b, lo, hi = BOUNDS[reading]
    rmse = (hi * MSE) ** 0.5
    assert _status(a * MSE ** 0.5 * (1 + 2 * TOL), rmse * 10)[reading] is False if b * rmse * 10 > a * MSE ** 0.5 \
        else True


@pytest.mark.parametrize("reading", [k for k, (a, b, lo, hi) in BOUNDS.items() if b * (hi * MSE) ** 0.5 < a * MSE ** 0.5])
def test_a_mae_beyond_b_rmse_excludes_the_reading(reading):
    a, b, lo, hi = BOUNDS[reading]
    rmse = (hi * MSE) ** 0.5
    assert _status(b * rmse * (1 + 2 * TOL), rmse)[reading] == False
    assert _status(b * rmse * (1 + 0.5 * TOL), rmse)[reading] == True


@pytest.mark.parametrize("reading", list(BOUNDS))
def test_an_rmse_beyond_hi_mse_excludes_the_reading(reading):
    a, b, lo, hi = BOUNDS[reading]
    rmse = (hi * MSE * (1 + 6 * TOL)) ** 0.5
    assert _status(1e-6, rmse)[reading] is False


@pytest.mark.parametrize("reading", list(BOUNDS))
def test_a_single_run_below_lo_mse_excludes_the_reading_and_an_averaged_one_does_not(reading):
    a, b, lo, hi = BOUNDS[reading]
    below = (lo * MSE * (1 - 6 * TOL)) ** 0.5
    near = (lo * MSE * (1 - 1.5 * TOL)) ** 0.5
    assert _status(1e-6, below, single=True)[reading] == False
    assert _status(1e-6, below)[reading] == True
    assert _status(1e-6, near, single=True)[reading] == True


def test_rows_without_mse_or_without_both_mae_and_rmse_are_not_checked():
    t = {"T": ThesisTable("T", "t", ["MAE", "MSE", "RMSE"], 4, "combined",
                          [{"group": "g", "row": "0", "values": [0.1, 0.0, 0.1]},
                           {"group": "g", "row": "1", "values": [0.2, 1e-2, 0.2]}], 2),
         "U": ThesisTable("U", "t", ["MSE"], 4, "combined", [{"group": "g", "row": "0", "values": [1e-2]}], 2)}
    rows = {(f.table, f.row) for f in check_tables(t) if f.check in ("readings", "metric bounds")}
    assert rows == {("T", "1")}


def test_a_per_joint_table_has_the_one_joint_reading_only():
    found = check_tables(_table([[0.05, 1e-2, 0.1]], n=1, convention="per-joint"))
    assert [f.message for f in found if f.check == "readings"] == \
        ["possible under: one joint (MAE <= sqrt(MSE), RMSE = sqrt(MSE))"]


def test_a_reading_s_exclusion_names_the_bound_it_breaks():
    found = check_tables(_table([[0.2, 1e-2, 0.1]]))
    msg = next(f.message for f in found if f.check == "metric bounds")  # (impossible under every reading)
    assert "all means over joints: MAE = 0.2 > sqrt(MSE) = 0.1, MAE = 0.2 > RMSE = 0.1" in msg
    assert f"{SQRT_SUM}: MAE = 0.2 > 1.41421 RMSE = 0.1414" in msg


def test_the_published_consistency_output_is_what_the_script_prints(capsys):
    import runpy
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.argv = ["thesis_consistency.py", "--all"]
    runpy.run_path(str(root / "studies" / "thesis_consistency.py"), run_name="__main__")
    assert capsys.readouterr().out == (root / "docs" / "studies" / "thesis_consistency.txt").read_text()
