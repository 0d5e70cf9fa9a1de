"""`study import tips2020`: the 2020 TIPS human trials (a ``Human_Trials``-style folder) into a study store.

The layout (``P<k>/<METHOD>/<task>/<stem>...``, the questionnaire sheet at the top) is read by the
rules below and nothing else; every file is accounted for: imported, or skipped with its reason.

- The unit is the set (participant k, task). A set's runs are the folders of the methods the
  person did (teleoperation in both spaces, D-COACH, TIPS, TIPS from a pre-trained policy), one
  run per stem. In each method the first run (by its stem's time) is the condition of the design;
  a further run is stored as ``<condition>_run2`` ... and TIPS_InitPolicy as ``tips_initpolicy``,
  labelled in the ``runs`` table (not analysed as conditions). The conditions' positions are the
  order their runs started in.
- Teleoperation: every episode's return (``<stem>.csv``); the recorded steps (``<Env>-v?.pkl``,
  through `study.importers.safe_pickle`) split into episodes where `teleop_steps.segment` can tell
  them apart, else kept as one recording of the run (episode -1, status ``recording``).
- TIPS / D-COACH: per training episode the policy evaluation (mean from ``<stem>_0.csv``, each
  rollout from ``<stem>_rwd_0.csv`` grouped by the log's trials), the feedback rate, and the
  teaching episode's return (``episode_reward`` in ``<stem>_0.txt``), each where recorded.
- BC_Actions / BC_States: the evaluation of every training round, as imported baseline results.
- The questionnaire sheet: `tips2020_tlx` (duplicates, matching by time, the Performance scale).
- ``fishing/<stem>_0.csv``: the robot validation run, an imported series outside the design.

The study's protocol is written by the importer (`protocol_text`): the four conditions, one group
per task with the participants who did it (several tasks per person), ``counterbalancing:
recorded``, the old code's 490-step Reacher episodes and 9 evaluation rollouts (the rest of the
old code's learner is `OLD_CODE_TASKS`, not written into the protocol). Nothing is written
until every file has been read and checked; then everything is written in one transaction. The
same files again change nothing; changed files are refused unless ``reimport`` (new attempts; the
old ones stay).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sqlite3
import subprocess
import time
from collections import Counter
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from study import design
from study.importers import legacy_logs as logs
from study.importers.legacy_logs import LayoutError
from study.importers.safe_pickle import UnsafePickleError
from study.importers.safe_pickle import load as load_pickle
from study.importers.teleop_steps import (
    ENVIRONMENTS,
    RECORDING_NAME,
    Recording,
    Segmentation,
    read_recording,
    segment,
)
from study.importers.tips2020_tlx import BLOCKS, Submission, match, read_sheet
from study.protocol import Protocol, format_id_ranges, parse_protocol
from study.store import DB_NAME, RECORDING, EpisodeKey, Store, StoreError, StoreReader
from study.tlx import validate_answers

IMPORTER_VERSION = "tips2020-1"
FORMAT = "tips2020"
SHEET = "Participant Task Load Questionnaire.csv"
SHEET_COPY = "Participant Task Load Questionnaire.ods"
MAX_EPISODES = 50  # the design's limit per condition
DEFAULT_ROLLOUTS = 9  # the old code's evaluation after every episode

# method folder -> (our method, role): the design's four, a run outside it, and BC trained afterwards
METHOD_FOLDERS = {
    "TeleOp_Actions": ("teleop_action", "design"),
    "TeleOp_States": ("teleop_state", "design"),
    "DCOACH": ("dcoach", "design"),
    "TIPS": ("tips", "design"),
    "TIPS_InitPolicy": ("tips", "outside the design (TIPS started from a pre-trained policy)"),
    "BC_Actions": ("bc", "action"),
    "BC_States": ("bc", "state"),
}
OUTSIDE_IDS = {"TIPS_InitPolicy": "tips_initpolicy"}
TASK_FOLDERS = {"cartpole": "cartpole", "reacher": "reacher", "lunarlandercont": "lunarlander"}
TASK_ORDER = ("cartpole", "reacher", "lunarlander")
TASK_OVERRIDES = {"reacher": {"max_steps": 490}}  # the old code's Reacher episodes (ours: 500)
# The learner the 2020 people taught, where the old code differs from the paper's text (the platform's
# defaults; ../shared/REFERENCE.md lists both), as task settings: what `benchmarks.calibration --learner
# people` simulates. Not in the imported protocol: the shipped calibration was fitted on the platform's
# learner, and a fit on this one passed fewer of its targets (the README says by how much). Its FDM is
# not a setting (it predicted the absolute next state without normalisation), so ours is trained as
# ours is, with its own learning rate and the tie tolerance measured from its one-step error: without
# that tie-break (the old code had none) our FDM's state-space teleoperation of Reacher fell from 0.26
# to -1.05 normalised (3 calibrated simulated people, 2 episodes each), which says more about the
# pairing than about the old code. Also not a setting: its Reacher candidates were drawn in +-0.4.
OLD_CODE_LEARNER = {
    "policy_lr": 0.001,  # Table 4.1 says 0.005; the old code effectively ran 0.001
    "update_fdm_every_episode": False,  # its FDM was fixed after exploration
    "cost_norm": "l1",
    "dcoach_label_state": "previous",  # D-COACH's label on the previous state
}
OLD_CODE_TASKS = {
    "cartpole": dict(OLD_CODE_LEARNER),
    # its Reacher episodes and exploration (a random action every 3rd step)
    "reacher": {**OLD_CODE_LEARNER, **TASK_OVERRIDES["reacher"], "exploration": "sparse", "exploration_hold": 3},
    "lunarlander": {**OLD_CODE_LEARNER, "immediate_updates": 5, "replay_updates": 5},
}
LABELS = {"teleop_action": "Drive it yourself: keys control the motors/engines",
          "teleop_state": "Drive it yourself: keys say where it should go",
          "dcoach": "Teach the agent: keys correct its actions",
          "tips": "Teach the agent: keys correct where it goes"}
PARTICIPANT = re.compile(r"P(\d+)")
TELEOP_FILES = {"csv": re.compile(r"(\d{10})\.csv"), "txt": re.compile(r"(\d{10})\.txt")}
LEARNING_FILES = {"csv": re.compile(r"(\d{10})_(\d+)\.csv"), "rwd": re.compile(r"(\d{10})_rwd_(\d+)\.csv"),
                  "txt": re.compile(r"(\d{10})_(\d+)\.txt")}
BC_FILES = {"csv": re.compile(r"(\d{10})\.csv"), "rwd": re.compile(r"(\d{10})_rwd\.csv"),
            "txt": re.compile(r"(\d{10})\.txt")}
FISHING = re.compile(r"(\d{10})_(\d+)\.csv")


# ---------------------------------------------------------------------------------------------- the plan


@dataclass
class SourceFile:
    """One file under the import root and what became of it."""

    rel: str
    path: Path
    sha256: str
    size: int
    status: str = ""  # imported | skipped
    kind: str = ""
    reason: str = ""

    def take(self, kind: str, reason: str = "") -> None:
        self.status, self.kind, self.reason = "imported", kind, reason

    def skip(self, kind: str, reason: str) -> None:
        self.status, self.kind, self.reason = "skipped", kind, reason


@dataclass
class EpisodeRecord:
    """One episode of a run, every field as far as the files recorded it."""

    index: int
    episode_return: float | None = None
    feedback_rate: float | None = None
    evaluation: tuple[float, list[float]] | None = None
    length: int | None = None
    steps: tuple[np.ndarray, np.ndarray] | None = None


@dataclass
class Run:
    """One run (a stem) of a method in a set."""

    participant: int
    task: str
    folder: str
    method: str
    stem: str
    started: datetime
    source: str  # folder/stem, relative to the root
    episodes: list[EpisodeRecord] = field(default_factory=list)
    recording: Recording | None = None
    segmentation: Segmentation | None = None
    notes: list[str] = field(default_factory=list)
    condition: str = ""
    role: str = ""
    position: int = 0


@dataclass
class BaselineRun:
    """A BC run of the 2020 study: its evaluation after every training round."""

    participant: int
    task: str
    space: str
    source: str
    rounds: list[tuple[float, list[float]]]


@dataclass
class ImportPlan:
    """Everything an import will write, read and checked before anything is written."""

    root: Path
    files: list[SourceFile]
    runs: list[Run]
    baselines: list[BaselineRun]
    submissions: list[Submission]
    series: list[tuple[str, str, list[dict[str, float]]]]  # (name, source, rows)
    protocol: Protocol
    notes: list[str]
    keep_duplicate_tlx: bool

    def sets(self) -> list[tuple[int, str]]:
        return sorted({(r.participant, r.task) for r in self.runs}, key=lambda s: (s[0], TASK_ORDER.index(s[1])))


@dataclass
class ImportResult:
    """What `import_tips2020` did."""

    data_dir: Path
    unchanged: bool
    import_id: int | None
    counts: dict[str, int]
    skipped: list[tuple[str, str]]  # (file, reason)
    notes: list[str]
    seconds: float


# ---------------------------------------------------------------------------------------------- walking


def manifest(root: Path) -> list[SourceFile]:
    """Every file under ``root`` with its sha256, in path order."""
    if not root.is_dir():
        raise LayoutError(f"{root}: not a folder; expected a Human_Trials-style folder (P1/, P2/, ..., {SHEET})")
    files = []
    for path in sorted(_files_under(root), key=lambda p: p.relative_to(root).parts):  # as paths sort
        rel = path.relative_to(root).as_posix()
        files.append(SourceFile(rel, path, logs.sha256_of(path), path.stat().st_size))
    return files


def _files_under(root: Path) -> list[Path]:
    """Every file under ``root``, through linked folders too (a participant's folder linked in from elsewhere
    is theirs like any other; a folder reached twice is walked once); LayoutError for a link to nothing."""
    found, walked = [], set()
    for folder, subfolders, names in os.walk(root, followlinks=True):
        real = os.path.realpath(folder)
        if real in walked:
            subfolders[:] = []
            continue
        walked.add(real)
        for name in names:
            path = Path(folder) / name
            if path.is_file():
                found.append(path)
            elif path.is_symlink() and not path.exists():
                raise LayoutError(f"{path.relative_to(root).as_posix()}: a link to {os.readlink(path)}, which does "
                                  "not exist; expected a file or a link to one")
    return found


def files_digest(files: list[SourceFile]) -> str:
    h = hashlib.sha256()
    for f in files:
        h.update(f"{f.rel}\t{f.sha256}\n".encode())
    return h.hexdigest()


def build_plan(root: Path, files: list[SourceFile], keep_duplicate_tlx: bool = False) -> ImportPlan:
    """Read and check every file; LayoutError (naming the file) at the first that breaks the layout."""
    notes: list[str] = []
    folders: dict[tuple[int, str, str], list[SourceFile]] = {}
    sheet: SourceFile | None = None
    series: list[tuple[str, str, list[dict[str, float]]]] = []
    for f in files:
        parts = f.rel.split("/")
        if any(p.startswith(".") for p in parts):
            f.skip("hidden file", "a hidden file (not part of the layout)")
        elif "session" in parts[:-1]:
            f.skip("TensorFlow checkpoint", "a TensorFlow checkpoint of the old code (session/): not data")
        elif f.rel == SHEET:
            sheet = f
        elif f.rel == SHEET_COPY:
            f.skip("questionnaire spreadsheet", f"the spreadsheet the authors computed Table 5.1 in; its submissions "
                                                f"are those of {SHEET}, which is imported")
        elif parts[0] == "fishing" and len(parts) == 2 and FISHING.fullmatch(parts[1]):
            series.append(_fishing(f))
        elif PARTICIPANT.fullmatch(parts[0]) and len(parts) == 4:
            participant = int(PARTICIPANT.fullmatch(parts[0]).group(1))
            if parts[1] not in METHOD_FOLDERS:
                f.skip("unknown", f"method folder {parts[1]!r} is not one of {', '.join(METHOD_FOLDERS)}")
            elif parts[2] not in TASK_FOLDERS:
                f.skip("unknown", f"task folder {parts[2]!r} is not one of {', '.join(TASK_FOLDERS)}")
            else:
                folders.setdefault((participant, parts[1], parts[2]), []).append(f)
        else:
            f.skip("unknown", "not part of the layout (P<k>/<METHOD>/<task>/<file>, the questionnaire sheet, "
                              "fishing/<stem>_0.csv)")
    runs: list[Run] = []
    baselines: list[BaselineRun] = []
    for (participant, folder, task_folder), members in sorted(folders.items()):
        task = TASK_FOLDERS[task_folder]
        method, role = METHOD_FOLDERS[folder]
        if method == "bc":
            baselines += _bc_runs(participant, task, role, members)
        elif method.startswith("teleop"):
            runs += _teleop_runs(participant, task, folder, method, members)
        else:
            runs += _learning_runs(participant, task, folder, method, members)
    if not runs:
        methods = ", ".join(m for m, (method, _) in METHOD_FOLDERS.items() if method != "bc")
        raise LayoutError(f"{root}: no run of a participant found; expected files P<k>/<METHOD>/<task>/<stem>... "
                          f"with METHOD one of {methods}")
    _label_runs(runs)
    have = {(r.participant, r.task) for r in runs}
    for b in baselines:
        if (b.participant, b.task) not in have:
            notes.append(f"{b.source}: BC of participant {b.participant} ({b.task}), who has no runs of that task; "
                         "not imported")
    baselines = [b for b in baselines if (b.participant, b.task) in have]
    protocol = parse_protocol(protocol_text(runs), f"the protocol written by study import {FORMAT}")
    _segment_teleop(runs, protocol)
    submissions: list[Submission] = []
    if sheet is not None:
        submissions = read_sheet(sheet.path, sheet.rel)
        sheet.take("questionnaire sheet", f"{len(submissions)} submissions")
        match(submissions, last_runs(runs), keep_duplicate_tlx)
    else:
        notes.append(f"no {SHEET}: no NASA-TLX answers")
    for f in files:
        if not f.status:
            f.skip("unknown", "not used by any run of the layout")
    return ImportPlan(root, files, runs, baselines, submissions, series, protocol, notes, keep_duplicate_tlx)


def _by_pattern(members: list[SourceFile], patterns: dict[str, re.Pattern]) -> dict[tuple, dict[str, SourceFile]]:
    """Files of one folder grouped by run key (the stem, and the run number where there is one)."""
    out: dict[tuple, dict[str, SourceFile]] = {}
    for f in members:
        name = f.rel.rsplit("/", 1)[1]
        for kind, pattern in patterns.items():
            m = pattern.fullmatch(name)
            if m:
                out.setdefault(m.groups(), {})[kind] = f
                break
    return out


def _teleop_runs(participant: int, task: str, folder: str, method: str, members: list[SourceFile]) -> list[Run]:
    runs = []
    grouped = _by_pattern(members, TELEOP_FILES)
    for (stem,), parts in sorted(grouped.items()):
        if "csv" not in parts:
            parts["txt"].skip("unknown", f"no {stem}.csv beside it: not a run")
            continue
        csv = parts["csv"]
        run = Run(participant, task, folder, method, stem, logs.parse_stem(stem, csv.rel), csv.rel.rsplit(".", 1)[0])
        table = logs.read_table(csv.path, csv.rel, ["iteration", "reward"], ["average_reward"])
        run.episodes = [EpisodeRecord(i, episode_return=float(r)) for i, r in enumerate(table.columns["reward"])]
        csv.take("teleoperation returns", f"{len(table)} episodes")
        if "average_reward" in table.columns:
            running = np.cumsum(table.columns["reward"]) / np.arange(1, len(table) + 1)
            if not np.allclose(running, table.columns["average_reward"], atol=0.1):
                run.notes.append(f"{csv.rel}: the average_reward column is not the running mean of the returns")
        if "txt" in parts:
            txt = parts["txt"]
            means = logs.read_running_means(txt.path, txt.rel)
            same = means is not None and len(means) == len(table) and "average_reward" in table.columns and \
                np.allclose(means, table.columns["average_reward"], atol=0.1)
            txt.skip("teleoperation log", "the running means of the .csv, as text" + (
                " (checked: equal)" if same else " (they differ from the .csv: see data quality)"))
            if not same:
                run.notes.append(f"{txt.rel}: its running means differ from {csv.rel}")
        runs.append(run)
    recordings = [f for f in members if RECORDING_NAME.fullmatch(f.rel.rsplit("/", 1)[1])]
    for f in members:
        if f.status == "" and f not in recordings and not any(f in p.values() for p in grouped.values()):
            f.skip("unknown", "not a file of a teleoperation run (<stem>.csv, <stem>.txt, <Env>-v?.pkl)")
    for f in recordings:
        name = f.rel.rsplit("/", 1)[1]
        env_name = RECORDING_NAME.fullmatch(name).group("env")
        environment = ENVIRONMENTS.get(env_name)
        if environment is None:
            f.skip("unknown", f"recording of {env_name!r}, which is not one of {', '.join(ENVIRONMENTS)}")
            continue
        if environment.task != task:
            raise LayoutError(f"{f.rel}: a recording of {env_name} in a {task} folder; expected "
                              f"{next(k for k, v in ENVIRONMENTS.items() if v.task == task)}-v?.pkl")
        if not runs:
            f.skip("teleoperation steps", "no run (<stem>.csv) in its folder to belong to")
            continue
        try:
            data = load_pickle(f.path)
        except UnsafePickleError as exc:
            raise LayoutError(str(exc).replace(str(f.path), f.rel)) from None
        owner = runs[-1]  # the file has no stem: the old code wrote it at the end of a session
        owner.recording = read_recording(data, environment, f.rel)
        if len(runs) > 1:
            owner.notes.append(f"{f.rel} has no stem; assigned to the folder's last run ({owner.stem})")
        f.take("teleoperation steps", f"{len(owner.recording.obs)} steps, run {owner.stem}")
    return runs


def _group_rollouts(rollouts: np.ndarray, means: np.ndarray, trials: list[int] | None) -> list[list[float]] | None:
    """The rollouts of each evaluation, in order: by the log's trial counts, else by the one group size
    whose group means equal the evaluation means; None when neither fits."""
    def fits(groups: list[np.ndarray]) -> bool:
        return len(groups) <= len(means) and all(len(g) and abs(float(np.mean(g)) - m) <= 1e-4 * max(1.0, abs(m))
                                                 for g, m in zip(groups, means, strict=False))

    if trials is not None and sum(trials) == len(rollouts):
        groups = np.split(rollouts, np.cumsum(trials)[:-1]) if trials else []
        if fits(groups):
            return [list(map(float, g)) for g in groups]
    for k in range(1, 101):
        if len(rollouts) % k == 0:
            groups = np.split(rollouts, len(rollouts) // k) if len(rollouts) else []
            if groups and fits(groups):
                return [list(map(float, g)) for g in groups]
    return None


def _learning_runs(participant: int, task: str, folder: str, method: str, members: list[SourceFile]) -> list[Run]:
    runs = []
    grouped = _by_pattern(members, LEARNING_FILES)
    for (stem, n), parts in sorted(grouped.items()):
        if "csv" not in parts:
            for f in parts.values():
                f.skip("unknown", f"no {stem}_{n}.csv beside it: not a run")
            continue
        csv = parts["csv"]
        run = Run(participant, task, folder, method, stem, logs.parse_stem(stem, csv.rel), csv.rel[:-len(".csv")])
        table = logs.read_table(csv.path, csv.rel, ["iteration", "average_reward"], ["feedback_rate"])
        means = table.columns["average_reward"]
        rates = table.columns.get("feedback_rate")
        log = []
        if "txt" in parts:
            txt = parts["txt"]
            log = logs.read_learning_log(txt.path, txt.rel, run.notes)
            txt.take("training log", f"{len(log)} episodes: teaching returns, evaluation trials")
            if len(log) > len(table):
                run.notes.append(f"{txt.rel}: {len(log)} episodes logged, {len(table)} in the .csv; "
                                 "the .csv's are used")
            bad = [it.iteration for it in log[:len(table)]
                   if abs(it.average - means[it.iteration - 1]) > 1e-4 * max(1.0, abs(it.average))]
            if bad:
                run.notes.append(f"{txt.rel}: evaluation means differ from the .csv at episodes "
                                 f"{format_id_ranges(bad)}")
        grouped_rollouts = None
        if "rwd" in parts:
            rwd = parts["rwd"]
            rollouts = logs.read_rollouts(rwd.path, rwd.rel)
            grouped_rollouts = _group_rollouts(rollouts, means, [len(it.trials) for it in log] if log else None)
            if grouped_rollouts is None:
                rwd.skip("evaluation rollouts", "its rollouts cannot be grouped into the .csv's evaluations "
                                                "(no group size gives their means)")
                run.notes.append(f"{rwd.rel}: rollouts not matched to evaluations")
            else:
                rwd.take("evaluation rollouts", f"{len(rollouts)} rollouts of {len(grouped_rollouts)} evaluations")
        csv.take("evaluations", f"{len(table)} episodes" + ("" if rates is not None else ", no feedback_rate column"))
        if table.extra:
            run.notes.append(f"{csv.rel}: columns {', '.join(table.extra)} not used")
        if table.irregular:
            run.notes.append(f"{csv.rel}: {len(table.irregular)} rows (lines {format_id_ranges(table.irregular)}) have "
                             "another number of values than the header; only their iteration and average_reward "
                             "are read")
        for i, mean in enumerate(means):
            rate = None if rates is None or np.isnan(rates[i]) else float(rates[i])
            if rate is None and i < len(log) and log[i].feedback_rate is not None:
                rate = log[i].feedback_rate
            rollouts_i = grouped_rollouts[i] if grouped_rollouts is not None and i < len(grouped_rollouts) else []
            run.episodes.append(EpisodeRecord(
                i, episode_return=log[i].teaching_return if i < len(log) else None, feedback_rate=rate,
                evaluation=(float(mean), rollouts_i)))
        logged = len(log)
        if logged < len(table):
            run.notes.append(f"episodes {logged + 1}-{len(table)} are in the .csv only (evaluation mean"
                             + (", feedback rate" if rates is not None else "") + "; no log entry, no rollouts, "
                             "no teaching return)")
        if rates is None and not any(it.feedback_rate is not None for it in log):
            run.notes.append("no feedback rate recorded")
        runs.append(run)
    for f in members:
        if f.status == "":
            f.skip("unknown", "not a file of a TIPS / D-COACH run (<stem>_0.csv, <stem>_rwd_0.csv, <stem>_0.txt)")
    return runs


def _bc_runs(participant: int, task: str, space: str, members: list[SourceFile]) -> list[BaselineRun]:
    out = []
    for (stem,), parts in sorted(_by_pattern(members, BC_FILES).items()):
        if "csv" not in parts:
            for f in parts.values():
                f.skip("unknown", f"no {stem}.csv beside it: not a BC run")
            continue
        csv = parts["csv"]
        logs.parse_stem(stem, csv.rel)
        table = logs.read_table(csv.path, csv.rel, ["iteration", "average_reward"])
        means = table.columns["average_reward"]
        log = []
        if "txt" in parts:
            log = logs.read_learning_log(parts["txt"].path, parts["txt"].rel, [])
            parts["txt"].skip("BC training log", "its evaluation trials are those of the _rwd.csv")
        grouped = None
        if "rwd" in parts:
            rollouts = logs.read_rollouts(parts["rwd"].path, parts["rwd"].rel)
            grouped = _group_rollouts(rollouts, means, [len(it.trials) for it in log] if log else None)
            if grouped is None:
                parts["rwd"].skip("BC evaluation rollouts", "cannot be grouped into the .csv's evaluations")
            else:
                parts["rwd"].take("BC evaluation rollouts", f"{len(rollouts)} rollouts")
        csv.take("BC evaluations", f"{len(table)} training rounds")
        rounds = [(float(m), grouped[i] if grouped is not None and i < len(grouped) else [])
                  for i, m in enumerate(means)]
        out.append(BaselineRun(participant, task, space, csv.rel[:-len(".csv")], rounds))
    for f in members:
        if f.status == "":
            f.skip("unknown", "not a file of a BC run (<stem>.csv, <stem>_rwd.csv, <stem>.txt)")
    return out


def _fishing(f: SourceFile) -> tuple[str, str, list[dict[str, float]]]:
    table = logs.read_table(f.path, f.rel, ["iteration", "reward"], ["feedback_rate(/sec)"])
    rows = [{"iteration": int(it), "reward": float(r),
             **({"feedback_rate_per_s": float(table.columns["feedback_rate(/sec)"][i])}
                if "feedback_rate(/sec)" in table.columns else {})}
            for i, (it, r) in enumerate(zip(table.columns["iteration"], table.columns["reward"], strict=True))]
    f.take("fishing run", f"the robot fishing validation run, {len(rows)} episodes (outside the design)")
    return "fishing", f.rel, rows


def _label_runs(runs: list[Run]) -> None:
    """Condition ids, roles and positions: the first run of each method of a set is the design's."""
    by_set: dict[tuple[int, str], list[Run]] = {}
    for r in runs:
        by_set.setdefault((r.participant, r.task), []).append(r)
    for group in by_set.values():
        group.sort(key=lambda r: (r.started, r.source))
        seen: Counter = Counter()
        for r in group:
            base = OUTSIDE_IDS.get(r.folder, r.method)
            seen[base] += 1
            r.condition = base if seen[base] == 1 else f"{base}_run{seen[base]}"
            outside = METHOD_FOLDERS[r.folder][1] != "design"
            r.role = (METHOD_FOLDERS[r.folder][1] if outside else
                      "design" if seen[base] == 1 else f"run {seen[base]} of {r.method} (outside the design)")
        designed = [r for r in group if r.role == "design"]
        others = [r for r in group if r.role != "design"]
        for k, r in enumerate(designed + others):
            r.position = k


def _segment_teleop(runs: list[Run], protocol: Protocol) -> None:
    for r in runs:
        if r.recording is None:
            continue
        task = protocol.make_task(r.participant, r.task)
        r.segmentation = segment(r.recording, task, [e.episode_return for e in r.episodes])
        if r.segmentation.episodes is not None:
            for (start, end), k in zip(r.segmentation.bounds, r.segmentation.episodes, strict=True):
                r.episodes[k].steps = (r.recording.obs[start:end], r.recording.actions[start:end])
                r.episodes[k].length = end - start
        r.notes.append(f"steps: {r.segmentation.note}")


def last_runs(runs: list[Run]) -> dict[tuple[int, str], datetime]:
    """Per set the start of its last run (every run the participant did)."""
    out: dict[tuple[int, str], datetime] = {}
    for r in runs:
        key = (r.participant, r.task)
        out[key] = max(out.get(key, r.started), r.started)
    return out


def protocol_text(runs: list[Run]) -> str:
    """The YAML of the imported study: the design, and who did which task."""
    rollouts = Counter(len(e.evaluation[1]) for r in runs for e in r.episodes if e.evaluation and e.evaluation[1])
    k = rollouts.most_common(1)[0][0] if rollouts else DEFAULT_ROLLOUTS
    people = {t: sorted({r.participant for r in runs if r.task == t}) for t in TASK_ORDER}
    lines = [
        f"# Written by study import {FORMAT} ({IMPORTER_VERSION}): the 2020 TIPS human trials as recorded.",
        "# One group per task with the participants who did it: a participant in several groups did",
        "# several tasks, each a set (participant, task) of its own.",
        "name: tips2020",
        "description: >-",
        "  The 2020 TIPS human trials (imported): teleoperation in action and state space, D-COACH and",
        "  TIPS, taught by people; the orders are those the runs' start times record.",
        "seed: 2020",
        "conditions:",
    ]
    for cid in ("teleop_action", "teleop_state", "dcoach", "tips"):
        space = "state" if cid in ("teleop_state", "tips") else "action"
        lines += [f"  - id: {cid}", f"    method: {cid}", f"    space: {space}", f"    label: \"{LABELS[cid]}\""]
    lines.append("tasks:")
    for t in TASK_ORDER:
        if people[t]:
            lines += [f"  - task: {t}", f"    participants: \"{format_id_ranges(people[t])}\""]
            if t in TASK_OVERRIDES:
                lines.append("    overrides: {" + ", ".join(f"{k}: {v}" for k, v in TASK_OVERRIDES[t].items())
                             + "}  # the old code's episode length")
    lines += ["episodes:", f"  max_per_condition: {MAX_EPISODES}", f"  evaluation_rollouts: {k}", "  practice: 0",
              "counterbalancing: recorded", "questionnaire:", "  tlx: {scale: raw10, pairwise: false}", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------- writing


def _iso(t: datetime) -> str:
    return t.isoformat(timespec="milliseconds")


def source_git_commit(root: Path) -> str | None:
    """The commit of the git checkout ``root`` is in (``+dirty`` when files under it changed), or None."""
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "."], capture_output=True,
                               text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "")


def write_plan(store: Store, plan: ImportPlan, source: str, digest: str, options: dict[str, Any]) -> tuple[int, dict]:
    """Everything of ``plan`` into ``store`` in one transaction; (import id, counts)."""
    from study.session import git_commit

    protocol = plan.protocol
    counts: Counter = Counter()
    with store.transaction():
        store.record_protocol(protocol.name, protocol.hash(), protocol.source_text, protocol.canonical())
        import_id = store.record_import(
            format=FORMAT, source=source, source_git_commit=source_git_commit(plan.root), files_sha256=digest,
            importer_version=IMPORTER_VERSION, code_git_commit=git_commit(), options=options,
            summary={"files": len(plan.files), "sets": len(plan.sets()), "runs": len(plan.runs)})
        for f in plan.files:
            store.add_import_file(import_id, f.rel, f.sha256, f.size, f.status, f.kind, f.reason)
            counts[f"files {f.status}"] += 1
        attempts: dict[tuple[int, str], int] = {}
        for participant, task in plan.sets():
            runs = sorted((r for r in plan.runs if (r.participant, r.task) == (participant, task)),
                          key=lambda r: r.position)
            a = design.assign(protocol, participant, task)
            store.ensure_participant(participant, task, a.sequence_index, a.conditions, a.seed)
            first, last = min(r.started for r in runs), max(r.started for r in runs)
            attempt = store.new_attempt(participant, task, simulated=False, started=_iso(first), status="imported")
            attempts[(participant, task)] = attempt
            session = store.begin_session(participant, task, attempt, protocol.hash(), IMPORTER_VERSION,
                                          git_commit(), False, protocol.episodes.max_per_condition,
                                          started=_iso(first), status="imported")
            for r in runs:
                _write_run(store, import_id, r, attempt, session, counts)
            store.end_session(session, "imported", ended=_iso(last))
            store.finish_attempt(participant, task, attempt, ended=_iso(last))
            counts["sets"] += 1
        for b in plan.baselines:
            for i, (mean, rollouts) in enumerate(b.rounds):
                store.add_imported_baseline(import_id, b.participant, b.task, attempts[(b.participant, b.task)], "bc",
                                            b.space, i + 1, mean, rollouts, b.source)
            counts["BC runs"] += 1
        for s in plan.submissions:
            attempt = attempts.get(s.set) if s.set else None
            store.add_tlx_submission(import_id, s.row, submitted=_iso(s.submitted), stamp=s.stamp, task=s.task,
                                     answers=s.answers, duplicate_of=s.duplicate_of, status=s.status,
                                     participant=s.set[0] if s.set else None, attempt=attempt,
                                     gap_minutes=s.gap_minutes, candidates=s.candidates)
            counts[f"TLX {s.status}"] += 1
            if s.status != "matched" or attempt is None:
                continue
            for block, condition in enumerate(BLOCKS):
                answers = validate_answers({"ratings": s.ratings(block)}, "raw10", False)
                answers["source"] = {"sheet_row": s.row, "form_performance": s.answers[6 * block + 3],
                                     "gap_minutes": s.gap_minutes}
                store.save_questionnaire(s.set[0], s.set[1], attempt, condition, "nasa_tlx", "raw10", answers,
                                         submitted=_iso(s.submitted))
        for name, source_rel, rows in plan.series:
            for i, values in enumerate(rows):
                store.add_imported_series(import_id, name, i, source_rel, values)
        store.log_event(None, "import", format=FORMAT, source=source, import_id=import_id, **dict(counts))
    return import_id, dict(counts)


def _write_run(store: Store, import_id: int, r: Run, attempt: int, session: int, counts: Counter) -> None:
    n = len(r.episodes)
    store.add_imported_condition(r.participant, r.task, attempt, r.condition, r.position, r.method,
                                 "state" if r.method in ("tips", "teleop_state") else "action",
                                 "max_episodes" if n >= MAX_EPISODES else "participant", _iso(r.started), None)
    store.add_run(import_id, r.participant, r.task, attempt, r.condition, r.method, r.source, r.role,
                  _iso(r.started), n, "; ".join(r.notes))
    for e in r.episodes:
        key = EpisodeKey(r.participant, r.task, attempt, r.condition, e.index)
        eid = store.add_imported_episode(key, session, status="completed", started=_iso(r.started),
                                         episode_return=e.episode_return, length=e.length, feedback_steps=None,
                                         feedback_rate=e.feedback_rate, terminated=None,
                                         participant_stopped=(e.index == n - 1) and n < MAX_EPISODES,
                                         evaluation=e.evaluation)
        counts["episodes"] += 1
        if e.steps is not None:
            store.add_imported_steps(eid, *e.steps, rewards=None, demonstrated=True)
            counts["steps"] += len(e.steps[0])
    if r.recording is not None and (r.segmentation is None or r.segmentation.episodes is None):
        key = EpisodeKey(r.participant, r.task, attempt, r.condition, -1)
        eid = store.add_imported_episode(key, session, status=RECORDING, started=_iso(r.started), episode_return=None,
                                         length=len(r.recording.obs), feedback_steps=None, feedback_rate=None,
                                         terminated=None, participant_stopped=None)
        store.add_imported_steps(eid, r.recording.obs, r.recording.actions, rewards=None, demonstrated=True)
        counts["steps"] += len(r.recording.obs)
        counts["recordings"] += 1


# ---------------------------------------------------------------------------------------------- the command


def _previous_import(data_dir: Path) -> tuple[list, dict[str, str], bool]:
    """(imports, files of the latest import: path -> sha256, whether the store holds data not imported)."""
    if not (data_dir / DB_NAME).exists():
        return [], {}, False
    with StoreReader(data_dir) as reader:
        imports = reader.imports()
        files = {r["path"]: r["sha256"] for r in reader.import_files(imports[-1]["id"])} if imports else {}
        tables = reader.raw_tables(include_steps=False, include_unfinished=True)
    foreign = bool(len(tables["sessions"]) and (tables["sessions"]["status"] != "imported").any())
    return imports, files, foreign


def import_tips2020(root: Path | str, data_dir: Path | str, *, keep_duplicate_tlx: bool = False,
                    reimport: bool = False) -> ImportResult:
    """Import the folder ``root`` into the store in ``data_dir`` (see the module docstring)."""
    started = time.perf_counter()
    root, data_dir = Path(root).resolve(), Path(data_dir)
    files = manifest(root)
    digest = files_digest(files)
    options = {"keep_duplicate_tlx": keep_duplicate_tlx}
    imports, previous, foreign = _previous_import(data_dir)
    if foreign:
        raise StoreError(f"{data_dir} holds a study run by this platform; import into a new --data-dir")
    if imports:
        latest = imports[-1]
        same_options = latest["options"] == _options_json(options)
        if latest["files_sha256"] == digest and same_options:
            return ImportResult(data_dir, True, int(latest["id"]), {}, [], [], time.perf_counter() - started)
        if not reimport:
            now = {f.rel: f.sha256 for f in files}
            changed = sorted(p for p in now if p in previous and previous[p] != now[p])
            added = sorted(set(now) - set(previous))
            removed = sorted(set(previous) - set(now))
            what = "; ".join(part for part in (
                f"changed: {_few(changed)}" if changed else "", f"added: {_few(added)}" if added else "",
                f"removed: {_few(removed)}" if removed else "",
                "" if same_options else f"other options (then {latest['options']})") if part)
            raise StoreError(f"{data_dir} holds an import of {latest['source']} that differs from {root} ({what}); "
                             "pass --reimport to import it as new attempts (the old ones are kept)")
    plan = build_plan(root, files, keep_duplicate_tlx)
    store = Store(data_dir)
    try:
        import_id, counts = write_plan(store, plan, str(root), digest, options)
    except sqlite3.DatabaseError as exc:  # a combination of files the plan did not foresee; rolled back
        raise StoreError(f"{data_dir}: the import of {root} could not be written ({exc}); nothing was written") \
            from None
    finally:
        store.close()
    skipped = [(f.rel, f.reason) for f in plan.files if f.status == "skipped"]
    notes = list(plan.notes) + [f"{r.source}: {n}" for r in plan.runs for n in r.notes]
    return ImportResult(data_dir, False, import_id, counts, skipped, notes, time.perf_counter() - started)


def _options_json(options: dict[str, Any]) -> str:
    return json.dumps(options, sort_keys=True)


def _few(paths: list[str], n: int = 3) -> str:
    return ", ".join(paths[:n]) + (f" and {len(paths) - n} more" if len(paths) > n else "")

