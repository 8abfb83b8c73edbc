"""The tests behind every claim of the paper's experiments, ours beside the paper's.

Each test returns one tidy row (a dict); :func:`claims_table` stacks the rows.

* **The paper's tests**, so that "the paper found X, we found Y" compares like with like:
  a two-sample **Student t-test** (pooled variance; experiments 1–3) and a **one-way ANOVA**
  (experiment 4, over ξ), both via statsmodels.
* **What a reader needs to judge a disagreement** (same row): **Welch's t** (no shared
  variance), an **exact Mann–Whitney U** (ranks only), a **bootstrap confidence interval** of
  the difference of means (scipy.stats.bootstrap), **Tukey's HSD** over the ANOVA's groups
  (which pairs of ξ differ), and the **smallest effect our runs can detect at 80 % power**
  (statsmodels' TTestIndPower / FTestAnovaPower): Cohen's d for two groups, Cohen's f for
  an ANOVA, beside the effect we observed.
* **Runs stopped at a step cap** (:func:`with_capped_runs`): a capped convergence time is only a
  lower bound, so where some runs were capped the verdict rests on a **log-rank test** (statsmodels'
  ``survdiff``), which treats them as right-censored; the paper's test on the times stays beside it.

The verdict (:class:`~hrl_teach.verdict.Verdict`) compares the paper's test with ours: the
direction (sign of x̄_a − x̄_b against the paper's means) and the significance (p < α on both
sides). Where the paper found no difference only the significance is compared. A
disagreement whose observed effect is smaller than the detectable one is UNDERPOWERED, not
DIFFERS: our seeds could not have seen it reliably either way. Non-finite values (an agent
that never reached the goal has best path ∞) are dropped first and counted in ``dropped``.
Each function's docstring gives the equation it computes.

Example::

    >>> row = t_test([1, 2, 3], [4, 5, 6], claim="exp1", metric="steps", labels=("PPO", "OC"))
    >>> round(row["statistic"], 3), row["df"], row["verdict"], row["reason"]
    (-3.674, 4.0, <Verdict.INCONCLUSIVE: ('?', 'inconclusive')>, 'significant (p = 0.021)')
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy import optimize
from scipy import stats as sps
from statsmodels.duration.survfunc import survdiff
from statsmodels.stats.multicomp import pairwise_tukeyhsd
from statsmodels.stats.oneway import anova_oneway
from statsmodels.stats.power import FTestAnovaPower, TTestIndPower
from statsmodels.stats.weightstats import DescrStatsW, ttest_ind

from hrl_teach.verdict import Verdict

__all__ = [
    "NO_CONVERGENCE",
    "POWER",
    "bootstrap_difference",
    "claims_table",
    "detectable_d",
    "detectable_f",
    "judging_words",
    "log_rank",
    "log_rank_permutation_p",
    "mann_whitney",
    "mean_ci",
    "one_way_anova",
    "t_test",
    "tukey_hsd",
]

#: The reason of a convergence-time claim on which every agent stopped at its step cap (:func:`with_capped_runs`).
NO_CONVERGENCE = "inconclusive (no agent converged: every one stopped at the step cap)"

#: The power at which :func:`detectable_effect` sizes the smallest effect our runs can detect.
POWER = 0.8

# Column order of :func:`claims_table`: what is claimed, then the numbers, then the verdict.
_COLUMNS = [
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
]


# --------------------------------------------------------------------------- validation helpers


def _check_alpha(alpha: float, name: str = "alpha") -> float:
    try:
        value = float(alpha)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number strictly between 0 and 1 (e.g. 0.05), got {alpha!r}") from None
    if not 0.0 < value < 1.0:
        raise ValueError(f"{name} must be strictly between 0 and 1 (e.g. 0.05), got {alpha!r}")
    return value


def _check_paper_p(paper_p: float | None) -> float | None:
    if paper_p is None:
        return None
    try:
        value = float(paper_p)
    except (TypeError, ValueError):
        raise ValueError(f"paper_p must be a p-value in [0, 1] or None, got {paper_p!r}") from None
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"paper_p must be a p-value in [0, 1] or None, got {paper_p!r}")
    return value


def _as_sample(x: Any, name: str) -> np.ndarray:
    """1-D float array of ``x``; ValueError if it is empty, not numeric or not 1-D."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 1-D sequence of numbers (one value per run), got {x!r}") from None
    if arr.ndim != 1:
        raise ValueError(
            f"{name} must be a 1-D sequence of numbers (one value per run), got an array of shape {arr.shape}; "
            "flatten it or pass one metric at a time"
        )
    if arr.size == 0:
        raise ValueError(f"{name} is empty: pass at least one run's value (ideally one per seed)")
    return arr


def _fmt(value: float) -> str:
    """Thousands separators from 1000 on (``49,191``), else 3 significant digits (``1.03``)."""
    if not math.isfinite(value):
        return "—" if math.isnan(value) else str(value)
    if abs(value) >= 999.5:  # .3g would print 999.7 as "1e+03"
        return f"{value:,.0f}"
    return f"{value:.3g}"


def _fmt_p(p: float) -> str:
    return f"{p:.1e}" if p < 0.001 else f"{p:.3f}"


def _verdict(
    direction: bool | None, significance: bool | None, p: float, alpha: float, paper_p: float | None = None
) -> tuple[Verdict, str]:
    """Our verdict on a claim and the words behind it, from the direction and significance comparisons."""
    if paper_p is not None and paper_p >= alpha and significance is not None:
        # The paper found no difference: the sign of a difference that is not there is noise.
        if significance:
            return Verdict.AGREES, "agrees (neither significant)"
        return Verdict.DIFFERS, "significance differs"
    if direction is False:
        return Verdict.DIFFERS, "direction differs"
    if direction is True:
        if significance is True:
            return Verdict.AGREES, "agrees"
        if significance is False:
            return Verdict.SAME_DIRECTION_NOT_SIGNIFICANT, "direction agrees, significance differs"
        return Verdict.AGREES, "direction agrees (no paper p to compare)"
    if significance is True:
        return Verdict.AGREES, "significance agrees"
    if significance is False:
        return Verdict.DIFFERS, "significance differs"
    return Verdict.INCONCLUSIVE, f"{'significant' if p < alpha else 'not significant'} (p = {_fmt_p(p)})"


def _significance(p: float, paper_p: float | None, alpha: float) -> bool | None:
    if paper_p is None or math.isnan(p):
        return None
    return bool((p < alpha) == (paper_p < alpha))


# --------------------------------------------------------------------------- what a reader needs to judge a claim


def detectable_d(n_a: int, n_b: int, alpha: float = 0.05, power: float = POWER) -> float:
    """The smallest Cohen's d = |x̄_a − x̄_b| / s_p that a two-sided t-test of n_a against n_b runs detects.

    Solved for d from the power of the pooled t-test, P(|T| > t_{1−α/2, df} | δ = d·√(n_a·n_b/(n_a+n_b)))
    = ``power``, by ``statsmodels.stats.power.TTestIndPower``. nan when a group has fewer than 2 runs.
    """
    if n_a < 2 or n_b < 2:
        return math.nan
    return float(TTestIndPower().solve_power(nobs1=n_a, alpha=alpha, power=power, ratio=n_b / n_a))


def detectable_f(sizes: Sequence[int], alpha: float = 0.05, power: float = POWER) -> float:
    """The smallest Cohen's f = √(SS_between / SS_within) that a one-way ANOVA over groups of ``sizes`` detects.

    The power is statsmodels' ``FTestAnovaPower().power`` (noncentral F with λ = f²·N, k − 1 and
    N − k degrees of freedom); f is found with scipy's ``brentq``, because statsmodels' own solver
    searches only f < 1, below what a few seeds per group can detect. nan without replicates.
    """
    k, n_total = len(sizes), int(sum(sizes))
    if k < 2 or n_total - k < 1:
        return math.nan
    anova_power = FTestAnovaPower()

    def shortfall(f: float) -> float:
        return float(anova_power.power(effect_size=f, nobs=n_total, alpha=alpha, k_groups=k)) - power

    high = 1.0
    while shortfall(high) < 0 and high < 1e4:
        high *= 2
    return float(optimize.brentq(shortfall, 1e-6, high, xtol=1e-10))


def mann_whitney(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, str]:
    """(U of a, two-sided p, how p was computed) of the Mann–Whitney U test, exact wherever it can be.

    U_a = Σ_i Σ_j [a_i > b_j] + ½·[a_i = b_j]. Without ties p comes from U's exact null
    distribution (``scipy.stats.mannwhitneyu(method="exact")``); with ties (capped runs) from
    the exact permutation distribution of U (every split of the pooled runs, up to 100,000),
    else from the tie-corrected normal approximation.
    """
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    pooled = np.concatenate([x, y])
    if np.unique(pooled).size == pooled.size:
        method, how = "exact", "exact"
    elif math.comb(pooled.size, x.size) <= 100_000:
        method, how = sps.PermutationMethod(n_resamples=np.inf), "exact (permutations, ties)"
    else:
        method, how = "asymptotic", "normal approximation (ties, too many splits)"
    result = sps.mannwhitneyu(x, y, alternative="two-sided", method=method)
    return float(result.statistic), float(min(1.0, result.pvalue)), how


def log_rank(times: Sequence[float], reached: Sequence[bool], groups: Sequence[Any]) -> tuple[float, float]:
    """(χ², p) of the log-rank test that every group's time to the event has the same distribution.

    χ² = (O − E)ᵀ V⁻¹ (O − E): at each event time the events O_g each group had against the E_g its
    share of those still at risk predicts, summed over the times, with k − 1 degrees of freedom
    (``statsmodels.duration.survfunc.survdiff``; asymptotic, so somewhat liberal with 3 runs a group).
    A time whose ``reached`` is False is right-censored: the event had not happened by then (an agent
    stopped at its step cap). Valid when the censoring differs between groups (PPO's cap twice OC's).
    (nan, nan) with fewer than 2 groups or no event at all.
    """
    t = _as_sample(times, "times")
    events = np.asarray(reached, dtype=bool)
    labels = np.asarray(groups, dtype=object)
    if events.shape != t.shape or labels.shape != t.shape:
        raise ValueError(
            f"times, reached and groups must have one entry per run, got {t.size}, {events.size} and {labels.size}"
        )
    if not np.isfinite(t).all():
        raise ValueError("times must be finite: a run that never reached the event is censored at its last time")
    codes, _ = pd.factorize(labels)
    if np.unique(codes).size < 2 or not events.any():
        return math.nan, math.nan
    chi2, p = survdiff(t, events.astype(int), codes)
    return float(chi2), float(p)


#: Random splits a sampled permutation test draws; its smallest p is 1 / (this + 1).
PERMUTATION_SAMPLES = 9_999


def log_rank_permutation_p(
    times: Sequence[float], reached: Sequence[bool], groups: Sequence[Any], *, seed: int = 0
) -> tuple[float, str]:
    """(p, how) of the log-rank χ² against its permutation distribution: every split of the runs into the
    groups' sizes, two groups or more (``scipy.stats.permutation_test``; exact up to 100,000 splits, else 9,999
    random ones from ``np.random.default_rng(seed)``). Exact at any sample size where the asymptotic χ² is
    liberal (3 runs a group: complete separation gives 2/20 = 0.1, the χ² 0.025), under exchangeable runs (every
    group capped alike)."""
    t = _as_sample(times, "times")
    events = np.asarray(reached, dtype=bool)
    codes, _ = pd.factorize(np.asarray(groups, dtype=object))
    if np.unique(codes).size < 2 or not events.any():
        return math.nan, ""
    index = np.arange(t.size)
    samples = tuple(index[codes == c] for c in range(codes.max() + 1))

    def chi2(*parts: np.ndarray) -> float:
        order = np.concatenate(parts).astype(int)
        labels = np.concatenate([np.full(part.size, k) for k, part in enumerate(parts)])
        return float(survdiff(t[order], events[order].astype(int), labels)[0])

    splits = math.factorial(t.size) // math.prod(math.factorial(s.size) for s in samples)
    exact = splits <= 100_000
    result = sps.permutation_test(
        samples, chi2, permutation_type="independent", vectorized=False, alternative="greater",
        n_resamples=np.inf if exact else PERMUTATION_SAMPLES, rng=np.random.default_rng(seed),
    )  # fmt: skip
    if exact:
        return float(result.pvalue), "exact"
    # (b + 1) / (n + 1): with no random split as extreme (b = 0) p sits at its floor, 1 / (n + 1); the sample
    # cannot tell a smaller exact p from it.
    floor = result.pvalue * (PERMUTATION_SAMPLES + 1) < 1.5
    return float(result.pvalue), f"{PERMUTATION_SAMPLES:,} random splits" + (", none as extreme" if floor else "")


def with_capped_runs(
    row: Mapping[str, Any], times: Sequence[float], reached: Sequence[bool], groups: Sequence[Any], alpha: float = 0.05
) -> dict:
    """A time-to-convergence row of :func:`t_test` or :func:`one_way_anova`, judged again for runs stopped at a cap.

    A capped run's time is only a lower bound of its convergence time, so a t-test or ANOVA on it measures
    the cap. Every row gains ``capped`` (how many runs were capped). With none, the row is unchanged. With
    all, it is INCONCLUSIVE. Otherwise the paper's test is kept in ``times_p`` and the verdict's ``p_value``
    is the :func:`log_rank` test's, which counts a capped time as "not converged by then"; a two-group
    direction stands only when the group with the smaller mean has no capped run (the other group's true
    mean can only be larger), else a claimed difference is INCONCLUSIVE: its direction is unknown.
    """
    alpha = _check_alpha(alpha)
    out = dict(row)
    events = np.asarray(reached, dtype=bool)
    labels = np.asarray(groups, dtype=object)
    capped = int((~events).sum())
    out["capped"] = capped
    out["times_p"] = out["logrank_exact_p"] = math.nan
    no_test = row.get("p_value") is None or math.isnan(float(row.get("p_value", math.nan)))
    if capped == 0 or (no_test and events.any()):  # nothing capped, or no test to redo (fewer than 2 runs, ...)
        return out
    if not events.any():
        out.update(
            verdict=Verdict.INCONCLUSIVE,
            reason=NO_CONVERGENCE,
            direction_agrees=None,
            significance_agrees=None,
        )
        return out
    _, p = log_rank(times, events, labels)
    paper_p = row.get("paper_p")
    paper_p = None if paper_p is None or (isinstance(paper_p, float) and math.isnan(paper_p)) else float(paper_p)
    two_groups = row.get("test") != "one-way ANOVA"
    direction = row.get("direction_agrees") if two_groups else None
    hidden = False  # the direction hidden by capped runs in the faster-looking group
    if direction is not None:
        t = np.asarray(times, dtype=float)
        codes, _ = pd.factorize(labels)
        lower = min(np.unique(codes), key=lambda c: t[codes == c].mean())
        hidden = bool((~events[codes == lower]).any())
        direction = None if hidden else direction
    significance = _significance(p, paper_p, alpha)
    words = f"log-rank p, {capped} of {events.size} agents capped"
    out["logrank_exact_p"], how = log_rank_permutation_p(times, events, labels)
    words += f"; by permutation ({how}) p = {_fmt_p(out['logrank_exact_p'])}"
    out.update(
        test=f"log-rank ({capped} capped)", times_p=row.get("p_value"), p_value=p, significance_agrees=significance
    )
    paper_found_difference = paper_p is not None and paper_p < alpha
    if two_groups and paper_found_difference and hidden:
        reason = "inconclusive (direction unknown: the group that looks faster has capped agents, whose times are "
        out.update(verdict=Verdict.INCONCLUSIVE, direction_agrees=None, reason=reason + f"lower bounds; {words})")
        return out
    verdict, reason = _verdict(direction, significance, p, alpha, paper_p if two_groups else None)
    effect, detectable = row.get("effect", math.nan), row.get("detectable_effect", math.nan)
    verdict, reason = _judge_power(verdict, reason, effect, detectable, "d" if two_groups else "f")
    out.update(verdict=verdict, reason=f"{reason} ({words})", direction_agrees=direction)
    return out


def bootstrap_difference(
    a: Sequence[float], b: Sequence[float], confidence: float = 0.95, *, seed: int = 0
) -> tuple[float, float]:
    """The bootstrap ``confidence`` interval (percentile) of x̄_a − x̄_b, each group resampled on its own.

    ``scipy.stats.bootstrap`` with 9,999 resamples from ``np.random.default_rng(seed)``: the same
    data give the same interval. With a handful of runs per group it is narrower than it should be
    (the resamples only reshuffle those runs); read it beside the t interval, not instead.
    """
    confidence = _check_alpha(confidence, "confidence")
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)

    def difference(u: np.ndarray, v: np.ndarray, axis: int) -> np.ndarray:
        return u.mean(axis=axis) - v.mean(axis=axis)

    result = sps.bootstrap(
        (x, y), difference, vectorized=True, confidence_level=confidence, method="percentile",
        rng=np.random.default_rng(seed),
    )  # fmt: skip
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def tukey_hsd(values: Sequence[float], groups: Sequence[Any], alpha: float = 0.05) -> pd.DataFrame:
    """Tukey's honestly significant difference between every pair of groups (``pairwise_tukeyhsd``).

    |x̄_i − x̄_j| / √(MS_within/2 · (1/n_i + 1/n_j)) against the studentised range q_{k, N−k}:
    one row per pair (``group1``, ``group2``, ``meandiff`` = x̄_2 − x̄_1, ``p_adj``, ``lower``,
    ``upper``, ``reject``), the family-wise error held at ``alpha``. Non-finite values are dropped.
    """
    alpha = _check_alpha(alpha)
    x = _as_sample(values, "values")
    g = np.asarray(groups, dtype=object)
    if g.shape != x.shape:
        raise ValueError(f"values and groups must have the same length, got {x.size} and {g.size}")
    keep = np.isfinite(x)
    result = pairwise_tukeyhsd(x[keep], g[keep], alpha=alpha)
    table = result.summary().data
    frame = pd.DataFrame(table[1:], columns=["group1", "group2", "meandiff", "p_adj", "lower", "upper", "reject"])
    return frame.astype({"meandiff": float, "p_adj": float, "lower": float, "upper": float, "reject": bool})


def _judge_power(verdict: Verdict, reason: str, effect: float, detectable: float, measure: str) -> tuple[Verdict, str]:
    """DIFFERS becomes UNDERPOWERED when the observed effect is below what our runs can detect."""
    if verdict is Verdict.DIFFERS and math.isfinite(detectable) and abs(effect) < detectable:
        words = f"|{measure}| = {abs(effect):.2f} < {detectable:.2f} detectable at {POWER:.0%} power"
        return Verdict.UNDERPOWERED, f"{reason}, by less than our runs can detect ({words})"
    return verdict, reason


# --------------------------------------------------------------------------- public API


def t_test(
    a: Sequence[float],
    b: Sequence[float],
    *,
    claim: str,
    metric: str,
    labels: tuple[str, str] = ("a", "b"),
    paper_means: tuple[float, float] | None = None,
    paper_p: float | None = None,
    alpha: float = 0.05,
) -> dict:
    """Two-sample Student t-test (pooled variance) of ``a`` against ``b``, as one claims-table row.

    Computes t = (x̄_a − x̄_b) / (s_p·√(1/n_a + 1/n_b)) with df = n_a + n_b − 2 and its two-sided
    p-value via ``statsmodels.stats.weightstats.ttest_ind(a, b, usevar="pooled")`` (not Welch).
    Non-finite values are dropped first and counted in ``dropped``.

    ``paper_means`` (the paper's means of a and b) and ``paper_p`` (its p-value) are optional; with
    them the row says whether our direction (sign of x̄_a − x̄_b) and significance (p < alpha) agree.

    Beside it, to judge a disagreement: ``welch_p`` (Welch's t, ``usevar="unequal"``),
    ``mann_whitney_u``/``mann_whitney_p`` (:func:`mann_whitney`), ``diff_low``/``diff_high``
    (:func:`bootstrap_difference`, 95 %), ``effect`` (Cohen's d = (x̄_a − x̄_b)/s_p),
    ``detectable_effect`` (:func:`detectable_d`) and ``detectable_difference`` (that d times s_p,
    in the metric's units). A DIFFERS with |d| below the detectable d is UNDERPOWERED.

    Returns a dict with keys ``claim, metric, test, groups, n, ours, paper, statistic, df, p_value,
    paper_p``, the columns above, ``tukey`` (empty), ``direction_agrees, significance_agrees,
    verdict`` (a :class:`Verdict`), ``reason`` (its words) and ``dropped``. ``statistic``, ``df``
    and ``p_value`` are nan when a group has fewer than 2 finite values; ``statistic`` and
    ``p_value`` are nan when neither group varies (the pooled variance is 0 and t is undefined).
    """
    alpha = _check_alpha(alpha)
    paper_p = _check_paper_p(paper_p)
    if not (isinstance(labels, (tuple, list)) and len(labels) == 2):
        raise ValueError(f"labels must be a pair of group names such as ('PPO', 'OC'), got {labels!r}")
    pm = None
    if paper_means is not None:
        bad_means = f"paper_means must be a pair of finite numbers (mean of a, mean of b), got {paper_means!r}"
        try:
            pm = tuple(float(m) for m in paper_means)
        except (TypeError, ValueError):
            raise ValueError(bad_means) from None
        if len(pm) != 2 or not all(math.isfinite(m) for m in pm):
            raise ValueError(bad_means)

    xa, xb = _as_sample(a, "a"), _as_sample(b, "b")
    fa, fb = xa[np.isfinite(xa)], xb[np.isfinite(xb)]
    dropped = int(xa.size - fa.size + xb.size - fb.size)
    mean_a = float(fa.mean()) if fa.size else math.nan
    mean_b = float(fb.mean()) if fb.size else math.nan

    statistic = p_value = df = math.nan
    extra = dict.fromkeys(("welch_p", "mann_whitney_u", "mann_whitney_p", "diff_low", "diff_high"), math.nan)
    effect = detectable = detectable_difference = math.nan
    reason = ""
    if fa.size < 2 or fb.size < 2:
        reason = "inconclusive (fewer than 2 runs in a group)"
    else:
        df = float(fa.size + fb.size - 2)
        if np.ptp(fa) == 0 and np.ptp(fb) == 0:
            reason = "inconclusive (no variation)"
        else:
            t, p, df_sm = ttest_ind(fa, fb, usevar="pooled")
            statistic, p_value, df = float(t), float(p), float(df_sm)
            extra["welch_p"] = float(ttest_ind(fa, fb, usevar="unequal")[1])
            extra["mann_whitney_u"], extra["mann_whitney_p"], _ = mann_whitney(fa, fb)
            extra["diff_low"], extra["diff_high"] = bootstrap_difference(fa, fb)
            pooled_sd = math.sqrt(((fa.size - 1) * fa.var(ddof=1) + (fb.size - 1) * fb.var(ddof=1)) / df)
            effect = (mean_a - mean_b) / pooled_sd
            detectable = detectable_d(fa.size, fb.size, alpha)
            detectable_difference = detectable * pooled_sd

    direction = None
    if pm is not None:
        ours_diff, paper_diff = mean_a - mean_b, pm[0] - pm[1]
        if math.isfinite(ours_diff) and ours_diff != 0 and paper_diff != 0:
            direction = bool((ours_diff > 0) == (paper_diff > 0))
    significance = _significance(p_value, paper_p, alpha)
    verdict = Verdict.INCONCLUSIVE
    if not reason:
        verdict, reason = _verdict(direction, significance, p_value, alpha, paper_p)
        verdict, reason = _judge_power(verdict, reason, effect, detectable, "d")

    return {
        "claim": claim,
        "metric": metric,
        "test": "Student t",
        "groups": f"{labels[0]} vs {labels[1]}",
        "n": f"{fa.size} / {fb.size}",
        "ours": f"{_fmt(mean_a)} / {_fmt(mean_b)}",
        "paper": "" if pm is None else f"{_fmt(pm[0])} / {_fmt(pm[1])}",
        "statistic": statistic,
        "df": df,
        "p_value": p_value,
        "paper_p": math.nan if paper_p is None else paper_p,
        **extra,
        "effect": effect,
        "detectable_effect": detectable,
        "detectable_difference": detectable_difference,
        "tukey": "",
        "direction_agrees": direction,
        "significance_agrees": significance,
        "verdict": verdict,
        "reason": reason,
        "dropped": dropped,
    }


def one_way_anova(
    values: Sequence[float],
    groups: Sequence[Any],
    *,
    claim: str,
    metric: str,
    paper_p: float | None = None,
    alpha: float = 0.05,
) -> dict:
    """Classical one-way ANOVA (equal variances) of ``values`` split by ``groups``, as one row.

    Data are in long format: ``values[i]`` is run i's metric and ``groups[i]`` its condition
    (e.g. its ξ). Computes F = MS_between / MS_within with (k − 1, N − k) degrees of freedom and
    p = P(F_{k−1,N−k} ≥ F) via ``statsmodels.stats.oneway.anova_oneway(values, groups,
    use_var="equal")``, which is the standard (Fisher) ANOVA, the same as ``scipy.stats.f_oneway``.
    Non-finite values are dropped first (with their group label) and counted in ``dropped``.

    Returns the same keys as :func:`t_test`: ``groups`` is "k groups", ``n`` is "N runs", ``ours``
    is the range of group means ("min … max"), ``paper`` is "", ``statistic`` is F, ``df`` is the
    string "df_between, df_within" and ``direction_agrees`` is None (an ANOVA has no direction).
    ``significance_agrees`` compares p < alpha with paper_p < alpha. ``effect`` is Cohen's
    f = √(SS_between / SS_within), ``detectable_effect`` the f of :func:`detectable_f` (a
    DIFFERS below it is UNDERPOWERED), ``tukey`` says how many pairs of groups Tukey's HSD
    separates (:func:`tukey_hsd`, when every group has 2 runs or more); the two-group columns
    (Welch, Mann–Whitney, bootstrap) are nan.
    """
    alpha = _check_alpha(alpha)
    paper_p = _check_paper_p(paper_p)
    x = _as_sample(values, "values")
    g = np.asarray(groups, dtype=object)
    if g.ndim != 1:
        raise ValueError(f"groups must be a 1-D sequence of labels (one per value), got shape {g.shape}")
    if g.size != x.size:
        raise ValueError(
            f"values and groups must have the same length (one group label per run), got {x.size} values "
            f"and {g.size} group labels"
        )
    codes, _ = pd.factorize(g, use_na_sentinel=True)
    if (codes < 0).any():
        raise ValueError("groups contains missing labels (None/nan); give every run the condition it was run under")

    finite = np.isfinite(x)
    dropped = int(x.size - finite.sum())
    x, codes = x[finite], codes[finite]
    present = np.unique(codes)
    k, n_total = int(present.size), int(x.size)
    means = [float(x[codes == c].mean()) for c in present]
    df_between, df_within = k - 1, n_total - k

    statistic = p_value = effect = detectable = math.nan
    tukey = ""
    reason = ""
    if k < 2:
        reason = "inconclusive (fewer than 2 groups with data)"
    elif df_within < 1:
        reason = "inconclusive (no replicate runs: need more runs than groups)"
    elif all(np.ptp(x[codes == c]) == 0 for c in present):
        reason = "inconclusive (no variation)"
    else:
        res = anova_oneway(x, codes, use_var="equal")
        statistic, p_value = float(res.statistic), float(res.pvalue)
        within = sum(float(((x[codes == c] - x[codes == c].mean()) ** 2).sum()) for c in present)
        between = float(((x - x.mean()) ** 2).sum()) - within
        effect = math.sqrt(max(between, 0.0) / within) if within > 0 else math.inf
        sizes = [int((codes == c).sum()) for c in present]
        detectable = detectable_f(sizes, alpha)
        if min(sizes) >= 2:
            pairs = tukey_hsd(x, codes, alpha)
            tukey = f"{int(pairs['reject'].sum())} of {len(pairs)} pairs differ"

    significance = _significance(p_value, paper_p, alpha)
    verdict = Verdict.INCONCLUSIVE
    if not reason:
        verdict, reason = _verdict(None, significance, p_value, alpha)
        verdict, reason = _judge_power(verdict, reason, effect, detectable, "f")

    return {
        "claim": claim,
        "metric": metric,
        "test": "one-way ANOVA",
        "groups": f"{k} groups",
        "n": f"{n_total} runs",
        "ours": f"{_fmt(min(means))} … {_fmt(max(means))}" if means else "",
        "paper": "",
        "statistic": statistic,
        "df": f"{df_between}, {df_within}",
        "p_value": p_value,
        "paper_p": math.nan if paper_p is None else paper_p,
        **dict.fromkeys(("welch_p", "mann_whitney_u", "mann_whitney_p", "diff_low", "diff_high"), math.nan),
        "effect": effect,
        "detectable_effect": detectable,
        "detectable_difference": math.nan,
        "tukey": tukey,
        "direction_agrees": None,
        "significance_agrees": significance,
        "verdict": verdict,
        "reason": reason,
        "dropped": dropped,
    }


def claims_table(rows: list[dict]) -> pd.DataFrame:
    """Stack rows from :func:`t_test` / :func:`one_way_anova` into one DataFrame.

    Columns come in a fixed order (claim, metric, test, groups, n, paper, ours, paper_p, p_value,
    statistic, df, welch_p, mann_whitney_u, mann_whitney_p, diff_low, diff_high, effect,
    detectable_effect, detectable_difference, tukey, direction_agrees, significance_agrees,
    verdict, reason, dropped, capped, times_p, logrank_exact_p: :func:`with_capped_runs`); any extra keys follow,
    and a column missing from a row is filled with NaN. An empty list gives an empty table with
    those columns.
    """
    rows = list(rows)
    for i, row in enumerate(rows):
        if not isinstance(row, Mapping):
            raise ValueError(
                f"rows[{i}] is a {type(row).__name__}, not a dict; pass the rows that t_test / one_way_anova return"
            )
    df = pd.DataFrame([dict(r) for r in rows])
    if "capped" in df:  # a count, missing on the claims that are not convergence times
        df["capped"] = df["capped"].astype("Int64")
    extra = [c for c in df.columns if c not in _COLUMNS]
    return df.reindex(columns=_COLUMNS + extra)


def mean_ci(x: Sequence[float], confidence: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): the mean of ``x`` and its t-based confidence interval, for error bars.

    low, high = x̄ ∓ t_{1−α/2, n−1}·s/√n with α = 1 − confidence, via
    ``statsmodels.stats.weightstats.DescrStatsW(x).tconfint_mean(alpha)``. Non-finite values are
    dropped; with fewer than 2 finite values the interval is (nan, nan) (and the mean is nan when
    there are none).
    """
    confidence = _check_alpha(confidence, "confidence")
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"x must be a 1-D sequence of numbers, got {x!r}") from None
    if arr.ndim != 1:
        raise ValueError(f"x must be a 1-D sequence of numbers, got an array of shape {arr.shape}")
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(arr.mean())
    if arr.size < 2:
        return mean, math.nan, math.nan
    low, high = DescrStatsW(arr).tconfint_mean(alpha=1.0 - confidence)
    return mean, float(low), float(high)


def judging_words(row: Mapping[str, Any]) -> str:
    """One line of what stands beside a claim's test (Welch, Mann–Whitney, bootstrap, power, Tukey); "" if none."""

    def finite(key: str) -> bool:
        value = row.get(key)
        return isinstance(value, (int, float)) and math.isfinite(value)

    parts = []
    if finite("times_p"):
        parts.append(f"{'ANOVA' if row.get('groups', '').endswith('groups') else 't-test'} on the capped times "
                     f"p = {_fmt_p(row['times_p'])}")  # fmt: skip
    if finite("logrank_exact_p"):
        parts.append(f"log-rank by permutation p = {_fmt_p(row['logrank_exact_p'])}")
    if finite("welch_p"):
        parts.append(f"Welch p = {_fmt_p(row['welch_p'])}")
    if finite("mann_whitney_p"):
        parts.append(f"Mann–Whitney p = {_fmt_p(row['mann_whitney_p'])}")
    if finite("diff_low") and finite("diff_high"):
        parts.append(f"bootstrap 95 % CI of the difference {_fmt(row['diff_low'])} … {_fmt(row['diff_high'])}")
    if finite("effect") and finite("detectable_effect"):
        measure = "f" if row.get("test") == "one-way ANOVA" else "d"
        detectable = row["detectable_effect"]
        words = f"|{measure}| = {abs(row['effect']):.2f}, detectable at {POWER:.0%} power: {detectable:.2f}"
        if finite("detectable_difference"):
            words += f" (a difference of {_fmt(row['detectable_difference'])})"
        parts.append(words)
    if row.get("tukey"):
        parts.append(f"Tukey HSD: {row['tukey']}")
    return "; ".join(parts)
