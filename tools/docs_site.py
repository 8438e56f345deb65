"""MkDocs hooks of the documentation site (``mkdocs.yml``: ``hooks: [tools/docs_site.py]``).

Three things the site needs that plain MkDocs does not do:

* pages from outside ``docs/``: the repository's README is the home page, DEVELOPERS.md,
  urdf/README.md and CHANGELOG.md are pages too (``EXTERNAL_PAGES``), without copies that would
  drift from the originals;
* links written for the repository (GitHub renders README.md's ``docs/scaling.md`` and
  docs/robots.md's ``../urdf/README.md``) are rewritten to the site's pages, so one Markdown file
  reads right in both places; a link to a file that is neither a page nor a file of ``docs/``
  is left alone, so ``mkdocs build --strict`` reports it;
* an index of the published study runs (``docs/studies/<run>/REPORT.md``, copied from
  ``results/`` by tools/publish_results.py), generated from what is there;
* the API reference: one page per sub-package of ``symctl.SUBPACKAGES`` (and per top-level
  module of ``API_MODULES``), each rendering every module of the package through mkdocstrings,
  members restricted to the module's ``__all__`` (``filters: public``).  The pages and their nav
  section are generated, so a new module or sub-package cannot be left out of the reference.
"""

from __future__ import annotations

import pkgutil
import posixpath
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: repository file -> page of the site
EXTERNAL_PAGES = {
    "README.md": "index.md",
    "DEVELOPERS.md": "developers.md",
    "urdf/README.md": "urdf.md",
    "CHANGELOG.md": "changelog.md",
}

#: top-level modules of symctl with their own API page beside ``symctl.SUBPACKAGES`` (which holds
#: the lazily imported ones: validate, fileio, streams)
API_MODULES = ("errors",)

_LINK = re.compile(r"(!?\[[^\]]*\]\()([^)\s]+)(\))")
_SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


def api_pages() -> dict[str, str]:
    """``{page path: markdown}`` of the API reference, one page per sub-package / module."""
    import symctl

    pages = {"api/index.md": _api_index(symctl)}
    for name in symctl.SUBPACKAGES:
        pages[f"api/{name}.md"] = _package_page(name)
    for name in API_MODULES:
        pages[f"api/{name}.md"] = _package_page(name)
    return pages


#: packages whose classes inherit public members from a mixin (symctl.robots.model.FrameFunctions:
#: fk, jacobian, fk_frame, jacobian_frame): their pages list the inherited members too
INHERITING = {"robots"}


def _package_modules(name: str) -> list[str]:
    """The modules of sub-package ``symctl.<name>``, in file order (no private ``_x`` modules)."""
    package_dir = ROOT / "symctl" / name
    if not (package_dir / "__init__.py").is_file():
        return []
    return sorted(m.name for m in pkgutil.iter_modules([str(package_dir)]) if not m.name.startswith("_"))


def _package_page(name: str) -> str:
    """A module's page (its ``__all__``), or a package's: its docstring, then each of its modules."""
    modules = _package_modules(name)
    lines = [f"# `symctl.{name}`", "", f"::: symctl.{name}", "    options:", "      show_root_heading: false"]
    if modules:
        lines.append("      members: false")
    lines.append("")
    for module in modules:
        lines += [f"::: symctl.{name}.{module}"]
        if name in INHERITING:
            lines += ["    options:", "      inherited_members: true"]
        lines.append("")
    return "\n".join(lines)


def _api_index(symctl) -> str:
    lines = ["# API reference", "",
             "Generated from the docstrings (numpydoc) by mkdocstrings: one page per sub-package, every "
             "module of it, the names of each module's `__all__`.", "", "| page | what it is |", "|---|---|"]
    import importlib

    for name in (*symctl.SUBPACKAGES, *API_MODULES):
        module = importlib.import_module(f"symctl.{name}")
        summary = (module.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
        lines.append(f"| [`symctl.{name}`]({name}.md) | {summary} |")
    return "\n".join(lines) + "\n"


def studies_index() -> str:
    """The index page of the published study runs: each run's report title, tables and figures."""
    lines = ["# Study result pages", "",
             "Each study run's own report, copied unchanged from `results/<run>/` by "
             "`tools/publish_results.py` (the discussion of every number against the thesis: "
             "[Results and differences](../studies.md)).", "",
             "| run | report | tables | figures |", "|---|---|---|---|"]
    for report in sorted((ROOT / "docs" / "studies").glob("*/REPORT.md")):
        run = report.parent.name
        title = next((ln[2:].strip() for ln in report.read_text(encoding="utf-8").splitlines() if ln.startswith("# ")), run)
        tables = sorted(p.name for p in report.parent.glob("*.md") if p.name != "REPORT.md")
        figures = sorted(p.name for p in report.parent.glob("*.png"))
        lines.append(f"| `{run}` | [{title}]({run}/REPORT.md) | "
                     + ", ".join(f"[{t[:-3]}]({run}/{t})" for t in tables) + " | "
                     + ", ".join(f"[{f[:-4]}]({run}/{f})" for f in figures) + " |")
    return "\n".join(lines) + "\n"


def on_config(config):
    """Append the generated API reference to the nav."""
    import symctl

    names = sorted(set(symctl.SUBPACKAGES) | set(API_MODULES))
    section = [{"Overview": "api/index.md"}] + [{f"symctl.{n}": f"api/{n}.md"} for n in names]
    config["nav"] = [*(config["nav"] or []), {"API reference": section}]
    return config


def on_files(files, config):
    """Add the external pages and the API reference to the site's files."""
    from mkdocs.structure.files import File  # here: the link helpers above are tested without mkdocs

    for origin, page in EXTERNAL_PAGES.items():
        path = ROOT / origin
        files.append(File.generated(config, page, abs_src_path=str(path)))
    for page, markdown in api_pages().items():
        files.append(File.generated(config, page, content=markdown))
    files.append(File.generated(config, "studies/index.md", content=studies_index()))
    return files


def _origin(src_uri: str) -> str | None:
    """The repository path a page's Markdown was written at (links in it are relative to it)."""
    for origin, page in EXTERNAL_PAGES.items():
        if page == src_uri:
            return origin
    if src_uri.startswith("api/") or src_uri == "studies/index.md":
        return None
    return f"docs/{src_uri}"


def site_target(origin: str, target: str, site_files: set[str]) -> str | None:
    """The site path a repository-relative link of the file at ``origin`` points to, or None."""
    path, _, _ = target.partition("#")
    if not path:
        return None
    repo_path = posixpath.normpath(posixpath.join(posixpath.dirname(origin), path))
    if repo_path in EXTERNAL_PAGES:
        return EXTERNAL_PAGES[repo_path]
    if repo_path.startswith("docs/") and repo_path[5:] in site_files:
        return repo_path[5:]
    return None


def rewrite_links(markdown: str, origin: str, src_uri: str, site_files: set[str]) -> str:
    """Rewrite the relative links of ``markdown`` (written at ``origin``) for page ``src_uri``.

    Code (fenced blocks and inline spans) is left alone: ``f["x"](q)`` is not a link.
    """
    out, fence = [], None
    for line in markdown.split("\n"):
        stripped = line.lstrip()
        if fence is None and (stripped.startswith("```") or stripped.startswith("~~~")):
            fence = stripped[:3]
            out.append(line)
            continue
        if fence is not None:
            if stripped.startswith(fence):
                fence = None
            out.append(line)
            continue
        parts = line.split("`")
        for i in range(0, len(parts), 2):  # even parts are outside inline code
            parts[i] = _LINK.sub(lambda m: _rewrite(m, origin, src_uri, site_files), parts[i])
        out.append("`".join(parts))
    return "\n".join(out)


def _rewrite(match: re.Match, origin: str, src_uri: str, site_files: set[str]) -> str:
    target = match.group(2)
    if _SCHEME.match(target) or target.startswith(("/", "#")):
        return match.group(0)
    new = site_target(origin, target, site_files)
    if new is None:
        return match.group(0)
    _, hash_, anchor = target.partition("#")
    relative = posixpath.relpath(new, posixpath.dirname(src_uri) or ".")
    return f"{match.group(1)}{relative}{hash_}{anchor}{match.group(3)}"


def on_page_markdown(markdown: str, page, config, files) -> str:
    origin = _origin(page.file.src_uri)
    if origin is None:
        return markdown
    site_files = {f.src_uri for f in files}
    return rewrite_links(markdown, origin, page.file.src_uri, site_files)
