"""Statistics for a small within-subject study (N = 4-8 per task): tests that return `TestResult`s.

Every p value says how it was obtained (``TestResult.method``); where N is small it is exact:

- Omnibus across conditions: Friedman test with its exact permutation p (every within-participant
  order, conditional on ties; seeded Monte Carlo where that is too large), effect Kendall's W
  (no CI: none keeps its coverage at N = 4-8, see `analysis.intervals`); repeated-measures ANOVA on
  complete cases (F test; partial eta squared with a noncentral-F CI; Greenhouse-Geisser p in the note).
- Pairs of conditions: Wilcoxon signed-rank test with its exact p over all sign assignments (zero
  differences dropped, Wilcoxon's rule; effect: matched-pairs rank-biserial r on the same ranks), and
  paired t (effect: Cohen's d_z); both with the t interval of the mean difference.
- Families: one Holm family per task, measure and kind of test, holding every planned test; a planned
  test that could not be computed is counted with p = 1 and named in the adjustment.
- Learning speed: per participant, the least-squares slope of each method's evaluations over episodes;
  the mean difference of the slopes gets an exact sign-flip permutation test and a t interval. The
  mixed model (value ~ episode x method, random intercept) is reported beside it as exploratory.
- Order effects: exact Friedman test over positions, and an exploratory mixed model.

Ties are decided after rounding (`analysis.exact.tie_round`). Monte-Carlo draws are seeded from
``seed`` and the test's identity, so adding a test never changes another. Differences are always
"first minus second" of the comparison.
"""

from __future__ import annotations

import gc
import itertools
import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import stats
from statsmodels.stats.multitest import multipletests

from analysis import exact, intervals, mixed
from analysis.results import EFFECT_SYMBOLS, TestResult, format_number, format_p, results_frame
from tips.seeding import stable_hash

__all__ = ["EFFECT_SYMBOLS", "TestResult", "format_number", "format_p", "results_frame"]

MIN_N = 3
LEVEL = intervals.LEVEL
WILCOXON = "Wilcoxon signed-rank"
PAIRED_T = "paired t"


def _rng(seed: int, *key: object) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, stable_hash("|".join(map(str, key)))]))


def complete_wide(long: pd.DataFrame, columns: str = "condition", value: str = "value",
                  order: Sequence[str] | None = None) -> pd.DataFrame:
    """participant x ``columns`` of ``value``, only participants with every column (complete cases)."""
    wide = long.pivot_table(index="participant", columns=columns, values=value, aggfunc="mean")
    if order is not None:
        wide = wide.reindex(columns=[c for c in order if c in wide.columns])
    return wide.dropna()


def too_few(n: int, min_n: int, what: str = "participants with complete data") -> str:
    return f"N = {n} {what}; this test needs at least {min_n}"


# ------------------------------------------------------------------------------------------ families


def holm_adjust(p: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p values, by statsmodels' multipletests."""
    # multipletests(method="holm") runs gc.collect(), which walks every object of the process (0.1-0.2 s
    # with torch and pandas loaded); frozen objects are skipped, so the call costs microseconds.
    gc.freeze()
    try:
        return multipletests(np.asarray(p, dtype=float), method="holm")[1]
    finally:
        gc.unfreeze()


def holm_family(results: Sequence[TestResult], family: str) -> list[TestResult]:
    """Holm-adjust ``results`` (every planned test of one family) in place with statsmodels'
    multipletests. A test that could not be computed stays in the family with p = 1 (it could not
    reject, and leaving it out would make the others' correction smaller than planned)."""
    results = list(results)
    m = len(results)
    missing = sum(not r.computed for r in results)
    for r in results:
        r.family, r.family_size = family, m
        r.p_adj_min = None if r.p_min is None else min(1.0, m * r.p_min)  # its Holm p if it were the smallest
    if m == 1:
        r = results[0]
        if r.computed:
            r.p_adj, r.adjustment = r.p, "none (one test)"
        return results
    p = [r.p if r.computed else 1.0 for r in results]
    if any(r.computed for r in results):
        adjusted = holm_adjust(p)
        label = f"Holm ({m} planned tests" + (f"; {missing} not computed, counted with p = 1)" if missing else ")")
        for r, q in zip(results, adjusted, strict=True):
            if r.computed:
                r.p_adj, r.adjustment = float(q), label
    return results


def _single(result: TestResult, family: str, reason: str = "none (omnibus test)") -> TestResult:
    result.family, result.family_size = family, 1
    result.p_adj_min = result.p_min
    if result.computed:
        result.p_adj, result.adjustment = result.p, reason
    return result


def is_significant(result: TestResult, alpha: float = 0.05) -> bool:
    """Adjusted p (or p where there is no adjustment) below ``alpha``; never for exploratory results."""
    if result.exploratory:
        return False
    p = result.p_adj if result.p_adj is not None else result.p
    return p is not None and not math.isnan(p) and p < alpha


# ------------------------------------------------------------------------------------------ Friedman


def friedman(wide: pd.DataFrame, *, task: str, analysis: str, measure: str, seed: int = 0,
             min_n: int = MIN_N, comparison: str = "all conditions") -> TestResult:
    """Friedman test over the columns of ``wide`` (participants x conditions, complete cases) with its
    exact permutation p; effect: Kendall's W (tie-corrected)."""
    n, k = wide.shape
    out = TestResult(task, analysis, measure, "Friedman", comparison, n)
    if k < 3:
        out.note = f"{k} condition{'' if k == 1 else 's'} with data; the Friedman test needs at least 3"
        return out
    if n < min_n:
        out.note = too_few(n, min_n)
        return out
    chi2, w, p, how = exact.friedman_p(wide.to_numpy(float), rng=_rng(seed, task, analysis, measure, "friedman"))
    if not math.isfinite(chi2):
        out.note = "every participant has the same value in every condition: nothing to rank"
        return out
    out.statistic_name, out.statistic, out.df, out.p = "chi2", chi2, str(k - 1), p
    out.effect_name, out.effect = "Kendall's W", w
    out.method, out.p_min, out.mc_se = how.method, how.p_min, how.mc_se
    out.ci_method = intervals.W_NO_CI
    return out


# ------------------------------------------------------------------------------------ pairwise tests


def rank_biserial(d: np.ndarray) -> float:
    """Matched-pairs rank-biserial correlation (T+ - T-) / (T+ + T-) over the non-zero differences
    (zeros dropped before ranking, as in `wilcoxon`)."""
    return float(exact.signed_rank(np.asarray(d, dtype=float))[3][0])


def _mean_difference_ci(out: TestResult, d: np.ndarray) -> None:
    out.estimate = float(d.mean())
    lo, hi = intervals.t_interval(d)
    out.ci_low, out.ci_high = float(lo), float(hi)
    out.ci_of, out.ci_method = "mean difference (t interval)", "t interval"


def wilcoxon(x: np.ndarray, y: np.ndarray, *, task: str, analysis: str, measure: str, comparison: str,
             min_n: int = MIN_N) -> TestResult:
    """Two-sided Wilcoxon signed-rank test of paired x and y, exact; zero differences dropped before
    ranking (Wilcoxon's rule); effect: rank-biserial r on the same ranks (positive: x > y); CI: the
    t interval of mean(x - y)."""
    d = exact.tie_round(np.asarray(x, float) - np.asarray(y, float), axis=None)
    out = TestResult(task, analysis, measure, WILCOXON, comparison, len(d))
    if len(d) < min_n:
        out.note = too_few(len(d), min_n, "pairs")
        return out
    _mean_difference_ci(out, d)
    t, p, m, r = (v[0] for v in exact.signed_rank(d))
    m = int(m)
    if m == 0:
        out.note = f"all {len(d)} differences are zero: no difference to test"
        return out
    out.statistic_name, out.statistic, out.p = "T", float(t), float(p)
    out.effect_name, out.effect = "rank-biserial r", float(r)
    out.method = f"exact: all 2^{m} = {2 ** m} sign assignments of the mid-ranks"
    out.p_min = exact.signed_rank_p_min(m)
    zeros = len(d) - m
    if zeros:
        out.note = f"{zeros} zero difference{'s' if zeros > 1 else ''} dropped before ranking; {m} non-zero"
    return out


def paired_t(x: np.ndarray, y: np.ndarray, *, task: str, analysis: str, measure: str, comparison: str,
             min_n: int = MIN_N) -> TestResult:
    """Paired t test of x and y; effect: Cohen's d_z = mean(d) / sd(d); CI: t interval of mean(x - y)."""
    d = np.asarray(x, float) - np.asarray(y, float)
    out = TestResult(task, analysis, measure, PAIRED_T, comparison, len(d))
    if len(d) < min_n:
        out.note = too_few(len(d), min_n, "pairs")
        return out
    sd = float(exact.tie_round(d, axis=None).std(ddof=1))
    if sd == 0:
        out.estimate = float(d.mean())
        out.ci_low = out.ci_high = float(d.mean())
        out.ci_of = "mean difference"
        out.note = "the differences are all equal (SD 0): t is undefined"
        return out
    _mean_difference_ci(out, d)
    res = stats.ttest_rel(x, y)
    out.statistic_name, out.statistic, out.df, out.p = "t", float(res.statistic), str(int(res.df)), float(res.pvalue)
    out.effect_name, out.effect = "Cohen's d_z", float(d.mean() / d.std(ddof=1))
    out.method = f"t distribution ({int(res.df)} df; assumes normal differences)"
    out.p_min = 0.0
    return out


def pairwise(wide: pd.DataFrame, pairs: Sequence[tuple[str, str]] | None = None, *, task: str, analysis: str,
             measure: str, names: dict[str, str] | None = None,
             min_n: int = MIN_N) -> tuple[list[TestResult], list[TestResult]]:
    """(Wilcoxon results, paired t results) for each pair of columns of ``wide`` (all pairs by default; a
    pair with a column missing is a planned test that could not be computed), unadjusted: the caller
    puts them into their families. Each pair uses the participants with both values."""
    names = names or {}
    pairs = list(pairs) if pairs is not None else list(itertools.combinations(wide.columns, 2))
    wil, tt = [], []
    for a, b in pairs:
        label = f"{names.get(a, a)} vs {names.get(b, b)}"
        if a not in wide.columns or b not in wide.columns:
            gone = " and ".join(names.get(c, c) for c in (a, b) if c not in wide.columns)
            wil.append(TestResult(task, analysis, measure, WILCOXON, label, 0, note=f"no data for {gone}"))
            tt.append(TestResult(task, analysis, measure, PAIRED_T, label, 0, note=f"no data for {gone}"))
            continue
        both = wide[[a, b]].dropna()
        x, y = both[a].to_numpy(float), both[b].to_numpy(float)
        wil.append(wilcoxon(x, y, task=task, analysis=analysis, measure=measure, comparison=label, min_n=min_n))
        tt.append(paired_t(x, y, task=task, analysis=analysis, measure=measure, comparison=label, min_n=min_n))
    return wil, tt


# ------------------------------------------------------------------------------------------ RM ANOVA


def rm_anova_parts(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, partial eta squared) of one-way repeated-measures ANOVA for matrices x (..., n, k)."""
    n, k = x.shape[-2:]
    grand = x.mean(axis=(-2, -1), keepdims=True)
    ss_cond = n * ((x.mean(axis=-2, keepdims=True) - grand) ** 2).sum(axis=(-2, -1))
    resid = x - x.mean(axis=-1, keepdims=True) - x.mean(axis=-2, keepdims=True) + grand
    ss_err = (resid ** 2).sum(axis=(-2, -1))
    with np.errstate(divide="ignore", invalid="ignore"):
        f = (ss_cond / (k - 1)) / (ss_err / ((n - 1) * (k - 1)))
        return f, ss_cond / (ss_cond + ss_err)


def greenhouse_geisser(x: np.ndarray) -> float:
    """Greenhouse-Geisser epsilon of the conditions' covariance (n x k data)."""
    k = x.shape[1]
    s = np.cov(x, rowvar=False)
    c = np.eye(k) - np.ones((k, k)) / k
    sc = c @ s @ c
    denominator = (k - 1) * np.trace(sc @ sc)
    return float(np.trace(sc) ** 2 / denominator) if denominator > 0 else 1.0


def rm_anova(wide: pd.DataFrame, *, task: str, analysis: str, measure: str, min_n: int = MIN_N,
             comparison: str = "all conditions") -> TestResult:
    """One-way repeated-measures ANOVA over the columns of ``wide`` (complete cases), as statsmodels'
    AnovaRM computes it; effect: partial eta squared with the noncentral-F interval of its population
    value; the Greenhouse-Geisser corrected p in the note."""
    n, k = wide.shape
    out = TestResult(task, analysis, measure, "repeated-measures ANOVA", comparison, n)
    if k < 2:
        out.note = f"{k} condition{'' if k == 1 else 's'} with data; the ANOVA needs at least 2"
        return out
    if n < min_n:
        out.note = too_few(n, min_n)
        return out
    x = exact.tie_round(wide.to_numpy(float), axis=None)
    within = x - x.mean(axis=1, keepdims=True)
    if np.allclose(within, 0):
        out.note = "no variation between conditions within participants: F is undefined"
        return out
    resid = within - x.mean(axis=0, keepdims=True) + x.mean()
    if np.allclose(resid, 0, atol=1e-12 * max(1.0, float(np.abs(x).max()))):
        out.note = "no residual variation (every participant differs between conditions identically): F is undefined"
        return out
    f, eta = (float(v) for v in rm_anova_parts(x))
    df1, df2 = k - 1, (n - 1) * (k - 1)
    out.statistic_name, out.statistic, out.df = "F", f, f"{df1:g}, {df2:g}"
    out.p = float(stats.f.sf(f, df1, df2))
    out.method = "F distribution (assumes normal errors and sphericity)"
    out.p_min = 0.0
    out.effect_name, out.effect = "partial eta squared", eta
    out.ci_low, out.ci_high = intervals.partial_eta_squared_interval(f, df1, df2, n * k)
    out.ci_of = "partial eta squared (population value; noncentral F inversion)"
    out.ci_method = "noncentral F inversion"
    eps = greenhouse_geisser(x)
    p_gg = float(stats.f.sf(f, eps * df1, eps * df2))
    out.note = f"Greenhouse-Geisser epsilon = {eps:.2f}, corrected {format_p(p_gg)}"
    return out


# -------------------------------------------------------------------------------------- learning speed


def participant_slopes(curves: pd.DataFrame, a: str = "tips", b: str = "dcoach") -> pd.DataFrame:
    """Per participant with both curves: the least-squares slope of ``value`` over ``episode`` for methods
    ``a`` and ``b`` on the observed (not padded) evaluations, and their difference (a - b)."""
    d = curves[curves["method"].isin([a, b]) & ~curves["padded"].astype(bool)]
    rows = []
    for p, g in d.groupby("participant", sort=True):
        slopes = {}
        for method, h in g.groupby("method"):
            if h["episode"].nunique() >= 2:
                e, v = h["episode"].to_numpy(float), h["value"].to_numpy(float)
                slopes[method] = float(((e - e.mean()) * (v - v.mean())).sum() / ((e - e.mean()) ** 2).sum())
        if a in slopes and b in slopes:
            rows.append({"participant": p, "slope_a": slopes[a], "slope_b": slopes[b],
                         "difference": slopes[a] - slopes[b]})
    return pd.DataFrame(rows, columns=["participant", "slope_a", "slope_b", "difference"])


def slope_difference(curves: pd.DataFrame, *, task: str, a: str = "tips", b: str = "dcoach",
                     names: dict[str, str] | None = None, seed: int = 0, min_n: int = MIN_N) -> TestResult:
    """Does ``a`` learn faster than ``b``? The mean over participants of (slope of a - slope of b), tested
    by flipping the sign of each participant's difference (exact over all 2^N assignments: under the null
    the two methods' labels are exchangeable within a participant), with its t interval."""
    names = names or {}
    label = f"{names.get(a, a)} vs {names.get(b, b)}: slope per episode (per-participant slopes)"
    slopes = participant_slopes(curves, a, b)
    n = len(slopes)
    out = TestResult(task, "learning curves", "evaluation return", "sign-flip permutation", label, n)
    if n < min_n:
        out.note = too_few(n, min_n, f"participants with both {names.get(a, a)} and {names.get(b, b)} curves "
                                     "of 2 or more evaluations")
        return out
    d = exact.tie_round(slopes["difference"].to_numpy(float), axis=None)
    out.estimate = float(d.mean())
    lo, hi = intervals.t_interval(d)
    out.ci_low, out.ci_high = float(lo), float(hi)
    out.ci_of = "mean difference of the per-participant slopes (t interval)"
    out.ci_method = "t interval"
    if np.all(d == 0):
        out.note = "every participant's slopes are equal: no difference to test"
        return out
    how = exact.sign_flip_p(d, rng=_rng(seed, task, "slope difference", a, b))
    out.p, out.method, out.p_min, out.mc_se = how.p, how.method + " of the slope differences", how.p_min, how.mc_se
    return out


def learning_curve_model(curves: pd.DataFrame, *, task: str, a: str = "tips", b: str = "dcoach",
                         names: dict[str, str] | None = None, min_n: int = MIN_N) -> list[TestResult]:
    """Exploratory MixedLM value ~ episode x method (reference ``b``), random intercept per participant, on
    the observed (not padded) evaluations of ``a`` and ``b``: the method difference at the first episode
    and the difference in slope per episode (the interaction)."""
    names = names or {}
    label = f"{names.get(a, a)} vs {names.get(b, b)}"
    d = curves[curves["method"].isin([a, b]) & ~curves["padded"].astype(bool)].copy()
    n = d["participant"].nunique()
    both = int(d.groupby("participant")["method"].nunique().eq(2).sum())
    results = [TestResult(task, "learning curves", "evaluation return", "linear mixed model", f"{label}: {what}", n,
                          exploratory=True)
               for what in ("method at episode 1", "episode x method (slope per episode)")]
    if both < min_n:
        for r in results:
            r.note = too_few(both, min_n, f"participants with both {names.get(a, a)} and {names.get(b, b)} curves")
        return results
    if d["value"].std() == 0:
        for r in results:
            r.note = "every evaluation has the same value: nothing to model"
        return results
    d["episode0"] = d["episode"] - 1
    d["is_a"] = (d["method"] == a).astype(float)
    fit = mixed.fit_mixed("value ~ episode0 * is_a", d)
    if fit.fit is None:
        for r in results:
            r.note = fit.describe()
        return results
    mixed.coefficient(fit, "is_a", results[0], n)
    mixed.coefficient(fit, "episode0:is_a", results[1], n)
    return results


# ------------------------------------------------------------------------------------- order effects


def order_effects(long: pd.DataFrame, *, task: str, measure: str, seed: int = 0,
                  min_n: int = MIN_N, exploratory: bool = True) -> list[TestResult]:
    """Does the position in the sequence (1-based) predict ``value``? The exact Friedman test over
    positions (participants x position), and (``exploratory``) an exploratory MixedLM value ~ position +
    C(condition) with a random intercept (the position slope)."""
    wide = complete_wide(long, columns="position")
    fr = friedman(wide, task=task, analysis="order effects", measure=measure, seed=seed, min_n=min_n,
                  comparison="positions 1-" + str(wide.shape[1]))
    _single(fr, f"{task}: {measure}, order (Friedman)", "none (one test)")
    if not exploratory:
        return [fr]
    mm = TestResult(task, "order effects", measure, "linear mixed model", "position (slope per position)",
                    int(long["participant"].nunique()), exploratory=True)
    d = long.dropna(subset=["value", "position"]).copy()
    n = int(d["participant"].nunique())
    if n < min_n:
        mm.note = too_few(n, min_n, "participants")
    elif d["value"].std() == 0:
        mm.note = "every value is the same: nothing to model"
    else:
        d["position1"] = d["position"].astype(float)
        d["condition"] = d["condition"].astype(str)
        fit = mixed.fit_mixed("value ~ position1 + C(condition)", d)
        if fit.fit is None:
            mm.note = fit.describe()
        else:
            mixed.coefficient(fit, "position1", mm, n)
    return [fr, mm]


# ---------------------------------------------------------------------------------- the study's tests


def compare_conditions(long: pd.DataFrame, *, task: str, measure: str, order: Sequence[str],
                       names: dict[str, str], seed: int = 0, min_n: int = MIN_N,
                       pair_order: Sequence[str] | None = None,
                       extra_pairs: Sequence[tuple[str, str]] = (), extra_long: pd.DataFrame | None = None,
                       extra_analysis: str = "TIPS vs baselines") -> list[TestResult]:
    """Friedman and RM ANOVA across the conditions of ``order`` (complete cases), then every pair (a, b)
    with a before b in ``pair_order`` (default ``order``), Wilcoxon and paired t; plus ``extra_pairs``
    from ``extra_long`` (e.g. TIPS vs the baselines) in the same families: one Holm family of Wilcoxon
    tests and one of t tests for the measure."""
    wide_all = long.pivot_table(index="participant", columns="condition", values="value", aggfunc="mean")
    present = [c for c in order if c in wide_all.columns]
    complete = wide_all.reindex(columns=present).dropna()
    omnibus = [friedman(complete, task=task, analysis="across conditions", measure=measure, seed=seed, min_n=min_n),
               rm_anova(complete, task=task, analysis="across conditions", measure=measure, min_n=min_n)]
    missing = [names.get(c, c) for c in order if c not in wide_all.columns]
    for r in omnibus:
        if missing:
            r.note = "; ".join(x for x in (r.note, f"no data for {', '.join(missing)}") if x)
        _single(r, f"{task}: {measure}, omnibus ({r.test})")
    ranked = [c for c in (pair_order or order) if c in order]
    pairs = list(itertools.combinations(ranked, 2))
    wil, tt = pairwise(wide_all, pairs, task=task, analysis="pairs of conditions", measure=measure, names=names,
                       min_n=min_n)
    if extra_pairs:
        wide_extra = (extra_long if extra_long is not None else long).pivot_table(
            index="participant", columns="series", values="value", aggfunc="mean")
        w2, t2 = pairwise(wide_extra, extra_pairs, task=task, analysis=extra_analysis, measure=measure, names=names,
                          min_n=min_n)
        wil, tt = wil + w2, tt + t2
    holm_family(wil, f"{task}: {measure}, pairwise ({WILCOXON})")
    holm_family(tt, f"{task}: {measure}, pairwise ({PAIRED_T}, secondary)")
    return omnibus + wil + tt


def paired_measures(wide: pd.DataFrame, a: str, b: str, measures: Sequence[str], *, task: str, analysis: str,
                    names: dict[str, str], family: str, min_n: int = MIN_N) -> list[TestResult]:
    """Conditions ``a`` vs ``b`` on several measures (``wide``: a column per (measure, condition)): Wilcoxon
    and paired t per measure, each kind of test one Holm family over the measures."""
    label = f"{names.get(a, a)} vs {names.get(b, b)}"
    wil, tt = [], []
    for m in measures:
        if (m, a) not in wide.columns or (m, b) not in wide.columns:
            wil.append(TestResult(task, analysis, m, WILCOXON, label, 0, note="no data"))
            tt.append(TestResult(task, analysis, m, PAIRED_T, label, 0, note="no data"))
            continue
        both = wide[[(m, a), (m, b)]].dropna()
        x, y = both[(m, a)].to_numpy(float), both[(m, b)].to_numpy(float)
        wil.append(wilcoxon(x, y, task=task, analysis=analysis, measure=m, comparison=label, min_n=min_n))
        tt.append(paired_t(x, y, task=task, analysis=analysis, measure=m, comparison=label, min_n=min_n))
    return holm_family(wil, f"{task}: {family} ({WILCOXON})") + holm_family(tt, f"{task}: {family} ({PAIRED_T}, "
                                                                              "secondary)")


def study_statistics(summary: pd.DataFrame, tlx: pd.DataFrame, curves: pd.DataFrame, performance: pd.DataFrame,
                     protocol, *, seed: int = 0, min_n: int = MIN_N,
                     baselines_planned: bool = False, exploratory: bool = True) -> list[TestResult]:
    """Every test of the report, per task: performance across conditions (omnibus, pairs and, when
    ``baselines_planned``, TIPS vs BC* and GAIL* in the same family), learning speed TIPS vs D-COACH
    (sign-flip test; mixed model, exploratory), feedback rate TIPS vs D-COACH, raw (and weighted) TLX
    across conditions, TLX subscales TIPS vs D-COACH, and order effects on performance and raw TLX.

    ``summary``, ``tlx``, ``curves`` and ``performance`` are `analysis.metrics`' condition_summary,
    tlx_scores, learning_curves and performance_long frames. ``exploratory``: also the mixed models
    (labelled exploratory: their p values are not valid with this few participants).
    """
    from analysis.metrics import SUBSCALE_TITLES, series_names, series_order, task_order

    names = series_names(protocol)
    order = series_order(protocol, [c.id for c in protocol.conditions])
    pair_order = order[::-1]  # TIPS first: "TIPS vs D-COACH", ..., "state vs action"
    by_method = {c.method: c.id for c in reversed(protocol.conditions)}
    tips, dcoach = by_method.get("tips"), by_method.get("dcoach")
    kw = {"seed": seed, "min_n": min_n}
    results: list[TestResult] = []
    for task in task_order(protocol):
        s = summary[summary["task"] == task]
        perf = s.rename(columns={"performance": "value"})
        extra = [(tips, m) for m in ("bc", "gail")] if tips and baselines_planned else []
        results += compare_conditions(perf, task=task, measure="performance", order=order, names=names,
                                      pair_order=pair_order, extra_pairs=extra,
                                      extra_long=performance[performance["task"] == task], **kw)
        if tips and dcoach:
            c = curves[curves["task"] == task].copy()
            c["method"] = c["condition"].map({tips: "tips", dcoach: "dcoach"})
            c = c.dropna(subset=["method"])
            slope = slope_difference(c, task=task, names=names, **kw)
            results.append(_single(slope, f"{task}: learning speed", "none (one test)"))
            if exploratory:
                results += learning_curve_model(c, task=task, names=names, min_n=min_n)
            wide = s.pivot_table(index="participant", columns="condition", values="feedback_rate", aggfunc="mean")
            wil, tt = pairwise(wide, [(tips, dcoach)], task=task, analysis="teaching", measure="feedback_rate",
                               names=names, min_n=min_n)
            results += [_single(r, f"{task}: feedback_rate ({r.test})", "none (one test)") for r in wil + tt]
        t = tlx[tlx["task"] == task]
        totals = ["raw_tlx"] + (["weighted_tlx"] if len(t) and t["weighted_tlx"].notna().any() else [])
        if len(t):
            for m in totals:
                results += compare_conditions(t.rename(columns={m: "value"}), task=task, measure=m, order=order,
                                              names=names, pair_order=pair_order, **kw)
        if tips and dcoach and len(t):
            measures = [f"tlx_{k}" for k in SUBSCALE_TITLES]
            wide = t.rename(columns={k: f"tlx_{k}" for k in SUBSCALE_TITLES}).pivot_table(
                index="participant", columns="condition", values=measures, aggfunc="mean")
            results += paired_measures(wide, tips, dcoach, measures, task=task, analysis="TLX subscales",
                                       names=names, family="TLX subscales", min_n=min_n)
        results += order_effects(perf.dropna(subset=["value"]), task=task, measure="performance",
                                 exploratory=exploratory, **kw)
        if len(t):
            results += order_effects(t.rename(columns={"raw_tlx": "value"}), task=task, measure="raw_tlx",
                                     exploratory=exploratory, **kw)
    return results
