"""The discrete PID against its equations written out joint by joint and run by run (issue 10):
e_k = r_k - y_k, u = Kp e + Ki I + Kd (e_k - e_{k-1}) / Ts (de = 0 at the first sample),
saturation at u_limit, conditional integration (I frozen while saturated in the error's
direction) or plain integration without anti-windup; per-run gains."""

import numpy as np
import pytest

from symctl.control import PID
from symctl.traj import Reference


def _by_hand(kp, ki, kd, Ts, lim, aw, r, y):
    K, B, n = y.shape
    I = np.zeros((B, n))
    e_prev = [[None] * n for _ in range(B)]
    out = np.zeros((K, B, n))
    for k in range(K):
        for b in range(B):
            for j in range(n):
                e = r[k, j] - y[k, b, j]
                de = 0.0 if e_prev[b][j] is None else (e - e_prev[b][j]) / Ts
                e_prev[b][j] = e
                u = kp[b][j] * e + ki[b][j] * I[b, j] + kd[b][j] * de
                if lim is None:
                    I[b, j] += Ts * e
                else:
                    sat = abs(u) >= lim[j]
                    u = min(max(u, -lim[j]), lim[j])
                    if not (aw and sat and np.sign(e) == np.sign(u)):
                        I[b, j] += Ts * e
                out[k, b, j] = u
    return out


@pytest.mark.parametrize("lim, aw", [(None, True), ([2.0, 1.5], True), ([2.0, 1.5], False)])
def test_pid_equals_its_equations_over_twenty_steps(lim, aw):
    rng = np.random.default_rng(11)
    K, B, n, Ts = 20, 3, 2, 0.05
    kp = rng.uniform(1, 20, (B, n))
    ki, kd = rng.uniform(0, 30, (B, n)), rng.uniform(0, 0.5, (B, n))
    t = np.arange(K) * Ts
    r = np.stack([np.sin(t), 0.5 * np.cos(2 * t)], axis=1)
    y = r[:, None, :] + rng.normal(scale=0.3, size=(K, B, n))
    ref = Reference(t, r, np.zeros_like(r), np.zeros_like(r))
    pid = PID(n, kp, ki, kd, Ts, u_limit=lim, anti_windup=aw)
    pid.reset(B)
    got = np.stack([pid.step(k, y[k], np.zeros((B, n)), ref) for k in range(K)])
    want = _by_hand(kp.tolist(), ki.tolist(), kd.tolist(), Ts, lim, aw, r, y)
    saturated = 0 if lim is None else int(np.sum(np.abs(want) >= np.asarray(lim) - 1e-12))
    assert float(np.abs(got - want).max()) < 1e-12
    assert saturated > 0 or lim is None


def test_pid_description():
    assert PID(2, [1.0, 2.0], 0.5, [0.1, 0.2], 0.01, anti_windup=False).describe() == \
        {"name": "PID", "kp": [1.0, 2.0], "ki": 0.5, "kd": [0.1, 0.2], "Ts": 0.01, "anti_windup": False}


# -- the laws of PIDForm, written out sample by sample (scalars, one run, one joint at a time) ----


def _form_by_hand(kp, ki, kd, Ts, form, integrator, derivative, tf, r, y):
    """u_k of one joint under a law, from the textbook equations (no saturation)."""
    if form == "ideal":
        kp, ki, kd = kp, kp * ki, kp * kd
    elif form == "series":  # kp (1 + ki / s)(1 + kd s) = kp (1 + ki kd) + kp ki / s + kp kd s
        kp, ki, kd = kp * (1 + ki * kd), kp * ki, kp * kd
    I, s_prev, d_prev, out = 0.0, None, 0.0, []
    for rk, yk in zip(r, y):
        e = rk - yk
        s = e if derivative == "error" else -yk
        if s_prev is None:
            s_prev = s
        d = (s - s_prev) / Ts if tf == 0 else (tf * d_prev + s - s_prev) / (tf + Ts)
        i_term = I + Ts * e if integrator == "backward" else I
        out.append(kp * e + ki * i_term + kd * d)
        I += Ts * e
        s_prev, d_prev = s, d
    return np.array(out)


LAWS = [("parallel", "forward", "error", 0.0), ("ideal", "forward", "error", 0.0), ("series", "forward", "error", 0.0),
        ("parallel", "backward", "error", 0.0), ("parallel", "forward", "measurement", 0.0),
        ("parallel", "forward", "error", 0.02), ("series", "backward", "measurement", 0.05)]


@pytest.mark.parametrize("form, integrator, derivative, tf", LAWS)
def test_every_pid_law_equals_its_equations(form, integrator, derivative, tf):
    rng = np.random.default_rng(5)
    K, n, Ts = 25, 2, 0.01
    kp, ki, kd = rng.uniform(1, 20, n), rng.uniform(0, 30, n), rng.uniform(0, 0.5, n)
    t = np.arange(K) * Ts
    r = np.stack([np.sin(3 * t), np.cos(2 * t)], axis=1)
    y = r + rng.normal(scale=0.2, size=(K, n))
    ref = Reference(t, r, np.zeros_like(r), np.zeros_like(r))
    pid = PID(n, kp, ki, kd, Ts, form={"form": form, "integrator": integrator, "derivative": derivative, "filter": tf})
    pid.reset(1)
    got = np.stack([pid.step(k, y[k][None], np.zeros((1, n)), ref)[0] for k in range(K)])
    want = np.stack([_form_by_hand(kp[j], ki[j], kd[j], Ts, form, integrator, derivative, tf, r[:, j], y[:, j])
                     for j in range(n)], axis=1)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12, err_msg="u_k")


def test_the_default_law_is_the_parallel_forward_error_unfiltered_one():
    from symctl.control import PIDForm

    assert PID(1, 1.0, 1.0, 1.0, 0.01).form == PIDForm("parallel", "forward", "error", 0.0)


@pytest.mark.parametrize("form, field", [({"form": "isa"}, "PIDForm.form"), ({"integrator": "tustin"}, "PIDForm.integrator"),
                                         ({"derivative": "output"}, "PIDForm.derivative"),
                                         ({"filter": -0.1}, "PIDForm.filter"), ({"filter": True}, "PIDForm.filter"),
                                         ({"filtre": 0.1}, "form"), (3, "form")])
def test_a_bad_pid_law_is_named(form, field):
    from symctl.errors import InputError

    with pytest.raises(InputError) as e:
        PID(2, 1.0, 0.0, 0.0, 0.01, form=form)
    assert e.value.field == field


def test_a_non_default_law_is_in_the_description():
    d = PID(1, 1.0, 0.5, 0.1, 0.01, form="ideal").describe()
    assert d["form"] == {"form": "ideal", "integrator": "forward", "derivative": "error", "filter": 0.0}


@pytest.mark.parametrize("form, field, value, expected", [
    ({"form": "isa"}, "PIDForm.form", "isa", "one of ['parallel', 'ideal', 'series']"),
    ({"integrator": "tustin"}, "PIDForm.integrator", "tustin", "one of ['forward', 'backward']"),
    ({"filter": -0.1}, "PIDForm.filter", -0.1, "a derivative filter time constant >= 0 s (0: no filter)"),
    ({"filter": float("inf")}, "PIDForm.filter", float("inf"), "a derivative filter time constant >= 0 s (0: no filter)"),
    ({"filter": "x"}, "PIDForm.filter", "x", "a derivative filter time constant >= 0 s (0: no filter)"),
    ({"filtre": 0.1}, "form", "filtre", "keys form, integrator, derivative, filter"),
    (3, "form", 3, "a PIDForm, a form name ('parallel', 'ideal', 'series') or a dict of its fields")])
def test_a_bad_pid_law_names_field_value_and_expectation(form, field, value, expected):
    from symctl.errors import InputError

    with pytest.raises(InputError) as e:
        PID(2, 1.0, 0.0, 0.0, 0.01, form=form)
    assert e.value.field == field
    assert e.value.value == value
    assert e.value.expected == expected


def test_a_filter_of_one_second_is_filtered():
    """Tf = 1 s: d_k = (Tf d_{k-1} + s_k - s_{k-1}) / (Tf + Ts), not the plain difference."""
    Ts = 0.01
    t = np.arange(3) * Ts
    r = np.zeros((3, 1))
    ref = Reference(t, r, np.zeros_like(r), np.zeros_like(r))
    pid = PID(1, 0.0, 0.0, 1.0, Ts, form={"filter": 1.0})
    pid.reset(1)
    u = [float(pid.step(k, np.array([[y]]), np.zeros((1, 1)), ref)[0, 0]) for k, y in enumerate([0.0, -1.0, -1.0])]
    assert u == pytest.approx([0.0, 1.0 / 1.01, 1.0 / 1.01 ** 2], rel=1e-12)


@pytest.mark.parametrize("gains, field", [((1.0, [1.0, 2.0, 3.0], 0.0), "ki"), ((1.0, 0.0, [1.0, 2.0, 3.0]), "kd")])
def test_a_gain_of_the_wrong_size_is_named(gains, field):
    from symctl.errors import InputError

    pid = PID(2, *gains, 0.01)
    with pytest.raises(InputError) as e:
        pid.reset(1)
    assert e.value.field == field
