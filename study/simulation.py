"""Simulated participants: one in this process, or many on an executor (a process pool or Ray).

Every set (participant, task) is seeded from the protocol, its id and task alone, so the stored
data are the same whatever the executor and the number of workers, and a set that has data resumes
where it stopped. A simulated person keeps their teacher traits (reaction delay, lapses, ...) in
every task they do: the traits are drawn from the participant's seed, the episodes from the set's.

Where the results are written depends on where the jobs run (one job per set):

- process pool (this machine): each worker runs its set on the study's store itself, under the
  set's lock, exactly as `study run --simulated` does (episodes committed as they finish; a killed
  run resumes from the last finished episode).
- Ray (jobs may run on machines without this data directory): the driver takes the set's lock and
  sends the set's data so far (rows and checkpoints: `study.store.export_set`); the job runs the set
  on a store of its own seeded with them and gives back what that store holds; the driver writes it
  in one transaction (`study.store.import_set`). The study's SQLite file has one writer, and a
  killed driver resumes without redoing a finished set.

Sets are started longest first (by `estimated_cost`), so the last one to finish is a short one.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import torch

from study import design
from study.executors import Executor, ProcessExecutor
from study.participants import SimulatedParticipant
from study.protocol import Protocol, load_protocol, parse_protocol
from study.session import Progress, RunResult, check_protocol, choose_set, run_participant
from study.store import ParticipantLock, SetData, Store, StoreReader, export_set, import_set
from tips.teachers.tlx import TlxModelParams

Set = tuple[int, str]  # (participant, task)


def simulated_participant(protocol: Protocol, participant: int, task: str | None = None) -> SimulatedParticipant:
    """The simulated participant of the set (participant, task): its teacher drawn from the protocol's
    ``simulated`` by the participant's seed (the same person in every task), its episodes by the set's."""
    assignment = design.assign(protocol, participant, task)
    seed, task = assignment.seed, assignment.task
    traits = design.participant_seed(protocol.seed, participant)
    return SimulatedParticipant(seed=seed, teacher_params=protocol.space_teachers(participant, traits, task),
                                tlx_params=TlxModelParams.from_dict(protocol.simulated.tlx_values(task)))


def run_simulated(protocol: Protocol, data_dir: Path | str, participant: int, *, task: str | None = None,
                  max_episodes: int | None = None, redo: bool = False, allow_protocol_change: bool = False,
                  progress: Progress | None = None) -> RunResult:
    """Run (or resume) one set of a simulated participant in this process: ``task``, or their next
    unfinished set."""
    torch.set_num_threads(1)
    store = Store(data_dir)
    try:
        task = choose_set(protocol, store, participant, task, redo)
        return run_participant(protocol, participant, simulated_participant(protocol, participant, task), store,
                               simulated=True, task=task, max_episodes=max_episodes, redo=redo,
                               allow_protocol_change=allow_protocol_change, progress=progress)
    finally:
        store.close()


def _finish(protocol: Protocol, store: Store, participant: int, task: str, max_episodes: int | None,
            allow_change: bool) -> None:
    """Run one simulated set to the end on ``store`` (resuming if it has data); skip a finished one."""
    latest = store.latest_attempt(participant, task)
    if latest is not None and latest["status"] == "completed":
        return
    run_participant(protocol, participant, simulated_participant(protocol, participant, task), store,
                    simulated=True, task=task, max_episodes=max_episodes, allow_protocol_change=allow_change)


def simulate_in_worker(protocol_path: str, data_dir: str, participant: int, task: str, max_episodes: int | None,
                        allow_change: bool) -> float:
    """Process-pool job: one set on the study's own store; returns the seconds it took."""
    started = time.perf_counter()
    torch.set_num_threads(1)
    protocol = load_protocol(protocol_path)
    store = Store(data_dir)
    try:
        _finish(protocol, store, participant, task, max_episodes, allow_change)
    finally:
        store.close()
    return time.perf_counter() - started


def simulate_detached(protocol_text: str, source: str, given: SetData, max_episodes: int | None,
                      allow_change: bool) -> tuple[SetData, float]:
    """Remote job: one set on a store of its own in a temporary directory, seeded with ``given`` (the
    set's data so far); returns what that store then holds, and the seconds it took."""
    started = time.perf_counter()
    torch.set_num_threads(1)
    protocol = parse_protocol(protocol_text, source)
    with tempfile.TemporaryDirectory(prefix="study-job-") as tmp:
        store = Store(tmp)
        try:
            import_set(store, given, keep_ids=True)
            _finish(protocol, store, given.participant, given.task, max_episodes, allow_change)
            result = export_set(store, given.participant, given.task)
        finally:
            store.close()
    result.base_ids = given.base_ids
    return result, time.perf_counter() - started


def estimated_cost(protocol: Protocol, participant: int, task: str, max_episodes: int | None = None) -> float:
    """A relative cost of simulating the set (order of work, not seconds): the FDM fits and environment
    steps of exploration, and the steps of every condition with the evaluations after each episode
    (simulated teachers stop early, so episodes are counted at half their maximum)."""
    spec = protocol.make_task(participant, task)
    episodes = (max_episodes or protocol.episodes.max_per_condition) / 2
    models = sum(c.method in ("tips", "teleop_state") for c in protocol.conditions)
    learners = sum(c.method in ("tips", "dcoach") for c in protocol.conditions)
    fit = models * (spec.n_explore * spec.fdm_epochs / spec.fdm_batch + episodes * spec.fdm_updates_per_episode)
    steps = spec.max_steps * episodes * (len(protocol.conditions) + learners * protocol.episodes.evaluation_rollouts)
    return fit * 10.0 + models * spec.n_explore + steps  # a batch step costs about ten environment steps


@dataclass(frozen=True)
class SimulationProgress:
    """Where a `simulate` call is: sets (participant, task) finished, episodes completed (in the study's
    store; with Ray a set's episodes arrive when it finishes), seconds since it began, and an estimate
    of the seconds left (None until a set has finished)."""

    sets_done: int
    sets: int
    episodes_done: int
    elapsed: float
    seconds_left: float | None


class _Clock:
    """Time left from the sets finished so far: seconds per unit of `estimated_cost` per task (all
    tasks together for a task none has finished yet), over the workers."""

    def __init__(self, costs: dict[Set, float], workers: int) -> None:
        self.costs, self.workers = costs, workers
        self.rates: dict[str, list[float]] = {}
        self.left = set(costs)

    def finished(self, key: Set, seconds: float | None) -> None:
        self.left.discard(key)
        if seconds is not None:
            self.rates.setdefault(key[1], []).append(seconds / self.costs[key])

    def seconds_left(self, running_since: float) -> float | None:
        if not self.rates:
            return None
        overall = sum(sum(r) for r in self.rates.values()) / sum(len(r) for r in self.rates.values())
        work = sum(self.costs[key] * (sum(self.rates[key[1]]) / len(self.rates[key[1]]) if key[1] in self.rates
                                      else overall) for key in self.left)
        return max(0.0, work / max(1, min(self.workers, len(self.left) or 1)) - running_since)


def simulate(protocol_path: str | Path, data_dir: str | Path, participants: list[int], *, workers: int = 2,
             executor: Executor | None = None, max_episodes: int | None = None, allow_protocol_change: bool = False,
             on_progress: Callable[[SimulationProgress], None] | None = None) -> float:
    """Run every set of the simulated ``participants`` on ``executor`` (default: a pool of ``workers``
    processes; one set per job); returns the wall time in seconds.

    The store is created and the protocol checked against it before any job starts, so a refused
    protocol is one error, not one per job. A job's exception is raised here.
    """
    protocol = load_protocol(protocol_path)
    chosen = set(participants)
    sets = [(p, t) for p, t in protocol.sets() if p in chosen]
    store = Store(data_dir)
    try:
        check_protocol(store, protocol, allow_protocol_change)
        finished = {(p, t) for p, t in sets
                    if (row := store.latest_attempt(p, t)) is not None and row["status"] == "completed"}
    finally:
        store.close()
    own = executor is None
    executor = executor or ProcessExecutor(workers)
    costs = {key: estimated_cost(protocol, *key, max_episodes) for key in sets}
    todo = sorted((key for key in sets if key not in finished), key=lambda key: (-costs[key], key))
    clock = _Clock(costs, executor.workers)
    for key in finished:
        clock.finished(key, None)
    started = time.perf_counter()
    last_finish = started
    done = len(finished)

    def report() -> None:
        if on_progress is not None:
            with StoreReader(data_dir) as reader:
                episodes = reader.completed_episodes_of(participants)
            now = time.perf_counter()
            on_progress(SimulationProgress(done, len(sets), episodes, now - started,
                                           clock.seconds_left(now - last_finish)))

    report()
    try:
        if executor.remote:
            results = _run_remote(executor, protocol, data_dir, todo, max_episodes, allow_protocol_change, report)
        else:
            jobs = [(str(protocol_path), str(data_dir), p, t, max_episodes, allow_protocol_change) for p, t in todo]
            results = ((todo[i], seconds) for i, seconds in executor.run(simulate_in_worker, jobs, on_wait=report))
        for key, seconds in results:
            clock.finished(key, seconds)
            done += 1
            last_finish = time.perf_counter()
            report()
    finally:
        if own:
            executor.close()
    return time.perf_counter() - started


def _run_remote(executor: Executor, protocol: Protocol, data_dir: str | Path, todo: list[Set], max_episodes: int | None,
                allow_change: bool, report: Callable[[], None]) -> Iterator[tuple[Set, float]]:
    """Jobs that may run elsewhere: the driver holds each set's lock, sends its data so far, and writes
    what comes back (one transaction per set); yields (set, seconds)."""
    store = Store(data_dir)
    locks: dict[Set, ParticipantLock] = {}
    try:
        jobs = []
        for p, t in todo:
            locks[(p, t)] = store.lock_participant(p, t)
            jobs.append((protocol.source_text, str(protocol.source_path), export_set(store, p, t),
                         max_episodes, allow_change))
        for i, (data, seconds) in executor.run(simulate_detached, jobs, on_wait=report):
            import_set(store, data)
            locks.pop(todo[i]).release()
            yield todo[i], seconds
    finally:
        for lock in locks.values():
            lock.release()
        store.close()
