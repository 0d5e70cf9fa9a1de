"""From the store to reports/<study>/: the pipeline (`build_report`) and the HTML it renders.

Output::

    reports/<study>/index.html      one self-contained page (inline CSS and SVG; opens offline)
    reports/<study>/figures/        each figure as SVG, PDF and PNG
    reports/<study>/tables/         each table as CSV and as a small HTML page
    reports/<study>/cache/          the BC* / GAIL* cache (analysis.baselines)

The page is rendered by jinja2 with autoescape on: every value from the store or the protocol is
escaped; only the SVG that matplotlib wrote is marked safe. Numbers are formatted here, so a missing
value reads "–", never "nan". The Methods and Results paragraphs are written by
`analysis.report_text`.
"""

from __future__ import annotations

import inspect
import math
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any

import jinja2
import numpy as np
import pandas as pd
from markupsafe import Markup

from analysis import data_quality, metrics, paper_vs_data
from analysis import figures as fig
from analysis import stats as st
from analysis.fishing import figure_specs as fishing_figure_specs
from analysis.load import StudyData, load_study
from analysis.power import power_section
from analysis.report_text import MEASURE_NAMES, Cohort, methods_text, results_text
from analysis.sections import ReportSection
from study import design, software
from study.protocol import Protocol
from study.store import StoreError

if TYPE_CHECKING:
    from study.executors import Executor

TEMPLATES = Path(__file__).parent / "templates"
DASH = "–"
Progress = Callable[[str], None]
SECONDARY_TESTS = ("paired t", "repeated-measures ANOVA")
ANALYSIS_TITLES = {"across conditions": "Omnibus tests across conditions", "pairs of conditions": "Pairs of conditions",
                   "TIPS vs baselines": "TIPS vs BC* and GAIL* (in the performance family)",
                   "learning curves": "Learning speed (sign-flip test; mixed model exploratory)",
                   "teaching": "Feedback rate, TIPS vs D-COACH", "TLX subscales": "TLX subscales, TIPS vs D-COACH",
                   "order effects": "Order effects"}
NUMBER = re.compile(r"[-+]?\d+(\.\d+)?")
WRAP = {"Note", "Comparison", "Label shown to participants", "Order", "Test", "Status", "p from"}
BAND_TEXT = ("t interval of the mean with half an observation added at each end of a bounded range, "
             "clipped to the range: CartPole's normalised return and the feedback rate lie in [0, 1]")


# ------------------------------------------------------------------------------------ formatting


def fmt(x: Any, digits: int = 2) -> str:
    """A number with ``digits`` decimals; None / NaN / inf as "–"; text as it is."""
    if x is None:
        return DASH
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        return DASH if not math.isfinite(x) else f"{x:.{digits}f}"
    text = str(x)
    return DASH if text.lower() in ("nan", "none", "<na>", "") else text


def fmt_mean_sd(values: pd.Series, digits: int = 2) -> str:
    v = values.dropna()
    if not len(v):
        return DASH
    return f"{v.mean():.{digits}f} ({v.std(ddof=1):.{digits}f})" if len(v) > 1 else f"{v.mean():.{digits}f}"


@dataclass
class Table:
    """A table for the page and for tables/<id>.csv|html: display strings plus the raw frame."""

    id: str
    caption: str
    columns: list[str]
    rows: list[list[str]]
    data: pd.DataFrame
    note: str = ""
    row_header: bool = True  # the first cell of each row is its header (<th scope="row">)
    groups: list[tuple[int, str]] = field(default_factory=list)  # (row index, heading) of group rows

    @classmethod
    def from_frame(cls, id: str, caption: str, frame: pd.DataFrame, columns: dict[str, str] | None = None,
                   digits: dict[str, int] | None = None, note: str = "", group_by: str | None = None,
                   data: pd.DataFrame | None = None) -> Table:
        """Columns ``columns`` (source -> heading; all by default) formatted with ``digits`` (default 2)."""
        columns = columns or {c: c for c in frame.columns if c != group_by}
        digits = digits or {}
        rows, groups, last = [], [], object()
        for _, r in frame.iterrows():
            if group_by is not None and r[group_by] != last:
                last = r[group_by]
                groups.append((len(rows), fmt(fig.task_name(last) if group_by == "task" else last)))
            rows.append([fmt(r[c], digits.get(c, 2)) for c in columns])
        return cls(id, caption, list(columns.values()), rows, frame if data is None else data, note, groups=groups)

    def sections(self) -> list[tuple[str | None, list[list[str]]]]:
        """The rows split at the group headings: [(heading or None, rows), ...] (one <tbody> each)."""
        starts = [(0, None)] if not self.groups or self.groups[0][0] > 0 else []
        starts += [(k, g) for k, g in self.groups]
        bounds = [k for k, _ in starts] + [len(self.rows)]
        return [(g, self.rows[bounds[i]:bounds[i + 1]]) for i, (_, g) in enumerate(starts)]

    def column_classes(self) -> list[str]:
        """Per column: "num" (right-aligned) when every filled cell is a number, "wrap" for long text."""
        out = []
        for j, name in enumerate(self.columns):
            cells = [r[j] for r in self.rows if r[j] not in (DASH, "")]
            if cells and all(NUMBER.fullmatch(c) for c in cells):
                out.append("num")
            elif name in WRAP:
                out.append("wrap")
            else:
                out.append("")
        return out


@dataclass
class FigureBlock:
    id: str
    title: str
    caption: str
    alt: str
    svg: Markup
    files: list[str]


@dataclass
class Report:
    """What `build_report` made: the page, where everything went, and how long each phase took."""

    path: Path
    out_dir: Path
    timings: dict[str, float]
    notes: list[str]


# -------------------------------------------------------------------------------------- pipeline


def build_report(data_dir: Path | str, protocol: Protocol | None = None, out_dir: Path | str | None = None, *,
                 skip_baselines: bool = False, workers: int = 2, progress: Progress | None = None,
                 seed: int = 0, executor: Executor | None = None, people_dir: Path | str | None = None) -> Report:
    """Load, compute, test, draw and render; returns the page's path and the phases' timings (s).

    BC* and GAIL* are trained on ``executor`` when given (else on ``workers`` processes). ``people_dir``:
    an imported store of people; the report then holds the calibration section (this study's simulated
    participants against those people)."""
    say = progress or (lambda message: None)
    timings: dict[str, float] = {}
    clock = time.perf_counter()

    def phase(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[name] = timings.get(name, 0.0) + now - clock
        clock = now

    say(f"reading {Path(data_dir) / 'study.db'}")
    data = load_study(data_dir, protocol, include_steps=not skip_baselines)
    out = Path(out_dir) if out_dir is not None else Path("reports") / data.protocol.name
    phase("load")

    say("computing metrics")
    m = compute_metrics(data)
    phase("metrics")

    baselines, baseline_note = None, ""
    if skip_baselines:
        baseline_note = "BC* and GAIL* were left out (--skip-baselines)."
    else:
        baselines, baseline_note = run_baselines(data, out / "cache", workers, say, executor)
    if baseline_note:
        say(baseline_note)
    m["baselines"] = baselines
    m["performance"] = metrics.performance_long(m["summary"], baselines)
    phase("baselines")

    say("running the statistics")
    results = st.study_statistics(m["summary"], m["tlx"], m["curves"], m["performance"], data.protocol,
                                  seed=seed, baselines_planned=baselines is not None)
    phase("stats")

    say("drawing the figures")
    figures = make_figures(data, m, out / "figures", baseline_note)
    phase("figures")

    calibration = None
    if people_dir is not None:
        from analysis.calibration.section import section as calibration_section

        say(f"comparing with the people of {Path(people_dir) / 'study.db'}")
        people = load_study(people_dir, include_steps=True)  # steps: teleoperation's agreement, a fit target
        if not people.is_imported:
            raise StoreError(f"{Path(people_dir) / 'study.db'}: not an imported store of people (--people)")
        calibration = calibration_section(people, data, out / "figures")
        phase("calibration")

    say("writing the report")
    power = power_section(out, data.protocol)
    context = report_context(data, m, results, figures, baseline_note, seed=seed, sections=[power] if power else [],
                             calibration=calibration)
    path = render(context, out)
    phase("render")
    notes = [*data.warnings, baseline_note] if baseline_note else list(data.warnings)
    return Report(path=path, out_dir=out, timings=timings, notes=notes)


def write_paper_figures(data_dir: Path | str, protocol: Protocol | None, out_dir: Path | str | None,
                        formats: Sequence[str], progress: Progress | None = None) -> tuple[list[Path], list[str]]:
    """The paper figures only, in ``formats``; BC* and GAIL* from an earlier report in ``out_dir`` if any.

    Returns the files written and notes for the reader (warnings about the data, missing baselines).
    """
    say = progress or (lambda message: None)
    say(f"reading {Path(data_dir) / 'study.db'}")
    data = load_study(data_dir, protocol)
    out = Path(out_dir) if out_dir is not None else Path("reports") / data.protocol.name
    m = compute_metrics(data)
    cached = out / "tables" / "baselines.csv"
    baselines, note = None, ""
    if cached.exists():
        frame = pd.read_csv(cached)
        if len(frame) and {"participant", "method", "status", "normalised_return", "task"} <= set(frame.columns):
            baselines = frame
            say(f"BC* and GAIL* from {cached}")
    if baselines is None:
        note = "BC* and GAIL* are not shown: run `study analyze` (without --skip-baselines) first."
        say(note)
    m["performance"] = metrics.performance_long(m["summary"], baselines)
    blocks = make_figures(data, m, out / "figures", note, formats)
    return [out / path for block in blocks for path in block.files], list(data.warnings)


def compute_metrics(data: StudyData) -> dict[str, Any]:
    """The frames the report is made of (see analysis.metrics)."""
    episodes = metrics.episode_metrics(data)
    summary = metrics.condition_summary(data, episodes)
    tlx = metrics.tlx_scores(data)
    completeness, gaps = metrics.completeness(data)
    return {"episodes": episodes, "summary": summary, "tlx": tlx, "curves": metrics.learning_curves(episodes),
            "feedback": metrics.feedback_curves(episodes), "completeness": completeness, "gaps": gaps,
            "tlx_table": metrics.tlx_table(tlx, data.protocol)}


def run_baselines(data: StudyData, cache_dir: Path, workers: int, say: Progress,
                  executor: Executor | None = None) -> tuple[pd.DataFrame | None, str]:
    """BC* and GAIL* per participant from analysis.baselines; (frame, note)."""
    try:
        from analysis.baselines import compute_baselines
    except ImportError as exc:
        return None, f"BC* and GAIL* were left out: analysis.baselines could not be imported ({exc})."

    def progress(*args: Any, **kwargs: Any) -> None:
        say("baselines: " + " ".join([*map(str, args), *(f"{k}={v}" for k, v in kwargs.items())]))

    say(f"BC* and GAIL*: training or reading the cache in {cache_dir}")
    extra = {"data_dir": data.data_dir} if "data_dir" in inspect.signature(compute_baselines).parameters else {}
    if executor is not None:
        extra["executor"] = executor
    frame = compute_baselines(data.protocol, data.tables(), cache_dir, workers=workers, progress=progress, **extra)
    return frame, ""


def make_figures(data: StudyData, m: dict[str, Any], directory: Path, baseline_note: str = "",
                 formats: Sequence[str] = fig.FORMATS) -> list[FigureBlock]:
    """Draw and write the four figures (five with robot fishing); blocks with inline SVG, captions and alt text."""
    protocol = data.protocol
    k = protocol.episodes.evaluation_rollouts
    threshold = protocol.analysis.success_threshold
    ranges = "; ".join(f"{fig.task_name(t)} [{r[0]:g}, {r[1]:g}]" for t, r in task_ranges(protocol).items())
    padded = m["curves"].loc[m["curves"]["padded"], ["participant", "condition"]].drop_duplicates()
    perf_table = metrics.performance_table(m["performance"], protocol, m["summary"])
    specs = [
        ("performance", "Performance (analogue of Figure 5.1)",
         fig.performance_figure(m["performance"], protocol),
         f"Normalised return per task (0 = the minimum, 1 = the maximum of the task's return range: {ranges}). "
         "Teleoperation: mean over the participant's episodes; TIPS and D-COACH: the final policy's evaluation "
         f"(mean of {k} rollouts after the last episode; the performance table adds the mean of the last "
         f"{metrics.LAST_K} evaluations and the best one); BC* and GAIL*: trained on the successful teleoperation "
         f"episodes (normalised return at least {threshold:g}), the better of state- and action-space data. "
         "Bars: mean over participants; whiskers: ±1 SD; dots: participants. "
         + (baseline_note if baseline_note else ""),
         "Grouped bar chart of normalised return per task and method. " + _alt_means(perf_table)),
        ("learning_curves", "Learning curves (analogue of Figure 5.2)",
         fig.learning_curve_figure(m["curves"], protocol),
         "Normalised evaluation return of the TIPS and D-COACH policies after each episode: mean over participants "
         f"with its 95% confidence band ({BAND_TEXT}). Runs that stopped before the task's last episode are padded "
         f"with their last evaluation (carried forward): {len(padded)} run{'s' if len(padded) != 1 else ''} padded.",
         "Line chart per task of the normalised evaluation return of TIPS and D-COACH over episodes, with "
         "confidence bands. " + _alt_final(m["curves"], protocol)),
        ("feedback_rate", "Feedback rate over episodes",
         fig.feedback_figure(m["feedback"], protocol),
         "Share of the steps of each episode with feedback (a key held), per condition: mean over the participants "
         f"who ran the episode, with its 95% confidence band ({BAND_TEXT}); no padding.",
         "Line chart per task of the feedback rate over episodes for each condition."),
        ("tlx", "Workload (NASA-TLX)",
         fig.tlx_figure(m["tlx"], protocol),
         "Normalised NASA-TLX ratings (0-1, higher = more workload; Performance is rated from good to poor, i.e. "
         "Table 5.1's 1-Performance) per subscale and condition. Bars: mean over participants; whiskers: ±1 SD.",
         "Grouped bar chart per task of the six normalised NASA-TLX subscales for each condition."),
    ]
    specs += fishing_figure_specs(m["episodes"], protocol)  # only for a study with the fishing task
    blocks = []
    for stem, title, figure, caption, alt in specs:
        paths = fig.save(figure, directory, stem, formats)
        svg_path = next((p for p in paths if p.suffix == ".svg"), None)
        svg = svg_path.read_text() if svg_path is not None else fig.svg_text(figure)
        blocks.append(FigureBlock(stem, title, caption, alt, Markup(fig.inline_svg(svg, f"fig-{stem}", alt)),
                                  [f"figures/{p.name}" for p in paths]))
    return blocks


def task_ranges(protocol: Protocol) -> dict[str, tuple[float, float]]:
    """The return range used to normalise each task (with the group's overrides)."""
    out = {}
    for g in protocol.tasks:
        first = protocol.group_ids(protocol.tasks.index(g))[0]
        out.setdefault(g.task, tuple(protocol.make_task(first, g.task).return_range))
    return out


def _alt_means(table: pd.DataFrame) -> str:
    parts = []
    for task, g in table.groupby("task", sort=False):
        parts.append(f"{fig.task_name(task)}: " + ", ".join(f"{r.name} {fmt(r.mean)}" for r in g.itertuples()))
    return ("Means: " + "; ".join(parts) + ".") if parts else "No data."


def _alt_final(curves: pd.DataFrame, protocol: Protocol) -> str:
    if curves.empty:
        return "No data."
    names = metrics.series_names(protocol)
    last = curves[curves["episode"] == curves.groupby("task")["episode"].transform("max")]
    means = last.groupby(["task", "condition"], sort=False)["value"].mean()
    return "Mean at the last episode: " + "; ".join(
        f"{fig.task_name(t)} {names.get(c, c)} {fmt(v)}" for (t, c), v in means.items()) + "."


# ---------------------------------------------------------------------------------------- context


def report_context(data: StudyData, m: dict[str, Any], results: list[st.TestResult], figures: list[FigureBlock],
                   baseline_note: str, *, seed: int, sections: Sequence[ReportSection] = (),
                   calibration: tuple[ReportSection, list[dict[str, Any]]] | None = None) -> dict[str, Any]:
    """Everything the template shows, formatted."""
    protocol = data.protocol
    names = metrics.series_names(protocol)
    cohort = Cohort.of(data)
    tables = {t.id: t for t in [
        completeness_table(m["completeness"], protocol),
        conditions_table(protocol),
        plan_table(protocol),
        balance_table(protocol),
        balance_run_table(data),
        performance_table(m["performance"], protocol, m["summary"]),
        episodes_table(m["summary"], protocol),
        tlx_table(m["tlx_table"]),
        baselines_table(m["baselines"]),
        statistics_table(results),
        appendix_table(m["summary"], m["tlx"], protocol),
        curves_table(m["curves"], metrics.normalised_bounds(protocol)),
    ]}
    stats_groups = []
    for analysis in dict.fromkeys(r.analysis for r in results):
        sel = [r for r in results if r.analysis == analysis]
        slug = analysis.replace(" ", "-")
        main = [r for r in sel if r.test not in SECONDARY_TESTS]
        extra = [r for r in sel if r.test in SECONDARY_TESTS]
        stats_groups.append({
            "title": ANALYSIS_TITLES.get(analysis, analysis),
            "table": statistics_table(main, f"stats-{slug}", ANALYSIS_TITLES.get(analysis, analysis)),
            "secondary": statistics_table(extra, f"stats-{slug}-secondary", "secondary, parametric") if extra
            else None})
    extra = [section_context(sec) for sec in (data_quality.section(data, m), paper_vs_data.section(data, m),
                                                *sections)]
    if calibration is not None:
        extra.append(section_context(calibration[0], calibration[1]))
    tables.update({t.id: t for sec in extra for t in sec["tables"]})
    return {
        "extra_sections": extra,
        "protocol": protocol, "overview": overview(data), "warnings": data.warnings, "notes": data.notes,
        "gaps": m["gaps"], "tables": tables, "figures": {f.id: f for f in figures},
        "plan_warnings": design.plan_warnings(protocol), "baseline_note": baseline_note,
        "baseline_missing": baseline_gaps(m["baselines"]),
        "stats_groups": stats_groups, "methods": methods_text(protocol, seed, baseline_note, results, cohort),
        "results_text": results_text(results, m, protocol, names, cohort),
        "generated": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
    }


def section_context(section: ReportSection, figures: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """A section built outside this module (`analysis.sections`), with its tables as report tables."""
    tables = [Table.from_frame(t.id, t.caption, t.frame, t.columns, t.digits, t.note, t.group_by)
              for t in section.tables]
    inline = [Markup(fig.inline_svg(svg, f"{section.id}-{i}", alt)) for i, (svg, alt) in enumerate(section.figures)]
    return {"id": section.id, "title": section.title, "place": section.place, "paragraphs": section.paragraphs,
            "points": section.items, "tables": tables, "figures": figures or [], "inline_figures": inline}


def overview(data: StudyData) -> list[tuple[str, str]]:
    """(label, value) rows of the study overview."""
    p = data.protocol
    s = data.all_sessions
    versions = s.groupby(["code_version", "git_commit"], dropna=False).size()
    code = "; ".join(f"{v} (commit {fmt(c)[:12] + ('+dirty' if str(c).endswith('+dirty') else '')}, "
                     f"{n} session{'s' if n != 1 else ''})" for (v, c), n in versions.items())
    started, ended = s["started"].min(), s["ended"].dropna().max() if s["ended"].notna().any() else None
    people = data.attempts["simulated"].map({1: "simulated", 0: "people"}).value_counts()
    groups = ", ".join(f"{fig.task_name(g.task)} {g.size}" for g in p.tasks)
    return [
        ("Protocol", f"{p.name}: {p.description}" if p.description else p.name),
        ("Protocol hash", p.hash()),
        ("Data", str(data.data_dir)),
        ("Design", f"between-subject in task ({groups} participants planned), within-subject in condition "
                   f"({len(p.conditions)} conditions, {p.counterbalancing} counterbalancing), at most "
                   f"{p.episodes.max_per_condition} episodes per condition, {p.episodes.evaluation_rollouts} "
                   "evaluation rollouts per episode"),
        ("Participants with data", f"{len(data.attempts)} sets (participant, task) of {len(p.sets())}, from "
                                   f"{data.attempts['participant'].nunique()} of {len(p.participant_ids())} "
                                   "participants (" + ", ".join(f"{n} {k}" for k, n in people.items()) + " sets)"),
        ("Sessions", f"{len(s)}, from {fmt(started)[:19].replace('T', ' ')} to "
                     f"{fmt(ended)[:19].replace('T', ' ')} (UTC)"),
        ("Code version", code or DASH),
        ("Protocol versions used", "; ".join(f"{r.hash[:12]} ({r.sessions} sessions)"
                                             for r in data.protocol_versions.itertuples() if r.sessions) or DASH),
        ("Software", software_line(data.software)),
    ]


def software_line(records: list[dict[str, str]]) -> str:
    """Each distinct set of library versions the sessions recorded, with how many sessions ran with it."""
    if not records:
        return "not recorded (imported data, or sessions from before the platform recorded it)"
    return "; ".join(", ".join(f"{k} {v}" for k, v in record.items()) + f" ({n} session{'s' if n != 1 else ''})"
                     for record, n in software.distinct(records))


def completeness_table(frame: pd.DataFrame, protocol: Protocol) -> Table:
    cols = {"participant": "Participant", "task": "Task", "attempt": "Attempt"} | {
        c: c for c in metrics.condition_order(protocol)} | {"tlx": "NASA-TLX"}
    return Table.from_frame("completeness", "Data per participant: episodes stored of the most allowed, and "
                            "whether the condition was finished; NASA-TLX questionnaires answered.", frame, cols)


def conditions_table(protocol: Protocol) -> Table:
    frame = pd.DataFrame([{"id": c.id, "name": metrics.series_names(protocol)[c.id], "method": c.method,
                           "space": c.space, "label": c.label}
                          for c in map(protocol.condition, metrics.condition_order(protocol))])
    return Table.from_frame("conditions", "The conditions and what participants were told they do.", frame,
                            {"id": "Condition", "name": "Shown as", "method": "Method", "space": "Space",
                             "label": "Label shown to participants"})


def plan_table(protocol: Protocol) -> Table:
    frame = pd.DataFrame(design.plan_table(protocol))
    return Table.from_frame("plan", f"Counterbalancing plan ({protocol.counterbalancing}): each participant's "
                            "task, sequence, condition order and seed.", frame,
                            {"participant": "Participant", "task": "Task", "sequence": "Sequence", "order": "Order",
                             "seed": "Seed"})


def balance_table(protocol: Protocol) -> Table:
    rows = []
    for task in metrics.task_order(protocol):
        b = design.balance(protocol, task)
        for k, counts in enumerate(b["positions"]):
            rows.append({"task": task, "position": k + 1, **counts})
    frame = pd.DataFrame(rows)
    cols = {"position": "Position"} | {c: c for c in metrics.condition_order(protocol)}
    return Table.from_frame("balance", "Balance of the planned orders: how many participants of each task do "
                            "each condition at each position (equal counts = balanced).", frame, cols,
                            group_by="task")


def balance_run_table(data: StudyData) -> Table:
    """How many participants with data did each condition at each position (the realised balance)."""
    protocol = data.protocol
    cond = data.conditions
    rows = []
    for task in metrics.task_order(protocol):
        sub = cond[cond["task"] == task]
        for k in range(len(protocol.conditions)):
            at = sub[sub["position"] == k]
            rows.append({"task": task, "position": k + 1,
                         **{c.id: int((at["condition"] == c.id).sum()) for c in protocol.conditions}})
    cols = {"position": "Position"} | {c: c for c in metrics.condition_order(protocol)}
    return Table.from_frame("balance_run", "Balance of the orders actually run: participants with data for each "
                            "condition at each position (a missing participant or condition unbalances it).",
                            pd.DataFrame(rows), cols, group_by="task")


def performance_table(perf: pd.DataFrame, protocol: Protocol, summary: pd.DataFrame | None = None) -> Table:
    """Per task and method the default performance; below each learning method two sensitivity rows (the mean
    of its last evaluations, its best evaluation). The CSV keeps one row per task and series, the
    sensitivity figures in added columns."""
    frame = metrics.performance_table(perf, protocol, summary)
    shown = []
    for r in frame.to_dict("records"):
        shown.append(r | {"label": f"{r['name']}: {r['measure']}"})
        for key, what in (("last_k", f"mean of the last {metrics.LAST_K} evaluations"), ("best", "best evaluation")):
            if pd.notna(r[f"{key}_mean"]):
                shown.append({"task": r["task"], "label": f"{r['name']}: {what} (sensitivity)", "n": r["n"],
                              "mean": r[f"{key}_mean"], "sd": r[f"{key}_sd"], "median": np.nan, "min": np.nan,
                              "max": np.nan})
    display = pd.DataFrame(shown, columns=["task", "label", "n", "mean", "sd", "median", "min", "max"])
    return Table.from_frame("performance", "Normalised performance per task and method: teleoperation = mean "
                            "over episodes, TIPS / D-COACH = final policy's evaluation, BC* / GAIL* = the better of "
                            "the two trained agents. Sensitivity rows: the same learners measured by the mean of "
                            f"their last {metrics.LAST_K} evaluations and by their best evaluation (not tested).",
                            display, {"label": "Method (measure)", "n": "N", "mean": "Mean", "sd": "SD",
                                      "median": "Median", "min": "Min", "max": "Max"}, group_by="task", data=frame)


def episodes_table(summary: pd.DataFrame, protocol: Protocol) -> Table:
    names = metrics.series_names(protocol)
    rows = []
    for task in metrics.task_order(protocol):
        sub = summary[summary["task"] == task]
        for c in metrics.series_order(protocol, sub["condition"].unique()):
            g = sub[sub["condition"] == c]
            rows.append({"task": task, "name": names.get(c, c), "n": len(g),
                         "episodes": fmt_mean_sd(g["episodes_used"].astype(float), 1),
                         "feedback": fmt_mean_sd(g["feedback_rate"]),
                         "stopped": int((g["stop_reason"] == "participant").sum()),
                         "return": fmt_mean_sd(g["mean_normalised"])})
    frame = pd.DataFrame(rows, columns=["task", "name", "n", "episodes", "feedback", "stopped", "return"])
    return Table.from_frame("episodes", "Episodes used, feedback rate and normalised return while teaching or "
                            "teleoperating: mean (SD) over participants; 'stopped' counts participants who ended "
                            "the condition before the most allowed episodes.", frame,
                            {"name": "Condition", "n": "N", "episodes": "Episodes", "feedback": "Feedback rate",
                             "stopped": "Stopped early", "return": "Return during episodes"}, group_by="task",
                            data=summary)


def tlx_table(frame: pd.DataFrame) -> Table:
    cols = {"name": "Condition", "n": "N"} | {k: v for k, v in metrics.SUBSCALE_TITLES.items()} | {
        "raw_tlx": "Raw TLX (0-100)"}
    if frame["weighted_tlx"].notna().any():
        cols["weighted_tlx"] = "Weighted TLX (0-100)"
    return Table.from_frame("table_5_1", "Analogue of Table 5.1: mean normalised NASA-TLX ratings (0-1; smaller = "
                            "less workload; 1-Performance = the Performance rating, stored from good to poor), and "
                            "the raw TLX (100 x the mean of the six).", frame, cols,
                            digits={"raw_tlx": 1, "weighted_tlx": 1}, group_by="task")


def baselines_table(baselines: pd.DataFrame | None) -> Table:
    cols = {"participant": "Participant", "task": "Task", "method": "Method", "status": "Status",
            "source_space": "Data used", "normalised_return": "Normalised return",
            "return_state": "Return (state data)", "return_action": "Return (action data)",
            "n_episodes_state": "Episodes (state)",
            "n_episodes_action": "Episodes (action)", "n_samples": "Samples", "seconds": "Seconds"}
    if baselines is None or baselines.empty:
        frame = pd.DataFrame(columns=list(cols))
    else:
        frame = baselines.reindex(columns=list(cols)).assign(
            method=lambda f: f["method"].map(metrics.METHOD_NAMES).fillna(f["method"]))
    return Table.from_frame("baselines", "BC* and GAIL* per participant, trained on the successful teleoperation "
                            "episodes; status says why a participant has none.", frame, cols,
                            digits={"seconds": 0, "return_state": 1, "return_action": 1},
                            data=baselines if baselines is not None else frame)


def baseline_gaps(baselines: pd.DataFrame | None) -> list[str]:
    if baselines is None or baselines.empty:
        return []
    bad = baselines[baselines["status"] != "ok"]
    return [f"participant {r.participant} ({fig.task_name(r.task)}), {metrics.METHOD_NAMES.get(r.method, r.method)}:"
            f" {r.status}" for r in bad.itertuples()]


def smallest_p_text(r: st.TestResult) -> str:
    """The smallest p the test could give with its N, and after Holm over its family: ".125 (Holm 1.000)"."""
    if r.p_min is None or r.p_min <= 0:
        return DASH
    text = st.format_number(r.p_min, bounded=True, digits=3) if r.p_min >= 0.001 else "< .001"
    if r.family_size and r.family_size > 1 and r.p_adj_min is not None:
        text += " (Holm " + (st.format_number(r.p_adj_min, bounded=True, digits=3) if r.p_adj_min >= 0.001
                             else "< .001") + ")"
    return text


def statistics_table(results: Sequence[st.TestResult], id: str = "statistics", analysis: str = "") -> Table:
    rows, groups, last = [], [], None
    for r in results:
        if r.task != last:
            groups.append((len(rows), fig.task_name(r.task)))
            last = r.task
        rows.append([MEASURE_NAMES.get(r.measure, r.measure), r.test + (" (exploratory)" if r.exploratory else ""),
                     r.comparison, str(r.n), r.statistic_text() or DASH,
                     st.format_p(r.p) if r.p is not None else DASH,
                     st.format_p(r.p_adj) if r.p_adj is not None and r.adjustment.startswith("Holm") else DASH,
                     r.method or DASH, smallest_p_text(r), r.effect_text() or DASH, r.estimate_text() or DASH,
                     r.note or ""])
    caption = ("All tests, per task" if not analysis else f"Tests: {analysis}") + (
        ". p from: how the p value was obtained (exact: every relabelling under the null hypothesis counted). "
        "p (Holm): adjusted within its family (one task, one measure, one kind of pairwise test), which holds "
        "every planned test; one that could not be computed is counted with p = 1. Smallest p: the smallest p the "
        "test can give with its N (and after Holm's correction over its family): a p above .05 there is no "
        "evidence either way. Effect: Kendall's W (Friedman), partial eta squared (ANOVA), rank-biserial r "
        "(Wilcoxon's T; positive = the first is higher), Cohen's d_z (t), b (mixed model). Last column: for pairs "
        "the mean difference (first minus second) and its 95% t interval; for learning speed the mean difference "
        "of the per-participant slopes; for the ANOVA the 95% CI of the population partial eta squared "
        "(noncentral F); Kendall's W has none (no method kept 95% coverage at N = 4-8). Exploratory rows (mixed "
        "models: Wald tests with too few participants for their reference distribution) are shown, not "
        "interpreted.")
    return Table(id, caption, ["Measure", "Test", "Comparison", "N", "Statistic", "p", "p (Holm)", "p from",
                               "Smallest p", "Effect", "Mean diff. [95% CI]", "Note"], rows, st.results_frame(results),
                 groups=groups)


def appendix_table(summary: pd.DataFrame, tlx: pd.DataFrame, protocol: Protocol) -> Table:
    names = metrics.series_names(protocol)
    frame = summary.merge(tlx[["participant", "task", "condition", "raw_tlx"]],
                          on=["participant", "task", "condition"], how="left")
    frame = frame.sort_values(["participant", "task", "position"]).reset_index(drop=True)
    frame = frame.assign(name=frame["condition"].map(names),
                         who=[f"participant {p} ({fig.task_name(t)})"
                              for p, t in zip(frame["participant"], frame["task"], strict=True)])
    cols = {"name": "Condition", "position": "Position", "episodes_used": "Episodes", "mean_return": "Mean return",
            "mean_normalised": "Mean normalised", "final_eval_normalised": "Final policy (normalised)",
            "feedback_rate": "Feedback rate", "successful_episodes": "Successful episodes", "raw_tlx": "Raw TLX",
            "stop_reason": "Ended by"}
    return Table.from_frame("participants", "Per participant and condition (in the order done).", frame, cols,
                            digits={"mean_return": 1, "raw_tlx": 1}, group_by="who", data=frame)


def curves_table(curves: pd.DataFrame, bounds: dict[str, tuple[float, float]]) -> Table:
    band = metrics.curve_band(curves, ["task", "condition", "episode"], bounds)
    if len(curves):
        padded = curves.groupby(["task", "condition", "episode"])["padded"].sum().rename("padded").reset_index()
        band = band.merge(padded, on=["task", "condition", "episode"], how="left")
    return Table.from_frame("learning_curves", "Learning curves: mean normalised evaluation return per episode "
                            f"with its 95% CI ({BAND_TEXT}) and how many runs were padded.", band, data=band)


# ---------------------------------------------------------------------------------------- render


def environment() -> jinja2.Environment:
    """The jinja2 environment of the report: autoescape on, undefined names are errors."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=True,
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    env.globals["task_name"] = fig.task_name
    return env


def render(context: dict[str, Any], out: Path) -> Path:
    """Write index.html and tables/*.csv|html under ``out``; the page's path."""
    out.mkdir(parents=True, exist_ok=True)
    env = environment()
    tables_dir = out / "tables"
    tables_dir.mkdir(exist_ok=True)
    page = env.get_template("table.html.j2")
    for table in context["tables"].values():
        table.data.to_csv(tables_dir / f"{table.id}.csv", index=False)
        (tables_dir / f"{table.id}.html").write_text(page.render(table=table, protocol=context["protocol"]),
                                                     encoding="utf-8")
    path = out / "index.html"
    path.write_text(env.get_template("report.html.j2").render(**context), encoding="utf-8")
    return path
