"""Robot fishing in the report: the analogue of Figure 5.3b, with the real robot's curve beside ours.

Figure 5.3b of the thesis shows, for the KUKA robot taught with TIPS, the return and the demonstrator's
feedback rate over 100 episodes, each averaged over a rolling window of 10. Here, per TIPS run of a
fishing study: the evaluation return of the policy alone after each episode (mean of the evaluation
rollouts) and the return of the teaching episode itself, and the feedback rate in key presses per
second (steps with feedback / the episode's duration; the real file's unit), each with the same rolling
window; thin lines per participant, a thick line their mean. The real run
(``legacy-2020/fishing/0405151622_0.csv``: ``iteration,reward,feedback_rate(/sec)``) is read at run
time, never copied: from ``$TIPS_FISHING_REFERENCE`` if set, else from the project's shared folder
(`reference_path`). The two reward scales need not agree (another cup, thread and camera; the real file does
not say whether its reward is the teaching episode's or the policy's), which the caption says.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import pandas as pd
from matplotlib.figure import Figure

from analysis import figures as fig
from study.protocol import Protocol

WINDOW = 10
REFERENCE_ENV = "TIPS_FISHING_REFERENCE"
REFERENCE_NAME = Path("legacy-2020") / "fishing" / "0405151622_0.csv"
SHARED = Path("/work/shared")
REFERENCE_COLUMNS = ("iteration", "reward", "feedback_rate(/sec)")
REAL_COLOUR = "#555555"


@dataclass(frozen=True)
class Reference:
    """The real robot's run: per episode its reward and feedback rate (/s); or why there is none."""

    frame: pd.DataFrame | None
    source: str
    problem: str = ""


def reference_path() -> Path:
    """Where the real run is read from: ``$TIPS_FISHING_REFERENCE``, else the first that exists of
    ``<repository>/../shared/<file>`` and ``/work/shared/<file>`` (the project's shared folder)."""
    given = os.environ.get(REFERENCE_ENV)
    if given:
        return Path(given)
    candidates = [Path(__file__).resolve().parents[1].parent / "shared" / REFERENCE_NAME, SHARED / REFERENCE_NAME]
    return next((p for p in candidates if p.is_file()), candidates[0])


def load_reference(path: Path | None = None) -> Reference:
    """Read the real run; a missing or malformed file gives a `Reference` with the problem, never an error."""
    path = reference_path() if path is None else Path(path)
    if not path.is_file():
        return Reference(None, str(path), f"the real robot's run was not found at {path} (set {REFERENCE_ENV})")
    try:
        frame = pd.read_csv(path, skipinitialspace=True, index_col=False)  # rows may end in a comma
    except (OSError, ValueError) as exc:
        return Reference(None, str(path), f"{path} could not be read as CSV: {exc}")
    frame.columns = [str(c).strip() for c in frame.columns]
    frame = frame.loc[:, [c for c in frame.columns if not c.startswith("Unnamed")]]
    missing = [c for c in REFERENCE_COLUMNS if c not in frame.columns]
    if missing:
        return Reference(None, str(path), f"{path} lacks the column(s) {', '.join(missing)}; expected "
                                          f"{','.join(REFERENCE_COLUMNS)}")
    frame = frame[list(REFERENCE_COLUMNS)].apply(pd.to_numeric, errors="coerce")
    bad = frame.index[frame.isna().any(axis=1)]
    if len(bad):
        return Reference(None, str(path), f"{path}, data line {int(bad[0]) + 1}: not a number "
                                          f"(expected {','.join(REFERENCE_COLUMNS)})")
    frame = frame.rename(columns={"iteration": "episode", "feedback_rate(/sec)": "feedback_per_s"})
    return Reference(frame.sort_values("episode").reset_index(drop=True), str(path))


def rolling(values: pd.Series) -> pd.Series:
    """Mean over the last `WINDOW` values (fewer at the start), as Figure 5.3b averages."""
    return values.rolling(WINDOW, min_periods=1).mean()


def fishing_runs(episodes: pd.DataFrame, protocol: Protocol) -> pd.DataFrame:
    """Per TIPS run on the fishing task and episode: returns, feedback per second, and their rolling means."""
    tasks = {g.task for g in protocol.tasks}
    cols = ["participant", "condition", "episode", "eval_return", "return", "feedback_per_s",
            "eval_rolling", "return_rolling", "feedback_rolling"]
    if "fishing" not in tasks:
        return pd.DataFrame(columns=cols)
    step_s = {p: protocol.make_task(p).step_ms / 1000.0 for p in protocol.participant_ids()
              if protocol.group_of(p).task == "fishing"}
    e = episodes[(episodes["task"] == "fishing") & (episodes["method"] == "tips")].copy()
    if e.empty:
        return pd.DataFrame(columns=cols)
    e["feedback_per_s"] = e["feedback_steps"] / (e["length"].clip(lower=1) * e["participant"].map(step_s))
    parts = []
    for _, g in e.sort_values("episode").groupby(["participant", "condition"], sort=True):
        g = g.assign(eval_rolling=rolling(g["eval_return"]), return_rolling=rolling(g["return"]),
                     feedback_rolling=rolling(g["feedback_per_s"]))
        parts.append(g)
    return pd.concat(parts)[cols].reset_index(drop=True)


def fishing_figure(runs: pd.DataFrame, reference: Reference) -> Figure:
    """Two panels over episodes: return (ours: policy evaluation and teaching episode; the real robot's
    reward) and feedback rate in presses per second, all rolling means of 10 episodes."""
    with matplotlib.rc_context(fig.STYLE):
        return _draw(runs, reference)


def _draw(runs: pd.DataFrame, reference: Reference) -> Figure:
    figure = Figure(figsize=(fig.WIDTH, 3.2), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    ours = fig.colour("tips")
    for ax, column, label in ((top, "eval_rolling", "TIPS policy (evaluation)"),
                              (top, "return_rolling", "TIPS teaching episode"),
                              (bottom, "feedback_rolling", "simulated teacher")):
        dashed = column == "return_rolling"
        for _, g in runs.groupby(["participant", "condition"]):
            ax.plot(g["episode"], g[column], color=ours, alpha=0.25, linewidth=0.6,
                    linestyle="--" if dashed else "-")
        if len(runs):
            mean = runs.groupby("episode")[column].mean()
            ax.plot(mean.index, mean.to_numpy(), color=ours, linewidth=1.4 if not dashed else 1.0,
                    linestyle="--" if dashed else "-", label=label + (", mean" if runs["participant"].nunique() > 1
                                                                       else ""))
    if reference.frame is not None:
        ref = reference.frame
        top.plot(ref["episode"], rolling(ref["reward"]), color=REAL_COLOUR, linewidth=1.2,
                 label="real KUKA robot, 2020")
        bottom.plot(ref["episode"], rolling(ref["feedback_per_s"]), color=REAL_COLOUR, linewidth=1.2,
                    label="real demonstrator, 2020")
    if not len(runs):
        top.text(0.5, 0.5, "no TIPS episodes yet", transform=top.transAxes, ha="center", va="center",
                 color="#777777")
    top.set_ylabel("Return (roll. 10)")
    bottom.set_ylabel("Feedback (1/s, roll. 10)")
    bottom.set_xlabel("Episode")
    bottom.set_ylim(bottom=0)
    for ax in (top, bottom):
        ax.xaxis.get_major_locator().set_params(integer=True)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", handlelength=1.6)
    return figure


def figure_specs(episodes: pd.DataFrame, protocol: Protocol) -> list[tuple[str, str, Figure, str, str]]:
    """The report's fishing figure as ``(stem, title, figure, caption, alt)``; none without a fishing task."""
    if "fishing" not in {g.task for g in protocol.tasks}:
        return []
    runs = fishing_runs(episodes, protocol)
    reference = load_reference()
    n = runs["participant"].nunique() if len(runs) else 0
    real = (f"Grey: the real KUKA LBR iiwa 7 taught with TIPS in 2020 ({reference.source}), its reward and "
            "feedback rate per episode as recorded, with the same rolling window." if reference.frame is not None
            else f"The real robot's curve is not shown: {reference.problem}.")
    caption = (f"Robot fishing, analogue of Figure 5.3b: return and feedback rate over episodes, rolling means of "
               f"{WINDOW} episodes. Blue: TIPS in this study ({n} participant{'s' if n != 1 else ''}; thin lines "
               "per participant, thick their mean), the evaluation return of the policy alone (mean of the "
               "evaluation rollouts after each episode; solid) and the return of the teaching episode (dashed); "
               "feedback in key presses per second (steps with feedback over the episode's duration). "
               + real + " The reward scales may differ: our cup, thread and start motion are not the lab's, and "
               "the real file does not say whether its reward is that of the teaching episode or of the policy "
               "alone. Participants here may be simulated (see the overview).")
    last = ""
    if len(runs):
        end = runs.groupby("episode")["eval_rolling"].mean()
        last = f" Ours: {end.iloc[-1]:.1f} after {int(end.index[-1])} episodes."
    if reference.frame is not None:
        ref_roll = rolling(reference.frame["reward"])
        last += f" Real robot: {ref_roll.iloc[-1]:.1f} after {int(reference.frame['episode'].iloc[-1])} episodes."
    alt = "Line chart of return and feedback rate over episodes for robot fishing." + last
    return [("fishing", "Robot fishing (analogue of Figure 5.3b)", fishing_figure(runs, reference), caption, alt)]
