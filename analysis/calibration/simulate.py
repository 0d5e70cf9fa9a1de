"""Cheap in-memory simulations of people for the fit: no store, no evaluation rollouts.

One `TaskSimulator` per task and process. As in a study's set, each simulated person has an exploration
phase of their own (the N_e samples and the first FDM fit, seeded from (seed, person)), which both their
exploring conditions (TIPS, state-space teleoperation) start from, and a policy of their own (seeded from
(seed, person, method) too). Each is made the first time the person is simulated and copied from then on, so
every trial meets a person with the same exploration: trials differ by their parameters alone. (With one
exploration shared by every simulated person, a fit's state-space returns all carried that one FDM's
luck: Reacher's state-space teleoperation, the same teacher and people, averaged 0.33-0.54 over five
exploration seeds.) Episodes are seeded from (seed, person, method), teachers from the same, so a
trial's simulation is a function of its parameters and the seed.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pandas as pd

from analysis.calibration.targets import EPISODE_COLUMNS
from tips.agents import get_method, make_agent
from tips.dynamics import explore_once
from tips.lean_step import step_of
from tips.rollout import episode_seeds, run_episode
from tips.tasks import Task
from tips.teachers import TeacherParams, make_teacher


def _seed(*parts: int) -> int:
    return int(np.random.SeedSequence(list(parts)).generate_state(1)[0])


METHOD_CODE = {"teleop_action": 1, "teleop_state": 2, "dcoach": 3, "tips": 4}
EXPLORATION_CODE, AGENT_CODE = 5, 6  # streams of a person beside their episodes and teacher


class _Recording:
    """An agent whose every chosen action is kept with the observation it was chosen for and whether a
    key was held."""

    def __init__(self, agent: Any) -> None:
        self.agent = agent
        self.obs: list[np.ndarray] = []
        self.actions: list[np.ndarray] = []
        self.keyed: list[bool] = []

    def act(self, obs: np.ndarray, feedback: Any) -> Any:
        action = self.agent.act(obs, feedback)
        self.obs.append(np.asarray(obs, dtype=np.float64))
        self.actions.append(np.atleast_1d(np.asarray(action, dtype=np.float64)))
        self.keyed.append(bool(feedback.given))
        return action

    def __getattr__(self, name: str) -> Any:
        return getattr(self.agent, name)

    def take(self, participant: int, task: str, condition: str, episode: int) -> pd.DataFrame:
        """The episode's steps as `analysis.calibration.agreement.per_set` reads them; the record starts anew."""
        obs, actions, keyed = np.array(self.obs), np.array(self.actions), np.array(self.keyed, dtype=bool)
        self.obs, self.actions, self.keyed = [], [], []
        return pd.DataFrame({"participant": participant, "task": task, "condition": condition, "episode": episode,
                             "t": np.arange(len(obs)), **{f"obs_{i}": obs[:, i] for i in range(obs.shape[1])},
                             **{f"action_{j}": actions[:, j] for j in range(actions.shape[1])}, "keyed": keyed})


class TaskSimulator:
    """Runs simulated people on one task; explorations are cached per person, prepared agents per method
    and person."""

    def __init__(self, task: Task, seed: int, lean: bool = True) -> None:
        self.task = task
        self.seed = seed
        self._prepared: dict[tuple[str, int], Any] = {}
        self._explored: dict[int, dict[str, Any]] = {}
        self._env = task.make_env()
        # with ``lean``, the episodes step through `tips.lean_step` where it knows the environment: the same
        # values as its own step, without gymnasium's Python around the physics
        self.step = step_of(self._env, lean)

    def agent(self, method: str, person: int) -> Any:
        """A fresh copy of ``person``'s agent of the method after their exploration phase."""
        key = (method, person)
        if key not in self._prepared:
            agent = make_agent(method, self.task, _seed(self.seed, person, METHOD_CODE[method], AGENT_CODE))
            agent.prepare(self._env, self.exploration(person) if agent.explores else None)
            self._prepared[key] = agent
        return copy.deepcopy(self._prepared[key])

    def exploration(self, person: int) -> dict[str, Any]:
        """``person``'s exploration phase (`tips.dynamics.explore_once`), shared by their exploring agents."""
        if person not in self._explored:
            self._explored[person] = explore_once(self.task, _seed(self.seed, person, EXPLORATION_CODE), self._env)
        return self._explored[person]

    def run(self, method: str, params: TeacherParams, person: int, max_episodes: int,
            stop: bool = True, steps: list[pd.DataFrame] | None = None) -> list[dict[str, Any]]:
        """One person's condition of ``method``: episodes until the teacher stops (``stop``) or the cap; each
        episode's steps appended to ``steps`` when given."""
        spec = get_method(method)
        agent = self.agent(method, person) if steps is None else _Recording(self.agent(method, person))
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
