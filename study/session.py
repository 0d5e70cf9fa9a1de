"""One set (participant, task) through its conditions: the condition / episode / step loop.

    practice (action-space teleoperation, not analysed)
    for each condition in the participant's counterbalanced order:
        agent = make_agent(method, task, seed); agent.prepare(env)   (or restore the checkpoint;
            the conditions that explore share one exploration phase per set)
        for each episode up to max_episodes, until the participant stops:
            every step: h = participant.feedback(view); a = agent.act(s, h); s' = env.step(a)
            agent.end_episode(); checkpoint (written while the policy is evaluated alone); commit the episode
            show the return; the participant goes on or stops (stored with their state after it)
        NASA-TLX
The loop resumes where the store says it stopped: finished episodes are never run again, an
unfinished one is marked interrupted and run again from its start, and the agent and (simulated)
participant are restored from the checkpoint of the last finished episode - the participant as they
were after deciding to go on, when that decision was stored, else as before it, and asked again. So a
run killed between any two of its writes resumes to the data of an uninterrupted run
(`study.faults` kills a run at a chosen phase for the tests).
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import tips
from study import design, faults
from study.participants import ConditionInfo, EpisodeSummary, Participant, QuestionnaireSpec, StepView
from study.protocol import Condition, Protocol, protocol_diff
from study.software import software_versions
from study.state_format import load_state, serialise_state
from study.store import PRACTICE, EpisodeKey, ParticipantLock, Store, StoreError, StoreReader
from study.tlx import validate_answers
from tips.agents import make_agent
from tips.dynamics import explore_once
from tips.lean_step import step_of
from tips.rollout import Evaluator
from tips.tasks import Task
from tips.teachers.tlx import ConditionExperience

Progress = Callable[..., None]


class StudyInterrupted(Exception):
    """The run was stopped (Ctrl-C, a lost participant); the same command resumes it."""


class EpisodeRestart(Exception):
    """Raised by `Participant.feedback` when the episode cannot go on (the browser lost its connection).

    The episode is marked interrupted and run again from its start with the same seed, the agent and
    participant restored to their state before it, so the data equal an uninterrupted run's.
    """


@dataclass
class RunResult:
    participant: int
    attempt: int
    completed: bool
    conditions: list[str]
    task: str = ""


def git_commit() -> str | None:
    """The code's git commit, when the package runs from a checkout (``STUDY_GIT_COMMIT`` when set: a
    copy of the code shipped to another machine, e.g. a Ray node, records the driver's commit)."""
    if os.environ.get("STUDY_GIT_COMMIT"):
        return os.environ["STUDY_GIT_COMMIT"]
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                             text=True, timeout=5, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=Path(__file__).parent,
                               capture_output=True, text=True, timeout=5, check=True).stdout.strip()
        return out.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def check_protocol(store: Store, protocol: Protocol, allow_change: bool) -> None:
    """Refuse a protocol that differs from the one the stored data came from (unless allowed)."""
    digest = protocol.hash()
    versions = store.protocol_versions()
    if store.has_data() and digest not in {v["hash"] for v in versions}:
        latest = json.loads(versions[-1]["canonical"]) if versions else {}
        changed = protocol_diff(latest, protocol.canonical())
        if not allow_change:
            raise StoreError(
                f"the protocol differs from the one this study's data were collected with "
                f"(changed: {', '.join(changed) or 'text only'}); revert it, use another --data-dir, "
                "or pass --allow-protocol-change to record the new version beside the old")
    store.record_protocol(protocol.name, digest, protocol.source_text, protocol.canonical())


def condition_info(protocol: Protocol, participant: int, task: Task, condition: Condition | None, position: int,
                   max_episodes: int) -> ConditionInfo:
    """What the participant is told about a condition, or about the practice block (condition None)."""
    if condition is None:  # practice: action-space teleoperation
        method, space, cid = "teleop_action", "action", PRACTICE
        label, instructions = "Practice", "Try the keys and get to know the task. These runs do not count."
        count = protocol.episodes.practice
    else:
        method, space, cid = condition.method, condition.space, condition.id
        label, instructions = condition.label, condition.instructions
        count = max_episodes
    return ConditionInfo(
        participant=participant, task=task, condition=cid, method=method, space=space, label=label,
        instructions=instructions, position=position, n_conditions=len(protocol.conditions),
        max_episodes=count, practice=condition is None,
        key_help=task.key_help_state if space == "state" else task.key_help_action,
        keys=task.state_keys if space == "state" else task.action_keys,
        hold_key=task.hold_key if space == "state" else None)


class ParticipantRun:
    """The state of one `run_participant` call; one method per level of the loop."""

    def __init__(self, protocol: Protocol, participant_id: int, task: str, participant: Participant, store: Store,
                 max_episodes: int, progress: Progress | None) -> None:
        self.protocol = protocol
        self.pid = participant_id
        self.participant = participant
        self.store = store
        self.max_episodes = max_episodes
        self.progress = progress or (lambda *a, **k: None)
        self.assignment = design.assign(protocol, participant_id, task)
        self.task: Task = protocol.make_task(participant_id, task)
        self.tname = task
        self.attempt = 0
        self.session_id = 0
        self.running_episode: int | None = None
        self._explored: dict[str, Any] | None = None

    # ---- conditions

    def condition_info(self, condition: Condition | None, position: int) -> ConditionInfo:
        return condition_info(self.protocol, self.pid, self.task, condition, position, self.max_episodes)

    def run_condition(self, condition: Condition | None, position: int) -> None:
        info = self.condition_info(condition, position)
        cid = info.condition
        row = self.store.condition_row(self.pid, self.tname, self.attempt, cid)
        if row is not None and row["status"] == "completed":
            return
        self.store.begin_condition(self.pid, self.tname, self.attempt, cid, position, info.method, info.space)
        seed = self.assignment.seed
        agent = make_agent(info.method, self.task, design.agent_seed(seed, cid))
        env = self.task.make_env(render_mode=self.participant.render_mode)
        step = step_of(env)  # gymnasium's own for a rendering environment (a person's)
        self.participant.begin_condition(info)
        self.progress("condition", participant=self.pid, condition=cid, label=info.label, position=position)
        faults.reached("condition_started")
        done = self.store.completed_episodes(self.pid, self.tname, self.attempt, cid)
        decision = self.restore(agent, cid, len(done), None) if done else None
        if not done:
            agent.prepare(env, self.exploration(env) if agent.explores else None)
        # what a restart of the first episode goes back to (later episodes go back to their checkpoint)
        initial = None if done else serialise_state({"agent": agent.state_dict(),
                                                     "participant": self.participant.state_dict()})
        evaluator = None
        if agent.learns and not info.practice:
            evaluator = Evaluator(self.task, design.evaluation_seeds(seed, self.protocol.episodes.evaluation_rollouts))
        stop = row is not None and row["stop_reason"] == "participant"
        if done and not stop:
            stop = self.resume_decision(done[-1], info, decision)
        k = len(done)
        while not stop and k < info.max_episodes:
            env_seed = (design.practice_seed if info.practice else design.episode_seed)(seed, k)
            try:
                row = self.run_episode(env, agent, info, k, env_seed, evaluator, step)
            except _ConditionEnded:
                self.running_episode = None
                self.store.set_stop_reason(self.pid, self.tname, self.attempt, cid, "participant")
                self.store.log_event(self.session_id, "condition_ended_during_episode", participant=self.pid,
                                     condition=cid, episode=k)
                stop = True
                break
            except EpisodeRestart as exc:
                self.store.mark_interrupted(self.running_episode, f"restarted: {exc}")
                self.store.log_event(self.session_id, "episode_restarted", participant=self.pid, condition=cid,
                                     episode=k, reason=str(exc))
                self.running_episode = None
                self.restore(agent, cid, k, initial)
                self.progress("restart", participant=self.pid, condition=cid, episode=k, reason=str(exc))
                continue
            stop = self.ask_to_continue(row, info)
            k += 1
        env.close()
        if evaluator is not None:
            evaluator.close()
        if condition is not None:
            self.give_questionnaire(info)
        self.store.finish_condition(self.pid, self.tname, self.attempt, cid, "participant" if stop else "max_episodes")
        faults.reached("condition_ended")

    def exploration(self, env: gym.Env) -> dict[str, Any]:
        """The set's one exploration phase (made by the first condition that needs it): every condition
        that explores starts from the same FDM, as every condition meets the same episode seeds."""
        if self._explored is None:
            self._explored = explore_once(self.task, design.exploration_seed(self.assignment.seed), env)
        return self._explored

    def restore(self, agent: Any, cid: str, k: int, initial: bytes | None) -> dict[str, Any] | None:
        """Agent and participant as they were before episode ``k``: the checkpoint after episode k - 1,
        then the participant as they were after deciding to go on, if that decision was stored (returned);
        for k = 0 the prepared state ``initial``."""
        if k == 0:
            state = load_state(initial)
            agent.load_state_dict(state["agent"])
            self.participant.load_state_dict(state["participant"])
            return None
        state = self.store.load_checkpoint(self.pid, self.tname, self.attempt, cid, k - 1)
        agent.load_state_dict(state["agent"])
        decision = self.store.load_decision(self.pid, self.tname, self.attempt, cid, k - 1)
        self.participant.load_state_dict((decision or state)["participant"])
        return decision

    def resume_decision(self, row: Any, info: ConditionInfo, decision: dict[str, Any] | None) -> bool:
        """Whether the participant had stopped after the last finished episode ``row``, on resuming.

        Stored: that. Saved in a version-2 store's decision file but not stored (the run died in
        between): store it. Not made yet: ask the participant now, restored to where they were before
        deciding.
        """
        if row["participant_stopped"] is not None:
            return bool(row["participant_stopped"])
        if decision is not None:
            self.store.record_decision(row["id"], stopped=not decision["go_on"])
            return not decision["go_on"]
        return self.ask_to_continue(row, info)

    def ask_to_continue(self, row: Any, info: ConditionInfo) -> bool:
        """Show the episode's return; record and return whether the participant stops here."""
        evaluation = self.store.evaluation_mean(row["id"])
        summary = EpisodeSummary(
            condition=info.condition, episode=row["episode"], practice=info.practice,
            episode_return=row["return"], normalised_return=float(self.task.normalise_return(row["return"])),
            length=row["length"], feedback_rate=row["feedback_steps"] / max(row["length"], 1),
            evaluation=evaluation,
            episodes_left=info.max_episodes - row["episode"] - 1, terminated=bool(row["terminated"]))
        go_on = self.participant.end_episode(summary)
        faults.reached("decided")
        self.store.record_decision(row["id"], stopped=not go_on, participant_state=self.participant.state_dict())
        faults.reached("decision_stored")
        if not go_on:
            self.store.log_event(self.session_id, "participant_stopped", participant=self.pid,
                                 condition=info.condition, after_episode=row["episode"])
        self.progress("episode", participant=self.pid, condition=info.condition, episode=row["episode"],
                      episode_return=row["return"], evaluation=summary.evaluation)
        return not go_on

    def give_questionnaire(self, info: ConditionInfo) -> None:
        tlx = self.protocol.questionnaire.tlx
        if self.store.questionnaire(self.pid, self.tname, self.attempt, info.condition, "nasa_tlx") is not None:
            return
        rows = self.store.completed_episodes(self.pid, self.tname, self.attempt, info.condition)
        # what the participant saw: the returns of the condition's episodes (0 if it ended in the first)
        final = float(np.mean([self.task.normalise_return(r["return"]) for r in rows])) if rows else 0.0
        rates = [r["feedback_steps"] / max(r["length"], 1) for r in rows]
        failed = [bool(r["terminated"]) for r in rows]
        minutes = sum(int(r["length"]) for r in rows) * self.task.step_ms / 60_000.0
        experience = ConditionExperience(
            method=info.method, space=info.space, feedback_rate=float(np.mean(rates)) if rates else 0.0,
            normalised_return=final, episodes=len(rows), max_episodes=info.max_episodes,
            errors_seen=float(np.mean(failed)) if failed else 0.0, minutes=minutes)
        spec = QuestionnaireSpec("nasa_tlx", tlx.scale, tlx.pairwise, info.condition, info.label, experience)
        answers = validate_answers(self.participant.questionnaire(spec), tlx.scale, tlx.pairwise)
        faults.reached("questionnaire")
        self.store.save_questionnaire(self.pid, self.tname, self.attempt, info.condition, "nasa_tlx", tlx.scale,
                                      answers)

    # ---- episodes and steps

    def run_episode(self, env: gym.Env, agent: Any, info: ConditionInfo, k: int, env_seed: int,
                    evaluator: Evaluator | None, step: Callable[[Any], tuple]) -> Any:
        store, participant, task = self.store, self.participant, self.task
        episode_id = store.begin_episode(EpisodeKey(self.pid, self.tname, self.attempt, info.condition, k), env_seed,
                                         info.practice, self.session_id)
        self.running_episode = episode_id
        participant.begin_episode(k, info.practice)
        obs, _ = env.reset(seed=env_seed)
        last_action = None
        total, t, feedback_steps = 0.0, 0, 0
        period = task.step_ms / 1000.0
        starts: list[float] = []
        next_tick = time.perf_counter()
        terminated = truncated = ended = False
        while not (terminated or truncated or ended):
            if participant.realtime:
                delay = next_tick - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                next_tick += period
                starts.append(time.perf_counter())
            faults.reached("step")
            frame = env.render() if participant.render_mode else None
            fb = participant.feedback(StepView(t, k, obs, task, last_action, frame))
            if fb.end_condition:
                store.mark_interrupted(episode_id, "participant ended the condition during the episode")
                raise _ConditionEnded
            action = agent.act(obs, fb)
            next_obs, reward, terminated, truncated, _ = step(action)
            agent.observe(next_obs)
            store.add_step(episode_id, t, obs, action, fb.h, reward, agent.last.demonstrated, terminated,
                           truncated, time.time())
            total += float(reward)
            feedback_steps += int(fb.given)
            obs, last_action, t = next_obs, action, t + 1
            ended = fb.end_episode
        agent.end_episode()
        # written and synced in the background while the policy is evaluated (which changes neither state)
        store.save_checkpoint(self.pid, self.tname, self.attempt, info.condition, k,
                              {"agent": agent.state_dict(), "participant": participant.state_dict()})
        evaluation = None
        if evaluator is not None:
            evaluation = (evaluator.seeds, evaluator.returns(agent.policy).tolist())
        faults.reached("evaluated")
        # a simulated participant is not paced: its step times say nothing about the clock
        timing = (step_timing(starts, period) if participant.realtime else {}) | participant.episode_timing()
        store.wait_for_files()
        faults.reached("checkpointed")
        store.finish_episode(episode_id, episode_return=total, length=t, feedback_steps=feedback_steps,
                             terminated=bool(terminated), participant_stopped=None, timing=timing,
                             evaluation=evaluation)
        self.running_episode = None
        faults.reached("committed")
        store.prune_checkpoints(self.pid, self.tname, self.attempt, info.condition, k)
        return store.episode(episode_id)


class _ConditionEnded(Exception):
    """The participant pressed "I'm done" in the middle of an episode."""


def step_timing(starts: list[float], target: float) -> dict[str, float]:
    """Achieved step period (mean) and p99 jitter |period - target|, in milliseconds."""
    if len(starts) < 2:
        return {}
    periods = np.diff(starts)
    return {"step_period_ms": float(periods.mean() * 1000),
            "step_jitter_p99_ms": float(np.percentile(np.abs(periods - target), 99) * 1000)}


def choose_set(protocol: Protocol, store: Store | StoreReader, participant_id: int, task: str | None,
               redo: bool) -> str:
    """The task of the set to run: ``task`` if given, else the participant's next set that is not
    completed (in the order of the protocol's groups). StoreError when every set is completed and
    no ``redo``, or a redo does not say which set; ProtocolError for an unknown id or task."""
    if task is not None:
        protocol.group_index(participant_id, task)
        return task
    tasks = protocol.tasks_of(participant_id)
    if len(tasks) == 1:
        return tasks[0]
    if redo:
        raise StoreError(f"participant {participant_id} does several tasks ({', '.join(tasks)}); "
                         "name the set to run again with --task")
    for t in tasks:
        latest = store.latest_attempt(participant_id, t)
        if latest is None or latest["status"] != "completed":
            return t
    raise StoreError(f"participant {participant_id} has completed every set ({', '.join(tasks)}); "
                     "--redo --task TASK runs one again as a new attempt and keeps the old one")


def run_participant(protocol: Protocol, participant_id: int, participant: Participant, store: Store, *,
                    simulated: bool, task: str | None = None, max_episodes: int | None = None, redo: bool = False,
                    allow_protocol_change: bool = False, progress: Progress | None = None,
                    lock: ParticipantLock | None = None) -> RunResult:
    """Run (or resume) one set of a participant through its conditions; see the module docstring.

    ``task`` names the set; left out, it is the participant's next set that is not completed (`choose_set`).
    ``lock``: the set's lock when the caller took it already (released here either way).
    """
    try:
        task = choose_set(protocol, store, participant_id, task, redo)
        if protocol.counterbalancing == "recorded":
            raise StoreError(f"protocol {protocol.name!r} records the orders of imported data (counterbalancing "
                             "'recorded'): it cannot plan a new set; run people with a protocol that counterbalances")
        lock = lock or store.lock_participant(participant_id, task)
    except BaseException:
        if lock is not None:
            lock.release()
        raise
    try:
        check_protocol(store, protocol, allow_protocol_change)
        run = ParticipantRun(protocol, participant_id, task, participant, store,
                             max_episodes or protocol.episodes.max_per_condition, progress)
        a = run.assignment
        store.ensure_participant(participant_id, a.task, a.sequence_index, a.conditions, a.seed)
        run.attempt = choose_attempt(store, participant_id, task, simulated, redo)
        store.close_stale_sessions(participant_id, task)
        run.session_id = store.begin_session(participant_id, task, run.attempt, protocol.hash(), tips.__version__,
                                             git_commit(), simulated, run.max_episodes)
        store.log_event(run.session_id, "software", **software_versions())
        try:
            if protocol.episodes.practice:
                run.run_condition(None, -1)
            for position, cid in enumerate(a.conditions):
                run.run_condition(protocol.condition(cid), position)
        except BaseException as exc:
            with contextlib.suppress(StoreError):  # a full disk must not hide why the run stopped
                if run.running_episode is not None:
                    store.mark_interrupted(run.running_episode, type(exc).__name__)
                store.end_session(run.session_id, "interrupted")
                store.log_event(run.session_id, "session_interrupted", participant=participant_id, task=task,
                                reason=type(exc).__name__)
            if isinstance(exc, (KeyboardInterrupt, StudyInterrupted)):
                raise StudyInterrupted(f"participant {participant_id} ({task}) stopped; run the same command "
                                       "to resume") from None
            raise
        store.finish_attempt(participant_id, task, run.attempt)
        store.end_session(run.session_id, "completed")
        participant.end_study()
        return RunResult(participant_id, run.attempt, True, list(a.conditions), task)
    finally:
        lock.release()


def choose_attempt(store: Store, participant_id: int, task: str, simulated: bool, redo: bool) -> int:
    """The attempt of the set to continue, or a new one; a completed set needs ``redo``."""
    latest = store.latest_attempt(participant_id, task)
    if latest is None or redo:
        return store.new_attempt(participant_id, task, simulated)
    if latest["status"] == "completed":
        raise StoreError(f"participant {participant_id} has completed {task} (attempt {latest['attempt']}); "
                         "--redo runs a new attempt and keeps the old one")
    if bool(latest["simulated"]) != simulated:
        who = "a simulated participant" if latest["simulated"] else "a person"
        raise StoreError(f"attempt {latest['attempt']} of participant {participant_id} ({task}) was run by {who}; "
                         "it cannot be continued the other way (--redo starts a new attempt)")
    return int(latest["attempt"])
