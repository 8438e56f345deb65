"""Griffe extension of the documentation site: Sphinx roles in docstrings become Markdown.

symctl's numpydoc docstrings write cross-references the Sphinx way (``:class:`~symctl.x.Y```,
``:func:`run_jobs```, ``:mod:`symctl.errors```); mkdocstrings renders Markdown and would show the
role text raw. Each role becomes:

* a cross-reference ``[Y][symctl.x.Y]`` when its target is a dotted ``symctl.`` path (a public
  name: the API reference renders it, and ``mkdocs build --strict`` fails on one it does not, so a
  stale reference in a docstring cannot land);
* inline code otherwise (a relative name such as ``:meth:`save``` or an outside module such as
  ``:mod:`ctypes```), which reads right without a link that could be wrong.

A leading ``~`` shows the last component only, as in Sphinx.
"""

from __future__ import annotations

import re

try:
    from griffe import Extension
except ImportError:  # without the docs extra: convert_roles is still importable (tests/test_docs_site.py)
    Extension = object

ROLE = re.compile(r":(?:py:)?(class|func|meth|attr|data|mod|exc|obj):`(~?)([\w.]+)(\(\))?`")


def convert_roles(text: str) -> str:
    """The Markdown form of every Sphinx role in ``text`` (see the module docstring)."""

    def one(match: re.Match) -> str:
        _, tilde, target, call = match.groups()
        shown = (target.rsplit(".", 1)[-1] if tilde else target) + (call or "")
        if target.startswith("symctl."):
            return f"[`{shown}`][{target}]"
        return f"`{shown}`"

    return ROLE.sub(one, text)


class SphinxRoles(Extension):
    """Rewrite the roles of every docstring griffe loads."""

    def on_instance(self, *, node, obj, agent, **kwargs) -> None:
        if obj.docstring is not None and ":" in obj.docstring.value:
            obj.docstring.value = convert_roles(obj.docstring.value)
