"""Statistics of a comparison table: intervals of the mean, paired tests against the best row.

Every row of a table is a controller and every run r of every row saw the same random draws
(common random numbers), so two controllers are compared *paired*, run by run:

* the mean of each metric over the runs with a ``confidence`` interval: Student's t
  (``scipy.stats.t``) or a seeded BCa bootstrap (``scipy.stats.bootstrap``);
* against the table's best row (lowest mean of the first metric): the Wilcoxon signed-rank
  test of the per-run differences (``scipy.stats.wilcoxon``, two-sided), Holm-corrected within
  the table, and the median paired difference with a seeded percentile-bootstrap interval.  Two
  rows that are both without randomness differ exactly: no test, the difference is reported as is.

A row whose runs are all identical (no randomness) has no interval; a table with one run, or
whose every row is deterministic, has no interval and no p-value, and says so.  Identical rows
give p = 1.  Runs whose metric is not finite (a diverged simulation) are counted and the row is
left out of the ranking and the tests.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from symctl.errors import InputError

__all__ = ["Interval", "RowStatistics", "TableStatistics", "mean_interval", "paired_p_value", "holm",
           "median_difference", "table_statistics", "smallest_p"]


@dataclass(frozen=True)
class Interval:
    """A mean (or median) and its interval; ``low`` / ``high`` are None where none applies."""

    value: float
    low: float | None
    high: float | None
    n: int


@dataclass
class RowStatistics:
    """One controller of a table: each metric's interval, and the paired comparison with the best."""

    controller: str
    metrics: dict  #: {metric: Interval}
    diverged: int = 0  #: runs whose first metric is not finite
    random: bool = True  #: whether its runs differ
    p_value: float | None = None  #: Wilcoxon vs the best row (raw)
    p_holm: float | None = None  #: Holm-corrected within the table
    difference: Interval | None = None  #: median of (this - best) per run, first metric
    ratio: float | None = None  #: mean / best's mean, first metric


@dataclass
class TableStatistics:
    """The statistics of one table (see the module docstring)."""

    name: str
    metrics: tuple
    rows: list
    best: str | None
    kind: str  #: "monte carlo", "one run" or "deterministic"
    ci_method: str
    confidence: float
    alpha: float
    notes: list = field(default_factory=list)

    def row(self, controller: str) -> RowStatistics:
        for r in self.rows:
            if r.controller == controller:
                return r
        raise InputError("controller", controller, f"a row of table '{self.name}': {[r.controller for r in self.rows]}")


def _constant(x) -> bool:
    return bool(np.all(x == x[0]))


def mean_interval(x, method: str = "t", confidence: float = 0.95, seed: int = 0, resamples: int = 2000) -> Interval:
    """The mean of ``x`` with its interval (None for one value or identical values)."""
    from scipy import stats

    x = np.asarray(x, float)
    m = float(np.mean(x))
    if x.size < 2 or _constant(x):
        return Interval(m, None, None, int(x.size))
    if method == "t":
        lo, hi = stats.t.interval(confidence, x.size - 1, loc=m, scale=stats.sem(x))
    elif method == "bootstrap":
        res = stats.bootstrap((x,), np.mean, confidence_level=confidence, n_resamples=resamples, method="BCa",
                              random_state=np.random.default_rng(seed))
        lo, hi = res.confidence_interval
    else:
        raise InputError("ci", method, "'t' or 'bootstrap'")
    return Interval(m, float(lo), float(hi), int(x.size))


def paired_p_value(x, y) -> float | None:
    """Two-sided Wilcoxon signed-rank p-value of the paired samples (None for fewer than 2 pairs;
    1 when every difference is 0)."""
    from scipy import stats

    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.shape != y.shape:
        raise InputError("paired samples", (x.shape, y.shape), "two samples of one length (the same runs)")
    if x.size < 2:
        return None
    d = x - y
    if np.all(d == 0):
        return 1.0
    return float(stats.wilcoxon(x, y).pvalue)


def smallest_p(n: int) -> float:
    """The smallest two-sided p-value an exact Wilcoxon signed-rank test of ``n`` pairs can give
    (every difference of one sign, no ties): ``2 / 2^n``; below 6 pairs it exceeds 0.05."""
    return min(1.0, 2.0 / 2.0**n)


def holm(p_values) -> list:
    """Holm's step-down adjustment of ``p_values`` (None entries are left out and stay None)."""
    idx = [i for i, p in enumerate(p_values) if p is not None]
    order = sorted(idx, key=lambda i: p_values[i])
    m = len(order)
    out = [None] * len(p_values)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p_values[i]))
        out[i] = running
    return out


def median_difference(d, confidence: float = 0.95, seed: int = 0, resamples: int = 2000) -> Interval:
    """Median of the paired differences ``d`` with a seeded percentile-bootstrap interval."""
    from scipy import stats

    d = np.asarray(d, float)
    med = float(np.median(d))
    if d.size < 2 or _constant(d):
        return Interval(med, None, None, int(d.size))
    res = stats.bootstrap((d,), np.median, confidence_level=confidence, n_resamples=resamples, method="percentile",
                          random_state=np.random.default_rng(seed))
    lo, hi = res.confidence_interval
    return Interval(med, float(lo), float(hi), int(d.size))


def _kind(per_run, random_rows) -> str:
    first = next(iter(per_run.values()))
    n = len(next(iter(first.values())))
    if n < 2:
        return "one run"
    return "monte carlo" if any(random_rows.values()) else "deterministic"


def _row(name, values, metrics, random, ci, confidence, seed, resamples):
    first = np.asarray(values[metrics[0]], float)
    bad = int(np.count_nonzero(~np.isfinite(first)))
    ok = np.isfinite(first)
    ivs = {}
    for m in metrics:
        x = np.asarray(values[m], float)[ok]
        if x.size == 0:
            ivs[m] = Interval(float("nan"), None, None, 0)
        elif not random:
            ivs[m] = Interval(float(x[0]), None, None, 1)
        else:
            ivs[m] = mean_interval(x, ci, confidence, seed, resamples)
    return RowStatistics(name, ivs, diverged=bad, random=random)


def table_statistics(name, per_run: dict, metrics, random_rows: dict, *, ci: str = "t", confidence: float = 0.95,
                     alpha: float = 0.05, seed: int = 0, resamples: int = 2000) -> TableStatistics:
    """Statistics of a table: ``per_run`` {controller: {metric: (R,) per-run values}} (the same R
    runs for every controller), ``random_rows`` {controller: whether its runs can differ}."""
    metrics = tuple(metrics)
    kind = _kind(per_run, random_rows)
    stats_on = kind == "monte carlo"
    rows = [_row(c, v, metrics, random_rows[c] and stats_on, ci, confidence, seed, resamples)
            for c, v in per_run.items()]
    ranked = [r for r in rows if r.diverged == 0]
    best = min(ranked, key=lambda r: r.metrics[metrics[0]].value).controller if ranked else None
    if best is not None:
        _compare_with_best(rows, best, per_run, metrics[0], stats_on, confidence, seed, resamples)
    notes = [] if stats_on else [f"{kind}: no confidence interval or p-value"
                                 + (" (every run of every row is identical)" if kind == "deterministic" else "")]
    return TableStatistics(name, metrics, rows, best, kind, ci, confidence, alpha, notes)


def _compare_with_best(rows, best, per_run, metric, stats_on, confidence, seed, resamples):
    b = np.asarray(per_run[best][metric], float)
    bmean = float(np.mean(b))
    best_random = next(r.random for r in rows if r.controller == best)
    for r in rows:
        if r.diverged:
            continue
        x = np.asarray(per_run[r.controller][metric], float)
        r.ratio = float(np.mean(x)) / bmean if bmean != 0 else (1.0 if np.mean(x) == 0 else float("inf"))
        if r.controller == best:
            continue
        if stats_on and (r.random or best_random):  # (two rows without randomness differ exactly: no test)
            r.p_value = paired_p_value(x, b)
            r.difference = median_difference(x - b, confidence, seed, resamples)
        else:
            r.difference = Interval(float(np.median(x - b)), None, None, int(x.size))
    adjusted = holm([r.p_value for r in rows])
    for r, p in zip(rows, adjusted):
        r.p_holm = p
