"""The benchmarks' tables: markdown for docs/benchmarks.md, or plain text whose columns line up
(each as wide as its widest cell or header; the first column left-aligned, numbers right-aligned)."""

from __future__ import annotations

__all__ = ["text_table", "markdown_table", "print_table"]


def text_table(head, lines) -> str:
    """Aligned plain-text table of string cells (a header row, then one row per line)."""
    rows = [[str(h) for h in head]] + [[str(c) for c in line] for line in lines]
    widths = [max(len(r[j]) for r in rows) for j in range(len(head))]
    out = []
    for r in rows:
        cells = [r[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(r[1:], widths[1:])]
        out.append("  ".join(cells).rstrip())
    return "\n".join(out)


def markdown_table(head, lines) -> str:
    rows = ["| " + " | ".join(map(str, head)) + " |", "|" + "---|" * len(head)]
    return "\n".join(rows + ["| " + " | ".join(map(str, line)) + " |" for line in lines])


def print_table(head, lines, markdown: bool) -> None:
    print(markdown_table(head, lines) if markdown else text_table(head, lines))
