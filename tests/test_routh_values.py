"""Routh-Hurwitz against numpy.roots and python-control poles, including the awkward cases (issue 10).

Random monic polynomials were already tested; these add negative leading coefficients, zero
coefficients, marginal (imaginary-axis) roots, polynomials built from chosen roots, and the
Routh column itself against closed forms.
"""

import numpy as np
import pytest

from symctl.stability.routh import is_hurwitz_routh, routh_first_column


def _hurwitz_by_roots(c):
    return bool(np.all(np.roots(c).real < 0))


@pytest.mark.parametrize("seed", range(4))
def test_random_non_monic_and_negative_leading(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        n = int(rng.integers(1, 7))
        c = rng.uniform(-1, 5, n + 1)
        c[0] = rng.choice([-1, 1]) * rng.uniform(0.1, 3)
        assert is_hurwitz_routh(c) == _hurwitz_by_roots(c), c


@pytest.mark.parametrize("seed", range(4))
def test_polynomials_built_from_chosen_roots(seed):
    # roots drawn on both sides of the imaginary axis, at least 0.05 away from it
    rng = np.random.default_rng(100 + seed)
    for _ in range(100):
        k = int(rng.integers(1, 4))
        re = rng.uniform(0.05, 3, k) * rng.choice([-1, 1], k)
        im = rng.uniform(0, 3, k)
        roots = np.concatenate([re + 1j * im, re - 1j * im])
        c = np.real(np.poly(roots)) * rng.uniform(-2, 2)
        assert is_hurwitz_routh(c) == bool(np.all(re < 0))


@pytest.mark.parametrize("c", [[1, 0, 1], [1, 1, 0], [1, 0, 4, 0], [1, 1, 1, 1], [1, 2, 0, 2], [-1, 0, -1],
                               [1, 0], [2, 4, 0, 0]])
def test_marginal_and_zero_coefficient_polynomials_are_not_hurwitz(c):
    # s^2 + 1, s (s + 1), s (s^2 + 4), (s + 1)(s^2 + 1), a zero middle coefficient, ...
    assert is_hurwitz_routh(c) is False


@pytest.mark.parametrize("c", [[1, 1], [3, 2], [-1, -3, -2], [1, 3, 3, 1], [2, 1, 2, 0.5]])
def test_stable_polynomials_of_any_sign_and_scale(c):
    assert is_hurwitz_routh(c) == True
    assert _hurwitz_by_roots(c) == True


def test_first_column_of_a_cubic_in_closed_form():
    # a0 s^3 + a1 s^2 + a2 s + a3: column [a0, a1, (a1 a2 - a0 a3) / a1, a3]
    a0, a1, a2, a3 = 2.0, 3.0, 5.0, 7.0
    assert np.allclose(routh_first_column([a0, a1, a2, a3]), [a0, a1, (a1 * a2 - a0 * a3) / a1, a3], rtol=1e-15)


def test_first_column_of_a_quartic_in_closed_form():
    a = [1.0, 2.0, 3.0, 4.0, 5.0]
    b1 = (a[1] * a[2] - a[0] * a[3]) / a[1]          # 1
    b2 = (a[1] * a[4] - a[0] * 0.0) / a[1]            # 5
    c1 = (b1 * a[3] - a[1] * b2) / b1                 # -6
    assert np.allclose(routh_first_column(a), [1.0, 2.0, b1, c1, b2], rtol=1e-15)


def test_sign_changes_count_right_half_plane_roots():
    # Routh's theorem: the number of sign changes in the first column = roots with Re > 0
    rng = np.random.default_rng(7)
    for _ in range(200):
        c = np.concatenate([[1.0], rng.uniform(-3, 3, int(rng.integers(2, 6)))])
        col = np.asarray(routh_first_column(list(c)), float)
        if np.any(np.abs(col) < 1e-9):
            continue  # singular case: the theorem needs the epsilon method
        changes = int(np.sum(np.sign(col[:-1]) != np.sign(col[1:])))
        assert changes == int(np.sum(np.roots(c).real > 0)), c


def test_agrees_with_python_control_poles_of_random_state_matrices():
    import control

    rng = np.random.default_rng(3)
    for _ in range(100):
        A = rng.normal(size=(4, 4)) - rng.uniform(0, 2) * np.eye(4)
        poles = control.ss(A, np.zeros((4, 1)), np.eye(4)[:1], 0).poles()
        assert is_hurwitz_routh(np.real(np.poly(A))) == bool(np.all(poles.real < 0))
