"""``symctl study init``: a commented, runnable study spec for any robot.

The template is sized to finish in minutes on 2 cores: a 4 s sinusoid around the middle of the
joint ranges at Ts = 10 ms, a nominal and a measurement-noise scenario, 8 runs, a small
predictor.  Its gains are starting points computed from the robot's mass matrix at the
reference's centre (natural frequency ``WN`` rad/s per joint), not tuned values: the spec says so.
"""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError

from .spec_control import SOLVERS

__all__ = ["template", "CONTROLLER_CHOICES"]

#: the controllers ``symctl study init --controllers`` knows
CONTROLLER_CHOICES = ("pid", "pid-tuned", "ctc", "fctc", *(f"nnmpc-{s}" for s in SOLVERS))
WN = 10.0  #: natural frequency of the template's gains, rad/s
A_MAX = 50.0  #: acceleration scale of the NNMPC input box and of the excitation, rad/s^2


def _round(v):
    return [float(f"{x:.3g}") for x in np.atleast_1d(v)]


def _centre(robot):
    lim = robot.position_limits
    mid = np.where(np.isfinite(lim).all(axis=1), lim.mean(axis=1), 0.0)
    span = np.where(np.isfinite(lim).all(axis=1), lim[:, 1] - lim[:, 0], 2 * np.pi)
    return mid, np.minimum(0.3, 0.2 * span)


def _fmt(v):
    return "[" + ", ".join(repr(x) for x in _round(v)) + "]"


def _inertia(robot, mid):
    return np.diag(np.asarray(robot.mass_matrix(mid), float))


def _nnmpc_bound(robot, mid):
    """|G_j| + M_jj A_MAX at the centre (within the effort limits): an input box the predictor's
    data covers, instead of effort limits that can be hundreds of times a light joint's needs."""
    G = np.abs(np.asarray(robot.gravity(mid), float).ravel())
    return np.minimum(G + _inertia(robot, mid) * A_MAX, robot.effort_limits)


def _controller_block(token, robot, mid):
    M = _inertia(robot, mid)
    if token in ("pid", "pid-tuned"):
        kp, kd = M * WN**2, 2 * M * WN
        if token == "pid":
            return (f'[controllers.pid]\nkind = "pid"\n# parallel PID, starting gains from M_jj at the centre '
                    f"(wn = {WN:g} rad/s, no gravity compensation): tune them for your robot\n"
                    f"gains = {{kp = {_fmt(kp)}, ki = {_fmt(kp * WN / 10)}, kd = {_fmt(kd)}}}\n")
        return (f'[controllers.pid-tuned]\nkind = "pid"\n# gains found by PSO on the nominal RMSE (one kp, ki, kd '
                f"per joint within the bounds)\n[controllers.pid-tuned.tune]\noptimizer = \"pso\"\npopulation = 10\n"
                f"iterations = 5\nbounds = {{kp = {[[0.0, float(f'{4 * k:.3g}')] for k in kp]}, "
                f"kd = {[[0.0, float(f'{4 * k:.3g}')] for k in kd]}}}\n")
    if token in ("ctc", "fctc"):
        extra = "\n# plus a Mamdani correction gu * fis(ge e, gde de) (Table 4.4's rules)" if token == "fctc" else ""
        return (f'[controllers.{token}]\nkind = "{token}"{extra}\n# computed torque on the nominal model: '
                f"error poles at -{WN:g} rad/s (kp = wn^2, kv = 2 wn)\ngains = {{kp = {WN**2:g}, kv = {2 * WN:g}}}\n")
    solver = token.split("-", 1)[1]
    budget = ("\n# the metaheuristic's budget per solve (the thesis's P_s = 8, s_max = 10)\n"
              f"[controllers.{token}.budget]\npopulation = 8\niterations = 10\n") if solver in ("aoa", "pso", "tlbo") else ""
    box = _nnmpc_bound(robot, mid)
    return (f'[controllers.{token}]\nkind = "nnmpc"\nsolver = "{solver}"\n# input box |u_j| <= |G_j| + M_jj * '
            f"{A_MAX:g} rad/s^2 at the centre (the effort limits are far beyond what the data covers)\n"
            f"u_max = {_fmt(box)}\n# horizons and weights: thesis section 2.4.3's\n"
            f"[controllers.{token}.mpc]\nN2 = 4\nNu = 1\nR = 4e-4\n{budget}")


def _predictor_block(robot, mid, amp):
    M = _inertia(robot, mid)
    return ("# the NARX predictor of the NNMPC controllers: data set and networks together are its cache key;\n"
            f"# excitation scaled to the joints' inertias (PD at wn = {WN:g} rad/s, APRBS of M_jj * {A_MAX / 2:g} rad/s^2)\n"
            f"[predictor.data]\nruns = 8\nduration = 20.0\nseed = 0\nq_low = {_fmt(mid - 1.5 * amp)}\n"
            f"q_high = {_fmt(mid + 1.5 * amp)}\nu_amplitude = {_fmt(M * A_MAX / 2)}\nkp = {_fmt(M * WN**2)}\n"
            f"kd = {_fmt(2 * M * WN)}\n\n[predictor.network]\nhidden = 10\nmethod = \"lm\"\nepochs = 40\nseed = 0\n")


def template(robot_name: str, controllers=("pid", "ctc", "nnmpc-aoa", "nnmpc-ipopt"), runs: int = 8) -> str:
    """The spec text (TOML with comments) of a comparison of ``controllers`` on ``robot_name``."""
    from symctl.robots import load_robot

    from .spec import Study

    tokens = list(dict.fromkeys(controllers))
    for t in tokens:
        if t not in CONTROLLER_CHOICES:
            raise InputError("--controllers", t, f"controller names from {list(CONTROLLER_CHOICES)}")
    if not tokens:
        raise InputError("--controllers", tokens, "at least one controller")
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise InputError("--runs", runs, "a positive number of runs")
    robot = load_robot(robot_name)
    mid, amp = _centre(robot)
    head = (f"# symctl study spec: {', '.join(tokens)} on '{robot.name}' ({robot.nq} joints)\n"
            "# run:  symctl study run THIS.toml --out results/NAME    (show: symctl study show THIS.toml)\n"
            "# every key is documented in docs/study_specs.md; unknown keys are errors\n\n"
            f'name = "{robot.name}: {" vs ".join(tokens)}"\nTs = 0.01\nruns = {runs}\nseed = 0\n'
            '# table columns; the first ranks the controllers and is the one tested\n'
            'metrics = ["rmse", "mae", "max_abs", "energy"]\nci = "t"\n\n'
            f'[robot]\nname = "{robot_name}"\n\n')
    ref = ("# 4 s sinusoid around the middle of every joint's range (joint space; task-space kinds\n"
           "# circle / spiral / square go through IK: see docs/study_specs.md)\n[references.sine]\n"
           f'kind = "sinusoid"\namplitude = {_fmt(amp)}\nfrequency = 0.25\nduration = 4.0\noffset = {_fmt(mid)}\n\n')
    scen = ("# run r of every controller sees the same draws (common random numbers)\n[scenarios]\nnominal = []\n\n"
            '[[scenarios.noise]]\ntype = "noise"\nvariance = 1e-6   # rad^2 (1 mrad standard deviation)\n\n')
    body = "\n".join(_controller_block(t, robot, mid) for t in tokens)
    pred = _predictor_block(robot, mid, amp) if any(t.startswith("nnmpc") for t in tokens) else ""
    text = head + ref + scen + body + ("\n" + pred if pred else "")
    Study.from_toml_text(text, "template")  # what init prints always parses
    return text
