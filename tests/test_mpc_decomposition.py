"""Per-joint NNMPC decomposition (thesis 2.4.3, D = N_u): one problem per joint, others held at u(k-1)."""

import numpy as np
import pytest
from helpers import robot
from helpers import random_predictor

from symctl import errors
from symctl.mpc.problem import MPCProblem, MPCSettings
from symctl.mpc.solvers import GradientSolver, MetaheuristicSolver
from symctl.control.nnmpc import NNMPC
from symctl.sim import simulate
from symctl.traj import multi_step

LIM = np.array([15.0, 7.0])


def _setup(Nu=1, seed=0, B=3, **kw):
    pred = random_predictor(seed)
    s = MPCSettings(Nu=Nu, decomposition="per-joint", R=(4e-4, 2e-3), Q=(1.0, 3.0), **kw)
    probs = [MPCProblem(pred, s, u_min=-LIM, u_max=LIM, joint=j) for j in range(2)]
    rng = np.random.default_rng(seed + 10)
    uh, yh, ref = rng.normal(size=(B, 2, 2)), rng.normal(size=(B, 2, 2)), rng.normal(size=(s.N2, 2))
    return pred, s, probs, uh, yh, ref, probs[0].pack(uh, yh, ref)


@pytest.mark.parametrize("joint", [0, 1])
@pytest.mark.parametrize("Nu", [1, 2])
def test_per_joint_cost_is_own_error_with_the_other_input_held(joint, Nu):
    """Reference: an independent rollout with joint `joint`'s moves from x and the other input at u(k-1)."""
    pred, s, probs, uh, yh, ref, p = _setup(Nu)
    prob = probs[joint]
    X = np.random.default_rng(5).uniform(-5, 5, (3, 6, prob.D))
    U = np.repeat(uh[:, None, None, :, 0], 6, axis=1).repeat(s.N2, axis=2)  # (B, P, N2, n) held at u(k-1)
    for i in range(s.N2):
        U[:, :, i, joint] = X[:, :, min(i, Nu - 1)]
    Y = pred.rollout(uh[:, None].repeat(6, 1), yh[:, None].repeat(6, 1), U)
    Q, R = np.array([1.0, 3.0])[joint], np.array([4e-4, 2e-3])[joint]
    du = np.diff(np.concatenate([uh[:, None, joint, :1].repeat(6, 1), X], axis=-1), axis=-1)
    expect = Q * np.sum((ref[None, None, :, joint] - Y[..., joint]) ** 2, axis=-1) + R * np.sum(du**2, axis=-1)
    assert np.allclose(prob.cost_batch(X, p), expect, rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("joint", [0, 1])
def test_per_joint_casadi_cost_equals_numpy_twin(joint):
    _, _, probs, _, _, _, p = _setup(Nu=2, du_max=1.5)
    prob = probs[joint]
    X = np.random.default_rng(6).uniform(-5, 5, (3, 4, prob.D))
    f = prob.cost_function()
    Jc = np.array([[float(f(X[m, k], p[m])) for k in range(4)] for m in range(3)])
    assert np.abs(prob.cost_batch(X, p) - Jc).max() <= 1e-12 * max(1.0, np.abs(Jc).max())


def test_per_joint_box_is_the_joints_own_bounds():
    _, _, probs, _, _, _, p = _setup(Nu=2)
    lo, hi = probs[1].box(p)
    assert lo.shape == (3, 2) and np.all(lo == -7.0) and np.all(hi == 7.0)


@pytest.mark.parametrize("joint", [0, 1])
def test_ipopt_per_joint_polishes_the_grid_optimum(joint):
    """Started at the best of a 2001-point grid (the random net is multimodal), IPOPT on the same
    CasADi graph must reach a stationary point no worse than the grid and with zero gradient."""
    _, _, probs, _, _, _, p = _setup()
    prob = probs[joint]
    lo, hi = prob.box(p)
    Xg = lo[:, None] + np.linspace(0, 1, 2001)[None, :, None] * (hi - lo)[:, None]
    Jg = prob.cost_batch(Xg, p)
    x0 = Xg[np.arange(3), np.argmin(Jg, axis=1)]
    rep = GradientSolver("ipopt").solve(prob, p, x0)
    h = 1e-6
    g = (prob.cost_batch(rep.x[:, None] + h, p) - prob.cost_batch(rep.x[:, None] - h, p))[:, 0] / (2 * h)
    interior = (rep.x[:, 0] > lo[:, 0] + 1e-6) & (rep.x[:, 0] < hi[:, 0] - 1e-6)
    assert np.all(rep.J <= Jg.min(axis=1) + 1e-9) and np.all(np.abs(g[interior]) < 1e-4)


def test_bad_decomposition_and_joint_are_named():
    pred = random_predictor()
    with pytest.raises(errors.InputError) as raised:
        MPCProblem(pred, MPCSettings(decomposition="split"), u_min=-LIM, u_max=LIM)
    assert raised.value.field == "MPCSettings.decomposition"
    assert raised.value.value == "split"
    with pytest.raises(errors.InputError) as raised:
        MPCProblem(pred, MPCSettings(), u_min=-LIM, u_max=LIM, joint=2)
    assert raised.value.field == "MPCProblem.joint"
    assert raised.value.value == 2


@pytest.mark.parametrize("solver", ["pso", "ipopt"])
def test_per_joint_closed_loop_applies_each_problems_first_move(solver):
    r = robot("planar2dof")
    ref = multi_step([[0.2, 0.1]], [0.2], 0.01)
    kw = {"seed": 0} if solver == "pso" else {}
    c = NNMPC(random_predictor(3), MPCSettings(decomposition="per-joint"), solver, u_min=-LIM, u_max=LIM,
              log=True, **kw)
    res = simulate(r, c, ref, runs=2, q0=[0.0, 0.0])
    L = c.problem_log()
    k = 7
    # replaying joint 1's logged problem alone must give the same cost as logged
    J1 = c.problems[1].cost_batch(L["x"][k][:, None, 1:2], L["p"][k])[:, 0]
    assert (L["x"].shape == (20, 2, 2) and L["J"].shape == (20, 2, 2) and np.allclose(res.u_cmd[:, k], L["x"][k])
            and np.allclose(J1, L["J"][k][:, 1], rtol=1e-10) and c.describe()["decomposition"] == "per-joint")


def test_per_joint_metaheuristic_draws_are_deterministic():
    _, _, probs, _, _, _, p = _setup()
    a = [MetaheuristicSolver("aoa", seed=4, compiled=False).solve(pr, p).x for pr in probs]
    b = [MetaheuristicSolver("aoa", seed=4, compiled=False).solve(pr, p).x for pr in probs]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_guarded_and_unguarded_cost_graphs_agree_and_the_guarded_gradient_is_finite_when_saturated():
    """The compiled AOA evaluates the unguarded graph, IPOPT the guarded one: same values; a
    neuron driven far into saturation (z << -709) gives NaN derivatives only without the guard."""
    import casadi as ca

    pred = random_predictor(5)
    prob = MPCProblem(pred, MPCSettings(), u_min=-LIM, u_max=LIM)
    rng = np.random.default_rng(3)
    p = prob.pack(rng.normal(size=(2, 2, 2)), rng.normal(size=(2, 2, 2)), rng.normal(size=(4, 2)))
    X = rng.uniform(-7, 7, (2, 5, 2))
    fg, fu = prob.cost_function(), prob.cost_function(guarded=False)
    same = all(abs(float(fg(X[m, k], p[m])) - float(fu(X[m, k], p[m]))) <= 1e-12 * max(1.0, abs(float(fg(X[m, k], p[m]))))
               for m in range(2) for k in range(5))
    x = ca.SX.sym("x", 2)
    big = np.array([1e5, -1e5])  # far outside the torque box: saturates neurons
    grads = [np.asarray(ca.Function("g", [x], [ca.gradient(f(x, p[0]), x)])(big)) for f in (fg, fu)]
    assert same and np.all(np.isfinite(grads[0])) and not np.all(np.isfinite(grads[1]))


def _box_by_definition(prob, uh, Nu, du_max):
    """The box written out entry by entry: decision entry i * m + k is joint joints[k]'s move i,
    inside [u_min, u_max]; the first move also within du_max (if finite) of u(k-1); an empty
    interval collapses onto its lower end."""
    B, joints = uh.shape[0], prob.joints
    lo, hi = np.empty((B, Nu * len(joints))), np.empty((B, Nu * len(joints)))
    for b in range(B):
        for i in range(Nu):
            for k, j in enumerate(joints):
                low, high = -LIM[j], LIM[j]
                if i == 0 and np.isfinite(du_max[j]):
                    low, high = max(low, uh[b, j, 0] - du_max[j]), min(high, uh[b, j, 0] + du_max[j])
                lo[b, i * len(joints) + k], hi[b, i * len(joints) + k] = low, max(high, low)
    return lo, hi


@pytest.mark.parametrize("joint", [None, 0, 1])
@pytest.mark.parametrize("du_max", [(np.inf, np.inf), (1.5, np.inf), (np.inf, 0.4), (0.2, 0.05)])
@pytest.mark.parametrize("Nu", [1, 3])
def test_the_box_equals_its_definition_entry_by_entry(joint, du_max, Nu):
    pred = random_predictor(3)
    s = MPCSettings(Nu=Nu, N2=max(Nu, 2), du_max=du_max,
                    decomposition="coupled" if joint is None else "per-joint")
    prob = MPCProblem(pred, s, u_min=-LIM, u_max=LIM, joint=joint)
    rng = np.random.default_rng(11)
    uh = rng.normal(scale=8.0, size=(5, 2, 2))  # some previous inputs outside the bounds: boxes collapse
    p = prob.pack(uh, rng.normal(size=(5, 2, 2)), np.zeros((prob.Nh, 2)))
    lo, hi = prob.box(p)
    elo, ehi = _box_by_definition(prob, uh, Nu, np.array(du_max, float))
    assert np.array_equal(lo, elo) and np.array_equal(hi, ehi)
