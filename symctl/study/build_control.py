"""The controllers of a study spec, and the tuning of their gains (:func:`controller`, :func:`tune`)."""

from __future__ import annotations

import functools

import numpy as np

from symctl.errors import InputError, ShapeError

from .build import _vec, effort_limits
from .spec_fields import to_dict

__all__ = ["controller", "tune", "gains_of", "tuning_cost", "GAIN_NAMES", "check_controller", "check_study", "law_model"]

#: the gains each tunable kind has, in the order of its constructor
GAIN_NAMES = {"pid": ("kp", "ki", "kd"), "ctc": ("kp", "kv"), "fctc": ("kp", "kv", "ge", "gde", "gu")}
_DEFAULTS = {"ki": 0.0, "kd": 0.0, "ge": 1.0, "gde": 1.0, "gu": 1.0}


def gains_of(spec, name: str, robot, tuned: dict | None = None) -> dict:
    """{gain: (n,) array} of a pid / ctc / fctc controller: its fixed gains or the tuned ones."""
    src = tuned if tuned is not None else to_dict(spec.gains)
    out = {}
    for g in GAIN_NAMES[spec.kind]:
        v = src.get(g, _DEFAULTS.get(g))
        out[g] = _vec(v, robot.nq, f"controllers.{name}.gains.{g}", robot)
    return out


@functools.cache
def _closed_form(spec: str, nq: int, parameters: tuple):
    from symctl.compare.closed_form import closed_form_model

    return closed_form_model(spec, nq, dict(parameters))


def law_model(spec, name: str, study, robot):
    """The model a CTC / FCTC's law uses: the plant's robot, or the spec's ``model`` reading (the
    URDF model with another payload, or a published closed form)."""
    m = spec.model
    if m is None:
        return robot
    if m.closed_form is not None:
        from symctl.errors import CompareSpecError

        try:  # (one model per process and reading: a tuning builds the controller for every population)
            return _closed_form(m.closed_form, robot.nq, tuple(sorted((m.parameters or {}).items())))
        except (InputError, CompareSpecError) as exc:  # (named by the spec's key path, not the library's)
            raise InputError(f"controllers.{name}.model.closed_form", m.closed_form,
                             f"a closed-form model for robot '{robot.name}' ({exc})") from None
    from dataclasses import replace

    from .build import load

    model = load(replace(study.robot, payload=m.payload))
    if model.nq != robot.nq:  # (cannot differ for the same URDF; a guard against a silently different model)
        raise InputError(f"controllers.{name}.model", m.payload, f"a model with the plant's {robot.nq} joints")
    return model


def _make(spec, name, robot, study, g, lim):
    from symctl.control import CTC, PID, FuzzyCTC

    if spec.kind == "pid":  # (law: the spec's PIDLawSpec, what the gains mean; absent: the parallel law)
        law = spec.law
        form = None if law is None else {k: getattr(law, k) for k in ("form", "integrator", "derivative", "filter")}
        return PID(robot.nq, g["kp"], g["ki"], g["kd"], study.Ts, u_limit=lim, form=form)
    model = law_model(spec, name, study, robot)
    if spec.kind == "ctc":
        return CTC(model, g["kp"], g["kv"])
    return FuzzyCTC(model, g["kp"], g["kv"], ge=g["ge"], gde=g["gde"], gu=g["gu"])


def _input_bound(spec, name, robot, lim):
    if spec.u_max is None:
        return lim
    u = _vec(spec.u_max, robot.nq, f"controllers.{name}.u_max", robot)
    return np.minimum(u, lim)


def _nnmpc(spec, name, robot, study, predictor, ref, q0, lim):
    from symctl.control.ppf import PPF
    from symctl.mpc.problem import MPCSettings
    from symctl.control.nnmpc import NNMPC, overshoot_bounds

    lim = _input_bound(spec, name, robot, lim)
    if not np.all(np.isfinite(lim)):
        raise InputError(f"controllers.{name}", "an NNMPC controller",
                         f"finite effort limits for its input bounds (robot '{robot.name}' has {lim.tolist()}): "
                         "give u_max")
    m = spec.mpc
    vec = lambda v: v if isinstance(v, float) else list(v)  # noqa: E731
    s = MPCSettings(N1=m.N1, N2=m.N2, Nu=m.Nu, Q=vec(m.Q), R=vec(m.R), eps=vec(m.eps), Ns=m.Ns, nu=m.nu,
                    decomposition=m.decomposition, prescribed=spec.ppf is not None).validate(robot.nq)
    eps_on = np.any(np.asarray(m.eps, float) > 0)
    bounds = (overshoot_bounds(ref, m.overshoot, q0=ref.q[0] if q0 is None else q0, of=m.overshoot_of or "step")
              if eps_on else None)
    ppf = None
    if spec.ppf is not None:
        p = spec.ppf
        ppf = PPF(*(_vec(getattr(p, k), robot.nq, f"controllers.{name}.ppf.{k}", robot)
                    for k in ("eta0", "eta_inf", "gamma")))
    kw = {}
    if spec.budget is not None:
        kw = {"population": spec.budget.population, "iterations": spec.budget.iterations, "seed": spec.seed}
        if spec.solver == "aoa":
            kw["compiled"] = spec.budget.compiled
            if spec.budget.density_updates is not None:
                kw["options"] = {"density_updates": spec.budget.density_updates}
    return NNMPC(predictor, s, spec.solver, u_min=-lim, u_max=lim, output_bounds=bounds, ppf=ppf, **kw)


def _adrc(spec, name, robot, study, predictor, ref, q0, lim, tuned):
    from symctl.control.adrc import ADRC
    from symctl.observe import LinearESO

    inner = controller(study, spec.inner, robot, predictor, ref, q0, tuned)
    o = spec.observer
    path = f"controllers.{name}.observer"
    if o.b0 == "model":
        M = np.asarray(robot.mass_matrix(ref.q[0] if q0 is None else q0), float)
        b0 = 1.0 / np.diag(M)
    else:
        b0 = _vec(o.b0, robot.nq, f"{path}.b0", robot)
    eso = LinearESO(_vec(o.w0, robot.nq, f"{path}.w0", robot), b0, study.Ts, o.discretization)
    return ADRC(inner, eso, inner_output=o.inner_output, velocity="measured", u_limit=lim)


def controller(study, name: str, robot, predictor=None, ref=None, q0=None, tuned: dict | None = None):
    """The controller ``name`` of ``study`` on ``robot``; ``tuned``: {controller: gains} found by
    :func:`tune` (used in place of the spec's ``tune`` table)."""
    spec = study.controllers[name]
    lim = effort_limits(study.robot, robot)
    if spec.kind in GAIN_NAMES:
        if spec.tune is not None and (tuned is None or name not in tuned):
            raise InputError(f"controllers.{name}.tune", "untuned", "the gains found by its tuning job")
        return _make(spec, name, robot, study, gains_of(spec, name, robot, (tuned or {}).get(name)), lim)
    if spec.kind == "nnmpc":
        return _nnmpc(spec, name, robot, study, predictor, ref, q0, lim)
    return _adrc(spec, name, robot, study, predictor, ref, q0, lim, tuned)


def _decision_layout(spec, name, robot):
    """[(gain, joints or None, low, high)] of the decision vector: a [low, high] pair is one shared
    variable, a list of pairs one variable per joint."""
    t, n = spec.tune, robot.nq
    layout = []
    for g, b in t.bounds.items():
        if g not in GAIN_NAMES[spec.kind]:
            raise InputError(f"controllers.{name}.tune.bounds.{g}", list(b) if isinstance(b, tuple) else b,
                             f"bounds of the gains of a {spec.kind}: {list(GAIN_NAMES[spec.kind])}")
        if isinstance(b[0], tuple):
            if len(b) != n:
                raise ShapeError(f"controllers.{name}.tune.bounds.{g}", f"{len(b)} pairs",
                                 f"one [low, high] or {n} (robot '{robot.name}' has {n} joints)")
            layout += [(g, j, lo, hi) for j, (lo, hi) in enumerate(b)]
        else:
            layout.append((g, None, b[0], b[1]))
    required = {"pid": ("kp",), "ctc": ("kp", "kv"), "fctc": ("kp", "kv")}[spec.kind]
    for g in required:
        if g not in t.bounds:
            raise InputError(f"controllers.{name}.tune.bounds", sorted(t.bounds), f"bounds of {list(required)} at least")
    return layout


def _population_gains(layout, G, n):
    """{gain: (P, n)} from a population G (P, D) of decision vectors."""
    P = G.shape[0]
    out = {}
    for i, (g, j, _, _) in enumerate(layout):
        a = out.setdefault(g, np.full((P, n), np.nan))
        if j is None:
            a[:] = G[:, i:i + 1]
        else:
            a[:, j] = G[:, i]
    return out


def tuning_cost(kind: str):
    """Per-run cost of a tuning simulation: ``rmse`` sqrt(MSE), ``rmse_sum`` sqrt(sum_j MSE_j), MAE or MSE."""
    from symctl.metrics import error_stats

    key = {"rmse": "rmse_overall", "rmse_sum": "rmse_thesis", "mae": "mae", "mse": "mse"}[kind]
    return lambda res: error_stats(res.q_ref[None] - res.q)[key]


def tune(study, name: str, robot) -> dict:
    """Tune controller ``name``'s gains by its ``tune`` table; returns the record
    ``{"gains": {gain: list}, "cost": float, "evaluations": int}``."""
    from .build import reference, scenario
    from .tuning import tune_gains

    spec = study.controllers[name]
    t = spec.tune
    layout = _decision_layout(spec, name, robot)
    ref_name = t.reference or next(iter(study.references))
    ref, q0 = reference(study.references[ref_name], robot, study.Ts, ref_name)
    if t.q0 is not None:
        q0 = _vec(t.q0, robot.nq, f"controllers.{name}.tune.q0", robot)
    lim = effort_limits(study.robot, robot)
    fixed = {g: _DEFAULTS[g] for g in GAIN_NAMES[spec.kind] if g in _DEFAULTS}

    def make(G):
        g = {k: np.broadcast_to(v, (G.shape[0], robot.nq)) for k, v in fixed.items()}
        g.update(_population_gains(layout, G, robot.nq))
        return _make(spec, name, robot, study, g, lim)

    lo, hi = [x[2] for x in layout], [x[3] for x in layout]
    res = tune_gains(robot, ref, make, lo, hi, method=t.optimizer, population=t.population, iterations=t.iterations,
                     seed=t.seed, scenario=scenario(study.scenarios[t.scenario], robot, t.scenario), options=t.options,
                     cost=tuning_cost(t.cost), sim_kwargs={"q0": q0})
    best = _population_gains(layout, res.gains[None], robot.nq)
    gains = {**{k: [float(v)] * robot.nq for k, v in fixed.items()}, **{k: v[0].tolist() for k, v in best.items()}}
    return {"gains": gains, "cost": float(res.cost), "evaluations": int(t.population * (t.iterations + 1)),
            "reference": ref_name, "scenario": t.scenario}


def check_controller(study, name: str, robot) -> None:
    """Every size and value of controller ``name`` that depends on the robot (no predictor needed)."""
    from symctl.mpc.problem import MPCSettings

    spec = study.controllers[name]
    if spec.kind in GAIN_NAMES:
        if spec.tune is not None:
            _decision_layout(spec, name, robot)
        else:
            gains_of(spec, name, robot)
        law_model(spec, name, study, robot)  # (a closed-form model that does not fit is refused before any run)
    elif spec.kind == "nnmpc":
        m = spec.mpc
        vec = lambda v: v if isinstance(v, float) else list(v)  # noqa: E731
        for k in ("Q", "R", "eps"):
            if isinstance(getattr(m, k), tuple):
                _vec(getattr(m, k), robot.nq, f"controllers.{name}.mpc.{k}", robot, scalar_ok=False)
        MPCSettings(N1=m.N1, N2=m.N2, Nu=m.Nu, Q=vec(m.Q), R=vec(m.R), eps=vec(m.eps), Ns=m.Ns, nu=m.nu,
                    decomposition=m.decomposition).validate(robot.nq)
        if spec.ppf is not None:
            for k in ("eta0", "eta_inf", "gamma"):
                _vec(getattr(spec.ppf, k), robot.nq, f"controllers.{name}.ppf.{k}", robot)
        lim = _input_bound(spec, name, robot, effort_limits(study.robot, robot))
        if not np.all(np.isfinite(lim)):
            raise InputError(f"controllers.{name}", "an NNMPC controller",
                             f"finite effort limits for its input bounds (robot '{robot.name}' has {lim.tolist()}): "
                             "give u_max")
    else:
        o = spec.observer
        _vec(o.w0, robot.nq, f"controllers.{name}.observer.w0", robot)
        if o.b0 != "model":
            _vec(o.b0, robot.nq, f"controllers.{name}.observer.b0", robot)


def _check_followable(ref, q0, robot, name):
    """A reference inside the joint limits (positions, and speeds where the URDF gives them)."""
    lim = robot.position_limits
    tol = 1e-9
    for kind, values in (("position", ref.q), ("initial position", None if q0 is None else q0[None])):
        if values is None:
            continue
        bad = np.argwhere((values < lim[:, 0] - tol) | (values > lim[:, 1] + tol))
        if bad.size:
            k, j = bad[0]
            raise InputError(f"references.{name}", f"joint {j} {kind} {values[k, j]:.6g} at sample {k}",
                             f"a reference robot '{robot.name}' can follow: joint {j} ({robot.joint_names[j]}) "
                             f"limits [{lim[j, 0]:.6g}, {lim[j, 1]:.6g}]")
    vmax = robot.velocity_limits
    bad = np.argwhere(np.abs(ref.dq) > vmax + tol)
    if bad.size:
        k, j = bad[0]
        raise InputError(f"references.{name}", f"joint {j} speed {abs(ref.dq[k, j]):.6g} at sample {k}",
                         f"a reference robot '{robot.name}' can follow: joint {j} ({robot.joint_names[j]}) "
                         f"velocity limit {vmax[j]:.6g}")


def _check_joint_metrics(study, robot) -> None:
    """A per-joint metric (``mae_q2``) names a joint of the robot, and one of ``metric_joints``."""
    from .spec import metric_joint

    allowed = range(robot.nq) if study.metric_joints is None else study.metric_joints
    for t in study.resolved_tables():
        for m in t.metrics:
            j = metric_joint(m)
            if j is not None and j not in allowed:
                where = f"tables.{t.name}.metrics" if study.tables else "metrics"
                raise InputError(where, m, f"a joint of {[f'q{i + 1}' for i in allowed]} (robot '{robot.name}' has "
                                           f"{robot.nq} joints; metric_joints = "
                                           f"{None if study.metric_joints is None else list(study.metric_joints)})")


def check_study(study, robot) -> dict:
    """Every robot-dependent check of a study (sizes per joint, references the robot can follow,
    scenario components, controllers, actuators); returns the built references
    ``{name: (Reference, q0)}``.  Raises the first error, naming its key path."""
    from .build import actuators, reference, scenario

    actuators(study.robot, robot)
    if study.metric_joints is not None and max(study.metric_joints) >= robot.nq:
        raise InputError("metric_joints", list(study.metric_joints),
                         f"joint indices in [0, {robot.nq - 1}] (robot '{robot.name}' has {robot.nq} joints)")
    _check_joint_metrics(study, robot)
    if isinstance(study.metric_scale, tuple):
        k = len(study.metric_joints) if study.metric_joints is not None else robot.nq
        if len(study.metric_scale) != k:
            raise ShapeError("metric_scale", f"{len(study.metric_scale)} values", f"one or {k} (one per metric joint)")
    refs = {}
    for name, spec in study.references.items():
        refs[name] = reference(spec, robot, study.Ts, name)
        if study.limits != "off":
            try:
                _check_followable(*refs[name], robot, name)
            except InputError as exc:
                if study.limits == "error":
                    raise
                import warnings

                from symctl.errors import SymctlWarning

                warnings.warn(f"{exc} (limits = 'warn': run anyway)", SymctlWarning, stacklevel=2)
    for name, comps in study.scenarios.items():
        scen = scenario(comps, robot, name)
        scen.prepare(1, robot.nq, study.Ts, effort_limits(study.robot, robot), robot.nominal_parameters, 0)
    for name in study.controllers:
        check_controller(study, name, robot)
    return refs
