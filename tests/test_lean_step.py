"""The lean step against gymnasium's own step: the same values, or not used at all."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.box2d.lunar_lander import heuristic
from gymnasium.error import ResetNeeded

from analysis.calibration.simulate import TaskSimulator
from study.protocol import load_protocol
from study.tables import load_tables
from tips.agents.bc import BCPolicy
from tips.lean_step import lean_step
from tips.rollout import Evaluator
from tips.tasks import get_task
from tips.teachers import TeacherParams


def _same_steps(real: gym.Env, twin: gym.Env, seeds: list[int], low: np.ndarray, high: np.ndarray) -> int:
    """Step ``real`` with its own step and ``twin`` with the lean one on the same actions; assert every
    result and the simulation state equal; return the steps compared."""
    step = lean_step(twin)
    assert step is not None
    rng = np.random.default_rng(11)
    compared = 0
    for seed in seeds:
        a, _ = real.reset(seed=seed)
        b, _ = twin.reset(seed=seed)
        np.testing.assert_array_equal(a, b)
        done = False
        while not done:
            # beyond the limits too: ActionLimit clips them
            action = rng.uniform(1.5 * low, 1.5 * high).astype(np.float32)
            ours = step(action)
            theirs = real.step(action)
            np.testing.assert_array_equal(ours[0], theirs[0])
            assert ours[1] == theirs[1] and type(ours[1]) is type(theirs[1])
            assert ours[2:4] == theirs[2:4]
            compared += 1
            done = theirs[2] or theirs[3]
        for field in ("qpos", "qvel", "qacc", "ctrl", "xpos"):
            np.testing.assert_array_equal(getattr(real.unwrapped.data, field), getattr(twin.unwrapped.data, field))
    return compared


def test_the_reacher_step_gives_what_gymnasium_gives_to_the_episode_limit() -> None:
    task = get_task("reacher")
    low, high = task.action_bounds()
    compared = _same_steps(task.make_env(), task.make_env(), [3, 41, 2**31 - 1], low, high)
    assert compared == 3 * task.max_steps  # every episode ran to its limit, and truncated there


def test_the_reward_weights_and_the_time_limit_are_the_environment_s() -> None:
    def make() -> gym.Env:
        return gym.make("Reacher-v5", max_episode_steps=37, reward_dist_weight=0.7, reward_control_weight=0.3)

    space = make().action_space
    assert _same_steps(make(), make(), [5, 6], space.low, space.high) == 2 * 37


def _same_lander_steps(make: object, seeds: list[int]) -> dict[object, int]:
    """Land, crash and drift gymnasium's LunarLander and a twin stepped lean on the same actions; assert
    every result equal; return how many episodes ended each way (-100, +100, "truncated")."""
    real, twin = make(), make()  # type: ignore[operator]
    step = lean_step(twin)
    assert step is not None
    rng = np.random.default_rng(5)
    ends: dict[object, int] = {}
    for k, seed in enumerate(seeds):
        obs, _ = real.reset(seed=seed)
        np.testing.assert_array_equal(obs, twin.reset(seed=seed)[0])
        done = False
        while not done:
            if k % 3 == 0:  # beyond the limits, both engines: mostly crashes
                action = rng.uniform(-1.5, 1.5, 2).astype(np.float32)
            else:  # gymnasium's landing controller, noisy every third episode: lands and comes to rest
                action = np.asarray(heuristic(real.unwrapped, obs), dtype=np.float32)
                if k % 3 == 2:
                    action += rng.normal(0.0, 0.3, 2).astype(np.float32)
            ours = step(action)
            theirs = real.step(action)
            np.testing.assert_array_equal(ours[0], theirs[0])
            assert ours[1] == theirs[1] and type(ours[1]) is type(theirs[1])
            assert ours[2:4] == theirs[2:4]
            obs, done = theirs[0], theirs[2] or theirs[3]
        end = theirs[1] if theirs[2] else "truncated"
        ends[end] = ends.get(end, 0) + 1
        a, b = real.unwrapped.lander, twin.unwrapped.lander
        assert (tuple(a.position), tuple(a.linearVelocity), a.angle) == (tuple(b.position), tuple(b.linearVelocity),
                                                                         b.angle)
    return ends


def test_the_lander_step_gives_what_gymnasium_gives_when_it_lands_and_crashes() -> None:
    ends = _same_lander_steps(get_task("lunarlander").make_env, list(range(12)))
    assert ends.get(-100, 0) >= 3 and ends.get(100, 0) >= 3  # both ends of an episode were compared


def test_the_lander_step_keeps_the_environment_s_time_limit() -> None:
    ends = _same_lander_steps(lambda: gym.make("LunarLander-v3", continuous=True, max_episode_steps=40), [1, 2, 4])
    assert ends == {"truncated": 3}


def test_a_chain_it_does_not_know_is_left_to_gymnasium() -> None:
    assert lean_step(get_task("cartpole").make_env()) is None
    assert lean_step(gym.make("LunarLander-v3")) is None  # discrete actions
    assert lean_step(gym.make("LunarLander-v3", continuous=True, enable_wind=True)) is None
    reacher = get_task("reacher")
    assert lean_step(gym.wrappers.ClipReward(reacher.make_env(), -1.0, 0.0)) is None  # changes the reward
    assert lean_step(gym.make("Reacher-v5", disable_env_checker=True)) is None  # no checker where we expect it
    assert lean_step(reacher.make_env(render_mode="rgb_array")) is None


def test_before_a_reset_it_raises_what_gymnasium_raises() -> None:
    env = get_task("reacher").make_env()
    step = lean_step(env)
    assert step is not None
    with pytest.raises(ResetNeeded):
        step(np.zeros(2, dtype=np.float32))


def test_a_lean_evaluation_returns_what_gymnasium_s_steps_return() -> None:
    task = get_task("reacher")
    policy = BCPolicy.untrained(task, seed=2).policy
    seeds = (8, 9, 10)
    lean, plain = Evaluator(task, seeds), Evaluator(task, seeds, lean=False)
    try:
        assert all(s is not e.step for s, e in zip(lean.steps, lean.envs, strict=True))
        assert all(s == e.step for s, e in zip(plain.steps, plain.envs, strict=True))
        first = lean.returns(policy)
        np.testing.assert_array_equal(first, plain.returns(policy))
        np.testing.assert_array_equal(lean.returns(policy), first)  # and again, from its reset
    finally:
        lean.close()
        plain.close()


def test_the_fit_s_teaching_runs_step_lean_with_the_same_episodes() -> None:
    task = get_task("reacher", max_steps=60, n_explore=120, fdm_epochs=2, fdm_updates_per_episode=4,
                    n_action_samples=40)
    params = TeacherParams(feedback_probability=1.0, min_episodes=3)
    runs = {}
    for lean in (True, False):
        sim = TaskSimulator(task, 3, lean=lean)
        assert (sim.step == sim._env.step) is not lean  # lean: not gymnasium's step
        runs[lean] = [sim.run(method, params, 1, 3) for method in ("tips", "teleop_state", "dcoach")]
        sim.close()
    assert runs[True] == runs[False]  # every episode's return, length and feedback, value for value
    assert any(r["feedback_rate"] > 0 for run in runs[True] for r in run)  # the teachers taught


ONE_TASK = """\
name: {task}-lean
seed: 3
conditions:
  - {{id: teleop_action, method: teleop_action, space: action, label: Drive}}
  - {{id: tips, method: tips, space: state, label: Teach}}
tasks:
  - task: {task}
    participants: "1"
    overrides: {{n_explore: 200, fdm_epochs: 2, max_steps: 40}}
episodes: {{max_per_condition: 2, evaluation_rollouts: 1, practice: 0}}
"""


@pytest.mark.parametrize("task_name", ["reacher", "lunarlander"])
def test_a_session_stores_what_gymnasium_s_own_steps_give(tmp_path: Path, task_name: str) -> None:
    protocol = tmp_path / f"{task_name}.yaml"
    protocol.write_text(ONE_TASK.format(task=task_name))
    env_vars = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1")
    subprocess.run([sys.executable, "-m", "study_cli", "run", "--participant", "1", "--simulated", "--protocol",
                    str(protocol), "--data-dir", str(tmp_path / "data")], env=env_vars, check=True,
                   capture_output=True, timeout=600)
    tables = load_tables(tmp_path / "data")
    task = load_protocol(protocol).make_task(1, task_name)
    env = task.make_env()
    assert lean_step(env) is not None  # the session's steps were lean ones
    obs_cols = [f"obs_{j}" for j in range(task.obs_dim)]
    act_cols = [f"action_{j}" for j in range(task.action_dim)]
    episodes = tables["episodes"]
    assert len(episodes) == 4
    for e in episodes.itertuples():
        steps = tables["steps"][(tables["steps"]["condition"] == e.condition)
                                & (tables["steps"]["episode"] == e.episode)].sort_values("t")
        obs, _ = env.reset(seed=int(e.seed))
        ended = []
        for s in steps.itertuples(index=False):
            row = s._asdict()
            assert np.array_equal(np.array([row[c] for c in obs_cols], dtype=np.float32), obs.astype(np.float32))
            obs, reward, terminated, truncated, _ = env.step(np.array([row[c] for c in act_cols], dtype=np.float32))
            assert row["reward"] == reward
            ended.append(terminated or truncated)
        assert len(steps) == e.length and ended == [False] * (e.length - 1) + [True]  # and ended where it did
    env.close()
