"""Han's tracking differentiator against the continuous time-optimal step response."""

import numpy as np
import pytest

from symctl import errors
from symctl.control.td import TrackingDifferentiator, fhan
from symctl.traj import multi_step


def bang_bang(t, R, r0):
    """Minimum-time rest-to-rest transition to R under |acceleration| <= r0 (closed form)."""
    T = 2 * np.sqrt(abs(R) / r0)
    s = np.sign(R)
    return np.where(t <= T / 2, s * r0 * t**2 / 2, np.where(t <= T, R - s * r0 * (T - t) ** 2 / 2, R)), T


@pytest.mark.parametrize("R, r0", [(1.0, 10.0), (-0.5, 40.0), (2.0, 5.0)])
def test_step_response_is_the_time_optimal_transition(R, r0):
    Ts = 1e-4
    ref = multi_step([[R]], [1.5 * 2 * np.sqrt(abs(R) / r0) + 0.05], Ts)  # the transition, then rest at R
    out = TrackingDifferentiator(r0, Ts).filter(ref, q0=[0.0])
    expect, T = bang_bang(ref.t, R, r0)
    peak_v = np.max(np.abs(out.dq[:, 0]))
    assert (np.max(np.abs(out.q[:, 0] - expect)) < 2e-3 * abs(R) and abs(peak_v - np.sqrt(abs(R) * r0)) < 1e-2 * np.sqrt(abs(R) * r0)
            and np.max(np.abs(out.ddq[:, 0])) <= r0 * (1 + 1e-9))


def test_fhan_is_zero_at_the_target_at_rest_and_odd():
    x1 = np.linspace(-1, 1, 11)
    assert fhan(0.0, 0.0, 10.0, 0.01) == 0.0 and np.allclose(fhan(x1, 0.3, 10.0, 0.01), -fhan(-x1, -0.3, 10.0, 0.01))


def test_bad_parameters_are_named():
    with pytest.raises(errors.InputError) as raised:
        TrackingDifferentiator(0.0, 0.01)
    assert raised.value.field == "r0"
    assert raised.value.value == 0.0
    with pytest.raises(errors.InputError) as raised:
        TrackingDifferentiator(1.0, 0.01, h0=-1)
    assert raised.value.field == "h0"
    assert raised.value.value == -1
    with pytest.raises(errors.InputError) as raised:
        TrackingDifferentiator(1.0, 0.01).step(1.0)
    assert raised.value.field == "TrackingDifferentiator"
    assert raised.value.value == "not reset"


@pytest.mark.parametrize("Ts", [True, "0.01", None])
def test_the_differentiator_refuses_a_bool_or_string_sampling_time(Ts):
    with pytest.raises(errors.InputError) as exc:
        TrackingDifferentiator([1.0], Ts)
    assert exc.value.field == "Ts"


@pytest.mark.parametrize("h0", [True, "0.01", -1.0, 0.0, np.inf])
def test_the_differentiator_refuses_a_bad_filter_factor(h0):
    with pytest.raises(errors.InputError) as exc:
        TrackingDifferentiator([1.0], 0.01, h0)
    assert exc.value.field == "h0"


def test_the_differentiator_takes_a_numpy_integer_sampling_time():
    assert TrackingDifferentiator([1.0], np.int64(1)).h0 == 1.0
