"""NARX predictor, training, export, NNMPC problem and solvers."""

import numpy as np
import pytest
from helpers import random_predictor, robot

from symctl import errors
from symctl.mpc.problem import MPCProblem, MPCSettings
from symctl.mpc.solvers import GradientSolver, MetaheuristicSolver
from symctl.control.nnmpc import NNMPC, overshoot_bounds
from symctl.nn import NARXPredictor, build_regressors, generate_dataset, h_step_metrics, train_predictor
from symctl.sim import simulate
from symctl.study.solver_compare import compare_solvers
from symctl.traj import multi_step

# the tests that train or call torch share one xdist worker, so only that worker imports torch
pytestmark = pytest.mark.xdist_group("torch")


@pytest.fixture(scope="module")
def dataset():
    return generate_dataset(robot("planar2dof"), 0.01, 8.0, 5, seed=0, q_low=[-0.8, -1.2], q_high=[1.6, 1.6])


@pytest.fixture(scope="module")
def trained(dataset):
    return train_predictor(dataset, hidden=10, method="lm", epochs=15, patience=5, seed=0)


def test_regressor_order_is_eq_2_25():
    u = np.arange(10.0).reshape(5, 2)
    y = 100 + np.arange(10.0).reshape(5, 2)
    chi, t = build_regressors(u, y, 1, 1)
    # chi(1) = [tau1(1), tau1(0), tau2(1), tau2(0), q1(1), q1(0), q2(1), q2(0)], target y(2)
    assert chi[0].tolist() == [2, 0, 3, 1, 102, 100, 103, 101] and t[0].tolist() == [104, 105]


def test_dataset_is_split_by_runs_and_inside_limits(dataset):
    lim = robot("planar2dof").effort_limits
    assert dataset.meta["split_runs"] == [3, 1, 1] and np.all(np.abs(dataset.train_u) <= lim + 1e-12)


def test_lm_training_reduces_validation_error(trained):
    h = trained.history[0]
    assert h[-1][2] < 0.05 * h[0][2]


def test_casadi_export_reproduces_torch_forward_pass(trained, dataset):
    import torch

    net = trained.predictor.nets[0]
    X, _ = build_regressors(dataset.test_u[0], dataset.test_y[0], 1, 1)
    Xt = torch.as_tensor((X - net.x_mean) / net.x_std)
    with torch.no_grad():
        h = torch.sigmoid(Xt @ torch.as_tensor(net.W1).T + torch.as_tensor(net.b1))
        ref = (h @ torch.as_tensor(net.W2).T + torch.as_tensor(net.b2)).numpy() * net.y_std + net.y_mean
    f = trained.predictor.casadi_step("SX")
    ours = np.array(f.map(len(X))(X.T)).T[:, 0:1]
    assert np.abs(ours - ref).max() < 1e-10


def test_stacked_batch_prediction_equals_per_network_path():
    pred = random_predictor()
    chi = np.random.default_rng(1).normal(size=(50, 8))
    assert np.abs(pred.predict(chi) - pred.predict_nets(chi)).max() < 1e-12


def test_save_load_roundtrip_and_shape_validation(tmp_path):
    pred = random_predictor()
    back = NARXPredictor.load(pred.save(tmp_path / "w.npz"))
    chi = np.ones((3, 8))
    assert np.array_equal(back.predict(chi), pred.predict(chi))
    z = dict(np.load(tmp_path / "w.npz", allow_pickle=False))
    z["net0_W2"] = z["net0_W2"][:, :-1]
    np.savez(tmp_path / "bad.npz", **z)
    with pytest.raises(errors.FileFormatError, match="bad.npz.*W2"):
        NARXPredictor.load(tmp_path / "bad.npz")


def test_network_input_size_must_match_n_u_n_y():
    pred = random_predictor()
    with pytest.raises(errors.ShapeError) as raised:
        NARXPredictor(pred.nets, 2, 2, 1, 0.01)
    assert raised.value.field == "network 0 input size"
    assert raised.value.value == 8


def test_h_step_metrics_one_step_equals_direct_prediction(trained, dataset):
    m = h_step_metrics(trained.predictor, dataset.test_u, dataset.test_y, horizons=(1, 4))
    X, T = build_regressors(dataset.test_u[0], dataset.test_y[0], 1, 1)
    e = T[1:-3] - trained.predictor.predict(X[1:-3])  # same start samples k = 2 .. K-5 as h_step_metrics
    assert np.allclose(m[1]["rmse"], np.sqrt(np.mean(e**2, axis=0)), rtol=1e-10) and np.all(m[4]["rmse"] > m[1]["rmse"])


def _problem(eps=0.0, Nu=1, du_max=np.inf):
    lim = robot("planar2dof").effort_limits
    return MPCProblem(random_predictor(), MPCSettings(Nu=Nu, eps=eps, du_max=du_max), u_min=-lim, u_max=lim)


def _params(prob, B=4, seed=2):
    rng = np.random.default_rng(seed)
    lo = np.full((prob.settings.N2, 2), -0.1)
    return prob.pack(rng.normal(size=(B, 2, 2)), rng.normal(size=(B, 2, 2)), rng.normal(size=(prob.settings.N2, 2)),
                     lo, -lo)


@pytest.mark.parametrize("eps, Nu, du_max", [(0.0, 1, np.inf), (100.0, 1, np.inf), (10.0, 3, 2.0), ((0.0, 50.0), 2, np.inf)])
def test_numpy_cost_equals_casadi_cost(eps, Nu, du_max):
    prob = _problem(eps, Nu, du_max)
    p = _params(prob)
    X = np.random.default_rng(3).uniform(-6, 6, (4, 7, prob.D))
    f = prob.cost_function()
    Jc = np.array([[float(f(X[m, j], p[m])) for j in range(7)] for m in range(4)])
    assert np.abs(prob.cost_batch(X, p) - Jc).max() <= 1e-12 * max(1.0, np.abs(Jc).max())


def test_ipopt_reaches_the_dense_grid_optimum():
    prob = _problem()
    p = _params(prob, B=3)
    lo, hi = prob.box(p)
    g = np.linspace(0, 1, 201)
    mesh = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    Xg = lo[:, None] + mesh[None] * (hi - lo)[:, None]
    Jg = prob.cost_batch(Xg, p).min(axis=1)
    rep = GradientSolver("ipopt").solve(prob, p)
    assert np.all(rep.J <= Jg + 1e-9)


def test_metaheuristic_solutions_respect_the_box_and_first_move_limit():
    prob = _problem(du_max=1.0)
    p = _params(prob, B=5)
    # numpy AOA (the compiled one reproduces it exactly: test_compiled_aoa_reproduces_the_numpy_aoa_exactly)
    rep = MetaheuristicSolver("aoa", seed=0, compiled=False).solve(prob, p)
    u_prev = prob.unpack(p)[0][..., 0]
    assert np.all(np.abs(rep.x - u_prev) <= 1.0 + 1e-12) and np.allclose(rep.J, prob.cost_batch(rep.x[:, None], p)[:, 0])


def test_failed_gradient_solve_is_recorded_with_fallback():
    prob = _problem()
    p = _params(prob, B=2)
    rep = GradientSolver("ipopt", max_iter=1).solve(prob, p)
    assert all(("fallback" in s) or s == "ok" for s in rep.status) and any("fallback" in s for s in rep.status)


@pytest.mark.parametrize("kw, field", [({"N1": 5}, "N1"), ({"Nu": 5}, "Nu"), ({"R": -1.0}, "R"), ({"N2": 0}, "N2")])
def test_bad_horizons_and_weights(kw, field):
    with pytest.raises(errors.InputError, match=field):
        MPCProblem(random_predictor(), MPCSettings(**kw), u_min=[-1, -1], u_max=[1, 1])


def test_overshoot_bounds_of_a_multi_step_reference():
    ref = multi_step([[1.0], [0.5]], [0.1, 0.1], 0.05)
    lo, hi = overshoot_bounds(ref, 1.0, q0=[0.0])
    assert hi[0, 0] == 1.01
    assert lo[0, 0] == -np.inf
    assert lo[-1, 0] == 0.495
    assert hi[-1, 0] == np.inf


def test_overshoot_bounds_as_a_percentage_of_the_set_point():
    # 1.0 -> 0.5: 1 % of the set-point 0.5 is 0.005 (1 % of the step would be 0.005 too), 0 -> 1.0: 0.01;
    # a move to 2.0 from 1.5: 1 % of the set-point is 0.02, of the step 0.005
    ref = multi_step([[1.0], [0.5], [2.0], [1.5]], [0.1, 0.1, 0.1, 0.1], 0.05)
    lo, hi = overshoot_bounds(ref, 1.0, q0=[0.0], of="setpoint")
    step = overshoot_bounds(ref, 1.0, q0=[0.0])
    assert hi[0, 0] == 1.01
    assert lo[2, 0] == 0.495
    assert hi[4, 0] == pytest.approx(2.02)
    assert step[1][4, 0] == pytest.approx(2.015)
    assert lo[-1, 0] == pytest.approx(1.485)


def test_a_set_point_of_zero_leaves_no_overshoot_margin():
    ref = multi_step([[1.0], [0.0]], [0.1, 0.1], 0.05)
    lo, _ = overshoot_bounds(ref, 1.0, q0=[0.0], of="setpoint")
    assert lo[-1, 0] == 0.0


def test_an_unknown_overshoot_basis_is_named():
    with pytest.raises(errors.InputError) as exc:
        overshoot_bounds(multi_step([[1.0]], [0.1], 0.05), 1.0, of="range")
    assert exc.value.field == "overshoot_bounds.of"
    assert exc.value.value == "range"


def test_nnmpc_closed_loop_logs_replayable_problems(trained):
    r = robot("planar2dof")
    ref = multi_step([[0.2, 0.1]], [0.3], 0.01)
    lim = r.effort_limits
    c = NNMPC(trained.predictor, MPCSettings(), "pso", u_min=-lim, u_max=lim, log=True, seed=0)
    res = simulate(r, c, ref, runs=2, q0=[0.0, 0.0])
    L = c.problem_log()
    rep = MetaheuristicSolver("pso").solve(c.problem, L["p"][3], L["x0"][3])
    cmp = compare_solvers(c.problem, L["p"][::10, 0], L["x0"][::10, 0], solvers=("pso", "ipopt"), multistart=2, grid=21)
    assert (L["p"].shape == (30, 2, c.problem.n_p) and np.allclose(res.u_cmd[:, 3], L["x"][3])
            and rep.x.shape == (2, 2) and [row["solver"] for row in cmp.rows] == ["NNMPC-PSO", "NNMPC-IPOPT"]
            and all(row["median_gap"] >= -1e-9 for row in cmp.rows))


def test_compiled_aoa_reproduces_the_numpy_aoa_exactly():
    from symctl.codegen.native import BatchFunction
    from symctl.optim import minimize_many
    from symctl.optim import AOA
    from symctl.optim.aoa_compiled import aoa_solve_function, pack_draws

    prob = _problem()
    p = _params(prob, B=3)
    lo, hi = prob.box(p)
    # (P, s_max) = (5, 4): the generated C, hence gcc's time (~1.5 s here), grows with P s_max
    ref = minimize_many(lambda X: prob.cost_batch(X, p), lo, hi, problems=3, method="aoa", population=5,
                        iterations=4, seed=11)
    # the unguarded cost at -O3, as MetaheuristicSolver compiles it: one library for both tests
    f = BatchFunction(aoa_solve_function(prob.cost_function(guarded=False), 5, 4, AOA()), 3, "native", flags=("-O3",))
    x, J = f(p, lo, hi, pack_draws(np.random.default_rng(11), 3, 5, prob.D, 4))
    assert np.abs(x - ref.x).max() < 1e-10 and np.abs(J.ravel() - ref.fun).max() < 1e-10


def test_fast_draws_have_the_documented_layout():
    from symctl.optim.aoa_compiled import n_random, pack_draws_fast

    R = pack_draws_fast(np.random.default_rng(0), 4, 5, 2, 3)
    it = R[:, 4 * 10:].reshape(4, 3, -1)
    onehot = it[:, :, 20:45].reshape(4, 3, 5, 5)  # (run, iteration, column j, row i)
    assert R.shape == (4, n_random(5, 2, 3)) and np.all(onehot.sum(axis=-1) == 1) \
        and np.all(np.einsum("msjj->msj", onehot) == 0)


@pytest.mark.parametrize("method, epochs", [("adam", 60), ("lbfgs", 8)])  # an L-BFGS epoch is ~20 inner steps
def test_adam_and_lbfgs_also_train(dataset, method, epochs):
    tr = train_predictor(dataset, hidden=6, method=method, epochs=epochs, patience=60, seed=0, per_output=False,
                         lr=0.05)
    h = tr.history[0]
    assert len(tr.predictor.nets) == 1 and tr.predictor.nets[0].outputs == (0, 1) and h[-1][2] < 0.5 * h[0][2]


def test_mx_and_sx_exports_agree():
    pred = random_predictor(3)
    chi = np.random.default_rng(0).normal(size=8)
    assert np.abs(np.array(pred.casadi_step("MX")(chi)) - np.array(pred.casadi_step("SX")(chi))).max() < 1e-14


def test_nnmpc_with_a_predictor_of_another_plant_is_rejected():
    r = robot("mico4dof")
    ref = multi_step([[0.1] * 4], [0.1], 0.01)
    c = NNMPC(random_predictor(), MPCSettings(), "pso", u_min=[-1, -1], u_max=[1, 1])
    with pytest.raises(errors.ShapeError) as raised:
        simulate(r, c, ref)
    assert raised.value.field == "controller"
    assert raised.value.value == "2 joints"


# -- terminal constraint (eq. 3.34) and prescribed performance (section 4.2) -------------------

def test_terminal_penalty_adds_the_error_beyond_the_horizon():
    pred = random_predictor()
    lim = [15.0, 7.0]
    base = MPCProblem(pred, MPCSettings(N2=5), u_min=[-v for v in lim], u_max=lim)
    term = MPCProblem(pred, MPCSettings(N2=5, Ns=2, nu=3.0), u_min=[-v for v in lim], u_max=lim)
    rng = np.random.default_rng(0)
    uh, yh, ref = rng.normal(size=(2, 2, 2)), rng.normal(size=(2, 2, 2)), rng.normal(size=(7, 2))
    X = rng.uniform(-3, 3, (2, 4, 2))
    pb, pt = base.pack(uh, yh, ref[:5]), term.pack(uh, yh, ref)
    # independent rollout: the terminal terms are nu * |ref - y_hat|^2 at i = 6, 7 with u held
    Y = pred.rollout(uh[:, None].repeat(4, 1), yh[:, None].repeat(4, 1), np.repeat(X[:, :, None], 7, axis=2))
    extra = 3.0 * np.sum((ref[None, None, 5:] - Y[:, :, 5:]) ** 2, axis=(-1, -2))
    f = term.cost_function()
    Jc = np.array([[float(f(X[m, j], pt[m])) for j in range(4)] for m in range(2)])
    assert np.allclose(term.cost_batch(X, pt) - base.cost_batch(X, pb), extra, rtol=1e-12, atol=1e-12) \
        and np.allclose(Jc, term.cost_batch(X, pt), rtol=1e-12)


def test_prescribed_cost_uses_atanh_of_the_normalised_error():
    from symctl.control.ppf import transformed_error

    pred = random_predictor()
    prob = MPCProblem(pred, MPCSettings(N2=2, prescribed=True, R=0.0), u_min=[-15, -7], u_max=[15, 7])
    rng = np.random.default_rng(1)
    uh, yh = rng.normal(size=(1, 2, 2)), rng.normal(size=(1, 2, 2))
    X = rng.uniform(-1, 1, (1, 1, 2))
    Y = pred.rollout(uh[:, None], yh[:, None], np.repeat(X[:, :, None], 2, axis=2))
    ref = Y[0, 0] + 0.01  # errors of 0.01 rad at both predicted samples
    eta = np.full((2, 2), 0.5)
    J = prob.cost_batch(X, prob.pack(uh, yh, ref, eta=eta))
    expect = np.sum(transformed_error(ref[None] - Y[0], eta[None]) ** 2, axis=(-1, -2))
    f = prob.cost_function()
    Jc = float(f(X[0, 0], prob.pack(uh, yh, ref, eta=eta)[0]))
    assert np.allclose(J[0], expect, rtol=1e-12) and abs(Jc - J[0, 0]) < 1e-12


def test_funnel_boundary_is_penalised_not_nan():
    pred = random_predictor()
    prob = MPCProblem(pred, MPCSettings(N2=2, prescribed=True), u_min=[-15, -7], u_max=[15, 7])
    rng = np.random.default_rng(2)
    p = prob.pack(rng.normal(size=(1, 2, 2)), rng.normal(size=(1, 2, 2)), np.full((2, 2), 100.0), eta=np.full((2, 2), 0.1))
    J = prob.cost_batch(rng.uniform(-1, 1, (1, 5, 2)), p)
    assert np.all(np.isfinite(J)) and np.all(J > 1e6)


def test_ppf_transform_round_trip_and_validation():
    from symctl.control.ppf import PPF, THESIS_4_10, inverse_transform, transformed_error

    eta = THESIS_4_10(np.array([0.0, 1.0, 10.0]))
    e = 0.9 * eta * np.array([1, -1, 0.5, -0.2])
    assert np.allclose(inverse_transform(transformed_error(e, eta), eta), e, rtol=1e-13)
    assert np.allclose(THESIS_4_10(0.0), [1.1, 1.15, 1.4, 1.15]) and np.allclose(THESIS_4_10(1e6), [0.1, 0.15, 0.2, 0.15])
    for kw, field in [({"eta0": (0.1,), "eta_inf": (0.2,), "gamma": (1.0,)}, "eta0"),
                      ({"eta0": (1.0,), "eta_inf": (0.2,), "gamma": (0.0,)}, "gamma")]:
        with pytest.raises(errors.InputError, match=field):
            PPF(**kw)


def test_initial_error_outside_the_funnel_names_the_joint(trained):
    from symctl.control.ppf import PPF

    r = robot("planar2dof")
    ref = multi_step([[0.5, 0.0]], [0.1], 0.01)
    c = NNMPC(trained.predictor, MPCSettings(prescribed=True), "pso", u_min=-r.effort_limits, u_max=r.effort_limits,
              ppf=PPF((0.4, 1.0), (0.05, 0.1), (1.0, 1.0)))
    with pytest.raises(errors.InputError) as raised:
        simulate(r, c, ref, q0=[0.0, 0.0])
    assert raised.value.field == "initial error of joint 1 (run 0)"
    assert raised.value.value == 0.5


@pytest.mark.parametrize("I,H,O", [(8, 10, 1), (3, 4, 2), (5, 7, 3)])
def test_lm_residual_jacobian_equals_torch_autograd(I, H, O):
    """The closed-form LM Jacobian against torch autograd, one reverse pass per residual (the reference;
    plain autograd, since torch.func would import torch._dynamo, ~1.5 s)."""
    torch = pytest.importorskip("torch")

    from symctl.nn.train import residual_jacobian

    g = torch.Generator().manual_seed(I * 100 + H * 10 + O)
    W1, b1, W2, b2 = (torch.randn(*s, generator=g, dtype=torch.float64) for s in ((H, I), (H,), (O, H), (O,)))
    X = torch.randn(23, I, generator=g, dtype=torch.float64)
    T = torch.randn(23, O, generator=g, dtype=torch.float64)
    theta = torch.cat([W1.reshape(-1), b1, W2.reshape(-1), b2])

    def resid(th):
        w1, c1, w2, c2 = torch.split(th, [H * I, H, O * H, O])
        return (torch.sigmoid(X @ w1.reshape(H, I).T + c1) @ w2.reshape(O, H).T + c2 - T).reshape(-1)

    th = theta.clone().requires_grad_(True)
    r = resid(th)
    ref = torch.stack([torch.autograd.grad(r[i], th, retain_graph=True)[0] for i in range(r.numel())])
    assert torch.max(torch.abs(residual_jacobian(W1, b1, W2, b2, X) - ref)).item() < 1e-13


@pytest.mark.parametrize("kw, field", [({"compiled": True}, "compiled"), ({"backend": "native", "cost": "native"},
                                                                          "backend")])
def test_the_literal_algorithm_1_aoa_refuses_the_compiled_and_c_solvers(kw, field):
    from symctl.mpc.solvers import MetaheuristicSolver

    with pytest.raises(errors.InputError) as exc:
        MetaheuristicSolver("aoa", options={"density_updates": 2}, **kw)
    assert exc.value.field == field


def test_the_literal_algorithm_1_aoa_runs_on_numpy_under_auto():
    from symctl.mpc.solvers import MetaheuristicSolver

    s = MetaheuristicSolver("aoa", options={"density_updates": 2})
    assert s.compiled == False
    assert s.backend == "numpy"
