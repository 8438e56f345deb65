"""Networks that read a subset of the regressor (issue 12: the thesis's SCARA has a q1 and a q2
network on joints 1-2 and a z network on joint 3, section 2.5.2): the indices, the stacked numpy
path against each network's own pass and the CasADi graph, independence of the other entries,
persistence, training, and the refused layouts."""

import numpy as np
import pytest

from symctl import errors
from symctl.nn import NARXPredictor, regressor_indices
from symctl.nn.narx import MLP

Q12, Z = regressor_indices(3, 1, 1, (0, 1)), regressor_indices(3, 1, 1, (2,))


def _net(rng, inputs, outputs, hidden):
    I = len(inputs)
    return MLP(rng.normal(size=(hidden, I)), rng.normal(size=hidden), rng.normal(size=(1, hidden)), rng.normal(size=1),
               rng.normal(size=I), rng.uniform(0.5, 2, I), rng.normal(size=1), rng.uniform(0.5, 2, 1), outputs=outputs,
               inputs=inputs)


def _scara_like(seed=0):
    rng = np.random.default_rng(seed)
    return NARXPredictor([_net(rng, Q12, (0,), 7), _net(rng, Q12, (1,), 7), _net(rng, Z, (2,), 4)], 3, 1, 1, 0.02)


def test_the_indices_are_the_lags_of_the_joints_in_the_regressor_order():
    """chi = [u1(k), u1(k-1), u2.., u3.., q1(k), q1(k-1), q2.., z..] (eq. 2.25); computed here, in
    the test (the module constants are evaluated at collection, outside any test)."""
    assert regressor_indices(3, 1, 1, (0, 1)) == (0, 1, 2, 3, 6, 7, 8, 9)
    assert regressor_indices(3, 1, 1, [2]) == (4, 5, 10, 11)
    assert regressor_indices(3, 1, 1, (1, 0)) == (0, 1, 2, 3, 6, 7, 8, 9)


def test_the_stacked_prediction_equals_each_networks_pass_and_the_casadi_graph():
    pred = _scara_like()
    chi = np.random.default_rng(1).normal(size=(20, 12))
    f = pred.casadi_step()
    cas = np.array([np.asarray(f(c)).ravel() for c in chi])
    assert float(np.abs(pred.predict(chi) - pred.predict_nets(chi)).max()) < 1e-13
    assert float(np.abs(pred.predict(chi) - cas).max()) < 1e-13


def test_a_network_does_not_see_the_entries_outside_its_inputs():
    pred = _scara_like()
    chi = np.random.default_rng(2).normal(size=(5, 12))
    moved = chi.copy()
    moved[:, list(Z)] += 3.0  # joint 3's entries: the q1 / q2 networks must not change
    a, b = pred.predict(chi), pred.predict(moved)
    assert float(np.abs(a[:, :2] - b[:, :2]).max()) == 0.0
    assert bool(np.all(np.abs(a[:, 2] - b[:, 2]) > 0))


def test_the_input_subsets_survive_save_and_load(tmp_path):
    pred = _scara_like()
    back = NARXPredictor.load(pred.save(tmp_path / "p.npz"))
    chi = np.random.default_rng(3).normal(size=(4, 12))
    assert [n.inputs for n in back.nets] == [Q12, Q12, Z]
    assert np.array_equal(back.predict(chi), pred.predict(chi))


@pytest.mark.xdist_group("torch")
def test_training_with_input_subsets_and_a_hidden_size_per_network():
    from symctl.nn import NARXDataset
    from symctl.nn.train import train_predictor

    rng = np.random.default_rng(4)
    U = rng.uniform(-1, 1, (3, 120, 3))
    Y = np.cumsum(0.05 * U, axis=1)
    ds = NARXDataset(U[:2], Y[:2], U[2:], Y[2:], U[2:], Y[2:], 0.02, {})
    tr = train_predictor(ds, hidden=[7, 7, 4], epochs=3, seed=0, inputs=[Q12, Q12, Z])
    assert [n.inputs for n in tr.predictor.nets] == [Q12, Q12, Z]
    assert [n.n_hidden for n in tr.predictor.nets] == [7, 7, 4]


@pytest.mark.parametrize("kw, err, expected", [
    ({"inputs": (0, 0, 1, 2, 3, 4, 5, 6)}, errors.InputError, "distinct non-negative regressor indices"),
    ({"inputs": (0.0, 1, 2, 3, 4, 5, 6, 7)}, errors.InputError, "regressor indices"),
    ({"inputs": (0, 1)}, errors.ShapeError, "8 indices"),
    ({"inputs": (0, 1, 2, 3, 4, 5, 6, -1)}, errors.InputError, "distinct non-negative regressor indices"),
])
def test_a_bad_input_subset_is_named(kw, err, expected):
    rng = np.random.default_rng(5)
    I = 8
    with pytest.raises(err) as raised:
        MLP(rng.normal(size=(3, I)), np.zeros(3), np.ones((1, 3)), np.zeros(1), np.zeros(I), np.ones(I), np.zeros(1),
            np.ones(1), outputs=(0,), **kw)
    assert raised.value.field == "MLP.inputs"
    assert expected in raised.value.expected


def test_a_subset_beyond_the_regressor_is_named():
    rng = np.random.default_rng(6)
    net = _net(rng, (0, 1, 2, 3, 4, 5, 6, 20), (0,), 3)
    with pytest.raises(errors.ShapeError) as raised:
        NARXPredictor([net, _net(rng, Q12, (1,), 2), _net(rng, Z, (2,), 2)], 3, 1, 1, 0.02)
    assert raised.value.field == "network 0 inputs"
    assert raised.value.value == [0, 1, 2, 3, 4, 5, 6, 20]
    assert "regressor indices below 12" in raised.value.expected


def test_an_input_index_equal_to_the_regressor_size_is_beyond_it():
    rng = np.random.default_rng(7)
    net = _net(rng, (0, 1, 2, 3, 4, 5, 6, 12), (0,), 3)
    with pytest.raises(errors.ShapeError) as raised:
        NARXPredictor([net, _net(rng, Q12, (1,), 2), _net(rng, Z, (2,), 2)], 3, 1, 1, 0.02)
    assert raised.value.field == "network 0 inputs"
    assert raised.value.value == [0, 1, 2, 3, 4, 5, 6, 12]
    assert "regressor indices below 12" in raised.value.expected


def test_a_full_width_network_of_the_wrong_size_is_named():
    rng = np.random.default_rng(8)
    I = 10
    net = MLP(rng.normal(size=(3, I)), np.zeros(3), np.ones((1, 3)), np.zeros(1), np.zeros(I), np.ones(I), np.zeros(1),
              np.ones(1), outputs=(0,))
    with pytest.raises(errors.ShapeError) as exc:
        NARXPredictor([net, _net(rng, Q12, (1,), 2), _net(rng, Z, (2,), 2)], 3, 1, 1, 0.02)
    assert str(exc.value) == "network 0 input size: got 10, expected 12 = n (n_u + 1) + n (n_y + 1) with n = 3, n_u = 1, n_y = 1"


def test_the_mlp_arrays_and_its_default_guarded_graph():
    """arrays() keys carry no prefix by default; casadi(chi) clips the sigmoid's argument by default,
    so its derivative stays finite (0) for a saturated neuron."""
    import casadi as ca

    rng = np.random.default_rng(9)
    net = _net(rng, tuple(range(4)), (0,), 2)
    chi = ca.SX.sym("chi", 4)
    g = ca.Function("g", [chi], [ca.jacobian(net.casadi(chi), chi)])
    big = np.full(4, 1e3) * np.sign(net.W1.sum(0) + 1e-9)
    assert sorted(net.arrays()) == sorted(["W1", "b1", "W2", "b2", "x_mean", "x_std", "y_mean", "y_std"])
    assert bool(np.all(np.isfinite(np.asarray(g(big)))) and np.all(np.isfinite(np.asarray(g(-big)))))


@pytest.mark.xdist_group("torch")
def test_train_predictor_defaults_metadata_seeds_and_options(capsys):
    from symctl.nn import NARXDataset
    from symctl.nn.train import train_mlp, train_predictor

    rng = np.random.default_rng(10)
    U = rng.uniform(-1, 1, (3, 80, 2))
    Y = np.cumsum(0.05 * U, axis=1)
    ds = NARXDataset(U[:1], Y[:1], U[1:2], Y[1:2], U[2:], Y[2:], 0.01, {"made": "here"})
    tr = train_predictor(ds, hidden=3, epochs=2, seed=3, method="adam", lr=0.0)
    quiet = capsys.readouterr().err
    # network 1 is trained with seed 3 + 1 and, at lr = 0, keeps its initial weights
    from symctl.nn.train import _regressors

    X, T = _regressors(ds.train_u, ds.train_y, 1, 1)
    Xv, Tv = _regressors(ds.val_u, ds.val_y, 1, 1)
    w1, _ = train_mlp(X, T[:, [1]], Xv, Tv[:, [1]], 3, "adam", 1, 20, 4, lr=0.0)
    assert tr.predictor.n_u == 1
    assert tr.predictor.n_y == 1
    assert tr.predictor.meta == {"dataset": {"made": "here"}, "seed": 3}
    assert quiet == ""
    assert np.array_equal(tr.predictor.nets[1].W1, w1["W1"])


@pytest.mark.parametrize("joints, shown", [((3,), "[3]"), ((), "[]"), ((-1,), "[-1]"), ((0, 3), "[0, 3]")],
                         ids=["beyond", "none", "negative", "last beyond"])
def test_regressor_indices_of_joints_that_do_not_exist_are_named(joints, shown):
    with pytest.raises(errors.InputError) as exc:
        regressor_indices(3, 1, 1, joints)
    assert str(exc.value) == f"joints: got {shown}, expected joint indices in [0, 2]"


def test_regressor_indices_with_other_lags():
    """n = 2, n_u = 2, n_y = 0: chi = [u1(k), u1(k-1), u1(k-2), u2 x 3, y1(k), y2(k)]."""
    assert regressor_indices(2, 2, 0, (1,)) == (3, 4, 5, 7)
    assert regressor_indices(2, 2, 0, (0, 1)) == (0, 1, 2, 3, 4, 5, 6, 7)


def test_integer_weights_become_floats_and_a_zero_output_scale_is_refused():
    I = 2
    net = MLP([[1, 2], [3, 4]], [0, 0], [[1, 1]], [0], [0, 0], [1, 1], [0], [1], outputs=(0,))
    with pytest.raises(errors.InputError) as exc:
        MLP(np.ones((2, I)), np.zeros(2), np.ones((1, 2)), np.zeros(1), np.zeros(I), np.ones(I), np.zeros(1), np.zeros(1),
            outputs=(0,))
    assert exc.value.field == "MLP.y_std"
    assert exc.value.value == 0.0
    assert net.W1.dtype == np.dtype(float)
    assert net.y_std.dtype == np.dtype(float)


def test_non_finite_weights_name_the_array():
    I = 2
    W1 = np.ones((2, I))
    W1[0, 1] = np.nan
    with pytest.raises(errors.NonFiniteError) as exc:
        MLP(W1, np.zeros(2), np.ones((1, 2)), np.zeros(1), np.zeros(I), np.ones(I), np.zeros(1), np.ones(1), outputs=(0,))
    assert str(exc.value).startswith("MLP.W1: got 'NaN / inf values', expected finite weights")


@pytest.mark.xdist_group("torch")
def test_train_predictor_defaults_to_twenty_hidden_neurons():
    from symctl.nn import NARXDataset
    from symctl.nn.train import train_predictor

    rng = np.random.default_rng(11)
    U = rng.uniform(-1, 1, (3, 60, 1))
    Y = np.cumsum(0.05 * U, axis=1)
    tr = train_predictor(NARXDataset(U[:1], Y[:1], U[1:2], Y[1:2], U[2:], Y[2:], 0.01, {}), epochs=1)
    assert tr.predictor.nets[0].n_hidden == 20


def _tiny_dataset():
    from symctl.nn import NARXDataset

    rng = np.random.default_rng(12)
    U = rng.uniform(-1, 1, (3, 20, 2))
    Y = np.cumsum(0.05 * U, axis=1)
    return NARXDataset(U[:1], Y[:1], U[1:2], Y[1:2], U[2:], Y[2:], 0.01, {})


@pytest.mark.parametrize("kw, err, text", [
    ({"hidden": [3, 3, 3]}, errors.ShapeError, "hidden: got 3, expected one number, or one per network (2)"),
    ({"inputs": [(0, 1)]}, errors.ShapeError, "inputs: got 1, expected None or one tuple of regressor indices per network (2)"),
    ({"inputs": 5}, errors.ShapeError, "inputs: got 5, expected None or one tuple of regressor indices per network (2)"),
    ({"inputs": [(0, 8), (0, 1)]}, errors.InputError, "inputs[0]: got [0, 8], expected regressor indices in [0, 7]"),
    ({"inputs": [(0, 1), (-1, 1)]}, errors.InputError, "inputs[1]: got [-1, 1], expected regressor indices in [0, 7]"),
    ({"inputs": [(), (0, 1)]}, errors.InputError, "inputs[0]: got [], expected regressor indices in [0, 7]"),
], ids=["hidden count", "inputs count", "inputs not a list", "index beyond", "negative index", "empty"])
def test_train_predictor_names_a_bad_network_layout_before_training(kw, err, text):
    from symctl.nn.train import train_predictor

    with pytest.raises(err) as exc:
        train_predictor(_tiny_dataset(), epochs=1, **kw)
    assert str(exc.value) == text


def _mlp_with_scales(x_std, y_std, W1=1.0):
    I = len(x_std)
    return MLP(np.full((2, I), W1), np.zeros(2), np.ones((1, 2)), np.zeros(1), np.zeros(I), x_std, np.zeros(1), y_std,
               outputs=(0,))


@pytest.mark.parametrize("x_std, y_std, field", [
    ([1.0, 5e-324], [1.0], "MLP.x_std"),  # the smallest denormal
    ([1.0, 1e-310], [1.0], "MLP.x_std"),
    ([0.0, 1.0], [1.0], "MLP.x_std"),
    ([1.0, 1.0], [2e-308 / 1e3], "MLP.y_std"),
    ([1.0, -1.0], [1.0], "MLP.x_std"),
])
def test_a_zero_denormal_or_negative_std_is_refused_by_name(x_std, y_std, field):
    with pytest.raises(errors.InputError) as exc:
        _mlp_with_scales(x_std, y_std)
    assert exc.value.field == field


def test_a_normal_std_whose_folded_weights_overflow_is_refused():
    with pytest.raises(errors.InputError) as exc:
        _mlp_with_scales([1.0, 1e-300], [1.0], W1=1e10)
    assert exc.value.field == "MLP.x_std"
    assert exc.value.value == 1e-300


def test_the_smallest_normal_std_is_accepted():
    tiny = float(np.finfo(float).tiny)
    assert _mlp_with_scales([1.0, tiny], [1.0], W1=1e-10).x_std[1] == tiny


def test_a_predictor_file_with_a_denormal_std_is_refused_at_load(tmp_path):
    pred = NARXPredictor([_mlp_with_scales([1.0] * 4, [1.0])], 1, 1, 1, 0.01)
    path = pred.save(tmp_path / "p.npz")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["net0_x_std"] = np.array([1.0, 1e-310, 1.0, 1.0])
    np.savez(path, **arrays)
    with pytest.raises(errors.FileFormatError) as exc:
        NARXPredictor.load(path)
    assert "MLP.x_std" in str(exc.value)
