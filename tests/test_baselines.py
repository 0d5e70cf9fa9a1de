"""BC* and GAIL*: the learners on oracle data, the GAIL machinery, and the per-participant table
computed from a real simulated study (the real CLI, the real store), with its cache."""

from __future__ import annotations

import dataclasses
import hashlib
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from stable_baselines3.common.env_util import make_vec_env

from analysis.baselines import (
    NO_SUCCESS,
    BaselineSettings,
    compute_baselines,
    demonstrations,
    successful_episodes,
)
from benchmarks.common import ORACLE_SIMULATED, LocalRayHead
from study.executors import ray_available
from study.protocol import load_protocol
from study.tables import load_tables
from tips.agents.bc import BCPolicy, train_bc
from tips.agents.gail import DiscriminatorReward, DiscriminatorTrainer, GAILConfig, GAILPolicy, train_gail
from tips.rollout import Evaluator
from tips.tasks import get_task
from tips.teachers import oracle_action

sys.path.insert(0, str(Path(__file__).parent))
from test_cli import small_protocol, study  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CARTPOLE, REACHER = get_task("cartpole"), get_task("reacher")
TINY_GAIL = GAILConfig(n_steps=512, n_epochs=2, disc_steps=4)


def oracle_demos(task, episodes: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(obs, action) pairs of the oracle controller driving ``task`` for a few episodes."""
    env = task.make_env()
    obs_list, act_list = [], []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        done = False
        while not done:
            action = oracle_action(task, obs)
            obs_list.append(obs)
            act_list.append(action)
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    env.close()
    return np.asarray(obs_list, dtype=np.float32), np.asarray(act_list, dtype=np.float32)


def random_pairs(task, n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(obs, action) pairs of a uniformly random policy."""
    env = task.make_env()
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    obs_list, act_list = [], []
    for _ in range(n):
        action = int(rng.integers(task.action_dim)) if task.discrete else rng.uniform(*task.action_bounds())
        obs_list.append(obs)
        act_list.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
    env.close()
    return np.asarray(obs_list, dtype=np.float32), np.asarray(act_list, dtype=np.float32)


# --------------------------------------------------------------------------- BC


def test_bc_clones_the_cartpole_oracle_and_is_seeded() -> None:
    obs, actions = oracle_demos(CARTPOLE, 3)
    bc = train_bc(CARTPOLE, obs, actions, epochs=15, seed=3)
    evaluator = Evaluator(CARTPOLE, (11, 12, 13, 14))
    assert evaluator.returns(bc.policy).mean() >= 195
    again = train_bc(CARTPOLE, obs, actions, epochs=15, seed=3)
    for a, b in zip(bc.net.parameters(), again.net.parameters(), strict=True):
        assert torch.equal(a, b)
    restored = BCPolicy.untrained(CARTPOLE, seed=99)
    restored.load_state_dict(bc.state_dict())
    np.testing.assert_array_equal(restored.policy(obs[:50]), bc.policy(obs[:50]))
    assert bc.policy(obs[:5]).dtype == np.int64


def test_bc_fits_the_demonstrated_reacher_actions() -> None:
    obs, actions = oracle_demos(REACHER, 2)
    bc = train_bc(REACHER, obs, actions, epochs=40, seed=0, holdout=0.1)
    predicted = bc.policy(obs)
    low, high = REACHER.action_bounds()
    assert predicted.shape == actions.shape and predicted.dtype == np.float32
    assert (predicted >= low - 1e-6).all() and (predicted <= high + 1e-6).all()
    mse = float(np.mean((predicted - actions) ** 2))
    assert mse < 0.2 * float(actions.var()), (mse, actions.var())
    assert "val_loss" in bc.history[-1] and bc.history[-1]["train_loss"] < bc.history[0]["train_loss"]


# --------------------------------------------------------------------------- GAIL


def test_the_discriminator_separates_expert_from_random_pairs_and_rewards_the_expert() -> None:
    expert_obs, expert_act = oracle_demos(CARTPOLE, 2)
    rand_obs, rand_act = random_pairs(CARTPOLE, 400)
    trainer = DiscriminatorTrainer(CARTPOLE, expert_obs, expert_act, GAILConfig(), seed=0)
    before = trainer.net.probability(expert_obs, expert_act)
    assert np.allclose(before, 0.5, atol=0.1)  # a near-neutral start
    trainer.update(rand_obs, rand_act, steps=300)
    assert (trainer.net.probability(expert_obs, expert_act) > 0.5).mean() > 0.9
    # near the upright start a random action is often the oracle's too: no perfect separation there
    assert (trainer.net.probability(rand_obs, rand_act) < 0.5).mean() > 0.8
    for kind in ("gail", "logit"):
        expert_r = trainer.net.reward(expert_obs, expert_act, kind)
        random_r = trainer.net.reward(rand_obs, rand_act, kind)
        assert expert_r.mean() > random_r.mean() + 1.0
    np.testing.assert_allclose(trainer.net.reward(expert_obs, expert_act, "gail"),
                               -np.log(1 - trainer.net.probability(expert_obs, expert_act)), rtol=1e-4, atol=1e-5)


def test_the_reward_wrapper_replaces_the_environment_reward_with_the_discriminators() -> None:
    obs_e, act_e = oracle_demos(REACHER, 1)
    trainer = DiscriminatorTrainer(REACHER, obs_e, act_e, GAILConfig(), seed=0)
    venv = DiscriminatorReward(make_vec_env(REACHER.make_env, n_envs=2, seed=0), trainer.net, "gail")
    obs = venv.reset()
    rng = np.random.default_rng(0)
    for _ in range(5):
        actions = rng.uniform(-0.5, 0.5, size=(2, 2)).astype(np.float32)
        expected = trainer.net.reward(obs, actions, "gail")
        obs, rewards, _, infos = venv.step(actions)
        np.testing.assert_allclose(rewards, expected, rtol=1e-6)
        assert all(info["env_reward"] < 0 for info in infos)  # Reacher's own reward is kept aside
    venv.close()


def test_gail_runs_end_to_end_seeded_and_gives_an_evaluable_policy() -> None:
    obs, actions = oracle_demos(CARTPOLE, 2)
    evaluator = Evaluator(CARTPOLE, (5, 6, 7))
    runs = [train_gail(CARTPOLE, obs, actions, timesteps=2048, seed=1) for _ in range(2)]
    returns = [evaluator.returns(g.policy) for g in runs]
    np.testing.assert_array_equal(returns[0], returns[1])
    assert runs[0].timesteps == 2048 and len(runs[0].history) == 2
    assert (returns[0] >= 1).all() and runs[0].policy(obs[:4]).dtype == np.int64
    restored = GAILPolicy.untrained(CARTPOLE)
    restored.load_state_dict(runs[0].state_dict())
    np.testing.assert_array_equal(evaluator.returns(restored.policy), returns[0])
    reacher = train_gail(REACHER, *oracle_demos(REACHER, 1), timesteps=512, seed=0, config=TINY_GAIL)
    actions = reacher.policy(obs_r := oracle_demos(REACHER, 1)[0][:10])
    assert actions.shape == (len(obs_r), 2) and (np.abs(actions) <= 0.5 + 1e-6).all()


def test_gail_leaves_nothing_in_the_temporary_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import tempfile

    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert tempfile.gettempdir() == str(tmp_path)
    obs, actions = oracle_demos(CARTPOLE, 1)
    trained = train_gail(CARTPOLE, obs, actions, timesteps=512, seed=0, config=TINY_GAIL)
    assert trained.timesteps >= 512
    assert list(tmp_path.iterdir()) == []  # PPO's default logger makes an SB3-<time> folder here


# --------------------------------------------------------------------------- the per-participant table


def fingerprint(data: Path) -> dict[str, str]:
    return {str(p.relative_to(data)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(data.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory):
    """A tiny CartPole study of 2 simulated participants, its tables, and the data's fingerprint. The
    oracle teachers teleoperate every episode to success, which the tests below count on."""
    root = tmp_path_factory.mktemp("baselines")
    protocol_path = small_protocol(root, participants=2, episodes=2, simulated=ORACLE_SIMULATED)
    data = root / "data"
    study("simulate", "--protocol", str(protocol_path), "--data-dir", str(data), "--workers", "2")
    protocol = load_protocol(protocol_path)
    before = fingerprint(data)
    tables = load_tables(data)
    settings = dataclasses.replace(BaselineSettings.from_protocol(protocol), bc_epochs=5,
                                   gail_timesteps={"cartpole": 1024}, gail=TINY_GAIL)
    return protocol, tables, settings, data, before


def test_successful_episodes_and_demonstrations_use_teleoperation_only(simulated) -> None:
    protocol, tables, _, _, _ = simulated
    eps = successful_episodes(tables["episodes"], protocol, tables["conditions"])
    assert set(eps["method"]) == {"teleop_state", "teleop_action"} and "__practice__" not in set(eps["condition"])
    assert len(eps) == 2 * 2 * 2  # participants x spaces x episodes
    np.testing.assert_allclose(eps["normalised_return"], eps["return"] / 200.0)
    obs, actions = demonstrations(tables["steps"], eps[eps["space"] == "action"])
    steps = tables["steps"].merge(eps[eps["space"] == "action"][["participant", "attempt", "condition", "episode"]])
    assert len(obs) == int(steps["demonstrated"].sum()) < len(steps)  # CartPole's idle random actions left out
    assert obs.shape[1] == 4 and actions.shape[1] == 1 and set(np.unique(actions)) <= {0.0, 1.0}


def test_compute_baselines_reports_the_better_space_and_caches(simulated, tmp_path: Path) -> None:
    protocol, tables, settings, data, before = simulated
    cache = tmp_path / "cache"
    messages: list[str] = []
    first = compute_baselines(protocol, tables, cache, workers=2, progress=messages.append, settings=settings,
                              data_dir=data)
    assert sorted(zip(first["participant"], first["method"], strict=True)) == [
        (1, "bc"), (1, "gail"), (2, "bc"), (2, "gail")]
    assert (first["status"] == "ok").all() and (first["cache"] == "miss").all() and len(messages) == 4
    best = np.where(first["return_state"] >= first["return_action"], "state", "action")
    assert list(first["source_space"]) == list(best)
    np.testing.assert_allclose(first["return_mean"], first[["return_state", "return_action"]].max(axis=1))
    np.testing.assert_allclose(first["normalised_return"], first["return_mean"] / 200.0)
    assert (first["n_episodes_state"] == 2).all() and (first["n_episodes_action"] == 2).all()
    assert (first.query("method == 'gail'")["env_steps"] == 1024).all()
    assert len(list(cache.glob("*.json"))) == 4 and not list(cache.glob("*.tmp"))

    second = compute_baselines(protocol, tables, cache, workers=2, settings=settings)
    assert (second["cache"] == "hit").all()
    pd.testing.assert_frame_equal(first.drop(columns="cache"), second.drop(columns="cache"))
    assert fingerprint(data) == before


def test_a_participant_without_a_successful_episode_gets_a_row_saying_so(simulated, tmp_path: Path) -> None:
    protocol, tables, settings, data, before = simulated
    strict = dataclasses.replace(settings, success_threshold=1.01)  # a CartPole return cannot exceed 200
    rows = compute_baselines(protocol, tables, tmp_path / "cache", settings=strict)
    assert len(rows) == 4 and (rows["status"] == NO_SUCCESS).all()
    assert (rows["n_teleop_state"] == 2).all() and (rows["n_episodes_state"] == 0).all()
    assert rows["return_mean"].isna().all() and rows["source_space"].isna().all()
    assert not (tmp_path / "cache").exists() or not list((tmp_path / "cache").iterdir())
    assert fingerprint(data) == before


def test_a_space_without_data_is_nan_and_the_other_is_reported(simulated, tmp_path: Path) -> None:
    protocol, tables, settings, _, _ = simulated
    only_state = dict(tables)
    episodes = tables["episodes"]
    only_state["episodes"] = episodes[~((episodes["participant"] == 2) & (episodes["condition"] == "teleop_action"))]
    rows = compute_baselines(protocol, only_state, tmp_path / "cache", workers=0,
                             settings=dataclasses.replace(settings, gail_timesteps={"cartpole": 512}))
    p2 = rows[rows["participant"] == 2]
    assert (p2["source_space"] == "state").all() and p2["return_action"].isna().all()
    assert (p2["n_teleop_action"] == 0).all() and (p2["return_mean"] == p2["return_state"]).all()
    with pytest.raises(ValueError, match="inside the study's data directory"):
        compute_baselines(protocol, tables, simulated[3] / "cache", settings=settings, data_dir=simulated[3])


RAY_JOB = """
import pickle, sys
from analysis.baselines import compute_baselines
from study.executors import RayExecutor
protocol, tables, settings, cache = pickle.loads(open(sys.argv[1], "rb").read())
executor = RayExecutor(sys.argv[2], packages=("tips", "study", "analysis"))
try:
    frame = compute_baselines(protocol, tables, cache, settings=settings, executor=executor)
finally:
    executor.close()
open(sys.argv[1], "wb").write(pickle.dumps(frame))
"""


@pytest.mark.skipif(ray_available() is not None, reason=ray_available() or "")
def test_baselines_trained_on_a_ray_cluster_equal_the_process_pools(simulated, tmp_path: Path) -> None:
    """A real Ray head on loopback and a driver process of its own (Ray reads its address settings when
    it is imported); the driver writes the cache, the jobs only train."""
    protocol, tables, settings, _, _ = simulated
    pool = compute_baselines(protocol, tables, tmp_path / "pool", workers=2, settings=settings)
    exchange = tmp_path / "exchange.pkl"
    exchange.write_bytes(pickle.dumps((protocol, tables, settings, tmp_path / "ray")))
    with LocalRayHead(2) as head:
        env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", **head.env)
        driver = subprocess.run([sys.executable, "-c", RAY_JOB, str(exchange), head.address], cwd=ROOT, env=env,
                                capture_output=True, text=True, timeout=600)
    assert driver.returncode == 0, driver.stderr[-3000:]
    on_ray = pickle.loads(exchange.read_bytes())
    pd.testing.assert_frame_equal(pool.drop(columns="seconds"), on_ray.drop(columns="seconds"))
    assert len(list((tmp_path / "ray").glob("*.json"))) == 4
