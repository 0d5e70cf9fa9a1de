"""The report's "paper vs data" section: what chapter 5 of the thesis says, beside what these data say.

- Table 5.1 cell by cell: the value printed in the thesis beside the value recomputed from the
  data - from the questionnaire sheet as the authors did (every submission of the task, duplicates
  in), with duplicates out, and from the sets the analysis uses (one matched submission per set) -
  each with its N.
- Every result claim of chapter 5 (design, performance, workload, the fishing run) beside the
  data: "k of n sets" for claims about every participant, the percentages the text gives, and the
  tests the paper did not run: exact paired tests over sets (Wilcoxon signed-rank by all 2^n sign
  flips, with average ranks for ties; the sign test), with the smallest p the test can reach at
  that n, so that a small study's "not significant" reads as what it is.
- The condition orders the sets actually ran against "the order of the experiments is changed for
  every participant", and the 2020 BC results beside the BC* / GAIL* retrained here.

Performance is the report's: normalised return; teleoperation the mean over the set's episodes;
TIPS / D-COACH the evaluation after the last episode ("final") or the best evaluation ("best").
"""

from __future__ import annotations

import itertools
import json
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from analysis.figures import task_name
from analysis.load import StudyData
from analysis.metrics import METHOD_NAMES as NAMES
from analysis.sections import ReportSection, SectionTable
from study.tlx import SUBSCALE_IDS

# Table 5.1 of the thesis as printed (normalised 0-10 ratings; the Performance column is 1-Performance).
PAPER_TABLE_5_1: dict[tuple[str, str], tuple[float, ...]] = {
    ("cartpole", "teleop_state"): (0.54, 0.53, 0.56, 0.19, 0.56, 0.37),
    ("cartpole", "teleop_action"): (0.71, 0.61, 0.70, 0.33, 0.71, 0.69),
    ("cartpole", "tips"): (0.29, 0.33, 0.33, 0.11, 0.37, 0.19),
    ("cartpole", "dcoach"): (0.49, 0.37, 0.43, 0.14, 0.44, 0.30),
    ("reacher", "teleop_state"): (0.80, 0.79, 0.73, 0.46, 0.76, 0.66),
    ("reacher", "teleop_action"): (0.66, 0.56, 0.63, 0.19, 0.69, 0.47),
    ("reacher", "tips"): (0.53, 0.64, 0.61, 0.17, 0.63, 0.30),
    ("reacher", "dcoach"): (0.63, 0.66, 0.57, 0.20, 0.61, 0.41),
    ("lunarlander", "teleop_state"): (0.80, 0.80, 0.70, 0.37, 0.77, 0.73),
    ("lunarlander", "teleop_action"): (0.80, 0.77, 0.70, 0.40, 0.80, 0.60),
    ("lunarlander", "tips"): (0.80, 0.70, 0.67, 0.30, 0.73, 0.73),
    ("lunarlander", "dcoach"): (0.80, 0.77, 0.67, 0.27, 0.73, 0.60),
}
FORM_BLOCKS = ("teleop_action", "teleop_state", "dcoach", "tips")  # the sheet's four blocks
FORM_MAX = 10
TASKS = ("cartpole", "reacher", "lunarlander")
AT_MAX = 0.999  # a normalised return this high is the task's maximum
LANDING = 200.0  # a LunarLander return of 200 or more is a landing (the environment's "solved")
ALPHA = 0.05


# ----------------------------------------------------------------------------------------------- tests


def exact_wilcoxon(d: np.ndarray) -> tuple[float | None, int, float | None]:
    """(two-sided p, n without zero differences, smallest attainable p) of the signed-rank test by all
    2^n sign flips with average ranks; p None when n = 0 or n > 20."""
    d = np.asarray(d, dtype=float)
    d = d[d != 0]
    n = len(d)
    if n == 0 or n > 20:
        return None, n, None
    ranks = stats.rankdata(np.abs(d))
    observed = ranks[d > 0].sum()
    flips = np.array(list(itertools.product((0, 1), repeat=n)))
    totals = flips @ ranks
    centre = ranks.sum() / 2
    p = float(np.mean(np.abs(totals - centre) >= abs(observed - centre) - 1e-9))
    return p, n, float(2 / 2 ** n)


def sign_test(k: int, n: int) -> float | None:
    """Exact two-sided p of k successes in n under 1/2."""
    return None if n == 0 else float(stats.binomtest(k, n, 0.5).pvalue)


def _p(p: float | None) -> str:
    return "–" if p is None else ("p < .001" if p < 0.001 else f"p = {p:.3f}".replace("0.", "."))


def _paired_text(a: pd.Series, b: pd.Series, name_a: str, name_b: str,
                 lower: bool = False) -> tuple[str, str, float | None, int]:
    """("k of n sets ...", test text, p, n) for paired values indexed by participant: how often ``a`` is
    higher than ``b`` (lower, with ``lower``), naming the sets where it is not."""
    both = pd.concat([a.rename("a"), b.rename("b")], axis=1).dropna()
    n = len(both)
    if n == 0:
        return f"no set has both {name_a} and {name_b}", "–", None, 0
    d = (both["a"] - both["b"]).to_numpy()
    wins = d < 0 if lower else d > 0
    k = int(wins.sum())
    others = [str(p) for p, w in zip(both.index, wins, strict=True) if not w]
    text = (f"{name_a} {'lower' if lower else 'higher'} than {name_b} in {k} of {n} sets"
            + (f" (not in {', '.join(others)})" if others and k else "")
            + f"; mean difference {d.mean():+.2f}" + (f", {int((d == 0).sum())} ties" if (d == 0).any() else ""))
    p, m, floor = exact_wilcoxon(d)
    test = ("–" if p is None else f"exact Wilcoxon signed-rank, n = {m}: {_p(p)} (smallest possible "
            f"{_p(floor).removeprefix('p = ')}); sign test {_p(sign_test(k, int((d != 0).sum())))}")
    return text, test, p, n


# ----------------------------------------------------------------------------------------------- Table 5.1


def _submissions(data: StudyData) -> pd.DataFrame:
    """The imported questionnaire sheet, one row per submission and block: task, condition, duplicate, matched,
    the six normalised subscales (Performance as 1 - the form's rating / 10)."""
    subs = data.imported.get("tlx_submissions", pd.DataFrame())
    rows = []
    for r in subs.itertuples():
        answers = json.loads(r.answers)
        for b, condition in enumerate(FORM_BLOCKS):
            values = dict(zip(SUBSCALE_IDS, answers[6 * b:6 * b + 6], strict=True))
            norm = {k: v / FORM_MAX for k, v in values.items()}
            norm["performance"] = 1 - values["performance"] / FORM_MAX
            rows.append({"row": r.row, "task": r.task, "condition": condition,
                         "duplicate": pd.notna(r.duplicate_of), "status": r.status, **norm})
    return pd.DataFrame(rows, columns=["row", "task", "condition", "duplicate", "status", *SUBSCALE_IDS])


def table_5_1(data: StudyData, m: dict[str, Any]) -> pd.DataFrame:
    """Per task, condition and subscale: the paper's value, the sheet's with duplicates in and out, the sets'."""
    sheet = _submissions(data)
    sets = m["tlx"]
    rows = []
    for (task, condition), printed in PAPER_TABLE_5_1.items():
        s_all = sheet[(sheet["task"] == task) & (sheet["condition"] == condition)]
        s_out = s_all[~s_all["duplicate"]]
        mine = sets[(sets["task"] == task) & (sets["condition"] == condition)]
        for j, sub in enumerate(SUBSCALE_IDS):
            value_all = s_all[sub].mean() if len(s_all) else np.nan
            rows.append({"task": task, "task_name": task_name(task), "condition": condition, "subscale": sub,
                         "paper": printed[j], "sheet_all": value_all, "n_all": len(s_all),
                         "sheet_no_duplicates": s_out[sub].mean() if len(s_out) else np.nan,
                         "n_no_duplicates": len(s_out),
                         "sets": mine[sub].mean() if len(mine) else np.nan, "n_sets": len(mine),
                         "difference": value_all - printed[j] if len(s_all) else np.nan})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------------------------- claims


def _by_set(summary: pd.DataFrame, task: str, method: str, column: str = "performance") -> pd.Series:
    sub = summary[(summary["task"] == task) & (summary["method"] == method)]
    return sub.set_index("participant")[column]


def _best_eval(episodes: pd.DataFrame, task: str, method: str) -> pd.Series:
    sub = episodes[(episodes["task"] == task) & (episodes["method"] == method)].dropna(subset=["eval_normalised"])
    return sub.groupby("participant")["eval_normalised"].max()


def _episodes_to_max(episodes: pd.DataFrame, task: str, method: str) -> pd.Series:
    """First episode (1-based) whose evaluation reached the task's maximum; NaN if never."""
    sub = episodes[(episodes["task"] == task) & (episodes["method"] == method)].dropna(subset=["eval_normalised"])
    out = {}
    for p, g in sub.groupby("participant"):
        hit = g[g["eval_normalised"] >= AT_MAX]
        out[p] = float(hit["episode"].min()) if len(hit) else np.nan
    return pd.Series(out, dtype=float)


def _every(k: int, n: int) -> str:
    return "cannot be checked (no sets)" if n == 0 else ("agrees" if k == n else f"disagrees ({n - k} of {n} not)")


def _imported_bc(data: StudyData) -> pd.DataFrame:
    """Per set: the 2020 BC result, final round of the better space, normalised (and each space's)."""
    bc = data.imported.get("imported_baselines", pd.DataFrame())
    if bc.empty:
        return pd.DataFrame(columns=["participant", "task", "bc_2020", "bc_2020_state", "bc_2020_action",
                                     "bc_2020_best_round"])
    keep = data.attempts[["participant", "task", "attempt"]]
    bc = bc.merge(keep, on=["participant", "task", "attempt"])
    rows = []
    for (p, t), g in bc.groupby(["participant", "task"]):
        task = data.protocol.make_task(int(p), t)
        last = g[g["source"] == g.groupby("space")["source"].transform("max")]  # a space's latest BC run
        final = {s: float(task.normalise_return(h.sort_values("iteration")["mean_return"].iloc[-1]))
                 for s, h in last.groupby("space")}
        best = float(task.normalise_return(last["mean_return"].max()))
        rows.append({"participant": int(p), "task": t, "bc_2020": max(final.values()),
                     "bc_2020_state": final.get("state", np.nan), "bc_2020_action": final.get("action", np.nan),
                     "bc_2020_best_round": best})
    return pd.DataFrame(rows)


def claims(data: StudyData, m: dict[str, Any]) -> pd.DataFrame:
    """One row per claim: id, topic, claim (with where it is said), what the data say, test, verdict."""
    summary, episodes, tlx = m["summary"], m["episodes"], m["tlx"]
    out: list[dict[str, str]] = []

    def add(topic: str, claim: str, said: str, verdict: str, test: str = "–") -> None:
        out.append({"id": f"C{len(out) + 1}", "topic": topic, "claim": claim, "data": said, "test": test,
                    "verdict": verdict})

    # design
    sets = data.attempts.groupby("task").size()
    paper = {"cartpole": 8, "reacher": 8, "lunarlander": 6}
    add("design", "\"A total of 22 sets of experiments are performed, with 8, 8 and 6 participants for the CartPole, "
        "Reacher and LunarLander tasks\" (4.4)",
        f"{int(sets.sum())} sets: " + ", ".join(f"{task_name(t)} {int(sets.get(t, 0))}" for t in TASKS)
        + f"; {data.attempts['participant'].nunique()} participants",
        "agrees" if all(int(sets.get(t, 0)) == n for t, n in paper.items()) else "differs (these data)")
    orders = run_orders(data)
    for task in TASKS:
        o = orders[orders["task"] == task]
        if len(o) == 0:
            continue
        distinct = o["order"].nunique()
        add("design", f"\"the order of the experiments is changed for every participant\" (4.4), {task_name(task)}",
            f"{distinct} distinct orders among {len(o)} sets" + (
                "; the same order in sets " + "; ".join(
                    ", ".join(map(str, g["participant"])) for _, g in o.groupby("order") if len(g) > 1)
                if distinct < len(o) else ""),
            "agrees" if distinct == len(o) else f"disagrees ({len(o) - distinct} repeated)")
    limit = 50
    over = episodes.groupby(["participant", "task", "condition"]).size()
    add("design", "\"The maximum number of episodes for all the experiments is set to 50\" (4.4)",
        f"most episodes in a condition: {int(over.max()) if len(over) else 0}; conditions over 50: "
        f"{int((over > limit).sum())}", "agrees" if not (over > limit).any() else "disagrees")
    add("design", "\"the same random seed is used for all four experiments\" (4.4)",
        "the logs record no environment seed" if (data.episodes["seed"] < 0).all() else
        "every condition of a set starts its episodes from the same seeds (this platform's design)",
        "cannot be checked" if (data.episodes["seed"] < 0).all() else "agrees")

    # performance
    tips_cp, dc_cp = _by_set(summary, "cartpole", "tips"), _by_set(summary, "cartpole", "dcoach")
    best_tips, best_dc = _best_eval(episodes, "cartpole", "tips"), _best_eval(episodes, "cartpole", "dcoach")
    k_final, k_best = int((tips_cp >= AT_MAX).sum()), int((best_tips >= AT_MAX).sum())
    add("performance", "\"All participants are successful in achieving the maximum return for the CartPole task\" "
        "(TIPS; 5.1)", f"TIPS at the maximum: {k_final} of {len(tips_cp)} sets by the final evaluation, {k_best} of "
        f"{len(best_tips)} by the best", _every(k_final, len(tips_cp)))
    k_dc = int((dc_cp >= AT_MAX).sum())
    both_max = pd.concat([tips_cp >= AT_MAX, dc_cp >= AT_MAX], axis=1).dropna().all(axis=1)
    add("performance", "\"all participants are able to train agents that achieve the highest return using both TIPS "
        "and D-COACH\" (CartPole; 5.2.1)", f"both at the maximum (final evaluation) in {int(both_max.sum())} of "
        f"{len(both_max)} sets; D-COACH {k_dc} of {len(dc_cp)} (final), {int((best_dc >= AT_MAX).sum())} of "
        f"{len(best_dc)} (best); TIPS {k_final} of {len(tips_cp)} (final)", _every(int(both_max.sum()), len(both_max)))
    t_max, d_max = _episodes_to_max(episodes, "cartpole", "tips"), _episodes_to_max(episodes, "cartpole", "dcoach")
    both = pd.concat([t_max.rename("t"), d_max.rename("d")], axis=1).dropna()
    if len(both):
        said, test, p, n = _paired_text(-both["t"], -both["d"], "TIPS (fewer episodes)", "D-COACH")
        add("performance", "\"fewer training episodes are needed when using TIPS\" (CartPole, to the maximum; 5.2.1)",
            f"episodes to the maximum, sets reaching it with both: {n}; TIPS fewer in "
            f"{int((both['t'] < both['d']).sum())}, equal in {int((both['t'] == both['d']).sum())}, more in "
            f"{int((both['t'] > both['d']).sum())}; median TIPS {both['t'].median():g}, D-COACH {both['d'].median():g}",
            "agrees" if (both["t"] < both["d"]).mean() > 0.5 else
            f"not supported (TIPS fewer in {int((both['t'] < both['d']).sum())} of {len(both)})", test)
    for label in ("final", "best"):
        pick = (lambda meth: _by_set(summary, "reacher", meth)) if label == "final" else (  # noqa: E731
            lambda meth: _best_eval(episodes, "reacher", meth))
        series, other = pick("tips"), pick("dcoach")
        said, test, p, n = _paired_text(series, other, "TIPS", "D-COACH")
        k = int(((series - other).dropna() > 0).sum())
        add("performance", f"\"Higher agent performance is achieved by all of the participants when teaching using "
            f"TIPS as compared to D-COACH\" (Reacher; 5.2.1), by the {label} evaluation", said,
            _every(k, n), test)
    said, test, p, n = _paired_text(_by_set(summary, "lunarlander", "tips"), _by_set(summary, "lunarlander", "dcoach"),
                                    "TIPS", "D-COACH")
    add("performance", "\"For the LunarLander task there is no significant performance improvement observed when "
        "using state-space demonstration\" (5.2.1)", said,
        "cannot be checked (no sets)" if n == 0 else ("agrees (no evidence of a difference)" if p is None or p >= ALPHA
                                                       else "disagrees (a significant difference)"), test)
    for task, claim, expect in (("cartpole", "state-space demonstration leads to better performance", "higher"),
                                ("reacher", "tele-operation in state-space does not perform better", "not higher"),
                                ("lunarlander", "the difference in tele-operation performance in state and action "
                                                "spaces was insignificant", "no difference")):
        said, test, p, n = _paired_text(_by_set(summary, task, "teleop_state"), _by_set(summary, task, "teleop_action"),
                                        "state space", "action space")
        both_tele = pd.concat([_by_set(summary, task, "teleop_state"), _by_set(summary, task, "teleop_action")],
                              axis=1).dropna()
        diff = float((both_tele.iloc[:, 0] - both_tele.iloc[:, 1]).mean()) if n else np.nan
        verdict = "cannot be checked (no sets)" if n == 0 else {
            "higher": "agrees" if diff > 0 else "disagrees", "not higher": "agrees" if diff <= 0 else "disagrees",
            "no difference": "agrees (no evidence of a difference)" if p is None or p >= ALPHA else "disagrees"}[expect]
        add("performance", f"\"In tele-operation, {claim}\" ({task_name(task)}; 5.2.1)", said, verdict, test)
    teleop = episodes["method"].isin(["teleop_state", "teleop_action"])
    landings = episodes[(episodes["task"] == "lunarlander") & teleop]
    if len(landings):
        share = landings.groupby(["participant", "method"])["return"].apply(lambda r: float((r >= LANDING).mean()))
        add("performance", "\"The LunarLander task is the most challenging for demonstrators with no participant "
            "successful in reliably performing the landing\" (teleoperation; 5.1)",
            f"share of teleoperation episodes with a return of at least {LANDING:g} per set and space: "
            + ", ".join(f"{p} {meth.removeprefix('teleop_')} {v:.0%}" for (p, meth), v in share.items()),
            "agrees" if (share <= 0.5).all() else "disagrees")
    bc = _imported_bc(data)
    agents = {"BC (2020)": ("the 2020 BC results, final round of the better space",
                            bc.set_index(["participant", "task"])["bc_2020"] if len(bc) else pd.Series(dtype=float))}
    retrained = m.get("baselines")
    if retrained is not None and len(retrained):
        for method, label in (("bc", "BC*"), ("gail", "GAIL*")):
            ok = retrained[(retrained["method"] == method) & (retrained["status"] == "ok")]
            agents[label] = (f"{label} retrained here, the better space",
                             ok.set_index(["participant", "task"])["normalised_return"].astype(float))
    for task, claim in (("cartpole", "Agents trained using IL techniques (BC and GAIL) ... perform better than the "
                                     "demonstrator for the CartPole task"),
                        ("reacher", "In the Reacher task, the IL agents tend to overshoot ... and thus a low return")):
        for label, (what, values) in agents.items():
            sub = values.xs(task, level="task") if len(values) and task in values.index.get_level_values("task") \
                else pd.Series(dtype=float)
            if task == "cartpole":
                tele = pd.concat([_by_set(summary, task, "teleop_state"), _by_set(summary, task, "teleop_action")],
                                 axis=1).max(axis=1)
                said, test, p, n = _paired_text(sub, tele, label, "the better teleoperation")
                verdict = _every(int(((sub - tele).dropna() > 0).sum()), n)
            else:
                tips_r = _by_set(summary, task, "tips")
                said, test, p, n = _paired_text(sub, tips_r, label, "TIPS")
                k = int(((sub - tips_r).dropna() < 0).sum())
                verdict = "cannot be checked (no sets)" if n == 0 else ("agrees" if k == n else f"partly ({k} of {n})")
            add("performance", f"\"{claim}\" (5.1; {what})", said, verdict, test)
    for task in TASKS:
        perf = summary[summary["task"] == task].groupby("method")["performance"].mean()
        if "tips" not in perf:
            continue
        perf.index = [NAMES.get(k, k) for k in perf.index]
        for label, (_, values) in agents.items():
            if len(values) and task in values.index.get_level_values("task"):
                perf[label] = float(values.xs(task, level="task").mean())
        top = perf.idxmax()
        add("performance", f"\"Interactively learning via TIPS leads to the highest agent performance\" "
            f"({task_name(task)}; 5.1)", "mean normalised performance: " + ", ".join(
                f"{k} {v:.2f}" for k, v in perf.sort_values(ascending=False).items()),
            "agrees" if top == NAMES["tips"] else f"disagrees (highest: {top})")

    # workload
    sheet = _submissions(data)
    source = "the sheet, every submission as the thesis counted them" if len(sheet) else "the sets' questionnaires"
    base = sheet if len(sheet) else tlx
    for task, subs, claimed in (("cartpole", ("mental", "temporal", "frustration"), (40, 25, 35)),
                                ("reacher", ("frustration", "mental"), (25, 16))):
        t = base[(base["task"] == task) & (base["condition"] == "tips")]
        d = base[(base["task"] == task) & (base["condition"] == "dcoach")]
        if not len(t) or not len(d):
            continue
        parts = [f"{s} {100 * (d[s].mean() - t[s].mean()) / d[s].mean():.0f}% (paper about {c}%)"
                 for s, c in zip(subs, claimed, strict=True)]
        close = all(abs(100 * (d[s].mean() - t[s].mean()) / d[s].mean() - c) <= 10
                    for s, c in zip(subs, claimed, strict=True))
        add("workload", f"TIPS lowers {', '.join(subs)} by about {', '.join(f'{c}%' for c in claimed)} against "
            f"D-COACH ({task_name(task)}; 5.2.2)", f"from {source}: " + "; ".join(parts),
            "agrees (within 10 points)" if close else "differs")
    t = base[(base["task"] == "cartpole") & (base["condition"] == "tips")]
    d = base[(base["task"] == "cartpole") & (base["condition"] == "dcoach")]
    if len(t) and len(d):
        lower = [s for s in SUBSCALE_IDS if t[s].mean() < d[s].mean()]
        add("workload", "\"When teaching using TIPS, participants report lower ratings for all the parameters\" "
            "(CartPole; 5.2.2)", f"TIPS lower in {len(lower)} of 6 subscales ({', '.join(lower)})",
            "agrees" if len(lower) == 6 else "disagrees")
    for task, claim, measure in (
            ("cartpole", "a significant reduction in demonstrator task load with state-space demonstration, both in "
                         "the tele-operation case and for interactive teaching", "raw_tlx"),
            ("reacher", "teaching using TIPS leads to a 25% lower participant frustration", "frustration"),
            ("lunarlander", "demonstration in state and action-spaces is equally challenging", "raw_tlx")):
        pairs = (("tips", "dcoach"),) + ((("teleop_state", "teleop_action"),) if task == "cartpole" else ())
        for a, b in pairs:
            ta = tlx[(tlx["task"] == task) & (tlx["condition"] == a)].set_index("participant")[measure]
            tb = tlx[(tlx["task"] == task) & (tlx["condition"] == b)].set_index("participant")[measure]
            said, test, p, n = _paired_text(ta, tb, NAMES.get(a, a), NAMES.get(b, b), lower=True)
            significant = p is not None and p < ALPHA
            same = "agrees (no evidence of a difference)" if not significant else "disagrees (a significant difference)"
            verdict = ("cannot be checked (no sets with both)" if n == 0 else same if task == "lunarlander" else
                       ("agrees (significant)" if significant and (ta - tb).dropna().mean() < 0 else
                        "not shown by a test (the paper ran none)"))
            what = "raw TLX" if measure == "raw_tlx" else f"normalised {measure}"
            add("workload", f"\"{claim}\" ({task_name(task)}, {NAMES.get(a, a)} vs {NAMES.get(b, b)}, {what} per set; "
                "5.2.2)", said, verdict, test)
    for task in TASKS:
        add("workload", *_table_row_check(data, task))

    # fishing
    fishing = data.imported.get("imported_series", pd.DataFrame())
    fishing = fishing[fishing["name"] == "fishing"] if len(fishing) else fishing
    if len(fishing):
        values = pd.DataFrame([json.loads(v) for v in fishing["values_json"]])
        rolled = values["reward"].rolling(10, min_periods=10).mean()
        at = {k: float(rolled.iloc[k - 1]) if len(rolled) >= k else np.nan for k in (60, 90)}
        add("fishing", "\"The agent successfully learns to reliably perform the task (return of -15) after 60 "
            "episodes ... After about 90 episodes ... (return of -10)\" (5.3; rolling mean of 10)",
            f"rolling mean at episode 60: {at[60]:.1f}, at 90: {at[90]:.1f} ({len(values)} episodes)",
            "agrees" if abs(at[60] + 15) <= 3 and abs(at[90] + 10) <= 3 else "differs")
        if "feedback_rate_per_s" in values:
            rho, p = stats.spearmanr(values["iteration"], values["feedback_rate_per_s"])
            add("fishing", "\"The feedback rate reduces over time\" (5.3)",
                f"feedback rate (per s): first 10 episodes {values['feedback_rate_per_s'].head(10).mean():.2f}, "
                f"last 10 {values['feedback_rate_per_s'].tail(10).mean():.2f}; Spearman rho with the episode {rho:.2f}",
                "agrees" if rho < 0 else "disagrees", f"Spearman correlation, n = {len(values)}: {_p(p)}")
    return pd.DataFrame(out, columns=["id", "topic", "claim", "data", "test", "verdict"])


def _table_row_check(data: StudyData, task: str) -> tuple[str, str, str]:
    """Whether the sheet reproduces the task's rows of Table 5.1 to the printed two decimals: with every
    submission, or else with which subset of them (all 2^n subsets searched for n <= 12)."""
    claim = f"Table 5.1, {task_name(task)}: the mean ratings of the participants (5.2.2)"
    sheet = _submissions(data)
    sheet = sheet[sheet["task"] == task]
    if sheet.empty:
        return claim, "no questionnaire sheet for this task", "cannot be checked"
    target = np.array([PAPER_TABLE_5_1[(task, c)] for c in FORM_BLOCKS])
    rows = sorted(sheet["row"].unique())
    cube = np.stack([sheet[sheet["row"] == r].set_index("condition").loc[list(FORM_BLOCKS), list(SUBSCALE_IDS)]
                     .to_numpy(dtype=float) for r in rows])

    def fits(idx: tuple[int, ...]) -> bool:
        return bool(np.all(np.abs(np.round(cube[list(idx)].mean(axis=0), 2) - target) <= 0.005 + 1e-9))

    gap = float(np.abs(cube.mean(axis=0) - target).max())
    duplicates = sorted(int(r) for r in sheet.loc[sheet["duplicate"], "row"].unique())
    if fits(tuple(range(len(rows)))):
        return claim, (f"reproduced to the printed precision by all {len(rows)} submissions of the task"
                       + (f", duplicates (rows {', '.join(map(str, duplicates))}) included" if duplicates else "")
                       ), "agrees"
    found = [c for k in range(1, len(rows)) for c in itertools.combinations(range(len(rows)), k)
             if len(rows) <= 12 and fits(c)]
    said = (f"not reproduced by the {len(rows)} submissions of the task (largest difference {gap:.3f}); "
            + (f"reproduced by rows {', '.join(str(rows[i]) for i in found[0])} only" if found else
               "no subset of them reproduces it" if len(rows) <= 12 else "subsets not searched (more than 12)"))
    return claim, said, "differs"


def run_orders(data: StudyData) -> pd.DataFrame:
    """The order each set ran its designed conditions in (by position): participant, task, order, same_as."""
    c = data.conditions.sort_values(["participant", "task", "position"])
    rows = [{"participant": int(p), "task": t, "task_name": task_name(t), "order": " -> ".join(g["condition"])}
            for (p, t), g in c.groupby(["participant", "task"], sort=False)]
    frame = pd.DataFrame(rows, columns=["participant", "task", "task_name", "order"])
    frame["same_as"] = [", ".join(str(q) for q in frame.loc[(frame["task"] == r.task) & (frame["order"] == r.order)
                                                            & (frame["participant"] != r.participant), "participant"])
                        for r in frame.itertuples()]
    return frame


def bc_table(data: StudyData, m: dict[str, Any]) -> pd.DataFrame:
    """Per set: the 2020 BC (final round, each space and the better), BC* and GAIL* retrained here, TIPS."""
    frame = _imported_bc(data)
    base = m["summary"][m["summary"]["method"] == "tips"][["participant", "task", "performance"]].rename(
        columns={"performance": "tips"})
    frame = base.merge(frame, on=["participant", "task"], how="outer")
    retrained = m.get("baselines")
    for method in ("bc", "gail"):
        if retrained is not None and len(retrained):
            ok = retrained[(retrained["method"] == method) & (retrained["status"] == "ok")]
            frame = frame.merge(ok[["participant", "task", "normalised_return"]].rename(
                columns={"normalised_return": f"{method}_star"}), on=["participant", "task"], how="left")
        else:
            frame[f"{method}_star"] = np.nan
    frame["task_name"] = frame["task"].map(task_name)
    return frame.sort_values(["task", "participant"], key=lambda s: s.map(
        {t: i for i, t in enumerate(TASKS)}) if s.name == "task" else s).reset_index(drop=True)


def section(data: StudyData, m: dict[str, Any]) -> ReportSection:
    """The section for ``data`` (``m``: `analysis.report.compute_metrics`, with ``baselines`` when computed)."""
    out = ReportSection("paper-vs-data", "Paper vs data", "after_methods")
    out.paragraphs.append(
        "The thesis' chapter 5 beside these data. Claims about every participant are counted over sets; where the "
        "thesis reports a difference without a test, the exact paired tests it did not run are given, with the "
        "smallest p each can reach at that number of sets (with 4 sets an exact two-sided test cannot go below "
        "p = .125, so \"not significant\" there says little)."
        + (" These data were imported from the 2020 logs; the sets here may be fewer than the paper's." if
           data.is_imported else " These data were not the paper's: the comparison says how this study relates "
           "to the published one" + (" (its participants were simulated)." if bool(data.attempts["simulated"].all())
                                     else ".")))
    out.tables.append(SectionTable(
        "paper_table_5_1", "Table 5.1 cell by cell: as printed, and recomputed from the questionnaire sheet (every "
        "submission of the task, duplicates in, as the thesis counted; and with duplicates out) and from the sets "
        "the analysis uses (one matched submission per set). Normalised 0-1; Performance is 1-Performance.",
        table_5_1(data, m), {"condition": "Condition", "subscale": "Subscale", "paper": "Paper",
                             "sheet_all": "Sheet, duplicates in", "n_all": "N", "sheet_no_duplicates":
                             "Sheet, duplicates out", "n_no_duplicates": "N", "sets": "Sets (analysis)",
                             "n_sets": "N", "difference": "Duplicates in - paper"},
        digits={"paper": 2, "sheet_all": 3, "sheet_no_duplicates": 3, "sets": 3, "difference": 3}, group_by="task"))
    out.tables.append(SectionTable(
        "paper_claims", "The result claims of chapter 5 (quoted, with their section) and what these data say.",
        claims(data, m), {"id": "Claim", "topic": "Topic", "claim": "Thesis", "data": "These data", "test": "Test",
                          "verdict": "Verdict"}))
    out.tables.append(SectionTable(
        "paper_orders", "The order of the conditions each set actually ran (by the start of its runs), against \"the "
        "order of the experiments is changed for every participant\".", run_orders(data),
        {"participant": "Participant", "order": "Order run", "same_as": "Same order as"}, group_by="task"))
    out.tables.append(SectionTable(
        "paper_bc", "BC: the 2020 study's BC agents (final training round; the better of state- and action-space "
        "data, as the paper reports) beside BC* and GAIL* retrained here from the imported teleoperation steps, and "
        "TIPS; normalised returns.", bc_table(data, m),
        {"participant": "Participant", "tips": "TIPS (final)", "bc_2020": "BC 2020 (better space)",
         "bc_2020_state": "BC 2020 state", "bc_2020_action": "BC 2020 action",
         "bc_2020_best_round": "BC 2020 best round", "bc_star": "BC* retrained", "gail_star": "GAIL* retrained"},
        group_by="task"))
    return out
