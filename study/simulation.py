"""Simulated participants: one in this process, or many on an executor (a process pool or Ray).

Every participant is seeded from the protocol and its id alone, so the stored data are the same
whatever the executor and the number of workers, and a participant that has data resumes where it
stopped.

Where the results are written depends on where the jobs run:

- process pool (this machine): each worker runs its participant on the study's store itself, under
  the participant's lock, exactly as `study run --simulated` does (episodes committed as they finish;
  a killed run resumes from the last finished episode).
- Ray (jobs may run on machines without this data directory): the driver takes the participant's
  lock and sends the participant's data so far (rows and checkpoints: `study.store.export_participant`);
  the job runs the participant on a store of its own seeded with them and gives back what that store
  holds; the driver writes it in one transaction (`study.store.import_participant`). The study's
  SQLite file has one writer, and a killed driver resumes without redoing a finished participant.

Participants are started longest first (by `estimated_cost`), so the last one to finish is a short one.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch

from study import design
from study.executors import Executor, ProcessExecutor
from study.participants import SimulatedParticipant
from study.protocol import Protocol, load_protocol, parse_protocol
from study.session import Progress, RunResult, check_protocol, run_participant
from study.store import ParticipantData, Store, StoreReader, export_participant, import_participant
from tips.teachers.tlx import TlxModelParams


def simulated_participant(protocol: Protocol, participant: int) -> SimulatedParticipant:
    """The simulated participant of ``participant``: its teacher drawn from the protocol's ``simulated``."""
    seed = design.assign(protocol, participant).seed
    return SimulatedParticipant(seed=seed, teacher_params=protocol.teacher_params(participant, seed),
                                tlx_params=TlxModelParams.from_dict(protocol.simulated.tlx))


def run_simulated(protocol: Protocol, data_dir: Path | str, participant: int, *, max_episodes: int | None = None,
                  redo: bool = False, allow_protocol_change: bool = False,
                  progress: Progress | None = None) -> RunResult:
    """Run (or resume) one simulated participant in this process."""
    torch.set_num_threads(1)
    store = Store(data_dir)
    try:
        return run_participant(protocol, participant, simulated_participant(protocol, participant), store,
                               simulated=True, max_episodes=max_episodes, redo=redo,
                               allow_protocol_change=allow_protocol_change, progress=progress)
    finally:
        store.close()


def _finish(protocol: Protocol, store: Store, participant: int, max_episodes: int | None, allow_change: bool) -> None:
    """Run one simulated participant to the end on ``store`` (resuming if it has data); skip a finished one."""
    latest = store.latest_attempt(participant)
    if latest is not None and latest["status"] == "completed":
        return
    run_participant(protocol, participant, simulated_participant(protocol, participant), store,
                    simulated=True, max_episodes=max_episodes, allow_protocol_change=allow_change)


def _simulate_in_worker(protocol_path: str, data_dir: str, participant: int, max_episodes: int | None,
                        allow_change: bool) -> tuple[int, float]:
    """Process-pool job: one participant on the study's own store; returns (participant, seconds)."""
    started = time.perf_counter()
    torch.set_num_threads(1)
    protocol = load_protocol(protocol_path)
    store = Store(data_dir)
    try:
        _finish(protocol, store, participant, max_episodes, allow_change)
    finally:
        store.close()
    return participant, time.perf_counter() - started


def simulate_detached(protocol_text: str, source: str, given: ParticipantData, max_episodes: int | None,
                      allow_change: bool) -> tuple[ParticipantData, float]:
    """Remote job: one participant on a store of its own in a temporary directory, seeded with ``given``
    (the participant's data so far); returns what that store then holds, and the seconds it took."""
    started = time.perf_counter()
    torch.set_num_threads(1)
    protocol = parse_protocol(protocol_text, source)
    with tempfile.TemporaryDirectory(prefix="study-job-") as tmp:
        store = Store(tmp)
        try:
            import_participant(store, given, keep_ids=True)
            _finish(protocol, store, given.participant, max_episodes, allow_change)
            result = export_participant(store, given.participant)
        finally:
            store.close()
    result.base_ids = given.base_ids
    return result, time.perf_counter() - started


def estimated_cost(protocol: Protocol, participant: int, max_episodes: int | None = None) -> float:
    """A relative cost of simulating ``participant`` (order of work, not seconds): the FDM fits and
    environment steps of exploration, and the steps of every condition with the evaluations after each
    episode (simulated teachers stop early, so episodes are counted at half their maximum)."""
    task = protocol.make_task(participant)
    episodes = (max_episodes or protocol.episodes.max_per_condition) / 2
    models = sum(c.method in ("tips", "teleop_state") for c in protocol.conditions)
    learners = sum(c.method in ("tips", "dcoach") for c in protocol.conditions)
    fit = models * (task.n_explore * task.fdm_epochs / task.fdm_batch + episodes * task.fdm_updates_per_episode)
    steps = task.max_steps * episodes * (len(protocol.conditions) + learners * protocol.episodes.evaluation_rollouts)
    return fit * 10.0 + models * task.n_explore + steps  # a batch step costs about ten environment steps


@dataclass(frozen=True)
class SimulationProgress:
    """Where a `simulate` call is: participants finished, episodes completed (in the study's store; with
    Ray a participant's episodes arrive when it finishes), seconds since it began, and an estimate of
    the seconds left (None until a participant has finished)."""

    participants_done: int
    participants: int
    episodes_done: int
    elapsed: float
    seconds_left: float | None


class _Clock:
    """Time left from the participants finished so far: seconds per unit of `estimated_cost` per task
    (all tasks together for a task none has finished yet), over the workers."""

    def __init__(self, costs: dict[int, float], tasks: dict[int, str], workers: int) -> None:
        self.costs, self.tasks, self.workers = costs, tasks, workers
        self.rates: dict[str, list[float]] = {}
        self.left = set(costs)

    def finished(self, participant: int, seconds: float) -> None:
        self.left.discard(participant)
        self.rates.setdefault(self.tasks[participant], []).append(seconds / self.costs[participant])

    def seconds_left(self, running_since: float) -> float | None:
        if not self.rates:
            return None
        overall = sum(sum(r) for r in self.rates.values()) / sum(len(r) for r in self.rates.values())
        work = sum(self.costs[p] * (sum(self.rates[t]) / len(self.rates[t]) if (t := self.tasks[p]) in self.rates
                                    else overall) for p in self.left)
        return max(0.0, work / max(1, min(self.workers, len(self.left) or 1)) - running_since)


def simulate(protocol_path: str | Path, data_dir: str | Path, participants: list[int], *, workers: int = 2,
             executor: Executor | None = None, max_episodes: int | None = None, allow_protocol_change: bool = False,
             on_progress: Callable[[SimulationProgress], None] | None = None) -> float:
    """Run simulated ``participants`` on ``executor`` (default: a pool of ``workers`` processes); returns
    the wall time in seconds.

    The store is created and the protocol checked against it before any job starts, so a refused
    protocol is one error, not one per job. A job's exception is raised here.
    """
    protocol = load_protocol(protocol_path)
    store = Store(data_dir)
    try:
        check_protocol(store, protocol, allow_protocol_change)
        finished = {p for p in participants
                    if (row := store.latest_attempt(p)) is not None and row["status"] == "completed"}
    finally:
        store.close()
    own = executor is None
    executor = executor or ProcessExecutor(workers)
    costs = {p: estimated_cost(protocol, p, max_episodes) for p in participants}
    todo = sorted((p for p in participants if p not in finished), key=lambda p: (-costs[p], p))
    clock = _Clock(costs, {p: protocol.group_of(p).task for p in participants}, executor.workers)
    for p in finished:
        clock.left.discard(p)
    started = time.perf_counter()
    last_finish = started
    done = len(finished)

    def report() -> None:
        if on_progress is not None:
            with StoreReader(data_dir) as reader:
                episodes = reader.completed_episodes_of(participants)
            now = time.perf_counter()
            on_progress(SimulationProgress(done, len(participants), episodes, now - started,
                                           clock.seconds_left(now - last_finish)))

    report()
    try:
        if executor.remote:
            results = _run_remote(executor, protocol, data_dir, todo, max_episodes, allow_protocol_change, report)
        else:
            jobs = [(str(protocol_path), str(data_dir), p, max_episodes, allow_protocol_change) for p in todo]
            results = ((todo[i], r[1]) for i, r in executor.run(_simulate_in_worker, jobs, on_wait=report))
        for participant, seconds in results:
            clock.finished(participant, seconds)
            done += 1
            last_finish = time.perf_counter()
            report()
    finally:
        if own:
            executor.close()
    return time.perf_counter() - started


def _run_remote(executor: Executor, protocol: Protocol, data_dir: str | Path, todo: list[int],
                max_episodes: int | None, allow_change: bool, report: Callable[[], None]):
    """Jobs that may run elsewhere: the driver holds each participant's lock, sends its data so far,
    and writes what comes back (one transaction per participant); yields (participant, seconds)."""
    store = Store(data_dir)
    locks = {}
    try:
        jobs = []
        for p in todo:
            locks[p] = store.lock_participant(p)
            jobs.append((protocol.source_text, str(protocol.source_path), export_participant(store, p),
                         max_episodes, allow_change))
        for i, (data, seconds) in executor.run(simulate_detached, jobs, on_wait=report):
            import_participant(store, data)
            locks.pop(todo[i]).release()
            yield todo[i], seconds
    finally:
        for lock in locks.values():
            lock.release()
        store.close()
