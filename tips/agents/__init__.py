"""The methods. Every agent has the same protocol:

- ``prepare(env)``: anything before the first episode (TIPS and state teleoperation explore N_e
  steps and fit the FDM);
- ``act(obs, feedback) -> action``: one step, given this step's `tips.feedback.Feedback`;
- ``observe(next_obs)``: the outcome of that action;
- ``end_episode()``;
- ``policy(obs) -> action``: the learnt policy alone, for evaluation (``learns`` is True);
- ``state_dict()`` / ``load_state_dict()``: networks, optimisers, buffers and RNG, so that a
  resumed run continues bit-for-bit;
- ``last``: a `StepInfo` saying whether the last step used feedback and is a demonstration.
"""

from __future__ import annotations

from typing import Any

from tips.agents.dcoach import DCoachAgent
from tips.agents.teleop import ActionTeleop, StateTeleop
from tips.agents.tips import TipsAgent
from tips.tasks import Task

AGENTS: dict[str, type] = {
    "tips": TipsAgent,
    "dcoach": DCoachAgent,
    "teleop_state": StateTeleop,
    "teleop_action": ActionTeleop,
}
METHODS = tuple(AGENTS)


def make_agent(method: str, task: Task, seed: int) -> Any:
    """A fresh agent of ``method`` for ``task``, every random draw seeded from ``seed``."""
    if method not in AGENTS:
        raise ValueError(f"unknown method {method!r}; methods: {', '.join(AGENTS)}")
    return AGENTS[method](task, seed)


__all__ = ["AGENTS", "METHODS", "ActionTeleop", "DCoachAgent", "StateTeleop", "TipsAgent", "make_agent"]
