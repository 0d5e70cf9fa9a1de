"""The report's "data quality" section: what the data hold and lack, before anything is concluded.

For every study: sets (participant, task) per task against the protocol's plan and the paper's
8 / 8 / 6, who did several tasks, sets without NASA-TLX, episodes per condition. For imported data
also: how every questionnaire submission was matched to a set (time, set, gap; duplicates,
unmatched and ambiguous ones), the runs outside the design, the notes the importer made on each
run, the files skipped and why, and what the data cannot show at all.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pandas as pd

from analysis.figures import task_name
from analysis.load import StudyData
from analysis.sections import ReportSection, SectionTable
from tips.agents import LEARNING_METHODS

PAPER_SETS = {"cartpole": 8, "reacher": 8, "lunarlander": 6}  # "22 sets of experiments, with 8, 8 and 6"


def section(data: StudyData, m: dict[str, Any]) -> ReportSection:
    """The section for ``data`` (``m``: `analysis.report.compute_metrics`)."""
    out = ReportSection("data-quality", "Data quality", "after_completeness")
    sets = sets_per_task(data)
    several = several_tasks(data)
    out.paragraphs.append(
        f"The unit of analysis is the set (participant, task): {int(sets['sets'].sum())} sets from "
        f"{data.attempts['participant'].nunique()} participants"
        + (f"; {len(several)} participant{'s' if len(several) != 1 else ''} did several tasks "
           f"({'; '.join(f'{p}: {ts}' for p, ts in several.items())})" if several else "")
        + ". Within a task each participant has at most one set, so within-task tests pair by participant.")
    out.tables.append(SectionTable(
        "dq_sets", "Sets per task: in the data, planned by the protocol, and in the paper (\"22 sets of "
        "experiments, with 8, 8 and 6 participants\").", sets,
        {"task_name": "Task", "sets": "Sets in the data", "planned": "Planned (protocol)", "paper": "Paper",
         "participants": "Participants"}))
    out.items += no_tlx(data)
    limit = data.protocol.episodes.max_per_condition
    out.tables.append(SectionTable("dq_episodes", "Episodes per condition (designed runs used by the analysis): "
                                   "how many sets, episodes per set, and which parts of an episode are recorded.",
                                   episodes_per_condition(data, m),
                                   {"task_name": "Task", "condition": "Condition", "sets": "Sets",
                                    "episodes_min": "Episodes min", "episodes_median": "Median",
                                    "episodes_max": "Max", "over_limit": f"Sets over {limit}",
                                    "with_return": "With return", "with_rollouts": "With evaluation rollouts",
                                    "with_feedback_rate": "With feedback rate", "with_steps": "With steps"},
                                   digits={"episodes_median": 1}))
    if data.is_imported:
        _imported(data, out)
    return out


def sets_per_task(data: StudyData) -> pd.DataFrame:
    """task, task_name, sets (with data), planned, paper, participants (ids)."""
    protocol = data.protocol
    planned = pd.Series([t for _, t in protocol.sets()]).value_counts()
    rows = []
    tasks = list(dict.fromkeys([g.task for g in protocol.tasks] + list(PAPER_SETS)))
    for task in tasks:
        have = data.attempts[data.attempts["task"] == task]["participant"]
        rows.append({"task": task, "task_name": task_name(task), "sets": len(have),
                     "planned": int(planned.get(task, 0)), "paper": PAPER_SETS.get(task, np.nan),
                     "participants": ", ".join(map(str, sorted(int(p) for p in have))) or "none"})
    return pd.DataFrame(rows)


def several_tasks(data: StudyData) -> dict[int, str]:
    """Participants with sets in several tasks -> their tasks."""
    rank = {t: i for i, t in enumerate(PAPER_SETS)}
    by = data.attempts.groupby("participant")["task"].apply(lambda t: sorted(set(t), key=lambda x: (rank.get(x, 9), x)))
    return {int(p): ", ".join(ts) for p, ts in by.items() if len(ts) > 1}


def no_tlx(data: StudyData) -> list[str]:
    """One sentence per set with data but without (all) NASA-TLX answers."""
    answered = data.questionnaires.groupby(["participant", "task"]).size()
    n = len(data.protocol.conditions)
    out = []
    for r in data.attempts.itertuples():
        k = int(answered.get((r.participant, r.task), 0))
        if k < n:
            out.append(f"Set {r.participant} ({task_name(r.task)}) has NASA-TLX answers for {k} of {n} conditions"
                       + (" (no questionnaire submission was matched to it)" if data.is_imported and k == 0 else "")
                       + ".")
    return out or ["Every set with data has NASA-TLX answers for every condition."]


def episodes_per_condition(data: StudyData, m: dict[str, Any]) -> pd.DataFrame:
    """Per task and condition: sets, episodes per set (min, median, max), sets over the limit, and how many
    episodes have a return, evaluation rollouts, a feedback rate and stored steps."""
    e = m["episodes"]
    limit = data.protocol.episodes.max_per_condition
    rollouts = data.evaluations.assign(n_rollouts=data.evaluations["returns"].map(lambda s: len(json.loads(s))))
    e = e.merge(rollouts[["participant", "task", "condition", "episode", "n_rollouts"]].assign(
        episode=lambda f: f["episode"] + 1), on=["participant", "task", "condition", "episode"], how="left")
    counts = data.step_counts if data.step_counts is not None else pd.DataFrame(
        columns=["participant", "task", "condition", "episode", "status", "steps"])
    done = counts[counts["status"] == "completed"].assign(episode=lambda f: f["episode"] + 1)
    e = e.merge(done[["participant", "task", "condition", "episode", "steps"]],
                on=["participant", "task", "condition", "episode"], how="left")
    rows = []
    for (task, condition), g in e.groupby(["task", "condition"], sort=False):
        per_set = g.groupby("participant").size()
        rows.append({"task": task, "task_name": task_name(task), "condition": condition, "sets": len(per_set),
                     "episodes_min": int(per_set.min()), "episodes_median": float(per_set.median()),
                     "episodes_max": int(per_set.max()), "over_limit": int((per_set > limit).sum()),
                     "with_return": int(g["return"].notna().sum()),
                     "with_rollouts": int((g["n_rollouts"].fillna(0) > 0).sum()),
                     "with_feedback_rate": int(g["feedback_rate"].notna().sum()),
                     "with_steps": int((g["steps"].fillna(0) > 0).sum()), "episodes": len(g)})
    frame = pd.DataFrame(rows, columns=["task", "task_name", "condition", "sets", "episodes_min", "episodes_median",
                                        "episodes_max", "over_limit", "with_return", "with_rollouts",
                                        "with_feedback_rate", "with_steps", "episodes"])
    tasks = list(dict.fromkeys(g.task for g in data.protocol.tasks))
    conditions = [c.id for c in data.protocol.conditions]
    order = frame["task"].map(tasks.index) * 100 + frame["condition"].map(conditions.index)
    return frame.iloc[order.argsort(kind="stable")].reset_index(drop=True)


def tlx_matches(data: StudyData) -> pd.DataFrame:
    """The match table of the imported questionnaire submissions."""
    subs = data.imported.get("tlx_submissions", pd.DataFrame())
    if subs.empty:
        return pd.DataFrame(columns=["row", "submitted", "stamp", "task_name", "status", "set", "gap_minutes",
                                     "duplicate_of", "candidates"])

    def candidates(text: str) -> str:
        return "; ".join(f"{c['participant']} ({c['gap_minutes']:+.1f} min)" for c in json.loads(text)) or "none"

    return subs.assign(
        task_name=subs["task"].map(task_name), submitted=subs["submitted"].str[:16].str.replace("T", " "),
        set=[f"{int(p)} ({task_name(t)})" if pd.notna(p) else "" for p, t in zip(subs["participant"], subs["task"],
                                                                                 strict=True)],
        candidates=subs["candidates"].map(candidates))


def _imported(data: StudyData, out: ReportSection) -> None:
    imp = data.imported
    source = imp["imports"].iloc[-1]
    out.paragraphs.append(
        f"Imported by {source['importer_version']} from {source['source']}"
        + (f" (git commit {source['source_git_commit']})" if isinstance(source["source_git_commit"], str) else "")
        + f" on {source['imported'][:10]}; files: sha256 {source['files_sha256'][:12]}... over "
        f"{len(imp['import_files'])} files (every file's sha256 is in the store).")
    matches = tlx_matches(data)
    if len(matches):
        status = matches["status"].value_counts()
        gaps = matches.loc[matches["status"] == "matched", "gap_minutes"].astype(float)
        out.paragraphs.append(
            f"NASA-TLX: {len(matches)} form submissions; " + ", ".join(f"{n} {k}" for k, n in status.items())
            + ". The sheet has no participant column: each submission is matched to a set of its task whose last "
            "run started between 3 hours before and 30 minutes after it (one submission per set, the assignment "
            "with the smallest total gap). Exact duplicates (same task, same 24 answers) are left out, and so is an "
            "ambiguous submission (another set without a submission fits it as well). "
            + (f"Matched gaps: {gaps.min():+.1f} to {gaps.max():+.1f} minutes (median {gaps.median():+.1f}); a "
               "negative gap is a form stamped before its set's last run started (the form's and the lab's "
               "clocks differed)." if len(gaps) else "No submission was matched."))
        out.tables.append(SectionTable(
            "dq_tlx_matches", "Every questionnaire submission: when (UTC), its task, what became of it, the set it "
            "was matched to and the gap to that set's last run; the candidate sets within the window.", matches,
            {"row": "Row", "submitted": "Submitted (UTC)", "stamp": "As written", "task_name": "Task",
             "status": "Status", "set": "Set", "gap_minutes": "Gap (min)", "duplicate_of": "Duplicate of row",
             "candidates": "Candidates"}, digits={"gap_minutes": 1, "duplicate_of": 0}))
    runs = imp["runs"]
    outside = runs[runs["role"] != "design"]
    out.tables.append(SectionTable(
        "dq_outside", "Runs outside the design: imported and labelled, not analysed as conditions (the analysis "
        "uses the first designed run of each condition).",
        outside.assign(task_name=outside["task"].map(task_name)),
        {"participant": "Participant", "task_name": "Task", "condition": "Stored as", "role": "Why", "source": "Source",
         "started": "Started (UTC)", "episodes": "Episodes"}))
    noted = runs[runs["note"].astype(str) != ""]
    notes = pd.DataFrame([{"source": r.source, "note": n} for r in noted.itertuples() for n in str(r.note).split("; ")])
    out.tables.append(SectionTable("dq_run_notes", "What the importer noted on each run (how much of each "
                                   "episode the files record, how the teleoperation steps were split).",
                                   notes if len(notes) else pd.DataFrame(columns=["source", "note"]),
                                   {"source": "Run", "note": "Note"}))
    files = imp["import_files"]
    kinds = files.groupby(["status", "kind"]).size().rename("files").reset_index()
    out.tables.append(SectionTable("dq_files", "Every source file, by what it is and whether it was imported.",
                                   kinds, {"status": "Status", "kind": "Kind", "files": "Files"}))
    skipped = files[files["status"] == "skipped"]
    out.tables.append(SectionTable("dq_skipped", "Files skipped, and why.", skipped,
                                   {"path": "File", "kind": "Kind", "reason": "Reason"}))
    out.items += not_available(data)


def not_available(data: StudyData) -> list[str]:
    """What these imported data cannot show, one sentence each."""
    items = []
    counts = data.step_counts if data.step_counts is not None else pd.DataFrame(columns=["condition", "steps"])
    learning = [c.id for c in data.protocol.conditions if c.method in LEARNING_METHODS]
    if not counts[counts["condition"].isin(learning)]["steps"].sum():
        items.append("No steps of training episodes (TIPS, D-COACH): the 2020 logs hold per episode the evaluation, "
                     "the feedback rate and the episode's return, not its states, actions or feedback. Anything "
                     "that needs them (how the lander flew, when feedback was given) cannot be computed.")
    recordings = counts[counts["status"] == "recording"]
    if len(recordings):
        items.append(f"{len(recordings)} teleoperation runs recorded only some steps (the 2020 code kept the steps "
                     "with a key pressed): their steps cannot be assigned to episodes. BC* and GAIL* use all of a "
                     "run's recorded steps there, the selection of the 2020 code, instead of the successful episodes.")
    if (data.episodes["seed"] < 0).all():
        items.append("No environment seeds: the 2020 code seeded numpy only, so the runs cannot be replayed and the "
                     "claim \"the same random seed is used for all four experiments\" cannot be checked.")
    teaching = data.episodes.merge(data.conditions[["participant", "task", "condition", "method"]],
                                   on=["participant", "task", "condition"])
    teaching = teaching[teaching["method"].isin(LEARNING_METHODS)]
    if len(teaching) and teaching["length"].isna().all():
        items.append("No episode lengths of training episodes, and no per-step feedback: the feedback rate is "
                     "the share the logs give, and only where they give it.")
    if not data.protocol.questionnaire.tlx.pairwise:
        items.append("No NASA-TLX pairwise weights: only the raw TLX can be computed.")
    return items
