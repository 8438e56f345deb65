"""Vectorised two-input Mamdani fuzzy controller (thesis section 4.3.3).

Inputs: the error e and its change de, each normalised by an input gain and clipped to the
universe [-1, 1]; memberships N / Z / P (triangles).  Output: NB / NS / Z / PS / PB (triangles
on [-1, 1]) scaled by an output gain.  Rule base: thesis Table 4.4.  Inference: min for AND and
implication, max for aggregation, centre of gravity for defuzzification.

The centre of gravity is computed *exactly* for the piecewise-linear aggregated membership: we
evaluate it at every point where it can have a kink (term vertices, pairwise intersections of
term edges, and the intersections of every rule strength level with every edge) and integrate
the linear pieces in closed form.  With a fine enough universe this is what scikit-fuzzy's
``ControlSystem`` computes; ours needs no grid and is vectorised over any batch shape.

The thesis's membership figures (4.9, 4.10) are missing from the text: the default shapes below
(ASSUMPTION) are evenly spaced triangles with shoulders at the universe ends; the input / output
gains are the tunable parameters (they move the breakpoints in physical units).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from symctl.errors import InputError

__all__ = ["Mamdani", "TABLE_4_4", "DEFAULT_INPUT_MF", "DEFAULT_OUTPUT_MF"]

#: Table 4.4: rows e in (N, Z, P), columns de in (N, Z, P) -> output term
TABLE_4_4 = (("NS", "NS", "NB"),
             ("Z", "Z", "Z"),
             ("PB", "PS", "PS"))
INPUT_TERMS = ("N", "Z", "P")
OUTPUT_TERMS = ("NB", "NS", "Z", "PS", "PB")
DEFAULT_INPUT_MF = {"N": (-1.0, -1.0, 0.0), "Z": (-1.0, 0.0, 1.0), "P": (0.0, 1.0, 1.0)}
DEFAULT_OUTPUT_MF = {"NB": (-1.0, -1.0, -0.5), "NS": (-1.0, -0.5, 0.0), "Z": (-0.5, 0.0, 0.5),
                     "PS": (0.0, 0.5, 1.0), "PB": (0.5, 1.0, 1.0)}


def trimf(x, abc):
    """Triangle membership (a <= b <= c; a == b or b == c gives a shoulder)."""
    a, b, c = abc
    x = np.asarray(x, float)
    up = np.where(b > a, (x - a) / (b - a if b > a else 1.0), (x >= a).astype(float))
    down = np.where(c > b, (c - x) / (c - b if c > b else 1.0), (x <= c).astype(float))
    return np.clip(np.minimum(up, down), 0.0, 1.0)


def _check_tri(name, abc):
    a, b, c = (float(v) for v in abc)
    if not (a <= b <= c) or a == c:
        raise InputError(name, abc, "a triangle (a, b, c) with a <= b <= c and a < c")
    return a, b, c


@dataclass
class Mamdani:
    """Two-input, one-output Mamdani system on normalised universes [-1, 1]."""

    input_mf: dict = field(default_factory=lambda: dict(DEFAULT_INPUT_MF))
    output_mf: dict = field(default_factory=lambda: dict(DEFAULT_OUTPUT_MF))
    rules: tuple = TABLE_4_4

    def __post_init__(self):
        self.input_mf = {t: _check_tri(f"input_mf[{t}]", self.input_mf[t]) for t in INPUT_TERMS}
        self.output_mf = {t: _check_tri(f"output_mf[{t}]", self.output_mf[t]) for t in OUTPUT_TERMS}
        for row in self.rules:
            for term in row:
                if term not in OUTPUT_TERMS:
                    raise InputError("rules", term, f"one of {OUTPUT_TERMS}")
        # rule r = (i_e, i_de) -> output term index
        self._rule_out = np.array([[OUTPUT_TERMS.index(self.rules[i][j]) for j in range(3)] for i in range(3)])
        # linear edges of the output terms: (x0, x1, y0, y1)
        edges = []
        for a, b, c in self.output_mf.values():
            if b > a:
                edges.append((a, b, 0.0, 1.0))
            if c > b:
                edges.append((b, c, 1.0, 0.0))
        self._edges = np.array(edges)
        fixed = {-1.0, 1.0}
        for a, b, c in self.output_mf.values():
            fixed.update(v for v in (a, b, c) if -1.0 <= v <= 1.0)
        E = self._edges
        for i in range(len(E)):
            for j in range(i + 1, len(E)):
                x = _intersect(E[i], E[j])
                if x is not None and -1.0 <= x <= 1.0:
                    fixed.add(x)
        self._fixed = np.array(sorted(fixed))

    def strengths(self, e, de):
        """Output-term strengths (..., 5): max over rules of min(mu_e, mu_de)."""
        me = np.stack([trimf(e, self.input_mf[t]) for t in INPUT_TERMS], axis=-1)
        mde = np.stack([trimf(de, self.input_mf[t]) for t in INPUT_TERMS], axis=-1)
        fire = np.minimum(me[..., :, None], mde[..., None, :])  # (..., 3, 3)
        s = np.zeros(np.shape(e) + (len(OUTPUT_TERMS),))
        for i in range(3):
            for j in range(3):
                o = self._rule_out[i, j]
                s[..., o] = np.maximum(s[..., o], fire[..., i, j])
        return s

    def aggregated(self, x, s):
        """Aggregated output membership at points x (..., G) for strengths s (..., 5)."""
        mu = np.zeros(np.shape(x))
        for t, term in enumerate(OUTPUT_TERMS):
            mu = np.maximum(mu, np.minimum(s[..., t:t + 1], trimf(x, self.output_mf[term])))
        return mu

    def __call__(self, e, de):
        """Crisp normalised output in [-1, 1] for normalised inputs (any equal shapes)."""
        e = np.clip(np.asarray(e, float), -1.0, 1.0)
        de = np.clip(np.asarray(de, float), -1.0, 1.0)
        shape = e.shape
        s = self.strengths(e, de).reshape(-1, len(OUTPUT_TERMS))
        N = s.shape[0]
        E = self._edges
        # cut points: every strength level with every edge (where the max may switch)
        lev = s[:, :, None]  # (N, 5, 1)
        x0, x1, y0, y1 = (E[None, None, :, k] for k in range(4))
        xc = x0 + (lev - y0) * (x1 - x0) / (y1 - y0)
        # (inside the universe only: a term may reach past [-1, 1], the integral stops at its ends)
        ok = (lev > 0) & (xc >= x0) & (xc <= x1) & (xc >= -1.0) & (xc <= 1.0)
        xc = np.where(ok, xc, -1.0).reshape(N, -1)
        pts = np.sort(np.concatenate([np.broadcast_to(self._fixed, (N, self._fixed.size)), xc], axis=1), axis=1)
        mu = self.aggregated(pts, s)
        dx = np.diff(pts, axis=1)
        m0, m1 = mu[:, :-1], mu[:, 1:]
        area = 0.5 * dx * (m0 + m1)
        moment = dx * (pts[:, :-1] * (2 * m0 + m1) + pts[:, 1:] * (m0 + 2 * m1)) / 6.0
        A = area.sum(axis=1)
        out = np.where(A > 0, moment.sum(axis=1) / np.where(A > 0, A, 1.0), 0.0)
        return out.reshape(shape)


def _intersect(e1, e2):
    (a0, a1, ay0, ay1), (b0, b1, by0, by1) = e1, e2
    lo, hi = max(a0, b0), min(a1, b1)
    if lo > hi:
        return None
    sa = (ay1 - ay0) / (a1 - a0)
    sb = (by1 - by0) / (b1 - b0)
    if sa == sb:
        return None
    # ay0 + sa (x - a0) = by0 + sb (x - b0)
    x = (by0 - ay0 + sa * a0 - sb * b0) / (sa - sb)
    return x if lo - 1e-15 <= x <= hi + 1e-15 else None
