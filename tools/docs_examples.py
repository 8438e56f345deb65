"""The code blocks of README.md and docs/: extraction, directives, execution (issue 15).

tests/test_docs_examples.py runs every page's blocks with this module; ``python
tools/docs_examples.py PAGE...`` runs them by hand (``--figures DIR`` keeps the figures a page's
blocks save, e.g. the tutorials' ones, at the sizes the page shows: no substitutions).

A fenced block runs unless the directive comment right above it says otherwise. Directives are
HTML comments (invisible on GitHub and on the site), one or more directly above the fence::

    <!-- docs-test: skip: <reason> -->          not executed; the reason is required
    <!-- docs-test: replace: OLD => NEW -->     run with OLD replaced by NEW (small sizes); repeatable
    <!-- docs-test: run -->                     bash: run every command for real (default: parse only)
    <!-- docs-test: run: symctl model; symctl check -->   bash: only the commands with these prefixes
    <!-- docs-test: check: EXPR -->             python: EXPR must be true after the block; repeatable
    <!-- docs-test: output: TEXT -->            the block's output (stdout) must contain TEXT
    <!-- docs-test: setup
    python lines run before the block, not shown
    -->
    <!-- docs-test: compile: cc -O2 {src} x.c -o {exe} -->   c: compile {src} (the block) and run it

The blocks of one page run in order in one namespace and one temporary working directory, so a
later block sees the names and files of the earlier ones (docs/codegen.md's Python block loads
what its ``symctl export`` wrote). Languages: ``python``, ``bash``, ``c`` run; ``text``,
``toml`` and ``console``-free others are data (never executed, nothing to mark); a fence without
a language is an error (it cannot be classified).

Bash commands are not run through a shell. Each line (``\\`` continuations joined, ``# comment``
stripped, leading ``VAR=value`` assignments dropped) is one command, and a command that is not run
for real is still checked: ``symctl ...`` by parsing its arguments with symctl's own parser, a
Python script (``python studies/x.py ...``) by parsing its arguments in a subprocess that stops
right after ``parse_args``, ``dask ...`` with ``--help``, ``make T`` with ``make -n T``. A
trailing comment ``# exit N`` is the exit status the command must return when run.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: languages whose blocks are data, never executed
DATA_LANGUAGES = frozenset({"text", "toml", "json", "yaml", "ini", "csv", "markdown", "md", "console-output"})
#: languages whose blocks run
RUN_LANGUAGES = frozenset({"python", "bash", "c"})

_FENCE = re.compile(r"^(\s*)(```+|~~~+)\s*([\w+-]*)\s*$")
_DIRECTIVE = re.compile(r"<!--\s*docs-test:\s*(.*?)\s*-->", re.S)


class DocsExampleError(AssertionError):
    """A documentation block failed, or its directives are malformed (the message names the block)."""


@dataclasses.dataclass
class Block:
    """One fenced block of a Markdown file."""

    path: Path
    line: int            #: 1-based line of the opening fence
    language: str        #: "" when the fence has none
    code: str
    skip: str | None = None              #: the reason it is not executed
    replace: list[tuple[str, str]] = dataclasses.field(default_factory=list)
    run: list[str] | None = None         #: bash: prefixes run for real ([""]: all); None: parse only
    checks: list[str] = dataclasses.field(default_factory=list)
    output: list[str] = dataclasses.field(default_factory=list)
    setup: str = ""
    compile: str | None = None

    @property
    def where(self) -> str:
        try:
            name = self.path.relative_to(ROOT)
        except ValueError:
            name = self.path
        return f"{name}:{self.line}"

    @property
    def source(self) -> str:
        """The code as executed: the replacements applied (each must occur)."""
        code = self.code
        for old, new in self.replace:
            if old not in code:
                raise DocsExampleError(f"{self.where}: replace: {old!r} does not occur in the block")
            code = code.replace(old, new)
        return code


def parse_blocks(path: Path) -> list[Block]:
    """The fenced blocks of ``path`` with the directives written directly above each."""
    text = Path(path).read_text(encoding="utf-8")
    lines = text.split("\n")
    blocks, i, pending = [], 0, []
    while i < len(lines):
        line = lines[i]
        if "<!--" in line and "docs-test:" in line:
            j = i
            chunk = line
            while "-->" not in chunk and j + 1 < len(lines):
                j += 1
                chunk += "\n" + lines[j]
            for m in _DIRECTIVE.finditer(chunk):
                pending.append((i + 1, m.group(1)))
            i = j + 1
            continue
        m = _FENCE.match(line)
        if m:
            indent, fence, language = m.groups()
            body, j = [], i + 1
            while j < len(lines) and not lines[j].strip().startswith(fence[:3]):
                body.append(lines[j][len(indent):] if lines[j].startswith(indent) else lines[j])
                j += 1
            if j == len(lines):
                raise DocsExampleError(f"{path}:{i + 1}: fence {fence} is never closed")
            block = Block(Path(path), i + 1, language.lower(), "\n".join(body) + "\n")
            for where, directive in pending:  # only blank lines since them (else raised below)
                _apply_directive(block, where, directive)
            pending = []
            blocks.append(block)
            i = j + 1
            continue
        if line.strip() and pending:
            raise DocsExampleError(f"{path}:{pending[0][0]}: a docs-test directive must stand directly above a fence")
        i += 1
    if pending:
        raise DocsExampleError(f"{path}:{pending[0][0]}: a docs-test directive with no block below it")
    return blocks


def _apply_directive(block: Block, line: int, directive: str) -> None:
    where = f"{block.path}:{line}"
    key, _, value = directive.partition(":") if not directive.startswith("setup") else ("setup", "", directive[5:])
    key, value = key.strip(), value.strip()
    if key == "skip":
        if not value:
            raise DocsExampleError(f"{where}: 'skip' needs a reason: <!-- docs-test: skip: why -->")
        block.skip = value
    elif key == "replace":
        old, sep, new = value.partition("=>")
        if not sep or not old.strip():
            raise DocsExampleError(f"{where}: expected 'replace: OLD => NEW', got {value!r}")
        block.replace.append((old.strip(), new.strip()))
    elif key == "run":
        block.run = [p.strip() for p in value.split(";") if p.strip()] or [""]
    elif key == "check":
        block.checks.append(value)
    elif key == "output":
        block.output.append(value)
    elif key == "setup":
        block.setup += value.strip("\n") + "\n"
    elif key == "compile":
        block.compile = value
    else:
        raise DocsExampleError(f"{where}: unknown docs-test directive {key!r} "
                               "(skip, replace, run, check, output, setup, compile)")


# ----------------------------------------------------------------------------------------------
# bash commands


@dataclasses.dataclass
class Command:
    """One command line of a bash block."""

    argv: list[str]
    text: str
    exit_code: int = 0


def parse_commands(block: Block) -> list[Command]:
    """The commands of a bash block (continuations joined, comments and env assignments dropped)."""
    commands, pending = [], ""
    for raw in block.source.split("\n"):
        if raw.rstrip().endswith("\\"):
            pending += raw.rstrip()[:-1] + " "
            continue
        line, pending = pending + raw, ""
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        code_part, comment = _split_comment(line)
        argv = shlex.split(code_part)
        while argv and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", argv[0]):
            argv.pop(0)
        if not argv:
            continue
        exit_match = re.search(r"\bexit (\d+)\b", comment)
        commands.append(Command(argv, code_part.strip(), int(exit_match.group(1)) if exit_match else 0))
    return commands


def _split_comment(line: str) -> tuple[str, str]:
    """``cmd args  # comment`` -> (cmd args, comment), a ``#`` inside quotes kept."""
    quote, i = None, 0
    while i < len(line):
        ch = line[i]
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i], line[i + 1:]
        i += 1
    return line, ""


def _program(argv: list[str]) -> tuple[str, list[str]]:
    """(kind, argv without the interpreter): kind in symctl / script / dask / make."""
    head = Path(argv[0]).name
    if head == "symctl":
        return "symctl", argv[1:]
    if re.fullmatch(r"python(3(\.\d+)?)?", head):
        if len(argv) < 2 or not argv[1].endswith(".py"):
            raise DocsExampleError(f"python command without a script: {shlex.join(argv)}")
        return "script", argv[1:]
    if head == "dask":
        return "dask", argv[1:]
    if head == "make":
        return "make", argv[1:]
    raise DocsExampleError(f"unknown program {argv[0]!r} in {shlex.join(argv)}: symctl, python SCRIPT, dask, make "
                           "(or mark the block skip with a reason)")


# a subprocess that imports the script as __main__ and stops right after its parser accepted argv
_PARSE_ONLY = r"""
import argparse, runpy, sys
_orig = argparse.ArgumentParser.parse_args
def _parse_then_stop(self, *a, **k):
    _orig(self, *a, **k)
    raise SystemExit(0)
argparse.ArgumentParser.parse_args = _parse_then_stop
sys.argv = sys.argv[1:]
import os
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # as `python SCRIPT` puts it first
runpy.run_path(sys.argv[0], run_name="__main__")
"""


def check_command(command: Command, cwd: Path) -> None:
    """Check a command without running it: its arguments parse, and its ``--help`` prints
    (argparse formats a help text only when asked: a bad one fails there and nowhere else);
    make's target exists."""
    kind, args = _program(command.argv)
    if kind == "symctl":
        _symctl_parse(command, args)
        _, path = _symctl_subcommand(args, command.text)
        _symctl_parse(command, [*path, "--help"])
        return
    if kind == "script":
        script = ROOT / args[0]
        if not script.is_file():
            raise DocsExampleError(f"`{command.text}`: no script {args[0]} in the repository")
        _subprocess(command, [sys.executable, "-c", _PARSE_ONLY, str(script), *args[1:]], cwd, expect=0)
        _script_help(str(script))
        return
    if kind == "dask":
        dask = Path(sys.executable).parent / "dask"
        _subprocess(command, [str(dask), *[a for a in args if not a.startswith(("tcp://", "-"))][:1], "--help"], cwd, expect=0)
        return
    if kind == "make":
        targets = [a for a in args if "=" not in a and not a.startswith("-")]
        variables = [a for a in args if "=" in a]
        _subprocess(command, ["make", "-n", "-C", str(ROOT), *targets, *variables], cwd, expect=0)
        return


def _symctl_parse(command: Command, args: list[str]) -> None:
    from symctl.cli.main import build_parser

    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            build_parser().parse_args(args)
    except SystemExit as exc:
        if exc.code not in (0, None):
            raise DocsExampleError(f"`{command.text}`: symctl does not accept {args}:\n{err.getvalue()}") from None
    if "--help" in args and "usage: symctl" not in out.getvalue():
        raise DocsExampleError(f"`{command.text}`: `symctl {' '.join(args)}` printed no usage")


@functools.lru_cache(maxsize=None)
def _script_help(script: str) -> None:
    """``python SCRIPT --help`` exits 0 with a usage (once per script and process)."""
    out = _subprocess(Command([script, "--help"], f"python {script} --help"), [sys.executable, script, "--help"], ROOT, 0)
    if "usage:" not in out:
        raise DocsExampleError(f"`python {script} --help` printed no usage")


def check_inline_command(text: str) -> None:
    """A command named in prose (`symctl check --eso-order`, `symctl bench dynamics / sim`): its
    sub-command path exists and every ``--option`` it names belongs to that sub-command."""
    tokens = text.split()
    if not tokens or tokens[0] != "symctl":
        raise DocsExampleError(f"`{text}`: not a symctl command")
    parser, path = _symctl_subcommand(tokens[1:], text)
    options = {s for a in parser._actions for s in a.option_strings}
    unknown = [t.split("=")[0] for t in tokens if t.startswith("--") and t.split("=")[0] not in options]
    if unknown:
        raise DocsExampleError(f"`{text}`: symctl {' '.join(path)} has no option(s) {unknown}")


def _symctl_subcommand(args: list[str], text: str):
    """(parser, sub-command path) of symctl arguments: the leading words that name sub-commands
    (``check``, ``bench dynamics``), walked through symctl's own parser."""
    import argparse

    from symctl.cli.main import build_parser

    parser, path = build_parser(), []
    for token in args:
        subparsers = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subparsers or not re.fullmatch(r"[a-z][a-z0-9-]*", token):
            break
        if token not in subparsers[0].choices:
            raise DocsExampleError(f"`{text}`: symctl {' '.join(path)} has no sub-command {token!r} "
                                   f"({', '.join(subparsers[0].choices)})")
        parser = subparsers[0].choices[token]
        path.append(token)
    return parser, path


def run_command(command: Command, cwd: Path) -> str:
    """Run a command for real in ``cwd``; its output (stdout and stderr)."""
    kind, args = _program(command.argv)
    if kind == "symctl":
        from symctl.cli.main import main

        out, err = io.StringIO(), io.StringIO()
        old = Path.cwd()
        os.chdir(cwd)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = main(args)
                except SystemExit as exc:
                    code = exc.code if isinstance(exc.code, int) else 1
        finally:
            os.chdir(old)
        if code != command.exit_code:
            raise DocsExampleError(f"`{command.text}` exited {code}, the docs say {command.exit_code}:\n"
                                   f"{out.getvalue()[-2000:]}{err.getvalue()[-2000:]}")
        return out.getvalue() + err.getvalue()
    if kind == "script":
        return _subprocess(command, [sys.executable, str(ROOT / args[0]), *args[1:]], cwd, expect=command.exit_code)
    raise DocsExampleError(f"`{command.text}`: only symctl commands and Python scripts run for real")


def _subprocess(command: Command, argv: list[str], cwd: Path, expect: int) -> str:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
               MPLBACKEND="Agg")
    proc = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    if proc.returncode != expect:
        raise DocsExampleError(f"`{command.text}` exited {proc.returncode} (expected {expect}):\n"
                               f"{proc.stdout[-2000:]}{proc.stderr[-3000:]}")
    return proc.stdout + proc.stderr


def _runs_for_real(block: Block, command: Command) -> bool:
    if block.run is None:
        return False
    return any(command.text.startswith(prefix) or shlex.join(command.argv).startswith(prefix) for prefix in block.run)


# ----------------------------------------------------------------------------------------------
# execution of a page


@dataclasses.dataclass
class PageRun:
    """What running a page's blocks did."""

    executed: list[Block] = dataclasses.field(default_factory=list)
    skipped: list[Block] = dataclasses.field(default_factory=list)
    data: list[Block] = dataclasses.field(default_factory=list)
    commands_run: list[str] = dataclasses.field(default_factory=list)
    commands_checked: list[str] = dataclasses.field(default_factory=list)


def run_page(path: Path, cwd: Path, replacements: bool = True) -> PageRun:
    """Run every block of ``path`` in order in ``cwd`` (one namespace for the page's Python).

    ``replacements=False`` runs the blocks as the page shows them (full sizes).
    """
    import matplotlib

    matplotlib.use("Agg")
    result, namespace = PageRun(), {"__name__": "__docs_example__"}
    for block in parse_blocks(path):
        if not replacements:
            block.replace = []
        if not block.language:
            raise DocsExampleError(f"{block.where}: a fence without a language (python, bash, c, text, toml, ...)")
        if block.skip is not None:
            result.skipped.append(block)
            continue
        if block.language in DATA_LANGUAGES:
            result.data.append(block)
            continue
        if block.language not in RUN_LANGUAGES:
            raise DocsExampleError(f"{block.where}: language {block.language!r} is neither run "
                                   f"({', '.join(sorted(RUN_LANGUAGES))}) nor data; mark it skip with a reason")
        {"python": _run_python, "bash": _run_bash, "c": _run_c}[block.language](block, cwd, namespace, result)
        result.executed.append(block)
    return result


def _run_python(block: Block, cwd: Path, namespace: dict, result: PageRun) -> None:
    out = io.StringIO()
    old = Path.cwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out):
            if block.setup:
                exec(compile(block.setup, f"{block.where} (setup)", "exec"), namespace)  # noqa: S102 - our own docs
            exec(compile(block.source, block.where, "exec"), namespace)  # noqa: S102 - our own docs
            for check in block.checks:
                if not eval(compile(check, f"{block.where} (check)", "eval"), namespace):  # noqa: S307 - our own docs
                    raise DocsExampleError(f"{block.where}: check failed: {check}")
    except DocsExampleError:
        raise
    except Exception as exc:  # the block's own failure, with where it is
        raise DocsExampleError(f"{block.where}: {type(exc).__name__}: {exc}\n--- output ---\n{out.getvalue()[-2000:]}") from exc
    finally:
        os.chdir(old)
    _check_output(block, out.getvalue())


def _run_bash(block: Block, cwd: Path, namespace: dict, result: PageRun) -> None:
    output = ""
    for command in parse_commands(block):
        if _runs_for_real(block, command):
            output += run_command(command, cwd)
            result.commands_run.append(command.text)
        else:
            check_command(command, cwd)
            result.commands_checked.append(command.text)
    if block.run is not None:
        missing = [p for p in block.run if p and not any(c.startswith(p) for c in result.commands_run)]
        if missing:
            raise DocsExampleError(f"{block.where}: run: no command starts with {missing}")
    _check_output(block, output)


def _run_c(block: Block, cwd: Path, namespace: dict, result: PageRun) -> None:
    if block.compile is None:
        raise DocsExampleError(f"{block.where}: a C block needs 'compile: CMD' or 'skip: reason'")
    src, exe = cwd / f"block_{block.line}.c", cwd / f"block_{block.line}"
    src.write_text(block.source, encoding="utf-8")
    argv = shlex.split(block.compile.format(src=src, exe=exe))
    proc = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=600)
    if proc.returncode:
        raise DocsExampleError(f"{block.where}: `{block.compile}` failed:\n{proc.stderr[-3000:]}")
    run = subprocess.run([str(exe)], cwd=cwd, capture_output=True, text=True, timeout=60)
    if run.returncode:
        raise DocsExampleError(f"{block.where}: the program exited {run.returncode}:\n{run.stdout}{run.stderr}")
    _check_output(block, run.stdout)


def _check_output(block: Block, output: str) -> None:
    for expected in block.output:
        if expected not in output:
            raise DocsExampleError(f"{block.where}: output does not contain {expected!r}:\n{output[-2000:]}")


def main(argv: list[str] | None = None) -> int:
    import argparse
    import tempfile

    parser = argparse.ArgumentParser(description="run the code blocks of documentation pages")
    parser.add_argument("pages", nargs="+", type=Path)
    parser.add_argument("--figures", type=Path, help="run without substitutions and copy the PNG files written here")
    args = parser.parse_args(argv)
    for page in args.pages:
        with tempfile.TemporaryDirectory() as tmp:
            run = run_page(page.resolve(), Path(tmp), replacements=args.figures is None)
            print(f"{page}: {len(run.executed)} blocks run, {len(run.skipped)} skipped, "
                  f"{len(run.commands_run)} commands run, {len(run.commands_checked)} parsed")
            if args.figures:
                args.figures.mkdir(parents=True, exist_ok=True)
                for png in sorted(Path(tmp).glob("*.png")):
                    (args.figures / png.name).write_bytes(png.read_bytes())
                    print(f"  {args.figures / png.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
