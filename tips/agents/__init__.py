"""The methods. Every agent has the same protocol:

- ``prepare(env, explored=None)``: anything before the first episode (agents that ``explores``, TIPS
  and state teleoperation, explore N_e steps and fit the FDM, or start from ``explored``, one
  exploration shared by several agents: `tips.dynamics.explore_once`);
- ``act(obs, feedback) -> action``: one step, given this step's `tips.feedback.Feedback`;
- ``observe(next_obs)``: the outcome of that action;
- ``end_episode()``;
- ``policy(obs) -> action``: the learnt policy alone, for evaluation (``learns`` is True);
- ``state_dict()`` / ``load_state_dict()``: networks, optimisers, buffers and RNG, so that a
  resumed run continues bit-for-bit;
- ``last``: a `StepInfo` saying whether the last step used feedback and is a demonstration.

`METHODS` is the one registry of what a method is: its agent (which says its ``space`` and whether
it ``learns``), its name in the paper, and the simulated teacher kind that plays a participant of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from tips.agents.dcoach import DCoachAgent
from tips.agents.teleop import ActionTeleop, StateTeleop
from tips.agents.tips import TipsAgent
from tips.tasks import Task


@dataclass(frozen=True)
class Method:
    """One method of the study."""

    name: str
    agent: type
    label: str  # as the paper's figures name it
    teacher: str  # the `tips.teachers` kind that plays a participant of this method

    @property
    def space(self) -> str:
        """'state' or 'action': what the participant's keys talk about."""
        return self.agent.space

    @property
    def learns(self) -> bool:
        """Whether a policy is learnt (and evaluated); teleoperation learns none."""
        return self.agent.learns


METHODS: dict[str, Method] = {m.name: m for m in (
    Method("tips", TipsAgent, "TIPS (S)", "state"),
    Method("dcoach", DCoachAgent, "D-COACH (A)", "action"),
    Method("teleop_state", StateTeleop, "Teleoperation (S)", "state_teleop"),
    Method("teleop_action", ActionTeleop, "Teleoperation (A)", "action_teleop"),
)}
METHOD_NAMES: tuple[str, ...] = tuple(METHODS)
LEARNING_METHODS: tuple[str, ...] = tuple(m.name for m in METHODS.values() if m.learns)
TELEOP_METHODS: tuple[str, ...] = tuple(m.name for m in METHODS.values() if not m.learns)


def get_method(name: str) -> Method:
    """The method called ``name``; ValueError naming the methods if there is none."""
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; methods: {', '.join(METHODS)}")
    return METHODS[name]


def make_agent(method: str, task: Task, seed: int) -> Any:
    """A fresh agent of ``method`` for ``task``, every random draw seeded from ``seed``."""
    return get_method(method).agent(task, seed)


__all__ = ["LEARNING_METHODS", "METHODS", "METHOD_NAMES", "TELEOP_METHODS", "ActionTeleop", "DCoachAgent", "Method",
           "StateTeleop", "TipsAgent", "get_method", "make_agent"]
