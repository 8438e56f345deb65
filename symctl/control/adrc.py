"""Active disturbance rejection control, thesis eq. (3.18): u_c = (u0 - x3_hat) / b0.

``ADRC(inner, observer)`` wraps any controller with the common ``step`` interface.  The inner
controller's output is

* ``inner_output="acceleration"`` (classical ADRC): a virtual acceleration u0, e.g. a PD on the
  observer's estimates; u_c = (u0 - x3_hat) / b0 exactly as eq. 3.18;
* ``inner_output="torque"``: a torque tau0 (e.g. the NNMPC of Algorithm 2); it is converted to the
  virtual acceleration b0 tau0, so u_c = tau0 - x3_hat / b0: the disturbance estimate is
  subtracted in torque units.  (Eq. 3.18 read literally with u0 = the NNMPC torque would divide
  the torque by b0; with the thesis's b0 = 2e-5 that scales the torque by 5e4, which cannot be
  what was run.)
* ``inner_output="torque-literal"``: eq. 3.18 read literally with u0 = the inner controller's
  torque, u_c = (tau0 - x3_hat) / b0 (the second reading of the thesis's b0; documented so it
  can be run and compared, not because it is physically consistent).
* ``inner_output="prediction"``: Algorithm 2 read literally: step 7 applies the NNMPC's u(k)
  itself, so the estimate of step 5 can only act through the prediction.  The disturbance
  x3_hat (acceleration), held over the horizon, adds x3_hat (i Ts)^2 / 2 to the i-step-ahead
  prediction (i = 1 .. N2 + Ns); the inner controller must be an NNMPC (``output_offset``).

A third reading of the thesis's b0 needs no mode: b0 read as an *inertia* (kg m^2), the
compensation u_c = tau0 - b0 x3_hat is the ``"torque"`` law with input gain 1 / b0.

``model_disturbance`` (optional callable ``y (B, n) -> (B, n)``): the part of the total
disturbance (in x3's acceleration units) that the inner controller's own model already predicts,
e.g. ``-b0 G(y)`` for an NNMPC whose network was trained on the plant *with* gravity.  It is
removed from the compensation, u_c = tau0 - (x3_hat - f_model(y)) / b0, so the ESO only cancels
what the inner model does not know (a diagnostic of double compensation; the thesis does not
state it).

The observer is updated with y(k) and the applied u_c(k) after each step.  ``velocity="observer"``
gives the inner controller the ESO's velocity estimate x2_hat instead of the measured velocity.
"""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError, ShapeError

from .base import Controller, reset_controller

__all__ = ["ADRC", "PDAcceleration"]


class PDAcceleration(Controller):
    """Virtual-acceleration PD: u0 = ddq_ref + kp (q_ref - y) + kd (dq_ref - dy)."""

    name = "PD"

    def __init__(self, n, kp, kd):
        super().__init__(n)
        self.kp = np.broadcast_to(np.asarray(kp, float), (n,))
        self.kd = np.broadcast_to(np.asarray(kd, float), (n,))

    def step(self, k, y, dy, reference):
        return reference.ddq[k] + self.kp * (reference.q[k] - y) + self.kd * (reference.dq[k] - dy)

    def c_code(self, precision: str = "double"):
        """u0 = ddq_ref + kp (q_ref - y) + kd (dq_ref - dy) in C; y = (q, dq), ref = (q, dq, ddq)."""
        from symctl.codegen.controller import CController, c_array

        step = ("int j;\nfor (j = 0; j < N; ++j) u[j] = ref[2 * N + j] + PD_KP[j] * (ref[j] - y[j]) "
                "+ PD_KD[j] * (ref[N + j] - y[N + j]);\nreturn 0;")
        return CController("PD", self.n, 2 * self.n, 3 * self.n, ("q", "dq"), ("q", "dq", "ddq"), None, step=step,
                           support="\n".join([c_array("PD_KP", self.kp, precision), c_array("PD_KD", self.kd, precision)]),
                           meta={"name": self.name, "kp": self.kp.tolist(), "kd": self.kd.tolist()})


class ADRC(Controller):
    name = "ADRC"

    def __init__(self, inner, observer, inner_output="acceleration", velocity="observer", u_limit=None,
                 model_disturbance=None):
        if observer.n != inner.n:
            raise ShapeError("observer", f"{observer.n} joints", f"{inner.n} joints of the inner controller")
        if inner_output not in ("acceleration", "torque", "torque-literal", "prediction"):
            raise InputError("inner_output", inner_output, "'acceleration', 'torque', 'torque-literal' or 'prediction'")
        if inner_output == "prediction" and not hasattr(inner, "output_offset"):
            raise InputError("inner", type(inner).__name__,
                             "an NNMPC (a controller whose prediction takes an output_offset) for 'prediction'")
        if velocity not in ("observer", "measured"):
            raise InputError("velocity", velocity, "'observer' or 'measured'")
        super().__init__(inner.n)
        self.inner, self.observer = inner, observer
        self.inner_output, self.velocity = inner_output, velocity
        self.u_limit = None if u_limit is None else np.broadcast_to(np.asarray(u_limit, float), (inner.n,))
        if model_disturbance is not None and not callable(model_disturbance):
            raise InputError("model_disturbance", type(model_disturbance).__name__, "None or a callable y -> (B, n)")
        self.model_disturbance = model_disturbance
        self.name = f"{getattr(inner, 'name', 'inner')}-ADRC"
        if inner_output == "prediction":  # (i Ts)^2 / 2, i = 1 .. Nh: a constant x3 held over the horizon
            self._held = 0.5 * (np.arange(1, inner.problem.Nh + 1) * observer.Ts) ** 2

    def reset(self, runs, first_run=0):
        super().reset(runs, first_run)
        reset_controller(self.inner, runs, first_run)  # (an inner MPC draws from run r's own streams)
        self._started = False
        self.estimates = []

    def step(self, k, y, dy, reference):
        if not self._started:
            self.observer.reset(y.shape[0], y)
            self._started = True
        xh = self.observer.x_hat
        v = xh[..., 1] if self.velocity == "observer" else dy
        b0 = self.observer.b0
        x3 = xh[..., 2]
        if self.model_disturbance is not None:
            x3 = x3 - np.asarray(self.model_disturbance(y), float)
        if self.inner_output == "prediction":  # Algorithm 2, steps 5-7: the estimate in the prediction
            self.inner.output_offset = x3[:, None, :] * self._held[None, :, None]
        u0 = self.inner.step(k, y, v, reference)
        if self.inner_output == "prediction":
            u = np.array(u0, dtype=float)
        elif self.inner_output in ("acceleration", "torque-literal"):
            u = (u0 - x3) / b0                      # eq. 3.18
        else:
            u = u0 - x3 / b0
        if self.u_limit is not None:
            u = np.clip(u, -self.u_limit, self.u_limit)  # what the plant will apply: keep the ESO consistent
        self.estimates.append(xh.copy())
        self.observer.update(y, u)
        return u

    def c_code(self, precision: str = "double"):
        """eq. 3.18 and the ESO in C around the inner controller's own export (see
        :func:`symctl.codegen.export_controller`); y = q (with ``velocity="measured"``: q, dq)."""
        from symctl.codegen.controller import CController, c_array, nested

        if self.inner_output == "prediction" or self.model_disturbance is not None:
            raise InputError("inner_output" if self.inner_output == "prediction" else "model_disturbance",
                             self.inner_output if self.inner_output == "prediction" else "a Python callable",
                             "an ADRC whose compensation is eq. 3.18 (the NNMPC prediction reading and a model "
                             "disturbance callable are not exported)")
        if not callable(getattr(self.inner, "c_code", None)):
            raise InputError("inner", type(self.inner).__name__, "an exportable inner controller (PD, PID, CTC)")
        inner = self.inner.c_code(precision)
        typedef, inner_support, field = nested(inner, "inner")
        from .eso_c import eso_update_c

        eso_consts, eso_update = eso_update_c(self.observer, precision)
        measured = self.velocity == "measured"
        consts = [c_array("ADRC_B0", self.observer.b0, precision)]
        if self.u_limit is not None:
            consts.append(c_array("ADRC_ULIM", self.u_limit, precision))
        return CController(self.name, self.n, 2 * self.n if measured else self.n, inner.nref,
                           ("q", "dq") if measured else ("q",), inner.reference, inner.Ts if inner.Ts else self.observer.Ts,
                           state=[("real", "xh", 3 * self.n), ("int", "started", 1), field], types=typedef,
                           reset="s->started[0] = 0;\ninner_reset(s->inner);",
                           step=self._c_step(inner, measured, eso_update),
                           support="\n".join([inner_support, eso_consts, *consts]), meta=self.describe())

    def _c_step(self, inner, measured, eso_update):
        """The C of :meth:`step`: start the ESO at y, call the inner step with (y, velocity),
        compensate (eq. 3.18), clip, update the ESO with the applied u."""
        if self.inner_output in ("acceleration", "torque-literal"):
            law = "uj = (u0[j] - x3) / ADRC_B0[j];"
        else:
            law = "uj = u0[j] - x3 / ADRC_B0[j];"
        vel = "y[N + j]" if measured else "s->xh[3 * j + 1]"
        clip = ("if (uj > ADRC_ULIM[j]) uj = ADRC_ULIM[j];\n    if (uj < -ADRC_ULIM[j]) uj = -ADRC_ULIM[j];"
                if self.u_limit is not None else "")
        return f"""int j, code;
real yin[2 * N], u0[N];
if (!s->started[0]) {{
  for (j = 0; j < N; ++j) {{ s->xh[3 * j] = y[j]; s->xh[3 * j + 1] = 0; s->xh[3 * j + 2] = 0; }}
  s->started[0] = 1;
}}
for (j = 0; j < N; ++j) {{ yin[j] = y[j]; yin[N + j] = {vel}; }}
code = inner_step(s->inner, yin, ref, u0);
if (code) return code;
for (j = 0; j < N; ++j) {{
  real x3 = s->xh[3 * j + 2], uj;
  {law}
  {clip}
  u[j] = uj;
}}
for (j = 0; j < N; ++j) {{
  real* x = s->xh + 3 * j;
  real yj = y[j], uj = u[j];
  {eso_update}
}}
return 0;"""

    def describe(self):
        return {"name": self.name, "inner": self.inner.describe() if hasattr(self.inner, "describe") else None,
                "observer": self.observer.describe(), "inner_output": self.inner_output, "velocity": self.velocity}
