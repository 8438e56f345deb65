"""The thesis's transcribed result tables and their consistency checker."""

import pytest

from symctl import errors
from symctl.study.thesis import ThesisTable, check_tables, load_tables, thesis_row


def _table(rows, n=2, convention="combined", columns=("MAE", "MSE", "RMSE")):
    return {"T": ThesisTable("T", "t", list(columns), 4, convention,
                             [{"group": "g", "row": str(i), "values": v} for i, v in enumerate(rows)], n)}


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
    with pytest.raises(errors.InputError, match="9.*a/b"):
        load_tables(p)
    with pytest.raises(errors.InputError, match="row"):
        thesis_row("2.6", "multi-step", "nope")


def test_consistency_script_runs(capsys):
    import runpy
    import sys
    from pathlib import Path

    sys.argv = ["thesis_consistency.py"]
    runpy.run_path(str(Path(__file__).resolve().parents[1] / "studies" / "thesis_consistency.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "3 violations" in out and "Table 2.6: RMSE = sqrt(sum_j MSE_j), MAE = sum_j MAE_j" in out
