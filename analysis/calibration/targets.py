"""The calibration's targets: what people did that a simulated participant must reproduce.

The same definitions serve people (an imported store), the fit's in-memory simulations and a full
simulated study, so the three are compared measure for measure. Each target has one value per set
(participant, task); a target's summary is the mean, the sd between sets and n.

Targets (the only ones; the outcomes of teaching - policy evaluations, learning curves, BC - are
never targets, they are what the calibrated model predicts):

- ``teleop_return/<condition>``: mean normalised return of the set's teleoperation episodes;
- ``episodes/<method>``: episodes the person taught with TIPS or D-COACH;
- ``feedback_first/<method>``: mean feedback rate (steps with feedback / steps) of the first
  `FIRST_EPISODES` episodes; ``feedback_run/<method>``: over every episode;
- ``tlx/<condition>/<subscale>``: the raw 0-10 NASA-TLX rating (performance as failure);
- ``teleop_agreement/<condition>``: where the teleoperated steps were recorded, the share of them whose
  action goes the way the perceived rule wants (`agreement`, which computes it: `per_set` reads episodes);
- ``teleop_lag/<condition>``: with it, the lag in steps (state to action) at which the set agrees best
  (action-space teleoperation, and CartPole's state space: `agreement.lag_is_target`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

TELEOP_CONDITIONS = ("teleop_action", "teleop_state")
TEACHING_METHODS = ("tips", "dcoach")
FIRST_EPISODES = 3
SUBSCALES = ("mental", "physical", "temporal", "performance", "effort", "frustration")

# Smallest between-person sd a target is measured against (its kind's resolution): people may
# agree exactly (every Reacher participant taught all 50 episodes), and a ratio of sds needs a floor.
SD_FLOOR = {"teleop_return": 0.05, "episodes": 1.0, "feedback_first": 0.02, "feedback_run": 0.02, "tlx": 0.5,
            "teleop_agreement": 0.02, "teleop_lag": 1.0}

EPISODE_COLUMNS = ["participant", "task", "condition", "method", "space", "episode", "normalised_return",
                   "feedback_rate", "length", "terminated"]
TLX_COLUMNS = ["participant", "task", "condition", "item", "value"]


def kind_of(target: str) -> str:
    """``teleop_return/teleop_state`` -> ``teleop_return``."""
    return target.split("/", 1)[0]


def per_set(episodes: pd.DataFrame, tlx: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per (task, target, participant) with the set's ``value``.

    ``episodes``: one row per completed episode, `EPISODE_COLUMNS` (episode 1-based); ``tlx``: one
    row per rating, `TLX_COLUMNS` (raw 0-10, performance as failure).
    """
    rows: list[tuple[str, str, int, float]] = []
    for (task, participant, condition), g in episodes.groupby(["task", "participant", "condition"], sort=True):
        g = g.sort_values("episode")
        method = str(g["method"].iloc[0])
        rates = g["feedback_rate"].astype(float)
        if condition in TELEOP_CONDITIONS:
            rows.append((task, f"teleop_return/{condition}", int(participant), float(g["normalised_return"].mean())))
        elif method in TEACHING_METHODS:
            rows.append((task, f"episodes/{method}", int(participant), float(len(g))))
            first = rates.iloc[:FIRST_EPISODES].dropna()
            if len(first):
                rows.append((task, f"feedback_first/{method}", int(participant), float(first.mean())))
            if rates.notna().any():
                rows.append((task, f"feedback_run/{method}", int(participant), float(rates.mean())))
    if tlx is not None and len(tlx):
        for r in tlx.itertuples():
            if r.item in SUBSCALES:
                rows.append((r.task, f"tlx/{r.condition}/{r.item}", int(r.participant), float(r.value)))
    return pd.DataFrame(rows, columns=["task", "target", "participant", "value"])


def summarise(values: pd.DataFrame) -> pd.DataFrame:
    """Per (task, target): mean, sd (ddof 1; NaN for one set) and n."""
    g = values.groupby(["task", "target"], sort=True)["value"]
    out = g.agg(mean="mean", sd=lambda v: float(v.std(ddof=1)) if len(v) > 1 else math.nan, n="count")
    return out.reset_index()


@dataclass(frozen=True)
class Comparison:
    """A simulated target against the people's: its standardised distances and whether it passes."""

    z_mean: float  # (simulated mean - people's mean) / max(people's sd, floor[, the fit's scale])
    z_sd: float  # log2((simulated sd + floor) / (people's sd + floor))

    @property
    def passes(self) -> bool:
        """Mean within one between-person sd, and sd within a factor of 2 (both with the floor)."""
        return abs(self.z_mean) <= 1.0 and abs(self.z_sd) <= 1.0

    @property
    def loss(self) -> float:
        return self.z_mean ** 2 + self.z_sd ** 2


def compare(target: str, people_mean: float, people_sd: float, sim_mean: float, sim_sd: float,
            mean_scale: float = 0.0) -> Comparison:
    """`Comparison` of one target (a missing sd - one set - counts as 0). ``mean_scale``: a larger scale
    for the mean's distance than the people's sd (the fit's loss: `mean_scales`; the acceptance uses none)."""
    floor = SD_FLOOR[kind_of(target)]
    p_sd = 0.0 if not np.isfinite(people_sd) else float(people_sd)
    s_sd = 0.0 if not np.isfinite(sim_sd) else float(sim_sd)
    scale = max(p_sd, floor, mean_scale if np.isfinite(mean_scale) else 0.0)
    z_mean = (sim_mean - people_mean) / scale if np.isfinite(sim_mean) else 10.0
    z_sd = math.log2((s_sd + floor) / (p_sd + floor))
    return Comparison(float(z_mean), float(z_sd))


def mean_scales(summary: pd.DataFrame, task: str) -> dict[str, float]:
    """Per target of ``task`` in ``summary`` (`summarise`): the sd the other tasks' people suggest for it,
    the smaller of the median of that target's sd over the tasks in ``summary`` and its mean times the
    median of sd / mean over them (both include ``task``'s own).

    A sd between 2-5 people is a rough estimate of how much people differ: two people who happened to
    agree (LunarLander's D-COACH feedback in the first episodes, 0.42 +- 0.02) would make any shift of the
    simulated mean cost its square over 0.02**2 (0.05 off: 6.25). The fit scales a mean's
    distance by the larger of this and the people's own sd (`compare`); its sd is still held against the
    people's own. The relative view keeps a target whose values are small in one task (Reacher's feedback
    rates, a tenth of the others') from being measured against the others' absolute spread."""
    ok = summary[np.isfinite(summary["sd"]) & (summary["mean"].abs() > 0)]
    absolute = ok.groupby("target")["sd"].median()
    relative = (ok["sd"] / ok["mean"].abs()).groupby(ok["target"]).median()
    scales = {}
    for r in summary[summary["task"] == task].itertuples():
        if r.target in absolute.index and np.isfinite(r.mean):
            scales[str(r.target)] = float(min(absolute[r.target], abs(r.mean) * relative[r.target]))
    return scales


def comparison_table(people: pd.DataFrame, simulated: pd.DataFrame) -> pd.DataFrame:
    """People's summary beside the simulated one for every people's target, with z's, pass and loss."""
    merged = people.merge(simulated, on=["task", "target"], how="left", suffixes=("_people", "_sim"))
    rows = []
    for r in merged.itertuples():
        c = compare(r.target, r.mean_people, r.sd_people, r.mean_sim, r.sd_sim)
        rows.append({"z_mean": c.z_mean, "z_sd": c.z_sd, "passes": c.passes, "loss": c.loss})
    return pd.concat([merged.reset_index(drop=True), pd.DataFrame(rows)], axis=1)


def people_episodes(data: object) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(episodes, tlx) of a store's `StudyData` in the shapes `per_set` reads."""
    from analysis.metrics import episode_metrics  # analysis.load imports study only: no cycle

    e = episode_metrics(data)  # type: ignore[arg-type]
    tlx = data.tlx_long  # type: ignore[attr-defined]
    tlx = tlx[tlx["instrument"] == "nasa_tlx"] if "instrument" in tlx else tlx
    return e[EPISODE_COLUMNS], tlx[TLX_COLUMNS]
