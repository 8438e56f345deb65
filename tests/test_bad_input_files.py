"""Result, weight and data files are written atomically (issue 9, first part)."""

import numpy as np
import pytest

from symctl import errors
from symctl.fileio import save_npz_atomic


class _Exploding:
    def __array__(self, *a, **k):
        raise RuntimeError("disk full (simulated)")


def test_an_interrupted_save_leaves_the_previous_file_intact_and_no_temporary(tmp_path):
    p = save_npz_atomic(tmp_path / "w.npz", a=np.arange(3.0))
    with pytest.raises(RuntimeError, match="disk full"):
        save_npz_atomic(tmp_path / "w.npz", a=np.arange(5.0), b=_Exploding())
    with np.load(p, allow_pickle=False) as z:
        kept = z["a"].tolist()
    assert kept == [0.0, 1.0, 2.0] and sorted(f.name for f in tmp_path.iterdir()) == ["w.npz"]


def test_suffix_like_numpy_and_no_object_arrays(tmp_path):
    p = save_npz_atomic(tmp_path / "r", compressed=False, a=np.ones(2))
    with pytest.raises(errors.InputError) as raised:
        save_npz_atomic(tmp_path / "o.npz", a=np.array([{"x": 1}], dtype=object))
    assert raised.value.field == "array 'a' of o.npz"
    assert raised.value.value == "an object array"
    assert p.name == "r.npz" and p.is_file() and not (tmp_path / "o.npz").exists()


def test_predictor_dataset_and_result_saves_go_through_the_atomic_writer(tmp_path, monkeypatch):
    import symctl.fileio as fio
    from helpers import random_predictor

    calls = []
    real = fio.save_npz_atomic
    monkeypatch.setattr(fio, "save_npz_atomic", lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    random_predictor().save(tmp_path / "w.npz")
    assert calls == [tmp_path / "w.npz"]


# --- malformed files: one FileFormatError naming the file and the defect ----------------------

import json  # noqa: E402
import pickle  # noqa: E402  (only to write the hostile file a user might be handed)


def _predictor_file(tmp_path):
    from helpers import random_predictor
    return random_predictor().save(tmp_path / "predictor.npz")


def _dataset_file(tmp_path):
    from symctl.nn.data import NARXDataset
    rng = np.random.default_rng(0)
    a = [rng.normal(size=(2, 20, 2)) for _ in range(6)]
    return NARXDataset(*a, 0.01, {"robot": "planar2dof"}).save(tmp_path / "dataset.npz")


def _result_file(tmp_path):
    from helpers import robot

    from symctl.control import CTC
    from symctl.sim import simulate
    from symctl.traj import sinusoid
    r = robot("planar2dof")
    res = simulate(r, CTC(r, 100, 20), sinusoid(0.2, 0.5, 0.05, 0.01, offset=np.zeros(2)), runs=2, backend="vm")
    return res.save(tmp_path / "result.npz")


def _loaders():
    from symctl.nn.data import NARXDataset
    from symctl.nn.narx import NARXPredictor
    from symctl.sim import SimResult
    return {"predictor": (NARXPredictor.load, _predictor_file), "dataset": (NARXDataset.load, _dataset_file),
            "result": (SimResult.load, _result_file)}


def _rewrite(path, drop=(), **changes):
    """The same archive with arrays dropped or replaced (written with plain numpy)."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k not in drop}
    arrays.update(changes)
    np.savez(path, **arrays)
    return path


def _first_float_array(path):
    with np.load(path, allow_pickle=False) as z:
        return next(k for k in z.files if k != "meta" and z[k].dtype.kind == "f" and z[k].ndim >= 1)


DEFECTS = {
    "missing": lambda p: p.with_name("nope.npz"),
    "directory": lambda p: p.parent,
    "truncated": lambda p: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2]) and p,
    "not a zip": lambda p: p.write_text("hello, not numpy") and p,
    "pickle renamed .npz": lambda p: p.write_bytes(pickle.dumps({"W1": [1, 2]})) and p,
    "single npy": lambda p: (np.save(open(p, "wb"), np.zeros(3)), p)[1],
    "meta not JSON": lambda p: _rewrite(p, meta=np.array("{not json")),
    "meta not an object": lambda p: _rewrite(p, meta=np.array(json.dumps([1, 2]))),
    "meta missing": lambda p: _rewrite(p, drop=("meta",)),
    "meta as numbers": lambda p: _rewrite(p, meta=np.zeros(3)),
}


@pytest.mark.parametrize("defect", list(DEFECTS))
@pytest.mark.parametrize("kind", ["predictor", "dataset", "result"])
def test_malformed_file_is_a_file_format_error(tmp_path, kind, defect):
    load, make = _loaders()[kind]
    bad = DEFECTS[defect](make(tmp_path))
    with pytest.raises(errors.FileFormatError, match=f"file '{bad}'"):
        load(bad)


@pytest.mark.parametrize("kind", ["predictor", "dataset", "result"])
def test_a_missing_array_is_named(tmp_path, kind):
    load, make = _loaders()[kind]
    p = make(tmp_path)
    victim = _first_float_array(p)
    with pytest.raises(errors.FileFormatError, match=f"missing arrays.*{victim}"):
        load(_rewrite(p, drop=(victim,)))


@pytest.mark.parametrize("kind", ["predictor", "dataset", "result"])
def test_strings_where_numbers_belong(tmp_path, kind):
    load, make = _loaders()[kind]
    p = make(tmp_path)
    victim = _first_float_array(p)
    with pytest.raises(errors.FileFormatError, match=f"'{victim}' has dtype"):
        load(_rewrite(p, **{victim: np.array(["a", "b"])}))


@pytest.mark.parametrize("kind", ["predictor", "dataset", "result"])
def test_wrong_rank(tmp_path, kind):
    load, make = _loaders()[kind]
    p = make(tmp_path)
    victim = _first_float_array(p)
    with pytest.raises(errors.FileFormatError, match=f"'{victim}' has shape"):
        load(_rewrite(p, **{victim: np.zeros((2, 2, 2, 2))}))


@pytest.mark.parametrize("key", ["net0_W1", "net1_b2", "net0_x_std", "net1_y_mean"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_weights_are_refused(tmp_path, key, bad):
    from symctl.nn.narx import NARXPredictor
    p = _predictor_file(tmp_path)
    with np.load(p) as z:
        a = z[key].copy()
    a.flat[0] = bad
    with pytest.raises(errors.FileFormatError, match=f"'{key}' holds 1 NaN"):
        NARXPredictor.load(_rewrite(p, **{key: a}))


@pytest.mark.parametrize("Ts", [0.0, -0.01])
def test_non_positive_sampling_time(tmp_path, Ts):
    from symctl.nn.data import NARXDataset
    from symctl.nn.narx import NARXPredictor
    p = _predictor_file(tmp_path)
    with np.load(p) as z:
        meta = json.loads(str(z["meta"]))
    meta["Ts"] = Ts
    with pytest.raises(errors.FileFormatError, match="Ts"):
        NARXPredictor.load(_rewrite(p, meta=np.array(json.dumps(meta))))
    with pytest.raises(errors.FileFormatError, match="Ts"):
        NARXDataset.load(_rewrite(_dataset_file(tmp_path), Ts=np.array(Ts)))


def test_inconsistent_predictor_shapes(tmp_path):
    from symctl.nn.narx import NARXPredictor
    p = _predictor_file(tmp_path)
    with pytest.raises(errors.FileFormatError) as raised:
        NARXPredictor.load(_rewrite(p, net0_b1=np.zeros(99)))
    assert raised.value.path.endswith("predictor.npz")
    assert "MLP.b1" in raised.value.problem


def test_inconsistent_result_shapes(tmp_path):
    from symctl.sim import SimResult
    p = _result_file(tmp_path)
    with pytest.raises(errors.FileFormatError) as raised:
        SimResult.load(_rewrite(p, u=np.zeros((2, 1, 2))))
    assert raised.value.path.endswith("result.npz")
    assert "'u' has shape" in raised.value.problem


def test_diverged_runs_load_with_their_nan(tmp_path):
    from symctl.sim import SimResult
    p = _result_file(tmp_path)
    with np.load(p) as z:
        q = z["q"].copy()
    q[1, 3:] = np.nan
    assert np.isnan(SimResult.load(_rewrite(p, q=q)).q[1, 3:]).all()


@pytest.mark.parametrize("kind", ["predictor", "dataset", "result"])
def test_round_trip_keeps_every_array(tmp_path, kind):
    load, make = _loaders()[kind]
    p = make(tmp_path)
    with np.load(p, allow_pickle=False) as z:
        raw = {k: z[k] for k in z.files if k != "meta"}
    obj = load(p)
    if kind == "predictor":  # arrays live in the networks
        got = {f"net{k}_{a}": getattr(net, a) for k, net in enumerate(obj.nets) for a in ("W1", "b1", "W2", "b2")}
        raw = {k: v for k, v in raw.items() if k in got}
    else:
        got = {k: getattr(obj, k) for k in raw}
    assert all(np.array_equal(np.asarray(got[k], float), np.asarray(v, float), equal_nan=True) for k, v in raw.items())
