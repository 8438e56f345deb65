"""The documentation site's hooks (tools/docs_site.py) and its nav: nothing left out, links right.

`make docs` (CI, after the tests) builds the site with --strict; these tests check the parts of
the hooks a build would not make obvious, without MkDocs installed.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from helpers import load_tool

ROOT = Path(__file__).resolve().parents[1]
docs_site = load_tool("docs_site")
griffe_roles = load_tool("griffe_roles")
griffe_generated = load_tool("griffe_generated")

SITE_FILES = {"scaling.md", "errors.md", "studies.md", "studies/mico_full/REPORT.md", "tutorials/urdf_to_c.md",
              "index.md", "urdf.md", "developers.md"}


def _rewrite(markdown, origin, page):
    return docs_site.rewrite_links(markdown, origin, page, SITE_FILES)


def test_readme_links_to_docs_become_site_links():
    assert _rewrite("see [scaling](docs/scaling.md).", "README.md", "index.md") == "see [scaling](scaling.md)."


def test_a_docs_page_link_to_a_repository_page_becomes_its_site_page():
    assert _rewrite("[urdf](../urdf/README.md)", "docs/robots.md", "robots.md") == "[urdf](urdf.md)"


def test_links_from_a_nested_page_are_relative_to_it():
    out = _rewrite("[dev](../../DEVELOPERS.md) [s](../studies.md)", "docs/tutorials/x.md", "tutorials/x.md")
    assert out == "[dev](../developers.md) [s](../studies.md)"


def test_anchors_survive_the_rewrite():
    assert _rewrite("[e](docs/errors.md#models)", "README.md", "index.md") == "[e](errors.md#models)"


def test_images_are_rewritten_like_links():
    assert _rewrite("![r](docs/studies/mico_full/REPORT.md)", "README.md", "index.md") == "![r](studies/mico_full/REPORT.md)"


def test_code_is_never_rewritten():
    inline = 'call `fs["x"](docs/scaling.md)` here'
    fenced = "```python\nf[0](docs/scaling.md)\n```"
    assert _rewrite(inline, "README.md", "index.md") == inline
    assert _rewrite(fenced, "README.md", "index.md") == fenced


def test_an_unknown_target_is_left_for_the_strict_build_to_report():
    assert _rewrite("[x](docs/missing.md)", "README.md", "index.md") == "[x](docs/missing.md)"


def test_external_links_and_anchors_are_untouched():
    text = "[a](https://example.org/docs/scaling.md) [b](#here) [c](mailto:x@y)"
    assert _rewrite(text, "README.md", "index.md") == text


def test_the_api_reference_covers_every_subpackage_and_module():
    import symctl

    pages = docs_site.api_pages()
    missing = [name for name in (*symctl.SUBPACKAGES, *docs_site.API_MODULES) if f"api/{name}.md" not in pages]
    modules = [f"symctl.{p.parent.name}.{p.stem}" for p in (ROOT / "symctl").glob("*/*.py")
               if p.stem != "__init__" and not p.stem.startswith("_")]
    unrendered = [m for m in modules if f"::: {m}\n" not in pages[f"api/{m.split('.')[1]}.md"]]
    assert missing == []
    assert unrendered == []


def test_every_subpackage_and_top_level_module_is_reachable_and_has_a_page():
    """``symctl.<name>`` after a bare ``import symctl`` (SUBPACKAGES), and an API page for it."""
    import symctl

    names = {p.stem for p in (ROOT / "symctl").glob("*.py") if p.stem != "__init__"}
    names |= {p.parent.name for p in (ROOT / "symctl").glob("*/__init__.py")}
    assert names - set(symctl.SUBPACKAGES) - set(docs_site.API_MODULES) == set()


def test_the_studies_index_lists_every_published_run():
    text = docs_site.studies_index()
    runs = sorted(p.parent.name for p in (ROOT / "docs" / "studies").glob("*/REPORT.md"))
    assert runs and all(f"({run}/REPORT.md)" in text for run in runs)


def _nav_pages(nav) -> list[str]:
    out = []
    for item in nav:
        value = next(iter(item.values())) if isinstance(item, dict) else item
        out += _nav_pages(value) if isinstance(value, list) else [value]
    return out


def test_every_guide_page_is_in_the_nav():
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    nav = set(_nav_pages(config["nav"]))
    pages = {str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").rglob("*.md")
             if (ROOT / "docs" / "studies") not in p.parents or p.parent == ROOT / "docs" / "studies"}
    # (published runs, their tables/ included: reached from the studies index)
    generated = set(docs_site.EXTERNAL_PAGES.values()) | {"studies/index.md"}
    assert pages - nav == set()
    assert nav - pages - generated == set()


@pytest.mark.parametrize("origin", sorted(docs_site.EXTERNAL_PAGES))
def test_every_external_page_exists(origin):
    assert (ROOT / origin).is_file()


@pytest.mark.parametrize(("role", "markdown"), [
    (":class:`~symctl.streams.RunStreams`", "[`RunStreams`][symctl.streams.RunStreams]"),
    (":func:`symctl.sim.simulate`", "[`symctl.sim.simulate`][symctl.sim.simulate]"),
    (":meth:`save`", "`save`"),
    (":meth:`MPCProblem.cost_batch`", "`MPCProblem.cost_batch`"),
    (":mod:`ctypes`", "`ctypes`"),
    (":func:`~symctl.optim.minimize()`", "[`minimize()`][symctl.optim.minimize]"),
    (":py:class:`symctl.control.PID`", "[`symctl.control.PID`][symctl.control.PID]"),
])
def test_sphinx_roles_become_markdown(role, markdown):
    assert griffe_roles.convert_roles(f"see {role}.") == f"see {markdown}."


def test_text_without_roles_is_unchanged():
    text = "a ratio: b / b0 in (0, 2); ``code``: and `x`"
    assert griffe_roles.convert_roles(text) == text


def test_the_site_lists_every_generated_robot_function_with_its_spec_docstring():
    from symctl.robots.robot import Robot
    from symctl.symbolic.function_table import FUNCTIONS

    got = griffe_generated.generated_members(Robot)
    assert got == {name: spec.doc for name, spec in FUNCTIONS.items()}


def test_a_class_without_generated_members_adds_none():
    from symctl.robots.model import FrameFunctions

    assert griffe_generated.generated_members(FrameFunctions) == {}


def test_the_robots_pages_list_inherited_members():
    assert "inherited_members: true" in docs_site._package_page("robots")
