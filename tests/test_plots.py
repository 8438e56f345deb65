"""The joint-tracking figure draws what it says: true or measured outputs, each joint's unit."""

from __future__ import annotations

import numpy as np
import pytest

import symctl.study.plots as plots
from symctl.errors import InputError, ShapeError
from symctl.sim import SimResult


def _result(offset=0.0):
    K = 6
    t = np.arange(K) * 0.1
    q = np.tile(np.linspace(0, 1, K)[:, None], (1, 1, 2)) + offset
    y = q + 0.25  # a measured output that differs from the true one
    z = np.zeros((K, 2))
    return SimResult(t, q, 0 * q, y, np.zeros((1, K - 1, 2)), np.zeros((1, K - 1, 2)), z, z, z, None,
                     np.zeros(K - 1), {})


@pytest.fixture
def captured(monkeypatch):
    figs = []

    def keep(plt, fig, path, title, legend_ax=None):
        figs.append(fig)

    monkeypatch.setattr(plots, "_finish", keep)
    return figs


@pytest.mark.parametrize("output, shift", [("q", 0.0), ("y", 0.25)])
def test_the_drawn_outputs_and_errors_are_the_chosen_ones(captured, output, shift):
    r = _result()
    plots.plot_joint_tracking({"a": r}, [0, 1], "unused.png", output=output)
    ax, ex = captured[0].axes[0], captured[0].axes[1]
    line = [ln for ln in ax.get_lines() if ln.get_label() == "a"][0]
    err = ex.get_lines()[0]
    assert np.array_equal(line.get_ydata(), r.q[0, :, 0] + shift)
    assert np.array_equal(err.get_ydata(), -(r.q[0, :, 0] + shift))


def test_each_joint_is_labelled_with_its_unit(captured):
    plots.plot_joint_tracking({"a": _result()}, [0, 1], "unused.png", units=["rad", "m"])
    labels = [a.get_ylabel() for a in captured[0].axes]
    assert labels == ["q1 (rad)", "e1 (rad)", "q2 (m)", "e2 (m)"]


def test_the_default_unit_is_rad(captured):
    plots.plot_joint_tracking({"a": _result()}, [1], "unused.png")
    assert [a.get_ylabel() for a in captured[0].axes] == ["q2 (rad)", "e2 (rad)"]


def test_a_unit_per_drawn_joint_is_required():
    with pytest.raises(ShapeError) as raised:
        plots.plot_joint_tracking({"a": _result()}, [0, 1], "unused.png", units=["rad"])
    assert raised.value.field == "units"
    assert raised.value.value == 1
    assert "one unit per drawn joint (2)" in raised.value.expected


def test_an_unknown_output_is_named():
    with pytest.raises(InputError) as raised:
        plots.plot_joint_tracking({"a": _result()}, [0, 1], "unused.png", output="x")
    assert raised.value.field == "output"
    assert raised.value.value == "x"
    assert "'q' (true positions) or 'y' (measured)" in raised.value.expected
