"""The compiled Mamdani inference (symctl.control.native_fuzzy, issue 13) against the numpy
inference of symctl.control.fuzzy (itself checked against scikit-fuzzy in test_fuzzy*.py): equal
bit for bit, for every membership shape and rule table, and inside the fuzzy CTC's closed loop."""

from __future__ import annotations

import numpy as np
import pytest

import symctl
from symctl.control import FuzzyCTC
from symctl.control.fuzzy import Mamdani
from symctl.control.native_fuzzy import NativeMamdani
from symctl.errors import InputError, ShapeError
from symctl.sim import simulate
from symctl.traj import sinusoid

pytestmark = pytest.mark.skipif(not __import__("shutil").which("cc") and not __import__("shutil").which("gcc"),
                                reason="no C compiler")

SYSTEMS = {
    "thesis defaults": {},
    "terms past the universe": dict(output_mf={"NB": (-1.2, -1.0, -0.4), "NS": (-0.9, -0.45, 0.1),
                                               "Z": (-0.3, 0.05, 0.4), "PS": (0.0, 0.6, 1.1), "PB": (0.5, 1.3, 1.6)}),
    "narrow inputs, shoulders": dict(input_mf={"N": (-1.0, -1.0, -0.2), "Z": (-0.4, 0.0, 0.3), "P": (0.1, 1.0, 1.0)}),
    "another rule table": dict(rules=(("NB", "NS", "Z"), ("NS", "Z", "PS"), ("Z", "PS", "PB"))),
    "flat-topped outputs": dict(output_mf={"NB": (-1.0, -1.0, -0.6), "NS": (-0.8, -0.8, -0.1),
                                           "Z": (-0.2, 0.0, 0.2), "PS": (0.1, 0.8, 0.8), "PB": (0.6, 1.0, 1.0)}),
}


def inputs(seed=0, N=20000):
    rng = np.random.default_rng(seed)
    e, de = rng.uniform(-1.5, 1.5, N), rng.uniform(-1.5, 1.5, N)
    grid = np.linspace(-1, 1, 41)  # breakpoints, vertices and the universe's ends
    E, DE = np.meshgrid(grid, grid)
    return np.r_[e, E.ravel(), 0.0, 1.0, -1.0, 2.0], np.r_[de, DE.ravel(), 0.0, -1.0, 1.0, -3.0]


@pytest.mark.parametrize("name", list(SYSTEMS))
def test_the_compiled_inference_is_the_numpy_one_bit_for_bit(name):
    fis = Mamdani(**SYSTEMS[name])
    e, de = inputs()
    assert np.array_equal(NativeMamdani(fis)(e, de), fis(e, de))


def test_any_batch_shape():
    fis = Mamdani()
    e, de = inputs(1, 60)
    e, de = e[:60].reshape(3, 4, 5), de[:60].reshape(3, 4, 5)
    out = NativeMamdani(fis)(e, de)
    assert out.shape == (3, 4, 5)
    assert np.array_equal(out, fis(e, de))
    assert NativeMamdani(fis)(0.3, -0.2).shape == ()


def test_mismatched_shapes_are_named():
    with pytest.raises(ShapeError) as raised:
        NativeMamdani(Mamdani())(np.zeros(2), np.zeros(3))
    assert raised.value.field == "de"
    assert raised.value.value == (3,)
    assert "the shape of e, (2,)" in raised.value.expected


def test_the_fuzzy_ctc_closed_loop_is_the_same_with_either_inference():
    robot = symctl.load_robot("planar2dof")
    ref = sinusoid([0.4, 0.3], 0.5, 0.6, 0.01)
    runs = []
    for native in (True, False):
        ctrl = FuzzyCTC(robot, 100.0, 20.0, ge=[2.0, 3.0], gde=[20.0, 30.0], gu=[1.5, 0.8], native=native)
        runs.append(simulate(robot, ctrl, ref, runs=3, q0=[0.1, -0.1]))
    ctc_only = simulate(robot, FuzzyCTC(robot, 100.0, 20.0, gu=0.0), ref, runs=3, q0=[0.1, -0.1])
    assert (np.array_equal(runs[0].u_cmd, runs[1].u_cmd), np.array_equal(runs[0].q, runs[1].q),
            bool(np.any(runs[0].u_cmd != ctc_only.u_cmd))) == (True, True, True)  # (the fuzzy term acts)


def test_a_bad_native_choice_is_named():
    with pytest.raises(InputError) as raised:
        FuzzyCTC(symctl.load_robot("planar2dof"), 100.0, 20.0, native="yes")
    assert raised.value.field == "native"
    assert raised.value.value == "yes"
    assert "'auto', True" in raised.value.expected


# ---------------------------------------------------------------- against the survivors of mutation testing
def test_integer_inputs_are_read_as_numbers():
    fis = Mamdani()
    e, de = np.array([[0, 1], [-1, 0]]), np.array([[1, 0], [0, -1]])
    assert np.array_equal(NativeMamdani(fis)(e, de), fis(e.astype(float), de.astype(float)))


def test_an_integer_valued_system_is_read_as_numbers():
    fis = Mamdani(input_mf={"N": (-1, -1, 0), "Z": (-1, 0, 1), "P": (0, 1, 1)})
    e, de = inputs(3, 500)
    assert np.array_equal(NativeMamdani(fis)(e, de), fis(e, de))


@pytest.mark.parametrize("n, count", [(2, 1), (4, 5), (8, 19), (16, 63), (64, 543), (49, 394)])
def test_sorting_networks_have_batchers_comparator_counts(n, count):
    from symctl.control.native_fuzzy import sorting_network

    net = sorting_network(n)
    assert len(net) == count
    assert net.dtype == np.int64
    assert net.shape[1] == 2
    assert bool(np.all(net[:, 0] < net[:, 1]))
    assert int(net.max()) < n


@pytest.mark.parametrize("n", [1, 3, 5, 9, 17, 33, 49, 50, 65])
def test_sorting_networks_sort(n):
    from symctl.control.native_fuzzy import sorting_network

    rng = np.random.default_rng(n)
    net = sorting_network(n)
    ok = []
    for _ in range(300):
        x = rng.normal(size=n)
        x[rng.random(n) < 0.3] = -1.0
        for i, j in net:
            if x[j] < x[i]:
                x[i], x[j] = x[j], x[i]
        ok.append(bool(np.all(np.diff(x) >= 0)))
    assert all(ok)


def test_the_native_choice_is_recorded_and_kept():
    from symctl.codegen.native import native_available

    robot = symctl.load_robot("planar2dof")
    c = {v: FuzzyCTC(robot, 100.0, 20.0, native=v) for v in (True, False, "auto")}
    assert c[True].native == True
    assert type(c[True]._infer).__name__ == "NativeMamdani"
    assert c[False].native == False
    assert type(c[False]._infer).__name__ == "Mamdani"
    assert c["auto"].native == native_available()


def test_ctc_options_reach_the_computed_torque_part():
    robot = symctl.load_robot("planar2dof")
    d = FuzzyCTC(robot, 100.0, 20.0, friction=False, ge=[1.0, 2.0], gde=3.0, gu=[4.0, 5.0]).describe()
    assert d["friction"] == False
    assert d["name"] == "FCTC"
    assert d["ge"] == [1.0, 2.0]
    assert d["gde"] == 3.0
    assert d["gu"] == [4.0, 5.0]
    assert d["rules"][0] == ["NS", "NS", "NB"]


def test_the_first_step_uses_a_zero_error_change():
    robot = symctl.load_robot("planar2dof")
    ref = sinusoid([0.4, 0.3], 0.5, 0.1, 0.01)
    f = FuzzyCTC(robot, 100.0, 20.0, ge=2.0, gde=20.0, gu=1.5)
    c = FuzzyCTC(robot, 100.0, 20.0, gu=0.0)
    f.reset(2), c.reset(2)
    y, dy = np.array([[0.1, -0.1], [0.0, 0.2]]), np.zeros((2, 2))
    u = f.step(0, y, dy, ref)
    want = c.step(0, y, dy, ref) + 1.5 * Mamdani()(2.0 * (ref.q[0] - y), np.zeros((2, 2)))
    assert np.array_equal(u, want)


@pytest.mark.parametrize("gain", ["ge", "gde", "gu"])
def test_a_bad_gain_shape_is_named_by_its_gain(gain):
    robot = symctl.load_robot("planar2dof")
    ctrl = FuzzyCTC(robot, 100.0, 20.0, **{gain: np.ones(3)})
    with pytest.raises(ShapeError) as e:
        ctrl.reset(2)
    assert e.value.field.startswith(gain)


def test_default_gains_are_one():
    d = FuzzyCTC(symctl.load_robot("planar2dof"), 100.0, 20.0).describe()
    assert d["ge"] == 1.0
    assert d["gde"] == 1.0
    assert d["gu"] == 1.0
