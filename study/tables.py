"""The store as tidy pandas tables (read-only): what `study export` writes and the analysis reads.

Vectors stored as blobs become one column per dimension (``obs_0``, ``action_1``, ``feedback_0``);
rows are keyed by (participant, task, attempt, condition, episode[, t]), never by internal row ids:
the unit is the set (participant, task).
Only completed episodes are included unless ``include_unfinished`` is set.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from study.store import StoreReader

EPISODE_KEY = ["participant", "task", "attempt", "condition", "episode"]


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
    with StoreReader(data_dir) as reader:
        tables = reader.raw_tables(include_steps, include_unfinished)
    tables["participants"]["conditions"] = tables["participants"]["conditions"].map(
        lambda s: " -> ".join(json.loads(s)))
    if include_steps:
        steps = tables["steps"]
        vectors = [_vectors(steps.pop(col), col, dt) for col, dt in
                   (("obs", np.float32), ("action", np.float32), ("feedback", np.int8))]
        tables["steps"] = pd.concat([steps.drop(columns=["episode_id"]), *vectors], axis=1)
    timing = tables["episodes"].pop("timing").map(lambda s: json.loads(s) if s else {})
    tables["episodes"] = pd.concat([tables["episodes"].drop(columns=["id", "session_id"]),
                                    pd.DataFrame(list(timing), index=timing.index)], axis=1)
    return tables


def questionnaire_long(questionnaires: pd.DataFrame) -> pd.DataFrame:
    """One row per rating: participant, task, attempt, condition, scale, item, value."""
    rows = []
    for r in questionnaires.itertuples():
        answers = json.loads(r.answers)
        for item, value in answers["ratings"].items():
            rows.append({"participant": r.participant, "task": r.task, "attempt": r.attempt, "condition": r.condition,
                         "instrument": r.instrument, "scale": r.scale, "item": item, "value": value})
    return pd.DataFrame(rows)
