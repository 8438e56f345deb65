"""symctl.study.stats against scipy and closed forms on constructed data (known differences, ties,
identical controllers, one run, deterministic rows), and the table sentence built from them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as ss

from symctl.errors import InputError
from symctl.study.stats import (holm, mean_interval, median_difference, paired_p_value, smallest_p,
                                table_statistics)
from symctl.study.tables import summary_sentence, table_rows

RNG = np.random.default_rng(7)
X = RNG.normal(1.0, 0.2, 12)


def test_t_interval_is_the_textbook_one():
    half = ss.t.ppf(0.975, X.size - 1) * X.std(ddof=1) / np.sqrt(X.size)
    iv = mean_interval(X, "t", 0.95)
    assert (iv.low, iv.high) == pytest.approx((X.mean() - half, X.mean() + half), rel=1e-12)


def test_bootstrap_interval_is_scipys_bca_with_the_seed():
    ref = ss.bootstrap((X,), np.mean, n_resamples=500, method="BCa", random_state=np.random.default_rng(3))
    iv = mean_interval(X, "bootstrap", 0.95, seed=3, resamples=500)
    assert iv.low == ref.confidence_interval.low
    assert iv.high == ref.confidence_interval.high


def test_bootstrap_interval_is_reproducible_and_seed_dependent():
    a, b, c = (mean_interval(X, "bootstrap", seed=s, resamples=300) for s in (1, 1, 2))
    assert a == b and a != c


def test_a_wider_confidence_gives_a_wider_interval():
    a, b = mean_interval(X, "t", 0.9), mean_interval(X, "t", 0.99)
    assert b.low < a.low and b.high > a.high


@pytest.mark.parametrize("values", [[3.0], [2.0, 2.0, 2.0]])
def test_no_interval_for_one_or_identical_values(values):
    iv = mean_interval(values)
    assert iv.value == values[0]
    assert iv.low == None
    assert iv.high == None
    assert iv.n == len(values)


def test_unknown_interval_method_is_named():
    with pytest.raises(InputError) as e:
        mean_interval(X, "wald")
    assert e.value.field == "ci"


def test_wilcoxon_matches_scipy_with_ties():
    y = X + np.array([0.1, 0.1, 0.2, -0.05, 0.1, 0.3, 0.2, 0.1, -0.1, 0.2, 0.1, 0.05])
    assert paired_p_value(y, X) == ss.wilcoxon(y, X).pvalue


def test_identical_controllers_give_p_one():
    assert paired_p_value(X, X.copy()) == 1.0


def test_one_pair_gives_no_p():
    assert paired_p_value([1.0], [2.0]) is None


def test_a_known_shift_is_detected():
    assert paired_p_value(X + 0.5, X) == pytest.approx(smallest_p(X.size))


def test_unpaired_lengths_are_refused():
    with pytest.raises(InputError) as e:
        paired_p_value([1.0, 2.0], [1.0])
    assert e.value.field == "paired samples"


def test_holm_by_hand():
    # sorted p: 0.01 (x3 = 0.03), 0.02 (x2 = 0.04), 0.04 (x1 = 0.04, monotone), None kept
    out = holm([0.04, None, 0.01, 0.02])
    assert out[1] == None
    assert [out[0], out[2], out[3]] == pytest.approx([0.04, 0.03, 0.04], rel=1e-12)


def test_holm_caps_at_one():
    assert holm([0.6, 0.9]) == [1.0, 1.0]


def test_median_difference_interval_is_scipys_percentile_bootstrap():
    d = RNG.normal(0.3, 0.1, 10)
    ref = ss.bootstrap((d,), np.median, n_resamples=400, method="percentile", random_state=np.random.default_rng(5))
    iv = median_difference(d, seed=5, resamples=400)
    assert (iv.value, iv.low, iv.high) == (np.median(d), *ref.confidence_interval)


def test_smallest_p_is_the_exact_tail():
    assert smallest_p(6) == ss.wilcoxon(np.arange(1, 7) + 0.5, np.zeros(6)).pvalue


def _table(per, random=None, **kw):
    random = random or {c: True for c in per}
    return table_statistics("T", {c: {"rmse": np.asarray(v, float), "mae": np.asarray(v, float) / 2}
                                  for c, v in per.items()}, ("rmse", "mae"), random, **kw)


def test_best_row_is_the_lowest_mean_and_others_are_tested_against_it():
    t = _table({"a": X + 1.0, "b": X})
    a = t.row("a")
    assert t.best == "b"
    assert a.p_value == ss.wilcoxon(X + 1.0, X).pvalue
    assert a.ratio == pytest.approx((X + 1).mean() / X.mean())
    assert a.difference.value == 1.0


def test_holm_applies_within_the_table():
    noise = np.array([0.02, -0.01, 0.03, 0.01, -0.02, 0.04, 0.02, 0.01, 0.03, -0.01, 0.02, 0.05])
    t = _table({"a": X + 1.0, "b": X, "c": X + noise})
    pa, pc = ss.wilcoxon(X + 1.0, X).pvalue, ss.wilcoxon(X + noise, X).pvalue
    assert [t.row("a").p_holm, t.row("c").p_holm] == pytest.approx(holm([pa, pc]))


def test_the_best_row_has_no_test():
    t = _table({"a": X + 1.0, "b": X})
    r = t.row("b")
    assert r.p_value == None
    assert r.p_holm == None
    assert r.difference == None
    assert r.ratio == 1.0


def test_identical_rows_are_not_distinguishable():
    t = _table({"a": X, "b": X.copy()})
    assert t.row("b" if t.best == "a" else "a").p_holm == 1.0


def test_one_run_table_has_no_interval_and_no_p():
    t = _table({"a": [1.0], "b": [2.0]})
    r = t.row("b")
    assert t.kind == "one run"
    assert r.metrics["rmse"].low == None
    assert r.p_value == None
    assert r.difference.low == None


def test_deterministic_table_says_so():
    t = _table({"a": [1.0] * 5, "b": [2.0] * 5}, random={"a": False, "b": False})
    assert t.kind == "deterministic"
    assert t.row("b").p_value == None
    assert bool(t.notes)


def test_two_deterministic_rows_in_a_random_table_are_not_tested():
    t = _table({"a": [1.0] * 12, "b": [2.0] * 12, "c": X + 2}, random={"a": False, "b": False, "c": True})
    assert t.row("b").p_value == None
    assert t.row("c").p_value == ss.wilcoxon(X + 2, np.ones(12)).pvalue


def test_a_deterministic_row_has_no_interval_in_a_random_table():
    t = _table({"a": [1.0] * 12, "c": X + 2}, random={"a": False, "c": True})
    assert t.row("a").metrics["rmse"].low == None
    assert t.row("a").metrics["rmse"].n == 1


def test_diverged_runs_are_counted_and_left_out_of_the_ranking():
    bad = X.copy()
    bad[3] = np.nan
    t = _table({"a": bad - 1.0, "b": X})
    assert t.best == "b"
    assert t.row("a").diverged == 1
    assert t.row("a").p_value == None


def test_table_rows_carry_every_column():
    t = _table({"a": X + 1.0, "b": X})
    row = table_rows(t)[0]
    assert {"rmse_mean", "rmse_ci_low", "rmse_ci_high", "rmse_n_runs", "mae_mean", "p_value", "median_diff",
            "median_diff_ci_low", "median_diff_ci_high"} <= set(row)


def test_sentence_names_best_indistinguishable_and_worse():
    noise = np.array([0.02, -0.01, 0.03, 0.01, -0.02, 0.04, -0.02, 0.01, -0.03, -0.01, 0.02, 0.05])
    t = _table({"far": X + 1.0, "best": X, "close": X + noise})
    s = summary_sentence(t, "ref", "scen")
    assert "best by rmse is best" in s
    assert "close (" in s.split("worse")[0]
    assert "worse: far by" in s


def test_sentence_warns_when_runs_are_too_few_for_significance():
    t = _table({"a": X[:4] + 1.0, "b": X[:4]})
    assert "add runs" in summary_sentence(t, "r", "s")


def test_an_unknown_row_is_named():
    t = _table({"a": X, "b": X + 1})
    with pytest.raises(InputError) as e:
        t.row("lqr")
    assert e.value.field == "controller"
    assert e.value.value == "lqr"
    assert "['a', 'b']" in e.value.expected


def test_two_runs_are_enough_for_intervals():
    t = _table({"a": [1.0, 1.2], "b": [2.0, 2.5]})
    assert t.kind == "monte carlo"
    assert t.row("a").metrics["rmse"].low is not None


@pytest.mark.parametrize("n, p", [(0, 1.0), (1, 1.0), (2, 0.5), (5, 0.0625)])
def test_smallest_p_is_capped_at_one(n, p):
    assert smallest_p(n) == p


def test_table_intervals_use_the_tables_method_seed_resamples_and_level():
    t = _table({"a": X, "b": X + 1}, ci="bootstrap", confidence=0.9, seed=4, resamples=300)
    assert t.row("b").metrics["mae"] == mean_interval((X + 1) / 2, "bootstrap", 0.9, 4, 300)


def test_table_bootstrap_defaults_are_seed_0_and_2000_resamples():
    t = _table({"a": X, "b": X + 1}, ci="bootstrap")
    assert t.row("a").metrics["rmse"] == mean_interval(X, "bootstrap", 0.95, 0, 2000)


def test_the_paired_median_uses_the_tables_seed_resamples_and_level():
    y = X + RNG.normal(1, 0.1, X.size)
    t = _table({"a": X, "b": y}, seed=9, resamples=150, confidence=0.8)
    assert t.row("b").difference == median_difference(y - X, 0.8, 9, 150)


def test_a_row_whose_every_run_diverged_has_no_value():
    t = _table({"a": [np.nan] * 4, "b": [1.0, 2.0, 1.5, 1.2]})
    iv = t.row("a").metrics["rmse"]
    assert np.isnan(iv.value)
    assert iv.low == None
    assert iv.high == None
    assert iv.n == 0
    assert t.row("a").diverged == 4
    assert t.best == "b"


def test_other_metrics_leave_out_the_runs_the_first_metric_diverged_in():
    rmse = np.array([1.0, np.nan, 1.2, 1.1, 1.3])
    per = {"a": {"rmse": rmse, "mae": np.array([5.0, 100.0, 6.0, 5.5, 6.5])},
           "b": {"rmse": rmse + 1, "mae": np.array([1.0, 1.0, 1.0, 1.0, 1.0])}}
    t = table_statistics("T", per, ("rmse", "mae"), {"a": True, "b": True})
    assert t.row("a").metrics["mae"].value == 5.75
    assert t.row("a").metrics["mae"].n == 4


def test_the_first_metric_ranks_and_counts_divergence():
    per = {"a": {"mae": np.array([1.0, 1.0, np.nan]), "rmse": np.array([5.0, 5.0, 5.0])},
           "b": {"mae": np.array([2.0, 2.0, 2.0]), "rmse": np.array([1.0, 1.0, 1.0])}}
    t = table_statistics("T", per, ("mae", "rmse"), {"a": True, "b": True})
    assert t.best == "b"
    assert t.row("a").diverged == 1


# -- the report's sentences, word for word ---------------------------------------------------------

R8 = np.array([1.0, 1.1, 0.9, 1.05, 0.95, 1.02, 0.98, 1.01])


def test_sentence_of_a_monte_carlo_table():
    t = _table({"best": R8, "close": R8 + np.array([0.01, -0.02, 0.01, 0.02, -0.01, 0.01, -0.01, 0.015]),
                "far": R8 + 1.0, "fixed": [3.0] * 8, "bad": np.r_[R8[:7], np.nan]},
               random={"best": True, "close": True, "far": True, "fixed": False, "bad": True})
    b = t.row("best").metrics["rmse"]
    far = t.row("far")
    assert summary_sentence(t, "ref", "scen") == (
        f"Table T (ref, scenario scen): best by rmse is best (1.001 [{b.low:.4g}, {b.high:.4g}]); "
        f"not distinguishable from it at 5 % (Wilcoxon signed-rank, Holm): close ({t.row('close').ratio:.4g}x); "
        f"worse: far by {far.ratio:.4g}x, median paired difference 1 [1, 1]; fixed by {t.row('fixed').ratio:.4g}x, "
        f"median paired difference {t.row('fixed').difference.value:.4g} [{t.row('fixed').difference.low:.4g}, "
        f"{t.row('fixed').difference.high:.4g}]; diverged in some runs: bad.")


def test_sentence_of_a_deterministic_table():
    t = _table({"a": [1.0] * 3, "b": [2.0] * 3}, random={"a": False, "b": False})
    assert summary_sentence(t, "r", "s") == ("Table T (r, scenario s): best by rmse is a (1); deterministic, so no "
                                             "interval or test; the others' rmse relative to it: b 2x.")


def test_sentence_of_a_one_run_table_without_others():
    t = _table({"a": [1.5]})
    assert summary_sentence(t, "r", "s") == "Table T (r, scenario s): best by rmse is a (1.5), the table's only row."


def test_sentence_of_a_single_comparable_row():
    t = _table({"a": X, "b": np.r_[X[:-1], np.nan]})
    b = t.row("a").metrics["rmse"]
    assert summary_sentence(t, "r", "s") == (f"Table T (r, scenario s): best by rmse is a ({b.value:.4g} [{b.low:.4g}, "
                                             f"{b.high:.4g}]), the table's only comparable row; diverged in some runs: b.")


def test_sentence_when_every_row_diverged():
    t = _table({"a": [np.nan, 1.0], "b": [1.0, np.nan]})
    assert summary_sentence(t, "r", "s") == "Table T (r, scenario s): every controller diverged in some run; no ranking."


def test_sentence_with_exact_differences_and_too_few_runs():
    t = _table({"a": [1.0] * 4, "b": [2.0] * 4, "c": R8[:4] + 1.0}, random={"a": False, "b": False, "c": True})
    assert summary_sentence(t, "r", "s") == (
        f"Table T (r, scenario s): best by rmse is a (1); not distinguishable from it at 5 % (Wilcoxon signed-rank, "
        f"Holm): c ({t.row('c').ratio:.4g}x); without randomness, exactly: b by 2x, median paired difference 1 "
        "(with 4 runs no two-sided Wilcoxon p can fall below 0.125: add runs).")


def test_interval_defaults_are_t_at_95_percent():
    assert mean_interval(X) == mean_interval(X, "t", 0.95)


def test_bootstrap_defaults_are_seed_0_and_2000_resamples():
    assert mean_interval(X, "bootstrap") == mean_interval(X, "bootstrap", 0.95, 0, 2000)


def test_bootstrap_interval_at_another_level_is_scipys():
    ref = ss.bootstrap((X,), np.mean, confidence_level=0.8, n_resamples=300, method="BCa",
                       random_state=np.random.default_rng(2))
    iv = mean_interval(X, "bootstrap", 0.8, seed=2, resamples=300)
    assert iv.low == ref.confidence_interval.low
    assert iv.high == ref.confidence_interval.high


def test_median_difference_defaults_and_level():
    d = RNG.normal(0.3, 0.1, 10)
    ref = ss.bootstrap((d,), np.median, confidence_level=0.8, n_resamples=2000, method="percentile",
                       random_state=np.random.default_rng(0))
    assert median_difference(d) == median_difference(d, 0.95, 0, 2000)
    assert (median_difference(d, 0.8).low, median_difference(d, 0.8).high) == tuple(ref.confidence_interval)


def test_unknown_interval_method_names_value_and_choices():
    with pytest.raises(InputError) as e:
        mean_interval(X, "wald")
    assert e.value.value == "wald"
    assert "'t' or 'bootstrap'" in e.value.expected


def test_unpaired_lengths_name_the_shapes():
    with pytest.raises(InputError) as e:
        paired_p_value([1.0, 2.0], [1.0])
    assert e.value.value == ((2,), (1,))
    assert "same runs" in e.value.expected


def test_two_pairs_are_tested():
    assert paired_p_value([1.0, 2.0], [0.0, 0.5]) == ss.wilcoxon([1.0, 2.0], [0.0, 0.5]).pvalue


def test_identical_rows_raise_no_numpy_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert paired_p_value(X, X.copy()) == 1.0


def test_notes_say_why_there_is_no_statistic():
    det = _table({"a": [1.0] * 3, "b": [2.0] * 3}, random={"a": False, "b": False})
    one = _table({"a": [1.0], "b": [2.0]})
    mc = _table({"a": X, "b": X + 1})
    assert det.notes == ["deterministic: no confidence interval or p-value (every run of every row is identical)"]
    assert one.notes == ["one run: no confidence interval or p-value"]
    assert mc.notes == []


def test_the_first_metric_alone_picks_the_best_row():
    per = {"a": {"rmse": np.array([1.0, 1.1, 0.9]), "mae": np.array([5.0, 5.1, 4.9])},
           "b": {"rmse": np.array([2.0, 2.1, 1.9]), "mae": np.array([1.0, 1.1, 0.9])}}
    assert table_statistics("T", per, ("rmse", "mae"), {"a": True, "b": True}).best == "a"


@pytest.mark.parametrize("d, has_interval", [([0.1, 0.3], True), ([0.2] * 5, False), ([0.4], False)])
def test_median_difference_interval_needs_two_distinct_values(d, has_interval):
    iv = median_difference(d, resamples=200)
    assert iv.value == np.median(d)
    assert iv.n == len(d)
    assert (iv.low is not None) == has_interval
