"""Completeness of a study: per participant and condition, what is stored (read-only)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from study import design
from study.protocol import Protocol
from study.store import StoreError, open_readonly


def participant_status(protocol: Protocol, data_dir: Path | str) -> list[dict[str, Any]]:
    """One row per participant of the protocol: attempt, per-condition progress, TLX, step timing.

    A condition cell reads e.g. ``12/50 done`` (completed, 12 episodes), ``3/50 running`` or ``-``.
    """
    try:
        db = open_readonly(data_dir)
    except StoreError:
        db = None
    rows = []
    try:
        for pid in protocol.participant_ids():
            a = design.assign(protocol, pid)
            row: dict[str, Any] = {"participant": pid, "task": a.task, "order": " -> ".join(a.conditions),
                                   "attempt": "-", "conditions": {c.id: "-" for c in protocol.conditions},
                                   "tlx": "-", "timing": "-"}
            rows.append(row)
            if db is None:
                continue
            att = db.execute("SELECT * FROM attempts WHERE participant = ? ORDER BY attempt DESC LIMIT 1",
                             (pid,)).fetchone()
            if att is None:
                continue
            attempt = att["attempt"]
            row["attempt"] = f"{attempt} {att['status']}" + (" (sim)" if att["simulated"] else "")
            max_eps = protocol.episodes.max_per_condition
            for c in db.execute("SELECT * FROM conditions WHERE participant = ? AND attempt = ?", (pid, attempt)):
                n = db.execute("SELECT COUNT(*) FROM episodes WHERE participant = ? AND attempt = ? AND condition = ? "
                               "AND status = 'completed'", (pid, attempt, c["condition"])).fetchone()[0]
                if c["condition"] in row["conditions"]:
                    state = "done" if c["status"] == "completed" else "running"
                    row["conditions"][c["condition"]] = f"{n}/{max_eps} {state}"
            n_tlx = db.execute("SELECT COUNT(*) FROM questionnaires WHERE participant = ? AND attempt = ?",
                               (pid, attempt)).fetchone()[0]
            row["tlx"] = f"{n_tlx}/{len(protocol.conditions)}"
            timings = [json.loads(t[0]) for t in db.execute(
                "SELECT timing FROM episodes WHERE participant = ? AND attempt = ? AND status = 'completed' "
                "AND practice = 0", (pid, attempt)) if t[0]]
            periods = [t["step_period_ms"] for t in timings if "step_period_ms" in t]
            if periods and not att["simulated"]:
                jitter = max(t.get("step_jitter_p99_ms", 0.0) for t in timings)
                latency = [t["latency_ms"] for t in timings if "latency_ms" in t]
                row["timing"] = (f"{np.mean(periods):.1f} ms/step, p99 jitter {jitter:.1f} ms"
                                 + (f", latency {np.mean(latency):.0f} ms" if latency else ""))
    finally:
        if db is not None:
            db.close()
    return rows
