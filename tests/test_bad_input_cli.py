"""Command line: one-line errors with exit code 2, --version, help with defaults, quiet pipes (issue 9)."""

import argparse
import subprocess
import sys

import pytest

import symctl
from symctl.cli.main import build_parser, main


@pytest.mark.parametrize("argv, field", [
    (["verify", "--samples", "0"], "--samples"),
    (["verify", "--samples", "-3"], "--samples"),
    (["report", "--samples", "x"], "--samples"),
    (["check", "--w0", "nan", "--Ts", "0.01"], "--w0"),
    (["check", "pid", "planar2dof", "--kp", "nan", "--ki", "0", "--kd", "0", "--Ts", "0.01"], "--kp"),
    (["check", "--Ts", "0"], "--Ts"),
    (["check", "--N2", "2", "--Nu", "5"], "N_u"),
    (["check", "--b", "1", "2"], "--b0"),
    (["check", "--b0", "1"], "--b"),
    (["check", "--w0", "30", "--eso-order", "25"], "order"),
    (["check", "--N2", "5", "--lambda", "inf"], "--lambda"),
    (["check", "--N2", "5", "--Ns", "-1"], "--Ns"),
    (["model", "planar2dof", "--payload", "-1"], "--payload"),
    (["model", "planar2dof", "--q", "1"], "--q"),
    (["model", "planar2dof", "--inertia-check", "strict"], "--inertia-check"),
    (["model", "no_such_robot"], "no_such_robot"),
])
def test_bad_arguments_are_one_line_errors_with_exit_code_2(capsys, argv, field):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert field in err[-1]
    assert not ("Traceback" in "\n".join(err))


def test_export_onto_an_existing_file(tmp_path, capsys):
    f = tmp_path / "taken"
    f.write_text("x")
    assert main(["export", "planar2dof", "--out", str(f), "--no-compile"]) == 2
    assert "--out" in capsys.readouterr().err and f.read_text() == "x"


def test_export_to_an_impossible_path(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert main(["export", "planar2dof", "--out", str(tmp_path / "file" / "sub"), "--no-compile"]) == 2
    assert "--out" in capsys.readouterr().err


def test_export_of_a_bad_robot_creates_nothing(tmp_path, capsys):
    out = tmp_path / "new" / "dir"
    assert main(["export", "no_such_robot", "--out", str(out), "--no-compile"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert sorted(tmp_path.iterdir()) == []


def test_a_failed_compilation_leaves_the_output_directory_absent(tmp_path, monkeypatch):
    from symctl.codegen import export as export_module
    from symctl.errors import CodegenError

    def fail(*a, **k):
        raise CodegenError("compilation failed (simulated)")

    monkeypatch.setattr(export_module, "compile_c", fail)
    out = tmp_path / "lib"
    with pytest.raises(CodegenError):
        export_module.export_robot(symctl.load_robot("planar2dof"), out)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_failed_export_into_an_existing_directory_keeps_its_files(tmp_path, monkeypatch):
    from symctl.codegen import export as export_module
    from symctl.errors import CodegenError

    def fail(*a, **k):
        raise CodegenError("compilation failed (simulated)")

    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "notes.txt").write_text("mine")
    monkeypatch.setattr(export_module, "compile_c", fail)
    with pytest.raises(CodegenError):
        export_module.export_robot(symctl.load_robot("planar2dof"), tmp_path / "lib")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lib"]
    assert sorted(p.name for p in (tmp_path / "lib").iterdir()) == ["notes.txt"]


def test_an_export_into_an_existing_directory_adds_its_files(tmp_path):
    from symctl.codegen import export_robot

    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "notes.txt").write_text("mine")
    export_robot(symctl.load_robot("planar2dof"), tmp_path / "lib", compile=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lib"]
    assert sorted(p.name for p in (tmp_path / "lib").iterdir()) == ["manifest.json", "notes.txt", "planar2dof_dynamics.c", "planar2dof_dynamics.h"]


def test_an_exported_directory_has_the_umask_s_mode(tmp_path):
    import os

    from symctl.codegen import export_robot

    umask = os.umask(0o022)
    try:
        export_robot(symctl.load_robot("planar2dof"), tmp_path / "lib", compile=False)
    finally:
        os.umask(umask)
    assert oct((tmp_path / "lib").stat().st_mode & 0o777) == oct(0o755)


def test_eso_check_of_the_largest_order_gives_the_binomial_verdict_and_one_more_is_refused(capsys):
    """The largest admitted order is checked (bandwidth gains: every pole at -w0, Hurwitz); one
    more is a named CLI error, not a symbolic computation that never ends (no timing here: the
    bound itself is the mechanism)."""
    from symctl.stability.checks import MAX_ESO_ORDER, check_eso

    rep = check_eso(MAX_ESO_ORDER, w0=30.0, Ts=0.01)
    code = main(["check", "--eso-order", str(MAX_ESO_ORDER + 1), "--w0", "30"])
    err = capsys.readouterr().err
    assert rep.hurwitz == True
    assert code == 2
    assert f"order: got {MAX_ESO_ORDER + 1}" in err
    assert f"[2, {MAX_ESO_ORDER}]" in err


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"symctl {symctl.__version__}"


def _parsers(p, path=("symctl",)):
    yield path, p
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sp in a.choices.items():
                yield from _parsers(sp, path + (name,))


def _options():
    for path, p in _parsers(build_parser()):
        for a in p._actions:
            if a.option_strings and a.dest not in ("help", "version"):
                yield " ".join(path), a, p


@pytest.mark.parametrize("where, action, parser", list(_options()), ids=lambda x: getattr(x, "dest", str(x)))
def test_every_option_has_help_and_shows_its_default(where, action, parser):
    text = parser.format_help()
    has_default = action.default not in (None, False) and action.default is not argparse.SUPPRESS
    shown = not has_default or "default" in (parser.formatter_class(where)._get_help_string(action) or "")
    assert bool(action.help)
    assert shown == True
    assert action.option_strings[0] in text


def test_a_closed_pipe_exits_quietly():
    p = subprocess.Popen([sys.executable, "-m", "symctl.cli.main", "model", "puma560", "--json"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()  # the reader leaves at once, as `| head -0` would
    err = p.stderr.read().decode()
    p.wait(timeout=120)
    assert "Traceback" not in err and "BrokenPipe" not in err


def test_subpackages_are_reachable_after_a_bare_import():
    code = ("import symctl; r = symctl.optim.minimize(lambda X: (X ** 2).sum(1), [-1, -1], [1, 1]); "
            "print(r.success, symctl.sim.simulate.__name__, symctl.stability.check_eso.__name__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.split() == ["True", "simulate", "check_eso"]


def test_unknown_attribute_lists_the_subpackages():
    with pytest.raises(AttributeError, match="sub-packages"):
        symctl.no_such_thing  # noqa: B018


_TRIANGLE = ('<?xml version="1.0"?><robot name="b"><link name="a"/><link name="c"><inertial><mass value="1"/>'
             '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="5"/></inertial></link><joint name="j" '
             'type="revolute"><parent link="a"/><child link="c"/><axis xyz="0 0 1"/>'
             '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')


def test_a_warning_of_the_cli_is_one_line_without_python_s_location(tmp_path, capsys):
    p = tmp_path / "b.urdf"
    p.write_text(_TRIANGLE)
    assert main(["model", str(p)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0].startswith("warning: link 'c': principal moments")
    assert not ("Warning:" in err[0])
    assert not (".py:" in err[0])


def test_the_cli_restores_python_s_warning_display():
    import warnings

    before = warnings.showwarning
    main(["model", "planar2dof"])
    assert warnings.showwarning is before


def test_a_foreign_warning_keeps_its_category_on_its_one_line(capsys):
    import io

    from symctl.errors import show_warning_line

    buf = io.StringIO()
    show_warning_line("overflow\n  in exp", RuntimeWarning, "x.py", 3, file=buf)
    assert buf.getvalue() == "warning: overflow in exp (RuntimeWarning)\n"


@pytest.mark.parametrize("argv, usage", [(["bench", "sim", "--bogus"], "usage: symctl bench sim"),
                                         (["study", "run", "x.toml", "--out", "o", "--nope"], "usage: symctl study run"),
                                         (["model", "planar2dof", "--nope"], "usage: symctl model"),
                                         (["check", "--nope"], "usage: symctl check")])
def test_an_unknown_option_of_a_sub_command_shows_that_sub_command_s_usage(capsys, argv, usage):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert err.startswith(usage)
    assert "unrecognized arguments: --" in err.splitlines()[-1]
