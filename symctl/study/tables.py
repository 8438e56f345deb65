"""A study's result files: ``runs.csv``, ``tables/NAME.csv`` / ``.md``, ``REPORT.md``, figures.

Every table row is a controller; its columns are each metric's mean, ``ci_low``, ``ci_high`` and
``n_runs`` and, against the table's best row by the first metric, the Holm-corrected Wilcoxon
``p_value`` and the median paired difference with its interval (:mod:`symctl.study.stats`).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symctl.fileio import write_text_atomic

from .stats import TableStatistics, table_statistics

__all__ = ["TableResult", "StudyResult", "table_rows", "write_runs_csv", "write_table_files", "summary_sentence",
           "build_tables"]


@dataclass
class TableResult:
    """One written table: its spec, the per-run values it was computed from and its statistics."""

    spec: object  #: the resolved :class:`~symctl.study.spec.TableSpec`
    per_run: dict  #: {controller: {metric: (R,) array}}
    stats: TableStatistics
    sentence: str


@dataclass
class StudyResult:
    """What :func:`symctl.study.run` returns: every table, the records and where they were written."""

    study: object
    tables: dict  #: {name: TableResult}
    records: dict  #: {job key: record}
    out: Path
    wall_seconds: float

    def table(self, name: str) -> TableResult:
        from symctl.errors import InputError

        if name not in self.tables:
            raise InputError("table", name, f"one of {list(self.tables)}")
        return self.tables[name]


def _num(v):
    return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.6g}"


def table_rows(stats: TableStatistics) -> list[dict]:
    """The CSV rows of a table: one per controller, every column of the module docstring."""
    rows = []
    first = stats.metrics[0]
    for r in stats.rows:
        row = {"controller": r.controller}
        for m in stats.metrics:
            iv = r.metrics[m]
            row.update({f"{m}_mean": iv.value, f"{m}_ci_low": iv.low, f"{m}_ci_high": iv.high, f"{m}_n_runs": iv.n})
        d = r.difference
        row.update({"diverged_runs": r.diverged, f"ratio_to_best_{first}": r.ratio, "p_value": r.p_holm,
                    "p_value_raw": r.p_value, "median_diff": None if d is None else d.value,
                    "median_diff_ci_low": None if d is None else d.low,
                    "median_diff_ci_high": None if d is None else d.high})
        rows.append(row)
    return rows


def _md_cell(iv, ci_shown):
    if iv.n == 0:
        return "diverged"
    text = f"{iv.value:.4g}"
    if ci_shown and iv.low is not None:
        text += f" [{iv.low:.4g}, {iv.high:.4g}]"
    return text


def _markdown(t: TableResult, title: str) -> str:
    s = t.stats
    ci = s.kind == "monte carlo"
    level = f"{100 * s.confidence:g} %"
    head = ["controller"] + [f"{m} (mean{f' [{level} CI]' if ci else ''})" for m in s.metrics]
    head += [f"vs best: median diff of {s.metrics[0]}" + (f" [{level} CI]" if ci else ""), "p (Holm)"]
    lines = [f"## {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in s.rows:
        cells = [r.controller + (" (best)" if r.controller == s.best else "")]
        cells += [_md_cell(r.metrics[m], ci) for m in s.metrics]
        d = r.difference
        cells.append("—" if d is None else _md_cell(d, ci))
        cells.append("—" if r.p_holm is None else f"{r.p_holm:.3g}")
        if r.diverged:
            cells[0] += f" ({r.diverged} runs diverged)"
        lines.append("| " + " | ".join(cells) + " |")
    method = "Student t" if s.ci_method == "t" else "seeded BCa bootstrap"
    notes = s.notes or [f"{level} intervals of the mean: {method}; paired test: Wilcoxon signed-rank on the per-run "
                        f"{s.metrics[0]} of the same runs against the best row, Holm-corrected within the table; "
                        "median paired differences with a seeded percentile-bootstrap interval."]
    return "\n".join(lines + ["", *notes, "", t.sentence, ""])


def _csv_text(rows) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    for r in rows:
        w.writerow({k: (_num(v) if isinstance(v, float) or v is None else v) for k, v in r.items()})
    return buf.getvalue()


def write_table_files(t: TableResult, directory: Path, title: str) -> None:
    """``directory/NAME.csv`` and ``NAME.md`` (atomically)."""
    directory.mkdir(parents=True, exist_ok=True)
    write_text_atomic(directory / f"{t.spec.name}.csv", _csv_text(table_rows(t.stats)))
    write_text_atomic(directory / f"{t.spec.name}.md", _markdown(t, title))


def write_runs_csv(tables: dict, path: Path) -> None:
    """``runs.csv``: one line per table, controller and run, every metric of the table."""
    buf = io.StringIO()
    metrics = sorted({m for t in tables.values() for m in t.spec.metrics})
    w = csv.writer(buf)
    w.writerow(["table", "reference", "scenario", "controller", "run", *metrics])
    for name, t in tables.items():
        for c, per in t.per_run.items():
            R = len(next(iter(per.values())))
            for r in range(R):
                w.writerow([name, t.spec.reference, t.spec.scenario, c, r,
                            *[_num(float(per[m][r])) if m in per else "" for m in metrics]])
    write_text_atomic(path, buf.getvalue())


def _fmt(x):
    return f"{x:.4g}"


def _worse_text(r) -> str:
    d = r.difference
    med = "" if d is None else f", median paired difference {_fmt(d.value)}"
    if d is not None and d.low is not None:
        med += f" [{_fmt(d.low)}, {_fmt(d.high)}]"
    return f"{r.controller} by {_fmt(r.ratio)}x{med}"


def summary_sentence(s: TableStatistics, reference: str, scenario: str) -> str:
    """One sentence from the numbers: the best row, the rows not distinguishable from it, and by
    how much the others are worse."""
    from .stats import smallest_p

    m = s.metrics[0]
    where = f"Table {s.name} ({reference}, scenario {scenario})"
    if s.best is None:
        return f"{where}: every controller diverged in some run; no ranking."
    b = s.row(s.best).metrics[m]
    ci = f" [{_fmt(b.low)}, {_fmt(b.high)}]" if b.low is not None else ""
    text = f"{where}: best by {m} is {s.best} ({_fmt(b.value)}{ci})"
    others = [r for r in s.rows if r.controller != s.best and not r.diverged]
    diverged = [r.controller for r in s.rows if r.diverged]
    tail = f"; diverged in some runs: {', '.join(diverged)}" if diverged else ""
    if not others:
        return f"{text}, the table's only {'comparable ' if diverged else ''}row{tail}."
    if s.kind != "monte carlo":
        worse = ", ".join(f"{r.controller} {_fmt(r.ratio)}x" for r in others) or "none"
        return f"{text}; {s.kind}, so no interval or test; the others' {m} relative to it: {worse}{tail}."
    tested = [r for r in others if r.p_holm is not None]
    same = [r for r in tested if r.p_holm >= s.alpha]
    diff = [r for r in tested if r.p_holm < s.alpha]
    exact = [r for r in others if r.p_holm is None]
    text += (f"; not distinguishable from it at {100 * s.alpha:g} % (Wilcoxon signed-rank, Holm): "
             + (", ".join(f"{r.controller} ({_fmt(r.ratio)}x)" for r in same) if same else "none"))
    if diff:
        text += "; worse: " + "; ".join(_worse_text(r) for r in diff)
    if exact:
        text += "; without randomness, exactly: " + "; ".join(_worse_text(r) for r in exact)
    n = b.n if b.n > 1 else next((r.metrics[m].n for r in tested if r.metrics[m].n > 1), 0)
    if same and n and smallest_p(n) >= s.alpha:
        text += f" (with {n} runs no two-sided Wilcoxon p can fall below {smallest_p(n):.3g}: add runs)"
    return text + tail + "."


def _row_values(rec, runs: int, metrics) -> dict:
    per = rec["per_run"]
    out = {}
    for m in metrics:
        v = np.asarray(per[m], float)
        out[m] = np.broadcast_to(v, (runs,)).copy() if v.size == 1 else v
    return out


def build_tables(study, records: dict) -> dict:
    """{name: TableResult} of the study's tables from the row records."""
    from .comparison import row_key

    out = {}
    for t in study.resolved_tables():
        per = {c: _row_values(records[row_key(c, t.reference, t.scenario)], study.runs, t.metrics)
               for c in t.controllers}
        rnd = {c: study.is_random(c, t.scenario) for c in t.controllers}
        st = table_statistics(t.name, per, t.metrics, rnd, ci=study.ci, confidence=study.confidence,
                              alpha=study.alpha, seed=study.seed, resamples=study.bootstrap_resamples)
        out[t.name] = TableResult(t, per, st, summary_sentence(st, t.reference, t.scenario))
    return out
