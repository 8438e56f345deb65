"""Stability reports, the grid search for the largest stable Ts and the integer checks, by value
(issue 10: the mutation run showed these were never checked)."""

from types import SimpleNamespace

import numpy as np
import pytest
from helpers import robot

from symctl import errors
from symctl.stability import check_eso, check_sampled_pid, check_terminal_constraint, max_stable_ts
from symctl.stability.checks import required_ns

GRID = [0.005, 0.01, 0.015, 0.02]


def test_max_stable_ts_is_the_last_grid_point_before_the_first_failure():
    assert max_stable_ts(lambda Ts: Ts < 0.0125, GRID) == 0.01


def test_max_stable_ts_stops_at_the_first_failure_even_if_later_points_pass():
    assert max_stable_ts(lambda Ts: Ts != 0.01, GRID) == 0.005


def test_max_stable_ts_is_zero_when_the_first_point_fails_and_the_last_when_none_does():
    assert max_stable_ts(lambda Ts: False, GRID) == 0.0
    assert max_stable_ts(lambda Ts: True, GRID) == 0.02


def test_max_stable_ts_reads_reports():
    assert max_stable_ts(lambda Ts: SimpleNamespace(stable=Ts <= 0.015), GRID) == 0.015


@pytest.fixture(scope="module")
def report():
    return check_sampled_pid(robot("planar2dof"), [318.0, 134.0], [20.0, 8.0], [0.4, 0.45], 0.01, q=[0.3, -0.2])


def test_report_quantities_from_the_closed_loop_matrix(report):
    ev = np.linalg.eigvals(report.Acl)
    p0 = ev[np.argmax(np.abs(ev))]
    rho = float(np.max(np.abs(ev)))
    got = (report.spectral_radius, report.dominant_frequency_hz, report.growth_rate, report.stable)
    want = (rho, abs(np.angle(p0)) / (2 * np.pi * 0.01), np.log(rho) / 0.01, rho < 1)
    assert np.allclose(got[:3], want[:3], rtol=1e-12) and got[3] == want[3]


def test_report_poles_are_sorted_by_decreasing_modulus(report):
    m = np.abs(report.poles)
    assert np.all(m[:-1] >= m[1:]) and len(report.poles) == 2 * 2 + 2 + 2  # x (4), integrators (2), e_prev (2)


def test_report_dict_mirrors_the_properties(report):
    d = report.to_dict()
    assert d["robot"] == "planar2dof"
    assert d["controller"] == "PID"
    assert d["Ts"] == 0.01
    assert d["q"] == [0.3, -0.2]
    assert d["kp"] == [318.0, 134.0]
    assert d["stable"] == report.stable
    assert d["spectral_radius"] == report.spectral_radius
    assert d["dominant_frequency_hz"] == report.dominant_frequency_hz
    assert d["growth_rate_per_s"] == report.growth_rate
    assert len(d["poles"]) == 8
    assert d["poles"][0] == [report.poles[0].real, report.poles[0].imag]


def test_report_text(report):
    text = str(report).splitlines()
    verdict = "STABLE" if report.stable else "UNSTABLE"
    assert (text[0] == f"Sampled PID loop of planar2dof at q = [0.3, -0.2], Ts = 0.01 s: {verdict}"
            and f"spectral radius {report.spectral_radius:.6f}" in text[1]
            and f"dominant pole at {report.dominant_frequency_hz:.3f} Hz" in text[1]
            and text[2].startswith("  poles: ") and all(t.startswith("  note: ") for t in text[3:])
            and len(text) == 3 + len(report.notes))


def test_report_gains_are_attributes(report):
    assert np.array_equal(report.kd, [0.4, 0.45])
    with pytest.raises(AttributeError):
        report.kv  # noqa: B018


@pytest.mark.parametrize("args, field", [((1.5, 1, 1, 5), "n_y"), ((1, 2.0, 1, 5), "n_u"), ((1, 1, 0, 5), "N_u"),
                                         ((1, 1, 1, True), "N_2"), ((-1, 1, 1, 5), "n_y")])
def test_required_ns_integer_arguments(args, field):
    with pytest.raises(errors.InputError, match=f"^{field}: got"):
        required_ns(*args)


def test_integer_messages_state_the_admissible_range():
    with pytest.raises(errors.InputError) as raised:
        required_ns(1, 1, 0, 5)
    assert raised.value.field == "N_u"
    assert raised.value.value == 0
    assert "an integer >= 1" in raised.value.expected
    with pytest.raises(errors.InputError) as raised:
        check_eso(2.5, w0=10.0)
    assert raised.value.field == "order"
    assert raised.value.value == 2.5
    assert "an integer in [2, 12] (the symbolic" in raised.value.expected


def test_terminal_constraint_verdict_texts():
    a, b = check_terminal_constraint(1, 3, 4, 4, N_s=1, lam=0.0)   # n_y = 1, n_u = 3, N_u = N_2 = 4
    assert a.holds == False
    assert a.condition == "Lemma 1(a) constraint horizon"
    assert a.reason.startswith("condition violated: N_s = 1 < required 4;")
    assert "eq. 3.26: N_s >= n_y + 1 = 2" in a.reason
    assert "eq. 3.28: N_s >= n_u + 1 + N_u - N_2 = 4" in a.reason
    assert b.holds == False
    assert b.reason.startswith("lambda = 0.0 <= 0")
    assert "not guaranteed" in b.reason


def test_terminal_constraint_without_ns_reports_the_requirement():
    (v,) = check_terminal_constraint(2, 1, 1, 4)
    assert v.holds == None
    assert v.reason.startswith("required N_s = 3:")
    assert v.details == {"required": 3}


def test_control_horizon_longer_than_the_prediction_horizon_is_refused():
    with pytest.raises(errors.InputError) as raised:
        required_ns(1, 1, 5, 2)
    assert raised.value.field == "N_u"
    assert raised.value.value == 5
    assert "a control horizon N_u <= N_2 = 2" in raised.value.expected


# --- the symbolic self-checks must be able to fail (fault injection) ----------------------------

@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_bandwidth_identity_detects_a_wrong_coefficient(monkeypatch, k):
    # a characteristic polynomial wrong in one coefficient only (here c_k + 1e-3 w0^2, zero at w0 = 0):
    # every coefficient and every evaluation point 1..n+1 must be checked to see it
    import symctl.stability.checks as chk
    real = chk._charpoly_sx

    def wrong(A, s, n):
        c = real(A, s, n)
        w0 = ca.symvar(A)[0] if ca.symvar(A) else 0
        c[k] = c[k] + 1e-3 * w0 ** 2
        return c
    import casadi as ca
    monkeypatch.setattr(chk, "_charpoly_sx", wrong)
    ok, _, _ = chk._bandwidth_identity(3)
    assert ok is False


def test_bandwidth_identity_checks_the_last_evaluation_point(monkeypatch):
    # a defect that vanishes at w0 = 1, 2, 3 but not at w0 = 4 = n + 1
    import casadi as ca

    import symctl.stability.checks as chk
    real = chk._charpoly_sx

    def wrong(A, s, n):
        c = real(A, s, n)
        w0 = ca.symvar(A)[0]
        c[-1] = c[-1] + (w0 - 1) * (w0 - 2) * (w0 - 3)
        return c
    monkeypatch.setattr(chk, "_charpoly_sx", wrong)
    assert chk._bandwidth_identity(3)[0] is False


def test_routh_homogeneity_verdict_detects_a_non_homogeneous_column(monkeypatch):
    # check (b) for the bandwidth family relies on each Routh entry being c_k w0^m_k with c_k > 0
    import symctl.stability.checks as chk
    real = chk.routh_first_column

    def wrong(coeffs):
        col = real(coeffs)
        col[2] = col[2] + 1.0   # not a monomial in w0 any more
        return col
    monkeypatch.setattr(chk, "routh_first_column", wrong)
    rep = check_eso(3, w0=10.0)
    v = [x for x in rep.verdicts if x.condition.startswith("(b) Routh-Hurwitz, bandwidth")][0]
    assert v.holds is False


@pytest.mark.parametrize("field, kw", [("kp", {"kp": [1.0, 2.0, 3.0]}), ("ki", {"ki": [np.nan, 1.0]}),
                                       ("kd", {"kd": "x"}), ("q", {"q": [0.1, 0.2, 0.3]}), ("dq", {"dq": [0.0, np.inf]})])
def test_sampled_pid_arguments_name_the_field(field, kw):
    args = {"kp": 10.0, "ki": 1.0, "kd": 0.1, **kw}
    q, dq = args.pop("q", None), args.pop("dq", None)
    with pytest.raises(errors.InputError, match=f"^{field}: got"):
        check_sampled_pid(robot("planar2dof"), args["kp"], args["ki"], args["kd"], 0.01, q=q, dq=dq)


@pytest.mark.parametrize("Ts", [0.0, -0.01, np.nan, "0.01", True])
def test_sampled_loop_sampling_time_is_checked(Ts):
    with pytest.raises(errors.InputError) as exc:
        check_sampled_pid(robot("planar2dof"), 10.0, 1.0, 0.1, Ts)
    assert exc.value.field == "Ts"
    assert exc.value.expected.startswith("a positive sampling time in seconds")


# -- the contracts of the sampled-loop checks ----------------------------------------------------

@pytest.mark.parametrize("check", [None, 3, "check_sampled_pid"])
def test_max_stable_ts_refuses_a_check_that_is_not_callable(check):
    with pytest.raises(errors.InputError) as exc:
        max_stable_ts(check, GRID)
    assert exc.value.field == "check"


@pytest.mark.parametrize("grid, error", [([], errors.ShapeError), ([[0.001, 0.002]], errors.ShapeError),
                                         ([0.002, 0.001], errors.InputError), ([0.001, 0.001], errors.InputError),
                                         ([0.0, 0.001], errors.InputError), ([0.001, np.nan], errors.NonFiniteError),
                                         ("0.001", errors.InputError)])
def test_max_stable_ts_refuses_a_grid_that_is_not_increasing_positive_and_1d(grid, error):
    with pytest.raises(error) as exc:
        max_stable_ts(lambda Ts: True, grid)
    assert exc.value.field == "Ts_grid"


def test_max_stable_ts_never_calls_the_check_on_a_bad_grid():
    calls = []
    with pytest.raises(errors.InputError):
        max_stable_ts(lambda Ts: calls.append(Ts) or True, [0.001, 0.003, 0.002])
    assert calls == []


@pytest.mark.parametrize("Ts", [np.int64(1), np.float32(0.01), np.float64(0.01), 1])
def test_the_sampled_checks_take_any_real_numpy_scalar(Ts):
    from symctl.stability import check_sampled_ctc

    pid = check_sampled_pid(robot("planar2dof"), 10.0, 1.0, 0.1, Ts)
    ctc = check_sampled_ctc(robot("planar2dof"), 100.0, 20.0, Ts)
    assert pid.Ts == float(Ts)
    assert ctc.Ts == float(Ts)


@pytest.mark.parametrize("Ts", [True, np.True_, "0.01", b"0.01", 0.01j, None])
def test_the_sampled_ctc_check_refuses_bools_and_strings(Ts):
    from symctl.stability import check_sampled_ctc

    with pytest.raises(errors.InputError) as exc:
        check_sampled_ctc(robot("planar2dof"), 100.0, 20.0, Ts)
    assert exc.value.field == "Ts"


def test_the_sampled_ctc_check_refuses_a_model_of_other_joints():
    from symctl.stability import check_sampled_ctc

    with pytest.raises(errors.ShapeError) as exc:
        check_sampled_ctc(robot("planar2dof"), 100.0, 20.0, 0.001, model=robot("scara3dof"))
    assert exc.value.field == "model"
    assert exc.value.value == "a model of 3 joints"


@pytest.mark.parametrize("model", ["planar2dof", 3, object()])
def test_the_sampled_ctc_check_refuses_a_model_that_is_not_a_robot(model):
    from symctl.stability import check_sampled_ctc

    with pytest.raises(errors.InputError) as exc:
        check_sampled_ctc(robot("planar2dof"), 100.0, 20.0, 0.001, model=model)
    assert exc.value.field == "model"
    assert exc.value.value == type(model).__name__


def test_the_sampled_ctc_check_takes_a_model_with_another_payload():
    from symctl.stability import check_sampled_ctc

    other = check_sampled_ctc(robot("planar2dof"), 100.0, 20.0, 0.001, model=robot("planar2dof", payload=2.0))
    same = check_sampled_ctc(robot("planar2dof"), 100.0, 20.0, 0.001)
    assert not np.allclose(other.Acl, same.Acl)


@pytest.mark.parametrize("plant", ["planar2dof", None, 2.0])
def test_the_sampled_checks_refuse_a_plant_that_is_not_a_robot(plant):
    with pytest.raises(errors.InputError) as exc:
        check_sampled_pid(plant, 10.0, 1.0, 0.1, 0.01)
    assert exc.value.field == "robot"
    assert exc.value.value == type(plant).__name__


@pytest.mark.parametrize("Ts", [np.int64(1), np.float32(0.01)])
def test_check_eso_takes_numpy_scalars(Ts):
    assert check_eso(3, w0=10.0, Ts=Ts).Ts == float(Ts)


@pytest.mark.parametrize("Ts", [True, "0.01", np.True_])
def test_check_eso_refuses_a_bool_or_string_sampling_time(Ts):
    with pytest.raises(errors.InputError) as exc:
        check_eso(3, w0=10.0, Ts=Ts)
    assert exc.value.field == "Ts"


@pytest.mark.parametrize("grid, value, expected", [
    ([0.001, 0.003, 0.002], "0.003 then 0.002 at index 1", "a strictly increasing grid"),
    ([0.002, 0.002], "0.002 then 0.002 at index 0", "a strictly increasing grid"),
    ([-0.001, 0.001], -0.001, "positive sampling times"),
])
def test_a_bad_grid_names_where_it_fails_and_what_was_expected(grid, value, expected):
    with pytest.raises(errors.InputError) as exc:
        max_stable_ts(lambda Ts: True, grid)
    assert exc.value.value == value
    assert exc.value.expected == expected


@pytest.mark.parametrize("grid, shape", [([], (0,)), ([[0.001], [0.002]], (2, 1))])
def test_a_grid_of_the_wrong_shape_names_its_shape(grid, shape):
    with pytest.raises(errors.ShapeError) as exc:
        max_stable_ts(lambda Ts: True, grid)
    assert exc.value.value == shape
    assert exc.value.expected == "(k,) with k >= 1 sampling times"


def test_a_grid_with_nan_says_it_wants_finite_sampling_times():
    with pytest.raises(errors.NonFiniteError) as exc:
        max_stable_ts(lambda Ts: True, [0.001, np.nan])
    assert exc.value.expected == "finite sampling times (no NaN / inf)"


def test_a_check_that_is_not_callable_names_its_type_and_the_expected_form():
    with pytest.raises(errors.InputError) as exc:
        max_stable_ts(0.5, GRID)
    assert exc.value.value == "float"
    assert exc.value.expected == ("a callable Ts -> report (or bool), e.g. lambda Ts: "
                                                              "check_sampled_pid(robot, kp, ki, kd, Ts)")


def test_a_plant_that_is_not_a_robot_names_the_check_it_was_given_to():
    from symctl.stability import check_sampled_ctc

    with pytest.raises(errors.InputError) as exc:
        check_sampled_ctc("planar2dof", 100.0, 20.0, 0.001)
    assert exc.value.expected == "a symctl Robot (symctl.load_robot(...)) for check_sampled_ctc"
