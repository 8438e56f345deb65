"""Every code block and CLI command of README.md and docs/ runs, or says why not (issue 15).

The blocks of a page run in order (tools/docs_examples.py: directives, substitutions to small
sizes, bash commands run or parsed by their own parsers). Inline code that names a symctl API
(`symctl.optim.minimize`) must resolve after a bare ``import symctl``, and inline ``symctl ...``
commands must parse: prose cannot drift from the code either.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from helpers import load_tool

pytestmark = pytest.mark.docs

ROOT = Path(__file__).resolve().parents[1]
docs_examples = load_tool("docs_examples")

DocsExampleError = docs_examples.DocsExampleError


def _pages() -> list[Path]:
    pages = [ROOT / "README.md", ROOT / "DEVELOPERS.md", ROOT / "CHANGELOG.md", ROOT / "urdf" / "README.md"]
    return pages + sorted((ROOT / "docs").rglob("*.md"))


PAGES = _pages()
PAGES_WITH_CODE = [p for p in PAGES if any(b.language in docs_examples.RUN_LANGUAGES for b in docs_examples.parse_blocks(p))]


def _id(path: Path) -> str:
    return str(path.relative_to(ROOT))


def _page_param(page: Path):
    # a page that trains a network imports torch: on the torch tests' worker (tests/conftest.py)
    text = page.read_text(encoding="utf-8")
    uses_torch = "train_predictor(" in text or "import torch" in text or "symctl study run" in text
    return pytest.param(page, id=_id(page), marks=[pytest.mark.xdist_group("torch")] if uses_torch else [])


@pytest.mark.parametrize("page", [_page_param(p) for p in PAGES_WITH_CODE])
def test_page_blocks_run(page, tmp_path):
    result = docs_examples.run_page(page, tmp_path)
    # a tutorial's figures are the ones its code writes (committed beside it at full size)
    figures = re.findall(r"!\[[^\]]*\]\(([\w.-]+\.png)\)", page.read_text(encoding="utf-8")) if "tutorials" in page.parts else []
    assert bool(result.executed or result.skipped)
    assert [f for f in figures if not (tmp_path / f).is_file()] == []


TUTORIALS = sorted((ROOT / "docs" / "tutorials").glob("*.md"))


def test_four_tutorials_with_their_figures():
    figures = {t.name: re.findall(r"!\[[^\]]*\]\(([\w.-]+\.png)\)", t.read_text(encoding="utf-8")) for t in TUTORIALS}
    missing = [f for fs in figures.values() for f in fs if not (ROOT / "docs" / "tutorials" / f).is_file()]
    assert len(TUTORIALS) == 4
    assert all(figures.values())
    assert missing == []


@pytest.mark.parametrize("page", PAGES, ids=_id)
def test_every_fence_is_classified(page):
    """A fence has a language; a skipped block has a reason (parse_blocks refuses it otherwise)."""
    unclassified = [b.where for b in docs_examples.parse_blocks(page)
                    if b.language not in docs_examples.RUN_LANGUAGES | docs_examples.DATA_LANGUAGES and b.skip is None]
    assert unclassified == []


def test_the_docs_have_runnable_blocks():
    """The parametrisation above is not empty by accident: the README's quick start is among them."""
    assert ROOT / "README.md" in PAGES_WITH_CODE and len(PAGES_WITH_CODE) >= 10


# ----------------------------------------------------------------------------------------------
# prose: inline names and commands

_INLINE = re.compile(r"(?<!`)`([^`\n]+)`(?!`)")
_API_NAME = re.compile(r"^(symctl(?:\.[A-Za-z_]\w*)+)")


def _inline_spans(page: Path) -> list[str]:
    """Inline code spans outside fences; a span may continue over a line break (one paragraph)."""
    spans, fence, paragraph = [], False, []
    for line in page.read_text(encoding="utf-8").split("\n") + [""]:
        if line.lstrip().startswith(("```", "~~~")):
            fence = not fence
            continue
        if fence:
            continue
        if line.strip():
            paragraph.append(line.strip())
            continue
        spans += _INLINE.findall(" ".join(paragraph).replace("``", "\0"))
        paragraph = []
    return [s for s in spans if "\0" not in s]


def _inline_api_names() -> list[tuple[str, str]]:
    found = set()
    for page in PAGES:
        for span in _inline_spans(page):
            m = _API_NAME.match(span.strip())
            if m:
                found.add((_id(page), m.group(1)))
    return sorted(found)


INLINE_API_NAMES = _inline_api_names()


@pytest.mark.parametrize(("page", "name"), INLINE_API_NAMES, ids=[f"{p}:{n}" for p, n in INLINE_API_NAMES])
def test_inline_api_name_resolves_after_import_symctl(page, name):
    """`symctl.<sub-package>` is an attribute of a bare ``import symctl`` (the README's
    `symctl.optim.minimize(...)` once failed there); below it a name is an attribute or a module."""
    import importlib

    import symctl

    parts = name.split(".")
    if not hasattr(symctl, parts[1]):
        pytest.fail(f"{page}: `{name}`: `import symctl` gives no symctl.{parts[1]}")
    obj = getattr(symctl, parts[1])
    for i, part in enumerate(parts[2:], start=2):
        if not hasattr(obj, part):
            try:
                obj = importlib.import_module(".".join(parts[: i + 1]))
                continue
            except ModuleNotFoundError:
                pytest.fail(f"{page}: `{name}`: {'.'.join(parts[:i])} has no attribute or module {part!r}")
        obj = getattr(obj, part)


def test_the_optim_prose_example_is_among_the_names():
    """The README's `symctl.optim.minimize(...)` (which once failed after `import symctl`) is checked."""
    assert ("README.md", "symctl.optim.minimize") in INLINE_API_NAMES


def _inline_commands() -> list[tuple[str, str]]:
    found = set()
    for page in PAGES:
        for span in _inline_spans(page):
            span = span.strip()
            if re.match(r"^symctl [a-z]", span):
                found.add((_id(page), span))
    return sorted(found)


def _inline_scripts() -> list[tuple[str, str]]:
    found = set()
    for page in PAGES:
        for span in _inline_spans(page):
            if re.match(r"^(\.venv/bin/)?python3? (studies|tools)/\w+\.py", span.strip()):
                found.add((_id(page), span.strip()))
    return sorted(found)


INLINE_SCRIPTS = _inline_scripts()


@pytest.mark.parametrize(("page", "command"), INLINE_SCRIPTS, ids=[f"{p}:{c}" for p, c in INLINE_SCRIPTS])
def test_inline_script_command_parses(page, command, tmp_path):
    cmd = docs_examples.parse_commands(docs_examples.Block(ROOT / page, 0, "bash", command + "\n"))[0]
    docs_examples.check_command(cmd, tmp_path)


INLINE_COMMANDS = _inline_commands()


@pytest.mark.parametrize(("page", "command"), INLINE_COMMANDS, ids=[f"{p}:{c}" for p, c in INLINE_COMMANDS])
def test_inline_symctl_command_exists(page, command):
    docs_examples.check_inline_command(command)


def test_an_inline_command_with_a_stale_option_or_subcommand_fails():
    with pytest.raises(DocsExampleError, match="no option"):
        docs_examples.check_inline_command("symctl check --eso-ordre")
    with pytest.raises(DocsExampleError, match="no sub-command 'simulate'"):
        docs_examples.check_inline_command("symctl bench simulate")


# ----------------------------------------------------------------------------------------------
# the runner itself fails when it should


def _page(tmp_path: Path, text: str) -> Path:
    page = tmp_path / "page.md"
    page.write_text(text, encoding="utf-8")
    return page


def test_a_failing_python_block_names_its_line(tmp_path):
    page = _page(tmp_path, "# t\n\n```python\nx = 1\n```\n\ntext\n\n```python\nraise ValueError('boom')\n```\n")
    with pytest.raises(DocsExampleError, match=r"page.md:9: ValueError: boom"):
        docs_examples.run_page(page, tmp_path)


def test_blocks_of_a_page_share_names(tmp_path):
    page = _page(tmp_path, "```python\nx = 41\n```\n<!-- docs-test: check: y == 42 -->\n```python\ny = x + 1\n```\n")
    assert len(docs_examples.run_page(page, tmp_path).executed) == 2


def test_a_false_check_fails(tmp_path):
    page = _page(tmp_path, "<!-- docs-test: check: x == 2 -->\n```python\nx = 1\n```\n")
    with pytest.raises(DocsExampleError, match="check failed: x == 2"):
        docs_examples.run_page(page, tmp_path)


def test_replace_substitutes_and_must_match(tmp_path):
    page = _page(tmp_path, "<!-- docs-test: replace: runs=1000 => runs=4 -->\n<!-- docs-test: check: runs == 4 -->\n"
                           "```python\nruns=1000\n```\n")
    docs_examples.run_page(page, tmp_path)
    page = _page(tmp_path, "<!-- docs-test: replace: runs=9 => runs=4 -->\n```python\nruns=1000\n```\n")
    with pytest.raises(DocsExampleError, match="does not occur"):
        docs_examples.run_page(page, tmp_path)


def test_skip_needs_a_reason_and_a_fence_a_language(tmp_path):
    with pytest.raises(DocsExampleError, match="needs a reason"):
        docs_examples.parse_blocks(_page(tmp_path, "<!-- docs-test: skip: -->\n```python\nx\n```\n"))
    with pytest.raises(DocsExampleError, match="without a language"):
        docs_examples.run_page(_page(tmp_path, "```\nsymctl model planar2dof\n```\n"), tmp_path)


def test_a_directive_away_from_its_fence_is_refused(tmp_path):
    with pytest.raises(DocsExampleError, match="directly above a fence"):
        docs_examples.parse_blocks(_page(tmp_path, "<!-- docs-test: run -->\nprose\n```bash\nsymctl model x\n```\n"))
    with pytest.raises(DocsExampleError, match="unknown docs-test directive"):
        docs_examples.parse_blocks(_page(tmp_path, "<!-- docs-test: runn -->\n```bash\nsymctl model x\n```\n"))


def test_a_stale_option_fails_the_parse_check(tmp_path):
    page = _page(tmp_path, "```bash\nsymctl model planar2dof --no-such-option 3\n```\n")
    with pytest.raises(DocsExampleError, match="does not accept"):
        docs_examples.run_page(page, tmp_path)


def test_a_stale_script_option_fails_the_parse_check(tmp_path):
    page = _page(tmp_path, "```bash\npython studies/planar_pid_ctc.py --no-such-option\n```\n")
    with pytest.raises(DocsExampleError, match="exited 2"):
        docs_examples.run_page(page, tmp_path)


def test_an_exit_status_the_docs_claim_is_checked(tmp_path):
    ok = "<!-- docs-test: run -->\n```bash\nsymctl check --w0 120 --Ts 0.02 --strict   # exit 1: unstable\n```\n"
    assert docs_examples.run_page(_page(tmp_path, ok), tmp_path).commands_run
    wrong = "<!-- docs-test: run -->\n```bash\nsymctl check --w0 120 --Ts 0.02 --strict\n```\n"
    with pytest.raises(DocsExampleError, match="exited 1, the docs say 0"):
        docs_examples.run_page(_page(tmp_path, wrong), tmp_path)


def test_an_unknown_program_must_be_marked(tmp_path):
    with pytest.raises(DocsExampleError, match="unknown program 'rm'"):
        docs_examples.run_page(_page(tmp_path, "```bash\nrm -rf build\n```\n"), tmp_path)


def test_output_directive(tmp_path):
    page = _page(tmp_path, "<!-- docs-test: output: 42 -->\n```python\nprint(6 * 7)\n```\n")
    docs_examples.run_page(page, tmp_path)
    page = _page(tmp_path, "<!-- docs-test: output: 43 -->\n```python\nprint(6 * 7)\n```\n")
    with pytest.raises(DocsExampleError, match="does not contain '43'"):
        docs_examples.run_page(page, tmp_path)


# -- numbers quoted in prose (tools/docs_values.py) ----------------------------------------------

docs_values = load_tool("docs_values")


@pytest.mark.parametrize("page", PAGES, ids=_id)
def test_quoted_numbers_match_their_files(page):
    docs_values.check_values(page)


def test_the_studies_page_checks_its_quoted_numbers():
    assert docs_values.check_values(ROOT / "docs" / "studies.md") >= 10


def _value_page(tmp_path: Path, text: str) -> Path:
    (tmp_path / "res.txt").write_text("ratio = 1.8512\nrows: 113\n")
    page = tmp_path / "p.md"
    page.write_text(text.replace("RES", os.path.relpath(tmp_path / "res.txt", docs_values.ROOT)))
    return page


def test_a_quoted_number_its_file_holds_passes(tmp_path):
    page = _value_page(tmp_path, "<!-- docs-value: RES /ratio = ([0-9.]+)/ .3g -->\nThe ratio is 1.85 here.\n")
    assert docs_values.check_values(page) == 1


def test_a_quoted_number_its_file_no_longer_holds_fails(tmp_path):
    page = _value_page(tmp_path, "<!-- docs-value: RES /rows: (\\d+)/ -->\nThe file has 102 rows.\n")
    with pytest.raises(docs_values.DocsValueError, match="'113'"):
        docs_values.check_values(page)


def test_a_value_quoted_after_the_blank_line_does_not_count(tmp_path):
    page = _value_page(tmp_path, "<!-- docs-value: RES /rows: (\\d+)/ -->\nNo number here.\n\n113 rows later.\n")
    with pytest.raises(docs_values.DocsValueError, match="does not quote"):
        docs_values.check_values(page)


@pytest.mark.parametrize("text, match", [
    ("<!-- docs-value: RES /nothing (\\d+)/ -->\nx\n", "matches nothing"),
    ("<!-- docs-value: missing.txt /x/ -->\nx\n", "does not exist"),
    ("<!-- docs-value: RES /rows: (\\d+)/ -->\n", "no prose after it"),
    ("<!-- docs-value: RES -->\nx\n", "malformed"),
    ("<!-- docs-value: RES /(ratio) = / .2f -->\nx\n", "cannot format"),
])
def test_a_broken_directive_names_its_problem(tmp_path, text, match):
    with pytest.raises(docs_values.DocsValueError, match=match):
        docs_values.check_values(_value_page(tmp_path, text))


def test_a_directive_quoted_inline_is_prose_not_a_directive(tmp_path):
    page = _value_page(tmp_path, "Write `<!-- docs-value: FILE /REGEX/ -->` above a paragraph.\n")
    assert docs_values.check_values(page) == 0
