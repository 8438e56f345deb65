"""Discrete PID per joint with anti-windup (thesis Table 2.5 gains for the 2-DoF arm).

The thesis gives PID gains, never the law, so the law is an option, :class:`PIDForm`:

* ``form``: how (kp, ki, kd) combine.  ``"parallel"`` (default): ``kp e + ki int e + kd de/dt``;
  ``"ideal"`` (ISA): ``kp (e + ki int e + kd de/dt)``; ``"series"`` (interacting):
  ``kp (1 + ki / s)(1 + kd s)``, i.e. parallel gains ``(kp (1 + ki kd), kp ki, kp kd)``.
* ``integrator``: ``"forward"`` Euler (default; ``u_k`` uses ``I_k = Ts sum_{i<k} e_i``) or
  ``"backward"`` Euler (``u_k`` uses ``I_k + Ts e_k``).
* ``derivative``: of the ``"error"`` (default) or of the ``"measurement"`` (``-dy/dt``: no kick on
  a reference step; the same small-signal loop for a constant reference).
* ``filter``: time constant ``Tf`` (s) of a first-order derivative filter ``kd s / (Tf s + 1)``,
  backward-Euler discretised (``0``, default: the plain difference ``(s_k - s_{k-1}) / Ts``).

The default is ``u_k = Kp e_k + Ki I_k + Kd (e_k - e_{k-1}) / Ts`` with ``e = q_ref - y`` and
``I_{k+1} = I_k + Ts e_k``.  :meth:`PIDForm.law` is the one definition of a sample of the law: the
controller steps it, and :func:`symctl.stability.check_sampled_pid` reads its linear coefficients
from it.  Anti-windup by conditional integration: the integrator is frozen while the output is
saturated and the error would drive it further into saturation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symctl.errors import InputError

from .base import Controller, batch_gain

__all__ = ["PID", "PIDForm", "PID_FORMS"]

#: the options of :class:`PIDForm` and their admissible values
PID_FORMS = {"form": ("parallel", "ideal", "series"), "integrator": ("forward", "backward"),
             "derivative": ("error", "measurement")}


@dataclass(frozen=True)
class PIDForm:
    """Which discrete PID law the gains mean (see the module docstring)."""

    form: str = "parallel"
    integrator: str = "forward"
    derivative: str = "error"
    filter: float = 0.0

    def __post_init__(self):
        for name, allowed in PID_FORMS.items():
            if getattr(self, name) not in allowed:
                raise InputError(f"PIDForm.{name}", getattr(self, name), f"one of {list(allowed)}")
        f = self.filter
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not np.isfinite(f) or f < 0:
            raise InputError("PIDForm.filter", f, "a derivative filter time constant >= 0 s (0: no filter)")

    def parallel_gains(self, kp, ki, kd):
        """(Kp, Ki, Kd) of ``kp e + Ki int e + Kd de/dt`` equal to this form's law."""
        if self.form == "parallel":
            return kp, ki, kd
        if self.form == "ideal":
            return kp, kp * ki, kp * kd
        return kp * (1 + ki * kd), kp * ki, kp * kd

    def law(self, gains, Ts, integral, s_prev, d_prev, e, y):
        """One sample: ``(u, s, d)`` with ``u`` before saturation, ``s`` the differentiated signal
        (the next ``s_prev``) and ``d`` the (filtered) derivative (the next ``d_prev``).
        ``gains``: the parallel (Kp, Ki, Kd); ``integral``: ``I_k`` (forward-Euler sum)."""
        kp, ki, kd = gains
        s = e if self.derivative == "error" else -y
        d = (s - s_prev) / Ts if self.filter == 0 else (self.filter * d_prev + (s - s_prev)) / (self.filter + Ts)
        i_term = integral + Ts * e if self.integrator == "backward" else integral
        return kp * e + ki * i_term + kd * d, s, d

    def describe(self) -> dict:
        return {"form": self.form, "integrator": self.integrator, "derivative": self.derivative,
                "filter": float(self.filter)}


def as_form(form) -> PIDForm:
    """A :class:`PIDForm` from itself, None (the default), a form name or a dict of its fields."""
    if form is None:
        return PIDForm()
    if isinstance(form, PIDForm):
        return form
    if isinstance(form, str):
        return PIDForm(form=form)
    if isinstance(form, dict):
        unknown = set(form) - {"form", "integrator", "derivative", "filter"}
        if unknown:
            raise InputError("form", sorted(unknown)[0], "keys form, integrator, derivative, filter")
        return PIDForm(**form)
    raise InputError("form", form, "a PIDForm, a form name ('parallel', 'ideal', 'series') or a dict of its fields")


class PID(Controller):
    """PID controller; gains scalars, (n,) or (B, n) per run; ``form``: the law they mean
    (:class:`PIDForm`, a form name or a dict of its fields; default parallel, forward Euler,
    derivative of the error, no filter)."""

    name = "PID"

    def __init__(self, n, kp, ki, kd, Ts, u_limit=None, anti_windup: bool = True, form=None):
        from symctl.traj.reference import check_ts

        super().__init__(n)
        self.Ts = check_ts(Ts)
        self._gains = (kp, ki, kd)
        self.form = as_form(form)
        self.u_limit = None if u_limit is None else np.broadcast_to(np.asarray(u_limit, float), (n,))
        self.anti_windup = anti_windup

    def reset(self, runs, first_run=0):
        super().reset(runs, first_run)
        self.kp, self.ki, self.kd = (batch_gain(nm, g, runs, self.n) for nm, g in zip(("kp", "ki", "kd"), self._gains))
        self._parallel = self.form.parallel_gains(self.kp, self.ki, self.kd)  # once per reset, not per sample
        self.integral = np.zeros((runs, self.n))
        self.s_prev = None
        self.d_prev = np.zeros((runs, self.n))

    def step(self, k, y, dy, reference):
        e = reference.q[k] - y
        if self.s_prev is None:  # the first sample has no derivative: s_prev = s
            self.s_prev = e if self.form.derivative == "error" else -y
        u, self.s_prev, self.d_prev = self.form.law(self._parallel, self.Ts, self.integral, self.s_prev, self.d_prev,
                                                    e, y)
        if self.u_limit is not None:
            sat = np.abs(u) >= self.u_limit
            u = np.clip(u, -self.u_limit, self.u_limit)
            grow = ~(sat & (np.sign(e) == np.sign(u))) if self.anti_windup else np.ones_like(sat)
            self.integral = self.integral + self.Ts * e * grow
        else:
            self.integral = self.integral + self.Ts * e
        return u

    def c_code(self, precision: str = "double"):
        """The law as C (:func:`symctl.codegen.export_controller`): one set of gains (scalars or
        (n,)), the same form, limits and anti-windup; y = q, ref = q_ref of the sample."""
        from symctl.codegen.controller import CController, c_array, c_real

        kp, ki, kd = (batch_gain(nm, g, 1, self.n)[0] for nm, g in zip(("kp", "ki", "kd"), self._gains))
        Kp, Ki, Kd = self.form.parallel_gains(kp, ki, kd)
        consts = [c_array("KP", Kp, precision), c_array("KI", Ki, precision), c_array("KD", Kd, precision),
                  f"static const real TS = {c_real(self.Ts, precision)};"]
        if self.form.filter != 0:
            consts.append(f"static const real TF = {c_real(self.form.filter, precision)};")
        if self.u_limit is not None:
            consts.append(c_array("ULIM", self.u_limit, precision))
            if self.anti_windup:
                consts.append(_SIGN_C)
        return CController("PID", self.n, self.n, self.n, ("q",), ("q",), self.Ts,
                           state=[("real", "integral", self.n), ("real", "s_prev", self.n), ("real", "d_prev", self.n),
                                  ("int", "first", 1)],
                           reset="int j;\nfor (j = 0; j < N; ++j) { s->integral[j] = 0; s->s_prev[j] = 0; s->d_prev[j] = 0; }\n"
                                 "s->first[0] = 1;",
                           step=_pid_step_c(self.form, self.u_limit is not None, self.anti_windup),
                           support="\n".join(consts), meta=self.describe())

    def describe(self):
        return {"name": self.name, "kp": np.asarray(self._gains[0]).tolist(), "ki": np.asarray(self._gains[1]).tolist(),
                "kd": np.asarray(self._gains[2]).tolist(), "Ts": self.Ts, "anti_windup": self.anti_windup,
                **({} if self.form == PIDForm() else {"form": self.form.describe()})}


_SIGN_C = "static real sign_of(real x) { return (real) ((x > 0) - (x < 0)); }"


def _pid_step_c(form: PIDForm, limited: bool, anti_windup: bool) -> str:
    """One sample of :meth:`PIDForm.law` and :meth:`PID.step` in C, the same operations in the
    same order (so the export reproduces the Python controller's torques)."""
    s_expr = "e" if form.derivative == "error" else "-y[j]"
    d_expr = "(s - s->s_prev[j]) / TS" if form.filter == 0 else "(TF * s->d_prev[j] + (s - s->s_prev[j])) / (TF + TS)"
    i_expr = "s->integral[j] + TS * e" if form.integrator == "backward" else "s->integral[j]"
    lines = ["int j;", "for (j = 0; j < N; ++j) {", "  real e = ref[j] - y[j];",
             f"  real sig = {s_expr};", "  real d, v;", "  if (s->first[0]) s->s_prev[j] = sig;",
             f"  d = {d_expr.replace('(s - ', '(sig - ')};", f"  v = KP[j] * e + KI[j] * ({i_expr}) + KD[j] * d;"]
    if limited:
        grow = "!(sat && sign_of(e) == sign_of(v))" if anti_windup else "1"
        lines += ["  {", "    int sat = fabs(v) >= ULIM[j];" if anti_windup else "",
                  "    if (v > ULIM[j]) v = ULIM[j];", "    if (v < -ULIM[j]) v = -ULIM[j];",
                  f"    s->integral[j] = s->integral[j] + TS * e * (real) ({grow});", "  }"]
    else:
        lines += ["  s->integral[j] = s->integral[j] + TS * e;"]
    lines += ["  s->s_prev[j] = sig;", "  s->d_prev[j] = d;", "  u[j] = v;", "}", "s->first[0] = 0;", "return 0;"]
    return "\n".join(lines)
