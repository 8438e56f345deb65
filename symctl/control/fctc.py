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

    def describe(self):
        d = super().describe()
        d.update(name=self.name, ge=np.asarray(self._ge).tolist(), gde=np.asarray(self._gde).tolist(),
                 gu=np.asarray(self._gu).tolist(), input_mf=self.fis.input_mf, output_mf=self.fis.output_mf,
                 rules=[list(r) for r in self.fis.rules])
        return d
