"""Power by simulation: how often a study of N sets per task finds what each of the report's tests tests.

The pool. The protocol's simulated participants (its ``simulated`` profile: the calibrated one once
the protocol carries it) are run once for a pool of M sets per task, with a protocol derived from the
study's (`pool_protocol_text`: the same conditions, tasks, overrides, episodes and seed, each task
group holding M participants) in a data directory of its own. A simulated study of size N takes N
sets of each task from the pool without replacement, with the design's condition orders: set i of
the study has order i mod S of the S orders of the counterbalancing (random or fixed orders: any set),
so every study is counterbalanced as the real one would be. Then `analysis.stats.study_statistics`
runs on it, exactly as `study analyze --skip-baselines` would (BC* and GAIL* are not trained, so the
TIPS vs baselines tests are not in the power table; nor are the mixed models, whose p values the
report labels exploratory, not valid with this few participants), and for each test the share of
studies with an adjusted p below alpha is its power. A test that cannot be computed in a study counts
as not significant there.

What the pool does to the estimate. Studies drawn from one pool share sets (two studies of N share
N^2 / M sets of M on average), so they are not independent draws of the population of simulated
people: the Clopper-Pearson interval over the studies is the Monte-Carlo error of the power *of this
pool*, and the pool's own sampling error (about that of one study of M sets) is not in it. The pool
holds `POOL_FACTOR` times the largest N (rounded up to whole rounds of the orders). ``fresh``: every
study gets sets of its own (a pool of studies x sum(N) sets per task, drawn in disjoint blocks), so
the studies are independent and the interval is the whole error; it simulates that many sets.

Resumable: the pool is a study store (`study.simulation.simulate` resumes it set by set), and the
results of each chunk of studies are written to ``<out>/cache/power/`` as the chunk finishes, so a
killed run redoes at most the chunks that were running.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
import yaml
from scipy.stats import binomtest

from analysis import metrics
from analysis.load import load_study
from analysis.sections import ReportSection, SectionTable
from analysis.stats import study_statistics
from study.design import condition_sequences
from study.errors import UsageError
from study.protocol import Protocol, parse_protocol
from tips.seeding import stable_hash

if TYPE_CHECKING:
    from study.executors import Executor

POOL_FACTOR = 2
CHUNK = 25  # studies per job
CI_METHOD = "Clopper-Pearson (exact binomial) 95% interval over the simulated studies"
KEY = ["task", "analysis", "measure", "test", "comparison"]
Progress = Callable[[str], None]


@dataclass(frozen=True)
class PowerPlan:
    """What `study power` computes: studies of each size in ``ns`` per task, from a pool of ``pool_size``
    sets per task (``fresh``: disjoint sets for every study)."""

    protocol: Protocol
    ns: tuple[int, ...]
    studies: int
    alpha: float
    fresh: bool
    pool_size: int
    orders: dict[str, int]  # per task: how many condition orders the design cycles through (1: any)


def order_count(protocol: Protocol, group: int) -> int:
    """The number of condition orders a study cycles through (set i gets order i mod this); 1 where the
    orders are random or fixed (any set stands for any)."""
    if protocol.counterbalancing in ("random", "fixed"):
        return 1
    return len(condition_sequences(protocol.counterbalancing, len(protocol.conditions),
                                   len(protocol.group_ids(group)), protocol.seed))


def plan_power(protocol: Protocol, ns: Sequence[int], studies: int, alpha: float, fresh: bool) -> PowerPlan:
    """Check the request and size the pool; UsageError naming what is wrong."""
    if protocol.counterbalancing == "recorded":
        raise UsageError(f"study power: protocol {protocol.name!r} records imported orders (counterbalancing "
                         "'recorded'); simulate with a protocol that counterbalances")
    tasks = [g.task for g in protocol.tasks]
    repeated = sorted({t for t in tasks if tasks.count(t) > 1})
    if repeated:
        raise UsageError(f"study power: the protocol has several groups of {', '.join(repeated)}; power is "
                         "computed per task, for protocols with one group per task")
    if not ns or min(ns) < 2:
        raise UsageError(f"--n {','.join(map(str, ns))}: expected sizes of at least 2, e.g. 4,6,8,12,16")
    if studies < 1:
        raise UsageError("--studies: expected at least 1")
    if not 0 < alpha < 1:
        raise UsageError(f"--alpha {alpha}: expected a level between 0 and 1, e.g. 0.05")
    orders = {g.task: order_count(protocol, i) for i, g in enumerate(protocol.tasks)}
    s = max(orders.values())
    if fresh:
        size = s * studies * sum(math.ceil(n / s) for n in ns)
    else:
        size = s * math.ceil(POOL_FACTOR * max(ns) / s)
    return PowerPlan(protocol, tuple(sorted(set(ns))), studies, alpha, fresh, size, orders)


def pool_protocol_text(protocol: Protocol, size: int) -> str:
    """The pool's protocol: the study's, with ``size`` participants in every task group (new ids, one
    task each) and its own name."""
    data = yaml.safe_load(protocol.source_text)
    data["name"] = f"{protocol.name}-power-pool"
    data.pop("data_dir", None)
    for group in data["tasks"]:
        group["participants"] = size
    return yaml.safe_dump(data, sort_keys=False)


def draw_studies(plan: PowerPlan, pool: dict[str, list[tuple[int, int]]], n: int) -> list[dict[str, list[int]]]:
    """``plan.studies`` studies of size ``n``: per task, the participant ids of the pool's sets (``pool``:
    per task, (participant, order index) in id order). Seeded by the protocol's seed, the task and n."""
    out: list[dict[str, list[int]]] = [{} for _ in range(plan.studies)]
    for task, sets in pool.items():
        s = plan.orders[task]
        by_order = [[p for p, k in sets if k % s == o] for o in range(s)]
        need = [sum(1 for i in range(n) if i % s == o) for o in range(s)]
        if plan.fresh:
            start = [plan.studies * sum(sum(1 for i in range(m) if i % s == o) for m in plan.ns if m < n)
                     for o in range(s)]
            for j in range(plan.studies):
                out[j][task] = sorted(p for o in range(s)
                                      for p in by_order[o][start[o] + j * need[o]:start[o] + (j + 1) * need[o]])
            continue
        short = [o for o in range(s) if len(by_order[o]) < need[o]]
        if short:
            raise UsageError(f"study power: the pool has {len(sets)} {task} sets, too few for studies of {n}")
        rng = np.random.default_rng(np.random.SeedSequence([plan.protocol.seed, stable_hash("power"),
                                                            stable_hash(task), n]))
        for j in range(plan.studies):
            out[j][task] = sorted(int(p) for o in range(s) for p in rng.choice(by_order[o], need[o], replace=False))
    return out


def _subset(frame: pd.DataFrame, chosen: dict[str, list[int]]) -> pd.DataFrame:
    if frame.empty:
        return frame
    keep = np.zeros(len(frame), dtype=bool)
    for task, ids in chosen.items():
        keep |= (frame["task"].to_numpy() == task) & frame["participant"].isin(ids).to_numpy()
    return frame[keep]


def power_chunk(protocol_text: str, source: str, frames: dict[str, pd.DataFrame], n: int, first: int,
                draws: list[dict[str, list[int]]]) -> list[dict]:
    """Job: the report's statistics on each drawn study (numbered from ``first``); one row per test and
    study with its p and adjusted p."""
    protocol = parse_protocol(protocol_text, source)
    rows = []
    for j, chosen in enumerate(draws):
        part = {name: _subset(frame, chosen) for name, frame in frames.items()}
        results = study_statistics(part["summary"], part["tlx"], part["curves"], part["performance"], protocol,
                                   seed=first + j, exploratory=False)
        for r in results:
            p_adj = r.p_adj if r.p_adj is not None else r.p
            rows.append({"n": n, "study": first + j, "task": r.task, "analysis": r.analysis, "measure": r.measure,
                         "test": r.test, "comparison": r.comparison, "exploratory": r.exploratory,
                         "p": r.p, "p_adj": p_adj})
    return rows


def simulate_pool(plan: PowerPlan, pool_dir: Path, executor: Executor,
                  on_progress: Callable[..., None] | None = None) -> tuple[Path, float, int]:
    """Simulate (or resume) the pool in ``pool_dir``; (its protocol file, seconds, sets)."""
    from study.simulation import simulate  # torch and the environments: only when simulating

    pool_dir.mkdir(parents=True, exist_ok=True)
    path = pool_dir / "pool-protocol.yaml"
    text = pool_protocol_text(plan.protocol, plan.pool_size)
    if path.exists() and path.read_text(encoding="utf-8") != text:
        raise UsageError(f"{path}: the pool in {pool_dir} was simulated for another plan (a different protocol "
                         "or pool size); give another --data-dir (or --fresh / --n as before)")
    if not path.exists():
        tmp = path.with_suffix(".tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    pool = parse_protocol(text, str(path))
    ids = pool.participant_ids()
    seconds = simulate(path, pool_dir, ids, executor=executor, on_progress=on_progress)
    return path, seconds, len(pool.sets())


def _fingerprint(plan: PowerPlan, pool_text: str, frames: dict[str, pd.DataFrame]) -> str:
    h = hashlib.sha256(pool_text.encode())
    h.update(json.dumps([plan.studies, plan.fresh, CHUNK]).encode())
    for name in sorted(frames):
        h.update(pd.util.hash_pandas_object(frames[name], index=False).to_numpy().tobytes())
    return h.hexdigest()[:16]


def analyse_pool(plan: PowerPlan, pool_dir: Path, out: Path, executor: Executor,
                 say: Progress = lambda message: None) -> tuple[pd.DataFrame, float, int]:
    """Draw the studies, run the statistics on each (chunks cached under ``out/cache/power``); the rows of
    every test and study, the seconds spent, and how many studies ran now (not read from the cache)."""
    protocol_path = pool_dir / "pool-protocol.yaml"
    pool_text = protocol_path.read_text(encoding="utf-8")
    data = load_study(pool_dir, parse_protocol(pool_text, str(protocol_path)))
    m = {"episodes": metrics.episode_metrics(data)}
    summary = metrics.condition_summary(data, m["episodes"])
    frames = {"summary": summary, "tlx": metrics.tlx_scores(data), "curves": metrics.learning_curves(m["episodes"]),
              "performance": metrics.performance_long(summary, None)}
    orders = data.participants[["participant", "task", "sequence_index"]]
    pool = {task: [(int(r.participant), int(r.sequence_index)) for r in g.sort_values("participant").itertuples()]
            for task, g in orders.groupby("task")}
    cache = out / "cache" / "power" / _fingerprint(plan, pool_text, frames)
    cache.mkdir(parents=True, exist_ok=True)
    jobs, names, done = [], [], []
    for n in plan.ns:
        draws = draw_studies(plan, pool, n)
        for first in range(0, plan.studies, CHUNK):
            name = cache / f"n{n:03d}-s{first:05d}.csv"
            if name.exists():
                done.append(pd.read_csv(name))
                continue
            jobs.append((plan.protocol.source_text, str(plan.protocol.source_path), frames, n, first,
                         draws[first:first + CHUNK]))
            names.append(name)
    started = time.perf_counter()
    ran = sum(len(job[-1]) for job in jobs)
    if done:
        say(f"power: {sum(f['study'].nunique() for f in done)} studies read from {cache}")
    for count, (i, rows) in enumerate(executor.run(power_chunk, jobs), 1):
        frame = pd.DataFrame(rows)
        tmp = names[i].with_suffix(".tmp")
        frame.to_csv(tmp, index=False)
        os.replace(tmp, names[i])
        done.append(frame)
        say(f"power: {count}/{len(jobs)} chunks of studies analysed")
    return pd.concat(done, ignore_index=True), time.perf_counter() - started, ran


def power_table(rows: pd.DataFrame, plan: PowerPlan) -> pd.DataFrame:
    """Per test and N: studies, how many had the test computed, how many were significant (adjusted p
    < alpha), the power and its Clopper-Pearson interval."""
    rows = rows.assign(significant=rows["p_adj"].notna() & (rows["p_adj"] < plan.alpha),
                       computed=rows["p_adj"].notna())
    grouped = rows.groupby([*KEY, "n"], sort=False)
    out = grouped.agg(exploratory=("exploratory", "first"), studies=("study", "nunique"),
                      computed=("computed", "sum"), significant=("significant", "sum")).reset_index()
    cis = [binomtest(int(k), int(s)).proportion_ci(0.95, method="exact") for k, s in
           zip(out["significant"], out["studies"], strict=True)]
    out["power"] = out["significant"] / out["studies"]
    out["ci_low"] = [c.low for c in cis]
    out["ci_high"] = [c.high for c in cis]
    out["alpha"] = plan.alpha
    out["ci_method"] = CI_METHOD
    out["pool_sets_per_task"] = plan.pool_size
    out["draws"] = "fresh sets per study" if plan.fresh else "resampled from the pool without replacement"
    out["design_n"] = out["task"].map({g.task: g.size for g in plan.protocol.tasks})
    return out.sort_values([*KEY, "n"], kind="stable").reset_index(drop=True)


PRIMARY = [("across conditions", "performance", "Friedman"),
           ("pairs of conditions", "performance", "Wilcoxon signed-rank"),
           ("learning curves", "evaluation return", "sign-flip permutation"),
           ("across conditions", "raw_tlx", "Friedman")]  # shown on the report's page


def test_label(analysis: str, measure: str, test: str) -> str:
    return f"{measure}, {analysis}: {test}"


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in text.lower()).strip("-")


@dataclass
class PowerRun:
    """What `run_power` did: the power table, where it wrote it, and the throughput."""

    table: pd.DataFrame
    csv: Path
    figures: list[Path]
    pool_sets: int
    pool_seconds: float
    studies_run: int
    analysis_seconds: float


def run_power(plan: PowerPlan, pool_dir: Path, out: Path, executor: Executor, say: Progress = lambda m: None,
              on_pool_progress: Callable[..., None] | None = None) -> PowerRun:
    """Simulate (or resume) the pool, analyse the studies, write ``out/tables/power.csv``, one figure per
    test under ``out/figures/power/`` and ``out/power.json``."""
    from analysis import figures as fig

    say(f"power: pool of {plan.pool_size} simulated sets per task in {pool_dir}")
    _, pool_seconds, pool_sets = simulate_pool(plan, pool_dir, executor, on_pool_progress)
    rows, seconds, ran = analyse_pool(plan, pool_dir, out, executor, say)
    table = power_table(rows, plan)
    tables = out / "tables"
    tables.mkdir(parents=True, exist_ok=True)
    csv = tables / "power.csv"
    table.to_csv(csv, index=False)
    written = []
    for (analysis, measure, test), g in table.groupby(["analysis", "measure", "test"], sort=False):
        label = test_label(analysis, measure, test)
        written += fig.save(fig.power_figure(g, label), out / "figures" / "power", _slug(label), ("svg",))
    summary = {"protocol": plan.protocol.name, "protocol_hash": plan.protocol.hash(), "ns": list(plan.ns),
               "studies": plan.studies, "alpha": plan.alpha, "fresh": plan.fresh,
               "pool_sets_per_task": plan.pool_size, "pool_dir": str(pool_dir), "pool_sets": pool_sets,
               "pool_seconds_this_run": pool_seconds, "studies_analysed_this_run": ran,
               "analysis_seconds_this_run": seconds, "ci_method": CI_METHOD}
    (out / "power.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return PowerRun(table, csv, written, pool_sets, pool_seconds, ran, seconds)


def power_section(out: Path, protocol: Protocol) -> ReportSection | None:
    """The report's power section from what `run_power` wrote under ``out`` (None when it has not run)."""
    from analysis import figures as fig

    csv, meta = out / "tables" / "power.csv", out / "power.json"
    if not csv.exists() or not meta.exists():
        return None
    info = json.loads(meta.read_text(encoding="utf-8"))
    table = pd.read_csv(csv)
    alpha = float(info["alpha"])
    draws = (f"each of the {info['studies']} simulated studies per size had sets of its own" if info["fresh"] else
             f"{info['studies']} studies per size were drawn without replacement from one pool of "
             f"{info['pool_sets_per_task']} simulated sets per task, each study counterbalanced as the design "
             "is; studies drawn from one pool share sets, so the interval is the Monte-Carlo error of the "
             "power of this pool and leaves out the pool's own sampling error (about that of one study of "
             f"{info['pool_sets_per_task']} sets)")
    paragraphs = [
        f"Power by simulation (`study power`): the share of simulated studies of N sets per task in which a test's "
        f"adjusted p was below {alpha:g}, with its {CI_METHOD}. The participants were simulated with the "
        "protocol's simulated-participant profile, so the power is that of finding the differences the simulated "
        f"teachers produce, not necessarily those people produce. Here {draws}. A test that could not be computed "
        "in a study counts as not significant; the mixed models (exploratory) and the TIPS vs BC*/GAIL* tests are "
        "not simulated. Pairwise Wilcoxon tests after Holm cannot reach p < .05 below a certain N (see Methods): "
        "their power there is 0 by construction.",
    ]
    if info.get("protocol_hash") != protocol.hash():
        paragraphs.append(f"Note: the power was computed for another version of the protocol "
                          f"({str(info.get('protocol_hash'))[:12]}; this report's is {protocol.hash()[:12]}).")
    primary = table[[(a, m, t) in PRIMARY for a, m, t in zip(table["analysis"], table["measure"], table["test"],
                                                             strict=True)]].copy()
    primary["label"] = [test_label(a, m, t) for a, m, t in zip(primary["analysis"], primary["measure"],
                                                               primary["test"], strict=True)]
    primary["cell"] = [f"{p:.2f} [{lo:.2f}, {hi:.2f}]" for p, lo, hi in
                       zip(primary["power"], primary["ci_low"], primary["ci_high"], strict=True)]
    wide = primary.pivot_table(index=["task", "label", "comparison"], columns="n", values="cell", aggfunc="first",
                               sort=False).reset_index()
    sizes = [c for c in wide.columns if isinstance(c, (int, np.integer))]
    wide.columns = [f"N = {c}" if c in sizes else c for c in wide.columns]
    columns = {"label": "Test", "comparison": "Comparison", **{f"N = {n}": f"N = {n}" for n in sizes}}
    figures = []
    for (analysis, measure, test), g in table.groupby(["analysis", "measure", "test"], sort=False):
        if (analysis, measure, test) in PRIMARY:
            label = test_label(analysis, measure, test)
            svg = fig.svg_text(fig.power_figure(g, label))
            figures.append((svg, f"Power against N per task for {label}, with 95% Clopper-Pearson intervals"))
    note = (f"power [95% CI] at alpha = {alpha:g}; every test and size in tables/power.csv, a figure per test in "
            "figures/power/")
    return ReportSection(id="power", title="Power by simulation", place="after_methods", paragraphs=paragraphs,
                         tables=[SectionTable("power_primary", "Power of the main tests (simulated studies)", wide,
                                              columns, group_by="task", note=note)],
                         figures=figures)
