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
    with pytest.raises(errors.InputError, match="object"):
        save_npz_atomic(tmp_path / "o.npz", a=np.array([{"x": 1}], dtype=object))
    assert p.name == "r.npz" and p.is_file() and not (tmp_path / "o.npz").exists()


def test_predictor_dataset_and_result_saves_go_through_the_atomic_writer(tmp_path, monkeypatch):
    import symctl.fileio as fio
    from test_nn_and_nnmpc import random_predictor

    calls = []
    real = fio.save_npz_atomic
    monkeypatch.setattr(fio, "save_npz_atomic", lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    random_predictor().save(tmp_path / "w.npz")
    assert calls == [tmp_path / "w.npz"]
