"""analysis.stats on fixed synthetic data: agreement with direct scipy / statsmodels calls, a planted
effect found and a null effect mostly not, and stated reasons instead of crashes or NaN."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import statsmodels.formula.api as smf
from scipy import stats
from statsmodels.stats.anova import AnovaRM
from statsmodels.stats.multitest import multipletests

from analysis import stats as st

CONDITIONS = ["teleop_action", "teleop_state", "dcoach", "tips"]
CTX = {"task": "cartpole", "analysis": "test", "measure": "performance"}


def synthetic_long(seed: int, n: int = 8, shift: dict[str, float] | None = None, noise: float = 0.1) -> pd.DataFrame:
    """participant x condition values: a participant intercept, noise, and ``shift`` added per condition."""
    rng = np.random.default_rng(seed)
    shift = shift or {}
    rows = []
    for p in range(1, n + 1):
        u = rng.normal(0.5, 0.15)
        for k, c in enumerate(CONDITIONS):
            rows.append({"participant": p, "condition": c, "position": (p + k) % len(CONDITIONS),
                         "value": u + shift.get(c, 0.0) + rng.normal(0, noise)})
    return pd.DataFrame(rows)


def wide_of(long: pd.DataFrame) -> pd.DataFrame:
    return long.pivot(index="participant", columns="condition", values="value")[CONDITIONS]


def test_friedman_and_kendalls_w_agree_with_scipy() -> None:
    wide = wide_of(synthetic_long(1, shift={"tips": 0.1}))
    r = st.friedman(wide, **CTX, n_boot=500)
    ref = stats.friedmanchisquare(*wide.to_numpy().T)
    assert r.statistic == pytest.approx(ref.statistic) and r.p == pytest.approx(ref.pvalue)
    assert r.df == "3" and r.n == 8
    assert r.effect == pytest.approx(ref.statistic / (8 * 3))
    assert r.ci_low <= r.effect <= r.ci_high
    # ties within a participant: scipy's tie correction, and ours for the bootstrap, agree
    tied = wide.round(1)
    tied.iloc[0, :2] = tied.iloc[0, 0]
    assert st.friedman(tied, **CTX, n_boot=100).statistic == pytest.approx(
        stats.friedmanchisquare(*tied.to_numpy().T).statistic)


def test_pairwise_tests_agree_with_scipy_and_holm_with_statsmodels() -> None:
    wide = wide_of(synthetic_long(2, shift={"tips": 0.15, "dcoach": 0.05}))
    results = st.pairwise(wide, task="cartpole", analysis="test", measure="performance", n_boot=500)
    wil = [r for r in results if r.test == "Wilcoxon signed-rank"]
    tt = [r for r in results if r.test == "paired t"]
    assert len(wil) == len(tt) == 6
    for r, (a, b) in zip(wil, [(a, b) for i, a in enumerate(CONDITIONS) for b in CONDITIONS[i + 1:]], strict=True):
        ref = stats.wilcoxon(wide[a], wide[b])
        assert (r.statistic, r.p) == (pytest.approx(ref.statistic), pytest.approx(ref.pvalue))
        d = (wide[a] - wide[b]).to_numpy()
        ranks = stats.rankdata(np.abs(d))
        assert r.effect == pytest.approx((ranks[d > 0].sum() - ranks[d < 0].sum()) / ranks.sum())
        assert r.estimate == pytest.approx(d.mean()) and r.ci_low <= r.estimate <= r.ci_high
    assert [r.p_adj for r in wil] == pytest.approx(list(multipletests([r.p for r in wil], method="holm")[1]))
    for r, (a, b) in zip(tt, [(a, b) for i, a in enumerate(CONDITIONS) for b in CONDITIONS[i + 1:]], strict=True):
        ref = stats.ttest_rel(wide[a], wide[b])
        d = wide[a] - wide[b]
        assert (r.statistic, r.p) == (pytest.approx(ref.statistic), pytest.approx(ref.pvalue))
        assert r.effect == pytest.approx(d.mean() / d.std(ddof=1))
        ci = ref.confidence_interval(0.95)
        assert (r.ci_low, r.ci_high) == (pytest.approx(ci.low), pytest.approx(ci.high))
    assert [r.p_adj for r in tt] == pytest.approx(list(multipletests([r.p for r in tt], method="holm")[1]))


def test_rank_biserial_and_holm_by_hand() -> None:
    assert st.rank_biserial(np.array([1.0, 2.0, -3.0, 4.0, 0.0])) == pytest.approx((1 + 2 + 4 - 3) / 10)
    p = [0.01, 0.04, 0.03, 0.5]
    assert st.holm_adjust(p) == pytest.approx(multipletests(p, method="holm")[1])


def test_bootstrap_ci_is_scipys_percentile_bootstrap() -> None:
    d = np.random.default_rng(3).normal(0.2, 0.3, 8)
    ours = st.bootstrap_mean_ci(d, np.random.default_rng(5), n_boot=2000)
    ref = stats.bootstrap((d,), np.mean, n_resamples=2000, method="percentile", rng=np.random.default_rng(5))
    assert ours == (pytest.approx(ref.confidence_interval.low), pytest.approx(ref.confidence_interval.high))


def test_seeded_results_are_reproducible() -> None:
    long = synthetic_long(4, shift={"tips": 0.1})
    kw = {"task": "cartpole", "measure": "performance", "order": CONDITIONS, "names": {}, "n_boot": 300}
    a = st.results_frame(st.compare_conditions(long, seed=11, **kw))
    b = st.results_frame(st.compare_conditions(long, seed=11, **kw))
    pd.testing.assert_frame_equal(a, b)


def test_rm_anova_agrees_with_statsmodels() -> None:
    long = synthetic_long(5, shift={"tips": 0.1})
    r = st.rm_anova(wide_of(long), **CTX, n_boot=200)
    ref = AnovaRM(long, "value", "participant", within=["condition"]).fit().anova_table.iloc[0]
    assert r.statistic == pytest.approx(ref["F Value"]) and r.p == pytest.approx(ref["Pr > F"])
    assert r.df == f"{ref['Num DF']:g}, {ref['Den DF']:g}"
    f, df1, df2 = ref["F Value"], ref["Num DF"], ref["Den DF"]
    assert r.effect == pytest.approx(f * df1 / (f * df1 + df2))
    eps = st.greenhouse_geisser(wide_of(long).to_numpy())
    assert 1 / 3 - 1e-9 <= eps <= 1 + 1e-9


@pytest.mark.filterwarnings("ignore::statsmodels.tools.sm_exceptions.ConvergenceWarning")
def test_learning_curve_model_agrees_with_mixedlm() -> None:
    rng = np.random.default_rng(6)
    rows = []
    for p in range(1, 9):
        u = rng.normal(0, 0.1)
        for method, slope in (("tips", 0.12), ("dcoach", 0.06)):
            for k in range(1, 9):
                rows.append({"participant": p, "method": method, "condition": method, "task": "cartpole",
                             "episode": k, "value": 0.1 + u + slope * k + rng.normal(0, 0.05), "padded": False})
    curves = pd.DataFrame(rows)
    level, slope = st.learning_curve_model(curves, task="cartpole")
    d = curves.assign(episode0=curves["episode"] - 1, is_a=(curves["method"] == "tips").astype(float))
    ref = smf.mixedlm("value ~ episode0 * is_a", d, groups=d["participant"]).fit(reml=True, method="lbfgs")
    assert slope.effect == pytest.approx(ref.params["episode0:is_a"], rel=1e-4)
    assert slope.p == pytest.approx(ref.pvalues["episode0:is_a"], rel=1e-3)
    assert level.effect == pytest.approx(ref.params["is_a"], rel=1e-4)
    assert slope.effect == pytest.approx(0.06, abs=0.02) and st.is_significant(slope)


def _detected(long: pd.DataFrame, seed: int) -> tuple[bool, bool]:
    """(Friedman significant, TIPS's Wilcoxon against every other condition significant after Holm)."""
    results = st.compare_conditions(long, task="t", measure="performance", order=CONDITIONS, names={}, seed=seed,
                                    n_boot=200, pair_order=CONDITIONS[::-1])
    friedman = next(r for r in results if r.test == "Friedman")
    tips_pairs = [r for r in results if r.test == "Wilcoxon signed-rank" and r.comparison.startswith("tips vs")]
    return st.is_significant(friedman), all(st.is_significant(r) for r in tips_pairs)


def test_a_planted_effect_is_detected_and_a_null_one_mostly_not() -> None:
    seeds = range(40)
    # shift 0.2 against noise SD 0.1: d_z of about 1.4 per pair, N = 10 (the paper's N per task is 6-8)
    planted = [_detected(synthetic_long(s, n=10, shift={"tips": 0.2}), s) for s in seeds]
    null = [_detected(synthetic_long(1000 + s, n=10), s) for s in seeds]
    omnibus_power = np.mean([a for a, _ in planted])
    pair_power = np.mean([b for _, b in planted])
    omnibus_false = np.mean([a for a, _ in null])
    any_pair_false = np.mean([b for _, b in null])
    assert omnibus_power >= 0.85 and pair_power >= 0.6, (omnibus_power, pair_power)
    assert omnibus_false <= 0.15 and any_pair_false <= 0.05, (omnibus_false, any_pair_false)


def test_a_planted_learning_speed_difference_is_detected_and_a_null_one_mostly_not() -> None:
    def curves(seed: int, extra_slope: float) -> pd.DataFrame:
        rng = np.random.default_rng(seed)
        rows = [{"participant": p, "method": m, "episode": k, "padded": False,
                 "value": 0.1 + 0.05 * k + (extra_slope * k if m == "tips" else 0) + rng.normal(0, 0.08)}
                for p in range(1, 9) for m in ("tips", "dcoach") for k in range(1, 11)]
        return pd.DataFrame(rows)

    hits = [st.is_significant(st.learning_curve_model(curves(s, 0.03), task="t")[1]) for s in range(15)]
    false = [st.is_significant(st.learning_curve_model(curves(100 + s, 0.0), task="t")[1]) for s in range(15)]
    assert np.mean(hits) >= 0.8 and np.mean(false) <= 0.2, (np.mean(hits), np.mean(false))


def test_too_few_participants_or_no_variation_give_reasons_not_crashes() -> None:
    wide = wide_of(synthetic_long(7, n=2))
    for r in (st.friedman(wide, **CTX), st.rm_anova(wide, **CTX)):
        assert not r.computed and "N = 2" in r.note and "at least 3" in r.note
    same = pd.DataFrame({c: [1.0, 1.0, 1.0, 1.0] for c in CONDITIONS})
    assert "same value" in st.friedman(same, **CTX).note
    assert "no variation" in st.rm_anova(same, **CTX).note
    w = st.wilcoxon(np.ones(5), np.ones(5), **CTX, comparison="a vs b")
    assert not w.computed and "zero" in w.note
    t = st.paired_t(np.arange(5.0) + 1, np.arange(5.0), **CTX, comparison="a vs b")
    assert not t.computed and "SD 0" in t.note
    two = pd.DataFrame({"participant": [1, 1], "method": ["tips", "dcoach"], "episode": [1, 1], "value": [0.1, 0.2],
                        "padded": [False, False]})
    assert all("at least 3" in r.note for r in st.learning_curve_model(two, task="t"))
    frame = st.results_frame([st.friedman(wide, **CTX)])
    assert frame.loc[0, "apa"].startswith("not computed (N = 2")


def test_apa_formatting() -> None:
    r = st.TestResult("t", "a", "m", "Friedman", "all", 8, statistic_name="chi2", statistic=7.8, df="3", p=0.0503,
                      effect_name="Kendall's W", effect=0.325)
    assert r.apa() == "χ²(3) = 7.80, p = .050, W = .33"
    w = st.TestResult("t", "a", "m", "Wilcoxon signed-rank", "x vs y", 8, statistic_name="W", statistic=3.0,
                      p=0.0469, p_adj=0.094, adjustment="Holm (2 tests)", effect_name="rank-biserial r", effect=0.7083,
                      ci_low=0.1, ci_high=0.52, ci_of="mean difference (percentile bootstrap)", estimate=0.3)
    assert w.apa() == "W = 3.0, p = .047, p_Holm = .094, r = .71, M_diff = 0.30, 95% CI [0.10, 0.52]"
    assert st.format_p(0.0004) == "p < .001" and st.format_number(-0.004) == "0.00"
