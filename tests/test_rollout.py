"""The policy's evaluation: rollouts stepped as a batch give each rollout the return it has alone."""

from __future__ import annotations

import numpy as np
import pytest

from tips.agents.bc import BCPolicy
from tips.rollout import Evaluator
from tips.tasks import get_task

SEEDS = (3, 41, 7, 1000)


def sequential_returns(task_name: str, policy, seeds: tuple[int, ...]) -> list[float]:
    """Each rollout alone, one observation per policy call."""
    task = get_task(task_name)
    env = task.make_env()
    out = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy(obs[None].astype(np.float32))[0])
            total += float(reward)
            done = terminated or truncated
        out.append(total)
    env.close()
    return out


@pytest.mark.parametrize("task_name", ["cartpole", "reacher", "lunarlander"])
def test_batched_rollouts_return_what_each_rollout_returns_alone(task_name: str) -> None:
    task = get_task(task_name)
    policy = BCPolicy.untrained(task, seed=5).policy
    evaluator = Evaluator(task, SEEDS)
    try:
        batched = evaluator.returns(policy)
        again = evaluator.returns(policy)
    finally:
        evaluator.close()
    alone = sequential_returns(task_name, policy, SEEDS)
    # float32 forwards of a batch and of one row may differ in the last bits: equal up to rounding
    np.testing.assert_allclose(batched, alone, rtol=1e-6)
    np.testing.assert_array_equal(batched, again)  # the environments are re-seeded on every evaluation
    if task_name != "cartpole":  # an untrained CartPole policy falls over after about as many steps each time
        assert len(set(alone)) == len(SEEDS)  # every rollout has its own seed
