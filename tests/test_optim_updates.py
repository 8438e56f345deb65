"""One iteration of AOA, PSO and TLBO against the papers' update equations written out here,
member by member, with the same random draws (issue 10).

The references are plain loops over members and dimensions, written from the equations (thesis
eq. 2.14-2.23 for AOA; Table 2.3's PSO with inertia damping; Rao et al. 2011 for TLBO), not
from the vectorised code.
"""

import math

import numpy as np
import pytest

from symctl import errors
from symctl.optim import AOA, PSO, TLBO, minimize
from symctl.optim.aoa import AOAState
from symctl.optim.base import PopulationState

LO, HI = np.array([[-2.0, -1.0, 0.0]]), np.array([[2.0, 3.0, 1.0]])
TARGET = np.array([0.3, -0.2, 0.7])


def cost(X):
    return np.sum((X - TARGET) ** 2, axis=-1) + 0.1 * np.sin(5 * X[..., 0])


def f1(x):
    return float(np.sum((x - TARGET) ** 2) + 0.1 * math.sin(5 * x[0]))


def _other(rng, P):
    """The partner index draw: uniform over the other P - 1 members."""
    r = rng.integers(0, P - 1, size=(1, P))
    return (r + (r >= np.arange(P)))[0]


# ---------------------------------------------------------------------------- PSO
@pytest.mark.parametrize("seed", [0, 1])
def test_pso_two_iterations_follow_the_velocity_equation(seed):
    P, D, c1, c2, w, wd, vc = 5, 3, 1.7, 2.1, 0.9, 0.95, 0.3
    opt = PSO(c1=c1, c2=c2, w=w, w_damping=wd, v_clamp=vc)
    st = opt.init(np.random.default_rng(seed), LO, HI, 1, P, D, cost)
    rng_code = np.random.default_rng(seed)
    rng_code.random((1, P, D))
    for it in (1, 2):
        st = opt.evolve(st, it, 2, rng_code, LO, HI, cost)
    # reference: the same draws (uniform init, then r1, r2 per iteration), the equations in loops
    r0 = np.random.default_rng(seed).random((1, P, D))[0]
    x = [[LO[0, d] + r0[i, d] * (HI[0, d] - LO[0, d]) for d in range(D)] for i in range(P)]
    v = [[0.0] * D for _ in range(P)]
    pb = [list(xi) for xi in x]
    pbf = [f1(np.array(xi)) for xi in x]
    g = list(pb[int(np.argmin(pbf))])
    gf = min(pbf)
    rng = np.random.default_rng(seed)
    rng.random((1, P, D))
    inertia = w
    for _ in range(2):
        r1, r2 = rng.random((1, P, D))[0], rng.random((1, P, D))[0]
        for i in range(P):
            for d in range(D):
                vmax = vc * (HI[0, d] - LO[0, d])
                vi = inertia * v[i][d] + c1 * r1[i, d] * (pb[i][d] - x[i][d]) + c2 * r2[i, d] * (g[d] - x[i][d])
                v[i][d] = min(max(vi, -vmax), vmax)
                x[i][d] = min(max(x[i][d] + v[i][d], LO[0, d]), HI[0, d])
            fi = f1(np.array(x[i]))
            if fi < pbf[i]:
                pb[i], pbf[i] = list(x[i]), fi
        k = int(np.argmin(pbf))
        if pbf[k] < gf:
            g, gf = list(pb[k]), pbf[k]
        inertia *= wd
    got = np.concatenate([st.x[0].ravel(), st.v[0].ravel(), st.pb_x[0].ravel(), st.best_x[0], [st.w]])
    want = np.concatenate([np.ravel(x), np.ravel(v), np.ravel(pb), g, [inertia]])
    assert np.allclose(got, want, rtol=0, atol=1e-14)


# ---------------------------------------------------------------------------- TLBO
@pytest.mark.parametrize("seed", [0, 3])
def test_tlbo_one_iteration_follows_teacher_and_learner_phases(seed):
    P, D = 6, 3
    opt = TLBO()
    rng_code = np.random.default_rng(seed)
    st = opt.init(rng_code, LO, HI, 1, P, D, cost)
    st = opt.evolve(st, 1, 1, rng_code, LO, HI, cost)
    rng = np.random.default_rng(seed)
    r0 = rng.random((1, P, D))[0]
    x = LO[0] + r0 * (HI[0] - LO[0])
    f = np.array([f1(xi) for xi in x])
    # teacher phase: x' = x + r (teacher - T_F mean), T_F in {1, 2}, greedy acceptance
    teacher, mean = x[int(np.argmin(f))].copy(), x.mean(axis=0)
    TF = rng.integers(1, 3, size=(1, P, 1))[0, :, 0]
    r = rng.random((1, P, D))[0]
    for i in range(P):
        xn = np.clip(x[i] + r[i] * (teacher - TF[i] * mean), LO[0], HI[0])
        if f1(xn) < f[i]:
            x[i], f[i] = xn, f1(xn)
    # learner phase: towards a better partner, away from a worse one, greedy acceptance
    partner = _other(rng, P)
    r = rng.random((1, P, D))[0]
    x_old, f_old = x.copy(), f.copy()
    for i in range(P):
        p = partner[i]
        step = (x_old[i] - x_old[p]) if f_old[i] < f_old[p] else (x_old[p] - x_old[i])
        xn = np.clip(x_old[i] + r[i] * step, LO[0], HI[0])
        if f1(xn) < f_old[i]:
            x[i], f[i] = xn, f1(xn)
    np.testing.assert_allclose(st.x[0], x, rtol=0, atol=1e-14, err_msg="positions")
    np.testing.assert_allclose(st.f[0], f, rtol=0, atol=1e-14, err_msg="costs")
    np.testing.assert_allclose(st.best_x[0], x[int(np.argmin(f))], rtol=0, atol=1e-14, err_msg="best position")


# ---------------------------------------------------------------------------- AOA
def _aoa_reference(opt, st0, s, s_max, dr):
    """Eq. 2.15-2.23 member by member (M = 1)."""
    P, D = st0.x.shape[1:]
    x, den, vol, acc = (a[0].copy() for a in (st0.x, st0.den, st0.vol, st0.acc))
    bx, bden, bvol, bacc = (a[0] for a in (st0.best_x, st0.best_den, st0.best_vol, st0.best_acc))
    TF = math.exp((s - s_max) / s_max)                              # eq. 2.16
    dd = math.exp((s_max - s) / s_max) - s / s_max                  # eq. 2.17
    den_n = np.empty_like(den)
    vol_n = np.empty_like(vol)
    acc_n = np.empty_like(acc)
    for i in range(P):
        for j in range(D):
            den_n[i, j] = den[i, j] + dr["r_den"][0, i, j] * (bden[j] - den[i, j])   # eq. 2.15
            vol_n[i, j] = vol[i, j] + dr["r_vol"][0, i, j] * (bvol[j] - vol[i, j])
    explore = TF <= opt.tf_switch
    for i in range(P):
        for j in range(D):
            if explore:
                mr = dr["mr"][0, i]
                acc_n[i, j] = (den[mr, j] + vol[mr, j] * acc[mr, j]) / (den_n[i, j] * vol_n[i, j])   # eq. 2.18
            else:
                acc_n[i, j] = (bden[j] + bvol[j] * bacc[j]) / (den_n[i, j] * vol_n[i, j])            # eq. 2.19
    norm = np.empty_like(acc_n)
    for j in range(D):
        lo_, hi_ = acc_n[:, j].min(), acc_n[:, j].max()
        for i in range(P):
            norm[i, j] = opt.acc_high * (acc_n[i, j] - lo_) / (hi_ - lo_) + opt.acc_low                 # eq. 2.20
    x_new = np.empty_like(x)
    for i in range(P):
        for j in range(D):
            if explore:
                xr = x[dr["pr"][0, i], j]
                v = x[i, j] + opt.c1 * dr["r_pos"][0, i, j] * norm[i, j] * dd * (xr - x[i, j])           # eq. 2.21
            else:
                F = 1.0 if 2 * dr["r_F"][0, i, 0] - opt.c4 <= 0.5 else -1.0                                # eq. 2.23
                v = bx[j] + F * opt.c2 * dr["r_pos"][0, i, j] * norm[i, j] * dd * (opt.c3 * TF * bx[j] - x[i, j])  # 2.22
            x_new[i, j] = min(max(v, LO[0, j]), HI[0, j])
    return x_new, den_n, vol_n, norm, explore


@pytest.mark.parametrize("s, s_max, phase", [(1, 10, True), (2, 10, True), (8, 10, False), (10, 10, False)])
def test_aoa_one_iteration_follows_eq_2_15_to_2_23(s, s_max, phase):
    P, D = 5, 3
    opt = AOA(c1=2.0, c2=6.0, c3=2.0, c4=0.5, acc_low=0.1, acc_high=0.9)
    st = opt.init(np.random.default_rng(4), LO, HI, 1, P, D, cost)
    st0 = st.copy()
    draws = AOA.draw_iter(np.random.default_rng(9), 1, P, D)
    x_new, den, vol, acc, explore = _aoa_reference(opt, st0, s, s_max, draws)
    st = opt.evolve(st, s, s_max, None, LO, HI, cost, draws=draws)
    got = np.concatenate([st.x[0].ravel(), st.den[0].ravel(), st.vol[0].ravel(), st.acc[0].ravel()])
    want = np.concatenate([x_new.ravel(), den.ravel(), vol.ravel(), acc.ravel()])
    assert explore == phase
    assert st.phases[-1] == ("exploration" if phase else "exploitation")
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13, err_msg="x, den, vol, acc")


@pytest.mark.parametrize("s", [2, 9])
def test_aoa_literal_algorithm_1_applies_eq_2_15_again_after_the_acceleration(s):
    # Algorithm 1, lines 15 and 24: the positions come from the first update's accelerations, the
    # second update (two fresh arrays drawn after the iteration's others) is what is kept
    P, D = 5, 3
    opt = AOA(density_updates=2)
    st = opt.init(np.random.default_rng(4), LO, HI, 1, P, D, cost)
    st0 = st.copy()
    rng = np.random.default_rng(9)
    draws = AOA.draw_iter(rng, 1, P, D)
    r_den2, r_vol2 = rng.random((1, P, D)), rng.random((1, P, D))
    x_new, den1, vol1, acc, _ = _aoa_reference(opt, st0, s, 10, draws)
    den2 = den1 + r_den2[0] * (st0.best_den[0] - den1)
    vol2 = vol1 + r_vol2[0] * (st0.best_vol[0] - vol1)
    st = opt.evolve(st, s, 10, np.random.default_rng(9), LO, HI, cost)
    got = np.concatenate([st.x[0].ravel(), st.den[0].ravel(), st.vol[0].ravel(), st.acc[0].ravel()])
    np.testing.assert_allclose(got, np.concatenate([x_new.ravel(), den2.ravel(), vol2.ravel(), acc.ravel()]),
                               rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("value", [0, 3, True, 1.5])
def test_aoa_density_updates_other_than_1_or_2_are_named(value):
    with pytest.raises(errors.InputError) as exc:
        AOA(density_updates=value)
    assert exc.value.field == "density_updates"
    assert exc.value.value == value


def test_the_literal_aoa_refuses_precomputed_draws():
    opt = AOA(density_updates=2)
    st = opt.init(np.random.default_rng(4), LO, HI, 1, 4, 3, cost)
    with pytest.raises(errors.InputError) as exc:
        opt.evolve(st, 1, 10, None, LO, HI, cost, draws=AOA.draw_iter(np.random.default_rng(1), 1, 4, 3))
    assert exc.value.field == "density_updates"
    assert exc.value.value == 2
    assert exc.value.expected == "1 with precomputed draws (the compiled stream)"


def test_aoa_initialisation_is_eq_2_14():
    P, D = 4, 3
    st = AOA().init(np.random.default_rng(2), LO, HI, 1, P, D, cost)
    r = np.random.default_rng(2)
    rx, den, vol, racc = (r.random((1, P, D))[0] for _ in range(4))
    want = np.concatenate([(LO[0] + rx * (HI[0] - LO[0])).ravel(), den.ravel(), vol.ravel(),
                           (LO[0] + racc * (HI[0] - LO[0])).ravel()])
    got = np.concatenate([a[0].ravel() for a in (st.x, st.den, st.vol, st.acc)])
    assert np.allclose(got, want, rtol=0, atol=1e-15)


# --- ties, defaults and the all-inf start ---------------------------------------------------------

@pytest.mark.parametrize("method", ["aoa", "pso", "tlbo"])
def test_on_a_constant_cost_the_best_stays_the_first_initial_member(method):
    # every comparison is strict: an equal cost never replaces the incumbent
    res = minimize(lambda X: np.ones(len(X)), LO[0], HI[0], method=method, population=5, iterations=4, seed=3)
    first = LO[0] + np.random.default_rng(3).random((1, 5, 3))[0, 0] * (HI[0] - LO[0])
    assert np.allclose(res.x, first, rtol=0, atol=1e-15)


@pytest.mark.parametrize("method", ["aoa", "tlbo"])
def test_when_every_cost_is_inf_the_result_is_the_first_initial_member(method):
    res = minimize(lambda X: np.full(len(X), np.inf), LO[0], HI[0], method=method, population=5, iterations=3,
                   seed=8, on_failure="ignore")
    first = LO[0] + np.random.default_rng(8).random((1, 5, 3))[0, 0] * (HI[0] - LO[0])
    np.testing.assert_allclose(res.x, first, rtol=0, atol=1e-15, err_msg="x of a failed problem")
    assert res.success is False


def test_tlbo_greedy_acceptance_keeps_the_population_on_a_constant_cost():
    opt = TLBO()
    rng = np.random.default_rng(0)
    flat = lambda X: np.ones(X.shape[:2])  # noqa: E731
    st = opt.init(rng, LO, HI, 1, 6, 3, flat)
    x0 = st.x.copy()
    st = opt.evolve(st, 1, 1, rng, LO, HI, flat)
    assert np.array_equal(st.x, x0)


def test_minimize_defaults_are_aoa_p8_s10_seed0():
    a = minimize(lambda X: np.sum(X ** 2, axis=1), LO[0], HI[0])
    b = minimize(lambda X: np.sum(X ** 2, axis=1), LO[0], HI[0], method="aoa", population=8, iterations=10, seed=0)
    assert a.method == "AOA"
    assert a.nfev == 88
    assert a.nit == 10
    assert a.seed == 0
    assert np.array_equal(a.x, b.x)


def test_a_cost_returning_a_python_list_is_accepted():
    res = minimize(lambda X: [float(np.sum(x ** 2)) for x in X], LO[0], HI[0], method="pso", seed=1)
    assert res.success and np.isfinite(res.fun)


def test_cost_must_be_callable_message():
    from symctl import errors
    with pytest.raises(errors.InputError) as raised:
        minimize(3.0, LO[0], HI[0])
    assert raised.value.field == "cost"
    assert raised.value.value == "float"
    assert "a callable cost(X) -> one value per member" in raised.value.expected
    with pytest.raises(errors.InputError) as raised:
        minimize(lambda X: np.ones(len(X)), LO[0], HI[0], on_failure="x")
    assert raised.value.field == "on_failure"
    assert raised.value.value == "x"
    assert "one of" in raised.value.expected


def test_minimize_many_defaults_to_eight_members_and_ten_iterations():
    from symctl.optim import minimize_many

    res = minimize_many(lambda X: (X ** 2).sum(-1), [-1.0], [1.0], problems=2)
    assert res.nit == 10
    assert res.nfev == 8 * 11
    assert res.history.shape == (11, 2)


def test_the_failure_message_lists_ten_problems_and_says_there_are_more():
    import warnings

    from symctl.optim import minimize_many

    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        res = minimize_many(lambda X: np.full(X.shape[:2], np.nan), [-1.0], [1.0], problems=12, population=2,
                            iterations=1)
    assert res.message.startswith("AOA: no candidate had a finite cost in problems [0, 1, 2, 3, 4, 5, 6, 7, 8, 9] "
                                  "... of 12 (48 NaN / inf costs in 48 evaluations)") and len(w) == 1


# --- the state --------------------------------------------------------------------------------------

def test_keep_best_carries_the_named_properties_with_the_best_member():
    x = np.arange(12.0).reshape(1, 4, 3)
    st = AOAState(x=x, f=np.array([[3.0, 1.0, 2.0, 5.0]]), best_x=np.zeros((1, 3)), best_f=np.array([2.0]),
                  den=-x, vol=2 * x, acc=x + 1, best_den=np.zeros((1, 3)), best_vol=np.zeros((1, 3)),
                  best_acc=np.zeros((1, 3)))
    st.keep_best(carried=("den",))
    np.testing.assert_array_equal(st.best_den[0], -x[0, 1], err_msg="the best member's density")
    np.testing.assert_array_equal(st.best_vol[0], np.zeros(3), err_msg="a property not carried")
    assert st.best_f[0] == 1.0


def test_keep_best_keeps_the_incumbent_on_a_tie():
    st = PopulationState(x=np.ones((1, 2, 2)), f=np.array([[2.0, 2.0]]), best_x=np.zeros((1, 2)),
                         best_f=np.array([2.0]))
    st.keep_best()
    np.testing.assert_array_equal(st.best_x[0], np.zeros(2), err_msg="incumbent position")


def test_a_state_copy_is_independent():
    st = AOA().init(np.random.default_rng(0), LO, HI, 1, 4, 3, cost)
    twin = st.copy()
    st.x[0, 0, 0] += 1.0
    st.phases.append("exploration")
    assert twin.x[0, 0, 0] == st.x[0, 0, 0] - 1.0
    assert twin.phases == []


def test_the_aoa_phases_reach_the_result_info():
    opt = AOA()
    st = opt.init(np.random.default_rng(0), LO, HI, 1, 4, 3, cost)
    st = opt.evolve(st, 1, 10, np.random.default_rng(1), LO, HI, cost)
    assert st.traces() == {"phases": ["exploration"]}


# --- PSO: hyperparameter ranges, the state after init, ties ------------------------------------------

_PSO_OUTSIDE = [("c1", -0.01), ("c1", 10.01), ("c2", -0.01), ("c2", 10.01), ("w", -0.01), ("w", 2.01),
                ("w_damping", 0.0), ("w_damping", 1.01), ("v_clamp", 0.0), ("v_clamp", 1.01)]
_PSO_BOUNDS = [("c1", 0.0), ("c1", 10.0), ("c2", 0.0), ("c2", 10.0), ("w", 0.0), ("w", 2.0), ("w_damping", 1.0),
               ("v_clamp", 1.0)]


@pytest.mark.parametrize("name, value", _PSO_OUTSIDE)
def test_a_pso_hyperparameter_outside_its_range_names_itself(name, value):
    with pytest.raises(errors.InputError) as raised:
        PSO(**{name: value})
    assert raised.value.field == name
    assert raised.value.value == value


@pytest.mark.parametrize("name, value", _PSO_BOUNDS)
def test_a_pso_hyperparameter_at_its_bound_is_accepted(name, value):
    assert getattr(PSO(**{name: value}), name) == value


@pytest.mark.parametrize("method", [AOA, PSO, TLBO])
def test_after_init_the_state_holds_the_population_s_costs(method):
    st = method().init(np.random.default_rng(1), LO, HI, 1, 4, 3, cost)
    np.testing.assert_array_equal(st.f, cost(st.x), err_msg="costs of the initial population")


def test_pso_velocities_start_at_zero_in_the_population_s_shape():
    st = PSO().init(np.random.default_rng(1), LO, HI, 1, 4, 3, cost)
    assert st.v.shape == (1, 4, 3)
    assert st.v.dtype == np.float64
    assert not st.v.any()


def test_a_pso_personal_best_moves_only_on_a_strict_improvement():
    flat = lambda X: np.ones(X.shape[:2])  # noqa: E731
    opt = PSO()
    st = opt.init(np.random.default_rng(2), LO, HI, 1, 5, 3, flat)
    first = st.pb_x.copy()
    st = opt.evolve(st, 1, 3, np.random.default_rng(3), LO, HI, flat)
    np.testing.assert_array_equal(st.pb_x, first, err_msg="personal bests on a constant cost")


# --- AOA: ties of the phase switch and of eq. 2.23, the start from object 0 ---------------------------

def test_aoa_explores_when_tf_equals_its_switch():
    # s = s_max gives TF = exp(0) = 1 exactly: with tf_switch = 1 eq. 2.16's TF <= switch explores
    opt = AOA(tf_switch=1.0)
    st = opt.init(np.random.default_rng(0), LO, HI, 1, 4, 3, cost)
    st = opt.evolve(st, 5, 5, np.random.default_rng(1), LO, HI, cost)
    assert st.phases == ["exploration"]


def test_aoa_eq_2_23_gives_plus_one_at_its_tie():
    # 2 r_F - C4 = 0.5 exactly (r_F = 0.5, C4 = 0.5): F = +1 (eq. 2.23: T <= 0.5)
    P, D = 5, 3
    opt = AOA(c4=0.5)
    st = opt.init(np.random.default_rng(4), LO, HI, 1, P, D, cost)
    st0 = st.copy()
    draws = AOA.draw_iter(np.random.default_rng(9), 1, P, D)
    draws["r_F"][:] = 0.5
    x_new, *_ = _aoa_reference(opt, st0, 9, 10, draws)
    st = opt.evolve(st, 9, 10, None, LO, HI, cost, draws=draws)
    np.testing.assert_allclose(st.x[0], x_new, rtol=1e-13, atol=1e-13, err_msg="positions with F = +1")


def test_aoa_starts_from_object_0_when_no_cost_is_finite():
    inf = lambda X: np.full(X.shape[:2], np.inf)  # noqa: E731
    st = AOA().init(np.random.default_rng(3), LO, HI, 1, 4, 3, inf)
    np.testing.assert_array_equal(st.best_den, st.den[:, 0], err_msg="density of object 0")
    np.testing.assert_array_equal(st.best_vol, st.vol[:, 0], err_msg="volume of object 0")
    np.testing.assert_array_equal(st.best_acc, st.acc[:, 0], err_msg="acceleration of object 0")
