"""`calibrate_store`: from an imported store of people to a profile file, with the fit's record beside it.

Writes, next to ``out`` (e.g. ``protocols/calibrated-2020.yaml``):

- ``out``: the profile (`study.teacher_profile`), with a header saying how it was fitted;
- ``<stem>.fit.json``: the people's targets beside the check simulation's, with the losses;
- ``<stem>.optuna.db``: the Optuna studies (running again resumes them). One fit at a time writes it:
  a second `study calibrate` into the same storage while one runs is refused.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from analysis.calibration import fit, targets
from analysis.load import load_study
from study.errors import UsageError
from study.store import StoreError
from tips.tasks import get_task

NEEDED = ("teleop_action", "teleop_state", "dcoach", "tips")


def fit_record_path(profile: Path) -> Path:
    """Where the fit's record of a profile lies: NAME.fit.json beside NAME.yaml."""
    return profile.with_suffix(".fit.json")


@dataclass
class CalibrationRun:
    out: Path
    fit_json: Path
    storage: Path
    calibration: fit.Calibration


def _store(data_dir: Path) -> Any:
    if not (data_dir / "study.db").is_file():
        raise StoreError(f"{data_dir}: no study store here (expected {data_dir / 'study.db'}, written by "
                         "`study import tips2020 PATH --data-dir DIR`)")
    data = load_study(data_dir, include_steps=True)  # teleoperation's recorded steps: a fit target
    if not data.is_imported:
        raise StoreError(f"{data_dir / 'study.db'}: not an imported store of people (it was written by "
                         "`study run` / `study simulate`); calibrate on real people's data from `study import`")
    return data


def provenance(data: Any) -> list[dict[str, Any]]:
    """What identifies the people's data whatever folder holds the store: per import its format, source,
    source commit, the digest over its files and the importer's version."""
    keep = ["format", "source", "source_git_commit", "files_sha256", "importer_version"]
    rows = data.imported["imports"].sort_values("id")[keep].to_dict("records")
    return [{k: (None if pd.isna(v) else str(v)) for k, v in row.items()} for row in rows]


def people_frames(data_dir: Path, tasks: list[str] | None = None) -> tuple[Any, pd.DataFrame, pd.DataFrame, list[str]]:
    """(StudyData, episodes, tlx, tasks) of an imported store; StoreError naming the path otherwise."""
    data = _store(data_dir)
    episodes, tlx = targets.people_episodes(data)
    have = [t for t in dict.fromkeys(episodes["task"])]
    chosen = tasks if tasks else have
    for t in chosen:
        if t not in have:
            raise StoreError(f"{data_dir / 'study.db'}: no sets of task {t!r}; the store has: {', '.join(have)}")
        conditions = set(episodes.loc[episodes["task"] == t, "condition"])
        missing = [c for c in NEEDED if c not in conditions]
        if missing:
            raise StoreError(f"{data_dir / 'study.db'}: task {t!r} has no episodes of {', '.join(missing)}; "
                             f"calibration needs every condition of {', '.join(NEEDED)}")
    return data, episodes[episodes["task"].isin(chosen)], tlx[tlx["task"].isin(chosen)], chosen


def calibrate_store(data_dir: Path | str, out: Path | str, settings: fit.Settings, tasks: list[str] | None = None,
                    progress: Any = None) -> CalibrationRun:
    """Fit simulated participants to the people of ``data_dir`` and write the profile to ``out``."""
    data_dir, out = Path(data_dir), Path(out)
    if out.suffix not in (".yaml", ".yml"):
        raise UsageError(f"--out {out}: expected a .yaml file (the profile a protocol names)")
    if not out.parent.is_dir():
        raise UsageError(f"--out {out}: the directory {out.parent} does not exist")
    data, episodes, tlx, chosen = people_frames(data_dir, tasks)
    protocol = data.protocol
    overrides = {g.task: dict(g.overrides) for g in protocol.tasks if g.task in chosen}
    task_objects = {t: get_task(t, **overrides[t]) for t in chosen}
    storage = out.with_suffix(".optuna.db")
    steps = data.steps[data.steps["task"].isin(chosen)] if data.steps is not None else None
    with sole_writer(storage):
        result = fit.calibrate(episodes, tlx, task_objects, overrides, protocol.episodes.max_per_condition, storage,
                               settings, on_stage=progress, steps=steps)
    imports = provenance(data)
    result.profile["calibration"]["data"] = str(data_dir)
    result.profile["calibration"]["imports"] = imports
    sets = ', '.join(f'{t} {n} sets' for t, n in result.profile['calibration']['sets'].items())
    sources = "; ".join(f"{i['format']} import of {i['source']}, files sha256 {i['files_sha256'][:16]}"
                        for i in imports)
    header = (
        "# Simulated participants calibrated on people by `study calibrate` (do not edit by hand: run it again).\n"
        f"# Data: {data_dir} ({sets}): {sources}.\n"
        "# Fit targets only: teleoperation returns and keys (agreement with the perceived rule, but in Reacher's\n"
        "# state space; its lag in action space and CartPole's state space) per space, episodes taught and\n"
        "# feedback rates per method, NASA-TLX per subscale and condition. Never the outcomes of teaching (policy\n"
        "# performance, learning curves, BC): those are what this profile predicts. Per task and feedback space\n"
        "# one teacher (the same perception for teleoperation and teaching), its spread between people\n"
        "# (variation), the TLX model.\n"
    )
    out.write_text(header + yaml.safe_dump(result.profile, sort_keys=False), encoding="utf-8")
    fit_json = fit_record_path(out)
    fit_json.write_text(json.dumps({
        "settings": result.profile["calibration"]["settings"], "seconds": result.seconds,
        "studies": [{"name": s.name, "loss": s.loss, "trials": s.trials, "resumed": s.resumed, "seconds": s.seconds,
                     "selected": s.selected, "trial_loss": s.trial_loss, "parts": s.values}
                    for s in result.studies],
        "check": [{k: _plain(v) for k, v in row.items()} for row in result.check.to_dict(orient="records")],
    }, indent=1), encoding="utf-8")
    return CalibrationRun(out, fit_json, storage, result)


@contextmanager
def sole_writer(storage: Path) -> Iterator[None]:
    """Hold an exclusive lock on the fit's storage file while fitting; UsageError if another process holds it.

    Two fits into one storage would run the same studies at once and mix their trials. The lock is a
    ``flock`` on the file itself, which SQLite's own (POSIX) locks do not interact with on Linux; it is
    let go when the fit ends or its process dies.
    """
    fd = os.open(storage, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UsageError(f"{storage}: another `study calibrate` is fitting into this storage now; wait for it "
                             "to end, or give --out another path") from None
        yield
    finally:
        # closing any descriptor of a file drops this process's POSIX locks on it, SQLite's too: so only
        # here, after the fit, when no transaction of this process is open
        os.close(fd)


def _plain(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if hasattr(v, "item"):
        return v.item()
    return v
