"""The extended state observers' update in C, for an exported ADRC (:meth:`symctl.control.adrc.ADRC.c_code`).

``eso_update_c`` writes ``symctl.observe.LinearESO.update`` (Euler or ZOH) and
``NonlinearESO``'s fal gains for one joint, the same operations in the same
order as the numpy code (``fal``'s powers as numpy evaluates them: sqrt for 0.5, the identity for
1, a square for 2, the C library's ``pow`` otherwise).
"""

from __future__ import annotations

from symctl.codegen.controller import c_array
from symctl.errors import InputError

__all__ = ["eso_update_c"]

_ZOH = """{ real n0, n1, n2; const real* P = ESO_PHI + 9 * j;
  n0 = P[0] * x[0] + P[1] * x[1] + P[2] * x[2] + ESO_GU[3 * j] * uj + ESO_GY[3 * j] * yj;
  n1 = P[3] * x[0] + P[4] * x[1] + P[5] * x[2] + ESO_GU[3 * j + 1] * uj + ESO_GY[3 * j + 1] * yj;
  n2 = P[6] * x[0] + P[7] * x[1] + P[8] * x[2] + ESO_GU[3 * j + 2] * uj + ESO_GY[3 * j + 2] * yj;
  x[0] = n0; x[1] = n1; x[2] = n2; }"""

_EULER = """{ real e = yj - x[0], g0, g1, g2, d0, d1, d2;
GAINS
  d0 = x[1] + g0; d1 = x[2] + g1 + ESO_B0[j] * uj; d2 = g2;
  x[0] = x[0] + ESO_TS1[0] * d0; x[1] = x[1] + ESO_TS1[0] * d1; x[2] = x[2] + ESO_TS1[0] * d2; }"""

_FAL = """static real eso_power(real x, real a) {  /* numpy's ** : sqrt, square, identity for 0.5, 2, 1 */
  return a == 1 ? x : a == 0.5 ? sqrt(x) : a == 2 ? x * x : pow(x, a);
}
static real eso_fal(real e, real a, real d) {
  return fabs(e) > d ? eso_power(fabs(e), a) * (real) ((e > 0) - (e < 0)) : e / pow(d, 1 - a);
}"""


def eso_update_c(observer, precision: str = "double") -> tuple:
    """(constants, statement): the statement advances ``real* x`` (joint ``j``'s three estimates)
    with ``yj`` and ``uj``.  One set of bandwidths only."""
    from symctl.observe import NonlinearESO

    if observer.w0.ndim > 1:
        raise InputError("w0", observer.w0.shape, f"({observer.n},): one set of bandwidths for the export")
    if observer.discretization == "zoh":
        Phi, Gu, Gy = observer.zoh_matrices
        return "\n".join([c_array("ESO_PHI", Phi, precision), c_array("ESO_GU", Gu, precision),
                          c_array("ESO_GY", Gy, precision)]), _ZOH
    consts = [c_array("ESO_TS1", [observer.Ts], precision), c_array("ESO_DELTA", observer.delta, precision),
              c_array("ESO_B0", observer.b0, precision)]
    if isinstance(observer, NonlinearESO):
        consts += [c_array("ESO_ALPHA", observer.alpha, precision), c_array("ESO_D", [observer.d], precision), _FAL]
        gains = "\n".join(f"  g{i} = ESO_DELTA[3 * j + {i}] * eso_fal(e, ESO_ALPHA[{i}], ESO_D[0]);" for i in range(3))
    else:
        gains = "  g0 = ESO_DELTA[3 * j] * e; g1 = ESO_DELTA[3 * j + 1] * e; g2 = ESO_DELTA[3 * j + 2] * e;"
    return "\n".join(consts), _EULER.replace("GAINS", gains)
