"""Episodes without a study around them: one teaching episode, and the policy's evaluation.

The study runner has its own loop (storage, pacing, the participant interface); these are for
benchmarks, tests and anyone who uses `tips` as a library.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from tips.agents import get_method, make_agent
from tips.lean_step import step_of
from tips.tasks import Task
from tips.teachers import make_teacher


@dataclass
class EpisodeResult:
    """Return, length and feedback of one episode."""

    episode_return: float
    length: int
    feedback_steps: int
    terminated: bool
    stopped_by_teacher: bool = False

    @property
    def feedback_rate(self) -> float:
        return self.feedback_steps / max(self.length, 1)


def run_episode(env: gym.Env, agent: Any, teacher: Any, seed: int,
                step: Callable[[Any], tuple] | None = None) -> EpisodeResult:
    """One episode of ``agent`` with ``teacher`` giving feedback before every step; ``step``: ``env``'s
    step to use (`tips.lean_step.step_of` of ``env``; default ``env.step``)."""
    step = step or env.step
    obs, _ = env.reset(seed=seed)
    teacher.reset()
    last_action = None
    total, length, feedback_steps = 0.0, 0, 0
    terminated = truncated = stopped = False
    while not (terminated or truncated or stopped):
        fb = teacher.feedback(obs, last_action)
        action = agent.act(obs, fb)
        obs, reward, terminated, truncated, _ = step(action)
        agent.observe(obs)
        total += float(reward)
        length += 1
        feedback_steps += int(fb.given)
        last_action = action
        stopped = fb.end_episode
    agent.end_episode()
    return EpisodeResult(total, length, feedback_steps, bool(terminated), stopped)


@dataclass
class Evaluator:
    """Runs a policy alone on fixed seeds, all rollouts in lock-step with batched actions.

    With ``lean`` (the default) each environment steps through `tips.lean_step` where it is known
    there (the same values as its own step, without gymnasium's Python around the physics).
    """

    task: Task
    seeds: tuple[int, ...]
    lean: bool = True
    envs: list[gym.Env] = field(default_factory=list, repr=False)
    steps: list[Callable[[Any], tuple]] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        self.envs = [self.task.make_env() for _ in self.seeds]
        self.steps = [step_of(env, self.lean) for env in self.envs]

    def returns(self, policy: Any) -> np.ndarray:
        """Return of each rollout; ``policy`` maps a batch of observations to a batch of actions."""
        obs = np.stack([env.reset(seed=int(s))[0] for env, s in zip(self.envs, self.seeds, strict=True)])
        alive = np.ones(len(self.envs), dtype=bool)
        totals = np.zeros(len(self.envs))
        while alive.any():
            idx = np.flatnonzero(alive)
            actions = policy(obs[idx].astype(np.float32))
            for j, i in enumerate(idx):
                o, r, term, trunc, _ = self.steps[i](actions[j])
                obs[i] = o
                totals[i] += float(r)
                if term or trunc:
                    alive[i] = False
        return totals

    def close(self) -> None:
        for env in self.envs:
            env.close()


def episode_seeds(seed: int, n: int) -> list[int]:
    """Per-episode environment seeds derived from one seed: episode k always starts the same."""
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence([seed, 1]).spawn(n)]


@dataclass
class TeachingEpisode:
    """One episode of a simulated teaching run, with the policy's evaluation after it."""

    episode: int
    episode_return: float
    length: int
    feedback_rate: float
    evaluation: float | None  # mean return of the policy alone; None for teleoperation


def teach(task: Task, method: str, seed: int, max_episodes: int, eval_seeds: tuple[int, ...],
          teacher_params: Any = None) -> list[TeachingEpisode]:
    """A simulated participant teaching ``method`` on ``task`` until it stops or ``max_episodes``.

    The teacher is the method's kind (`tips.agents.Method.teacher`); its stop rule ends
    the run early. Learning methods are evaluated on ``eval_seeds`` after every episode.
    """
    agent = make_agent(method, task, seed)
    teacher = make_teacher(get_method(method).teacher, task, teacher_params, seed)
    env = task.make_env()
    step = step_of(env)
    agent.prepare(env)
    evaluator = Evaluator(task, eval_seeds) if agent.learns else None
    history = []
    for k, env_seed in enumerate(episode_seeds(seed, max_episodes)):
        result = run_episode(env, agent, teacher, env_seed, step)
        score = float(evaluator.returns(agent.policy).mean()) if evaluator else None
        history.append(TeachingEpisode(k + 1, result.episode_return, result.length,
                                       result.feedback_rate, score))
        if not teacher.end_episode(result.episode_return):
            break
    env.close()
    if evaluator:
        evaluator.close()
    return history
