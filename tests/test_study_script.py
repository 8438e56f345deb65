"""symctl.study.script: the study scripts' shared command line (options, their checks, the entry
point that turns a symctl error into one line and exit status 2), and every script using it."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import pytest

from symctl.errors import InputError, SchedulerError
from symctl.study import script

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "studies"
#: every study script that runs jobs, with the arguments of its smallest preset
SCRIPTS = {"planar_pid_ctc.py": ["--quick"], "puma_fctc.py": ["--quick"], "chapter2_nnmpc.py": ["--preset", "smoke"],
           "mico_adrc_pp.py": ["--preset", "smoke"], "scara_nnmpc.py": ["--preset", "smoke"],
           "solver_budget.py": ["--preset", "smoke"], "mico_networks.py": ["--preset", "smoke"]}


@pytest.mark.parametrize("text, value", [("1", 1), ("7", 7)])
def test_positive_int_accepts_counts(text, value):
    assert script.positive_int(text) == value


@pytest.mark.parametrize("text, message", [("0", "got 0, expected an integer >= 1"),
                                           ("-2", "got -2, expected an integer >= 1"),
                                           ("x", "got 'x', expected an integer >= 1"),
                                           ("1.5", "got '1.5', expected an integer >= 1")])
def test_positive_int_refuses_non_counts(text, message):
    with pytest.raises(argparse.ArgumentTypeError) as info:
        script.positive_int(text)
    assert str(info.value) == message


def test_non_negative_int_accepts_zero_and_refuses_negative():
    assert script.non_negative_int("0") == 0
    with pytest.raises(argparse.ArgumentTypeError, match="^got -1, expected an integer >= 0$"):
        script.non_negative_int("-1")


def test_study_parser_has_the_shared_options():
    args = script.study_parser("Doc line.\nmore", "results/x", presets=["smoke", "quick"]).parse_args([])
    assert args.out == "results/x"
    assert args.preset == "quick"
    assert args.workers == 2
    assert args.recompute == False
    assert args.no_figures == False
    assert args.scheduler == "none"


def test_study_parser_describes_its_options():
    import re

    text = " ".join(script.study_parser("The first line.\nmore", "results/x", presets=["a"]).format_help().split())
    wanted = ("The first line.", "results directory (default results/x)",
              "worker processes (0: every job in this process, in order)", "ignore results.jsonl of earlier runs",
              "write the tables, records and report only, no PNG figures (headless runs, repeats)", "{a}")
    # each text as a whole word sequence (not decorated), and only the docstring's first line
    assert [w for w in wanted if not re.search(rf"(?<![\w]){re.escape(w)}(?![\w])", text)] == []
    assert "more" not in text


def test_study_parser_refuses_an_unknown_preset(capsys):
    with pytest.raises(SystemExit):
        script.study_parser("Doc.", "o", presets=["smoke", "quick"]).parse_args(["--preset", "full"])
    assert "invalid choice: 'full'" in capsys.readouterr().err


def test_study_parser_without_cluster_has_no_scheduler():
    args = script.study_parser("Doc.", "o", cluster=False, workers=False).parse_args([])
    assert not hasattr(args, "scheduler") and not hasattr(args, "workers")


def test_study_parser_refuses_negative_workers(capsys):
    with pytest.raises(SystemExit) as info:
        script.study_parser("Doc.", "o").parse_args(["--workers", "-1"])
    assert info.value.code == 2
    assert "--workers" in capsys.readouterr().err


def test_check_out_dir_accepts_a_new_directory(tmp_path):
    assert script.check_out_dir(tmp_path / "a" / "b") == tmp_path / "a" / "b"


def test_check_out_dir_refuses_an_existing_file(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError) as info:
        script.check_out_dir(f)
    assert info.value.field == "--out"
    assert info.value.value == str(f)
    assert info.value.expected == "a directory (this path is an existing file)"


def test_check_out_dir_refuses_a_results_file_that_is_a_directory(tmp_path):
    (tmp_path / "results.jsonl").mkdir()
    with pytest.raises(InputError) as info:
        script.check_out_dir(tmp_path)
    assert info.value.field == "--out"
    assert info.value.value == str(tmp_path)
    assert info.value.expected == "a directory whose results.jsonl is a regular file"


def test_check_out_dir_asks_for_write_and_search_access_on_the_nearest_existing_parent(tmp_path, monkeypatch):
    asked = []
    monkeypatch.setattr(script.os, "access", lambda p, mode: asked.append((Path(p), mode)) or False)
    with pytest.raises(InputError) as info:
        script.check_out_dir(tmp_path / "new" / "out")
    assert info.value.field == "--out"
    assert info.value.value == str(tmp_path / "new" / "out")
    assert asked == [(tmp_path, os.W_OK | os.X_OK)]
    assert info.value.expected == f"a directory this user can write ({tmp_path} is not writable)"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes any directory")
def test_check_out_dir_refuses_an_unwritable_directory(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        with pytest.raises(InputError) as info:
            script.check_out_dir(d / "out")
    finally:
        d.chmod(0o700)
    assert info.value.field == "--out"


def test_run_study_script_turns_a_symctl_error_into_exit_2(capsys):
    def main(argv):
        raise SchedulerError("--scheduler", "x", "an address")

    with pytest.raises(SystemExit) as info:
        script.run_study_script(main, [])
    err = capsys.readouterr().err
    assert info.value.code == 2
    assert err == "study: error: --scheduler: got 'x', expected an address\n"


def test_run_study_script_lets_a_bug_keep_its_traceback():
    def main(argv):
        raise ZeroDivisionError("bug")

    with pytest.raises(ZeroDivisionError):
        script.run_study_script(main, [])


def test_run_study_script_returns_0_after_main_and_passes_its_argv():
    got = []
    assert script.run_study_script(got.append, ["--x"]) == 0
    assert got == [["--x"]]


def test_run_study_script_names_the_script_it_runs_as(capsys, monkeypatch):
    def main():
        raise InputError("--runs", 0, "at least one")

    monkeypatch.setattr(sys, "argv", ["/somewhere/my_study.py"])
    with pytest.raises(SystemExit):
        script.run_study_script(main)
    assert capsys.readouterr().err == "my_study.py: error: --runs: got 0, expected at least one\n"


def _run(name, *argv, cwd):
    return subprocess.run([sys.executable, str(STUDIES / name), *argv], capture_output=True, text=True, cwd=cwd,
                          timeout=120, env={**os.environ, "MPLBACKEND": "Agg"})


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_every_script_refuses_an_out_that_is_a_file_before_any_work(tmp_path, name):
    out = tmp_path / "taken"
    out.write_text("x")
    r = _run(name, *SCRIPTS[name], "--out", str(out), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert r.stderr.splitlines()[-1].startswith(f"{name}: error: --out: got"), r.stderr
    assert sorted(os.listdir(tmp_path)) == ["taken"], r.stderr


@pytest.mark.parametrize("name", sorted(n for n in SCRIPTS if n != "solver_budget.py"))
def test_every_script_refuses_a_bad_count_before_any_work(tmp_path, name):
    r = _run(name, *SCRIPTS[name], "--out", str(tmp_path / "o"), "--workers", "-1", cwd=tmp_path) \
        if name != "planar_pid_ctc.py" else _run(name, "--runs", "0", "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert not ("Traceback" in r.stderr), r.stderr
    assert not (tmp_path / "o").exists(), r.stderr


@pytest.mark.parametrize("name", ["chapter2_nnmpc.py", "mico_adrc_pp.py", "scara_nnmpc.py", "puma_fctc.py"])
def test_an_unreachable_scheduler_is_one_line_and_exit_2(tmp_path, name):
    pytest.importorskip("distributed")
    r = _run(name, *SCRIPTS[name], "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9",
             "--scheduler-timeout", "1", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1, r.stderr
    assert "error: --scheduler: got 'tcp://127.0.0.1:9'" in r.stderr, r.stderr
    assert not (tmp_path / "o").exists(), r.stderr


def _functions():
    import ast

    for path in sorted(STUDIES.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield f"{path.name}:{node.name}", node.end_lineno - node.lineno + 1


def test_no_function_in_studies_is_longer_than_60_lines():
    assert [(name, n) for name, n in _functions() if n > 60] == []


def test_no_study_edits_sys_path():
    assert [p.name for p in sorted(STUDIES.glob("*.py")) if "sys.path" in p.read_text()] == []


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_every_job_script_builds_its_parser_from_the_shared_one(name):
    text = (STUDIES / name).read_text()
    assert "study_parser(" in text
    assert not ("ArgumentParser(" in text)
    assert ("run_script_as_module" in text
            or "run_study_script" in text)


# -- every option of every script, given an invalid value ---------------------------------------

#: base arguments of each script (its smallest preset); the spec writers and the checker have no --out
BASE = {**SCRIPTS, "mico_spec.py": [], "scara_spec.py": [], "thesis_consistency.py": []}


class _Captured(Exception):
    pass


def _module(name, monkeypatch):
    import importlib

    monkeypatch.syspath_prepend(str(STUDIES))
    return importlib.import_module(name[:-3])


def _parser(module):
    """The script's own parser, caught as its main() is about to parse."""
    import argparse

    found = {}

    def capture(self, args=None, namespace=None):
        found["parser"] = self
        raise _Captured

    original = argparse.ArgumentParser.parse_args
    argparse.ArgumentParser.parse_args = capture
    try:
        with pytest.raises(_Captured):
            module.main([])
    finally:
        argparse.ArgumentParser.parse_args = original
    return found["parser"]


def _invalid(action, tmp_path):
    """Arguments giving ``action`` a value it must refuse (a new option without a rule fails here)."""
    from symctl.study.argtypes import non_negative_int, positive_float, positive_int

    opt = max(action.option_strings, key=len)
    n = action.nargs if isinstance(action.nargs, int) else 1
    if action.nargs == 0:
        return [f"{opt}=yes"]
    special = {"--out": lambda: [opt, str(_existing_file(tmp_path))],
               "--scheduler": lambda: [opt, "tcp://127.0.0.1:9", "--scheduler-timeout", "1"],
               "--source": lambda: [opt, str(tmp_path / "no_such_results")],
               "--file": lambda: [opt, str(tmp_path / "no_such_tables.toml")]}
    if opt in special:
        return special[opt]()
    if action.choices is not None:
        return [opt] + ["no-such-choice"] * n
    bad = {positive_int: "0", non_negative_int: "-1", positive_float: "nan"}.get(action.type)
    assert bad is not None, f"{opt}: no invalid value known for this option (add one to _invalid)"
    return [opt] + [bad] * n


def _existing_file(tmp_path):
    path = tmp_path / "taken"
    path.write_text("x")
    return path


def _cases():
    return [(name, opt) for name in sorted(BASE) for opt in _OPTIONS[name]]


#: the long options of each script's parser (read once, from the scripts themselves, at collection)
_OPTIONS = {}


def pytest_generate_tests(metafunc):  # noqa: D401  (collection hook: one case per option)
    if "script_option" in metafunc.fixturenames:
        import sys as _sys

        _sys.path.insert(0, str(STUDIES))
        try:
            import importlib

            for name in sorted(BASE):
                parser = _parser(importlib.import_module(name[:-3]))
                _OPTIONS[name] = [max(a.option_strings, key=len) for a in parser._actions
                                  if a.option_strings and a.dest != "help"]
        finally:
            _sys.path.remove(str(STUDIES))
        metafunc.parametrize("script_option", _cases(), ids=[f"{n}:{o}" for n, o in _cases()])


@pytest.mark.study
def test_every_option_of_every_script_refuses_an_invalid_value_by_name(script_option, tmp_path, monkeypatch, capsys):
    pytest.importorskip("distributed")
    name, opt = script_option
    module = _module(name, monkeypatch)
    action = next(a for a in _parser(module)._actions if opt in a.option_strings)
    monkeypatch.chdir(tmp_path)
    argv = list(BASE[name]) + (["--out", str(tmp_path / "o")] if BASE[name] and opt != "--out" else [])
    argv += _invalid(action, tmp_path)
    made = {"taken"} if opt == "--out" else set()
    if name == "solver_budget.py" and opt == "--scheduler":  # --source is checked first: give it a source
        source = tmp_path / "source"
        source.mkdir()
        for f in ("predictor.npz", "problems_table_2_6_aoa_coupled.npz"):
            (source / f).write_bytes(b"")
        argv += ["--source", str(source)]
        made.add("source")
    with pytest.raises(SystemExit) as exc:
        script.run_study_script(module.main, argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    assert opt in err, err
    assert not ("Traceback" in err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(made), err


def test_run_study_script_restores_the_warning_display_after_an_error(capsys):
    import warnings

    from symctl.errors import InputError

    before = warnings.showwarning

    def main():
        raise InputError("--x", 1, "nothing")

    with pytest.raises(SystemExit):
        script.run_study_script(main)
    assert warnings.showwarning is before


def test_run_study_script_prints_a_warning_on_one_line(capsys):
    import warnings

    def main(argv):
        warnings.warn("two\n  lines", UserWarning)

    script.run_study_script(main, [])
    assert capsys.readouterr().err == "warning: two lines\n"


def test_run_script_as_module_puts_the_script_s_directory_first_once_and_runs_its_main(tmp_path, monkeypatch):
    d = tmp_path / "studies_here"
    d.mkdir()
    (d / "symctl_test_study_a.py").write_text("import sys\nRAN = []\ndef main():\n    RAN.append(sys.path[0])\n")
    monkeypatch.setattr(sys, "path", [p for p in sys.path])
    script.run_script_as_module(d / "symctl_test_study_a.py")
    script.run_script_as_module(d / "symctl_test_study_a.py")
    mod = sys.modules.pop("symctl_test_study_a")
    assert mod.RAN == [str(d), str(d)]
    assert sys.path.count(str(d)) == 1
    assert sys.path[0] == str(d)
