"""BC* and GAIL*: baselines trained per set (participant, task) on that set's successful teleoperation.

As chapter 4.3 of the thesis: a teleoperation episode is successful when its normalised return is
at least ``analysis.success_threshold`` (0.4). For each set (latest attempt) and each method, one
candidate is trained on the demonstrated steps (``demonstrated`` = 1: CartPole's idle random
actions are not) of the successful state-space teleoperation episodes and one on those of
action-space teleoperation, each is evaluated on the set's evaluation seeds (the seeds TIPS and
D-COACH were evaluated on), and the better candidate is reported. Practice episodes are never
used. A set without a successful episode gets a row that says so.

Imported teleoperation whose steps cannot be told apart by episode (`study.store.RECORDING`, e.g.
a log that kept only the steps with a key pressed) is used whole: every recorded step of the run,
as the original study selected them; ``data_selection`` says which rule gave each row's data.

Training runs on a local process pool (spawn). Results are cached in ``cache_dir`` (beside the
report, never in the study's data directory), one JSON file per participant and method, named by
a hash of everything the result depends on: the demonstration arrays, the seeds, the task fields
the training reads, the settings and `CODE_VERSION`.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from study import design
from study.protocol import DEFAULT_GAIL_TIMESTEPS, Protocol
from study.store import PRACTICE, RECORDING
from study.tables import EPISODE_KEY
from tips.agents.gail import GAILConfig
from tips.tasks import Task

if TYPE_CHECKING:
    from study.executors import Executor

CODE_VERSION = "baselines-1"  # bump when training or evaluation changes: old cache entries stop matching
SUCCESSFUL = "successful episodes"
WHOLE_RECORDING = "every recorded step (episodes not identifiable)"
METHODS = ("bc", "gail")
SPACES = ("state", "action")
TELEOP_SPACE = {"teleop_state": "state", "teleop_action": "action"}

NO_TELEOP = "no teleoperation episode"
NO_SUCCESS = "no successful teleoperation episode"
NO_DEMOS = "no demonstrated step in the successful teleoperation episodes"
NOT_IN_PROTOCOL = "participant not in the protocol"

# The task fields that training and evaluation read; anything else (keys, texts, TIPS settings)
# leaves a cached result valid.
TASK_FIELDS = ("name", "env_id", "env_kwargs", "max_steps", "discrete", "obs_dim", "action_dim", "pole_limit_deg",
               "integrator", "fixed_target", "action_fraction", "policy_layers", "policy_lr", "policy_batch",
               "return_range")

COLUMNS = ["participant", "attempt", "task", "method", "status", "source_space", "return_mean", "normalised_return",
           "return_state", "return_action", "n_teleop_state", "n_teleop_action", "n_episodes_state",
           "n_episodes_action", "n_samples", "env_steps", "seconds", "cache", "data_selection"]


@dataclass(frozen=True)
class BaselineSettings:
    """What the baselines depend on besides the data (``Protocol.analysis`` and the evaluation size)."""

    success_threshold: float
    bc_epochs: int
    gail_timesteps: dict[str, int]
    evaluation_rollouts: int
    gail: GAILConfig = field(default_factory=GAILConfig)

    @classmethod
    def from_protocol(cls, protocol: Protocol) -> BaselineSettings:
        a = protocol.analysis
        return cls(success_threshold=a.success_threshold, bc_epochs=a.bc_epochs,
                   gail_timesteps=dict(a.gail_timesteps), evaluation_rollouts=protocol.episodes.evaluation_rollouts)


# --------------------------------------------------------------------------- selecting the data


def successful_episodes(episodes: pd.DataFrame, protocol: Protocol, conditions: pd.DataFrame | None = None,
                        success_threshold: float | None = None) -> pd.DataFrame:
    """The teleoperation episodes (practice excluded), with ``normalised_return`` and ``successful``.

    The method of an episode comes from ``conditions`` (the store's table) when given, else from the
    protocol's condition ids. Adds ``method`` and ``space``; ``successful`` is normalised return >=
    ``success_threshold`` (default: the protocol's). Participants must be in the protocol.
    """
    threshold = protocol.analysis.success_threshold if success_threshold is None else success_threshold
    keep = episodes["condition"] != PRACTICE
    if "practice" in episodes:
        keep &= episodes["practice"] == 0
    eps = episodes[keep]
    if conditions is not None:
        eps = eps.merge(conditions[["participant", "task", "attempt", "condition", "method"]],
                        on=["participant", "task", "attempt", "condition"], how="left")
    else:
        eps = eps.assign(method=[protocol.condition(c).method for c in eps["condition"]])
    eps = eps[eps["method"].isin(list(TELEOP_SPACE))].copy()
    eps["space"] = eps["method"].map(TELEOP_SPACE)
    tasks = {(p, t): protocol.make_task(int(p), t) for p, t in set(zip(eps["participant"], eps["task"], strict=True))}
    eps["normalised_return"] = [float(tasks[(p, t)].normalise_return(r)) if pd.notna(r) else np.nan
                                for p, t, r in zip(eps["participant"], eps["task"], eps["return"], strict=True)]
    eps["successful"] = eps["normalised_return"] >= threshold
    return eps.sort_values(EPISODE_KEY).reset_index(drop=True)


def demonstrations(steps: pd.DataFrame, episodes_subset: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Observations (n, obs_dim) and actions (n, action columns), float32, of the demonstrated steps of
    ``episodes_subset``, in episode and time order.

    Columns that are empty for these steps (a study with tasks of different sizes) are dropped;
    a discrete task's actions are one column of indices.
    """
    keys = episodes_subset[EPISODE_KEY].drop_duplicates()
    sel = steps.merge(keys, on=EPISODE_KEY, how="inner")
    sel = sel[sel["demonstrated"] == 1].sort_values([*EPISODE_KEY, "t"])

    def block(prefix: str) -> np.ndarray:
        cols = sorted((c for c in sel.columns if c.startswith(prefix + "_") and c[len(prefix) + 1:].isdigit()),
                      key=lambda c: int(c[len(prefix) + 1:]))
        values = sel[cols].to_numpy(dtype=np.float64)
        keep = ~np.isnan(values).all(axis=0) if len(values) else np.ones(len(cols), dtype=bool)
        values = values[:, keep]
        if np.isnan(values).any():
            raise ValueError(f"steps with missing {prefix} values in the demonstrations")
        return np.ascontiguousarray(values, dtype=np.float32)

    return block("obs"), block("action")


# --------------------------------------------------------------------------- training jobs


@dataclass
class _Job:
    participant: int
    attempt: int
    task: Task
    method: str
    data: dict[str, tuple[np.ndarray, np.ndarray]]  # space -> (obs, actions)
    eval_seeds: tuple[int, ...]
    train_seeds: dict[str, int]  # space -> seed
    bc_epochs: int
    gail_timesteps: int
    gail: GAILConfig

    def key(self) -> str:
        """Hash of everything the result depends on."""
        import gymnasium
        import stable_baselines3
        import torch

        settings: dict[str, Any] = {"bc_epochs": self.bc_epochs} if self.method == "bc" else {
            "gail_timesteps": self.gail_timesteps, "gail": self.gail.as_dict()}
        meta = {"code": CODE_VERSION, "method": self.method,
                "task": {f: getattr(self.task, f) for f in TASK_FIELDS}, "settings": settings,
                "eval_seeds": list(self.eval_seeds), "train_seeds": self.train_seeds,
                "versions": [torch.__version__, stable_baselines3.__version__, gymnasium.__version__, np.__version__]}
        h = hashlib.sha256(json.dumps(meta, sort_keys=True, default=str).encode())
        for space in sorted(self.data):
            for array in self.data[space]:
                h.update(f"{space}:{array.dtype}:{array.shape}".encode())
                h.update(np.ascontiguousarray(array).tobytes())
        return h.hexdigest()


def _worker_init() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    import torch

    torch.set_num_threads(1)


def _train(job: _Job) -> dict[str, Any]:
    """Train and evaluate each candidate of one participant and method (runs in a worker)."""
    _worker_init()
    from tips.agents.bc import train_bc
    from tips.agents.gail import train_gail
    from tips.rollout import Evaluator

    candidates = {}
    for space, (obs, actions) in job.data.items():
        t0 = time.perf_counter()
        if job.method == "bc":
            policy = train_bc(job.task, obs, actions, job.bc_epochs, job.train_seeds[space])
            env_steps = 0
        else:
            policy = train_gail(job.task, obs, actions, job.gail_timesteps, job.train_seeds[space], job.gail)
            env_steps = policy.timesteps
        evaluator = Evaluator(job.task, job.eval_seeds)
        returns = evaluator.returns(policy.policy)
        evaluator.close()
        candidates[space] = {"returns": [float(r) for r in returns], "return_mean": float(np.mean(returns)),
                             "n_samples": len(obs), "env_steps": int(env_steps),
                             "seconds": time.perf_counter() - t0}
    return {"candidates": candidates}


def _write_atomic(path: Path, payload: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(payload, f, indent=1)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _read_cache(path: Path, key: str) -> dict[str, Any] | None:
    try:
        payload = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return payload if payload.get("key") == key else None


# --------------------------------------------------------------------------- the table


def compute_baselines(protocol: Protocol, tables: dict[str, pd.DataFrame], cache_dir: Path, workers: int = 2,
                      progress: Callable[[str], None] | None = None, settings: BaselineSettings | None = None,
                      data_dir: Path | None = None, executor: Executor | None = None) -> pd.DataFrame:
    """One row per set (participant, task; latest attempt) and method (bc, gail): the reported baseline.

    ``tables``: `study.tables.load_tables` of the study (with steps). ``settings`` default to the
    protocol's. Candidates not in ``cache_dir`` are trained on ``executor`` (a process pool or a Ray
    cluster: `study.executors`; the results are written to the cache here), else on ``workers``
    processes (0: in this process); ``progress`` gets one line per finished set and method. ``data_dir``, when
    given, is checked not to contain ``cache_dir``. Columns: `COLUMNS`; ``status`` is "ok" or why
    there is no baseline (then the counts say why); ``return_state`` / ``return_action`` are NaN for a
    space without data; ``seconds`` is the training and evaluation time of both candidates when they
    were trained (also on a cache hit); ``env_steps`` is GAIL's (0 for BC); ``data_selection`` the rule
    that chose the training data (`SUCCESSFUL`, or `WHOLE_RECORDING` for imported runs).
    """
    settings = settings or BaselineSettings.from_protocol(protocol)
    if "steps" not in tables:
        raise ValueError("compute_baselines needs the steps table: load_tables(data_dir, include_steps=True)")
    cache_dir = Path(cache_dir)
    if data_dir is not None and cache_dir.resolve().is_relative_to(Path(data_dir).resolve()):
        raise ValueError(f"the baselines cache {cache_dir} is inside the study's data directory {data_dir}")
    say = progress or (lambda _msg: None)

    latest = tables["attempts"].groupby(["participant", "task"])["attempt"].max()
    seeds = tables["participants"].set_index(["participant", "task"])["seed"]
    known = set(protocol.sets())
    episodes = tables["episodes"].merge(latest.reset_index(), on=["participant", "task", "attempt"])
    episodes = episodes[[(int(p), t) in known for p, t in zip(episodes["participant"], episodes["task"],
                                                               strict=True)]]
    teleop = successful_episodes(episodes, protocol, tables.get("conditions"), settings.success_threshold)
    # One pass over the (large) steps table; `demonstrations` then works on this small part of it.
    steps = tables["steps"].merge(teleop.loc[teleop["successful"], EPISODE_KEY], on=EPISODE_KEY, how="inner")
    recordings = _recordings(tables, latest)

    rows: list[dict[str, Any]] = []
    jobs: list[_Job] = []
    for (pid, tname), attempt in latest.items():
        pid, attempt = int(pid), int(attempt)
        base: dict[str, Any] = {"participant": pid, "attempt": attempt, "task": tname}
        if (pid, tname) not in known:
            rows += [{**base, "method": m, "status": NOT_IN_PROTOCOL} for m in METHODS]
            continue
        task = protocol.make_task(pid, tname)
        mine = teleop[(teleop["participant"] == pid) & (teleop["task"] == tname)]
        data, counts, selection = {}, {}, {}
        for space in SPACES:
            in_space = mine[mine["space"] == space]
            ok = in_space[in_space["successful"]]
            counts[f"n_teleop_{space}"] = len(in_space)
            counts[f"n_episodes_{space}"] = len(ok)
            recorded = recordings.get((pid, tname, space))
            if len(ok):
                obs, actions = demonstrations(steps, ok)
                if len(obs):
                    data[space], selection[space] = (obs, actions), SUCCESSFUL
            if space not in data and recorded is not None and len(recorded[0]):
                data[space], selection[space] = recorded, WHOLE_RECORDING
        base.update(**counts)
        if not data:
            status = (NO_TELEOP if len(mine) == 0 else
                      NO_SUCCESS if counts["n_episodes_state"] + counts["n_episodes_action"] == 0 else NO_DEMOS)
            rows += [{**base, "method": m, "status": status} for m in METHODS]
            continue
        seed = int(seeds[(pid, tname)]) if (pid, tname) in seeds.index else design.assign(protocol, pid, tname).seed
        eval_seeds = design.evaluation_seeds(seed, settings.evaluation_rollouts)
        for method in METHODS:
            train_seeds = {s: design.agent_seed(seed, f"{method}-{s}") for s in data}
            jobs.append(_Job(pid, attempt, task, method, data, eval_seeds, train_seeds, settings.bc_epochs,
                             int(settings.gail_timesteps.get(task.name, DEFAULT_GAIL_TIMESTEPS[task.name])),
                             settings.gail))
            rows.append({**base, "method": method, "status": "ok", "_selection": selection})

    results: dict[tuple[int, str, str], tuple[dict[str, Any], str]] = {}
    todo: list[tuple[_Job, str, Path]] = []
    for job in jobs:
        key = job.key()
        path = cache_dir / f"p{job.participant}-{job.task.name}-{job.method}-{key[:16]}.json"
        hit = _read_cache(path, key)
        if hit is not None:
            results[(job.participant, job.task.name, job.method)] = (hit, "hit")
            say(f"participant {job.participant} ({job.task.name}) {job.method}: cached")
        else:
            todo.append((job, key, path))

    todo.sort(key=lambda item: item[0].method != "gail")  # the long jobs first: the pool ends sooner

    def finished(job: _Job, key: str, path: Path, result: dict[str, Any], done: int) -> None:
        payload = {"key": key, "participant": job.participant, "task": job.task.name, "method": job.method,
                   **result}
        _write_atomic(path, payload)
        results[(job.participant, job.task.name, job.method)] = (payload, "miss")
        best = max(result["candidates"].values(), key=lambda c: c["return_mean"])
        say(f"participant {job.participant} ({job.task.name}) {job.method}: trained ({done}/{len(todo)}), "
            f"return {best['return_mean']:.1f}")

    if todo and executor is not None:
        for i, (index, result) in enumerate(executor.run(_train, [(job,) for job, _, _ in todo]), start=1):
            finished(*todo[index], result, i)
    elif todo and workers <= 0:
        for i, (job, key, path) in enumerate(todo, start=1):
            finished(job, key, path, _train(job), i)
    elif todo:
        with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=get_context("spawn"),
                                 initializer=_worker_init) as pool:
            futures = {pool.submit(_train, job): (job, key, path) for job, key, path in todo}
            for i, future in enumerate(as_completed(futures), start=1):
                finished(*futures[future], future.result(), i)

    for row in rows:
        selection = row.pop("_selection", {})
        if row["status"] != "ok":
            continue
        payload, cache = results[(row["participant"], row["task"], row["method"])]
        cands = payload["candidates"]
        # The better space is reported (the paper's rule); a tie goes to the state space.
        best = max((s for s in SPACES if s in cands), key=lambda s: cands[s]["return_mean"])
        task = protocol.make_task(row["participant"], row["task"])
        row.update(source_space=best, return_mean=cands[best]["return_mean"],
                   normalised_return=float(task.normalise_return(cands[best]["return_mean"])),
                   n_samples=cands[best]["n_samples"], env_steps=cands[best]["env_steps"],
                   seconds=float(sum(c["seconds"] for c in cands.values())), cache=cache,
                   data_selection=selection.get(best, SUCCESSFUL),
                   **{f"return_{s}": cands[s]["return_mean"] if s in cands else np.nan for s in SPACES})
    frame = pd.DataFrame(rows, columns=COLUMNS)
    for col in ("return_mean", "normalised_return", "return_state", "return_action", "seconds"):
        frame[col] = frame[col].astype(float)
    for col in ("n_teleop_state", "n_teleop_action", "n_episodes_state", "n_episodes_action", "n_samples",
                "env_steps"):
        frame[col] = frame[col].astype("Int64")
    return frame.sort_values(["participant", "task", "method"]).reset_index(drop=True)


def _recordings(tables: dict[str, pd.DataFrame], latest: pd.Series) -> dict[tuple[int, str, str],
                                                                          tuple[np.ndarray, np.ndarray]]:
    """(participant, task, space) -> (obs, actions) of the latest attempt's teleoperation steps stored as one
    recording (`study.store.RECORDING`: an imported run whose steps have no episode)."""
    steps = tables["steps"]
    if "episode_status" not in steps or "conditions" not in tables:
        return {}
    rec = steps[steps["episode_status"] == RECORDING]
    if rec.empty:
        return {}
    rec = rec.merge(latest.reset_index(), on=["participant", "task", "attempt"], how="inner")
    method = tables["conditions"][["participant", "task", "attempt", "condition", "method"]]
    rec = rec.merge(method, on=["participant", "task", "attempt", "condition"], how="inner")
    rec = rec[rec["method"].isin(list(TELEOP_SPACE))]
    out = {}
    for (p, t, m), g in rec.groupby(["participant", "task", "method"]):
        keys = g[EPISODE_KEY].drop_duplicates().assign(demonstrated=1)
        out[(int(p), str(t), TELEOP_SPACE[m])] = demonstrations(g, keys.drop(columns="demonstrated"))
    return out
