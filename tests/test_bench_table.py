"""The benchmarks' plain-text and markdown tables (symctl.bench.table)."""

from symctl.bench.table import markdown_table, text_table

HEAD = ["method", "single solve (ms)", "per problem in a batch of 1000 (us)", "x"]
LINES = [["AOA", "1.990", "24.25", "82"], ["TLBO-long-name", "100.649", "19.15", "8600"]]


def _end(row, text):
    return row.index(text) + len(text)


def test_every_column_ends_at_the_same_place_in_the_header_and_every_row():
    head, r1, r2 = text_table(HEAD, LINES).splitlines()
    assert {_end(head, "single solve (ms)"), _end(r1, "1.990"), _end(r2, "100.649")} == {_end(head, "single solve (ms)")}
    assert {_end(head, "(us)"), _end(r1, "24.25"), _end(r2, "19.15")} == {_end(head, "(us)")}
    assert {len(head), len(r1), len(r2)} == {len(head)}


def test_a_column_is_as_wide_as_its_widest_cell_or_header():
    rows = text_table(HEAD, LINES).splitlines()
    assert (rows[1].index("1.990") + len("1.990"), rows[2].index("100.649") + len("100.649")) == \
        (len("TLBO-long-name") + 2 + len("single solve (ms)"),) * 2


def test_the_first_column_is_left_aligned():
    rows = text_table(HEAD, LINES).splitlines()
    assert [r[:len("TLBO-long-name")].rstrip() for r in rows] == ["method", "AOA", "TLBO-long-name"]


def test_markdown_tables_have_a_separator_row_per_column():
    assert markdown_table(["a", "b"], [["1", "2"]]).splitlines() == ["| a | b |", "|---|---|", "| 1 | 2 |"]
