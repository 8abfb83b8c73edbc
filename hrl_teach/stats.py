"""The statsmodels tests named after the paper's claims.

Johnson & Weitzenfeld back each claim with a classical test, and a reproduction should use the
same ones, so that "the paper found X, we found Y" compares like with like:

* **Experiments 1–3** compare two conditions (e.g. PPO vs Option-Critic), 5 seeds each, on
  convergence time and path length, with a **two-sample Student t-test** (pooled variance).
* **Experiment 4** sweeps 11 values of ξ, 5 seeds each, and asks whether convergence time,
  average option length or shortest path depend on ξ at all, with a **one-way ANOVA**.

Student t-test (pooled variance)
--------------------------------
For groups a and b with sizes n₁, n₂, means x̄₁, x̄₂ and sample variances s₁², s₂²::

    s_p² = ((n₁ − 1)·s₁² + (n₂ − 1)·s₂²) / (n₁ + n₂ − 2)        pooled variance
    t    = (x̄₁ − x̄₂) / (s_p · √(1/n₁ + 1/n₂))
    df   = n₁ + n₂ − 2
    p    = 2 · P(T_df ≥ |t|)                                      two-sided

It assumes both groups share one variance. Welch's test drops that assumption (it uses
s₁²/n₁ + s₂²/n₂ and Welch–Satterthwaite df); the two agree when n₁ = n₂ and s₁ = s₂ but not in
general, so use the pooled test to reproduce the paper's numbers.

One-way ANOVA (equal variances)
-------------------------------
For k groups, N runs in all, group j with n_j runs and mean x̄_j, grand mean x̄::

    SS_between = Σ_j n_j · (x̄_j − x̄)²                          df_between = k − 1
    SS_within  = Σ_j Σ_i (x_ij − x̄_j)²                          df_within  = N − k
    F = (SS_between / (k − 1)) / (SS_within / (N − k))
    p = P(F_{k−1, N−k} ≥ F)

A small p says *some* group mean differs, not which one. With k = 2 it is the t-test: F = t².

Confidence interval of a mean (for plots)
-----------------------------------------
::

    x̄ ± t_{1−α/2, n−1} · s / √n          α = 1 − confidence

Comparing with the paper
------------------------
Each test returns one tidy row (a dict); :func:`claims_table` stacks rows into a DataFrame.

* *direction agrees*: sign(x̄₁ − x̄₂) is the same as in the paper's means.
* *significance agrees*: (p < α) is the same as (paper's p < α).

Where the paper found a significant difference, a row "agrees" when both agree. Where the
paper found none (p ≥ α), only the significance is compared ("agrees (neither significant)"):
the sign of a difference the paper did not find is noise.

With 5 seeds per group the tests have little power, so "significance differs" is often a
question of sample size rather than a contradiction; the direction is the sturdier check.

Runs with a non-finite value (an agent that never reached the goal has best path length ∞) are
dropped before testing and counted in the row's ``dropped`` key.

Example::

    >>> row = t_test([1, 2, 3], [4, 5, 6], claim="exp1", metric="steps", labels=("PPO", "OC"))
    >>> round(row["statistic"], 3), row["df"], row["verdict"]
    (-3.674, 4.0, 'significant (p = 0.021)')
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from statsmodels.stats.oneway import anova_oneway
from statsmodels.stats.weightstats import DescrStatsW, ttest_ind

from hrl_teach.verdict import Verdict

__all__ = ["claims_table", "mean_ci", "one_way_anova", "t_test"]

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
    "direction_agrees",
    "significance_agrees",
    "verdict",
    "reason",
    "dropped",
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

    Returns a dict with keys ``claim, metric, test, groups, n, ours, paper, statistic, df, p_value,
    paper_p, direction_agrees, significance_agrees, verdict, dropped``. ``statistic``, ``df`` and
    ``p_value`` are nan when a group has fewer than 2 finite values; ``statistic`` and ``p_value``
    are nan when neither group varies (the pooled variance is 0 and t is undefined).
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

    direction = None
    if pm is not None:
        ours_diff, paper_diff = mean_a - mean_b, pm[0] - pm[1]
        if math.isfinite(ours_diff) and ours_diff != 0 and paper_diff != 0:
            direction = bool((ours_diff > 0) == (paper_diff > 0))
    significance = _significance(p_value, paper_p, alpha)
    verdict = Verdict.INCONCLUSIVE
    if not reason:
        verdict, reason = _verdict(direction, significance, p_value, alpha, paper_p)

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
    ``significance_agrees`` compares p < alpha with paper_p < alpha.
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

    statistic = p_value = math.nan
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

    significance = _significance(p_value, paper_p, alpha)
    verdict = Verdict.INCONCLUSIVE
    if not reason:
        verdict, reason = _verdict(None, significance, p_value, alpha)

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
        "direction_agrees": None,
        "significance_agrees": significance,
        "verdict": verdict,
        "reason": reason,
        "dropped": dropped,
    }


def claims_table(rows: list[dict]) -> pd.DataFrame:
    """Stack rows from :func:`t_test` / :func:`one_way_anova` into one DataFrame.

    Columns come in a fixed order (claim, metric, test, groups, n, paper, ours, paper_p, p_value,
    statistic, df, direction_agrees, significance_agrees, verdict, dropped); any extra keys follow,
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
