"""An NNMPC with AOA / PSO / TLBO exported as C (symctl.control.nnmpc_c) and closed through the
export (CompiledController): run r of the export draws run r's solver stream, so its torques are
the Python controller's over whole runs; the single export's MAE stays within 2 % of the double's."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from helpers import mpc_params, random_predictor, robot

from symctl import errors
from symctl.codegen.controller import export_controller
from symctl.control.compiled import CompiledController
from symctl.mpc.problem import MPCSettings
from symctl.control.nnmpc import NNMPC, overshoot_bounds
from symctl.control.ppf import PPF
from symctl.sim import MeasurementNoise, Scenario, simulate
from symctl.traj import multi_step, sinusoid

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")

METHODS = ("aoa", "pso", "tlbo")


def _reference(n):
    return sinusoid([0.3] * n, 0.3, 0.6, 0.01, phase=np.linspace(0, 1.5, n))


def _nnmpc(n, method, settings=None, seed=4, **kw):
    return NNMPC(random_predictor(1, n, 6), settings or MPCSettings(N2=4, Nu=2, du_max=0.5), solver=method,
                 u_min=-5.0, u_max=5.0, population=8, iterations=6, seed=seed, **kw)


def _loops(r, ctl, ref, tmp_path, precision="double", runs=2, first_run=0, bounds=None):
    out = export_controller(ctl, tmp_path / f"nnmpc_{precision}", precision=precision, name="mpc")
    sc = Scenario(MeasurementNoise(variance=1e-6))
    py = simulate(r, ctl, ref, runs=runs, scenario=sc, seed=3, first_run=first_run)
    c = simulate(r, CompiledController(out, output_bounds=bounds), ref, runs=runs, scenario=sc, seed=3,
                 first_run=first_run)
    return py, c


def _relative(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(a)))


@pytest.mark.parametrize("name, n", [("planar2dof", 2), ("mico4dof", 4)])
@pytest.mark.parametrize("method", METHODS)
def test_the_double_export_reproduces_the_python_torques(name, n, method, tmp_path):
    r = robot(name)
    py, c = _loops(r, _nnmpc(n, method), _reference(n), tmp_path)
    assert _relative(py.u_cmd, c.u_cmd) <= 1e-12


def test_run_r_of_the_export_is_run_r_of_the_study(tmp_path):
    """Runs 5 and 6 (a batch starting at run 5) draw their own streams, not runs 0 and 1's."""
    r = robot("planar2dof")
    ctl = _nnmpc(2, "aoa")
    py, c = _loops(r, ctl, _reference(2), tmp_path, first_run=5)
    first = simulate(r, ctl, _reference(2), runs=2, scenario=Scenario(MeasurementNoise(variance=1e-6)), seed=3)
    assert _relative(py.u_cmd, c.u_cmd) <= 1e-12
    assert np.max(np.abs(first.u_cmd - c.u_cmd)) > 1e-6


CASES = {
    "per-joint": dict(settings=MPCSettings(N2=4, Nu=2, du_max=0.3, decomposition="per-joint")),
    "terminal": dict(settings=MPCSettings(N2=3, Ns=2, nu=3.0)),
    "funnel": dict(settings=MPCSettings(N2=4, prescribed=True), ppf=PPF(eta0=(2.0, 2.0), eta_inf=(0.5, 0.5),
                                                                       gamma=(1.0, 1.0))),
    "N1 > 1": dict(settings=MPCSettings(N1=2, N2=4, Nu=3, R=(1e-3, 4e-4), Q=(1.0, 2.0))),
}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_every_mpc_setting_is_exported(case, method, tmp_path):
    py, c = _loops(robot("planar2dof"), _nnmpc(2, method, **CASES[case]), _reference(2), tmp_path)
    assert _relative(py.u_cmd, c.u_cmd) <= 1e-12


@pytest.mark.parametrize("method", METHODS)
def test_the_soft_output_bounds_are_read_from_the_reference_windows(method, tmp_path):
    ref = multi_step([[0.3, -0.2], [0.1, 0.2]], [0.3, 0.3], 0.01)
    bounds = overshoot_bounds(ref, 1.0, q0=[0.0, 0.0])
    ctl = _nnmpc(2, method, MPCSettings(N2=4, eps=50.0), output_bounds=bounds)
    py, c = _loops(robot("planar2dof"), ctl, ref, tmp_path, bounds=bounds)
    assert _relative(py.u_cmd, c.u_cmd) <= 1e-12


def test_the_manifest_lists_the_reference_windows_and_the_step_errors(tmp_path):
    import json

    ctl = _nnmpc(2, "tlbo", **CASES["funnel"])
    out = export_controller(ctl, tmp_path / "x", name="mpc")
    m = json.loads((out / "manifest.json").read_text())
    assert m["reference"] == ["q_window", "eta_window", "q"]
    assert m["horizon"] == {"Nh": 4, "N2": 4}
    assert sorted(m["step_errors"]) == ["2", "3"]
    assert m["run_streams"] == {"seed": 4, "family": [1]}


def test_a_start_outside_the_funnel_is_refused_by_the_export_as_by_python(tmp_path):
    ppf = PPF(eta0=(0.05, 0.05), eta_inf=(0.01, 0.01), gamma=(1.0, 1.0))
    ctl = _nnmpc(2, "aoa", MPCSettings(N2=4, prescribed=True), ppf=ppf)
    ref = multi_step([[0.3, 0.3]], [0.2], 0.01)
    out = export_controller(ctl, tmp_path / "x", name="mpc")
    with pytest.raises(errors.CodegenError) as err:
        simulate(robot("planar2dof"), CompiledController(out), ref, q0=[0.0, 0.0])
    assert "prescribed funnel" in str(err.value)
    with pytest.raises(errors.InputError):
        simulate(robot("planar2dof"), ctl, ref, q0=[0.0, 0.0])


def _sqp(n, settings=None, **kw):
    """(torques within +-1: the exact optimum of a random-weight predictor drives the light arms
    off at +-5)"""
    return NNMPC(random_predictor(1, n, 6), settings or MPCSettings(N2=4, Nu=2, du_max=0.5), solver="sqp",
                 u_min=-1.0, u_max=1.0, **kw)


@pytest.mark.parametrize("name, n", [("planar2dof", 2), ("mico4dof", 4)])
def test_the_sqp_export_reproduces_the_python_torques(name, n, tmp_path):
    """CasADi's generated sqpmethod + qrqp and GradientSolver's acceptance and fallback around it
    (the fallback runs: some solves end 'Search_Direction_Becomes_Too_Small')."""
    ctl = _sqp(n, log=True)
    py, c = _loops(robot(name), ctl, _reference(n), tmp_path)
    assert _relative(py.u_cmd, c.u_cmd) <= 1e-12
    assert any(st != "ok" for st in np.ravel(ctl.problem_log()["status"]))


@pytest.mark.parametrize("case", ["Nu = 1", "terminal", "funnel"])
def test_every_mpc_setting_of_the_sqp_export(case, tmp_path):
    settings = {"Nu = 1": dict(settings=MPCSettings(N2=4)), "terminal": CASES["terminal"], "funnel": CASES["funnel"]}[case]
    py, c = _loops(robot("planar2dof"), _sqp(2, **settings), _reference(2), tmp_path)
    assert _relative(py.u_cmd, c.u_cmd) <= 1e-12


@pytest.mark.parametrize("kw, field", [(dict(settings=MPCSettings(decomposition="per-joint")),
                                        "controller.settings.decomposition"), ({}, "precision")])
def test_an_sqp_export_it_cannot_write_is_named(kw, field, tmp_path):
    precision = "single" if field == "precision" else "double"
    with pytest.raises(errors.InputError) as err:
        export_controller(_sqp(2, **kw), tmp_path / "x", precision=precision)
    assert err.value.field == field
    assert not (tmp_path / "x").exists()


def test_an_ipopt_nnmpc_is_named_as_not_exported(tmp_path):
    ctl = NNMPC(random_predictor(1, 2, 6), MPCSettings(), solver="ipopt", u_min=-5.0, u_max=5.0)
    with pytest.raises(errors.InputError) as err:
        export_controller(ctl, tmp_path / "x")
    assert err.value.field == "controller.solver"
    assert not (tmp_path / "x").exists()


def test_the_literal_aoa_with_two_density_updates_is_refused(tmp_path):
    ctl = NNMPC(random_predictor(1, 2, 6), MPCSettings(), solver="aoa", u_min=-5.0, u_max=5.0, compiled=False,
                backend="numpy", options={"density_updates": 2})
    with pytest.raises(errors.InputError) as err:
        export_controller(ctl, tmp_path / "x")
    assert err.value.field == "controller.solver.options.density_updates"
    assert not (tmp_path / "x").exists()


def test_bounds_an_export_needs_must_be_given_and_others_refused(tmp_path):
    ref = multi_step([[0.3, -0.2]], [0.3], 0.01)
    bounds = overshoot_bounds(ref, 1.0)
    with_bounds = export_controller(_nnmpc(2, "pso", MPCSettings(eps=10.0), output_bounds=bounds), tmp_path / "a")
    without = export_controller(_nnmpc(2, "pso"), tmp_path / "b")
    with pytest.raises(errors.InputError) as missing:
        CompiledController(with_bounds)
    with pytest.raises(errors.InputError) as extra:
        CompiledController(without, output_bounds=bounds)
    assert missing.value.field == "output_bounds"
    assert extra.value.field == "output_bounds"


@pytest.mark.xdist_group("torch")
@pytest.mark.parametrize("method", METHODS)
def test_the_single_export_of_a_trained_nnmpc_keeps_the_mae_within_2_percent(method, trained_planar, tmp_path):
    r = robot("planar2dof")
    lim = r.effort_limits
    ctl = NNMPC(trained_planar, MPCSettings(), solver=method, u_min=-lim, u_max=lim, population=8, iterations=10, seed=0)
    ref = multi_step([[0.5, -0.5], [1.0, 0.5]], [1.0, 1.0], 0.01)
    _, double = _loops(r, ctl, ref, tmp_path, runs=3)
    _, single = _loops(r, ctl, ref, tmp_path, precision="single", runs=3)
    mae = [float(np.mean(np.abs(res.q - ref.q[None]))) for res in (double, single)]
    assert abs(mae[1] - mae[0]) <= 0.02 * mae[0]


@pytest.fixture(scope="module")
def trained_planar():
    from symctl.nn import generate_dataset, train_predictor

    data = generate_dataset(robot("planar2dof"), 0.01, 8.0, 5, seed=0, q_low=[-0.8, -1.2], q_high=[1.6, 1.6])
    return train_predictor(data, hidden=10, method="lm", epochs=15, patience=5, seed=0).predictor


def _spec():
    from pathlib import Path

    return str(Path(__file__).resolve().parents[1] / "studies" / "specs" / "chapter2_nnmpc.toml")


def _saved_results(tmp_path, predictor):
    """A results directory whose predictor.npz is recorded under the spec's predictor key."""
    from symctl.nn import NARXPredictor
    from symctl.study import Study
    from symctl.study.artifacts import cached_artifact
    from symctl.study.build import load, predictor_key

    study = Study.from_toml(_spec())
    out = tmp_path / "results"
    out.mkdir()
    cached_artifact(out / "predictor.npz", predictor_key(study, load(study.robot)), lambda: predictor,
                    NARXPredictor.load, NARXPredictor.save, log=lambda _: None)
    return study, out


@pytest.mark.parametrize("name", ["nnmpc-aoa", "nnmpc-tlbo-eps"])
def test_the_cli_exports_a_spec_nnmpc_with_its_saved_predictor(name, tmp_path, capsys):
    from symctl.cli.main import main
    from symctl.study.build import load, reference
    from symctl.study.build_control import controller

    study, results = _saved_results(tmp_path, random_predictor(2, 2, 6))
    code = main(["export", "controller", _spec(), "--controller", name, "--results", str(results),
                 "--out", str(tmp_path / "e")])
    r = load(study.robot)
    ref, q0 = reference(study.references["multi-step"], r, study.Ts, "multi-step")
    ctl = controller(study, name, r, random_predictor(2, 2, 6), ref=ref, q0=q0)
    py = simulate(r, ctl, ref, q0=q0, runs=2)
    c = simulate(r, CompiledController(tmp_path / "e", output_bounds=ctl.output_bounds if np.any(ctl.problem.eps) else None),
                 ref, q0=q0, runs=2)
    assert code == 0
    assert "wrote" in capsys.readouterr().out
    assert _relative(py.u_cmd, c.u_cmd) <= 1e-12


@pytest.mark.parametrize("argv, field", [([], "--results"), (["--results", "nosuch"], "--results"),
                                         (["--controller", "nnmpc-ipopt"], "controllers.nnmpc-ipopt.solver")])
def test_the_cli_names_what_an_nnmpc_export_is_missing(argv, field, tmp_path, capsys):
    from symctl.cli.main import main

    _, results = _saved_results(tmp_path, random_predictor(2, 2, 6))
    argv = [a if a != "nosuch" else str(tmp_path / "nosuch") for a in argv]
    if field.startswith("controllers"):
        argv = [*argv, "--results", str(results)]
    else:
        argv = ["--controller", "nnmpc-aoa", *argv]
    code = main(["export", "controller", _spec(), *argv, "--out", str(tmp_path / "e")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith(f"symctl: error: {field}: got")
    assert not (tmp_path / "e").exists()


def test_a_predictor_trained_for_another_spec_is_refused(tmp_path, capsys):
    from symctl.cli.main import main

    results = tmp_path / "results"
    results.mkdir()
    random_predictor(2, 2, 6).save(results / "predictor.npz")  # (no record of its configuration)
    code = main(["export", "controller", _spec(), "--controller", "nnmpc-aoa", "--results", str(results),
                 "--out", str(tmp_path / "e")])
    assert code == 2
    assert capsys.readouterr().err.startswith("symctl: error: --results: got")


def test_the_dsp_estimate_is_the_cycle_model_applied_to_the_counts():
    from symctl.bench.controller import dsp_estimate

    est = dsp_estimate({"add": 100.0, "mul": 50.0, "fma": 25.0}, evaluations=88, method="aoa", population=8)
    row = est["budgets"]["2-DoF arm, Ts = 10 ms"]
    assert est["cycles_per_step"] == 200.0  # 100 + 50 + 2 x 25
    assert row["margin"] == pytest.approx(0.010 / (200.0 / 150e6))
    assert row["max_evaluations"] == int(0.010 * 150e6 // (200.0 / 88))
    assert 8 * (row["max_iterations"] + 1) <= row["max_evaluations"] < 8 * (row["max_iterations"] + 2)


def test_the_bench_of_an_nnmpc_reports_its_roofline_and_dsp_estimate(capsys):
    from symctl.bench.controller import run_controller_bench

    ctl = _nnmpc(2, "pso")
    res = run_controller_bench(ctl, "nnmpc-pso", steps=200, as_json=True)
    assert res["roofline"]["evaluations"] == 8 * (6 + 1)
    assert res["roofline"]["median_over_roofline"] > 0
    assert res["dsp"]["budgets"]["SCARA, Ts = 20 ms"]["population"] == 8


def test_the_bench_of_an_sqp_nnmpc_reports_no_candidate_roofline():
    from symctl.bench.controller import run_controller_bench

    res = run_controller_bench(_sqp(2), "nnmpc-sqp", steps=50, as_json=True)
    assert "roofline" not in res
    assert res["dsp"]["cycles_per_step"] > 0


def _exported_costs(out, D, P, tmp_path):
    """The export's own population cost (its static nn_costs), called through a probe compiled
    with the export's source."""
    import ctypes

    from symctl.codegen.export import c_compiler

    probe = tmp_path / "probe.c"
    probe.write_text(f'#include "{out / "mpc.c"}"\nvoid probe(const double* p, const double* X, double* J) '
                     f"{{ nn_costs(p, X, J, -1, {D}); }}\n")
    subprocess.run([c_compiler("test"), "-O2", "-ffp-contract=off", "-std=c99", "-shared", "-fPIC", f"-I{out}", str(probe), "-o",
                    str(tmp_path / "probe.so"), "-lm"], check=True)
    lib = ctypes.CDLL(str(tmp_path / "probe.so"))
    lib.probe.argtypes = [ctypes.c_void_p] * 3

    def costs(p, X):
        p, X = np.ascontiguousarray(p, float), np.ascontiguousarray(X, float)
        J = np.empty(P)
        lib.probe(p.ctypes.data, X.ctypes.data, J.ctypes.data)
        return J
    return costs


HARNESS_CASES = {**CASES, "soft bounds, |du| limits": dict(settings=MPCSettings(N2=4, Nu=2, eps=0.3, du_max=0.3,
                                                                               Q=(0.7, 1.3), rho=3e5))}


@pytest.mark.parametrize("case", ["N1 > 1", "terminal", "funnel", "soft bounds, |du| limits"])
def test_the_exported_cost_is_the_kernel_s_bit_for_bit(case, tmp_path):
    """At seeded candidates and problems: the export's constants (weights, scales, settings) are
    the kernel's to the last bit, which a closed loop alone may not show (the metaheuristics'
    decisions are comparisons of costs)."""
    from symctl.mpc.native_cost import NativeCost

    ctl = _nnmpc(2, "pso", **HARNESS_CASES[case])
    prob = ctl.problem
    out = export_controller(ctl, tmp_path / "x", name="mpc")
    costs = _exported_costs(out, prob.D, 8, tmp_path)
    rng = np.random.default_rng(5)
    p = mpc_params(prob, 4, 6, bounds=bool(np.any(prob.eps)))
    X = rng.uniform(-5.0, 5.0, (4, 8, prob.D))
    want = NativeCost(prob)(X, p)
    got = np.array([costs(p[m], X[m]) for m in range(4)])
    assert np.array_equal(got, want)


def test_solver_hyperparameters_are_exported(tmp_path):
    ctl = _nnmpc(2, "aoa", options={"c1": 1.5, "c2": 4.0, "acc_low": 0.2})
    py, c = _loops(robot("planar2dof"), ctl, _reference(2), tmp_path)
    assert _relative(py.u_cmd, c.u_cmd) <= 1e-12


def test_every_symbol_of_an_sqp_export_carries_its_name(tmp_path):
    """CasADi's runtime functions are prefixed with the export's name: two exports link together."""
    out = export_controller(_sqp(2), tmp_path / "x", name="arm_mpc")
    obj = tmp_path / "arm_mpc.o"
    subprocess.run(["cc", "-std=c99", "-c", str(out / "arm_mpc.c"), "-o", str(obj)], check=True)
    nm = subprocess.run(["nm", "-g", "--defined-only", str(obj)], capture_output=True, text=True, check=True).stdout
    names = [line.split()[-1] for line in nm.splitlines() if line.strip()]
    assert names
    assert [n for n in names if not n.startswith("arm_mpc_")] == []


def test_an_sqp_without_a_readable_convergence_test_is_refused(tmp_path, monkeypatch):
    import symctl.codegen.controller as codegen

    real = codegen.casadi_functions_c

    def without_test(functions, prefix):
        text, names = real(functions, prefix)
        return text.replace("pr_inf <", "pr_inf <= "), names

    monkeypatch.setattr(codegen, "casadi_functions_c", without_test)
    with pytest.raises(errors.CodegenError) as err:
        export_controller(_sqp(2), tmp_path / "x")
    assert "convergence test" in str(err.value)
    assert not (tmp_path / "x").exists()


def _manifest_edit(out, **changes):
    import json

    m = json.loads((out / "manifest.json").read_text())
    for key, value in changes.items():
        if value is None:
            m.pop(key, None)
        else:
            m[key] = value
    (out / "manifest.json").write_text(json.dumps(m))


@pytest.mark.parametrize("changes, problem", [
    (dict(reference=["q_window", "velocity_window"]), "unknown reference parts"),
    (dict(horizon=None), "without its horizon"),
    (dict(ppf=None), "without its funnel"),
])
def test_a_manifest_that_does_not_describe_its_reference_is_named(changes, problem, tmp_path):
    out = export_controller(_nnmpc(2, "aoa", **CASES["funnel"]), tmp_path / "x", name="mpc")
    _manifest_edit(out, **changes)
    with pytest.raises(errors.FileFormatError) as err:
        CompiledController(out)
    assert err.value.path == "manifest.json"
    assert problem in err.value.problem


def test_bounds_of_the_wrong_form_are_named_with_what_was_given(tmp_path):
    ref = multi_step([[0.3, -0.2]], [0.3], 0.01)
    lo, hi = overshoot_bounds(ref, 1.0)
    out = export_controller(_nnmpc(2, "pso", MPCSettings(eps=10.0), output_bounds=(lo, hi)), tmp_path / "a")
    with pytest.raises(errors.InputError) as err:
        CompiledController(out, output_bounds=(lo,))
    assert err.value.value == "tuple"
    assert "soft output bounds" in err.value.expected


def test_the_windows_are_the_samples_after_k_held_past_the_end(tmp_path):
    """Read directly: the bounds' window k+1 .. k+N2 (the last sample held) and the funnel at
    t(k .. k+N2) - t(0) of a reference that does not start at t = 0."""
    from symctl.traj.reference import Reference

    K, n = 12, 2
    rng = np.random.default_rng(3)
    lo, hi = rng.normal(size=(K, n)) - 1.0, rng.normal(size=(K, n)) + 1.0
    t = 5.0 + 0.01 * np.arange(K)
    ref = Reference(t, np.zeros((K, n)), np.zeros((K, n)), np.zeros((K, n)))
    ppf = PPF(eta0=(2.0, 3.0), eta_inf=(0.5, 0.4), gamma=(1.0, 2.0))
    soft = export_controller(_nnmpc(2, "aoa", MPCSettings(N2=4, eps=0.5), output_bounds=(lo, hi)), tmp_path / "a")
    funnel = export_controller(_nnmpc(2, "aoa", MPCSettings(N2=4, prescribed=True), ppf=ppf), tmp_path / "b")
    w_soft = CompiledController(soft, output_bounds=(lo, hi))._windows
    w_funnel = CompiledController(funnel)._windows
    k = K - 3
    held = [min(i, K - 1) for i in range(k + 1, k + 5)]
    assert np.array_equal(w_soft.part("y_lo_window", k, ref), lo[held])
    assert np.array_equal(w_soft.part("y_hi_window", k, ref), hi[held])
    times = 0.01 * np.array([min(i, K - 1) for i in range(k, k + 5)])
    assert np.allclose(w_funnel.part("eta_window", k, ref), ppf(times), rtol=1e-12)
