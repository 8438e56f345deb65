"""BatchFunction's native call path by value: batched and shared inputs, preallocated outputs
written in place, and outputs of the wrong layout refused (they are written through raw pointers)."""

import casadi as ca
import numpy as np
import pytest

from symctl import errors
from symctl.codegen.native import BatchFunction, native_available

pytestmark = pytest.mark.skipif(not native_available(), reason="needs a C compiler")


@pytest.fixture(scope="module")
def two_outputs():
    x, y = ca.SX.sym("x", 3), ca.SX.sym("y", 2)
    f = ca.Function("native_probe", [x, y], [ca.sin(x) * y[0], ca.vertcat(x[0] * y[1], ca.sumsqr(x))])
    return BatchFunction(f, 4, "native")


def _expected(X, Y):
    return np.sin(X) * Y[:, :1], np.stack([X[:, 0] * Y[:, 1], np.sum(X**2, axis=1)], axis=1)


def test_batched_and_shared_inputs_give_the_closed_form(two_outputs):
    rng = np.random.default_rng(0)
    X, Y = rng.normal(size=(4, 3)), rng.normal(size=(4, 2))
    a, b = two_outputs(X, Y)
    c, d = two_outputs(X, Y[1])  # one y shared by every run
    ea, eb = _expected(X, Y)
    ec, ed = _expected(X, np.tile(Y[1], (4, 1)))
    assert max(np.abs(a - ea).max(), np.abs(b - eb).max(), np.abs(c - ec).max(), np.abs(d - ed).max()) < 1e-15


def test_outputs_are_written_into_the_given_arrays(two_outputs):
    rng = np.random.default_rng(1)
    X, Y = rng.normal(size=(4, 3)), rng.normal(size=(4, 2))
    out = [np.full((4, 3), np.nan), np.full((4, 2), np.nan)]
    got = two_outputs(X, Y, out=out)
    ea, eb = _expected(X, Y)
    assert got[0] is out[0]
    assert got[1] is out[1]
    assert np.abs(out[0] - ea).max() < 1e-15
    assert np.abs(out[1] - eb).max() < 1e-15


@pytest.mark.parametrize("bad", ["float32", "fortran", "shape", "readonly", "count", "list"])
def test_an_output_of_the_wrong_layout_is_refused(two_outputs, bad):
    out = [np.zeros((4, 3)), np.zeros((4, 2))]
    if bad == "float32":
        out[0] = np.zeros((4, 3), dtype=np.float32)
    elif bad == "fortran":
        out[0] = np.asfortranarray(np.zeros((4, 3)))
    elif bad == "shape":
        out[1] = np.zeros((4, 3))
    elif bad == "readonly":
        out[0].flags.writeable = False
    elif bad == "count":
        out = out[:1]
    else:
        out[1] = [[0.0, 0.0]] * 4
    with pytest.raises(errors.ShapeError, match="out"):
        two_outputs(np.zeros((4, 3)), np.zeros((4, 2)), out=out)


def test_one_library_serves_every_batch_size(tmp_path, monkeypatch):
    """The batch size is an argument of the compiled loop: B = 1, 3 and 7 load the same library."""
    monkeypatch.setenv("SYMCTL_CACHE", str(tmp_path / "cache"))
    x = ca.SX.sym("x", 2)
    f = ca.Function("native_sizes", [x], [ca.vertcat(ca.exp(x[0]) * x[1], x[0] - x[1])])
    rng = np.random.default_rng(2)
    worst = 0.0
    for B in (1, 3, 7):
        X = rng.normal(size=(B, 2))
        out = BatchFunction(f, B, "native")(X)
        worst = max(worst, np.abs(out - np.stack([np.exp(X[:, 0]) * X[:, 1], X[:, 0] - X[:, 1]], axis=1)).max())
    assert len(list((tmp_path / "cache").glob("sym_native_sizes*.so"))) == 1
    assert worst < 1e-15


@pytest.mark.parametrize("backend", ["native", "vm"])
def test_an_input_and_an_output_of_size_zero_are_carried(backend):
    """A plant without motor currents has a 0-size state: both backends take and give it."""
    import casadi as ca

    x, e = ca.SX.sym("x", 2), ca.SX.sym("e", 0)
    f = ca.Function("f", [x, e], [2 * x, e])
    bf = BatchFunction(f, 3, backend)
    y, z = bf(np.arange(6.0).reshape(3, 2), np.zeros((3, 0)))
    assert y.tolist() == (2 * np.arange(6.0).reshape(3, 2)).tolist()
    assert z.shape == (3, 0)
