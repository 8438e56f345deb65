"""Computed torque control, thesis eq. (2.26) / (4.13), on the symbolic model.

``tau = M(q) (ddq_ref + Kv (dq_ref - dq) + Kp (q_ref - q)) + C(q, dq) dq + G(q) [+ F(dq)]``

``C dq + G`` is evaluated as the RNEA bias ``nle(q, dq)`` (identical, cheaper).  The model is any
:class:`~symctl.Robot` with the plant's number of joints, at parameters ``model_parameters``
(default: its nominal ones), so a mismatch study is ``CTC(other_robot, ...)`` or a different
payload in the model.  One fused native function evaluates the law for the whole batch.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symctl.codegen.native import BatchFunction
from symctl.errors import InputError, ShapeError
from symctl.validate import refuse_floating_base

from .base import Controller, batch_gain

__all__ = ["CTC", "ctc_law_function", "check_ctc_model"]


#: what a CTC model offers (a symctl Robot, or a closed-form model of symctl.compare.closed_form)
_MODEL_ATTRIBUTES = ("nq", "parameter_names", "nominal_parameters", "parametric", "friction")


def check_ctc_model(model, field: str = "model", tool: str = "CTC", nq: int | None = None):
    """``model`` if it offers what the CTC law needs (:data:`_MODEL_ATTRIBUTES`) for ``nq`` joints
    (when given): a fixed-base robot or a closed-form model; else a named error before any graph."""
    refuse_floating_base(model, tool, field)
    missing = [a for a in _MODEL_ATTRIBUTES if not hasattr(model, a)]
    if missing:
        raise InputError(field, type(model).__name__, f"a robot model for {tool} (symctl.load_robot(...) or "
                                                      f"symctl.compare.closed_form_model(...)); it lacks {missing}")
    if nq is not None and model.nq != nq:
        raise ShapeError(field, f"a model of {model.nq} joints", f"a model of the plant's {nq} joints")
    return model


def ctc_law_function(model, friction: bool = True) -> ca.Function:
    """law(q, dq, q_ref, dq_ref, ddq_ref, Kp, Kv, p) -> tau, one run (SX graph)."""
    n = model.nq
    q, dq, qr, dqr, ddqr, kp, kv = (ca.SX.sym(nm, n) for nm in ("q", "dq", "q_ref", "dq_ref", "ddq_ref", "Kp", "Kv"))
    p = ca.SX.sym("p", len(model.parameter_names))
    v = ddqr + kv * (dqr - dq) + kp * (qr - q)
    tau = ca.mtimes(model.parametric.mass_matrix(q, p), v) + model.parametric.nle(q, dq, p)
    if friction:
        tau = tau + model.friction(dq)
    return ca.Function("ctc_law", [q, dq, qr, dqr, ddqr, kp, kv, p], [tau],
                       ["q", "dq", "q_ref", "dq_ref", "ddq_ref", "Kp", "Kv", "p"], ["tau"], {"cse": True})


class CTC(Controller):
    """Computed torque controller (gains scalars, (n,) or (B, n))."""

    name = "CTC"

    def __init__(self, model, kp, kv, *, friction: bool = True, model_parameters=None, backend: str = "auto"):
        check_ctc_model(model, tool=type(self).__name__)
        super().__init__(model.nq)
        self.model = model
        self._kp, self._kv = kp, kv
        self.friction = friction
        self.backend = backend
        p = model.nominal_parameters if model_parameters is None else np.asarray(model_parameters, float)
        if p.shape[-1] != len(model.parameter_names):
            raise ShapeError("model_parameters", p.shape, f"({len(model.parameter_names)},) = {model.parameter_names}")
        self.model_parameters = p
        self._law = ctc_law_function(model, friction)
        self._batch = {}

    def reset(self, runs, first_run=0):
        super().reset(runs, first_run)
        self.kp = batch_gain("kp", self._kp, runs, self.n)
        self.kv = batch_gain("kv", self._kv, runs, self.n)
        if runs not in self._batch:
            self._batch[runs] = BatchFunction(self._law, runs, self.backend)

    def torque(self, k, y, dy, reference):
        return self._batch[self.runs](y, dy, reference.q[k], reference.dq[k], reference.ddq[k],
                                      self.kp, self.kv, self.model_parameters)

    def step(self, k, y, dy, reference):
        return self.torque(k, y, dy, reference)

    def c_code(self, precision: str = "double"):
        """The law as C (:func:`symctl.codegen.export_controller`): the model's M, C, G (and F)
        through CasADi's code generator, one set of gains and model parameters; y = (q, dq),
        ref = (q_ref, dq_ref, ddq_ref) of the sample."""
        from symctl.codegen.controller import CController

        support, state, call = self._law_c(precision)
        return CController(self.name, self.n, 2 * self.n, 3 * self.n, ("q", "dq"), ("q", "dq", "ddq"),
                           None, state=state, step=call + "\nreturn 0;", support=support, meta=self.describe())

    def _law_c(self, precision):
        """(support, state fields, call): the law with this controller's gains and model parameters
        in C, the call writing the torque to ``u`` (and returning 1 if the law fails)."""
        kp, kv = batch_gain("kp", self._kp, 1, self.n)[0], batch_gain("kv", self._kv, 1, self.n)[0]
        p = np.asarray(self.model_parameters, float)
        if p.ndim != 1:
            raise ShapeError("model_parameters", p.shape, f"({p.shape[-1]},): one model for the export")
        return law_c(self._law, precision, consts={5: ("KP", kp), 6: ("KV", kv), 7: ("PARAM", p)},
                     inputs={0: "y", 1: "y + N", 2: "ref", 3: "ref + N", 4: "ref + 2 * N"})

    def describe(self):
        return {"name": self.name, "model": self.model.name, "kp": np.asarray(self._kp).tolist(),
                "kv": np.asarray(self._kv).tolist(), "friction": self.friction,
                "model_parameters": np.asarray(self.model_parameters).tolist()}


def law_c(f: ca.Function, precision: str, consts: dict, inputs: dict):
    """(support, state fields, call) of CasADi's C of ``f`` with inputs ``inputs`` (index -> C
    pointer expression) and constant inputs ``consts`` (index -> (name, values)); output 0 is
    written to ``u``; the call returns 1 from the step if ``f`` fails."""
    from symctl.codegen.controller import c_array, casadi_c, casadi_work

    n_arg, n_res, n_iw, n_w = casadi_work(f)
    support = [casadi_c(f, "law_")] + [c_array(name, v, precision) for name, v in consts.values()]
    fill = [f"arg[{i}] = {expr};" for i, expr in inputs.items()] + [f"arg[{i}] = {name};" for i, (name, _) in consts.items()]
    body = "\n".join([f"const real* arg[{max(n_arg, 1)}];", f"real* res[{max(n_res, 1)}];", *fill, "res[0] = u;",
                      "if (casadi_f0(arg, res, s->iw, s->w, 0)) return 1;"])
    return "\n".join(support), [("int", "iw", n_iw), ("real", "w", n_w)], body
