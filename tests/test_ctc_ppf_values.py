"""CTC and the prescribed-performance funnel by value (issue 10): the CTC law against the
robot's own M, nle and friction functions evaluated separately (and per-run gains / the model's
parameters), eq. 4.10's funnel values written out, eq. 4.7's transform and its inverse."""

import numpy as np
import pytest
from helpers import robot

from symctl.control import CTC
from symctl.control.ppf import PPF, THESIS_4_10, inverse_transform, transformed_error
from symctl.traj import Reference


@pytest.mark.parametrize("friction", [True, False])
def test_ctc_law_is_m_times_the_pd_acceleration_plus_nle_plus_friction(friction):
    r = robot("planar2dof")
    rng = np.random.default_rng(2)
    B, n = 3, 2
    q, dq = rng.uniform(-1, 1, (B, n)), rng.uniform(-1, 1, (B, n))
    qr, dqr, ddqr = rng.uniform(-1, 1, (1, n)), rng.uniform(-1, 1, (1, n)), rng.uniform(-1, 1, (1, n))
    kp, kv = rng.uniform(10, 100, (B, n)), rng.uniform(1, 20, (B, n))
    p = np.array(r.nominal_parameters, float)
    p[0] += 0.3  # the model's payload differs from the nominal one: the law must use these parameters
    ref = Reference(np.array([0.0, 0.01]), np.vstack([qr, qr]), np.vstack([dqr, dqr]), np.vstack([ddqr, ddqr]))
    c = CTC(r, kp, kv, friction=friction, model_parameters=p, backend="vm")
    c.reset(B)
    tau = c.step(0, q, dq, ref)
    want = []
    for b in range(B):
        v = ddqr[0] + kv[b] * (dqr[0] - dq[b]) + kp[b] * (qr[0] - q[b])
        M = np.asarray(r.parametric.mass_matrix(q[b], p))
        h = np.asarray(r.parametric.nle(q[b], dq[b], p)).ravel()
        f = np.asarray(r.friction(dq[b])).ravel() if friction else 0.0
        want.append(M @ v + h + f)
    assert float(np.abs(tau - np.array(want)).max()) < 1e-12


def test_ctc_description_names_gains_friction_and_model_parameters():
    r = robot("planar2dof")
    d = CTC(r, [100.0, 50.0], 20.0, friction=False).describe()
    assert d == {"name": "CTC", "model": r.name, "kp": [100.0, 50.0], "kv": 20.0, "friction": False,
                 "model_parameters": np.asarray(r.nominal_parameters).tolist()}


def test_thesis_funnel_eq_4_10_written_out():
    t = np.array([0.0, 1.0, 5.0, 30.0])
    want = np.stack([np.exp(-t / 5) + 0.1, np.exp(-t / 4) + 0.15, 1.2 * np.exp(-t / 5) + 0.2, np.exp(-t / 6) + 0.15],
                    axis=1)
    assert THESIS_4_10.n == 4
    assert float(np.abs(THESIS_4_10(t) - want).max()) < 1e-15
    assert THESIS_4_10(0.0).shape == (4,)


def test_transform_and_inverse():
    eta = np.array([0.5, 2.0])
    e = np.array([0.25, -1.5])
    eps = transformed_error(e, eta)
    assert np.allclose(eps, [np.arctanh(0.5), np.arctanh(-0.75)], atol=1e-15)
    assert np.allclose(inverse_transform(eps, eta), e, atol=1e-15)


def test_funnel_with_one_joint_and_the_boundary_of_the_transform():
    f = PPF(1.0, 0.1, 2.0)
    from symctl import errors

    with pytest.raises(errors.InputError) as raised:
        transformed_error(np.array([1.0]), np.array([1.0]))
    assert raised.value.field == "e / eta"
    assert raised.value.value == 1.0
    assert f.n == 1
    assert float(f(0.0)[0]) == 1.0
    assert float(f(np.log(2) / 2)[0]) == 0.55
