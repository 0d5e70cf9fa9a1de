"""Cheap in-memory simulations of people for the fit: no store, no evaluation rollouts.

One `TaskSimulator` per task and process. Agents that explore before their first episode (TIPS,
state-space teleoperation) explore and fit their first FDM once; every simulated person starts from
a copy of that agent (a tiny setting of the fit: the exploration does not depend on the person).
Episodes are seeded from (seed, person, method), teachers from the same, so a trial's simulation is
a function of its parameters and the seed.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pandas as pd

from analysis.calibration.targets import EPISODE_COLUMNS
from tips.agents import get_method, make_agent
from tips.lean_step import step_of
from tips.rollout import episode_seeds, run_episode
from tips.tasks import Task
from tips.teachers import TeacherParams, make_teacher


def _seed(*parts: int) -> int:
    return int(np.random.SeedSequence(list(parts)).generate_state(1)[0])


METHOD_CODE = {"teleop_action": 1, "teleop_state": 2, "dcoach": 3, "tips": 4}


class _Recording:
    """An agent whose every chosen action is kept with the observation it was chosen for."""

    def __init__(self, agent: Any) -> None:
        self.agent = agent
        self.obs: list[np.ndarray] = []
        self.actions: list[np.ndarray] = []

    def act(self, obs: np.ndarray, feedback: Any) -> Any:
        action = self.agent.act(obs, feedback)
        self.obs.append(np.asarray(obs, dtype=np.float64))
        self.actions.append(np.atleast_1d(np.asarray(action, dtype=np.float64)))
        return action

    def __getattr__(self, name: str) -> Any:
        return getattr(self.agent, name)

    def take(self, participant: int, task: str, condition: str, episode: int) -> pd.DataFrame:
        """The episode's steps as `analysis.calibration.agreement.per_set` reads them; the record starts anew."""
        obs, actions = np.array(self.obs), np.array(self.actions)
        self.obs, self.actions = [], []
        return pd.DataFrame({"participant": participant, "task": task, "condition": condition, "episode": episode,
                             "t": np.arange(len(obs)), **{f"obs_{i}": obs[:, i] for i in range(obs.shape[1])},
                             **{f"action_{j}": actions[:, j] for j in range(actions.shape[1])}})


class TaskSimulator:
    """Runs simulated people on one task; prepared agents are cached per method."""

    def __init__(self, task: Task, seed: int, lean: bool = True) -> None:
        self.task = task
        self.seed = seed
        self._prepared: dict[str, Any] = {}
        self._env = task.make_env()
        # with ``lean``, the episodes step through `tips.lean_step` where it knows the environment: the same
        # values as its own step, without gymnasium's Python around the physics
        self.step = step_of(self._env, lean)

    def agent(self, method: str) -> Any:
        """A fresh copy of the method's agent after its exploration phase."""
        if method not in self._prepared:
            agent = make_agent(method, self.task, _seed(self.seed, METHOD_CODE[method]))
            agent.prepare(self._env)
            self._prepared[method] = agent
        return copy.deepcopy(self._prepared[method])

    def run(self, method: str, params: TeacherParams, person: int, max_episodes: int,
            stop: bool = True, steps: list[pd.DataFrame] | None = None) -> list[dict[str, Any]]:
        """One person's condition of ``method``: episodes until the teacher stops (``stop``) or the cap; each
        episode's steps appended to ``steps`` when given."""
        spec = get_method(method)
        agent = self.agent(method) if steps is None else _Recording(self.agent(method))
        seed = _seed(self.seed, person, METHOD_CODE[method])
        teacher = make_teacher(spec.teacher, self.task, params, seed)
        rows = []
        for k, env_seed in enumerate(episode_seeds(seed, max_episodes)):
            result = run_episode(self._env, agent, teacher, env_seed, self.step)
            rows.append({"participant": person, "task": self.task.name, "condition": method, "method": method,
                         "space": spec.space, "episode": k + 1,
                         "normalised_return": float(self.task.normalise_return(result.episode_return)),
                         "feedback_rate": result.feedback_rate, "length": result.length,
                         "terminated": result.terminated})
            if steps is not None:
                steps.append(agent.take(person, self.task.name, method, k + 1))
            if not teacher.end_episode(result.episode_return) and stop:
                break
        return rows

    def close(self) -> None:
        self._env.close()


def frame(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """Episode rows as the frame `targets.per_set` reads."""
    return pd.DataFrame(rows, columns=EPISODE_COLUMNS)
