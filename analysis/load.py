"""The store as the analysis sees it: tidy read-only frames of the latest attempts, and the protocol.

`load_study` reads through `study.tables.load_tables` (a read-only SQLite connection; nothing is
ever written into the store) and keeps, per set (participant, task), only the latest attempt;
practice episodes are dropped. Every frame carries ``task``: a participant who did several tasks
has one set per task, and within a task a participant has at most one set.

The protocol is the stored version that the latest session used: the file given on the command
line only says where the data are and which study is meant; if it differs from the stored
version, or if the sessions used several versions, `StudyData.warnings` says so; likewise when the
sessions ran with different library versions or processors (`study.software`).
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from study import software
from study.protocol import Protocol, ProtocolError, parse_protocol
from study.store import IMPORT_TABLES, PRACTICE, StoreError, StoreReader
from study.tables import load_tables, questionnaire_long

ATTEMPT_TABLES = ("conditions", "episodes", "evaluations", "questionnaires", "steps", "sessions")


@dataclass
class StudyData:
    """Everything the analysis reads, keyed by (participant, attempt, condition, episode)."""

    protocol: Protocol
    data_dir: Path
    participants: pd.DataFrame  # one row per set (participant, task)
    attempts: pd.DataFrame  # the latest attempt of each set
    sessions: pd.DataFrame  # sessions of the latest attempts
    all_sessions: pd.DataFrame  # every session (dates, code versions, protocol versions)
    conditions: pd.DataFrame  # practice dropped
    episodes: pd.DataFrame  # completed, practice dropped
    evaluations: pd.DataFrame
    questionnaires: pd.DataFrame
    tlx_long: pd.DataFrame  # one row per rating
    protocol_versions: pd.DataFrame  # hash, name, first_used, sessions (count)
    steps: pd.DataFrame | None = None  # only when asked for (large)
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    imported: dict[str, pd.DataFrame] = field(default_factory=dict)  # study.store.IMPORT_TABLES (may be empty)
    step_counts: pd.DataFrame | None = None  # stored steps per episode row (latest attempts)
    software: list[dict[str, str]] = field(default_factory=list)  # per session that recorded it (study.software)

    @property
    def is_imported(self) -> bool:
        """Whether the data came from `study import` (not run by this platform)."""
        return "imports" in self.imported and len(self.imported["imports"]) > 0

    def tables(self) -> dict[str, pd.DataFrame]:
        """The latest-attempt frames under `study.tables.load_tables`' names (for the baselines)."""
        out = {"participants": self.participants, "attempts": self.attempts, "sessions": self.sessions,
               "conditions": self.conditions, "episodes": self.episodes, "evaluations": self.evaluations,
               "questionnaires": self.questionnaires}
        if self.steps is not None:
            out["steps"] = self.steps
        return out


def _software_records(raw: dict[str, pd.DataFrame]) -> list[dict[str, str]]:
    """The software each session recorded (sessions of older stores and imports recorded none)."""
    events = raw.get("events")
    if events is None or events.empty:
        return []
    return [json.loads(d) for d in events.loc[events["kind"] == "software", "detail"]]


def load_study(data_dir: Path | str, protocol: Protocol | None = None, include_steps: bool = False) -> StudyData:
    """Read a study's store; StoreError (one clear sentence) for a missing, corrupted or empty store.

    ``protocol`` is the one the caller named (its hash is compared with the stored versions).
    """
    data_dir = Path(data_dir)
    try:
        raw = load_tables(data_dir, include_steps=include_steps)
        with StoreReader(data_dir) as reader:
            step_counts = reader.step_counts()
    except (sqlite3.DatabaseError, pd.errors.DatabaseError) as exc:
        raise StoreError(f"{data_dir / 'study.db'} cannot be read as a study database: {exc}") from None
    versions = raw["protocol_versions"]
    if raw["episodes"].empty or versions.empty:
        raise StoreError(f"the study store in {data_dir} holds no completed episodes yet; "
                         "run participants first (study run / study simulate)")
    warnings: list[str] = []
    chosen = _protocol_of_latest_session(raw["sessions"], versions)
    try:
        used = parse_protocol(str(versions.set_index("hash").loc[chosen, "text"]), f"stored protocol {chosen[:12]}")
    except ProtocolError as exc:
        if protocol is None:
            raise StoreError(f"the protocol stored with the data no longer validates: {exc}") from None
        warnings.append(f"the protocol stored with the data ({chosen[:12]}) no longer validates with this code "
                        f"({exc}); the analysis uses the protocol file {protocol.source_path} instead")
        used = protocol
    if protocol is not None and protocol.hash() != chosen and used is not protocol:
        warnings.append(f"the protocol file {protocol.source_path} (hash {protocol.hash()[:12]}) differs from the "
                        f"version the latest sessions used ({chosen[:12]}); the analysis uses the stored version")
    counts = raw["sessions"].groupby("protocol_hash").size()
    versions = versions.drop(columns=["text"]).assign(sessions=versions["hash"].map(counts).fillna(0).astype(int))
    if (versions["sessions"] > 0).sum() > 1:
        listing = "; ".join(f"{r.hash[:12]} ({r.sessions} sessions, first used {r.first_used[:10]})"
                            for r in versions.itertuples() if r.sessions > 0)
        warnings.append(f"the sessions used {int((versions['sessions'] > 0).sum())} protocol versions: {listing}. "
                        f"The analysis uses {chosen[:12]}, the version of the latest session")

    recorded = _software_records(raw)
    mixed = software.differences(recorded)
    if mixed:
        listing = "; ".join(f"{name} " + ", ".join(f"{v} ({n} session{'s' if n != 1 else ''})"
                                                   for v, n in sorted(counts.items()))
                            for name, counts in mixed.items())
        warnings.append(f"the sessions ran with different software: {listing}. The same protocol and seeds can "
                        "give other data with other library versions or processors")

    latest = raw["attempts"].sort_values("attempt").groupby(["participant", "task"]).tail(1)
    notes = ["Only the latest attempt of each set (participant, task) is analysed."]
    earlier = raw["attempts"].groupby(["participant", "task"]).size()
    redone = [f"{int(p)} ({t})" for p, t in earlier[earlier > 1].index]
    if redone:
        notes[0] += (f" Sets {', '.join(redone)} have earlier attempts, which are left out "
                     "(they stay in the store).")
    keep = latest[["participant", "task", "attempt"]]
    frames = {name: _latest(raw[name], keep) for name in ATTEMPT_TABLES if name in raw}
    conditions = frames["conditions"].query("condition != @PRACTICE").reset_index(drop=True)
    episodes = frames["episodes"].query("practice == 0 and condition != @PRACTICE").reset_index(drop=True)
    planned = set(used.sets())
    stray = sorted({(int(p), t) for p, t in zip(raw["participants"]["participant"], raw["participants"]["task"],
                                                strict=True)} - planned)
    if stray:
        warnings.append(f"sets {', '.join(f'{p} ({t})' for p, t in stray)} have data but are not in the "
                        "protocol; they are left out")
        in_plan = lambda f: [(int(p), t) in planned for p, t in zip(f["participant"], f["task"], strict=True)]  # noqa: E731
        episodes = episodes[in_plan(episodes)].reset_index(drop=True)
        conditions = conditions[in_plan(conditions)].reset_index(drop=True)
    known = {c.id for c in used.conditions}
    runs = raw.get("runs")
    labelled = set() if runs is None else set(runs.loc[runs["role"] != "design", "condition"])
    unknown = sorted(set(conditions["condition"]) - known)
    if unknown:
        outside = [c for c in unknown if c in labelled]
        strangers = [c for c in unknown if c not in labelled]
        if outside:
            notes.append(f"Runs outside the design ({', '.join(outside)}: a second run of a condition, or a "
                         "method the design does not have) are in the store and listed under data quality; the "
                         "analysis uses the first designed run of each condition.")
        if strangers:
            warnings.append(f"conditions {', '.join(strangers)} are in the data but not in the protocol; left out")
        conditions = conditions[conditions["condition"].isin(known)].reset_index(drop=True)
        episodes = episodes[episodes["condition"].isin(known)].reset_index(drop=True)
    questionnaires = frames["questionnaires"]
    questionnaires = questionnaires[questionnaires["condition"].isin(known)].reset_index(drop=True)
    steps = frames.get("steps")
    if steps is not None:
        steps = steps[steps["condition"] != PRACTICE].reset_index(drop=True)
    return StudyData(
        protocol=used, data_dir=data_dir, participants=raw["participants"], attempts=latest.reset_index(drop=True),
        sessions=frames["sessions"], all_sessions=raw["sessions"], conditions=conditions, episodes=episodes,
        evaluations=frames["evaluations"].query("condition != @PRACTICE").reset_index(drop=True),
        questionnaires=questionnaires,
        tlx_long=questionnaire_long(questionnaires) if len(questionnaires) else _empty_tlx(),
        protocol_versions=versions, steps=steps, warnings=warnings, notes=notes,
        imported={name: raw[name] for name in IMPORT_TABLES if name in raw}, step_counts=_latest(step_counts, keep),
        software=recorded)


def _protocol_of_latest_session(sessions: pd.DataFrame, versions: pd.DataFrame) -> str:
    if sessions.empty:
        return str(versions["hash"].iloc[-1])
    latest = sessions.sort_values(["started", "id"]).iloc[-1]
    return str(latest["protocol_hash"])


def _latest(frame: pd.DataFrame, keep: pd.DataFrame) -> pd.DataFrame:
    return frame.merge(keep, on=["participant", "task", "attempt"], how="inner").reset_index(drop=True)


def _empty_tlx() -> pd.DataFrame:
    return pd.DataFrame(columns=["participant", "task", "attempt", "condition", "instrument", "scale", "item",
                                 "value"])

