"""hrl_teach.stats: the paper's t-tests and ANOVA, checked against scipy and by hand."""

from __future__ import annotations

import math
from itertools import combinations, permutations

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from hrl_teach.stats import (
    NO_CONVERGENCE,
    POWER,
    bootstrap_difference,
    claims_table,
    detectable_d,
    detectable_f,
    judging_words,
    log_rank,
    log_rank_permutation_p,
    mann_whitney,
    mean_ci,
    one_way_anova,
    t_test,
    tukey_hsd,
    with_capped_runs,
)
from hrl_teach.verdict import Verdict

KEYS = {
    "claim",
    "metric",
    "test",
    "groups",
    "n",
    "ours",
    "paper",
    "statistic",
    "df",
    "p_value",
    "paper_p",
    "welch_p",
    "mann_whitney_u",
    "mann_whitney_p",
    "diff_low",
    "diff_high",
    "effect",
    "detectable_effect",
    "detectable_difference",
    "tukey",
    "direction_agrees",
    "significance_agrees",
    "verdict",
    "reason",
    "dropped",
}

# Fixed data: two conditions, 5 seeds each (like experiments 1–3).
PPO = [49_812.0, 51_020.0, 47_310.0, 48_900.0, 48_913.0]
OC = [44_100.0, 46_250.0, 43_980.0, 45_600.0, 44_500.0]


def tt(a, b, **kw):
    kw.setdefault("claim", "c")
    kw.setdefault("metric", "m")
    return t_test(a, b, **kw)


def anova(values, groups, **kw):
    kw.setdefault("claim", "c")
    kw.setdefault("metric", "m")
    return one_way_anova(values, groups, **kw)


# --------------------------------------------------------------------------- t-test numbers


def test_t_test_hand_computed_example():
    # x̄ = 2 and 5, s² = 1 each, s_p = 1, t = −3 / √(2/3) = −3.674, df = 4.
    row = tt([1, 2, 3], [4, 5, 6])
    assert row["statistic"] == pytest.approx(-3 / math.sqrt(2 / 3), abs=1e-9)
    assert round(row["statistic"], 3) == -3.674
    assert row["df"] == 4
    assert row["p_value"] == pytest.approx(2 * sps.t.sf(3 / math.sqrt(2 / 3), 4), abs=1e-12)
    assert row["p_value"] == pytest.approx(0.0213, abs=1e-3)
    assert set(row) == KEYS
    assert row["test"] == "Student t"


def test_t_test_matches_scipy_pooled():
    row = tt(PPO, OC, labels=("PPO", "OC"))
    ref = sps.ttest_ind(PPO, OC, equal_var=True)
    assert row["statistic"] == pytest.approx(ref.statistic, rel=1e-10)
    assert row["p_value"] == pytest.approx(ref.pvalue, rel=1e-10)
    assert row["df"] == 8
    assert row["groups"] == "PPO vs OC"
    assert row["n"] == "5 / 5"
    assert row["ours"] == f"{np.mean(PPO):,.0f} / {np.mean(OC):,.0f}"
    assert row["ours"] == "49,191 / 44,886"
    assert row["dropped"] == 0


def test_t_test_is_pooled_not_welch():
    # Unequal n and very unequal variances: pooled and Welch give clearly different answers.
    a = [10.0, 10.5, 9.5, 10.2, 9.8, 10.1, 9.9]
    b = [12.0, 20.0, 5.0]
    row = tt(a, b)
    pooled = sps.ttest_ind(a, b, equal_var=True)
    welch = sps.ttest_ind(a, b, equal_var=False)
    assert row["statistic"] == pytest.approx(pooled.statistic, rel=1e-10)
    assert row["p_value"] == pytest.approx(pooled.pvalue, rel=1e-10)
    assert row["df"] == len(a) + len(b) - 2
    assert row["p_value"] != pytest.approx(welch.pvalue, rel=1e-2)
    assert row["statistic"] != pytest.approx(welch.statistic, rel=1e-2)


def test_small_values_use_three_significant_digits():
    row = tt([1.0, 1.05, 1.04], [33.4, 33.5, 33.3], paper_means=(0.5, 1234.5))
    assert row["ours"] == "1.03 / 33.4"
    assert row["paper"] == "0.5 / 1,234"


# --------------------------------------------------------------------------- verdicts


def test_verdict_agrees():
    row = tt(PPO, OC, paper_means=(50_000, 45_000), paper_p=0.001)
    assert row["direction_agrees"] is True
    assert row["significance_agrees"] is True
    assert row["reason"] == "agrees" and row["verdict"] is Verdict.AGREES
    assert row["paper"] == "50,000 / 45,000"
    assert row["paper_p"] == 0.001


def test_verdict_direction_differs():
    row = tt(PPO, OC, paper_means=(40_000, 45_000), paper_p=0.001)
    assert row["direction_agrees"] is False
    assert row["reason"] == "direction differs" and row["verdict"] is Verdict.DIFFERS


def test_verdict_significance_differs():
    # Ours is clearly significant; the paper reported p = 0.4.
    row = tt(PPO, OC, paper_means=(50_000, 45_000), paper_p=0.4)
    assert row["p_value"] < 0.05
    assert row["direction_agrees"] is True
    assert row["significance_agrees"] is False
    assert row["reason"] == "significance differs"  # the paper found no difference: direction is not compared
    # The paper's difference significant, ours not: the direction still counts.
    weak = tt([1, 2, 3, 4], [2, 3, 4, 5], paper_means=(1, 2), paper_p=0.001)
    assert weak["p_value"] > 0.05 and weak["reason"] == "direction agrees, significance differs"
    assert weak["verdict"] is Verdict.SAME_DIRECTION_NOT_SIGNIFICANT


def test_verdict_when_neither_finds_a_difference_ignores_the_direction():
    row = tt([1, 2, 3], [1.5, 2.5, 3.5], paper_means=(1, 2), paper_p=0.45)  # ours: a < b too, p ≈ 0.58
    assert row["reason"] == "agrees (neither significant)"
    flipped = tt([1.5, 2.5, 3.5], [1, 2, 3], paper_means=(1, 2), paper_p=0.45)  # a > b: still no difference
    assert flipped["direction_agrees"] is False and flipped["reason"] == "agrees (neither significant)"


def test_alpha_moves_the_significance_call():
    # p ≈ 0.021: significant at 0.05, not at 0.01; the paper's p = 0.03 follows the same cut.
    at_05 = tt([1, 2, 3], [4, 5, 6], paper_means=(2, 5), paper_p=0.03)
    at_01 = tt([1, 2, 3], [4, 5, 6], paper_means=(2, 5), paper_p=0.001, alpha=0.01)
    assert at_05["reason"] == "agrees"
    assert at_01["significance_agrees"] is False


def test_verdict_without_paper_info():
    sig = tt([1, 2, 3], [4, 5, 6])
    assert sig["reason"] == "significant (p = 0.021)" and sig["verdict"] is Verdict.INCONCLUSIVE
    assert sig["direction_agrees"] is None and sig["significance_agrees"] is None
    assert sig["paper"] == "" and math.isnan(sig["paper_p"])
    ns = tt([1, 2, 3], [1.5, 2.5, 3.5])
    assert ns["reason"].startswith("not significant (p = ")


def test_direction_none_when_difference_is_zero():
    row = tt([1, 2, 3], [3, 2, 1], paper_means=(1, 2), paper_p=0.5)
    assert row["direction_agrees"] is None
    assert row["significance_agrees"] is True
    row = tt([1, 2, 3], [4, 5, 6], paper_means=(2, 2))
    assert row["direction_agrees"] is None


def test_inconclusive_with_one_run():
    row = tt([5.0], [1, 2, 3], paper_means=(5, 2), paper_p=0.01)
    assert row["reason"] == "inconclusive (fewer than 2 runs in a group)"
    assert row["verdict"] is Verdict.INCONCLUSIVE
    assert math.isnan(row["p_value"]) and math.isnan(row["statistic"])
    assert row["significance_agrees"] is None
    assert row["n"] == "1 / 3"


def test_inconclusive_without_variation():
    row = tt([3, 3, 3], [3, 3, 3], paper_p=0.01)
    assert row["reason"] == "inconclusive (no variation)"
    assert math.isnan(row["p_value"])
    assert row["significance_agrees"] is None
    # different constants: t = ±∞ is meaningless, still inconclusive
    assert tt([1, 1, 1], [2, 2, 2])["reason"] == "inconclusive (no variation)"


def test_infinite_values_are_dropped_and_counted():
    a = [1.0, 2.0, 3.0, math.inf]
    b = [4.0, math.nan, 5.0, 6.0, -math.inf]
    row = tt(a, b)
    clean = tt([1, 2, 3], [4, 5, 6])
    assert row["dropped"] == 3
    assert row["n"] == "3 / 3"
    assert row["statistic"] == pytest.approx(clean["statistic"])
    assert row["p_value"] == pytest.approx(clean["p_value"])
    # a group with every run dropped is inconclusive, not an error
    gone = tt([math.inf, math.inf], [1, 2, 3])
    assert gone["dropped"] == 2
    assert gone["reason"] == "inconclusive (fewer than 2 runs in a group)"


# --------------------------------------------------------------------------- ANOVA


def _xi_sweep(seed=0, k=11, n=5):
    rng = np.random.default_rng(seed)
    groups = np.repeat(np.linspace(0.0, 1.0, k), n)
    values = rng.normal(10 + 3 * groups, 1.0 + groups)
    return values, groups


def test_anova_matches_scipy_f_oneway():
    values, groups = _xi_sweep()
    row = anova(values, groups, paper_p=0.001)
    ref = sps.f_oneway(*[values[groups == g] for g in np.unique(groups)])
    assert row["statistic"] == pytest.approx(ref.statistic, rel=1e-10)
    assert row["p_value"] == pytest.approx(ref.pvalue, rel=1e-10)
    assert row["df"] == "10, 44"
    assert row["groups"] == "11 groups"
    assert row["n"] == "55 runs"
    assert row["test"] == "one-way ANOVA"
    assert row["direction_agrees"] is None
    assert row["paper"] == ""
    assert set(row) == KEYS
    assert row["significance_agrees"] == ((row["p_value"] < 0.05) == (0.001 < 0.05))


def test_anova_unequal_sizes_and_string_labels_match_scipy():
    data = {"low": [3.1, 2.9, 3.4], "mid": [1.0, 1.1, 0.9, 1.05], "high": [33.0, 34.1, 33.2, 33.3, 33.9]}
    values = [v for vs in data.values() for v in vs]
    groups = [g for g, vs in data.items() for _ in vs]
    row = anova(values, groups)
    ref = sps.f_oneway(*data.values())
    assert row["statistic"] == pytest.approx(ref.statistic, rel=1e-10)
    assert row["p_value"] == pytest.approx(ref.pvalue, rel=1e-10)
    assert row["df"] == "2, 9"
    assert row["ours"] == "1.01 … 33.5"
    assert row["reason"].startswith("significant (p = ")


def test_anova_with_two_groups_is_the_squared_t_test():
    row_f = anova(PPO + OC, ["PPO"] * 5 + ["OC"] * 5)
    row_t = tt(PPO, OC)
    assert row_f["statistic"] == pytest.approx(row_t["statistic"] ** 2, rel=1e-10)
    assert row_f["p_value"] == pytest.approx(row_t["p_value"], rel=1e-10)


def test_anova_significance_verdicts():
    values, groups = _xi_sweep()
    assert anova(values, groups, paper_p=0.01)["reason"] == "significance agrees"
    differs = anova(values, groups, paper_p=0.3)
    assert differs["significance_agrees"] is False
    assert differs["reason"] == "significance differs"
    flat = anova([1, 2, 3, 1.1, 2.1, 2.9], [0, 0, 0, 1, 1, 1], paper_p=0.5)
    assert flat["p_value"] > 0.5 and flat["reason"] == "significance agrees"


def test_anova_drops_nonfinite_and_inconclusive_cases():
    values, groups = _xi_sweep()
    values = values.copy()
    values[[0, 7]] = math.inf
    row = anova(values, groups)
    keep = np.isfinite(values)
    ref = sps.f_oneway(*[values[keep & (groups == g)] for g in np.unique(groups)])
    assert row["dropped"] == 2
    assert row["n"] == "53 runs"
    assert row["df"] == "10, 42"
    assert row["statistic"] == pytest.approx(ref.statistic, rel=1e-10)

    one_group = anova([1, 2, 3, math.inf], ["a", "a", "a", "b"], paper_p=0.01)
    assert one_group["reason"].startswith("inconclusive")
    assert math.isnan(one_group["p_value"]) and one_group["significance_agrees"] is None
    no_replicates = anova([1, 2, 3], ["a", "b", "c"])
    assert no_replicates["reason"].startswith("inconclusive")
    assert no_replicates["df"] == "2, 0"
    constant = anova([2, 2, 5, 5], [0, 0, 1, 1])
    assert constant["reason"] == "inconclusive (no variation)"
    assert math.isnan(constant["p_value"])


# --------------------------------------------------------------------------- judging a disagreement


def test_welch_column_is_scipys_unequal_variance_t():
    a = [10.0, 10.5, 9.5, 10.2, 9.8, 10.1, 9.9]
    b = [12.0, 20.0, 5.0]
    row = tt(a, b)
    assert row["welch_p"] == pytest.approx(sps.ttest_ind(a, b, equal_var=False).pvalue, rel=1e-10)
    assert row["welch_p"] != pytest.approx(row["p_value"], rel=1e-2)  # the paper's pooled test is still p_value


def test_mann_whitney_is_exact_by_hand_and_with_ties():
    # a entirely below b: U_a = 0; of the C(4, 2) = 6 equally likely splits one gives U = 0 and one U = 4.
    u, p, how = mann_whitney([1, 2], [3, 4])
    assert (u, how) == (0.0, "exact") and p == pytest.approx(2 / 6, abs=1e-12)
    assert tt([1, 2], [3, 4])["mann_whitney_p"] == pytest.approx(1 / 3, abs=1e-12)
    # with ties: every split of the pooled values, counted directly
    a, b = [1.0, 2.0, 2.0], [2.0, 3.0]
    pooled = np.array(a + b)
    u_obs, p, how = mann_whitney(a, b)
    centre = len(a) * len(b) / 2
    splits = [
        sps.mannwhitneyu(pooled[list(i)], np.delete(pooled, list(i))).statistic for i in combinations(range(5), 3)
    ]
    expected = np.mean([abs(u - centre) >= abs(u_obs - centre) - 1e-12 for u in splits])
    assert how.startswith("exact (permutations") and p == pytest.approx(expected, abs=1e-12)
    assert u_obs == sps.mannwhitneyu(a, b).statistic == 1.0  # the two ties count ½ each, 1 < 2 and 2 < 3 count 0


def test_bootstrap_interval_of_the_difference():
    low, high = bootstrap_difference(PPO, OC)
    assert low < np.mean(PPO) - np.mean(OC) < high and low > 0  # clearly apart: 0 is outside
    assert (low, high) == bootstrap_difference(PPO, OC)  # the same data, the same interval
    ref = sps.bootstrap(
        (np.array(PPO), np.array(OC)), lambda x, y, axis: x.mean(axis) - y.mean(axis), vectorized=True,
        method="percentile", rng=np.random.default_rng(0),
    ).confidence_interval  # fmt: skip
    assert (low, high) == pytest.approx((ref.low, ref.high), rel=1e-12)
    row = tt(PPO, OC)
    assert (row["diff_low"], row["diff_high"]) == (low, high)
    overlap = bootstrap_difference([1, 2, 3, 4], [1.5, 2.5, 3.5, 4.5])
    assert overlap[0] < 0 < overlap[1]


def test_tukey_hsd_matches_scipy():
    data = {"0.00": [1.0, 1.1, 0.9, 1.05], "0.05": [1.2, 1.0, 1.3, 1.1], "0.10": [3.0, 3.4, 2.9, 3.2]}
    values = [v for vs in data.values() for v in vs]
    groups = [g for g, vs in data.items() for _ in vs]
    table = tukey_hsd(values, groups)
    ref = sps.tukey_hsd(*data.values())
    names = list(data)
    for row in table.itertuples():
        i, j = names.index(row.group1), names.index(row.group2)
        assert row.p_adj == pytest.approx(ref.pvalue[i, j], abs=1e-3)  # statsmodels rounds p_adj to 4 digits
        assert row.meandiff == pytest.approx(np.mean(data[row.group2]) - np.mean(data[row.group1]), abs=1e-4)
    assert table["reject"].tolist() == [False, True, True]
    assert anova(values, groups)["tukey"] == "2 of 3 pairs differ"
    assert tt(PPO, OC)["tukey"] == ""


def test_detectable_d_is_where_the_t_tests_power_reaches_80_percent():
    d = detectable_d(5, 5)
    assert d == pytest.approx(2.024, abs=1e-3)
    # the power of the two-sided pooled t-test at that d, from scipy's noncentral t
    df, crit = 8, sps.t.ppf(0.975, 8)
    delta = d * math.sqrt(5 * 5 / 10)
    assert sps.nct.sf(crit, df, delta) + sps.nct.cdf(-crit, df, delta) == pytest.approx(POWER, abs=1e-6)
    assert detectable_d(20, 20) < detectable_d(5, 5) < detectable_d(3, 3)  # more seeds, smaller effects
    assert math.isnan(detectable_d(1, 5))
    row = tt(PPO, OC)
    assert row["detectable_effect"] == pytest.approx(d)
    pooled_sd = math.sqrt((np.var(PPO, ddof=1) + np.var(OC, ddof=1)) / 2)
    assert row["effect"] == pytest.approx((np.mean(PPO) - np.mean(OC)) / pooled_sd)
    assert row["detectable_difference"] == pytest.approx(d * pooled_sd)


@pytest.mark.parametrize(("sizes", "k"), [((5,) * 11, 11), ((3, 3, 3), 3)])
def test_detectable_f_is_where_the_anovas_power_reaches_80_percent(sizes, k):
    f = detectable_f(sizes)
    n = sum(sizes)
    crit = sps.f.ppf(0.95, k - 1, n - k)
    assert sps.ncf.sf(crit, k - 1, n - k, f**2 * n) == pytest.approx(POWER, abs=1e-6)
    if k == 3:
        assert f > 1  # beyond statsmodels' own solver, which searches f < 1


def test_power_rule_turns_a_small_contrary_difference_into_underpowered():
    # The paper: a clearly below b (p = 0.01). Ours: a a little above b, d ≈ 0.32, far below the 2.02 detectable.
    small = tt([1.5, 2.5, 3.5, 4.5, 5.5], [1, 2, 3, 4, 5], paper_means=(1, 2), paper_p=0.01)
    assert small["direction_agrees"] is False
    assert abs(small["effect"]) < small["detectable_effect"]
    assert small["verdict"] is Verdict.UNDERPOWERED
    assert small["reason"].startswith("direction differs, by less than our runs can detect (|d| = 0.32 < 2.02")


def test_power_rule_keeps_a_large_contrary_difference_as_differs():
    big = tt(PPO, OC, paper_means=(40_000, 45_000), paper_p=0.001)  # ours: d ≈ 3.6, detectable 2.02
    assert abs(big["effect"]) > big["detectable_effect"]
    assert big["verdict"] is Verdict.DIFFERS and big["reason"] == "direction differs"


def test_judging_words_name_every_statistic_beside_the_test():
    words = judging_words(tt(PPO, OC))
    assert words.startswith("Welch p = ") and "Mann–Whitney p = 0.008" in words  # 5 vs 5 fully apart: 2/252
    assert "bootstrap 95 % CI of the difference" in words and "|d| = 3." in words
    assert "detectable at 80% power: 2.02 (a difference of " in words
    assert judging_words(anova(*_xi_sweep())).endswith("pairs differ") and "|f| = " in judging_words(
        anova(*_xi_sweep())
    )
    assert judging_words(tt([5.0], [1, 2, 3])) == ""  # nothing tested, nothing to say


def test_power_rule_on_an_anova_that_finds_nothing():
    flat = anova([1, 2, 3, 1.1, 2.1, 2.9, 1.2, 1.9, 3.1], [0, 0, 0, 1, 1, 1, 2, 2, 2], paper_p=0.001)
    assert flat["significance_agrees"] is False and flat["effect"] < flat["detectable_effect"]
    assert flat["verdict"] is Verdict.UNDERPOWERED and flat["reason"].startswith("significance differs, by less")
    values, groups = _xi_sweep()
    strong = anova(values, groups, paper_p=0.3)  # ours clearly significant where the paper found nothing
    assert strong["effect"] > strong["detectable_effect"] and strong["verdict"] is Verdict.DIFFERS


# --------------------------------------------------------------------------- table and CI


def test_claims_table_column_order():
    rows = [tt(PPO, OC, claim="exp1", metric="convergence"), anova(*_xi_sweep(), claim="exp4", metric="length")]
    rows[0]["note"] = "extra"
    table = claims_table(rows)
    assert isinstance(table, pd.DataFrame)
    assert list(table.columns) == [
        "claim",
        "metric",
        "test",
        "groups",
        "n",
        "paper",
        "ours",
        "paper_p",
        "p_value",
        "statistic",
        "df",
        "welch_p",
        "mann_whitney_u",
        "mann_whitney_p",
        "diff_low",
        "diff_high",
        "effect",
        "detectable_effect",
        "detectable_difference",
        "tukey",
        "direction_agrees",
        "significance_agrees",
        "verdict",
        "reason",
        "dropped",
        "capped",
        "times_p",
        "logrank_exact_p",
        "note",
    ]
    assert list(table["claim"]) == ["exp1", "exp4"]
    assert list(claims_table([]).columns)[:3] == ["claim", "metric", "test"]
    with pytest.raises(ValueError, match="not a dict"):
        claims_table([("exp1", 0.1)])


def test_mean_ci_known_data():
    # [1, 2, 3, 4]: x̄ = 2.5, s = √(5/3), half-width = t_{0.975, 3}·s/2.
    mean, low, high = mean_ci([1, 2, 3, 4])
    half = sps.t.ppf(0.975, 3) * math.sqrt(5 / 3) / 2
    assert mean == 2.5
    assert low == pytest.approx(2.5 - half, rel=1e-12)
    assert high == pytest.approx(2.5 + half, rel=1e-12)
    assert high - low == pytest.approx(2 * 2.054, abs=1e-3)
    _, low90, high90 = mean_ci([1, 2, 3, 4], confidence=0.9)
    assert low < low90 < high90 < high
    assert mean_ci([1, 2, 3, 4, math.inf, math.nan]) == pytest.approx((mean, low, high))
    m, lo, hi = mean_ci([7.0, math.inf])
    assert m == 7.0 and math.isnan(lo) and math.isnan(hi)
    assert all(math.isnan(v) for v in mean_ci([math.nan]))


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: tt([], [1, 2]), "a is empty"),
        (lambda: tt([1, 2], []), "b is empty"),
        (lambda: tt([1, 2], [3, 4], alpha=1.5), "alpha must be strictly between 0 and 1"),
        (lambda: tt([1, 2], [3, 4], alpha=0), "alpha"),
        (lambda: tt([1, 2], [3, 4], paper_p=2.0), "paper_p"),
        (lambda: tt([1, 2], [3, 4], paper_means=(1.0,)), "paper_means"),
        (lambda: tt([1, 2], [3, 4], labels=("only one",)), "labels"),
        (lambda: tt([[1, 2], [3, 4]], [3, 4]), "1-D"),
        (lambda: tt(["x", "y"], [3, 4]), "numbers"),
        (lambda: anova([1, 2, 3], [0, 1]), "same length"),
        (lambda: anova([], []), "values is empty"),
        (lambda: anova([1, 2], [0, None]), "missing labels"),
        (lambda: anova([1, 2, 3, 4], [0, 0, 1, 1], alpha=-0.1), "alpha"),
        (lambda: mean_ci([1, 2, 3], confidence=95), "confidence"),
    ],
)
def test_bad_input_raises_clear_value_error(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# --------------------------------------------------------------------------- capped runs: the log-rank test


def test_log_rank_by_hand():
    """A: events at 1 and 3; B: an event at 2, censored at 4. At t = 1, 2, 3 the risk sets are (2, 2), (1, 2),
    (1, 1): E_A = 1/2 + 1/3 + 1/2 = 4/3 against O_A = 2, V = 1/4 + 2/9 + 1/4 = 13/18, χ² = (2/3)² / V = 8/13."""
    chi2, p = log_rank([1, 3, 2, 4], [True, True, True, False], ["A", "A", "B", "B"])
    assert chi2 == pytest.approx(8 / 13, rel=1e-12)
    assert p == pytest.approx(sps.chi2.sf(8 / 13, 1), rel=1e-12)
    assert math.isnan(log_rank([1, 2], [False, False], ["A", "B"])[1])  # no event at all
    with pytest.raises(ValueError, match="one entry per run"):
        log_rank([1, 2, 3], [True, True], ["A", "B", "C"])


def test_log_rank_three_groups_has_two_degrees_of_freedom():
    times = np.arange(1.0, 10.0)
    reached = np.array([1, 1, 1, 1, 1, 1, 0, 0, 0], dtype=bool)
    chi2, p = log_rank(times, reached, np.repeat([0.0, 0.05, 0.1], 3))
    assert p == pytest.approx(sps.chi2.sf(chi2, 2), rel=1e-12)


def _capped_pair(a, b, reached, paper_means=(2.0, 1.0), paper_p=0.01):
    row = t_test(a, b, claim="c", metric="convergence time (steps)", labels=("a", "b"), paper_means=paper_means,
                 paper_p=paper_p)  # fmt: skip
    return row, with_capped_runs(row, np.concatenate([a, b]), reached, ["a"] * len(a) + ["b"] * len(b))


def test_capped_runs_are_judged_by_the_log_rank_test():
    # a stopped at its cap of 60,000 (its times are the cap plus an overshoot); every b converged before.
    a, b = np.array([60_010.0, 60_020.0, 60_030.0]), np.array([20_000.0, 30_000.0, 35_000.0])
    reached = np.array([False] * 3 + [True] * 3)
    row, judged = _capped_pair(a, b, reached)
    assert row["p_value"] < 0.01  # the t-test on the capped times: "significant" on the cap's overshoot
    assert judged["p_value"] == pytest.approx(log_rank(np.concatenate([a, b]), reached, [0] * 3 + [1] * 3)[1])
    assert judged["p_value"] > 0.01 and judged["times_p"] == row["p_value"]
    assert judged["test"] == "log-rank (3 capped)" and judged["capped"] == 3
    assert judged["verdict"] is Verdict.AGREES and "log-rank p, 3 of 6 agents capped" in judged["reason"]


def test_capped_runs_in_the_faster_looking_group_leave_the_direction_unknown():
    # a's mean is the smaller, but one of a's runs stopped at the cap: its true time may be far larger.
    a, b = np.array([5_000.0, 6_000.0, 50_010.0]), np.array([30_000.0, 31_000.0, 32_000.0])
    reached = np.array([True, True, False, True, True, True])
    row, judged = _capped_pair(a, b, reached, paper_means=(1.0, 2.0))
    assert row["direction_agrees"] is True
    assert judged["verdict"] is Verdict.INCONCLUSIVE and "direction unknown" in judged["reason"]
    assert judged["direction_agrees"] is None


def test_capped_runs_without_a_capped_run_or_with_all_capped():
    a, b = np.array([3.0, 4.0, 5.0]), np.array([1.0, 2.0, 2.5])
    row, judged = _capped_pair(a, b, np.ones(6, dtype=bool))
    assert judged["capped"] == 0 and math.isnan(judged["times_p"]) and math.isnan(judged["logrank_exact_p"])
    assert {k: v for k, v in judged.items() if k not in ("capped", "times_p", "logrank_exact_p")} == row
    _, judged = _capped_pair(a, b, np.zeros(6, dtype=bool))
    assert judged["verdict"] is Verdict.INCONCLUSIVE and judged["reason"] == NO_CONVERGENCE


def test_capped_runs_over_many_groups_replace_the_anova():
    xi = np.repeat([0.0, 0.05, 0.1], 3)
    times = np.array([100.0, 120.0, 130.0, 300.0, 320.0, 500.5, 500.1, 500.2, 500.3])
    reached = np.array([True] * 5 + [False] * 4)
    row = one_way_anova(times, xi, claim="c", metric="convergence time (steps)", paper_p=1e-6)
    judged = with_capped_runs(row, times, reached, xi)
    assert judged["p_value"] == pytest.approx(log_rank(times, reached, xi)[1]) and judged["times_p"] == row["p_value"]
    assert judged["verdict"] is (Verdict.AGREES if judged["p_value"] < 0.05 else Verdict.DIFFERS)
    assert judged["direction_agrees"] is None


def test_log_rank_by_permutation_is_every_split_counted_by_hand():
    """3 + 3 runs: the 20 splits of the labels, each split's χ² against the observed one (ties count as extreme)."""
    times = np.array([60_010.0, 20_000.0, 60_030.0, 31_000.0, 30_000.0, 35_000.0])
    reached = np.array([False, True, False, True, True, True])
    groups = np.array([0, 0, 0, 1, 1, 1])
    observed = log_rank(times, reached, groups)[0]
    splits = [np.isin(np.arange(6), a).astype(int) for a in combinations(range(6), 3)]
    extreme = sum(log_rank(times, reached, s)[0] >= observed - 1e-12 for s in splits)
    p, how = log_rank_permutation_p(times, reached, groups)
    assert how == "exact" and p == pytest.approx(extreme / len(splits))
    separated = log_rank_permutation_p([60_010, 60_020, 60_030, 2, 3, 4], [False] * 3 + [True] * 3, [0] * 3 + [1] * 3)
    assert separated[0] == pytest.approx(0.1)  # 3 seeds a side: a rank test cannot go below 2 / 20
    row, judged = _capped_pair(np.array([60_010.0, 60_020.0, 60_030.0]), np.array([2.0, 3.0, 4.0]),
                               np.array([False] * 3 + [True] * 3))  # fmt: skip
    assert judged["logrank_exact_p"] == pytest.approx(0.1) and "by permutation (exact) p = 0.100" in judged["reason"]


def test_log_rank_by_permutation_of_three_groups_is_every_labelling_counted_by_hand():
    """2 + 2 + 2 runs (ξ-like groups): the 90 distinct labellings, each one's 2-df χ² against the observed one."""
    times = np.array([500_010.0, 500_020.0, 150_000.0, 420_000.0, 90_000.0, 110_000.0])
    reached = np.array([False, False, True, True, True, True])
    groups = np.array(["a", "a", "b", "b", "c", "c"])
    observed = log_rank(times, reached, groups)[0]
    labellings = {tuple(p) for p in permutations([0, 0, 1, 1, 2, 2])}
    assert len(labellings) == 90
    extreme = sum(log_rank(times, reached, np.array(lab))[0] >= observed - 1e-12 for lab in labellings)
    p, how = log_rank_permutation_p(times, reached, groups)
    assert how == "exact" and p == pytest.approx(extreme / 90) and p > log_rank(times, reached, groups)[1]
    twelve = (np.r_[times, times], np.r_[reached, reached], np.repeat(["a", "b", "c", "d"], 3))
    many = log_rank_permutation_p(*twelve)
    assert many[1] == "9,999 random splits"  # 12! / 3!^4 = 369,600 splits: sampled
    assert log_rank_permutation_p(*twelve) == many  # the seed fixes the sample
    other = log_rank_permutation_p(*twelve, seed=1)[0]  # another sample agrees within its Monte Carlo error
    assert abs(other - many[0]) < 4 * math.sqrt(2 * many[0] * (1 - many[0]) / 9_999) + 1e-4
    row = one_way_anova(times, groups, claim="c", metric="convergence time (steps)", paper_p=1e-6)
    judged = with_capped_runs(row, times, reached, groups)
    assert judged["logrank_exact_p"] == pytest.approx(p) and "by permutation (exact)" in judged["reason"]


def test_a_sampled_permutation_p_at_its_floor_says_no_split_was_as_extreme():
    """Four groups of 3, completely separated (369,600 labellings, sampled): no random split reaches the observed
    χ², so p is (0 + 1) / (9,999 + 1) and the words say it is the floor, not a measured 1e-4."""
    times = np.array(
        [10_000.0, 11_000, 12_000, 50_000, 51_000, 52_000, 90_000, 91_000, 92_000, 500_000, 500_001, 500_002]
    )
    reached = np.r_[np.ones(9, dtype=bool), np.zeros(3, dtype=bool)]
    groups = np.repeat(["a", "b", "c", "d"], 3)
    p, how = log_rank_permutation_p(times, reached, groups)
    assert p == pytest.approx(1e-4) and how == "9,999 random splits, none as extreme"
    mixed = log_rank_permutation_p(times, reached, np.array(list("abcdabcdabcd")))
    assert mixed[0] > 0.1 and mixed[1] == "9,999 random splits"  # no structure: far from the floor, no such words
