"""Sampled-loop reports carry the matrices they were computed from (issue 10): A, B from the
linearisation, Ad, Bd equal scipy's ZOH of them, the closed loop's poles are Acl's eigenvalues."""

import numpy as np
import pytest
from helpers import robot

from symctl.stability import check_sampled_ctc, check_sampled_pid
from symctl.symbolic.linearize import linearize_at


@pytest.mark.parametrize("kind", ["pid", "ctc"])
def test_report_matrices_are_the_linearisation_and_its_zoh(kind):
    r = robot("planar2dof")
    q, Ts = np.array([0.3, -0.2]), 0.01
    rep = (check_sampled_pid(r, [40.0, 50.0], [12.0, 20.0], [0.03, 0.01], Ts, q=q) if kind == "pid"
           else check_sampled_ctc(r, [600.0, 500.0], [50.0, 40.0], Ts, q=q))
    A, B, _ = linearize_at(r, q)
    from scipy.signal import cont2discrete  # (here: scipy.signal costs ~1 s to import at collection)

    Ad, Bd, *_ = cont2discrete((A, B, np.eye(4), np.zeros((4, 2))), Ts, method="zoh")
    ev = np.linalg.eigvals(rep.Acl)
    assert (np.allclose(rep.A, A, atol=1e-12), np.allclose(rep.B, B, atol=1e-12), np.allclose(rep.Ad, Ad, atol=1e-10),
            np.allclose(rep.Bd, Bd, atol=1e-12), np.allclose(np.sort_complex(ev), np.sort_complex(rep.poles), atol=1e-10),
            rep.dq.tolist(), rep.q.tolist()) == (True,) * 5 + ([0.0, 0.0], [0.3, -0.2])


def test_report_gains_are_attributes_and_an_unknown_attribute_names_itself():
    rep = check_sampled_ctc(robot("planar2dof"), 600.0, 50.0, 0.01)
    with pytest.raises(AttributeError, match="^nosuch$"):
        rep.nosuch
    assert rep.kp.tolist() == [600.0, 600.0]
    assert rep.kv.tolist() == [50.0, 50.0]
    assert sorted(rep.gains) == ["kp", "kv"]
