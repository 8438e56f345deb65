"""A published closed-form model (a compare spec's M, V, F, G terms) as a model for CTC.

The thesis's CTC (eq. 2.26) uses the model of eq. (2.24), whose G2 disagrees with the URDF model
(docs/compare.md).  :func:`closed_form_model` turns a compare spec's terms into the object
:class:`symctl.control.CTC` evaluates (``mass_matrix`` and ``nle`` through ``parametric``,
``friction``), so a CTC can carry exactly the published model, its errors included.  Every
entry of M (M[i,j] or its transpose), V, G and F must be given: a model with a missing term would
be a silently different model.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symctl.errors import CompareSpecError, InputError

from .expr import to_casadi
from .run import _REF, load_spec

__all__ = ["ClosedFormModel", "closed_form_model"]


class _Parametric:
    """The (q, dq, p) view CTC evaluates; the closed form has no parameter vector (p is empty)."""

    def __init__(self, model):
        self._m = model

    def mass_matrix(self, q, p=None):
        return self._m.mass_matrix(q)

    def nle(self, q, dq, p=None):
        return self._m.V(q, dq) + self._m.G(q)


class ClosedFormModel:
    """M(q), V(q, dq) = C dq, G(q), F(dq) of a compare spec, as CasADi functions."""

    def __init__(self, name: str, nq: int, M: ca.Function, V: ca.Function, G: ca.Function, F: ca.Function):
        self.name, self.nq = name, nq
        self.mass_matrix, self.V, self.G, self.friction = M, V, G, F
        self.parameter_names = ()
        self.nominal_parameters = np.zeros(0)
        self.parametric = _Parametric(self)

    def gravity(self, q):
        return self.G(q)


def _symbols(spec: dict, n: int, q, dq, overrides: dict) -> dict:
    symbols = {**{f"q{k + 1}": q[k] for k in range(n)}, **{f"dq{k + 1}": dq[k] for k in range(n)}}
    params = dict(spec.get("parameters", {}))
    for key, val in overrides.items():
        if key not in params:
            raise InputError("model parameters", key, f"a parameter of the closed-form model: {sorted(params)}")
        params[key] = val
    for key, val in params.items():
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not np.isfinite(val):
            raise InputError(f"model parameters.{key}", val, "a finite number")
        symbols[key] = float(val)
    return symbols


def _entries(spec: dict, symbols: dict, n: int) -> dict:
    """{(kind, i, j): SX} of the spec's M, V, G, F terms (others ignored: p, R, J, C)."""
    out = {}
    for term, body in spec["terms"].items():
        m = _REF.match(str(body.get("reference", "")))
        if m is None or m.group(1) not in "MVGF":
            continue
        kind, i, j = m.group(1), int(m.group(2)), int(m.group(3) or 0)
        if i >= n or j >= n or (kind != "M" and m.group(3) is not None):
            raise CompareSpecError(f"term '{term}': reference {body['reference']} does not fit a {n}-joint model")
        out[(kind, i, j)] = ca.SX(to_casadi(str(body["expr"]), symbols, f"term '{term}'"))
    return out


def _assemble(entries: dict, n: int, source: str):
    missing, M = [], ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(n):
            e = entries.get(("M", i, j), entries.get(("M", j, i)))
            if e is None:
                missing.append(f"M[{i},{j}]")
            else:
                M[i, j] = e
    vecs = {}
    for kind in "VGF":
        vecs[kind] = ca.SX.zeros(n, 1)
        for i in range(n):
            if (kind, i, 0) not in entries:
                missing.append(f"{kind}[{i}]")
            else:
                vecs[kind][i] = entries[(kind, i, 0)]
    if missing:
        raise InputError("closed-form model", source, f"every term of M, V, G and F; missing {missing}")
    return M, vecs


def closed_form_model(spec, nq: int, parameters: dict | None = None) -> ClosedFormModel:
    """The model of a compare spec (shipped name, path or dict) for an ``nq``-joint plant;
    ``parameters`` override the spec's (e.g. ``{"mL": 0.0}``: the model without its payload)."""
    source = spec if isinstance(spec, str) else str(spec.get("source", "spec")) if isinstance(spec, dict) else str(spec)
    spec = spec if isinstance(spec, dict) else load_spec(spec)
    q, dq = ca.SX.sym("q", nq), ca.SX.sym("dq", nq)
    entries = _entries(spec, _symbols(spec, nq, q, dq, dict(parameters or {})), nq)
    M, v = _assemble(entries, nq, source)
    name = f"{spec.get('robot', 'model')} ({spec.get('source', source)})"
    return ClosedFormModel(name, nq, ca.Function("M", [q], [M]), ca.Function("V", [q, dq], [v["V"]]),
                           ca.Function("G", [q], [v["G"]]), ca.Function("F", [dq], [v["F"]]))
