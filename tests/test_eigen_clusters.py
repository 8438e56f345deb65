"""symctl.stability.eigen: multiple eigenvalues reported by the centroid of their computed cluster,
against closed forms (the companion matrix of (s + w)^n, Jordan blocks under a random orthogonal
similarity, well-separated diagonal spectra)."""

from math import comb

import numpy as np
import pytest
from scipy.stats import ortho_group

from symctl.stability.checks import eso_error_matrix
from symctl.stability.eigen import eigen_clusters, error_estimates, resolved_eigenvalues


def jordan(lam, k):
    return lam * np.eye(k) + np.eye(k, k=1)


def rotated(A, seed):
    Q = ortho_group.rvs(A.shape[0], random_state=seed)
    return Q.T @ A @ Q


@pytest.mark.parametrize("n", [2, 3, 4, 5])
@pytest.mark.parametrize("w", [3.0, 80.0, 250.0])
def test_the_bandwidth_eso_is_one_n_fold_pole_at_minus_w(n, w):
    A = eso_error_matrix([comb(n, i) * w**i for i in range(1, n + 1)])
    (c,) = eigen_clusters(A)
    assert c.multiplicity == n
    assert abs(c.value + w) <= 1e-9 * w
    assert c.value.imag == 0.0


@pytest.mark.parametrize("seed", range(4))
def test_a_jordan_block_under_a_random_rotation_is_one_cluster_at_its_eigenvalue(seed):
    lam = np.random.default_rng(seed).uniform(-3.0, 3.0)
    (c,) = eigen_clusters(rotated(jordan(lam, 4), seed))
    assert c.multiplicity == 4 and abs(c.value - lam) <= 1e-10 * max(1.0, abs(lam))


def test_a_mixed_spectrum_keeps_its_simple_eigenvalues_and_merges_the_multiple_one():
    A = np.zeros((6, 6))
    A[:3, :3] = jordan(-2.0, 3)
    A[3:, 3:] = np.diag([-5.0, -7.0, -2.5])
    cl = eigen_clusters(rotated(A, 7))
    got = sorted((c.multiplicity, round(c.value.real, 9)) for c in cl)
    assert got == [(1, -7.0), (1, -5.0), (1, -2.5), (3, -2.0)]


@pytest.mark.parametrize("gap", [1e-3, 1e-6, 1e-9])
def test_close_but_well_conditioned_eigenvalues_stay_apart(gap):
    A = rotated(np.diag([1.0, 1.0 + gap, 3.0]), 2)
    assert sorted(c.multiplicity for c in eigen_clusters(A)) == [1, 1, 1]


def test_simple_eigenvalues_are_returned_as_computed():
    A = np.random.default_rng(3).normal(size=(7, 7))
    assert np.array_equal(resolved_eigenvalues(A), np.linalg.eigvals(A).astype(complex))


def test_the_resolved_values_do_not_depend_on_the_rounding_path_but_the_raw_ones_do():
    """Two orthogonally similar copies of the ESO matrix round differently (as two CPUs' BLAS
    kernels do): the computed poles differ in the 4th digit, the resolved ones to 1e-9."""
    A = eso_error_matrix([comb(4, i) * 80.0**i for i in range(1, 5)])
    B = rotated(A, 5)
    raw = np.sort_complex(np.linalg.eigvals(A)) - np.sort_complex(np.linalg.eigvals(B))
    res = resolved_eigenvalues(A) - resolved_eigenvalues(B)
    assert np.max(np.abs(raw)) > 1e-5 and np.max(np.abs(res)) <= 1e-9 * 80


def test_given_eigenvalues_are_clustered_with_the_estimates_of_their_nearest_lapack_values():
    A = rotated(jordan(0.5, 3), 1)
    lam = np.linalg.eigvals(A)[::-1]  # another order, as another library may return them
    assert np.allclose(resolved_eigenvalues(A, lam), 0.5, atol=1e-10)


def test_error_estimates_are_eps_norm_times_the_condition_number():
    """A normal matrix has cond = 1 for every eigenvalue: estimate eps ||A||."""
    A = rotated(np.diag([1.0, -2.0, 4.0]), 9)
    _, err = error_estimates(A)
    assert np.allclose(err, np.finfo(float).eps * 4.0, rtol=1e-6)


def test_an_empty_matrix_has_no_clusters():
    assert eigen_clusters(np.zeros((0, 0))) == [] and resolved_eigenvalues(np.zeros((0, 0))).size == 0


def test_given_eigenvalues_are_the_ones_clustered():
    """A cluster's centroid is the mean of the values given, not of numpy's own."""
    A = rotated(jordan(0.5, 3), 4)
    lam = np.linalg.eigvals(A) + 1e-9
    (c,) = eigen_clusters(A, lam)
    assert c.value == complex(np.mean(lam).real, 0.0)


def test_the_spread_is_the_largest_distance_between_two_members():
    A = rotated(jordan(0.5, 3), 4)
    lam = np.array([0.5 + 2e-6, 0.5 - 1e-6, 0.5 + 0.5e-6])
    cl = eigen_clusters(A, lam)
    single = eigen_clusters(np.diag([1.0, 3.0]))
    assert len(cl) == 1
    assert cl[0].spread == pytest.approx(3e-6, rel=1e-9)
    assert [c.spread for c in single] == [0.0, 0.0]


def test_a_cluster_across_the_real_axis_is_real_whatever_the_order_of_its_members():
    """Members on both sides of the real axis given interleaved (as another library may order
    them): their imaginary parts no longer cancel exactly in the sum (2e-21 here), the centroid is
    still real."""
    A = rotated(jordan(-1.3, 4), 6)
    lam = np.linalg.eigvals(A)
    lam = lam[np.argsort(lam.imag)][[0, 3, 1, 2]] + np.array([1e-7j, 3e-7j, -1e-7j, -3e-7j])
    (c,) = eigen_clusters(A, lam)
    assert c.value.imag == 0.0 and np.all(resolved_eigenvalues(A, lam).imag == 0.0)


def test_a_multiple_complex_pair_keeps_its_imaginary_part():
    """Two 2-fold eigenvalues -1 +- 2i (a real matrix): two clusters, centroids -1 +- 2i."""
    J = np.array([[-1.0, 2.0, 1.0, 0.0], [-2.0, -1.0, 0.0, 1.0], [0.0, 0.0, -1.0, 2.0], [0.0, 0.0, -2.0, -1.0]])
    cl = eigen_clusters(rotated(J, 8))
    got = sorted((c.multiplicity, round(c.value.real, 8), round(c.value.imag, 8)) for c in cl)
    assert got == [(2, -1.0, -2.0), (2, -1.0, 2.0)]


def test_a_cluster_on_one_side_of_the_real_axis_stays_complex():
    """Members 1 + 1e-9 i and 1 + 3e-9 i (unresolved: the defective block's estimates are ~1e-8):
    the centroid 1 + 2e-9 i is not on the axis the members do not straddle."""
    A = rotated(jordan(1.0, 2), 3)
    (c,) = eigen_clusters(A, np.array([1 + 1e-9j, 1 + 3e-9j]))
    assert c.value == pytest.approx(1 + 2e-9j, rel=0, abs=1e-15) and c.value.imag > 0
