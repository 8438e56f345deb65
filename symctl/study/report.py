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
