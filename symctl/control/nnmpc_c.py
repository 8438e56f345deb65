"""An NNMPC with a metaheuristic solver as C (:func:`symctl.codegen.export_controller`, issue 29).

The export holds the trained predictor's folded weights and scaling, the MPC settings (horizons,
weights, input bounds, |du| limits, soft output constraints, the terminal penalty, the
prescribed-performance funnel) and the solver (AOA / PSO / TLBO with its hyperparameters and
schedules), and draws its random numbers from run r's stream of the solver's seed
(``RunStreams(seed, [r], (FAMILY_SOLVER,))``, :mod:`kernels/run_stream.c`), so run r of the
export is run r of :func:`symctl.sim.simulate` with the Python controller.  Its C is
``kernels/nnmpc_export.c`` (the step, the cost, the three solvers) after the constants written
here; ``NAME_init(s, r)`` takes the run index r.

An NNMPC with ``GradientSolver("sqp")`` exports CasADi's generated ``sqpmethod`` with ``qrqp``
(the solver GradientSolver builds, :func:`symctl.codegen.controller.casadi_functions_c`), the
guarded cost for its acceptance test and GradientSolver's warm start and fallback around it
(double precision, coupled problem).  IPOPT is not exported (a C++ library with dynamic memory).
"""

from __future__ import annotations

import re

import numpy as np

from symctl.codegen.kernels import kernel_source
from symctl.errors import InputError
from symctl.streams import FAMILY_SOLVER

from symctl.mpc.problem import BIG

__all__ = ["nnmpc_c_code", "STEP_ERRORS"]

_METHODS = {"aoa": 0, "pso": 1, "tlbo": 2}
#: what a non-zero return of the exported step means
STEP_ERRORS = {2: "a candidate's cost is -inf (the predictor diverged; costs must be bounded below)",
               3: "the initial tracking error lies outside the prescribed funnel (|e(0)| >= eta(0))"}


def _kernel(name: str) -> str:
    return kernel_source("symctl.control", name)


def _cost_kernel_function(signature: str) -> str:
    """The text of the function of nnmpc_cost.c that starts with ``signature`` (one definition)."""
    src = kernel_source("symctl.mpc", "nnmpc_cost.c")
    start = src.index(signature)
    return src[start:src.index("\n}\n", start) + 3]


def _exp_poly() -> str:
    """nnmpc_cost.c's exponential."""
    return _cost_kernel_function("static inline double exp_poly(")


def _move_costs() -> str:
    """nnmpc_cost.c's input-move terms, in the export's real type over its NPOP candidates."""
    text = _cost_kernel_function("static inline void move_costs(")
    return re.sub(r"\bdouble\b", "real", text).replace("LANES", "NPOP").replace("fabs(", "FABS(")


def _check_exportable(ctl, precision):
    from symctl.mpc.solvers import GradientSolver, MetaheuristicSolver

    solver = ctl.solver
    if isinstance(solver, GradientSolver) and solver.kind == "sqp":
        if ctl.settings.decomposition != "coupled":
            raise InputError("controller.settings.decomposition", ctl.settings.decomposition,
                             "'coupled' for an SQP export (one generated solver per problem)")
        if precision != "double":
            raise InputError("precision", precision, "'double' for an SQP export (CasADi's QP solver qrqp in float "
                             "is not the solver symctl runs)")
        return solver
    if not isinstance(solver, MetaheuristicSolver):
        raise InputError("controller.solver", getattr(solver, "name", type(solver).__name__),
                         "a metaheuristic (AOA, PSO, TLBO) or CasADi's SQP: IPOPT is a C++ library with dynamic memory, "
                         "not exported")
    if solver.method == "aoa" and solver.options.get("density_updates", 1) != 1:
        raise InputError("controller.solver.options.density_updates", solver.options["density_updates"],
                         "1 (the export follows the paper's single density update, as the C solvers do)")
    return solver


def _solver_constants(solver, precision) -> tuple[list, str]:
    """(the C arrays of the method's schedules and hyperparameters, the C method's number)."""
    from symctl.codegen.controller import c_array

    from symctl.optim.native import aoa_hyperparameters, aoa_schedule, checked_optimizer

    opt = checked_optimizer(solver.method, solver.options)
    S = solver.iterations
    if solver.method == "aoa":
        sched, explore = aoa_schedule(S, opt.tf_switch)
        flags = ", ".join(str(int(v)) for v in explore)
        return [c_array("AOA_TF", sched[:S], precision), c_array("AOA_DD", sched[S:], precision),
                f"static const int AOA_EXPLORE[{S}] = {{{flags}}};", c_array("AOA_HYPER", aoa_hyperparameters(opt), precision)]
    if solver.method == "pso":
        w, ws = [], opt.w
        for _ in range(S):  # (PSOState.w, as PSO.evolve damps it)
            w.append(ws)
            ws = ws * opt.w_damping
        return [c_array("PSO_W", w, precision), c_array("PSO_HYPER", [opt.c1, opt.c2, opt.v_clamp], precision)]
    return []


def _cost_constants(ctl, precision) -> list:
    """The cost kernel's data: the folded networks and the weights (the metaheuristics' cost)."""
    from symctl.codegen.controller import c_array

    prob, pred = ctl.problem, ctl.predictor
    return [c_array("W1", pred.folded.W1, precision), c_array("B1", pred.folded.b1, precision),
            c_array("W2", pred.folded.W2, precision), c_array("B2", pred.folded.b2, precision),
            c_array("QW", prob.Q, precision), c_array("RW", prob.R, precision), c_array("EPSW", prob.eps, precision),
            c_array("DMAXW", np.where(np.isfinite(prob.du_max), prob.du_max, BIG), precision)]


def _problem_constants(ctl, precision) -> list:
    from symctl.codegen.controller import c_array, c_real

    prob, s = ctl.problem, ctl.settings
    return [c_array("UMIN", prob.u_min, precision), c_array("UMAX", prob.u_max, precision),
            c_array("DUMAX", prob.du_max, precision),
            f"#define NU_TERM {c_real(s.nu, precision)}", f"#define RHO {c_real(s.rho, precision)}",
            f"#define PP_LIM {c_real(1.0 - s.pp_margin, precision)}",
            f"#define PP_PENALTY {c_real(s.pp_penalty, precision)}", f"#define BIG {c_real(BIG, precision)}"]


def _sizes(ctl, solver) -> dict:
    from symctl.mpc.solvers import MetaheuristicSolver

    prob, s = ctl.problem, ctl.settings
    heuristic = isinstance(solver, MetaheuristicSolver)
    return {"NN": prob.n, "NUH": prob.nu + 1, "NYH": prob.ny + 1, "NI": ctl.predictor.folded.W1.shape[1],
            "NH": ctl.predictor.folded.W1.shape[0], "NHOR": prob.Nh, "NN1": s.N1, "NN2": s.N2, "NNU": s.Nu,
            "NPOP": solver.population if heuristic else 1, "NITER": solver.iterations if heuristic else 1,
            "NDMAX": max(p.D for p in ctl.problems), "NPAR": prob.n_p,
            "NMETHOD": _METHODS[solver.method] if heuristic else 3,
            "NPERJOINT": int(s.decomposition == "per-joint"),
            "NSOFT": int(bool(np.any(prob.eps != 0))), "NPRESCRIBED": int(bool(s.prescribed)),
            # bounds enter the cost only with eps != 0 (eq. 2.13): otherwise the export reads none
            "NBOUNDS": int(ctl.output_bounds is not None and bool(np.any(prob.eps != 0)))}


def _state(z: dict) -> list:
    P, Dm = z["NPOP"], z["NDMAX"]
    if z["NMETHOD"] == 3:
        return [("real", "x0", Dm), ("real", "xprev", Dm), ("real", "lo", Dm), ("real", "hi", Dm),
                ("real", "par", z["NPAR"]), ("real", "u_hist", z["NN"] * z["NUH"]),
                ("real", "y_hist", z["NN"] * z["NYH"]), ("int", "started", 1), ("int", "iw", z["SQP_NIW"]),
                ("real", "w", z["SQP_NW"])]
    pop, rnd = {0: (8, 3 * P * Dm + P), 1: (3, 2 * P * Dm), 2: (2, 2 * P * Dm)}[z["NMETHOD"]]
    return [("real", "pop", pop * P * Dm), ("real", "rnd", rnd), ("int", "idx", 2 * P), ("real", "fit", 2 * P),
            ("real", "best", 4 * Dm), ("real", "bf", 1), ("real", "lo", Dm), ("real", "hi", Dm),
            ("real", "par", z["NPAR"]), ("real", "u_hist", z["NN"] * z["NUH"]), ("real", "y_hist", z["NN"] * z["NYH"]),
            ("int", "started", 1), ("unsigned long long", "stream", 4), ("unsigned long long", "run", 1)]


def _reference(ctl, z) -> tuple[tuple, int]:
    n = z["NN"]
    parts, size = ["q_window"], z["NHOR"] * n
    if z["NBOUNDS"]:
        parts += ["y_lo_window", "y_hi_window"]
        size += 2 * z["NN2"] * n
    if z["NPRESCRIBED"]:
        parts += ["eta_window", "q"]
        size += (z["NN2"] + 1) * n + n
    return tuple(parts), size


#: NAME_reset's common part: empty histories, the next step the first
_HISTORY_RESET = "\n".join(["int i;", "for (i = 0; i < NN * NUH; ++i) s->u_hist[i] = 0;",
                            "for (i = 0; i < NN * NYH; ++i) s->y_hist[i] = 0;", "s->started[0] = 0;"])


def _sqp_parts(ctl, z: dict, precision) -> tuple[list, str]:
    """(support pieces, reset body) of an SQP export: the generated solver and cost, their sizes,
    the |du| constraint bounds; the solver's convergence (return_status Solve_Succeeded, the only
    status GradientSolver accepts) becomes its return value."""
    from symctl.codegen.controller import c_array, casadi_functions_c
    from symctl.errors import CodegenError

    S, lbg, ubg = ctl.solver._solver(ctl.problem)
    cost = ctl.problem.cost_function()
    text, names = casadi_functions_c([cost, S], "@NAME@_sqp_")
    fn = names[S.name()]
    start = text.index(f"static int {fn}(")
    end = text.index("\n}\n", start)
    body = text[start:end]
    conv = re.search(r"if \(iter_count >= \d+ && pr_inf < [^;]*?\) break;", body)
    if conv is None or not body.rstrip().endswith("return 0;"):
        raise CodegenError("CasADi's generated sqpmethod has no convergence test this version of symctl can read")
    body = body[:conv.start()] + conv.group(0)[:-len(" break;")] + " { converged = 1; break; }" + body[conv.end():]
    body = body.replace("  int ret;\n", "  int ret;\n  int converged = 0;\n", 1)
    body = body[:body.rstrip().rfind("return 0;")] + "return converged ? 0 : 4;"
    # a failed evaluation returns at once; CasADi's Nlpsol::eval still copies the current iterate
    # to x (GradientSolver then weighs it against the warm start): so does the export
    body = re.sub(r"return (1|-1000);", rf"{{ casadi_copy(d_nlp.z, {ctl.problem.D}, d_nlp.x); return \1; }}", body)
    text = text[:start] + body + text[end:]
    ng = len(lbg)
    z.update(SQP_NG=ng, SQP_NARG=max(S.sz_arg(), cost.sz_arg(), 8), SQP_NRES=max(S.sz_res(), cost.sz_res(), 6),
             SQP_NIW=max(S.sz_iw(), cost.sz_iw(), 1), SQP_NW=max(S.sz_w(), cost.sz_w(), 1), SQP_SOLVE=fn,
             COST_EVAL=names[cost.name()])
    # (the export's N, the joint count, is a name CasADi's runtime uses as a local)
    support = ["#undef N", text, f"#define N {z['NN']}"] + \
        ([c_array("SQP_LBG", lbg, precision), c_array("SQP_UBG", ubg, precision)] if ng else [])
    return support, _HISTORY_RESET


def _heuristic_parts(ctl, solver, z: dict, precision) -> tuple[list, str]:
    """(support pieces, reset body) of a metaheuristic export: the cost kernel's data, the
    solver's schedules, the run stream."""
    support = [_kernel("run_stream.c"), _exp_poly() if precision == "double" else "", *_cost_constants(ctl, precision),
               *_solver_constants(solver, precision),
               f"static const unsigned long long SOLVER_SEED = {int(solver.seed)}ull;",
               f"static const unsigned long long SOLVER_FAMILY[1] = {{{FAMILY_SOLVER}ull}};"]
    seed = ("sym_stream g;\nsym_stream_seed(&g, SOLVER_SEED, SOLVER_FAMILY, 1, s->run[0]);\n"
            "s->stream[0] = g.state.hi; s->stream[1] = g.state.lo; s->stream[2] = g.inc.hi; s->stream[3] = g.inc.lo;")
    return support, "\n".join([_HISTORY_RESET, "{", seed, "}"])


def nnmpc_c_code(ctl, precision: str):
    """The :class:`~symctl.codegen.controller.CController` of the NNMPC ``ctl``."""
    from symctl.codegen.controller import CController

    solver = _check_exportable(ctl, precision)
    z = _sizes(ctl, solver)
    math = ({"FMA": "fma", "EXPF": "exp_poly", "ATANH": "atanh", "FABS": "fabs"} if precision == "double" else
            {"FMA": "fmaf", "EXPF": "expf", "ATANH": "atanhf", "FABS": "fabsf"})
    template = _kernel("nnmpc_export.c")
    if z["NMETHOD"] == 1:  # PSO draws no random indices (an unused static function fails -Werror)
        template = re.sub(r"/\* RunStreams.integers\(0, P - 1\).*?\n}\n", "", template, flags=re.S)
    sqp = z["NMETHOD"] == 3
    parts, reset = _sqp_parts(ctl, z, precision) if sqp else _heuristic_parts(ctl, solver, z, precision)
    support = "\n".join(["#include <stddef.h>\n#include <stdint.h>\n#include <string.h>", *parts,
                         *(f"#define {k} {v}" for k, v in {**z, **math}.items()),
                         *_problem_constants(ctl, precision), "" if sqp else _move_costs(), template])
    reference, nref = _reference(ctl, z)
    meta = ctl.describe()
    extra = {"horizon": {"Nh": z["NHOR"], "N2": z["NN2"]}, "step_errors": {str(k): v for k, v in STEP_ERRORS.items()}}
    if not sqp:
        meta["seed"] = int(solver.seed)
        extra["run_streams"] = {"seed": int(solver.seed), "family": [FAMILY_SOLVER]}
    if ctl.ppf is not None and z["NPRESCRIBED"]:
        extra["ppf"] = {k: np.atleast_1d(np.asarray(getattr(ctl.ppf, k), float)).tolist() for k in ("eta0", "eta_inf", "gamma")}
    return CController(ctl.name, z["NN"], z["NN"], nref, ("q",), reference, float(ctl.predictor.Ts),
                       state=_state(z), init="" if sqp else "s->run[0] = seed;", reset=reset,
                       step="return nn_step(s, y, ref, u);", support=support, meta=meta, manifest=extra)
