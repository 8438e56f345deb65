"""Command line and generated C code."""

import json
import shutil

import numpy as np
import pytest
from helpers import robot

from symctl.cli.main import main
from symctl.codegen import export_robot, load_compiled


def test_model_json_reports_total_mass_and_matrices(capsys):
    assert main(["model", "planar2dof", "--json", "--q", "0.1", "0.2"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["nq"] == 2
    assert len(s["M"]) == 2
    assert round(s["total_mass"], 7) == round(0.3929243 + 0.0944039 + 0.2, 7)


def test_compare_json_rows_have_the_documented_fields(capsys):
    assert main(["compare", "planar2dof", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [set(r) for r in rows] == [{"term", "max_abs_error", "max_rel_error", "agrees"}] * 9


def test_compare_strict_fails_on_disagreement():
    assert main(["compare", "planar2dof", "--strict"]) == 1


def test_cli_error_exit_code(capsys):
    assert main(["model", "/no/such/file.urdf"]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_model_wrong_q_length(capsys):
    assert main(["model", "puma560", "--q", "0", "0"]) == 2


def test_verify_passes_for_a_shipped_robot(capsys):
    assert main(["verify", "mico4dof", "--samples", "5"]) == 0


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
def test_exported_c_library_equals_symbolic_functions(tmp_path):
    """Every exported function, every output, at a random state (the 2-DoF arm: gcc's time grows
    with the graphs, and equality does not depend on the robot)."""
    from symctl.codegen.export import EXPORTED

    r = robot("planar2dof")
    export_robot(r, tmp_path, flags=("-O1",))  # (equality, not speed: -O3 costs gcc twice the time)
    fs = load_compiled(tmp_path)
    rng = np.random.default_rng(3)
    x = {"q": rng.normal(size=r.nq), "dq": rng.normal(size=r.nq), "ddq": rng.normal(size=r.nq),
         "tau": rng.normal(size=r.nq)}
    worst = 0.0
    for name in EXPORTED:
        f = getattr(r, name)
        args = [x[k] for k in f.name_in()]
        ours, theirs = f(*args), fs[name](*args)
        ours, theirs = (o if isinstance(o, tuple) else (o,) for o in (ours, theirs))
        worst = max([worst] + [float(np.max(np.abs(np.array(a) - np.array(b)))) for a, b in zip(ours, theirs)])
    assert sorted(fs) == sorted(EXPORTED)
    assert worst < 1e-12


def test_bench_smoke(capsys):
    assert main(["bench", "dynamics", "--robots", "planar2dof", "--states", "20", "--repeats", "1"]) == 0
    assert "mass_matrix" in capsys.readouterr().out


@pytest.mark.parametrize("fn", ["mass_matrix", "jacobian", "fk", "coriolis"])
def test_outputs_are_dense_for_a_fixed_c_layout(fn):
    # scara3dof has structurally zero couplings (prismatic z vs the planar joints)
    f = getattr(robot("scara3dof"), fn)
    assert f.sparsity_out(0).is_dense()
