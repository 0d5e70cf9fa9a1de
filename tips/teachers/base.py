"""Machinery every simulated teacher shares: delay, thinning, lapses, errors, the stop rule.

A subclass only says what a person would want to correct in one (delayed) observation:
`wanted(seen_obs, last_action)` returns a sign vector, or None when there is nothing to say.
`BaseTeacher.feedback` then applies, in this order, each with draws from the teacher's own
``Generator(PCG64(seed))``:

1. thinning (corrective teachers only): the correction is due with probability
   ``engagement * (1 - fatigue)**episodes * max(min_rate, 1 - thinning * clip(n, 0, 1))``, n = last
   episode's normalised return (1 before the first episode ends);
2. lapse: a due correction is given with probability ``feedback_probability``;
3. error: each nonzero sign of a given correction is flipped with ``error_probability``.

A corrective teacher's dead band is the one it steers by times ``correction_band_scale`` (how large an
error a person bothers to correct while watching an agent); teleoperation teachers steer by it alone.

With ``decision_interval`` k > 1 the teacher judges only every k-th step of an episode and holds
what it decided (a key, or none) for the k - 1 steps after it: people correct intermittently. With
``press_steps`` m > 1 a key, once pressed, stays down for the m - 1 steps after it (a press has a
shortest duration), whatever the rule would say meanwhile.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from tips.feedback import NO_FEEDBACK, Feedback
from tips.tasks import Task
from tips.teachers.params import TeacherParams


class Teacher(Protocol):
    """What the study loop needs from a teacher, simulated or not."""

    def reset(self) -> None: ...

    def feedback(self, obs: np.ndarray, last_action: int | np.ndarray | None) -> Feedback: ...

    def end_episode(self, episode_return: float) -> bool: ...


@dataclass
class TeacherCounters:
    """Measured behaviour, over the teacher's whole life (not reset between episodes)."""

    steps: int = 0  # feedback() calls
    wanted: int = 0  # steps where the rule had a correction
    due: int = 0  # wanted steps that survived thinning (all of them for teleoperation)
    given: int = 0  # due steps without a lapse
    held: int = 0  # steps that repeated the last decision (decision_interval > 1, or a press still down)
    signs: int = 0  # nonzero signs in given feedback, each a chance to flip
    flipped: int = 0  # signs given in the wrong direction
    hold: int = 0  # given "hold still" feedback (all signs zero)

    @property
    def lapse_rate(self) -> float:
        return 1.0 - self.given / self.due if self.due else float("nan")

    @property
    def error_rate(self) -> float:
        return self.flipped / self.signs if self.signs else float("nan")


class BaseTeacher(ABC):
    """Shared part of the four teachers; subclasses define `wanted` and the class attributes."""

    kind: ClassVar[str]
    space: ClassVar[str]  # which per-task dead band: "state", "action" or "teleop"
    thins: ClassVar[bool]  # corrective teachers give less feedback as the agent improves

    def __init__(self, task: Task, params: TeacherParams, seed: int) -> None:
        self.task = task
        self.params = params
        self.rng = np.random.Generator(np.random.PCG64(seed))
        n_dims = task.n_features if self.space == "state" else (1 if task.discrete else task.action_dim)
        self.dead_band = np.asarray(params.scaled_dead_bands(task.name, self.space, n_dims, correcting=self.thins),
                                    dtype=np.float64)
        self.look_ahead = params.look_ahead(task.name)
        self.counters = TeacherCounters()
        self._seen: deque[np.ndarray] = deque(maxlen=params.reaction_delay + 1)
        self.episodes = 0
        self.last_normalised: float | None = None
        self.best_normalised = -np.inf
        self.since_improvement = 0
        self.satisfied_streak = 0
        self._step = 0
        self._decision: Feedback = NO_FEEDBACK
        self._press_left = 0  # steps the key pressed last stays down

    @abstractmethod
    def wanted(self, obs: np.ndarray, last_action: int | np.ndarray | None) -> np.ndarray | None:
        """Signs a perfect-but-human judge would give for ``obs``; None: nothing to correct."""

    @property
    def due_rate(self) -> float:
        """Probability that a wanted correction is due, from the thinning rule."""
        if not self.thins:
            return 1.0
        p = self.params
        rate = p.engagement * (1.0 - p.fatigue) ** self.episodes
        if self.last_normalised is None:
            return rate
        return rate * max(p.min_rate, 1.0 - p.thinning * float(np.clip(self.last_normalised, 0.0, 1.0)))

    def reset(self) -> None:
        """Start of an episode: forget the observations of the last one."""
        self._seen.clear()
        self._step = 0
        self._decision = NO_FEEDBACK
        self._press_left = 0

    def feedback(self, obs: np.ndarray, last_action: int | np.ndarray | None) -> Feedback:
        """The feedback for this step, judged on the observation `reaction_delay` steps ago (or the
        decision of an earlier step held, between decisions)."""
        self._seen.append(np.array(obs, dtype=np.float64))
        self.counters.steps += 1
        step, self._step = self._step, self._step + 1
        if self._press_left > 0 or step % self.params.decision_interval:
            self._press_left = max(0, self._press_left - 1)
            self.counters.held += 1
            return self._decision
        self._decision = self._decide(last_action)
        if self._decision.given:
            self._press_left = self.params.press_steps - 1
        return self._decision

    def _decide(self, last_action: int | np.ndarray | None) -> Feedback:
        c = self.counters
        h = self.wanted(self._seen[0], last_action)
        if h is None:
            return NO_FEEDBACK
        c.wanted += 1
        if self.thins and self.rng.random() >= self.due_rate:
            return NO_FEEDBACK
        c.due += 1
        if self.rng.random() >= self.params.feedback_probability:
            return NO_FEEDBACK
        c.given += 1
        h = np.array(h, dtype=np.int8)
        nonzero = np.flatnonzero(h)
        if nonzero.size == 0:
            c.hold += 1
        else:
            flip = self.rng.random(nonzero.size) < self.params.error_probability
            h[nonzero[flip]] *= -1
            c.signs += nonzero.size
            c.flipped += int(flip.sum())
        return Feedback(h=h)

    def end_episode(self, episode_return: float) -> bool:
        """Record the return (the one the person is shown); False when the teacher stops.

        An episode improves when its normalised return exceeds the best so far by more than
        `min_improvement` (the best is only moved then). Teaching stops after `patience`
        episodes in a row without improvement (the person gives up), or once `satisfied_episodes`
        episodes in a row reached `satisfied_return` (the person is content), but never before
        `min_episodes` episodes. A teleoperation teacher with `teleop_episodes` set stops after that many.
        """
        self.episodes += 1
        p = self.params
        n = float(self.task.normalise_return(episode_return))
        self.last_normalised = n
        if n > self.best_normalised + p.min_improvement:
            self.best_normalised = n
            self.since_improvement = 0
        else:
            self.since_improvement += 1
        self.satisfied_streak = self.satisfied_streak + 1 if n >= p.satisfied_return else 0
        if not self.thins and p.teleop_episodes is not None:
            return self.episodes < p.teleop_episodes
        if self.episodes < p.min_episodes:
            return True
        return not (self.since_improvement >= p.patience or self.satisfied_streak >= p.satisfied_episodes)
