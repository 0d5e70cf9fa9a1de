"""The store as tidy pandas tables (read-only): what `study export` writes and the analysis reads.

Vectors stored as blobs become one column per dimension (``obs_0``, ``action_1``, ``feedback_0``);
rows are keyed by (participant, attempt, condition, episode[, t]), never by internal row ids.
Only completed episodes are included unless ``include_unfinished`` is set.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from study.store import open_readonly

EPISODE_KEY = ["participant", "attempt", "condition", "episode"]


def _vectors(blobs: pd.Series, prefix: str, dtype: type) -> pd.DataFrame:
    """Blob column -> one column per dimension (NaN where the blob is NULL)."""
    arrays = [None if b is None else np.frombuffer(b, dtype=dtype) for b in blobs]
    width = max((len(a) for a in arrays if a is not None), default=0)
    out = np.full((len(arrays), width), np.nan)
    for i, a in enumerate(arrays):
        if a is not None:
            out[i, : len(a)] = a
    return pd.DataFrame(out, columns=[f"{prefix}_{j}" for j in range(width)], index=blobs.index)


def load_tables(data_dir: Path | str, include_steps: bool = True,
                include_unfinished: bool = False) -> dict[str, pd.DataFrame]:
    """participants, attempts, sessions, conditions, episodes, evaluations, questionnaires, steps, events."""
    db = open_readonly(data_dir)
    try:
        q = lambda sql: pd.read_sql_query(sql, db)  # noqa: E731
        status = "" if include_unfinished else "WHERE e.status = 'completed'"
        tables = {
            "participants": q("SELECT * FROM participants ORDER BY participant"),
            "attempts": q("SELECT * FROM attempts ORDER BY participant, attempt"),
            "sessions": q("SELECT * FROM sessions ORDER BY id"),
            "conditions": q("SELECT * FROM conditions ORDER BY participant, attempt, position"),
            "episodes": q(f"SELECT e.* FROM episodes e {status} ORDER BY participant, attempt, condition, episode, id"),
            "evaluations": q(
                "SELECT e.participant, e.attempt, e.condition, e.episode, v.mean_return, v.returns, v.seeds "
                "FROM evaluations v JOIN episodes e ON e.id = v.episode_id "
                "ORDER BY e.participant, e.attempt, e.condition, e.episode"),
            "questionnaires": q("SELECT * FROM questionnaires ORDER BY participant, attempt, condition"),
            "events": q("SELECT * FROM events ORDER BY id"),
            "protocol_versions": q("SELECT hash, name, first_used, text FROM protocol_versions ORDER BY first_used"),
        }
        for table in ("participants",):
            tables[table]["conditions"] = tables[table]["conditions"].map(lambda s: " -> ".join(json.loads(s)))
        if include_steps:
            steps = q(f"SELECT e.participant, e.attempt, e.condition, e.episode, e.status AS episode_status, s.* "
                      f"FROM steps s JOIN episodes e ON e.id = s.episode_id {status} "
                      f"ORDER BY e.participant, e.attempt, e.condition, e.episode, e.id, s.t")
            vectors = [_vectors(steps.pop(col), col, dt) for col, dt in
                       (("obs", np.float32), ("action", np.float32), ("feedback", np.int8))]
            tables["steps"] = pd.concat([steps.drop(columns=["episode_id"]), *vectors], axis=1)
        timing = tables["episodes"].pop("timing").map(lambda s: json.loads(s) if s else {})
        tables["episodes"] = pd.concat([tables["episodes"].drop(columns=["id", "session_id"]),
                                        pd.DataFrame(list(timing), index=timing.index)], axis=1)
        return tables
    finally:
        db.close()


def questionnaire_long(questionnaires: pd.DataFrame) -> pd.DataFrame:
    """One row per rating: participant, attempt, condition, scale, item, value."""
    rows = []
    for r in questionnaires.itertuples():
        answers = json.loads(r.answers)
        for item, value in answers["ratings"].items():
            rows.append({"participant": r.participant, "attempt": r.attempt, "condition": r.condition,
                         "instrument": r.instrument, "scale": r.scale, "item": item, "value": value})
    return pd.DataFrame(rows)
