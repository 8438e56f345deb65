"""The compared controllers and the NN predictor of a study (spec classes).

A controller is named in the spec and has a ``kind``: ``pid``, ``ctc``, ``fctc`` (fixed gains or a
``tune`` table that finds them), ``nnmpc`` (a ``solver``: aoa / pso / tlbo / ipopt / sqp, its
``budget`` and ``mpc`` settings; a ``ppf`` table makes it prescribed-performance, ``mpc.Ns`` > 0
terminal-constrained) or ``adrc`` (an extended state observer around another, ``inner``,
controller of the spec).
"""

from __future__ import annotations

from dataclasses import dataclass

from symctl.errors import InputError

from .spec_fields import (check_fields, choice, count, flag, from_dict, here, nested, optional, pair, real, reals,
                          require, spec_field, text)

__all__ = ["DataSpec", "NetworkSpec", "PredictorSpec", "PIDGains", "CTCGains", "FCTCGains", "TuneSpec", "MPCSpec",
           "BudgetSpec", "PPFSpec", "ObserverSpec", "ModelSpec", "ControllerSpec", "CONTROLLER_KINDS", "SOLVERS", "METAHEURISTICS",
           "controller_from_dict"]

SOLVERS = ("aoa", "pso", "tlbo", "ipopt", "sqp")
METAHEURISTICS = ("aoa", "pso", "tlbo")
CONTROLLER_KINDS = ("pid", "ctc", "fctc", "nnmpc", "adrc")
_POS = real(0.0, lo_open=True)
_NONNEG = real(0.0)


@dataclass(frozen=True)
class DataSpec:
    """The identification data set: ``runs`` excited runs of ``duration`` s
    (:func:`symctl.nn.generate_dataset`; an APRBS torque plus a PD towards random set-points)."""

    WHERE = "predictor.data"
    runs: int = spec_field(12, count(3), "excited runs (split by run into train / validation / test)")
    duration: float = spec_field(40.0, _POS, "s per run")
    seed: int = spec_field(0, count(0), "seed of the excitation")
    q_low: float | tuple | None = spec_field(None, optional(reals()), "lowest set-point per joint (absent: -1)")
    q_high: float | tuple | None = spec_field(None, optional(reals()), "highest set-point per joint (absent: +1)")
    u_amplitude: float | tuple | None = spec_field(None, optional(reals(0.0)), "APRBS amplitude (absent: 0.3 x effort)")
    kp: float | tuple | None = spec_field(None, optional(reals(0.0)), "excitation PD gain, N m / rad (absent: 0.5 x effort)")
    kd: float | tuple | None = spec_field(None, optional(reals(0.0)),
                                          "excitation PD gain, N m s / rad (absent: 0.05 x effort)")
    split: tuple = spec_field((0.7, 0.15, 0.15), reals(0.0, lo_open=True), "train / validation / test fractions")
    hold: tuple = spec_field((0.05, 0.5), pair, "APRBS hold times [shortest, longest], s")
    setpoint_hold: tuple = spec_field((0.3, 1.5), pair, "set-point hold times [shortest, longest], s")

    def __post_init__(self):
        check_fields(self)
        if not isinstance(self.split, tuple) or len(self.split) != 3 or abs(sum(self.split) - 1) > 1e-9:
            raise InputError(f"{here(self)}.split", self.split, "three positive fractions summing to 1")


def _joint_sets(v, path):
    if not isinstance(v, (list, tuple)) or not v or not all(isinstance(js, (list, tuple)) and js for js in v):
        raise InputError(path, v, "one non-empty list of joint indices per network")
    return tuple(tuple(count(0)(j, f"{path}[{i}]") for j in js) for i, js in enumerate(v))


@dataclass(frozen=True)
class NetworkSpec:
    """The NARX networks (:func:`symctl.nn.train_predictor`)."""

    WHERE = "predictor.network"
    n_u: int = spec_field(1, count(0, 10), "input lags")
    n_y: int = spec_field(1, count(0, 10), "output lags")
    hidden: int | tuple = spec_field(20, lambda v, p: count(1)(v, p) if not isinstance(v, (list, tuple))
                                     else tuple(count(1)(x, p) for x in v), "neurons per network (one or per network)")
    per_output: bool = spec_field(True, flag, "one network per joint")
    method: str = spec_field("lm", choice("lm", "adam", "lbfgs"), "training method")
    epochs: int = spec_field(40, count(1), "largest number of epochs")
    patience: int = spec_field(15, count(1), "early-stopping patience (epochs)")
    seed: int = spec_field(0, count(0), "seed of the initial weights")
    inputs: tuple | None = spec_field(None, optional(_joint_sets),
                                      "the joints each network sees, e.g. [[0, 1], [0, 1], [2]] (absent: all)")

    def __post_init__(self):
        check_fields(self)


@dataclass(frozen=True)
class PredictorSpec:
    """Data set and networks: together, the cache key of the trained predictor *and* the
    arguments of the training calls (:func:`symctl.study.build.predictor_calls`)."""

    WHERE = "predictor"
    data: DataSpec = spec_field(DataSpec(), nested(DataSpec), "the identification data set")
    network: NetworkSpec = spec_field(NetworkSpec(), nested(NetworkSpec), "the networks and their training")

    def __post_init__(self):
        check_fields(self)


_GAIN = reals()


@dataclass(frozen=True)
class PIDGains:
    """``u = kp e + ki int e + kd de/dt`` (parallel form), scalars or one per joint."""

    kp: float | tuple = spec_field(..., _GAIN, "proportional gain(s)")
    ki: float | tuple = spec_field(0.0, _GAIN, "integral gain(s)")
    kd: float | tuple = spec_field(0.0, _GAIN, "derivative gain(s)")

    def __post_init__(self):
        require(self, "kp")


@dataclass(frozen=True)
class CTCGains:
    """``tau = M(q) (ddq_r + kv de + kp e) + C dq + G + F``."""

    kp: float | tuple = spec_field(..., _GAIN, "position gain(s), 1/s^2")
    kv: float | tuple = spec_field(..., _GAIN, "velocity gain(s), 1/s")

    def __post_init__(self):
        require(self, "kp", "kv")


@dataclass(frozen=True)
class FCTCGains:
    """CTC plus a Mamdani correction ``gu * fis(ge e, gde de)``."""

    kp: float | tuple = spec_field(..., _GAIN, "position gain(s)")
    kv: float | tuple = spec_field(..., _GAIN, "velocity gain(s)")
    ge: float | tuple = spec_field(1.0, _GAIN, "error scaling")
    gde: float | tuple = spec_field(1.0, _GAIN, "error-change scaling")
    gu: float | tuple = spec_field(1.0, _GAIN, "output scaling, N m")

    def __post_init__(self):
        require(self, "kp", "kv")


GAINS = {"pid": PIDGains, "ctc": CTCGains, "fctc": FCTCGains}


def _bounds(v, path):
    if not isinstance(v, dict) or not v:
        raise InputError(path, v, "a table {gain = [low, high]} (or one [low, high] per joint)")
    out = {}
    for k, b in v.items():
        if isinstance(b, (list, tuple)) and b and isinstance(b[0], (list, tuple)):
            out[k] = tuple(pair(x, f"{path}.{k}[{i}]") for i, x in enumerate(b))
        else:
            out[k] = pair(b, f"{path}.{k}")
    return out


def _options(v, path):
    if not isinstance(v, dict):
        raise InputError(path, v, "a table of numbers {name = value}")
    return {k: real()(x, f"{path}.{k}") for k, x in v.items()}


@dataclass(frozen=True)
class TuneSpec:
    """Gains found by a metaheuristic on batched simulations (:func:`symctl.study.tune_gains`)."""

    bounds: dict = spec_field(..., _bounds, "{gain = [low, high]} or one [low, high] per joint")
    optimizer: str = spec_field("pso", choice(*METAHEURISTICS), "aoa, pso or tlbo")
    population: int = spec_field(20, count(2), "candidates per iteration")
    iterations: int = spec_field(30, count(1), "iterations")
    cost: str = spec_field("rmse", choice("rmse", "rmse_sum", "mae", "mse"),
                           "tuning cost of the simulated run (metric names of the tables)")
    reference: str | None = spec_field(None, optional(text), "reference tuned on (absent: the first)")
    scenario: str = spec_field("nominal", text, "scenario tuned on")
    seed: int = spec_field(0, count(0), "seed of the optimizer and the scenario")
    q0: float | tuple | None = spec_field(None, optional(reals()),
                                          "initial plant position of the tuning runs (absent: the reference's)")
    options: dict | None = spec_field(None, optional(_options), "the optimizer's hyperparameters, e.g. AOA's c1..c4")

    def __post_init__(self):
        require(self, "bounds")


@dataclass(frozen=True)
class MPCSpec:
    """NNMPC settings (:class:`symctl.mpc.problem.MPCSettings`; thesis section 2.4.3's by default)."""

    N1: int = spec_field(1, count(1), "first predicted sample in the cost")
    N2: int = spec_field(4, count(1), "prediction horizon")
    Nu: int = spec_field(1, count(1), "control horizon")
    Q: float | tuple = spec_field(1.0, reals(0.0), "tracking weight(s)")
    R: float | tuple = spec_field(4e-4, reals(0.0), "input-increment weight(s)")
    eps: float | tuple = spec_field(0.0, reals(0.0), "soft output-constraint factor(s) (0: none)")
    overshoot: float = spec_field(1.0, _NONNEG, "with eps > 0: the overshoot bound of every move, %")
    overshoot_of: str | None = spec_field(None, optional(choice("step", "setpoint")),
                                          "what the overshoot % is of: the step r1 - r0 (absent) or the set-point r1")
    Ns: int = spec_field(0, count(0), "terminal-constraint horizon (0: none)")
    nu: float = spec_field(1.0, _NONNEG, "terminal penalty weight")
    decomposition: str = spec_field("coupled", choice("coupled", "per-joint"), "one problem, or one per joint")

    def __post_init__(self):
        check_fields(self)
        if self.N1 > self.N2 or self.Nu > self.N2:
            raise InputError(f"{here(self)}.N2", self.N2, f"N2 >= N1 = {self.N1} and N2 >= Nu = {self.Nu}")


@dataclass(frozen=True)
class BudgetSpec:
    """A metaheuristic's budget per MPC solve."""

    population: int = spec_field(8, count(2), "candidates (P_s)")
    iterations: int = spec_field(10, count(1), "iterations (s_max)")
    compiled: bool | str = spec_field("auto", lambda v, p: v if v == "auto" else flag(v, p),
                                      "AOA only: its compiled solver and random stream ('auto': with a C compiler), "
                                      "or the numpy one (false)")
    density_updates: int | None = spec_field(None, optional(count(1, 2)),
                                             "AOA only: eq. 2.15 once per iteration (absent: the paper, the thesis's "
                                             "flowchart) or 2, Algorithm 1's listing (lines 15 and 24; numpy solver)")

    def __post_init__(self):
        check_fields(self)
        if self.density_updates == 2 and self.compiled is True:
            raise InputError(f"{here(self)}.compiled", True,
                             "false or 'auto' with density_updates = 2 (the compiled AOA follows the paper)")


@dataclass(frozen=True)
class PPFSpec:
    """Prescribed-performance funnel ``eta(t) = (eta0 - eta_inf) exp(-gamma t) + eta_inf`` (eq. 4.1)."""

    eta0: float | tuple = spec_field(..., reals(0.0, lo_open=True), "initial bound(s)")
    eta_inf: float | tuple = spec_field(..., reals(0.0, lo_open=True), "steady bound(s)")
    gamma: float | tuple = spec_field(..., reals(0.0, lo_open=True), "convergence rate(s), 1/s")

    def __post_init__(self):
        require(self, "eta0", "eta_inf", "gamma")


@dataclass(frozen=True)
class ObserverSpec:
    """The ESO of an ADRC controller (:class:`symctl.observe.LinearESO`)."""

    w0: float | tuple = spec_field(..., reals(0.0, lo_open=True), "observer bandwidth(s), rad/s")
    b0: float | tuple | str = spec_field("model", lambda v, p: v if v == "model" else reals(0.0, lo_open=True)(v, p),
                                         "input gain(s), or 'model': 1 / M_jj at the reference's start")
    discretization: str = spec_field("euler", choice("euler", "zoh"), "how the observer is discretised")
    inner_output: str = spec_field("acceleration", choice("acceleration", "torque", "torque-literal", "prediction"),
                                   "what the inner law outputs (symctl.control.adrc: 'torque-literal' is eq. 3.18 "
                                   "read literally; 'prediction': Algorithm 2, the estimate enters the NNMPC's "
                                   "prediction and u(k) is applied directly)")

    def __post_init__(self):
        require(self, "w0")


@dataclass(frozen=True)
class PIDLawSpec:
    """What a PID's gains mean (:class:`symctl.control.PIDForm`; the thesis gives gains, never the law)."""

    form: str = spec_field("parallel", choice("parallel", "ideal", "series"),
                           "parallel kp e + ki int e + kd de/dt; ideal kp (e + ki int e + kd de/dt); series "
                           "kp (1 + ki/s)(1 + kd s)")
    integrator: str = spec_field("forward", choice("forward", "backward"), "Euler integrator: forward or backward")
    derivative: str = spec_field("error", choice("error", "measurement"), "derivative of the error or the measurement")
    filter: float = spec_field(0.0, _NONNEG, "first-order derivative filter time constant, s (0: none)")

    def __post_init__(self):
        check_fields(self)


def _number_table(v, path):
    if not isinstance(v, dict) or not v:
        raise InputError(path, v, "a table of parameter names and numbers, e.g. {mL = 0.0}")
    return {str(k): real()(x, f"{path}.{k}") for k, x in v.items()}


@dataclass(frozen=True)
class ModelSpec:
    """The model a CTC / FCTC computes its torque with (absent: the plant's own model).

    Issue 27's readings of the thesis's CTC: the URDF model with another ``payload`` (0: the CTC
    does not know the tip load), or a published ``closed_form`` model (a :mod:`symctl.compare`
    spec: ``planar2dof`` is eq. 2.24 as printed, its G2 included) with its ``parameters``
    optionally overridden."""

    payload: float | None = spec_field(None, optional(_NONNEG), "kg: the URDF model's tip payload (absent: the plant's)")
    closed_form: str | None = spec_field(None, optional(text),
                                         "a symctl.compare spec (shipped name or .toml path) whose M, V, G, F the "
                                         "law uses instead of the URDF model")
    parameters: dict | None = spec_field(None, optional(_number_table), "closed_form: parameters overridden")

    def __post_init__(self):
        check_fields(self)
        base = here(self)
        if self.closed_form is not None and self.payload is not None:
            raise InputError(f"{base}.payload", self.payload,
                             "no payload with a closed_form model (override its parameter instead, e.g. mL)")
        if self.parameters is not None and self.closed_form is None:
            raise InputError(f"{base}.parameters", self.parameters, "parameters only with a closed_form model")


def _gains(v, path):  # converted by ControllerSpec once its kind is known
    return v


@dataclass(frozen=True)
class ControllerSpec:
    """One compared controller (see the module docstring for the kinds and their tables)."""

    WHERE = "controllers"
    kind: str = spec_field(..., choice(*CONTROLLER_KINDS), "pid, ctc, fctc, nnmpc or adrc")
    gains: object = spec_field(None, _gains, "fixed gains (pid / ctc / fctc)")
    tune: TuneSpec | None = spec_field(None, optional(nested(TuneSpec)), "gains found by an optimizer instead")
    solver: str | None = spec_field(None, optional(choice(*SOLVERS)), "nnmpc: aoa, pso, tlbo, ipopt or sqp")
    budget: BudgetSpec | None = spec_field(None, optional(nested(BudgetSpec)), "nnmpc metaheuristic budget")
    mpc: MPCSpec | None = spec_field(None, optional(nested(MPCSpec)), "nnmpc settings")
    ppf: PPFSpec | None = spec_field(None, optional(nested(PPFSpec)), "nnmpc: prescribed-performance funnel")
    u_max: float | tuple | None = spec_field(None, optional(reals(0.0, lo_open=True)),
                                             "nnmpc: input bound(s) |u| <= u_max (absent: the effort limits)")
    inner: str | None = spec_field(None, optional(text), "adrc: the name of the wrapped controller")
    observer: ObserverSpec | None = spec_field(None, optional(nested(ObserverSpec)), "adrc: the ESO")
    seed: int = spec_field(0, count(0), "seed of the controller's own draws (metaheuristic MPC)")
    law: PIDLawSpec | None = spec_field(None, optional(nested(PIDLawSpec)), "pid: what the gains mean (absent: parallel)")
    model: ModelSpec | None = spec_field(None, optional(nested(ModelSpec)),
                                         "ctc / fctc: the model of the law (absent: the plant's)")

    def __post_init__(self):
        if self.kind is ...:
            raise InputError(f"{here(self)}.kind", "nothing", f"a controller kind: one of {list(CONTROLLER_KINDS)}")
        check_fields(self)
        base = here(self)
        self._check_tables(base)
        if self.kind in GAINS and self.gains is not None:
            object.__setattr__(self, "gains", from_dict(GAINS[self.kind], self.gains, f"{base}.gains"))
        if self.kind == "nnmpc":
            self._nnmpc_defaults(base)

    def _check_tables(self, base):
        allowed = {"pid": {"gains", "tune", "law"}, "ctc": {"gains", "tune", "model"}, "fctc": {"gains", "tune", "model"},
                   "nnmpc": {"solver", "budget", "mpc", "ppf", "u_max"}, "adrc": {"inner", "observer"}}[self.kind]
        for name in ("gains", "tune", "solver", "budget", "mpc", "ppf", "u_max", "inner", "observer", "law", "model"):
            if getattr(self, name) is not None and name not in allowed:
                raise InputError(f"{base}.{name}", "a value", f"no '{name}' for a {self.kind} controller "
                                                              f"(its keys: {sorted(allowed | {'kind', 'seed'})})")
        if self.kind in GAINS and (self.gains is None) == (self.tune is None):
            raise InputError(f"{base}.gains", self.gains, "either fixed gains or a tune table (one of the two)")
        if self.kind == "nnmpc" and self.solver is None:
            raise InputError(f"{base}.solver", None, f"an MPC solver: one of {list(SOLVERS)}")
        if self.kind == "adrc" and (self.inner is None or self.observer is None):
            raise InputError(f"{base}.{'inner' if self.inner is None else 'observer'}", None,
                             "an inner controller's name and an observer table for an adrc controller")
        if self.budget is not None and self.solver not in METAHEURISTICS:
            raise InputError(f"{base}.budget", "a budget", f"no budget for the gradient solver '{self.solver}'")
        if self.budget is not None and self.budget.density_updates is not None and self.solver != "aoa":
            raise InputError(f"{base}.budget.density_updates", self.budget.density_updates,
                             f"no density_updates for {self.solver} (an AOA option)")

    def _nnmpc_defaults(self, base):
        if self.mpc is None:
            object.__setattr__(self, "mpc", MPCSpec())
        if self.budget is None and self.solver in METAHEURISTICS:
            object.__setattr__(self, "budget", BudgetSpec())

    @property
    def random(self) -> bool:
        """Whether the controller draws random numbers itself (a metaheuristic MPC)."""
        return self.kind == "nnmpc" and self.solver in METAHEURISTICS


def controller_from_dict(v, path):
    return from_dict(ControllerSpec, v, path)
