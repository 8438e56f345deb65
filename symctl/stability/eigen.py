"""Eigenvalues as they can be known in double precision: clusters of a multiple eigenvalue.

A k-fold defective eigenvalue (the bandwidth ESO's (s + w0)^n, a deadbeat loop) is computed by
LAPACK as k values scattered around it by about (eps ||A||)^(1/k): for the order-4 ESO at w0 = 80
that is ~0.01, so the sixth digit of each computed pole depends on the BLAS kernels of the CPU
and is noise.  Each computed eigenvalue's first-order error estimate is eps ||A||_2 cond(lambda)
(cond = ||y|| ||x|| / |y^H x| from its left and right eigenvectors, Wilkinson).  For a k-fold
defective eigenvalue this estimate and the scatter of the computed members are both of the order
(eps ||A||)^(1/k), within a small factor: two computed eigenvalues closer than 10 times the
geometric mean of their estimates are not resolved and belong to one cluster (simple eigenvalues
have estimates near eps ||A||, so only values equal to ~14 digits merge).  The centroid of a
cluster is accurate to about eps ||A|| (the trace of an invariant subspace), so a report states the
centroid with the cluster's multiplicity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["EigenCluster", "eigen_clusters", "resolved_eigenvalues", "resolve", "error_estimates", "LINK"]

#: two computed eigenvalues are one cluster when closer than LINK x the geometric mean of their
#: first-order error estimates (the estimate and a defective cluster's scatter agree to a small factor)
LINK = 10.0


@dataclass(frozen=True)
class EigenCluster:
    value: complex  #: the centroid of the computed eigenvalues in the cluster
    multiplicity: int  #: how many computed eigenvalues it holds
    spread: float  #: the largest distance between two computed members (0 for a single one)


def error_estimates(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The eigenvalues of ``A`` (as :func:`numpy.linalg.eigvals` computes them: LAPACK geev) and
    their first-order error estimates eps ||A||_2 cond(lambda)."""
    from scipy.linalg import eig

    A = np.asarray(A, dtype=float) if not np.iscomplexobj(A) else np.asarray(A)
    if A.size == 0:
        return np.zeros(0, complex), np.zeros(0)
    w, vl, vr = eig(A, left=True, right=True)
    with np.errstate(divide="ignore"):
        cond = np.linalg.norm(vl, axis=0) * np.linalg.norm(vr, axis=0) / np.abs(np.sum(vl.conj() * vr, axis=0))
    return w.astype(complex), np.finfo(float).eps * float(np.linalg.norm(A, 2)) * cond


def _labels(lam: np.ndarray, err: np.ndarray) -> np.ndarray:
    """Single-linkage cluster labels (the index of each cluster's first member): i and j are
    linked when |lam_i - lam_j| <= LINK sqrt(err_i err_j)."""
    label = -np.ones(lam.size, dtype=int)
    for i in range(lam.size):  # flood-fill the chain of unresolved neighbours
        if label[i] >= 0:
            continue
        label[i] = i
        stack = [i]
        while stack:
            j = stack.pop()
            near = np.flatnonzero((label < 0) & (np.abs(lam - lam[j]) <= LINK * np.sqrt(err * err[j])))
            label[near] = i
            stack.extend(near.tolist())
    return label


def _matched(A, eigenvalues):
    """The computed eigenvalues (``eigenvalues`` when given, e.g. python-control's, each with the
    error estimate of the nearest LAPACK eigenvalue) and their estimates."""
    w, err = error_estimates(A)
    if eigenvalues is None:
        return w, err
    lam = np.asarray(eigenvalues).astype(complex).ravel()
    near = np.argmin(np.abs(lam[:, None] - w[None, :]), axis=1) if w.size else np.zeros(0, int)
    return lam, err[near]


def _spread(members: np.ndarray) -> float:
    return float(np.max(np.abs(members[:, None] - members[None, :])))


def _centroid(members: np.ndarray) -> complex:
    """The cluster's mean; real when the cluster straddles the real axis (a real matrix's conjugate
    members: their imaginary parts cancel up to the rounding of the summation order)."""
    c = complex(np.mean(members))
    return complex(c.real, 0.0) if abs(c.imag) <= 0.5 * _spread(members) else c


def resolve(A: np.ndarray, eigenvalues=None) -> tuple[np.ndarray, list[EigenCluster]]:
    """``(resolved, clusters)`` from one clustering: :func:`resolved_eigenvalues` and
    :func:`eigen_clusters` of the same computed values (one LAPACK call with eigenvectors)."""
    lam, err = _matched(np.asarray(A), eigenvalues)
    label = _labels(lam, err)
    resolved, clusters = lam.copy(), []
    for root in dict.fromkeys(label.tolist()):
        sel = label == root
        m = lam[sel]
        c = _centroid(m)
        if m.size > 1:
            resolved[sel] = c
        clusters.append(EigenCluster(c, int(m.size), _spread(m)))
    return resolved, clusters


def eigen_clusters(A: np.ndarray, eigenvalues=None) -> list[EigenCluster]:
    """The eigenvalues of ``A`` grouped into clusters of unresolved values, in the order of their
    first member.  ``eigenvalues``: values already computed (e.g. by python-control), clustered
    instead of numpy's."""
    return resolve(A, eigenvalues)[1]


def resolved_eigenvalues(A: np.ndarray, eigenvalues=None) -> np.ndarray:
    """The eigenvalues of ``A``, each member of a cluster replaced by the cluster's centroid
    (complex array, n entries, in the order computed; ``eigenvalues`` as in :func:`eigen_clusters`)."""
    return resolve(A, eigenvalues)[0]
