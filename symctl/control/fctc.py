"""Fuzzy computed torque control (thesis section 4.3.3, Figure 4.8): CTC plus a Mamdani term.

``u = tau_CTC + Gu * FIS(clip(Ge e), clip(Gde de))`` per joint, with ``e = q_ref - y`` and
``de = e_k - e_{k-1}`` (change of the error over one sample).  Ge, Gde, Gu are per-joint
(or per-run (B, n)) scaling gains: the tunable breakpoints / output scale.

``native``: evaluate the inference with the compiled kernel
(:class:`~symctl.control.native_fuzzy.NativeMamdani`, equal to the numpy inference bit for bit)
-- ``"auto"`` when a C compiler exists, ``True``, or ``False`` for numpy.
"""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError

from .base import batch_gain
from .ctc import CTC
from .fuzzy import Mamdani

__all__ = ["FuzzyCTC"]


class FuzzyCTC(CTC):
    name = "FCTC"

    def __init__(self, model, kp, kv, *, ge=1.0, gde=1.0, gu=1.0, fis: Mamdani | None = None, native="auto", **kw):
        super().__init__(model, kp, kv, **kw)
        self._ge, self._gde, self._gu = ge, gde, gu
        self.fis = fis or Mamdani()
        if native not in ("auto", True, False):
            raise InputError("native", native, "'auto', True (the compiled inference) or False (numpy)")
        if native == "auto":
            from symctl.codegen.native import native_available

            native = native_available()
        self.native = bool(native)
        self._infer = self.fis
        if self.native:
            from .native_fuzzy import NativeMamdani

            self._infer = NativeMamdani(self.fis)

    def reset(self, runs, first_run=0):
        super().reset(runs, first_run)
        self.ge, self.gde, self.gu = (batch_gain(nm, g, runs, self.n)
                                      for nm, g in zip(("ge", "gde", "gu"), (self._ge, self._gde, self._gu)))
        self.e_prev = None

    def step(self, k, y, dy, reference):
        tau = self.torque(k, y, dy, reference)
        e = reference.q[k] - y
        de = np.zeros_like(e) if self.e_prev is None else e - self.e_prev
        self.e_prev = e
        return tau + self.gu * self._infer(self.ge * e, self.gde * de)

    def c_code(self, precision: str = "double"):
        """CTC (the model's law through CasADi's code generator) plus ``Gu FIS(Ge e, Gde de)`` in C:
        the Mamdani inference of ``kernels/mamdani_one.c`` (the compiled kernel's operations for
        one evaluation: equal to the numpy inference bit for bit in double precision)."""
        from pathlib import Path

        from symctl.codegen.controller import CController, c_array

        from .native_fuzzy import mamdani_tables

        support, state, call = self._law_c(precision)
        gains = [batch_gain(nm, g, 1, self.n)[0] for nm, g in zip(("ge", "gde", "gu"), (self._ge, self._gde, self._gu))]
        t = mamdani_tables(self.fis)
        n_points = t["n_points"]
        ints = lambda a: ", ".join(str(int(v)) for v in a.ravel()) or "0"  # noqa: E731
        tables = [c_array("FIS_MF_IN", t["mf_in"], precision), c_array("FIS_MF_OUT", t["mf_out"], precision),
                  c_array("FIS_EDGES", t["edges"], precision), c_array("FIS_FIXED", t["fixed"], precision),
                  f"static const int FIS_RULE[9] = {{{ints(t['rules'])}}};",
                  f"static const int FIS_NET[{max(t['net'].size, 1)}] = {{{ints(t['net'])}}};",
                  f"#define FIS_F {len(t['fixed'])}", f"#define FIS_E {len(t['edges'])}", f"#define FIS_NP {n_points}",
                  f"#define FIS_NCOMP {len(t['net'])}", c_array("FCTC_GE", gains[0], precision),
                  c_array("FCTC_GDE", gains[1], precision), c_array("FCTC_GU", gains[2], precision),
                  (Path(__file__).parent / "kernels" / "mamdani_one.c").read_text()]
        state = state + [("real", "e_prev", self.n), ("int", "first", 1), ("real", "pts", n_points),
                         ("real", "mu", n_points), ("real", "area", n_points), ("real", "moment", n_points)]
        return CController(self.name, self.n, 2 * self.n, 3 * self.n, ("q", "dq"), ("q", "dq", "ddq"), None,
                           state=state, reset="s->first[0] = 1;", step=call + _FUZZY_STEP_C,
                           support=support + "\n" + "\n".join(tables), meta=self.describe())

    def describe(self):
        d = super().describe()
        d.update(name=self.name, ge=np.asarray(self._ge).tolist(), gde=np.asarray(self._gde).tolist(),
                 gu=np.asarray(self._gu).tolist(), input_mf=self.fis.input_mf, output_mf=self.fis.output_mf,
                 rules=[list(r) for r in self.fis.rules])
        return d


#: after the CTC torque is in u: the fuzzy term of :meth:`FuzzyCTC.step`, the same operations
_FUZZY_STEP_C = """
{
  int j;
  for (j = 0; j < N; ++j) {
    real e = ref[j] - y[j];
    real de = s->first[0] ? (real) 0 : e - s->e_prev[j];
    s->e_prev[j] = e;
    u[j] = u[j] + FCTC_GU[j] * fis_eval(FCTC_GE[j] * e, FCTC_GDE[j] * de, s->pts, s->mu, s->area, s->moment);
  }
  s->first[0] = 0;
}
return 0;"""
