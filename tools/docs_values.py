"""Numbers quoted in prose, checked against the result files they cite.

A page marks a quoted number with a directive on the line(s) before the paragraph or list item
that quotes it::

    <!-- docs-value: docs/studies/thesis_consistency.txt /(\\d+) tables, \\d+ rows/ -->
    <!-- docs-value: docs/studies/x/table.md /\\| CTC \\| ([0-9.e+-]+) \\|/ .3g -->
    The thesis's tables (21 tables, ...)

``PATH`` is relative to the repository root; ``/REGEX/`` is searched in the file and its first
group (or the whole match) is the value; an optional format spec (Python's ``format``
mini-language, e.g. ``.3g``, ``.1%``) formats it as a number first.  The value must occur verbatim
in the block that follows the directives (up to the next blank line), so a re-run that moves a
published number fails the docs test until the prose is updated.  No expression is evaluated.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_VALUE = re.compile(r"<!--\s*docs-value:\s*(\S+)\s+/(.*?)/(?:\s+(\S+))?\s*-->")

__all__ = ["ValueCheck", "DocsValueError", "parse_values", "check_values"]


class DocsValueError(AssertionError):
    """A quoted number that its file no longer holds (or a malformed directive)."""


@dataclass(frozen=True)
class ValueCheck:
    page: Path
    line: int       #: 1-based line of the directive
    path: str       #: the cited file, relative to the repository root
    pattern: str
    spec: str | None
    block: str      #: the prose that must quote the value

    def where(self) -> str:
        return f"{self.page}:{self.line}"


def parse_values(page: Path) -> list[ValueCheck]:
    """Every docs-value directive of a page with the block it guards."""
    lines = Path(page).read_text().splitlines()
    out, pending = [], []
    for i, line in enumerate(lines):
        m = _VALUE.fullmatch(line.strip())  # (a directive is a line of its own; inline code mentioning one is prose)
        if m:
            pending.append((i + 1, m))
            continue
        if line.strip().startswith("<!--") and "docs-value:" in line:
            raise DocsValueError(f"{page}:{i + 1}: malformed docs-value directive (PATH /REGEX/ [FORMAT]): {line.strip()}")
        if pending and line.strip():
            block = [line]
            for nxt in lines[i + 1:]:
                if not nxt.strip() or _VALUE.fullmatch(nxt.strip()):
                    break
                block.append(nxt)
            out.extend(ValueCheck(Path(page), n, m.group(1), m.group(2), m.group(3), "\n".join(block))
                       for n, m in pending)
            pending = []
    if pending:
        raise DocsValueError(f"{page}:{pending[0][0]}: docs-value directive with no prose after it")
    return out


def _value(check: ValueCheck) -> str:
    path = ROOT / check.path
    if not path.is_file():
        raise DocsValueError(f"{check.where()}: cited file {check.path} does not exist")
    try:
        rx = re.compile(check.pattern, re.M)
    except re.error as exc:
        raise DocsValueError(f"{check.where()}: bad regex /{check.pattern}/ ({exc})") from None
    m = rx.search(path.read_text())
    if m is None:
        raise DocsValueError(f"{check.where()}: /{check.pattern}/ matches nothing in {check.path}")
    text = m.group(1) if rx.groups else m.group(0)
    if check.spec is None:
        return text
    try:
        return format(float(text), check.spec)
    except ValueError as exc:
        raise DocsValueError(f"{check.where()}: cannot format {text!r} from {check.path} with {check.spec!r} ({exc})") \
            from None


def check_values(page: Path) -> int:
    """Checks every directive of a page; the number checked.  Raises DocsValueError on the first miss."""
    checks = parse_values(page)
    for c in checks:
        v = _value(c)
        if v not in c.block:
            raise DocsValueError(f"{c.where()}: {c.path} gives {v!r} (/{c.pattern}/), which the prose after the "
                                 f"directive does not quote: {c.block[:200]!r}")
    return len(checks)
