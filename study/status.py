"""Completeness of a study: per set (participant, task) and condition, what is stored (read-only)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from study import design
from study.protocol import Protocol
from study.store import StoreReader


def participant_status(protocol: Protocol, data_dir: Path | str) -> list[dict[str, Any]]:
    """One row per set (participant, task) of the protocol: attempt, per-condition progress, TLX, step timing.

    A condition cell reads e.g. ``12/50 done`` (completed, 12 episodes), ``3/50 ended early`` (the
    participant ended it), ``3/50 running`` or ``-``; the denominator is the session's episodes per
    condition (``--max-episodes``, else the protocol's).
    """
    reader: StoreReader | None = StoreReader(data_dir)  # no store: StoreError saying so
    rows = []
    try:
        for pid, task in protocol.sets():
            a = design.assign(protocol, pid, task)
            row: dict[str, Any] = {"participant": pid, "task": a.task, "order": " -> ".join(a.conditions),
                                   "attempt": "-", "conditions": {c.id: "-" for c in protocol.conditions},
                                   "tlx": "-", "timing": "-"}
            rows.append(row)
            att = reader.latest_attempt(pid, task) if reader is not None else None
            if att is None:
                continue
            attempt = att["attempt"]
            row["attempt"] = f"{attempt} {att['status']}" + (" (sim)" if att["simulated"] else "")
            max_eps = reader.max_episodes(pid, task, attempt) or protocol.episodes.max_per_condition
            if protocol.counterbalancing == "recorded":  # no plan: the order the data record
                row["order"] = " -> ".join(c["condition"] for c in reader.conditions(pid, task, attempt)
                                           if c["condition"] in row["conditions"])
            for c in reader.conditions(pid, task, attempt):
                if c["condition"] in row["conditions"]:
                    n = reader.completed_count(pid, task, attempt, c["condition"])
                    state = "running" if c["status"] != "completed" else \
                        "ended early" if c["stop_reason"] == "participant" else "done"
                    row["conditions"][c["condition"]] = f"{n}/{max_eps} {state}"
            row["tlx"] = f"{reader.questionnaire_count(pid, task, attempt)}/{len(protocol.conditions)}"
            timings = reader.episode_timings(pid, task, attempt)
            periods = [t["step_period_ms"] for t in timings if "step_period_ms" in t]
            if periods and not att["simulated"]:
                jitter = max(t.get("step_jitter_p99_ms", 0.0) for t in timings)
                latency = [t["latency_ms"] for t in timings if "latency_ms" in t]
                row["timing"] = (f"{np.mean(periods):.1f} ms/step, p99 jitter {jitter:.1f} ms"
                                 + (f", latency {np.mean(latency):.0f} ms" if latency else ""))
    finally:
        if reader is not None:
            reader.close()
    return rows
