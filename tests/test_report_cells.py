"""Study table cells (issue 10): a NaN never reaches a table; a diverged run says where."""

import numpy as np
import pytest

from symctl import errors
from symctl.study.report import diverged_cell, metric_cell, write_table


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), np.float32("nan"), np.float64("-inf"),
                                 f"{float('inf'):.2f}", " NaN ", "-inf"])  # formatted too early, too
def test_write_table_refuses_a_non_finite_number_naming_row_and_column(tmp_path, bad):
    rows = [{"a": 1.0, "b": "x"}, {"a": bad, "b": "y"}]
    with pytest.raises(errors.NonFiniteError) as raised:
        write_table(rows, ["a", "b"], tmp_path / "t.md")
    assert raised.value.field == "t.md row 1 column 'a'"


def test_write_table_writes_numbers_strings_and_dashes(tmp_path):
    write_table([{"a": 1.25, "b": None, "c": "diverged at sample 3"}], ["a", "b", "c"], tmp_path / "t.md",
                tmp_path / "t.csv", title="T", notes="N")
    assert (tmp_path / "t.md").read_text() == ("## T\n\n| a | b | c |\n|---|---|---|\n| 1.2500e+00 | — | diverged at "
                                                "sample 3 |\n\nN\n")


def test_diverged_cell_for_one_run_and_for_several():
    assert diverged_cell([22], 0.02) == "diverged at sample 22 (t = 0.44 s)"
    assert diverged_cell([-1, 40, 31, -1]) == "2 of 4 runs diverged (first at sample 31)"
    assert diverged_cell([5, 7], 0.5) == "2 of 2 runs diverged (first at sample 5 (t = 2.5 s))"


def test_diverged_cell_without_a_divergence_is_an_error():
    with pytest.raises(ValueError):
        diverged_cell([-1, -1])


def test_metric_cell_keeps_finite_values_and_explains_the_others():
    assert metric_cell(0.5) == 0.5
    assert metric_cell(None) == None
    assert metric_cell("n/a") == "n/a"
    assert metric_cell(np.nan, [3], 0.01) == "diverged at sample 3 (t = 0.03 s)"
    assert metric_cell(np.float64(2.0), [3]) == 2.0


def test_metric_cell_refuses_an_unexplained_nan():
    with pytest.raises(errors.NonFiniteError) as raised:
        metric_cell(np.nan, [-1, -1])
    assert raised.value.field == "metric"
