"""The report's Methods and Results paragraphs, written from the protocol and the test results.

`methods_text` says who took part (and that they were simulated, when any was), how the numbers were
made, and the smallest p each family of tests can give with its N; `results_text` gives one paragraph
per task, assembled from small sentence builders (performance, TIPS vs D-COACH, learning speed,
baselines, workload, order), so each claim can be read and changed on its own. Every sentence is
written from an `analysis.stats.TestResult`; a test that was not computed says why instead, and a
test without a significant result says "no evidence of a difference" with the smallest p its N
allows, never "no effect".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from analysis import exact, metrics
from analysis import figures as fig
from analysis import stats as st
from analysis.load import StudyData
from study.protocol import Protocol

MEASURE_NAMES = {"performance": "normalised performance", "raw_tlx": "raw TLX", "weighted_tlx": "weighted TLX",
                 "feedback_rate": "feedback rate", "evaluation return": "normalised evaluation return"} | {
    f"tlx_{k}": f"TLX {v}" for k, v in metrics.SUBSCALE_TITLES.items()}
FAMILY_NAMES = {"performance": "performance", "raw_tlx": "raw-TLX", "weighted_tlx": "weighted-TLX",
                "TLX subscales": "TLX-subscale"}


@dataclass(frozen=True)
class Cohort:
    """Who the analysed data come from: participants with data, and how many of them were simulated."""

    participants: int
    simulated: int

    @classmethod
    def of(cls, data: StudyData) -> Cohort:
        flags = data.attempts["simulated"].astype(int)
        return cls(int(len(flags)), int(flags.sum()))

    def caveat(self) -> str:
        """One sentence saying that (some of) the participants were simulated; "" when none was."""
        if not self.simulated:
            return ""
        who = ("All " + str(self.participants) if self.simulated == self.participants
               else f"{self.simulated} of the {self.participants}")
        return (f"{who} participants were simulated teachers (the platform's simulated participants, not people): "
                "these numbers describe the simulation and show what the analysis does; they say nothing about how "
                "people teach or how much workload they feel.")


def profile_sentence(protocol: Protocol) -> str:
    """Which simulated participants the protocol's profile makes, and what they were (or were not) fitted to."""
    simulated = protocol.simulated
    if simulated.profile == "oracle":
        return ("Their teachers were the platform's oracle profile: their keys follow an expert controller's intent "
                "(in action space its action, which no person watching has), with delays and lapses drawn per "
                "participant; they were not calibrated on people.")
    fit = simulated.calibration
    if not fit:
        return f"Their teachers came from the profile file {Path(simulated.profile).name}."
    sets = fit.get("sets", {})
    people = ", ".join(f"{task} {n}" for task, n in sets.items())
    sources = "; ".join(f"{i.get('format')} import of {i.get('source')}, files sha256 "
                        f"{str(i.get('files_sha256'))[:16]}" for i in fit.get("imports", []))
    return (f"Their teachers came from the profile {Path(simulated.profile).name}, fitted by study calibrate on sets "
            f"of people ({people or 'sets not recorded'}{'; ' + sources if sources else ''}) to their teleoperation, "
            "feedback rates, episodes taught and NASA-TLX ratings only. What the simulated teachers' policies learn "
            "was never fitted: it is the profile's prediction, whose agreement with people is checked by the "
            "calibration benchmark (python -m benchmarks.calibration), not assumed here.")


def _p(x: float) -> str:
    return "< .001" if x < 0.001 else st.format_number(x, bounded=True, digits=3)


# --------------------------------------------------------------------------------------- Methods


def methods_text(protocol: Protocol, seed: int, baseline_note: str, results: Sequence[st.TestResult] = (),
                 cohort: Cohort | None = None) -> list[str]:
    """The Methods: who took part, what was measured, how it was tested, what each family can show."""
    paragraphs = [cohort.caveat() + " " + profile_sentence(protocol)] if cohort is not None and cohort.caveat() else []
    paragraphs += [_measures_paragraph(protocol, baseline_note), _tests_paragraph(seed), _intervals_paragraph()]
    floor = _floor_paragraph(results)
    return paragraphs + ([floor] if floor else [])


def _measures_paragraph(protocol: Protocol, baseline_note: str) -> str:
    k = protocol.episodes.evaluation_rollouts
    return (
        "Performance was measured as the return normalised to the task's return range (0 = its minimum, 1 = its "
        "maximum; not clipped). For teleoperation it is the mean over the participant's episodes; for TIPS and "
        f"D-COACH it is the evaluation return of the final policy (mean of {k} rollouts without a teacher after "
        "the last episode); as a sensitivity check the performance table also gives, for the learners, the mean of "
        f"the last {metrics.LAST_K} evaluations and the best evaluation (described, not tested). BC* and GAIL* were "
        "trained on the teleoperation episodes with a normalised return of at least "
        f"{protocol.analysis.success_threshold:g}, on state- and on action-space data, the better agent being "
        "reported. " + ("" if not baseline_note else baseline_note + " ")
        + "Only each participant's latest attempt and no practice episode were analysed.")


def _tests_paragraph(seed: int) -> str:
    return (
        "Each task was analysed separately (between-subject factor), with condition as the within-subject factor. "
        "With 4-8 participants per task every p value of the confirmatory tests is an exact permutation p value. "
        "Conditions were compared with Friedman tests (effect: Kendall's W), whose p is the share of all "
        "within-participant orders of the ranks with a statistic at least as large (computed exactly by "
        f"convolution; where that is too large, {exact.MC_PERMUTATIONS} seeded Monte-Carlo permutations, seed "
        f"{seed}, with a standard error of p of at most .004), and pairwise Wilcoxon signed-rank tests (statistic "
        "T, the smaller of the signed-rank sums), whose p counts all sign assignments of the ranks. Ties were "
        "decided on values rounded to 10 significant digits (NASA-TLX scores are computed exactly) and get "
        "mid-ranks; the permutation distributions are conditional on them. Zero differences were dropped before "
        "ranking (Wilcoxon's rule), and the effect size, the matched-pairs rank-biserial correlation r, uses the "
        "same ranks. Holm's correction was applied within each family: per task and measure, every planned "
        "pairwise test of one kind (for performance, the six pairs of conditions and, when the baselines were "
        "trained, TIPS vs BC* and GAIL*; for the TLX subscales, TIPS vs D-COACH on the six subscales); a planned "
        "test that could not be computed was counted with p = 1. Paired t tests (Cohen's d_z) and repeated-"
        "measures ANOVA on complete cases (F test; Greenhouse-Geisser corrected p in the note) are secondary, "
        "parametric views. Learning speed was compared per participant: the least-squares slope of each method's "
        "observed evaluations over episodes, TIPS minus D-COACH, tested with an exact sign-flip permutation test "
        "(under the null hypothesis the two labels are exchangeable within a participant). The linear mixed "
        "model of the curves (normalised evaluation return ~ episode x method, random intercept per participant, "
        "REML) and the mixed model of order effects are reported as exploratory: their Wald tests assume many "
        "more participants than a task has. Order effects were tested with exact Friedman tests over positions "
        "(which are conservative when conditions differ). NASA-TLX ratings were normalised to 0-1 per subscale "
        "(higher = more workload) and the raw TLX is 100 times their mean. Tests with fewer than "
        f"{st.MIN_N} participants were not computed.")


def _intervals_paragraph() -> str:
    return (
        "Every interval was chosen by its coverage in simulations at N = 4, 6 and 8 (benchmarks/statistics.py): "
        "the mean differences and the mean slope difference have t intervals (percentile bootstraps cover about "
        "80% at N = 4); the population partial eta squared has the interval from inverting the noncentral F "
        "distribution; Kendall's W is reported without an interval, as none of the methods tried kept 95% "
        "coverage at these N. The bands of the learning curves and feedback rates are t intervals of the mean "
        "after adding half an observation at each end of the range a value cannot leave, clipped to that "
        "range. The intervals are not inversions of the exact tests, so near p = .05 a test and the interval "
        "beside it can disagree about whether 0 is plausible.")


def _floor_paragraph(results: Sequence[st.TestResult]) -> str:
    """Per task: the smallest p each family of exact tests can give with its N."""
    sentences = []
    for task in dict.fromkeys(r.task for r in results):
        mine = [r for r in results if r.task == task and r.p_min is not None and r.p_min > 0 and not r.exploratory]
        if not mine:
            continue
        parts = []
        friedman = [r for r in mine if r.test == "Friedman" and r.analysis == "across conditions"]
        if friedman:
            parts.append(f"{_p(min(r.p_min for r in friedman))} for the Friedman tests across conditions "
                         f"(N = {max(r.n for r in friedman)})")
        wilcoxon = [r for r in mine if r.test == st.WILCOXON]
        if wilcoxon:
            n = max(r.n for r in wilcoxon)
            families = []
            for fam in dict.fromkeys(r.family for r in wilcoxon):
                rs = [r for r in wilcoxon if r.family == fam]
                size = rs[0].family_size or 1
                if size > 1:
                    measure = rs[0].analysis if rs[0].analysis == "TLX subscales" else rs[0].measure
                    floor = min(1.0, size * exact.signed_rank_p_min(max(r.n for r in rs)))
                    families.append(f"{_p(floor)} in the {FAMILY_NAMES.get(measure, measure)} family "
                                    f"({size} planned tests)")
            text = f"{_p(exact.signed_rank_p_min(n))} for a Wilcoxon test of N = {n} pairs without zeros"
            if families:
                text += ", which Holm's correction makes " + ", ".join(families)
            parts.append(text)
        slope = [r for r in mine if r.test == "sign-flip permutation"]
        if slope:
            parts.append(f"{_p(slope[0].p_min)} for the learning-speed test (N = {slope[0].n})")
        sentence = f"{fig.task_name(task)}: the smallest achievable p is " + "; ".join(parts) + "."
        holm = [r for r in wilcoxon if r.family_size and r.family_size > 1]
        if holm and all(r.family_size * exact.signed_rank_p_min(r.n) >= 0.05 for r in holm):
            sentence += " No pairwise Wilcoxon test of this task can be significant at .05 after Holm's correction."
        sentences.append(sentence)
    if not sentences:
        return ""
    return ("What the tests can show depends on N: with exact tests, a p value cannot be smaller than the share of "
            "the relabellings that are as extreme as the most extreme one. " + " ".join(sentences)
            + " A p value above .05 is therefore no evidence of the absence of a difference.")


# --------------------------------------------------------------------------------------- Results


def _find(results: Sequence[st.TestResult], **where: str) -> st.TestResult | None:
    return next((r for r in results if all(getattr(r, k) == v for k, v in where.items())), None)


def _mean(frame: pd.DataFrame, task: str, condition: str, column: str) -> str:
    v = frame.loc[(frame["task"] == task) & (frame["condition"] == condition), column].dropna()
    return f"M = {v.mean():.2f} (SD = {v.std(ddof=1):.2f})" if len(v) > 1 else (
        f"M = {v.mean():.2f}" if len(v) else "no data")


def _floor(r: st.TestResult) -> str:
    """"(N = 4; the smallest achievable p is .125, 1.000 after Holm's correction over 8 tests)"."""
    text = f"N = {r.n}" + (f"; {r.note}" if r.test == st.WILCOXON and r.note else "")
    if r.p_min is not None and r.p_min > 0:
        text += f"; the smallest achievable p is {_p(r.p_min)}"
        if r.family_size and r.family_size > 1 and r.p_adj_min is not None:
            text += f", {_p(r.p_adj_min)} after Holm's correction over {r.family_size} tests"
    return f"({text})"


def results_text(results: Sequence[st.TestResult], m: dict[str, Any], protocol: Protocol,
                 names: dict[str, str], cohort: Cohort | None = None) -> list[str]:
    """One paragraph per task with the main numbers in APA style (led by the simulated caveat, if any)."""
    by_method = {c.method: c.id for c in reversed(protocol.conditions)}
    tips, dcoach = by_method.get("tips"), by_method.get("dcoach")
    lead = [cohort.caveat()] if cohort is not None and cohort.caveat() else []
    simulated = cohort is not None and cohort.simulated > 0
    return lead + [_task_paragraph(results, m, task, tips, dcoach, names, simulated)
                   for task in metrics.task_order(protocol)]


def _task_paragraph(results: Sequence[st.TestResult], m: dict[str, Any], task: str, tips: str | None,
                    dcoach: str | None, names: dict[str, str], simulated: bool = False) -> str:
    summary = m["summary"]
    n = summary.loc[summary["task"] == task, "participant"].nunique()
    if n == 0:
        return f"{fig.task_name(task)}: no participant has data yet."
    parts = [f"{fig.task_name(task)} (N = {n}{', simulated' if simulated else ''})."]
    parts += _performance_sentences(results, task)
    if tips and dcoach:
        pair = f"{names[tips]} vs {names[dcoach]}"
        parts += _tips_vs_dcoach_sentences(results, summary, task, tips, dcoach, names)
        parts += _learning_speed_sentences(results, task, pair)
        parts += _baseline_sentences(results, task)
        parts += _raw_tlx_sentences(results, m["tlx"], task, tips, dcoach, pair)
        parts += _subscale_sentences(results, task)
    parts += _order_sentences(results, task)
    return " ".join(parts)


def _performance_sentences(results: Sequence[st.TestResult], task: str) -> list[str]:
    fr = _find(results, task=task, analysis="across conditions", measure="performance", test="Friedman")
    if fr is None:
        return []
    if not fr.computed:
        return [f"Performance across the conditions was not tested: {fr.note}."]
    if st.is_significant(fr):
        return [f"Performance differed between the conditions, {fr.apa()}."]
    return [f"There was no evidence that performance differed between the conditions {_floor(fr)}, {fr.apa()}."]


def _pair_verdict(r: st.TestResult) -> str:
    return "" if st.is_significant(r) else f"; no evidence of a difference {_floor(r)}"


def _tips_vs_dcoach_sentences(results: Sequence[st.TestResult], summary: pd.DataFrame, task: str, tips: str,
                              dcoach: str, names: dict[str, str]) -> list[str]:
    pair = f"{names[tips]} vs {names[dcoach]}"
    w = _find(results, task=task, analysis="pairs of conditions", measure="performance", test=st.WILCOXON,
              comparison=pair)
    have = set(summary.loc[(summary["task"] == task) & summary["performance"].notna(), "condition"])
    if not {tips, dcoach} <= have:
        missing = " and ".join(names[c] for c in (tips, dcoach) if c not in have)
        return [f"TIPS and D-COACH could not be compared: no final policy of {missing}."]
    sentence = (f"The final TIPS policy scored {_mean(summary, task, tips, 'performance')}, the final "
                f"D-COACH policy {_mean(summary, task, dcoach, 'performance')}"
                + (f"; TIPS vs D-COACH: {w.apa()}{_pair_verdict(w)}." if w is not None and w.computed else
                   f"; the difference was not tested ({w.note})." if w is not None else "."))
    return [sentence, _sensitivity_sentence(summary, task, tips, dcoach)]


def _sensitivity_sentence(summary: pd.DataFrame, task: str, tips: str, dcoach: str) -> str:
    last, best = "last_k_eval_normalised", "best_eval_normalised"
    return (f"Measured by the mean of the last {metrics.LAST_K} evaluations instead, TIPS scored "
            f"{_mean(summary, task, tips, last)} and D-COACH {_mean(summary, task, dcoach, last)}; by the best "
            f"evaluation, {_mean(summary, task, tips, best)} and {_mean(summary, task, dcoach, best)}.")


def _learning_speed_sentences(results: Sequence[st.TestResult], task: str, pair: str) -> list[str]:
    out = []
    speed = _find(results, task=task, analysis="learning curves", test="sign-flip permutation")
    if speed is not None and speed.computed:
        verdict = ("" if st.is_significant(speed) else f"; no evidence of a difference in learning speed "
                   f"{_floor(speed)}")
        out.append(f"Learning speed: the per-participant slope over episodes of TIPS minus that of D-COACH was "
                   f"M_diff = {speed.estimate:.3f} per episode, 95% CI [{speed.ci_low:.3f}, {speed.ci_high:.3f}], "
                   f"{st.format_p(speed.p)} (sign-flip test){verdict}.")
    elif speed is not None:
        out.append(f"Learning speed was not compared: {speed.note}.")
    slope = _find(results, task=task, analysis="learning curves",
                  comparison=f"{pair}: episode x method (slope per episode)")
    if slope is not None and slope.computed:
        out.append(f"The mixed model of the learning curves (exploratory: a Wald test with {slope.n} participants; "
                   f"optimiser {slope.optimizer}, {'converged' if slope.converged else 'not converged'}) gave a "
                   f"slope difference of b = {slope.effect:.3f}, 95% CI [{slope.ci_low:.3f}, {slope.ci_high:.3f}], "
                   f"{slope.statistic_text()}, {st.format_p(slope.p)}.")
    elif slope is not None:
        out.append(f"The learning curves were not modelled: {slope.note}.")
    return out


def _baseline_sentences(results: Sequence[st.TestResult], task: str) -> list[str]:
    versus = [r for r in results if r.task == task and r.analysis == "TIPS vs baselines" and r.test == st.WILCOXON]
    if not versus:
        return []
    return ["Against the baselines: " + "; ".join(
        f"{r.comparison}, {r.apa() + _pair_verdict(r) if r.computed else 'not tested (' + r.note + ')'}"
        for r in versus) + "."]


def _raw_tlx_sentences(results: Sequence[st.TestResult], tlx: pd.DataFrame, task: str, tips: str,
                       dcoach: str, pair: str) -> list[str]:
    raw = _find(results, task=task, analysis="pairs of conditions", measure="raw_tlx", test=st.WILCOXON,
                comparison=pair)
    if raw is None:
        return []
    return [f"Raw TLX was {_mean(tlx, task, tips, 'raw_tlx')} with TIPS and "
            f"{_mean(tlx, task, dcoach, 'raw_tlx')} with D-COACH"
            + (f" ({raw.apa()}{_pair_verdict(raw)})." if raw.computed else f" (not tested: {raw.note}).")]


def _subscale_sentences(results: Sequence[st.TestResult], task: str) -> list[str]:
    subscales = [r for r in results if r.task == task and r.analysis == "TLX subscales" and r.test == st.WILCOXON]
    sig = [r for r in subscales if st.is_significant(r)]
    done = [r for r in subscales if r.computed]
    if not done:
        return ["The TLX subscales of TIPS and D-COACH were not compared"
                + (f" ({subscales[0].note})." if subscales and subscales[0].note else " (no questionnaires).")]
    if not sig:
        return ["There was no evidence that any TLX subscale differed between TIPS and D-COACH after Holm's "
                f"correction {_floor(min(done, key=lambda r: r.p_min or 1))}."]
    return ["After Holm's correction, TIPS and D-COACH differed in " + "; ".join(
        f"{MEASURE_NAMES.get(r.measure, r.measure)} ({r.apa()})" for r in sig) + "."]


def _order_sentences(results: Sequence[st.TestResult], task: str) -> list[str]:
    order = _find(results, task=task, analysis="order effects", measure="performance", test="Friedman")
    if order is None or not order.computed:
        return []
    if st.is_significant(order):
        return [f"Performance depended on the position in the order, {order.apa()}."]
    return [f"There was no evidence of an effect of position on performance {_floor(order)}, {order.apa()}."]
