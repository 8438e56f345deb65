"""Term-by-term comparison of a hand-derived model with the URDF-derived one.

A *spec* (TOML, see ``symctl/compare/specs/``) lists numeric parameters and closed-form terms,
each with the reference quantity of the URDF model it claims to equal:

==========  ==========================================================
reference   meaning (our functions)
==========  ==========================================================
``M[i,j]``  mass matrix entry (``robot.mass_matrix``)
``V[i]``    Coriolis / centrifugal vector ``C(q, dq) dq``
``C[i,j]``  Christoffel Coriolis matrix entry (``robot.coriolis``)
``G[i]``    gravity torque (``robot.gravity``)
``F[i]``    friction torque (``robot.friction``)
``p[i]``    end-effector position (``robot.fk``)
``R[i,j]``  end-effector rotation entry
``J[i,j]``  end-effector Jacobian entry (``robot.jacobian``)
==========  ==========================================================

Terms use the states ``q1..qn`` and ``dq1..dqn`` (1-based, as in papers) and the spec's
parameters.  Both sides are evaluated at the same seeded random states (``Function.map`` over
the whole batch).  Per term we report the maximum absolute error and the maximum error relative
to the largest magnitude of the reference term over the batch; a term *agrees* when that
relative error is at most ``rtol`` (default 1e-9) or the absolute error at most ``atol``.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from symctl.errors import CompareSpecError, InputError
from symctl.validate import refuse_floating_base

from .expr import to_casadi

__all__ = ["CompareRow", "CompareReport", "compare_model", "load_spec", "available_specs"]

_REF = re.compile(r"^\s*([MVCGFpRJ])\s*\[\s*(\d+)\s*(?:,\s*(\d+)\s*)?\]\s*$")


@dataclass(frozen=True)
class CompareRow:
    term: str
    reference: str
    max_abs_error: float
    max_rel_error: float
    agrees: bool

    def to_dict(self):
        return asdict(self)


@dataclass(frozen=True)
class CompareReport:
    """Result of :func:`compare_model` (rows in spec order)."""

    robot: str
    source: str
    samples: int
    seed: int
    rtol: float
    atol: float
    rows: tuple

    @property
    def disagreeing(self):
        return [r for r in self.rows if not r.agrees]

    def to_json_rows(self):
        return [{"term": r.term, "max_abs_error": r.max_abs_error, "max_rel_error": r.max_rel_error,
                 "agrees": r.agrees} for r in self.rows]

    def table(self) -> str:
        head = f"{'term':<8} {'reference':<10} {'max abs err':>12} {'max rel err':>12}  verdict"
        lines = [f"{self.robot}: {self.source} ({self.samples} seeded states, seed {self.seed}, "
                 f"rtol {self.rtol:g})", head, "-" * len(head)]
        for r in self.rows:
            lines.append(f"{r.term:<8} {r.reference:<10} {r.max_abs_error:12.3e} {r.max_rel_error:12.3e}  "
                         f"{'agree' if r.agrees else 'DISAGREE'}")
        return "\n".join(lines)


def available_specs() -> list[str]:
    d = resources.files("symctl.compare") / "specs"
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml"))


def load_spec(name_or_path) -> dict:
    """Load a shipped spec by robot name, or a spec file by path."""
    p = Path(str(name_or_path))
    if p.suffix == ".toml" and p.is_file():
        text = p.read_text()
    elif str(name_or_path) in available_specs():
        text = (resources.files("symctl.compare") / "specs" / f"{name_or_path}.toml").read_text()
    else:
        raise InputError("compare spec", str(name_or_path),
                         f"a shipped spec {available_specs()} or a path to a .toml file")
    try:
        spec = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CompareSpecError(f"compare spec {name_or_path}: invalid TOML ({exc})") from None
    for key in ("robot", "terms"):
        if key not in spec:
            raise CompareSpecError(f"compare spec {name_or_path}: missing '{key}'")
    return spec


def _reference_exprs(robot, q, dq):
    M = robot.mass_matrix(q)
    C = robot.coriolis(q, dq)
    T = robot.fk(q)
    return {"M": M, "C": C, "V": ca.mtimes(C, dq), "G": robot.gravity(q), "F": robot.friction(dq),
            "p": T[0:3, 3], "R": T[0:3, 0:3], "J": robot.jacobian(q)}


def _sample_states(robot, samples: int, rng: np.random.Generator):
    n = robot.nq
    lim = robot.position_limits
    lo = np.where(np.isfinite(lim[:, 0]), np.maximum(lim[:, 0], -np.pi), -np.pi)
    hi = np.where(np.isfinite(lim[:, 1]), np.minimum(lim[:, 1], np.pi), np.pi)
    q = rng.uniform(lo[:, None], hi[:, None], size=(n, samples))
    dq = rng.normal(scale=2.0, size=(n, samples))
    return q, dq


def compare_model(spec, robot=None, *, samples: int = 200, seed: int = 0, rtol: float = 1e-9,
                  atol: float = 1e-12) -> CompareReport:
    """Compare a hand-derived model (spec name, path or dict) with the URDF-derived one."""
    from symctl.robots import load_robot

    if not isinstance(spec, dict):
        spec = load_spec(spec)
    if int(samples) < 1:
        raise InputError("samples", samples, "a positive number of random states")
    robot = refuse_floating_base(robot, "compare_model") if robot is not None else load_robot(spec["robot"])
    n = robot.nq
    q = ca.SX.sym("q", n)
    dq = ca.SX.sym("dq", n)
    symbols = {}
    for k in range(n):
        symbols[f"q{k + 1}"] = q[k]
        symbols[f"dq{k + 1}"] = dq[k]
    for key, val in spec.get("parameters", {}).items():
        if not isinstance(val, (int, float)) or not np.isfinite(val):
            raise CompareSpecError(f"parameter '{key}' = {val!r}: expected a finite number")
        if key in symbols:
            raise CompareSpecError(f"parameter '{key}' shadows a state symbol")
        symbols[key] = float(val)

    refs = _reference_exprs(robot, q, dq)
    names, hand, ref, ref_text = [], [], [], []
    for term, body in spec["terms"].items():
        if "expr" not in body or "reference" not in body:
            raise CompareSpecError(f"term '{term}': needs 'expr' and 'reference'")
        m = _REF.match(str(body["reference"]))
        if not m:
            raise CompareSpecError(
                f"term '{term}': reference {body['reference']!r} is not of the form X[i] or X[i,j] "
                "with X in M V C G F p R J")
        kind, i, j = m.group(1), int(m.group(2)), m.group(3)
        R = refs[kind]
        if i >= R.size1() or (j is not None and int(j) >= R.size2()):
            raise CompareSpecError(f"term '{term}': reference {body['reference']} is out of range {R.shape}")
        ref.append(R[i, int(j) if j is not None else 0])
        hand.append(ca.SX(to_casadi(str(body["expr"]), symbols, f"term '{term}'")))
        names.append(term)
        ref_text.append(str(body["reference"]).replace(" ", ""))

    f = ca.Function("compare", [q, dq], [ca.vertcat(*hand), ca.vertcat(*ref)])
    rng = np.random.default_rng(seed)
    Q, DQ = _sample_states(robot, int(samples), rng)
    H, Rv = (np.array(x) for x in f.map(int(samples))(Q, DQ))
    rows = []
    for k, name in enumerate(names):
        err = np.abs(H[k] - Rv[k])
        scale = float(np.max(np.abs(Rv[k])))
        max_abs = float(np.max(err))
        max_rel = max_abs / scale if scale > 0 else (0.0 if max_abs == 0 else np.inf)
        rows.append(CompareRow(name, ref_text[k], max_abs, max_rel, bool(max_rel <= rtol or max_abs <= atol)))
    return CompareReport(robot.name, spec.get("source", ""), int(samples), int(seed), rtol, atol, tuple(rows))
