"""People against a simulated study of the calibrated profile: the fit targets, and the held-out predictions.

`fit_targets` compares every target of `targets` over whole runs (not cut at the fit's horizon);
`held_out` puts the outcomes of teaching - never fitted - beside the people's: per task the final
normalised policy evaluation of TIPS and D-COACH (mean, sd, n and the t interval of the mean), how
many sets have TIPS better than D-COACH, the learning curve at a few episodes (a set that stopped
earlier keeps its last evaluation, counted as carried), and BC.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from analysis.calibration import agreement, targets
from analysis.intervals import t_interval
from analysis.metrics import episode_metrics
from tips.tasks import get_task

CURVE_EPISODES = (5, 10, 25, 50)
INTERVAL = "t interval of the mean (95 %)"


def set_values(data: Any, participants: set[int] | None = None) -> pd.DataFrame:
    """`targets.per_set` rows of a `StudyData`, with its teleoperation agreement where its steps were loaded
    (`agreement.values`); only ``participants``, when given."""
    e, tlx = targets.people_episodes(data)
    steps = getattr(data, "steps", None)
    if participants is not None:
        e, tlx = e[e["participant"].isin(participants)], tlx[tlx["participant"].isin(participants)]
        steps = None if steps is None else steps[steps["participant"].isin(participants)]
    tasks = {g.task: get_task(g.task, **dict(g.overrides)) for g in data.protocol.tasks}
    return pd.concat([targets.per_set(e, tlx), agreement.values(steps, tasks)], ignore_index=True)


def fit_targets(people: Any, simulated: Any, participants: set[int] | None = None,
                persons: set[int] | None = None) -> pd.DataFrame:
    """`targets.comparison_table` of two `StudyData` (people's store, simulated store), over the tasks
    both have (and only the simulated ``participants``, and only the people ``persons``, when given); the
    agreement targets where both were loaded with their steps."""
    p_vals, s_vals = set_values(people, persons), set_values(simulated, participants)
    p_sum = targets.summarise(p_vals[p_vals["task"].isin(set(s_vals["task"]))])
    if getattr(simulated, "steps", None) is None:
        p_sum = p_sum[~p_sum["target"].map(targets.kind_of).isin(("teleop_agreement", "teleop_lag"))]
    return targets.comparison_table(p_sum.reset_index(drop=True), targets.summarise(s_vals))


def _finals(e: pd.DataFrame) -> pd.DataFrame:
    learn = e[e["method"].isin(targets.TEACHING_METHODS) & e["eval_normalised"].notna()]
    last = learn.sort_values("episode").groupby(["task", "participant", "method"]).tail(1)
    return last[["task", "participant", "method", "eval_normalised", "episode"]]


def _describe(values: np.ndarray) -> dict[str, Any]:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if not len(v):
        return {"mean": math.nan, "sd": math.nan, "n": 0, "low": math.nan, "high": math.nan}
    low, high = t_interval(v) if len(v) > 1 else (math.nan, math.nan)
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if len(v) > 1 else math.nan, "n": int(len(v)),
            "low": float(low), "high": float(high)}


def held_out(people: Any, simulated: Any, participants: set[int] | None = None,
             persons: set[int] | None = None) -> pd.DataFrame:
    """One row per (task, measure, who) with mean, sd, n, low, high (and ``carried`` for curves); only the
    simulated ``participants`` and the people ``persons``, when given."""
    rows = []
    chosen = {"people": persons, "simulated": participants}
    metrics = {"people": episode_metrics(people), "simulated": episode_metrics(simulated)}
    for who, ids in chosen.items():
        if ids is not None:
            metrics[who] = metrics[who][metrics[who]["participant"].isin(ids)]
    shared = set(metrics["people"]["task"]) & set(metrics["simulated"]["task"])
    for who, data in (("people", people), ("simulated", simulated)):
        e = metrics[who]
        e = e[e["task"].isin(shared)]
        finals = _finals(e)
        for task in sorted(set(e["task"])):
            f = finals[finals["task"] == task]
            for method in targets.TEACHING_METHODS:
                d = _describe(f.loc[f["method"] == method, "eval_normalised"].to_numpy())
                rows.append({"task": task, "measure": f"{method} final", "who": who, **d, "carried": 0})
            wide = f.pivot_table(index="participant", columns="method", values="eval_normalised")
            if {"tips", "dcoach"} <= set(wide.columns):
                both = wide.dropna(subset=["tips", "dcoach"])
                k = int((both["tips"] > both["dcoach"]).sum())
                rows.append({"task": task, "measure": "TIPS better than D-COACH (sets)", "who": who,
                             "mean": k, "sd": math.nan, "n": len(both), "low": math.nan, "high": math.nan,
                             "carried": 0})
            for method in targets.TEACHING_METHODS:
                learn = e[(e["task"] == task) & (e["method"] == method) & e["eval_normalised"].notna()]
                for k in CURVE_EPISODES:
                    vals, carried = [], 0
                    for _, g in learn.groupby("participant"):
                        g = g.sort_values("episode")
                        at = g[g["episode"] <= k]
                        if at.empty:
                            continue
                        carried += int(g["episode"].max() < k)
                        vals.append(float(at["eval_normalised"].iloc[-1]))
                    rows.append({"task": task, "measure": f"{method} curve @{k}", "who": who,
                                 **_describe(np.array(vals)), "carried": carried})
        bc = _bc(data, chosen[who])
        for task, values in ((t, v) for t, v in bc.items() if t in shared):
            rows.append({"task": task, "measure": "BC", "who": who, **_describe(values), "carried": 0})
    return pd.DataFrame(rows)


def _bc(data: Any, participants: set[int] | None = None) -> dict[str, np.ndarray]:
    """The imported BC results of people (the 2020 runs), per task (only ``participants``, when given);
    simulated stores have none."""
    from analysis.paper_vs_data import _imported_bc

    bc = _imported_bc(data)
    if len(bc) and participants is not None:
        bc = bc[bc["participant"].isin(participants)]
    return {t: g["bc_2020"].to_numpy() for t, g in bc.groupby("task")} if len(bc) else {}


def cell(mean: float, sd: float, n: int, digits: int = 2) -> str:
    """``0.41 ± 0.12 (5)``."""
    if not np.isfinite(mean):
        return f"- ({n})"
    sd_text = f" ± {sd:.{digits}f}" if np.isfinite(sd) else ""
    return f"{mean:.{digits}f}{sd_text} ({n})"
