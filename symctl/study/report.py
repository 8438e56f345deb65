"""Markdown and CSV tables with our numbers beside the published ones."""

from __future__ import annotations

import csv
import math
import numbers
from pathlib import Path

from symctl.errors import NonFiniteError

__all__ = ["write_table", "fmt", "diverged_cell", "metric_cell", "report_header", "compute_text"]


def fmt(v) -> str:
    """A table cell: ``—`` for None, strings as given, numbers in 5 significant digits."""
    if v is None:
        return "—"
    if isinstance(v, str):
        return v
    return f"{v:.4e}"


def diverged_cell(diverged, Ts: float | None = None) -> str:
    """Why a metric has no value: ``"diverged at sample k (t = ... s)"`` for one run, or how many
    of the runs diverged and the first sample.  ``diverged``: per-run sample index of divergence
    (-1: none), ``SimResult.meta["diverged"]``."""
    d = [int(k) for k in diverged]
    bad = sorted(k for k in d if k >= 0)
    if not bad:
        raise ValueError("diverged_cell: no run diverged")
    when = f"sample {bad[0]}" + (f" (t = {bad[0] * Ts:.3g} s)" if Ts else "")
    if len(d) == 1:
        return f"diverged at {when}"
    return f"{len(bad)} of {len(d)} runs diverged (first at {when})"


def metric_cell(value, diverged=None, Ts: float | None = None):
    """``value`` if it is a finite number (or None / a string), otherwise the divergence that
    explains it (:func:`diverged_cell`); a non-finite value without a diverged run is an error."""
    if value is None or isinstance(value, str) or math.isfinite(value):  # (numbers: numpy scalars too)
        return value
    if diverged is not None and any(int(k) >= 0 for k in diverged):
        return diverged_cell(diverged, Ts)
    raise NonFiniteError("metric", value, "a finite number (no run diverged, so nothing explains it)")


_NONFINITE_TEXT = {"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"}


def write_table(rows: list[dict], columns: list[str], md_path, csv_path=None, title: str = "", notes: str = ""):
    """Write rows (dicts) as a Markdown table (and a CSV with the same columns).

    A NaN / inf cell is refused (NonFiniteError naming the table, row and column), also as text
    ("nan", "inf", "-inf": a number formatted too early): a study says why a number is missing
    (:func:`metric_cell`, e.g. "diverged at sample 22") instead.
    """
    for i, r in enumerate(rows):
        for c in columns:
            v = r.get(c)
            # a number formatted before it got here (f"{inf:.2f}" == "inf") is refused as well
            text_nonfinite = isinstance(v, str) and v.strip().lower() in _NONFINITE_TEXT
            if text_nonfinite or (isinstance(v, numbers.Real) and not isinstance(v, bool) and not math.isfinite(v)):
                raise NonFiniteError(f"{Path(md_path).name} row {i} column {c!r}", v,
                                     "a finite number, or a string saying why there is none (metric_cell)")
    md = [f"## {title}", ""] if title else []
    md.append("| " + " | ".join(columns) + " |")
    md.append("|" + "---|" * len(columns))
    for r in rows:
        md.append("| " + " | ".join(fmt(r.get(c)) for c in columns) + " |")
    if notes:
        md += ["", notes]
    Path(md_path).parent.mkdir(parents=True, exist_ok=True)
    Path(md_path).write_text("\n".join(md) + "\n")
    if csv_path:
        with open(csv_path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow(r)


def versions() -> dict:
    """Versions of symctl and the libraries a result depends on (package metadata, no imports)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for dist in ("symctl", "casadi", "pin", "torch", "numpy"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    return out


def compute_text(records: dict) -> str:
    from .runner import compute_seconds

    secs, missing = compute_seconds(records)
    tail = f"; {missing} records written before job times were kept are not counted" if missing else ""
    return f"{secs:.1f} s summed over the {len(records)} jobs' records (on their workers){tail}"


def report_header(title: str, *, preset: str, runs: str, seeds: str, wall_seconds: float, reuse: str,
                  differences: list, figures: list = (), options: str = "", records: dict | None = None) -> str:
    """The opening of a study report: what ran, with what, how long, and where ours differ.

    ``differences``: (table, one line saying where and why ours differ); ``figures``: file names;
    ``records``: the run's job records, whose kept compute times (``job_seconds``, reused records
    included) give the results' compute time beside this invocation's wall time.
    """
    v = versions()
    lines = [f"# {title}", "",
             f"- preset: `{preset}`" + (f"; options: {options}" if options else ""),
             f"- runs per row: {runs}",
             f"- seeds: {seeds}",
             "- versions: " + ", ".join(f"{k} {val}" for k, val in v.items()),
             f"- wall time of this invocation: {wall_seconds:.1f} s",
             *([f"- compute time of the results: {compute_text(records)}"] if records is not None else []),
             f"- results reuse: {reuse}", "",
             "## Where and why ours differ (details: docs/studies.md)", ""]
    lines += [f"- **{t}**: {d}" for t, d in differences]
    if figures:
        # embedded, so the report shows them (on GitHub and on the site's result pages)
        lines += ["", "## Figures"] + [line for f in figures for line in ("", f"![{f}]({f})")]
    return "\n".join(lines) + "\n\n"
