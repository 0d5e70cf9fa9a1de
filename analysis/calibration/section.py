"""The report's calibration section: a simulated study of a calibrated profile held against the people.

Per fit target the people's mean ± sd beside the simulated one (a figure per task and a table with
the bar and the chance that an exactly right model passes it, `ceiling`), the held-out predictions
beside the people's outcomes with their t intervals, and the fit's losses, budget and seed as the
profile records them (``simulated.calibration``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from markupsafe import Markup
from matplotlib.figure import Figure

from analysis.calibration import ceiling
from analysis.calibration.compare import INTERVAL, cell, fit_targets, held_out, set_values
from analysis.sections import ReportSection, SectionTable

matplotlib.use("Agg")

REPORT_DRAWS = 2000  # per target: the probabilities' Monte-Carlo sd is at most 0.011
KIND_TITLES = {"teleop_return": "Teleoperation return (normalised)", "feedback_first": "Feedback rate, first episodes",
               "feedback_run": "Feedback rate, whole run", "episodes": "Episodes taught", "tlx": "NASA-TLX (0-10)",
               "teleop_agreement": "Teleoperation keys the perceived rule wants",
               "teleop_lag": "Lag of those keys (steps)"}


def target_figure(fits: pd.DataFrame, task: str) -> Figure:
    """People (black) and simulated (blue) mean ± sd of every target of ``task``, one panel per kind."""
    rows = fits[fits["task"] == task]
    kinds = [k for k in KIND_TITLES if (rows["target"].str.split("/").str[0] == k).any()]
    fig = Figure(figsize=(3.2 * len(kinds), 3.0), layout="constrained")
    axes = fig.subplots(1, len(kinds), squeeze=False)[0]
    for ax, kind in zip(axes, kinds, strict=True):
        sub = rows[rows["target"].str.split("/").str[0] == kind].reset_index(drop=True)
        x = np.arange(len(sub))
        ax.errorbar(x - 0.12, sub["mean_people"], yerr=sub["sd_people"].fillna(0), fmt="o", color="black",
                    ms=3, label="people")
        ax.errorbar(x + 0.12, sub["mean_sim"], yerr=sub["sd_sim"].fillna(0), fmt="s", color="tab:blue", ms=3,
                    label="simulated")
        labels = [t.split("/", 1)[1].replace("/", " ") for t in sub["target"]]
        ax.set_xticks(x, labels, rotation=90 if kind == "tlx" else 30, fontsize=6, ha="right")
        ax.set_title(KIND_TITLES[kind], fontsize=8)
    axes[0].legend(fontsize=6)
    fig.suptitle(f"{task}: people vs simulated, mean ± sd between sets", fontsize=9)
    return fig


def section(people: Any, simulated: Any, figure_dir: Path) -> tuple[ReportSection, list[dict[str, Any]]]:
    """The section and its figures (id, title, caption, svg, files) for the report."""
    from analysis.figures import inline_svg, save, svg_text

    fits = fit_targets(people, simulated)
    exact = ceiling.for_comparison(fits, set_values(people), draws=REPORT_DRAWS)
    p_exact = {(r.task, r.target): r.resampled for r in exact.itertuples()}
    held = held_out(people, simulated)
    calib = simulated.protocol.simulated.calibration
    sec = ReportSection("calibration", "Calibration: simulated participants against people", "after_methods")
    sec.paragraphs.append(
        f"The simulated participants of this study come from the profile {simulated.protocol.simulated.profile!r}. "
        "Its teachers were fitted to people on these targets only: teleoperation returns per space and how "
        "often its keys go the way a person would see as wanted (where steps were recorded), episodes "
        "taught and feedback rates per method, NASA-TLX ratings per subscale and condition. The outcomes of "
        "teaching (the policies' evaluations, learning curves, BC) were never fitted: beside the people's they "
        "are predictions. Simulated participants are a model, not people: agreement on a target says the model "
        "can reproduce it, not why people behave so.")
    if calib:
        settings = calib.get("settings", {})
        sec.paragraphs.append(
            f"Fit: {calib.get('optimiser', 'optimiser not recorded')}; budget {settings.get('budget')} trials per "
            f"study{_more_trials(calib, settings.get('budget'))}, seed {settings.get('seed')}, "
            f"{calib.get('seconds')} s; data {calib.get('data')}"
            + "".join(f"; {i.get('format')} import of {i.get('source')} (files sha256 {i.get('files_sha256')})"
                      for i in calib.get("imports", [])) + ".")
        sec.items.extend(f"loss of {name}: {loss}" for name, loss in calib.get("loss", {}).items())
    else:
        sec.paragraphs.append("The profile records no fit (it was not written by `study calibrate`).")
    fit_rows = fits.assign(people=[cell(r.mean_people, r.sd_people, int(r.n_people)) for r in fits.itertuples()],
                           simulated=[cell(r.mean_sim, r.sd_sim, int(r.n_sim) if r.n_sim == r.n_sim else 0)
                                      for r in fits.itertuples()],
                           bar=np.where(fits["passes"], "pass", "FAIL"),
                           exact=[p_exact.get((r.task, r.target), np.nan) for r in fits.itertuples()])
    probs = fit_rows["exact"].fillna(0.0).to_numpy()  # a target the simulated study lacks cannot pass
    low, high = ceiling.count_range(probs)
    sec.paragraphs.append(
        f"{int(fits['passes'].sum())} of {len(fits)} targets pass the bar. Both sides are small samples, so a model "
        "exactly right - its sets drawn from the people's own values - would also fail some: with these numbers of "
        f"people and simulated sets it is expected to pass {probs.sum():.1f} of {len(fits)} (90 % range {low}-{high}; "
        f"every one with probability {np.prod(probs):.1e}), estimated by simulation "
        f"({REPORT_DRAWS} draws per target, the people's values resampled; column 'Exact model passes'). Read the "
        "count against that, and a single target's pass or fail as weak evidence where that probability is low.")
    sec.tables.append(SectionTable(
        "calibration_targets", "Fit targets, whole runs: mean ± sd between sets (n sets). Bar: the simulated mean "
        "within one people's sd of theirs and the simulated sd within a factor of 2 (with each kind's sd floor).",
        fit_rows, {"task": "Task", "target": "Target", "people": "People", "simulated": "Simulated",
                   "z_mean": "z mean", "z_sd": "log2 sd ratio", "bar": "Bar", "exact": "Exact model passes"},
        {"z_mean": 2, "z_sd": 2, "exact": 2},
        group_by="task"))
    held_rows = held.assign(value=[cell(r.mean, r.sd, int(r.n)) + (f" [{r.low:.2f}, {r.high:.2f}]"
                                                                    if r.low == r.low else "")
                                   + (f" ({int(r.carried)} carried)" if r.carried else "")
                                   for r in held.itertuples()])
    wide = held_rows.pivot_table(index=["task", "measure"], columns="who", values="value", aggfunc="first")
    wide = wide.reindex(columns=["people", "simulated"]).fillna("not available").reset_index()
    sec.tables.append(SectionTable(
        "calibration_held_out", f"Held-out predictions (never fitted) beside the people's: normalised policy "
        f"evaluation, mean ± sd (n) [{INTERVAL}]; curves carry a stopped set's last evaluation forward.",
        wide, {"task": "Task", "measure": "Measure", "people": "People", "simulated": "Simulated"},
        group_by="task"))
    figures = []
    for task in sorted(set(fits["task"])):
        fig = target_figure(fits, task)
        files = save(fig, figure_dir, f"calibration_{task}", ("svg", "png"))
        figures.append({"id": f"calibration_{task}", "title": f"Calibration targets, {task}",
                        "caption": "People (black) and simulated participants (blue): mean ± sd between sets.",
                        "svg": Markup(inline_svg(svg_text(fig), f"calibration-{task}", f"Calibration targets, {task}")),
                        "files": [str(Path("figures") / p.name) for p in files]})
    return sec, figures


def _more_trials(calib: dict[str, Any], budget: Any) -> str:
    """Which studies ran more trials than the budget (the cheap ones), as a parenthesis; '' if none."""
    more = {name: n for name, n in calib.get("trials", {}).items() if n != budget}
    if not more:
        return ""
    return " (cheap studies more: " + ", ".join(f"{name} {n}" for name, n in more.items()) + ")"
