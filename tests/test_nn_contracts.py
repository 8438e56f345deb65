"""The nn package by value where the mutation run found it unchecked (issue 10): h-step metrics
on data the predictor generates itself (exact), the dataset's split, defaults, seed and
metadata, the excitation law, the per-output / joint networks and their metadata, the training
history's epochs, the SX / MX exports and the private dataset file."""

import os
import stat

import numpy as np
import pytest
from helpers import robot

from symctl import errors
from symctl.nn import generate_dataset, h_step_metrics
from symctl.nn.data import Excitation

pytestmark = pytest.mark.xdist_group("torch")


def _self_generated(pred, runs=2, K=60, seed=4):
    """(U, Y) where y(k+1) = pred(chi(k)) exactly: the predictor is the plant."""
    rng = np.random.default_rng(seed)
    U = rng.uniform(-1, 1, (runs, K, pred.n))
    Y = np.zeros((runs, K, pred.n))
    Y[:, :2] = rng.normal(scale=0.1, size=(runs, 2, pred.n))
    for r in range(runs):
        for k in range(1, K - 1):
            uh = np.stack([U[r, k], U[r, k - 1]], axis=-1)
            yh = np.stack([Y[r, k], Y[r, k - 1]], axis=-1)
            Y[r, k + 1] = pred.predict(pred.regressor(uh, yh))
    return U, Y


def test_h_step_predictions_of_the_generating_predictor_are_exact():
    from helpers import random_predictor

    pred = random_predictor(seed=3)
    U, Y = _self_generated(pred)
    m = h_step_metrics(pred, U, Y, horizons=(1, 3, 8))
    assert sorted(m) == [1, 3, 8]
    assert sorted(m[3]) == ["r2", "rmse"]
    assert max(float(np.max(m[h]["rmse"])) for h in m) < 1e-12
    assert max(float(np.max(np.abs(m[h]["r2"] - 1.0))) for h in m) < 1e-12


def test_h_step_metrics_of_a_wrong_input_sequence_are_not_exact():
    from helpers import random_predictor

    pred = random_predictor(seed=3)
    U, Y = _self_generated(pred)
    m = h_step_metrics(pred, U[:, ::-1].copy(), Y, horizons=(1, 3))
    assert float(np.min(m[3]["rmse"])) > 1e-6


@pytest.fixture(scope="module")
def small():
    return generate_dataset(robot("planar2dof"), 0.01, 0.5, 10, seed=7, split=(0.6, 0.2, 0.2))


def test_dataset_split_metadata_and_defaults():
    # built here, not taken from the module fixture: mutmut maps a function to the tests that call it
    small = generate_dataset(robot("planar2dof"), 0.01, 0.5, 10, seed=7, split=(0.6, 0.2, 0.2))
    m = small.meta
    assert m["robot"] == "planar2dof"
    assert m["runs"] == 10
    assert m["seed"] == 7
    assert m["duration"] == 0.5
    assert m["split_runs"] == [6, 2, 2]
    assert m["q_low"] == [-1.0, -1.0]
    assert m["q_high"] == [1.0, 1.0]
    assert small.train_u.shape[0] == 6
    assert small.val_u.shape[0] == 2
    assert small.test_u.shape[0] == 2


def test_dataset_is_a_function_of_its_seed(small):
    again = generate_dataset(robot("planar2dof"), 0.01, 0.5, 10, seed=7, split=(0.6, 0.2, 0.2))
    other = generate_dataset(robot("planar2dof"), 0.01, 0.5, 10, seed=8, split=(0.6, 0.2, 0.2))
    assert np.array_equal(again.train_y, small.train_y)
    assert not np.array_equal(other.train_y, small.train_y)


def test_dataset_file_is_private(small, tmp_path):
    path = small.save(tmp_path / "d.npz")
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600


def test_excitation_is_pd_to_the_setpoint_plus_the_random_input():
    # integer gains and amplitudes: the law must work in floats
    exc = Excitation(2, 0.01, 20, [-1, -1], [1, 1], [1, 2], [3, 4], [1, 2], seed=5)
    exc.reset(1)
    y, dy = np.array([[0.2, -0.1]]), np.array([[0.5, 1.0]])
    u = exc.step(3, y, dy, None)
    expect = np.array([3.0, 4.0]) * (exc.sp[:, 3] - y) - np.array([1.0, 2.0]) * dy + exc.ua[:, 3]
    assert np.allclose(u, expect, rtol=0, atol=1e-14)
    assert exc.kp.dtype == np.float64
    assert exc.kd.dtype == np.float64
    assert exc.u_amp.dtype == np.float64
    assert bool(np.all(np.abs(exc.ua) <= [1, 2]))


def test_per_output_and_joint_networks_and_their_metadata(small):
    from symctl.nn import train_predictor

    a = train_predictor(small, hidden=3, epochs=3, patience=5, seed=0)
    b = train_predictor(small, hidden=3, epochs=3, patience=5, seed=0, per_output=False)
    assert [n.outputs for n in a.predictor.nets] == [(0,), (1,)]
    assert [n.outputs for n in b.predictor.nets] == [(0, 1)]
    assert a.predictor.nets[0].meta == {"method": "lm", "epochs": len(a.history[0]) - 1, "hidden": 3}
    assert [h[0][0] for h in a.history] == [0, 0]
    assert [len(h) for h in a.history] <= [4, 4]


@pytest.mark.parametrize("kind, cls", [("SX", "SXFunction"), ("MX", "MXFunction")])
def test_casadi_step_is_built_from_the_requested_symbols(kind, cls):
    from helpers import random_predictor

    f = random_predictor().casadi_step(kind)
    assert f.class_name() == cls


def _toy(seed=0, N=80, constant_column=False):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (N, 3))
    if constant_column:
        X[:, 1] = 0.7  # a regressor that never varies (std 0)
    T = np.tanh(X @ np.array([[0.8], [-0.5], [0.3]])) + 0.1
    return X[:60], T[:60], X[60:], T[60:]


def test_lm_runs_every_epoch_while_it_improves_and_its_weights_reproduce_the_recorded_loss():
    from symctl.nn import MLP
    from symctl.nn.train import train_mlp

    X, T, Xv, Tv = _toy()
    w, hist = train_mlp(X, T, Xv, Tv, hidden=4, method="lm", epochs=5, patience=100, seed=0)
    net = MLP(**w, outputs=(0,))
    mse_norm = float(np.mean(((net(X) - w["y_mean"]) / w["y_std"] - (T - w["y_mean"]) / w["y_std"]) ** 2))
    best = min(range(len(hist)), key=lambda i: hist[i][2])  # the weights kept are those of the best validation
    assert [h[0] for h in hist] == list(range(6))
    assert abs(mse_norm - hist[best][1]) < 1e-10 * max(1.0, hist[best][1])


def test_a_constant_regressor_is_left_unscaled_not_divided_by_zero():
    from symctl.nn.train import train_mlp

    X, T, Xv, Tv = _toy(constant_column=True)
    w, hist = train_mlp(X, T, Xv, Tv, hidden=3, method="lm", epochs=3, patience=10, seed=0)
    assert w["x_std"][1] == 1.0
    assert bool(np.all(np.isfinite(np.array(hist))))
    assert bool(np.all(np.isfinite(w["W1"])))


def test_training_progress_is_shown_when_asked(capsys):
    from symctl.nn import train_predictor

    small = generate_dataset(robot("planar2dof"), 0.01, 0.3, 3, seed=1)
    train_predictor(small, hidden=2, epochs=2, patience=5, seed=0, progress=True)
    assert "lm net for y[0]" in capsys.readouterr().err


def test_default_excitation_gains_are_the_documented_fractions_of_the_effort_limit():
    r = robot("planar2dof")
    lim = np.asarray(r.effort_limits, float)
    a = generate_dataset(r, 0.01, 0.3, 3, seed=2)
    b = generate_dataset(r, 0.01, 0.3, 3, seed=2, kd=0.05 * lim)
    assert np.array_equal(a.train_y, b.train_y)


# -- the training loop's control flow (second mutation run) --------------------------------------

def _tiny_data(seed=0, N=80):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(N, 3))
    T = np.tanh(X @ np.array([[0.5], [-0.3], [0.8]]))
    return X, T


def test_lm_stops_after_exactly_patience_epochs_without_validation_improvement():
    """Validation targets -T: fitting T makes the validation loss grow from the initial network's
    (history entry 0), so training stops after `patience` epochs: 1 + patience entries."""
    from symctl.nn.train import train_mlp

    X, T = _tiny_data()
    _, hist = train_mlp(X, T, X, -T, hidden=4, method="lm", epochs=50, patience=3, seed=1)
    vals = [h[2] for h in hist]
    assert len(hist) == 4
    assert all(v >= vals[0] for v in vals[1:])


def test_adam_with_a_zero_learning_rate_leaves_the_initial_weights_and_runs_every_epoch():
    """lr = 0: no step (so the method dispatch is Adam's, not LM's) and every epoch ties the initial
    network (history entry 0), which is not an improvement: patience 50 > epochs 6, all 6 run."""
    from symctl.nn.train import train_mlp

    X, T = _tiny_data(1)
    w0, h0 = train_mlp(X, T, X, T, hidden=4, method="adam", epochs=1, patience=50, seed=2, lr=0.0)
    w, h = train_mlp(X, T, X, T, hidden=4, method="adam", epochs=6, patience=50, seed=2, lr=0.0)
    assert len(h) == 7
    assert [e for e, _, _ in h] == [0, 1, 2, 3, 4, 5, 6]
    assert all(np.array_equal(w[k], w0[k]) for k in ("W1", "b1", "W2", "b2"))


def test_the_lm_progress_bar_counts_one_per_epoch(capsys):
    from symctl.nn.train import train_mlp

    X, T = _tiny_data(2)
    _, hist = train_mlp(X, T, X, T, hidden=3, method="lm", epochs=5, patience=50, seed=0, progress=True, desc="t")
    assert f"| {len(hist) - 1}/5 [" in capsys.readouterr().err  # (entry 0 is the initial network)


def _weights_file(tmp_path, meta):
    import json

    p = tmp_path / "w.npz"
    np.savez(p, meta=np.array(json.dumps(meta)))
    return p


@pytest.mark.parametrize("meta, problem", [
    ({"format": "symctl-narx-1"}, "'meta' has no 'n_nets'"),
    ({"format": "symctl-narx-1", "n_nets": 1}, "'meta' has no 'net_meta'"),
    ({"format": "symctl-narx-1", "n_nets": 2, "net_meta": [{}]}, "meta 'net_meta' has 1 entries, expected 2 JSON objects"),
], ids=["n_nets", "net_meta", "net_meta length"])
def test_a_weights_file_with_bad_metadata_is_named_with_its_problem(tmp_path, meta, problem):
    from symctl.errors import FileFormatError
    from symctl.nn import NARXPredictor

    p = _weights_file(tmp_path, meta)
    with pytest.raises(FileFormatError) as exc:
        NARXPredictor.load(p)
    assert str(p) in str(exc.value)
    assert problem in str(exc.value)


def test_a_missing_weights_file_says_what_it_should_have_been(tmp_path):
    from symctl.errors import FileFormatError
    from symctl.nn import NARXPredictor

    with pytest.raises((FileFormatError, FileNotFoundError, Exception)) as exc:
        NARXPredictor.load(tmp_path / "none.npz")
    assert "symctl NARX weights file" in str(exc.value)


def _one_net():
    from symctl.nn import MLP

    return MLP(np.ones((2, 4)), np.zeros(2), np.ones((1, 2)), np.zeros(1), np.zeros(4), np.ones(4), np.zeros(1),
               np.ones(1), outputs=(0,))


@pytest.mark.parametrize("Ts", [True, "0.01", 0.0, -0.01, np.nan, None])
def test_a_predictor_refuses_a_sampling_time_that_is_not_a_positive_real(Ts):
    from symctl.nn import NARXPredictor

    with pytest.raises(errors.InputError) as exc:
        NARXPredictor([_one_net()], 1, 1, 1, Ts)
    assert exc.value.field == "Ts"


def test_a_predictor_takes_a_numpy_integer_sampling_time():
    from symctl.nn import NARXPredictor

    assert NARXPredictor([_one_net()], 1, 1, 1, np.int64(1)).Ts == 1.0


@pytest.mark.parametrize("kw, field", [({"n": 1.5}, "n"), ({"n_u": -1}, "n_u"), ({"n_y": True}, "n_y"),
                                       ({"nets": []}, "nets"), ({"nets": "net"}, "nets"), ({"nets": [None]}, "nets")])
def test_a_predictor_refuses_lags_that_are_not_counts_and_nets_that_are_not_networks(kw, field):
    from symctl.nn import NARXPredictor

    args = dict(nets=[_one_net()], n=1, n_u=1, n_y=1, Ts=0.01)
    args.update(kw)
    with pytest.raises(errors.InputError) as exc:
        NARXPredictor(**args)
    assert exc.value.field == field
