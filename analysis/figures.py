"""The paper's figures, in one style fit for a two-column paper (3.5 in wide, 7-8 pt text).

Colours are the Okabe-Ito palette (safe for colour-blind readers), one colour and marker per method
everywhere (`COLOURS`, `MARKERS`). Figures are built on `matplotlib.figure.Figure` (the Agg backend,
no pyplot state), returned to the caller, and written as SVG, PDF and PNG by `save`; `inline_svg`
gives the SVG text for an HTML page, with ids made unique per figure and the alt text as its title.
"""

from __future__ import annotations

import functools
import io
import re
from collections.abc import Iterable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from analysis.metrics import (  # noqa: E402
    FEEDBACK_BOUNDS,
    SUBSCALE_TITLES,
    curve_band,
    normalised_bounds,
    series_method,
    series_names,
    series_order,
    task_order,
)
from study.protocol import Protocol  # noqa: E402

WIDTH = 3.5  # inches: one column of a two-column paper
COLOURS = {"teleop_action": "#E69F00", "teleop_state": "#56B4E9", "bc": "#009E73", "gail": "#CC79A7",
           "dcoach": "#D55E00", "tips": "#0072B2"}
MARKERS = {"teleop_action": "s", "teleop_state": "D", "bc": "^", "gail": "v", "dcoach": "o", "tips": "o"}
TASK_NAMES = {"cartpole": "CartPole", "reacher": "Reacher", "lunarlander": "LunarLander"}
SHORT_SUBSCALES = {"mental": "Mental", "physical": "Physical", "temporal": "Temporal", "performance": "1-Perf.",
                   "effort": "Effort", "frustration": "Frustration"}
FORMATS = ("svg", "pdf", "png")


def parse_formats(text: str) -> list[str] | None:
    """'pdf,png,svg' -> ['pdf', 'png', 'svg']; None if any is not one of `FORMATS`."""
    formats = [f.strip().lower().lstrip(".") for f in text.split(",") if f.strip()]
    if not formats or any(f not in FORMATS for f in formats):
        return None
    return list(dict.fromkeys(formats))
STYLE = {
    "font.family": "DejaVu Sans", "font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8,
    "xtick.labelsize": 7, "ytick.labelsize": 7, "legend.fontsize": 7, "legend.frameon": False,
    "axes.spines.top": False, "axes.spines.right": False, "axes.linewidth": 0.6, "lines.linewidth": 1.2,
    "xtick.major.width": 0.6, "ytick.major.width": 0.6, "xtick.major.size": 2.5, "ytick.major.size": 2.5,
    "errorbar.capsize": 1.5, "svg.fonttype": "none", "svg.hashsalt": "tips-study", "pdf.fonttype": 42,
    "savefig.dpi": 300, "figure.dpi": 100,
}


def task_name(task: str) -> str:
    return TASK_NAMES.get(task, task)


def colour(method: str) -> str:
    return COLOURS.get(method, "#555555")


def _figure(height: float) -> Figure:
    return Figure(figsize=(WIDTH, height), layout="constrained")


def _styled(fn):
    """Run a figure builder under `STYLE` (artists pick up rcParams when they are created)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context(STYLE):
            return fn(*args, **kwargs)
    return wrapper


def _empty(ax, text: str = "no data") -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="#777777")
    ax.set_xticks([])
    ax.set_yticks([])


@_styled
def performance_figure(perf: pd.DataFrame, protocol: Protocol) -> Figure:
    """Figure 5.1: per task, normalised return of every condition and baseline: bars = mean over
    participants, whiskers = +-1 SD, dots = participants."""
    names, method = series_names(protocol), series_method(protocol)
    tasks = task_order(protocol)
    series = series_order(protocol, perf["series"].unique())
    fig = _figure(2.3)
    ax = fig.add_subplot()
    width = 0.8 / max(len(series), 1)
    for j, s in enumerate(series):
        xs, means, sds = [], [], []
        for i, task in enumerate(tasks):
            v = perf.loc[(perf["task"] == task) & (perf["series"] == s), "value"].to_numpy(float)
            if not len(v):
                continue
            x = i - 0.4 + width * (j + 0.5)
            xs.append(x)
            means.append(v.mean())
            sds.append(v.std(ddof=1) if len(v) > 1 else 0.0)
            offsets = np.linspace(-0.28, 0.28, len(v)) * width if len(v) > 1 else np.zeros(1)
            ax.scatter(x + offsets, np.sort(v), s=4, color="black", linewidths=0, zorder=3, alpha=0.75)
        c = colour(method.get(s, s))
        ax.bar(xs, means, width * 0.92, color=c, label=names.get(s, s), zorder=2)
        ax.errorbar(xs, means, yerr=sds, fmt="none", ecolor="#333333", elinewidth=0.7, zorder=3)
    ax.axhline(0, color="#999999", linewidth=0.5, zorder=1)
    ax.axhline(1, color="#999999", linewidth=0.5, linestyle=":", zorder=1)
    ax.set_xticks(range(len(tasks)), [task_name(t) for t in tasks])
    ax.set_xlim(-0.5, len(tasks) - 0.5)
    ax.set_ylabel("Normalised return")
    if series:
        ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, handlelength=1.0, columnspacing=1.0)
    else:
        _empty(ax)
    return fig


def _band(ax, band: pd.DataFrame, c: str, label: str, marker: str) -> None:
    ax.plot(band["episode"], band["mean"], color=c, label=label, marker=marker, markersize=2.2)
    ok = band.dropna(subset=["low", "high"])
    ax.fill_between(ok["episode"], ok["low"], ok["high"], color=c, alpha=0.2, linewidth=0)


def _legend_entries(axes) -> tuple[list, list]:
    """Handles and labels of every axis, each label once, in drawing order."""
    entries: dict[str, object] = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, h)
    return list(entries.values()), list(entries)


def _episode_axes(fig: Figure, tasks: Sequence[str]) -> list:
    axes = fig.subplots(len(tasks), 1, squeeze=False)[:, 0]
    for ax, task in zip(axes, tasks, strict=True):
        ax.set_title(task_name(task), loc="left", pad=2)
    axes[-1].set_xlabel("Episode")
    return list(axes)


def _episode_band_figure(data: pd.DataFrame, protocol: Protocol, ylabel: str, ncol: int | None,
                         bounds: dict[str, tuple[float, float]],
                         ylim: tuple[float, float] | None = None) -> tuple[Figure, list]:
    """One panel per task: per condition the mean over participants by episode with its 95 % CI band, the
    band within the task's ``bounds`` (`analysis.metrics.curve_band`)."""
    names, method = series_names(protocol), series_method(protocol)
    tasks = task_order(protocol)
    fig = _figure(0.45 + 1.15 * len(tasks))
    axes = _episode_axes(fig, tasks)
    for ax, task in zip(axes, tasks, strict=True):
        sub = data[data["task"] == task]
        if sub.empty:
            _empty(ax)
            continue
        for cond in series_order(protocol, sub["condition"].unique()):
            m = method.get(cond, cond)
            band = curve_band(sub[sub["condition"] == cond], ["episode"], bounds.get(task))
            _band(ax, band, colour(m), names.get(cond, cond), MARKERS.get(m, "o"))
        ax.set_ylabel(ylabel)
        if ylim is not None:
            ax.set_ylim(*ylim)
        ax.xaxis.get_major_locator().set_params(integer=True)
    handles, labels = _legend_entries(axes)
    if handles:
        fig.legend(handles, labels, loc="outside upper center", ncol=ncol or len(labels), handlelength=1.5)
    return fig, axes


@_styled
def learning_curve_figure(curves: pd.DataFrame, protocol: Protocol) -> Figure:
    """Figure 5.2: evaluation return of TIPS and D-COACH over episodes, mean over participants with a 95 %
    CI band; runs that stopped early are padded with their last evaluation (carried forward)."""
    fig, _ = _episode_band_figure(curves, protocol, "Norm. return", ncol=None, bounds=normalised_bounds(protocol))
    padded = curves.loc[curves["padded"], ["participant", "condition"]].drop_duplicates()
    if len(padded):
        fig.supxlabel(f"{len(padded)} run{'s' if len(padded) != 1 else ''} stopped early: last evaluation carried "
                      "forward", fontsize=6, color="#555555")
    return fig


@_styled
def feedback_figure(feedback: pd.DataFrame, protocol: Protocol) -> Figure:
    """Feedback rate (share of steps with feedback) over episodes, per condition: mean over the
    participants who ran the episode, with a 95 % CI band (no padding)."""
    fig, _ = _episode_band_figure(feedback, protocol, "Feedback rate", ncol=2, ylim=(0, 1.02),
                                  bounds=dict.fromkeys(task_order(protocol), FEEDBACK_BOUNDS))
    return fig


@_styled
def tlx_figure(tlx: pd.DataFrame, protocol: Protocol) -> Figure:
    """NASA-TLX by subscale and condition, per task: bars = mean normalised rating (higher = more workload;
    Performance as 1-Performance), whiskers = +-1 SD."""
    names, method = series_names(protocol), series_method(protocol)
    tasks = task_order(protocol)
    subscales = list(SUBSCALE_TITLES)
    fig = _figure(0.55 + 1.2 * len(tasks))
    axes = fig.subplots(len(tasks), 1, squeeze=False)[:, 0]
    conds = series_order(protocol, tlx["condition"].unique())
    width = 0.8 / max(len(conds), 1)
    for ax, task in zip(axes, tasks, strict=True):
        ax.set_title(task_name(task), loc="left", pad=2)
        sub = tlx[tlx["task"] == task]
        if sub.empty:
            _empty(ax)
            continue
        for j, cond in enumerate(conds):
            g = sub[sub["condition"] == cond]
            if g.empty:
                continue
            x = np.arange(len(subscales)) - 0.4 + width * (j + 0.5)
            means = g[subscales].mean().to_numpy()
            sds = g[subscales].std(ddof=1).fillna(0).to_numpy() if len(g) > 1 else np.zeros(len(subscales))
            ax.bar(x, means, width * 0.92, color=colour(method.get(cond, cond)), label=names.get(cond, cond))
            ax.errorbar(x, means, yerr=sds, fmt="none", ecolor="#333333", elinewidth=0.6)
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("Rating (0-1)")
        ax.set_xticks(range(len(subscales)), [SHORT_SUBSCALES.get(s, s) for s in subscales])
    handles, labels = _legend_entries(axes)
    if handles:
        fig.legend(handles, labels, loc="outside upper center", ncol=2, handlelength=1.0)
    return fig


# ------------------------------------------------------------------------------------------- output


def save(fig: Figure, directory: Path, stem: str, formats: Iterable[str] = FORMATS) -> list[Path]:
    """Write ``fig`` as ``directory/stem.<format>`` for each format; the paths written. The layout is
    computed once, for the first format, and kept for the others (it is the slowest part of saving)."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    engine = fig.get_layout_engine()
    try:
        with matplotlib.rc_context(STYLE):
            for fmt in formats:
                path = directory / f"{stem}.{fmt}"
                metadata = {"Date": None} if fmt in ("svg", "pdf") else {}
                fig.savefig(path, format=fmt, metadata=metadata | ({"Creator": None} if fmt == "pdf" else {}))
                paths.append(path)
                fig.set_layout_engine("none")
    finally:
        fig.set_layout_engine(engine)
    return paths


def svg_text(fig: Figure) -> str:
    """The figure as SVG text."""
    buffer = io.StringIO()
    with matplotlib.rc_context(STYLE):
        fig.savefig(buffer, format="svg", metadata={"Date": None})
    return buffer.getvalue()


def inline_svg(svg: str, prefix: str, alt: str) -> str:
    """SVG text ready to sit inside HTML: no XML prolog, ids prefixed (several figures share one page),
    ``role="img"`` with ``alt`` as its accessible name (an escaped <title>)."""
    from markupsafe import escape

    svg = svg[svg.index("<svg"):]
    svg = re.sub(r'id="([^"]+)"', rf'id="{prefix}-\1"', svg)
    svg = re.sub(r"url\(#([^)]+)\)", rf"url(#{prefix}-\1)", svg)
    svg = re.sub(r'xlink:href="#([^"]+)"', rf'xlink:href="#{prefix}-\1"', svg)
    svg = re.sub(r'href="#([^"]+)"', lambda m: m.group(0) if m.group(1).startswith(prefix) else
                 f'href="#{prefix}-{m.group(1)}"', svg)
    title = f'<title id="{prefix}-title">{escape(alt)}</title>'
    svg = re.sub(r"<svg\b([^>]*)>", lambda m: f'<svg{m.group(1)} role="img" aria-labelledby="{prefix}-title">'
                 + title, svg, count=1)
    return svg


@_styled
def power_figure(table: pd.DataFrame, title: str) -> Figure:
    """Power against N for one test (``table``: `analysis.power.power_table` rows of that test): one
    panel per task, one line per comparison, whiskers = the Clopper-Pearson interval; the dotted line
    is 0.8, the dashed one alpha."""
    tasks = list(dict.fromkeys(table["task"]))
    fig = _figure(1.6 * max(len(tasks), 1) + 0.4)
    axes = fig.subplots(max(len(tasks), 1), 1, squeeze=False, sharex=True)[:, 0]
    for ax, task in zip(axes, tasks, strict=False):
        rows = table[table["task"] == task]
        for comparison, g in rows.groupby("comparison", sort=False):
            g = g.sort_values("n")
            ax.errorbar(g["n"], g["power"], yerr=[g["power"] - g["ci_low"], g["ci_high"] - g["power"]],
                        marker="o", markersize=2.5, label=str(comparison))
        design = rows["design_n"].dropna()
        if len(design):
            ax.axvline(float(design.iloc[0]), color="#999999", linewidth=0.6, linestyle="-.")
        ax.axhline(0.8, color="#999999", linewidth=0.5, linestyle=":")
        ax.axhline(float(rows["alpha"].iloc[0]), color="#999999", linewidth=0.5, linestyle="--")
        ax.set_ylim(-0.02, 1.02)
        ax.set_ylabel(f"{task_name(task)}\npower")
        if rows["comparison"].nunique() > 1:
            ax.legend(loc="upper left", fontsize=6, handlelength=1.0)
    axes[-1].set_xlabel("Sets per task (N)")
    axes[0].set_title(title)
    return fig
