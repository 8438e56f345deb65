"""Markdown and CSV tables with our numbers beside the published ones."""

from __future__ import annotations

import csv
from pathlib import Path

__all__ = ["write_table", "fmt"]


def fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, str):
        return v
    return f"{v:.4e}"


def write_table(rows: list[dict], columns: list[str], md_path, csv_path=None, title: str = "", notes: str = ""):
    """Write rows (dicts) as a Markdown table (and a CSV with the same columns)."""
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


def report_header(title: str, *, preset: str, runs: str, seeds: str, wall_seconds: float, reuse: str,
                  differences: list, figures: list = (), options: str = "") -> str:
    """The opening of a study report: what ran, with what, how long, and where ours differ.

    ``differences``: (table, one line saying where and why ours differ); ``figures``: file names.
    """
    v = versions()
    lines = [f"# {title}", "",
             f"- preset: `{preset}`" + (f"; options: {options}" if options else ""),
             f"- runs per row: {runs}",
             f"- seeds: {seeds}",
             "- versions: " + ", ".join(f"{k} {val}" for k, val in v.items()),
             f"- wall time of this invocation: {wall_seconds:.1f} s",
             f"- results reuse: {reuse}", "",
             "## Where and why ours differ (details: docs/studies.md)", ""]
    lines += [f"- **{t}**: {d}" for t, d in differences]
    if figures:
        lines += ["", "## Figures", ""] + [f"- [{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n\n"
