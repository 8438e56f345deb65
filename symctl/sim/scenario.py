"""Composable, seeded simulation scenarios (thesis section 2.4.4).

A :class:`Scenario` is a list of components.  Each component may set per-run plant parameters
(payload, parameter uncertainty) and contribute, at every sample k, an additive input
disturbance, an additive output disturbance and measurement noise, all of shape (B, n).  Every
random draw comes from run streams (:class:`symctl.streams.RunStreams`) keyed by the simulation
seed, the component's index and the run index, so a scenario is reproducible, adding a component
does not change the draws of the others, and run r draws the same numbers in any batch.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from symctl.errors import InputError, ShapeError, SymctlWarning
from symctl.streams import FAMILY_SCENARIO, RunStreams
from symctl.validate import check_choice, check_float, joint_indices, real_array, vector

__all__ = ["Scenario", "PayloadChange", "ParameterUncertainty", "InputDisturbance", "InputLimit", "OutputDisturbance",
           "MeasurementNoise", "ScenarioContext"]


@dataclass
class ScenarioContext:
    runs: int
    n: int
    Ts: float
    effort_limits: np.ndarray
    nominal_parameters: np.ndarray
    rng: RunStreams  # draws (runs, ...) arrays, row b from run b's own stream
    samples: int | None = None  #: samples of the run (t_k = k Ts), None when unknown


def _joint_mask(owner, joints, n):
    m = np.zeros(n)
    m[joint_indices(f"{owner}.joints", joints, n)] = 1.0
    return m


def _per_joint(field, value, n):
    """(n,) finite amplitudes from a scalar or one value per joint."""
    return vector(field, value, n)


def _joints_form(owner, joints):
    """What can be checked of ``joints`` before the robot is known: None, an index or a non-empty
    sequence of distinct non-negative indices (their range is checked at prepare)."""
    if joints is None:
        return
    items = [joints] if isinstance(joints, (int, np.integer)) and not isinstance(joints, (bool, np.bool_)) else joints
    expected = "None (all joints) or distinct non-negative joint indices"
    try:
        items = list(items)
    except TypeError:
        raise InputError(f"{owner}.joints", joints, expected) from None
    if (not items or any(isinstance(j, (bool, np.bool_)) or not isinstance(j, (int, np.integer)) or j < 0 for j in items)
            or len(set(int(j) for j in items)) != len(items)):
        raise InputError(f"{owner}.joints", joints, expected)


def _flag(field, value):
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(field, value, "True or False")


def _amplitudes(field, value):
    """A finite scalar or 1-D amplitude (its length is checked against the robot at prepare)."""
    a = real_array(field, value, "amplitudes")
    if a.ndim > 1:
        raise ShapeError(field, a.shape, "a scalar or one value per joint")
    return a


def _warn_outside(owner, interval, ctx):
    """An interval in which no sample of the run falls: the component would never act."""
    if ctx.samples is None or interval is None:
        return
    a, b = interval
    t = np.arange(ctx.samples) * ctx.Ts
    if not np.any((a <= t) & (t < b)):
        warnings.warn(f"{owner}: the interval [{a:g}, {b:g}) s holds none of the run's samples (t = 0 .. "
                      f"{t[-1]:g} s): the component never acts", SymctlWarning, stacklevel=5)


def _interval(owner, interval):
    if interval is None:
        return -np.inf, np.inf
    a = real_array(f"{owner}.interval", interval, "(t_start, t_end) in s")
    if a.shape != (2,) or a[1] < a[0]:
        raise InputError(f"{owner}.interval", interval, "(t_start, t_end) in s with t_end >= t_start")
    return float(a[0]), float(a[1])


class Component:
    def prepare(self, ctx: ScenarioContext):
        self.ctx = ctx

    def parameters(self, p):
        return p

    def input(self, k, t, y_true):
        return None

    def output(self, k, t, y_true):
        return None

    def noise(self, k, t):
        return None

    def limit(self, k, t):
        """Per-joint torque limits (n,) holding at ``t`` below the robot's, or None."""
        return None

    def describe(self) -> dict:
        out = {"type": type(self).__name__}
        for k, v in vars(self).items():
            if k != "ctx" and not k.startswith("_") and k != "drawn":
                out[k] = np.asarray(v).tolist() if isinstance(v, (np.ndarray, np.generic)) else v
        return out


@dataclass
class PayloadChange(Component):
    """Plant payload mass (kg), scalar or one per run; the controller keeps its nominal model.

    ``during``: ``None`` (the whole run) or a list of ``(t_on, t_off)`` intervals in s, sorted and
    not overlapping (an electromagnet that grips a load at ``t_on`` and releases it at
    ``t_off``): the plant's payload is ``mass`` over every sample period that starts at
    ``t_on <= t_k < t_off`` and, outside them, the payload set before (the robot's nominal one or
    an untimed PayloadChange).  Timed changes of several components must not overlap in time
    (one load on the gripper at a time).
    """

    mass: float | np.ndarray = 0.0
    during: list | None = None

    def __post_init__(self):  # the run count is not known yet: a scalar or 1-D mass
        m = real_array("PayloadChange.mass", self.mass, "masses in kg")
        if m.ndim > 1:
            raise ShapeError("PayloadChange.mass", m.shape, "a scalar or one mass per run")
        if np.any(m < 0):
            raise InputError("PayloadChange.mass", self.mass, "non-negative masses in kg")
        self.intervals()

    def prepare(self, ctx):
        super().prepare(ctx)
        for a, b in self.intervals():
            _warn_outside("PayloadChange.during", (a, b), ctx)

    def _masses(self, runs):
        m = real_array("PayloadChange.mass", self.mass, "masses in kg")
        if m.ndim > 1 or (m.ndim == 1 and m.shape[0] != runs):
            raise ShapeError("PayloadChange.mass", m.shape, f"a scalar or ({runs},) (one per run)")
        m = np.broadcast_to(m, (runs,))
        if np.any(m < 0):
            raise InputError("PayloadChange.mass", self.mass, "non-negative masses in kg")
        return m

    def intervals(self) -> np.ndarray:
        """The ``during`` intervals as a checked (I, 2) array (empty for an untimed change)."""
        if self.during is None:
            return np.zeros((0, 2))
        expected = "a list of (t_on, t_off) intervals in s, t_off >= t_on, sorted and not overlapping"
        try:
            iv = np.array(self.during, dtype=float)
        except (TypeError, ValueError):
            raise InputError("PayloadChange.during", self.during, expected) from None
        if iv.ndim != 2 or iv.shape[1] != 2 or iv.shape[0] == 0:
            raise InputError("PayloadChange.during", self.during, expected)
        if not np.all(np.isfinite(iv)) or np.any(iv[:, 1] < iv[:, 0]) or np.any(iv[1:, 0] < iv[:-1, 1]):
            raise InputError("PayloadChange.during", self.during, expected)
        return iv

    def parameters(self, p):
        m = self._masses(p.shape[0])
        if self.during is not None:  # timed: applied per sample by Scenario.plant_parameters
            self._iv = self.intervals()
            self._m = np.array(m)
            return p
        p = p.copy()
        p[:, 0] = m
        return p

    def active(self, t) -> bool:
        """Whether a timed change holds the payload over the sample period starting at ``t``."""
        iv = self._iv
        return bool(np.any((iv[:, 0] <= t) & (t < iv[:, 1])))

    def describe(self):
        out = {"type": "PayloadChange", "mass": np.asarray(self.mass).tolist()}
        if self.during is not None:
            out["during"] = np.asarray(self.during, dtype=float).tolist()
        return out


@dataclass
class ParameterUncertainty(Component):
    """Scale every link's inertial parameters in the plant by a factor drawn uniformly from
    ``[1 - spread, 1 + spread]`` per run and link (or given explicitly as ``scales`` (B, n))."""

    spread: float = 0.1
    scales: np.ndarray | None = None

    def __post_init__(self):
        if self.scales is None:
            check_float("ParameterUncertainty.spread", self.spread, 0.0, 1.0, hi_open=True)
            return
        s = real_array("ParameterUncertainty.scales", self.scales, "scale factors")
        if s.ndim > 2:
            raise ShapeError("ParameterUncertainty.scales", s.shape, "a scalar, (n,) or (runs, n)")
        if np.any(s <= 0):
            raise InputError("ParameterUncertainty.scales", np.asarray(self.scales).tolist(), "positive scale factors")

    def parameters(self, p):
        p = p.copy()
        n = p.shape[1] - 1
        if self.scales is not None:
            s = real_array("ParameterUncertainty.scales", self.scales, "scale factors")
            if s.shape not in ((), (n,), (p.shape[0], n)):
                raise ShapeError("ParameterUncertainty.scales", s.shape, f"a scalar, ({n},) or ({p.shape[0]}, {n})")
            s = np.broadcast_to(s, (p.shape[0], n))
        else:
            check_float("ParameterUncertainty.spread", self.spread, 0.0, 1.0, hi_open=True)
            s = self.ctx.rng.uniform(1 - self.spread, 1 + self.spread, size=(p.shape[0], n))
        if np.any(s <= 0):
            raise InputError("ParameterUncertainty.scales", np.asarray(self.scales).tolist(), "positive scale factors")
        p[:, 1:] *= s
        self.drawn = s
        return p

    def describe(self):  # explicit scales are part of the configuration (fingerprints, metadata)
        out = {"type": "ParameterUncertainty", "spread": self.spread}
        if self.scales is not None:
            out["scales"] = np.asarray(self.scales).tolist()
        return out


@dataclass
class InputDisturbance(Component):
    """Additive torque disturbance.

    kind: ``constant`` (always), ``step`` (during ``interval``), ``sine``
    (``amplitude sin(frequency t + phase)``, frequency in rad/s, during ``interval`` if given).
    ``relative=True``: amplitude is a fraction of each joint's effort limit (thesis 2.4.4 adds
    -20 % and -50 % of the maximum control signal).
    """

    amplitude: float | np.ndarray = 0.0
    kind: str = "step"
    interval: tuple | None = None
    frequency: float = 1.0
    phase: float = 0.0
    relative: bool = False
    joints: list | None = None

    def __post_init__(self):  # what does not depend on the robot is checked where it is written
        self._settings()

    def _settings(self):
        """The robot-independent checks (at construction, and again at prepare: fields may have
        been changed since); returns the active interval."""
        check_choice("InputDisturbance.kind", self.kind, ("constant", "step", "sine"))
        check_float("InputDisturbance.frequency", self.frequency, -np.inf, np.inf, True, True)
        check_float("InputDisturbance.phase", self.phase, -np.inf, np.inf, True, True)
        _amplitudes("InputDisturbance.amplitude", self.amplitude)
        _flag("InputDisturbance.relative", self.relative)
        _joints_form("InputDisturbance", self.joints)
        return _interval("InputDisturbance", self.interval) if self.kind != "constant" else (-np.inf, np.inf)

    def prepare(self, ctx):
        super().prepare(ctx)
        self._t = self._settings()
        if self.kind != "constant" and self.interval is not None:
            _warn_outside("InputDisturbance.interval", self._t, ctx)
        a = _per_joint("InputDisturbance.amplitude", self.amplitude, ctx.n)
        mask = _joint_mask("InputDisturbance", self.joints, ctx.n)
        if self.relative:
            unlimited = (mask > 0) & (a != 0) & ~np.isfinite(ctx.effort_limits)
            if unlimited.any():
                raise InputError("InputDisturbance.relative", True,
                                 f"joints with a finite effort limit (joints {np.flatnonzero(unlimited).tolist()} "
                                 "have none: give an absolute amplitude in N m)")
            a = a * np.where(np.isfinite(ctx.effort_limits), ctx.effort_limits, 0.0)
        self._a = a * mask

    def input(self, k, t, y_true):
        if not (self._t[0] <= t < self._t[1]):
            return None
        d = self._a if self.kind != "sine" else self._a * np.sin(self.frequency * t + self.phase)
        return np.broadcast_to(d, (self.ctx.runs, self.ctx.n))


@dataclass
class InputLimit(Component):
    """The effort limits scaled by ``scale`` during ``interval`` (absent: the whole run): the
    commanded torque plus any input disturbance is saturated at ``scale`` times each joint's limit
    (thesis 2.4.4, "the amplitude of the input signal is limited by adding -20 %", read as lowered
    limits rather than a torque offset)."""

    scale: float = 0.8
    interval: tuple | None = None
    joints: list | None = None

    def __post_init__(self):
        self._settings()

    def _settings(self):
        check_float("InputLimit.scale", self.scale, 0.0, 1.0, lo_open=True)
        _joints_form("InputLimit", self.joints)
        return _interval("InputLimit", self.interval) if self.interval is not None else (-np.inf, np.inf)

    def prepare(self, ctx):
        super().prepare(ctx)
        self._t = self._settings()
        if self.interval is not None:
            _warn_outside("InputLimit.interval", self._t, ctx)
        mask = _joint_mask("InputLimit", self.joints, ctx.n) > 0
        unlimited = mask & ~np.isfinite(ctx.effort_limits)
        if unlimited.any():
            raise InputError("InputLimit.joints", self.joints,
                             f"joints with a finite effort limit (joints {np.flatnonzero(unlimited).tolist()} have none)")
        self._lim = np.where(mask, self.scale * ctx.effort_limits, np.inf)

    def limit(self, k, t):
        return self._lim if self._t[0] <= t < self._t[1] else None


@dataclass
class OutputDisturbance(Component):
    """Additive disturbance on the measured output during ``interval``.

    Absolute (rad or m), or ``relative=True``: a fraction of the current output (thesis 2.4.4's
    "+50 % output disturbance" adds 0.5 y)."""

    amplitude: float | np.ndarray = 0.0
    interval: tuple | None = None
    relative: bool = False
    joints: list | None = None

    def __post_init__(self):
        self._settings()

    def _settings(self):
        _amplitudes("OutputDisturbance.amplitude", self.amplitude)
        _flag("OutputDisturbance.relative", self.relative)
        _joints_form("OutputDisturbance", self.joints)
        return _interval("OutputDisturbance", self.interval)

    def prepare(self, ctx):
        super().prepare(ctx)
        self._t = self._settings()  # again: fields may have changed
        if self.interval is not None:
            _warn_outside("OutputDisturbance.interval", self._t, ctx)
        self._a = (_per_joint("OutputDisturbance.amplitude", self.amplitude, ctx.n)
                   * _joint_mask("OutputDisturbance", self.joints, ctx.n))

    def output(self, k, t, y_true):
        if not (self._t[0] <= t < self._t[1]):
            return None
        return self._a * y_true if self.relative else np.broadcast_to(self._a, y_true.shape)


@dataclass
class MeasurementNoise(Component):
    """White noise on the measured positions (every sample), of given mean.

    ``distribution="gaussian"``: variance ``variance``, ``clip`` bounding |noise - mean| (the thesis
    quotes a 5 degree amplitude); ``"uniform"``: uniform in [mean - clip, mean + clip] (variance
    clip^2 / 3, so ``variance`` must be left at 0): section 2.4.4's "amplitude 5 degrees" read as a
    uniform draw, whose variance 0.00254 is the printed 0.0026 to two digits."""

    mean: float | np.ndarray = 0.0
    variance: float | np.ndarray = 0.0
    clip: float | None = None
    joints: list | None = None
    distribution: str = "gaussian"

    def __post_init__(self):
        self._settings()

    def _settings(self):
        """The robot-independent checks (at construction and at prepare)."""
        _amplitudes("MeasurementNoise.mean", self.mean)
        _joints_form("MeasurementNoise", self.joints)
        v = real_array("MeasurementNoise.variance", self.variance, "variances")
        if v.ndim > 1:
            raise ShapeError("MeasurementNoise.variance", v.shape, "a scalar or one value per joint")
        if np.any(v < 0):
            raise InputError("MeasurementNoise.variance", self.variance, "non-negative variances (rad^2)")
        if self.clip is not None:
            check_float("MeasurementNoise.clip", self.clip, 0.0, np.inf, hi_open=True)
        if self.distribution not in ("gaussian", "uniform"):
            raise InputError("MeasurementNoise.distribution", self.distribution, "'gaussian' or 'uniform'")
        if self.distribution == "uniform" and self.clip is None:
            raise InputError("MeasurementNoise.clip", None, "the half-width of the uniform noise (rad)")
        if self.distribution == "uniform" and np.any(v != 0):
            raise InputError("MeasurementNoise.variance", self.variance,
                             "0 for uniform noise (its variance is clip^2 / 3)")

    def prepare(self, ctx):
        super().prepare(ctx)
        self._settings()
        var = _per_joint("MeasurementNoise.variance", self.variance, ctx.n)  # sign: _settings
        mask = _joint_mask("MeasurementNoise", self.joints, ctx.n)
        self._mask = mask
        self._std = np.sqrt(var) * mask
        self._mean = _per_joint("MeasurementNoise.mean", self.mean, ctx.n) * mask

    def noise(self, k, t):
        if self.distribution == "uniform":
            w = self.ctx.rng.uniform(-self.clip, self.clip, (self.ctx.runs, self.ctx.n)) * self._mask
            return w + self._mean
        w = self.ctx.rng.standard_normal((self.ctx.runs, self.ctx.n)) * self._std
        if self.clip is not None:
            w = np.clip(w, -self.clip, self.clip)
        return w + self._mean


def _warn_repeated_untimed(components):
    """Two untimed payload changes: the later one replaces the earlier one's mass for the whole run,
    which is unlikely to be what was meant (ParameterUncertainty factors compound by design)."""
    payloads = [i for i, c in enumerate(components) if isinstance(c, PayloadChange) and c.during is None]
    if len(payloads) > 1:
        warnings.warn(f"Scenario: components {payloads} are untimed PayloadChange: only the last one's mass "
                      "reaches the plant (give the others a during= interval)", SymctlWarning, stacklevel=3)


@dataclass
class Scenario:
    """A composition of components; the empty scenario is the nominal case."""

    components: list = field(default_factory=list)
    name: str = "nominal"

    def __init__(self, *components, name: str | None = None):
        for i, c in enumerate(components):
            if not isinstance(c, Component):
                raise InputError(f"Scenario component {i}", type(c).__name__,
                                 "a scenario component (PayloadChange, InputDisturbance, ...); pass them as "
                                 "separate arguments: Scenario(*components)")
        self.components = list(components)
        _warn_repeated_untimed(self.components)
        self.name = name or ("+".join(type(c).__name__ for c in components) or "nominal")
        self._timed = []  # the timed PayloadChange components (set by prepare)

    def prepare(self, runs, n, Ts, effort_limits, nominal_parameters, seed, first_run=0, samples=None):
        """Draw and fix every component for a batch (``samples``: the run's length, so that an
        interval holding none of its samples is warned about)."""
        ids = range(first_run, first_run + runs)
        children = [RunStreams(seed, ids, (FAMILY_SCENARIO, i)) for i in range(len(self.components))]
        for c, g in zip(self.components, children):
            c.prepare(ScenarioContext(runs, n, Ts, np.asarray(effort_limits, float),
                                      np.asarray(nominal_parameters, float), g, samples))
        p = np.tile(np.asarray(nominal_parameters, float), (runs, 1))
        for c in self.components:
            p = c.parameters(p)
        self._timed = [c for c in self.components if isinstance(c, PayloadChange) and c.during is not None]
        spans = sorted((float(a), float(b), i) for i, c in enumerate(self._timed) for a, b in c._iv)
        for (a0, b0, i0), (a1, b1, i1) in zip(spans, spans[1:]):
            if i0 != i1 and a1 < b0:
                raise InputError("PayloadChange.during", [[a0, b0], [a1, b1]],
                                 "intervals of different timed payload changes that do not overlap "
                                 "(one load on the gripper at a time)")
        self._static, self._active, self._p = p, None, p
        return p

    def plant_parameters(self, k, t, p):
        """The plant parameters over the sample period starting at ``t``: ``p`` (from
        :meth:`prepare`) with the payload of the timed PayloadChange holding at ``t``, if any."""
        if not self._timed:
            return p
        active = next((c for c in self._timed if c.active(t)), None)
        if active is not self._active or self._static is not p:
            self._active, self._static = active, p
            self._p = p
            if active is not None:
                self._p = p.copy()
                self._p[:, 0] = active._m
        return self._p

    def _sum(self, parts, shape):
        out = None
        for d in parts:
            if d is not None:
                out = np.array(d, dtype=float) if out is None else out + d
        return np.zeros(shape) if out is None else out

    def input(self, k, t, y_true):
        return self._sum((c.input(k, t, y_true) for c in self.components), y_true.shape)

    @property
    def limits_input(self) -> bool:
        """Whether a component lowers the torque limits (:class:`InputLimit`)."""
        return any(isinstance(c, InputLimit) for c in self.components)

    def drive(self, k, t, y_true, u):
        """The torque the plant receives: ``u`` plus the input disturbances, saturated at any
        lowered limit holding at ``t`` (the plant then clips at the robot's own limits)."""
        v = u + self.input(k, t, y_true)
        lims = [lim for lim in (c.limit(k, t) for c in self.components) if lim is not None]
        if not lims:
            return v
        L = np.min(lims, axis=0)
        return np.clip(v, -L, L)

    def measure(self, k, t, y_true):
        d = self._sum((c.output(k, t, y_true) for c in self.components), y_true.shape)
        w = self._sum((c.noise(k, t) for c in self.components), y_true.shape)
        return y_true + d + w

    def describe(self):
        return {"name": self.name, "components": [c.describe() for c in self.components]}
