"""Per-episode, per-condition and per-set measures, as tidy frames.

Rows are keyed by participant and task: the unit is the set (participant, task), and within a
task a participant has at most one set, so within-task comparisons pair by participant.

Conventions. Returns are normalised per task from its return range (0 = the range's minimum,
1 = its maximum; not clipped, so a Reacher return below the range is below 0). "Performance" of a
condition is, for teleoperation, the mean normalised return of its episodes (what the participant
achieved), and for a learning method (TIPS, D-COACH), the normalised evaluation return of the
final policy (the evaluation after the last episode). The feedback rate of an episode is the share
of its steps with feedback. NASA-TLX subscales are normalised to [0, 1] with higher = more
workload; Performance is stored as failure, so its normalised value is Table 5.1's "1-Performance".
Positions in the condition order are 1-based everywhere (as episodes are). Conditions are listed in
one order in every table and figure: `series_order` (Figure 5.1's).

Sensitivity of the learner measure: beside the final evaluation, every learning condition has the
mean of its last `LAST_K` evaluations and its best evaluation (``last_k_eval_normalised``,
``best_eval_normalised``), so that a reader can see whether a conclusion rests on one evaluation.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable

import numpy as np
import pandas as pd

from analysis import intervals
from analysis.load import StudyData
from study import tlx as tlx_scoring
from study.protocol import Protocol
from tips.agents import LEARNING_METHODS, METHODS

BASELINE_METHODS = ("bc", "gail")
METHOD_ORDER = ("teleop_action", "teleop_state", "bc", "gail", "dcoach", "tips")  # Figure 5.1's order
METHOD_NAMES = {name: m.label for name, m in METHODS.items()} | {"bc": "BC*", "gail": "GAIL*"}
SUBSCALE_TITLES = {s.id: s.title for s in tlx_scoring.SUBSCALES} | {"performance": "1-Performance"}
TLX_COLUMNS = [*tlx_scoring.SUBSCALE_IDS, "raw_tlx", "weighted_tlx"]
LAST_K = 5  # evaluations averaged for the sensitivity measure "mean of the last k evaluations"
# Returns no episode can leave, from the tasks' rewards: CartPole earns 1 per step (0 .. max_steps);
# Reacher's rewards are costs (never positive). LunarLander has no hard bound.
RETURN_BOUNDS = {"CartPole": lambda task: (0.0, float(task.max_steps)), "Reacher": lambda task: (-math.inf, 0.0)}
FEEDBACK_BOUNDS = (0.0, 1.0)


def series_names(protocol: Protocol) -> dict[str, str]:
    """Display name per condition id (and per baseline): the method's name, the id added when a method repeats."""
    methods = [c.method for c in protocol.conditions]
    names = {c.id: METHOD_NAMES[c.method] + (f" [{c.id}]" if methods.count(c.method) > 1 else "")
             for c in protocol.conditions}
    return names | {m: METHOD_NAMES[m] for m in BASELINE_METHODS}


def series_method(protocol: Protocol) -> dict[str, str]:
    """Method per condition id (baselines map to themselves)."""
    return {c.id: c.method for c in protocol.conditions} | {m: m for m in BASELINE_METHODS}


def series_order(protocol: Protocol, series: Iterable[str]) -> list[str]:
    """Conditions and baselines in the order of Figure 5.1: teleoperation, BC*, GAIL*, D-COACH, TIPS."""
    method = series_method(protocol)
    ids = [c.id for c in protocol.conditions]
    rank = {s: (METHOD_ORDER.index(method[s]) if method.get(s) in METHOD_ORDER else 99,
                ids.index(s) if s in ids else 0) for s in series}
    return sorted(set(series), key=lambda s: rank[s])


def task_order(protocol: Protocol) -> list[str]:
    """The tasks in the protocol's order (each once)."""
    return list(dict.fromkeys(g.task for g in protocol.tasks))


def condition_order(protocol: Protocol) -> list[str]:
    """The protocol's condition ids in the one order every table uses (`series_order`)."""
    return series_order(protocol, [c.id for c in protocol.conditions])


def normalised_bounds(protocol: Protocol) -> dict[str, tuple[float, float]]:
    """Per task, the range no normalised return can leave (infinite where the return has no hard bound)."""
    out: dict[str, tuple[float, float]] = {}
    for g in protocol.tasks:
        if g.task in out:
            continue
        task = protocol.make_task(protocol.group_ids(protocol.tasks.index(g))[0], g.task)
        rule = next((f for prefix, f in RETURN_BOUNDS.items() if task.env_id.startswith(prefix)), None)
        lo, hi = rule(task) if rule is not None else (-math.inf, math.inf)
        out[g.task] = tuple(float(v) if math.isinf(v) else float(task.normalise_return(v)) for v in (lo, hi))
    return out


def _normaliser(protocol: Protocol):
    tasks = {(p, t): protocol.make_task(p, t) for p, t in protocol.sets()}

    def normalise(participants: pd.Series, task_names: pd.Series, returns: pd.Series) -> np.ndarray:
        out = np.full(len(returns), np.nan)
        for i, (p, t, r) in enumerate(zip(participants, task_names, returns, strict=True)):
            if (p, t) in tasks and pd.notna(r):
                out[i] = float(tasks[(p, t)].normalise_return(r))
        return out

    return normalise


def episode_metrics(data: StudyData) -> pd.DataFrame:
    """One row per completed (non-practice) episode: participant, task, condition, method, space,
    position (1-based), episode (1-based), return, normalised_return, length, feedback_rate, eval_return,
    eval_normalised (NaN for methods without an evaluated policy)."""
    protocol = data.protocol
    normalise = _normaliser(protocol)
    e = data.episodes.copy()
    cond = data.conditions[["participant", "task", "condition", "position", "method", "space"]]
    e = e.merge(cond, on=["participant", "task", "condition"], how="left")
    e["position"] = e["position"] + 1
    e["episode"] = e["episode"] + 1
    e["normalised_return"] = normalise(e["participant"], e["task"], e["return"])
    # an imported episode may carry its rate without its steps
    stored_rate = (e["feedback_rate"] if "feedback_rate" in e else pd.Series(np.nan, index=e.index)).astype(float)
    from_steps = e["feedback_steps"].astype(float) / e["length"].astype(float).clip(lower=1)
    e["feedback_rate"] = stored_rate.where(stored_rate.notna(), from_steps)
    ev = data.evaluations[["participant", "task", "condition", "episode", "mean_return"]].rename(
        columns={"mean_return": "eval_return"}).assign(episode=lambda f: f["episode"] + 1)
    e = e.merge(ev, on=["participant", "task", "condition", "episode"], how="left")
    e["eval_normalised"] = normalise(e["participant"], e["task"], e["eval_return"])
    cols = ["participant", "task", "condition", "method", "space", "position", "episode", "return",
            "normalised_return", "length", "feedback_steps", "feedback_rate", "eval_return", "eval_normalised",
            "terminated", "participant_stopped"]
    return e[cols].sort_values(["participant", "position", "episode"]).reset_index(drop=True)


def condition_summary(data: StudyData, episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per participant and condition that has data: position (1-based), episodes_used, mean_return
    / mean_normalised (over its episodes), final_eval_return / final_eval_normalised (last evaluation),
    feedback_rate (mean), performance (teleoperation: mean_normalised; learning: final_eval_normalised),
    successful_episodes (normalised return >= the protocol's success threshold), status, stop_reason, and
    the sensitivity measures last_k_eval_normalised (mean of the last `LAST_K` evaluations) and
    best_eval_normalised (NaN without evaluations)."""
    threshold = data.protocol.analysis.success_threshold
    rows = []
    for (p, c, _), g in episodes.groupby(["participant", "condition", "task"], sort=False):
        g = g.sort_values("episode")
        evals = g.dropna(subset=["eval_return"])
        method = g["method"].iloc[0]
        final = evals.iloc[-1] if len(evals) else None
        mean_norm = float(g["normalised_return"].mean())
        rows.append({
            "participant": p, "task": g["task"].iloc[0], "condition": c, "method": method,
            "space": g["space"].iloc[0], "position": int(g["position"].iloc[0]), "episodes_used": len(g),
            "mean_return": float(g["return"].mean()), "mean_normalised": mean_norm,
            "final_eval_return": np.nan if final is None else float(final["eval_return"]),
            "final_eval_normalised": np.nan if final is None else float(final["eval_normalised"]),
            "feedback_rate": float(g["feedback_rate"].mean()),
            "successful_episodes": int((g["normalised_return"] >= threshold).sum()),
            "performance": mean_norm if method not in LEARNING_METHODS else
            (np.nan if final is None else float(final["eval_normalised"])),
            "last_k_eval_normalised": float(evals["eval_normalised"].tail(LAST_K).mean()) if len(evals) else np.nan,
            "best_eval_normalised": float(evals["eval_normalised"].max()) if len(evals) else np.nan,
        })
    out = pd.DataFrame(rows, columns=[
        "participant", "task", "condition", "method", "space", "position", "episodes_used", "mean_return",
        "mean_normalised", "final_eval_return", "final_eval_normalised", "feedback_rate", "successful_episodes",
        "performance", "last_k_eval_normalised", "best_eval_normalised"])
    status = data.conditions[["participant", "task", "condition", "status", "stop_reason"]]
    out = out.merge(status, on=["participant", "task", "condition"], how="left")
    order = ["participant", "task", "condition", "method", "space", "position", "episodes_used", "mean_return",
             "mean_normalised", "final_eval_return", "final_eval_normalised", "feedback_rate", "successful_episodes",
             "performance", "status", "stop_reason", "last_k_eval_normalised", "best_eval_normalised"]
    return out[order].sort_values(["participant", "position"]).reset_index(drop=True)


def performance_long(summary: pd.DataFrame, baselines: pd.DataFrame | None) -> pd.DataFrame:
    """Normalised performance per participant and series (condition id, or bc / gail): participant, task,
    series, method, value. Baselines count where their status is "ok"."""
    cols = ["participant", "task", "series", "method", "value"]
    parts = [summary.rename(columns={"condition": "series", "performance": "value"})[cols]]
    if baselines is not None and len(baselines):
        ok = baselines[baselines["status"] == "ok"]
        parts.append(ok.assign(series=ok["method"], value=ok["normalised_return"].astype(float))[cols])
    out = pd.concat(parts, ignore_index=True)
    return out.dropna(subset=["value"]).reset_index(drop=True)


def describe(values: pd.Series) -> dict[str, float]:
    """N, mean, SD (ddof 1), median, min and max of ``values`` (NaNs ignored)."""
    v = values.dropna().astype(float)
    return {"n": len(v), "mean": v.mean() if len(v) else np.nan, "sd": v.std(ddof=1) if len(v) > 1 else np.nan,
            "median": v.median() if len(v) else np.nan, "min": v.min() if len(v) else np.nan,
            "max": v.max() if len(v) else np.nan}


def default_measure(method: str) -> str:
    """What a series' performance is (the default measure)."""
    if method in LEARNING_METHODS:
        return "final evaluation"
    if method in BASELINE_METHODS:
        return "better of the state- and action-space agents"
    return "mean over episodes"


def performance_table(perf: pd.DataFrame, protocol: Protocol, summary: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per task and series: name, n, mean, sd, median, min, max of the normalised performance; then what
    the performance is (``measure``) and, for learning conditions (from ``summary``), the sensitivity
    measures: mean and SD over participants of the mean of the last `LAST_K` evaluations and of the best
    evaluation (NaN for the other series)."""
    names, method = series_names(protocol), series_method(protocol)
    rows = []
    for task in task_order(protocol):
        sub = perf[perf["task"] == task]
        for s in series_order(protocol, sub["series"]):
            row = {"task": task, "series": s, "name": names.get(s, s),
                   **describe(sub.loc[sub["series"] == s, "value"]), "measure": default_measure(method.get(s, s))}
            learner = method.get(s) in LEARNING_METHODS and summary is not None
            g = summary[(summary["task"] == task) & (summary["condition"] == s)] if learner else None
            for key, col in (("last_k", "last_k_eval_normalised"), ("best", "best_eval_normalised")):
                v = describe(g[col]) if g is not None else {"mean": np.nan, "sd": np.nan}
                row[f"{key}_mean"], row[f"{key}_sd"] = v["mean"], v["sd"]
            rows.append(row)
    return pd.DataFrame(rows, columns=["task", "series", "name", "n", "mean", "sd", "median", "min", "max", "measure",
                                       "last_k_mean", "last_k_sd", "best_mean", "best_sd"])


def learning_curves(episodes: pd.DataFrame, methods: Iterable[str] = LEARNING_METHODS) -> pd.DataFrame:
    """Normalised evaluation return per participant, learning condition and episode 1..E, where E is the
    most episodes any run of the task reached. A run that stopped early is padded with its last
    evaluation (carried forward; ``padded`` is True on those rows)."""
    ev = episodes[episodes["method"].isin(list(methods))].dropna(subset=["eval_normalised"])
    rows = []
    for task, t in ev.groupby("task", sort=False):
        horizon = int(t["episode"].max())
        for (p, c), g in t.groupby(["participant", "condition"], sort=False):
            g = g.set_index("episode").sort_index()
            full = g["eval_normalised"].reindex(range(1, horizon + 1))
            padded = full.isna() & (full.index > g.index.max())
            full = full.ffill()
            for k, v in full.items():
                if pd.notna(v):
                    rows.append({"participant": p, "task": task, "condition": c, "method": g["method"].iloc[0],
                                 "episode": int(k), "value": float(v), "padded": bool(padded.loc[k])})
    return pd.DataFrame(rows, columns=["participant", "task", "condition", "method", "episode", "value", "padded"])


def curve_band(values: pd.DataFrame, by: list[str], bounds: tuple[float, float] | dict[str, tuple[float, float]]
               | None = None, level: float = 0.95) -> pd.DataFrame:
    """Mean, sd, n and a ``level`` confidence interval of ``value`` per group (no interval for n < 2):
    `analysis.intervals.bounded_mean_interval` within ``bounds`` (one range, or one per task; default
    unbounded: the t interval)."""
    cols = [*by, "mean", "sd", "n", "low", "high"]
    if values.empty:
        return pd.DataFrame(columns=cols)
    rows = []
    for key, g in values.groupby(by, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        v = g["value"].to_numpy(float)
        if isinstance(bounds, dict):
            lo_b, hi_b = bounds.get(g["task"].iloc[0], (-math.inf, math.inf))
        else:
            lo_b, hi_b = bounds if bounds is not None else (-math.inf, math.inf)
        low, high = intervals.bounded_mean_interval(v, lo_b, hi_b, level) if len(v) > 1 else (np.nan, np.nan)
        rows.append([*key, v.mean(), v.std(ddof=1) if len(v) > 1 else np.nan, len(v), float(low), float(high)])
    return pd.DataFrame(rows, columns=cols)


def tlx_scores(data: StudyData) -> pd.DataFrame:
    """Per participant and condition: task, method, the six normalised subscales, raw_tlx (0-100) and
    weighted_tlx (0-100; NaN when the pairwise weights were not collected)."""
    protocol = data.protocol
    method = series_method(protocol)
    position = (data.conditions.set_index(["participant", "task", "condition"])["position"] + 1).to_dict()
    rows = []
    for r in data.questionnaires.itertuples():
        answers = json.loads(r.answers)
        norm = tlx_scoring.normalised(answers["ratings"], r.scale)
        choices = answers.get("weights_choices")
        rows.append({"participant": r.participant, "task": r.task, "condition": r.condition,
                     "method": method.get(r.condition), "position": position.get((r.participant, r.task, r.condition)),
                     **norm, "raw_tlx": tlx_scoring.raw_tlx(answers["ratings"], r.scale),
                     "weighted_tlx": tlx_scoring.weighted_tlx(answers["ratings"], choices, r.scale)
                     if choices else np.nan})
    return pd.DataFrame(rows, columns=["participant", "task", "condition", "method", "position", *TLX_COLUMNS])


def tlx_table(tlx: pd.DataFrame, protocol: Protocol) -> pd.DataFrame:
    """The analogue of Table 5.1: per task and condition the mean normalised subscales, raw TLX and n."""
    names = series_names(protocol)
    rows = []
    for task in task_order(protocol):
        sub = tlx[tlx["task"] == task]
        for c in series_order(protocol, sub["condition"].unique()):
            g = sub[sub["condition"] == c]
            rows.append({"task": task, "condition": c, "name": names.get(c, c), "n": len(g),
                         **{k: g[k].mean() for k in TLX_COLUMNS}})
    return pd.DataFrame(rows, columns=["task", "condition", "name", "n", *TLX_COLUMNS])


def feedback_curves(episodes: pd.DataFrame) -> pd.DataFrame:
    """Feedback rate per participant, condition and episode (no padding): participant, task, condition,
    method, episode, value."""
    cols = ["participant", "task", "condition", "method", "episode"]
    return episodes[[*cols, "feedback_rate"]].rename(columns={"feedback_rate": "value"}).reset_index(drop=True)


def completeness(data: StudyData) -> tuple[pd.DataFrame, list[str]]:
    """Per set (participant, task) of the protocol: attempt and, per condition, 'n/max done|running' or
    'missing', and the TLX count; plus one sentence per gap (no data, condition not completed, TLX missing)."""
    protocol = data.protocol
    max_eps = protocol.episodes.max_per_condition
    n_eps = data.episodes.groupby(["participant", "task", "condition"]).size().to_dict()
    cond = data.conditions.set_index(["participant", "task", "condition"])
    tlx = set(zip(data.questionnaires["participant"], data.questionnaires["task"], data.questionnaires["condition"],
                  strict=True))
    attempts = data.attempts.set_index(["participant", "task"])
    rows, gaps = [], []
    no_data = []
    for p, task in protocol.sets():
        have = (p, task) in attempts.index
        row = {"participant": p, "task": task,
               "attempt": f"{attempts.loc[(p, task), 'attempt']} ({attempts.loc[(p, task), 'status']})" if have
               else "none"}
        if not have:
            no_data.append(f"{p} ({task})")
        missing_tlx = []
        for c in protocol.conditions:
            key = (p, task, c.id)
            if key in cond.index:
                state = "done" if cond.loc[key, "status"] == "completed" else str(cond.loc[key, "status"])
                row[c.id] = f"{n_eps.get(key, 0)}/{max_eps} {state}"
                if state != "done" and have:
                    gaps.append(f"participant {p} ({task}): {c.id} not completed "
                                f"({n_eps.get(key, 0)} of at most {max_eps} episodes, {state})")
            else:
                row[c.id] = "missing"
                if have:
                    gaps.append(f"participant {p} ({task}): no data for {c.id}")
            if key not in tlx and key in cond.index:
                missing_tlx.append(c.id)
        if missing_tlx:
            gaps.append(f"participant {p} ({task}): NASA-TLX missing for {', '.join(missing_tlx)}")
        answered = sum((p, task, c.id) in tlx for c in protocol.conditions)
        row["tlx"] = f"{answered}/{len(protocol.conditions)}"
        rows.append(row)
    if no_data:
        gaps.insert(0, f"sets without any data: {', '.join(no_data)}")
    return pd.DataFrame(rows), gaps
