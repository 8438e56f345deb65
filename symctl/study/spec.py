"""A controller comparison as data: :class:`Study` and its TOML form.

A study is a robot, named references, named scenarios, an optional NN predictor, named
controllers, how many Monte Carlo runs and which metrics and tables to write.  It is a frozen
dataclass validated at construction (every error names its key path, e.g.
``controllers.pid.gains.kp``; unknown keys are errors); ``Study.from_toml(path)`` reads one and
``study.to_toml()`` writes it back with every default filled in, so that
``Study.from_toml_text(study.to_toml()) == study``.  Checks that need the robot (lengths per joint,
references inside the joint limits, reachable task-space paths) are made by
:func:`symctl.study.build_control.check_study` before anything is run or written.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from symctl.errors import InputError

from . import toml_io
from .spec_control import ControllerSpec, PredictorSpec, controller_from_dict
from .spec_fields import (choice, count, from_dict, here, join, names, optional, real, reals,
                          require, spec_field, text, to_dict)
from .spec_world import RobotSpec, reference_from_dict, scenario_from_list

__all__ = ["Study", "TableSpec", "METRICS", "TASK_METRICS", "metric_description", "metric_joint",
           "optional_metric", "SUMMED_METRICS"]

#: per-run metrics a table can show (errors e = reference - true position over every sample)
METRICS = {
    "mae": "mean over joints of mean_k |e_kj|",
    "mse": "mean over joints of mean_k e_kj^2",
    "rmse": "sqrt(MSE) (the standard overall RMSE)",
    "rmse_sum": "sqrt(sum_j mse_j): the RMS of the error vector's norm (the thesis's Table 2.6 convention)",
    "max_abs": "largest |e_kj|",
    "mae_sum": "sum over joints of mean_k |e_kj| (the thesis's MAE convention of Table 2.6 / 2.15)",
    "energy": "sum_j sum_k u_kj^2 Ts (N^2 m^2 s)",
    "saturation": "fraction of torque samples at an effort limit",
    "task_mae": "mean |x_ref - x| of the end-effector position, per axis then averaged (m)",
    "task_rmse": "sqrt(mean over axes of the squared position error) (m)",
    "task_rmse_sum": "RMS of the end-effector position error's norm (m)",
    "task_max_abs": "largest |x_ref - x| over the axes (m)",
}
#: the same errors of the *measured* output y (noise and output disturbances included)
#: the "every metric summed over the joints" reading (issue 27): computed only for a table that shows
#: one, and only then part of a row's fingerprint (rows recorded before they existed stay valid)
SUMMED_METRICS = {
    "mse_sum": "sum over joints of mean_k e_kj^2 (the summed reading of the thesis's MSE)",
    "rmse_sum_joints": "sum over joints of sqrt(mean_k e_kj^2) (the summed reading of the thesis's RMSE)",
}
METRICS.update(SUMMED_METRICS)
METRICS.update({f"{m}_measured": f"{METRICS[m]}, of the measured output y" for m in
                ("mae", "mse", "rmse", "rmse_sum", "mae_sum", "max_abs", *SUMMED_METRICS)})
TASK_METRICS = tuple(m for m in METRICS if m.startswith("task_"))
#: one joint's error metric: ``mae_q2`` is joint 2's (1-based, as the thesis numbers them) mean |e|
JOINT_METRIC = re.compile(r"^(mae|mse|rmse)_q([1-9][0-9]*)$")
_JOINT_METRIC_TEXT = {"mae": "mean_k |e_kj|", "mse": "mean_k e_kj^2", "rmse": "sqrt(mean_k e_kj^2)"}


def _note_list(v, path):
    if not isinstance(v, (list, tuple)) or not all(isinstance(x, str) and x.strip() for x in v):
        raise InputError(path, v, "a list of non-empty strings")
    return tuple(v)


def metric_description(name: str) -> str:
    """What a metric name means (:data:`METRICS`, or a per-joint ``mae_qJ`` / ``mse_qJ`` / ``rmse_qJ``)."""
    m = JOINT_METRIC.match(name)
    if m:
        return f"{_JOINT_METRIC_TEXT[m.group(1)]} of joint j = {m.group(2)} (1-based)"
    return METRICS[name]


def optional_metric(name: str) -> bool:
    """Whether a metric is computed only for the tables that show it (per-joint and summed metrics)."""
    return JOINT_METRIC.match(name) is not None or name.removesuffix("_measured") in SUMMED_METRICS


def metric_joint(name: str) -> int | None:
    """The 0-based joint of a per-joint metric name, None for the others."""
    m = JOINT_METRIC.match(name)
    return None if m is None else int(m.group(2)) - 1


def _joint_list(v, path):
    if not isinstance(v, (list, tuple)) or not v:
        raise InputError(path, v, "a non-empty list of joint indices")
    out = tuple(count(0)(j, path) for j in v)
    if len(set(out)) != len(out):
        raise InputError(path, list(v), "distinct joint indices")
    return out


def _metric_list(v, path):
    out = names(v, path)
    for m in out:
        if m not in METRICS and not JOINT_METRIC.match(m):
            raise InputError(path, m, f"metric names from {list(METRICS)}, or one joint's mae_qJ / mse_qJ / rmse_qJ "
                                      "(J = 1, 2, ...)")
    if not out:
        raise InputError(path, v, "at least one metric")
    return out


@dataclass(frozen=True)
class TableSpec:
    """One table: rows are controllers, columns the metrics, on one reference under one scenario."""

    WHERE = "tables"
    name: str = spec_field(..., text, "file name of the table (tables/NAME.csv, .md)")
    reference: str = spec_field(..., text, "the reference")
    scenario: str = spec_field("nominal", text, "the scenario")
    controllers: tuple | None = spec_field(None, optional(names), "the rows (absent: every controller)")
    metrics: tuple | None = spec_field(None, optional(_metric_list), "the columns (absent: the study's)")

    def __post_init__(self):
        require(self, "name", "reference")
        if not all(c.isalnum() or c in "-_." for c in self.name) or self.name.startswith("."):
            raise InputError(f"{here(self)}.name", self.name, "a file name of letters, digits, '-', '_' and '.'")


def _named(conv, what):
    def convert(v, path):
        if not isinstance(v, dict) or not v:
            raise InputError(path, v, f"a table of named {what} (at least one)")
        out = {}
        for k, x in v.items():
            if not isinstance(k, str) or not k or not all(c.isalnum() or c in "-_." for c in k):
                raise InputError(f"{path}.{k}", k, f"a {what[:-1]} name of letters, digits, '-', '_' and '.'")
            out[k] = conv(x, f"{path}.{k}")
        return out

    return convert


def _tables(v, path):
    if not isinstance(v, (list, tuple)):
        raise InputError(path, v, "a list of tables ([[tables]] entries)")
    return tuple(from_dict(TableSpec, t, f"{path}[{i}]") for i, t in enumerate(v))


def _robot(v, path):
    return from_dict(RobotSpec, {"name": v} if isinstance(v, str) else v, path)


@dataclass(frozen=True)
class Study:
    """A controller comparison: see the module docstring and ``symctl study init``."""

    WHERE = ""  # the top level: keys are named without a prefix (robot.name)
    name: str = spec_field(..., text, "the study's title")
    robot: RobotSpec = spec_field(..., _robot, "the robot")
    references: dict = spec_field(..., _named(reference_from_dict, "references"), "named references")
    controllers: dict = spec_field(..., _named(controller_from_dict, "controllers"), "named controllers")
    scenarios: dict = spec_field((("nominal", ()),), None, "named scenarios (lists of components)")
    predictor: PredictorSpec | None = spec_field(None, None, "the NN predictor of the NNMPC controllers")
    Ts: float = spec_field(0.01, real(0.0, 1.0, lo_open=True), "sampling time of every controller, s")
    runs: int = spec_field(8, count(1), "Monte Carlo runs per row (run r of every controller sees the same draws)")
    seed: int = spec_field(0, count(0), "seed of every scenario draw (and of the controllers' own streams)")
    chunk_runs: int = spec_field(100, count(1), "runs per task (the records are the same for every value)")
    metrics: tuple = spec_field(("rmse", "mae", "max_abs"), _metric_list, "table columns; the first ranks")
    metric_joints: tuple | None = spec_field(None, optional(_joint_list),
                                             "joints (0-based) of the joint-space error metrics (absent: all)")
    metric_scale: float | tuple | None = spec_field(None, optional(reals(0.0, lo_open=True)),
                                                    "factor(s) on each joint's error before the joint-space metrics "
                                                    "(e.g. 57.2958 for degrees), one or one per metric joint")
    limits: str = spec_field("error", choice("error", "warn", "off"),
                             "a reference outside the joint position / speed limits: refused, warned about, or not checked")
    ci: str = spec_field("t", choice("t", "bootstrap"), "95 % interval of the mean: Student t or a seeded bootstrap")
    confidence: float = spec_field(0.95, real(0.5, 0.999), "confidence level of the intervals")
    alpha: float = spec_field(0.05, real(0.0, 0.5, lo_open=True), "level of the paired tests (Holm-corrected)")
    bootstrap_resamples: int = spec_field(2000, count(100), "bootstrap resamples (ci = 'bootstrap', paired medians)")
    tables: tuple = spec_field((), _tables, "tables to write (absent: one per reference x scenario)")
    notes: tuple | None = spec_field(None, optional(_note_list),
                                     "lines the report prints in its header (e.g. where a size differs from the "
                                     "source's); not part of any result's fingerprint")

    def __post_init__(self):
        base = here(self)
        require(self, "name", "robot", "references", "controllers")
        scen = dict(self.scenarios) if isinstance(self.scenarios, tuple) else self.scenarios
        object.__setattr__(self, "scenarios", _named(scenario_from_list, "scenarios")(scen, _p(base, "scenarios")))
        if self.predictor is not None:
            object.__setattr__(self, "predictor", from_dict(PredictorSpec, self.predictor, _p(base, "predictor")))
        self._cross_check(base)

    def _cross_check(self, base):
        for name, c in self.controllers.items():
            path = _p(base, f"controllers.{name}")
            if c.kind == "adrc" and (c.inner not in self.controllers or self.controllers[c.inner].kind == "adrc"):
                raise InputError(f"{path}.inner", c.inner,
                                 f"a non-ADRC controller of this study: one of "
                                 f"{[k for k, v in self.controllers.items() if v.kind != 'adrc']}")
            if c.tune is not None:
                if c.tune.reference is not None and c.tune.reference not in self.references:
                    raise InputError(f"{path}.tune.reference", c.tune.reference, f"one of {list(self.references)}")
                if c.tune.scenario not in self.scenarios:
                    raise InputError(f"{path}.tune.scenario", c.tune.scenario, f"one of {list(self.scenarios)}")
        if self.predictor is None and any(self.uses_predictor(n) for n in self.controllers):
            raise InputError(_p(base, "predictor"), None, "a predictor table: the study has NNMPC controllers")
        for i, t in enumerate(self.tables):
            self._check_table(t, _p(base, f"tables[{i}]"))
        if len({t.name for t in self.tables}) != len(self.tables):
            raise InputError(_p(base, "tables"), [t.name for t in self.tables], "distinct table names")

    def _check_table(self, t, path):
        if t.reference not in self.references:
            raise InputError(f"{path}.reference", t.reference, f"one of {list(self.references)}")
        if t.scenario not in self.scenarios:
            raise InputError(f"{path}.scenario", t.scenario, f"one of {list(self.scenarios)}")
        for c in t.controllers or ():
            if c not in self.controllers:
                raise InputError(f"{path}.controllers", c, f"controller names from {list(self.controllers)}")

    def uses_predictor(self, name: str) -> bool:
        c = self.controllers[name]
        return c.kind == "nnmpc" or (c.kind == "adrc" and self.uses_predictor(c.inner))

    def is_random(self, controller: str, scenario: str) -> bool:
        """Whether run r and run r' of this row can differ (a random scenario draw or a controller
        with its own draws); a deterministic row is simulated once and its run replicated."""
        c = self.controllers[controller]
        inner = c.kind == "adrc" and self.controllers[c.inner].random
        return c.random or inner or any(comp.random for comp in self.scenarios[scenario])

    def resolved_tables(self) -> tuple:
        """The tables to write: the listed ones, or one per reference x scenario."""
        if self.tables:
            return tuple(TableSpec(t.name, t.reference, t.scenario, t.controllers or tuple(self.controllers),
                                   t.metrics or self.metrics) for t in self.tables)
        return tuple(TableSpec(f"{r}-{s}", r, s, tuple(self.controllers), self.metrics)
                     for r in self.references for s in self.scenarios)

    # -- conversions ----------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: dict) -> "Study":
        """A study from plain data (the TOML file's tables); keys are named by their path."""
        if not isinstance(data, dict):
            raise InputError("study", data, "a table of study keys")
        return from_dict(cls, data, "")

    @classmethod
    def from_toml_text(cls, text: str, source: str = "<string>") -> "Study":
        return cls.from_dict(toml_io.loads(text, source))

    @classmethod
    def from_toml(cls, path) -> "Study":
        """Read and validate a spec file (syntax errors name the file and line)."""
        return cls.from_dict(toml_io.load(path))

    def to_dict(self) -> dict:
        d = to_dict(self)
        d["scenarios"] = {k: [to_dict(c) for c in v] for k, v in self.scenarios.items()}
        return d

    def to_toml(self, header: str = "") -> str:
        return toml_io.dumps(self.to_dict(), header)


_p = join
