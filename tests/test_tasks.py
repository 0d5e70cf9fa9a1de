"""The tasks: environment changes, features, keys, overrides and validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from tips.feedback import keys_to_signs, signs_to_keys
from tips.tasks import TASKS, TaskConfigError, get_task


def test_cartpole_fails_only_beyond_forty_degrees() -> None:
    task = get_task("cartpole")
    env = task.make_env()
    env.reset(seed=0)
    env.unwrapped.state = np.array([0.0, 0.0, math.radians(30), 0.0])
    *_, terminated, _, _ = env.step(0)
    assert not terminated  # gymnasium's default 12 degrees would have ended it
    env.unwrapped.state = np.array([0.0, 0.0, math.radians(41), 0.0])
    *_, terminated, _, _ = env.step(0)
    assert terminated


def test_cartpole_semi_implicit_euler_moves_cart_within_one_step() -> None:
    env = get_task("cartpole").make_env()
    positions = []
    for action in (0, 1):
        env.reset(seed=0)
        env.unwrapped.state = np.zeros(4)
        obs, *_ = env.step(action)
        positions.append(obs[0])
    assert positions[1] > 0 > positions[0]


@pytest.mark.parametrize(("name", "limit"), [("cartpole", 200), ("reacher", 500)])
def test_episode_limit(name: str, limit: int) -> None:
    task = get_task(name)
    env = task.make_env()
    env.reset(seed=1)
    for t in range(1, limit + 1):
        if name == "cartpole":
            env.unwrapped.state = np.zeros(4)  # keep the pole up: only the time limit can end it
            action = t % 2
        else:
            action = np.zeros(2, dtype=np.float32)
        *_, terminated, truncated, _ = env.step(action)
        assert not terminated
        assert truncated == (t == limit)


def test_lunarlander_is_continuous_with_a_thousand_steps() -> None:
    task = get_task("lunarlander")
    env = task.make_env()
    assert env.action_space.shape == (2,)
    assert env.unwrapped.continuous
    assert env.get_wrapper_attr("_max_episode_steps") == 1000


def test_reacher_target_stays_fixed_over_a_whole_episode() -> None:
    task = get_task("reacher")
    env = task.make_env()
    rng = np.random.default_rng(0)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        np.testing.assert_allclose(obs[4:6], task.fixed_target)
        truncated = False
        while not truncated:
            obs, _, _, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            np.testing.assert_allclose(obs[4:6], task.fixed_target, atol=1e-9)
        np.testing.assert_allclose(env.unwrapped.data.qpos[2:4], task.fixed_target, atol=1e-9)


def test_reacher_actions_are_limited_to_half_the_range() -> None:
    task = get_task("reacher")
    env = task.make_env()
    assert np.allclose(env.action_space.high, 0.5) and np.allclose(env.action_space.low, -0.5)
    env.reset(seed=0)
    env.step(np.array([1.0, -1.0], dtype=np.float32))
    np.testing.assert_allclose(env.unwrapped.data.ctrl, [0.5, -0.5])
    low, high = task.action_bounds()
    np.testing.assert_allclose(high, 0.5)


def test_the_action_limit_clips_exactly_as_np_clip() -> None:
    env = get_task("reacher").make_env()
    low, high = env.action_space.low, env.action_space.high
    values = np.array([[0.3, -0.9], [1e9, -1e9], [-0.0, 0.0], [0.5, -0.5], [np.nan, 0.2], [np.inf, -np.inf]])
    rng = np.random.default_rng(0)
    for a in [*values, *rng.normal(0, 1, (200, 2))]:
        for dtype in (np.float32, np.float64):
            got, want = env.action(a.astype(dtype)), np.clip(a.astype(dtype), low, high)
            assert got.dtype == want.dtype
            np.testing.assert_array_equal(got, want)
            assert np.array_equal(np.signbit(got), np.signbit(want))


def test_reacher_fingertip_feature_matches_the_simulator() -> None:
    task = get_task("reacher")
    env = task.make_env()
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        tip = env.unwrapped.data.body("fingertip").xpos[:2]
        np.testing.assert_allclose(task.phi(obs), tip, atol=1e-6)
        np.testing.assert_allclose(task.phi(obs), obs[8:10] + obs[4:6], atol=1e-6)


def test_features_are_batched() -> None:
    task = get_task("cartpole")
    obs = torch.tensor([[0.1, 0.0, 0.2, 0.0], [-0.3, 1.0, -0.1, 0.0]])
    np.testing.assert_allclose(task.phi(obs)[:, 0], obs[:, 0] + torch.sin(obs[:, 2]), rtol=1e-6)
    lander = get_task("lunarlander")
    assert lander.phi(np.zeros((7, 8))).shape == (7, 2)
    assert get_task("lunarlander", features="lander_position").phi(np.arange(8.0)).tolist() == [1.0, 4.0]


def test_table_4_1_numbers() -> None:
    cp, re, ll = TASKS["cartpole"], TASKS["reacher"], TASKS["lunarlander"]
    assert (cp.error_constant, re.error_constant, ll.error_constant) == (0.1, 0.008, 0.15)
    assert (cp.n_explore, re.n_explore, ll.n_explore) == (500, 10_000, 20_000)
    assert (re.n_action_samples, ll.n_action_samples) == (500, 500)
    assert cp.fdm_layers == cp.policy_layers == (16, 16)
    assert re.fdm_layers == ll.fdm_layers == (64, 64) and re.policy_layers == (32, 32)
    assert {t.fdm_lr for t in TASKS.values()} == {0.005}
    assert (cp.fdm_batch, re.fdm_batch, ll.policy_batch) == (16, 32, 32)
    assert {t.t_update for t in TASKS.values()} == {10}
    assert {(t.immediate_updates, t.replay_updates) for t in TASKS.values()} == {(1, 1)}  # Algorithm 3
    assert (cp.step_ms, re.step_ms, ll.step_ms) == (75, 50, 80)
    assert (cp.return_range, re.return_range, ll.return_range) == ((0, 200), (-100, 0), (-300, 250))


def test_normalised_return() -> None:
    task = get_task("lunarlander")
    assert task.normalise_return(-300) == 0.0 and task.normalise_return(250) == 1.0
    assert get_task("reacher").normalise_return(-150) == pytest.approx(-0.5)  # not clipped


def test_overrides_by_name_with_yaml_lists() -> None:
    task = get_task("reacher", error_constant=0.01, fdm_layers=[8, 8], n_explore=100)
    assert task.error_constant == 0.01 and task.fdm_layers == (8, 8) and task.n_explore == 100
    assert TASKS["reacher"].error_constant == 0.008  # the registry is untouched


def test_unknown_task_and_field_list_what_exists() -> None:
    with pytest.raises(TaskConfigError, match="cartpole, reacher, lunarlander"):
        get_task("acrobot")
    with pytest.raises(TaskConfigError, match="error_constant") as err:
        get_task("reacher", eror_constant=0.1)
    assert "eror_constant" in str(err.value)


@pytest.mark.parametrize(
    ("field", "value"),
    [("error_constant", 0.0), ("error_constant", -1.0), ("n_action_samples", 0),
     ("fdm_layers", []), ("policy_layers", [32, 0]), ("return_range", [0.0, 0.0]),
     ("return_range", [5.0, 1.0]), ("t_update", 0), ("features", "elbow")],
)
def test_bad_values_name_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        get_task("reacher", **{field: value})


@pytest.mark.parametrize(
    ("overrides", "field", "says"),
    [({"policy_obs_scale": None}, "policy_obs_scale", "both or neither"),
     ({"policy_obs_centre": None}, "policy_obs_centre", "both or neither"),
     ({"policy_obs_scale": [1.0] * 3}, "policy_obs_scale", "one per state dimension"),
     ({"policy_obs_centre": [0.0] * 13}, "policy_obs_centre", "one per state dimension"),
     ({"policy_obs_scale": [1.0] * 11 + [0.0]}, "policy_obs_scale", "greater than 0")],
)
def test_policy_input_scaling_is_checked_at_its_field(overrides: dict, field: str, says: str) -> None:
    with pytest.raises(TaskConfigError, match=f"(?s){field}.*{says}"):
        get_task("fishing", **overrides)


def test_wrong_types_are_refused() -> None:
    with pytest.raises(TaskConfigError, match="n_explore"):
        get_task("cartpole", n_explore="many")
    with pytest.raises(TaskConfigError, match="update_fdm_every_episode"):
        get_task("cartpole", update_fdm_every_episode=1)


def test_keys_round_trip_and_combine() -> None:
    ll = TASKS["lunarlander"]
    h = keys_to_signs({"ArrowUp", "ArrowLeft"}, ll.state_keys, ll.n_features)
    assert h.tolist() == [1, 1]
    assert signs_to_keys(h, ll.state_keys) == {"ArrowUp", "ArrowLeft"}
    assert keys_to_signs({"ArrowLeft", "ArrowRight"}, ll.state_keys, 2) is None  # cancelling keys say nothing
    assert keys_to_signs({"ArrowLeft", "ArrowRight", "ArrowUp"}, ll.state_keys, 2).tolist() == [1, 0]
    assert keys_to_signs(set(), ll.state_keys, 2) is None
    assert keys_to_signs({"q"}, ll.state_keys, 2) is None
    re = TASKS["reacher"]
    hold = keys_to_signs({"z"}, re.state_keys, 2, re.hold_key)
    assert hold is not None and hold.tolist() == [0, 0]
    assert signs_to_keys(hold, re.state_keys, re.hold_key) == {"z"}
    held_still = keys_to_signs({"z", "ArrowLeft", "ArrowRight"}, re.state_keys, 2, re.hold_key)
    assert held_still is not None and held_still.tolist() == [0, 0]  # the hold key makes zeros feedback
    cp = TASKS["cartpole"]  # action space: left and right together is no correction for D-COACH
    assert keys_to_signs({"ArrowLeft", "ArrowRight"}, cp.action_keys, 1) is None


def test_a_discrete_task_has_two_actions() -> None:
    with pytest.raises(TaskConfigError, match="action_dim.*exactly 2 actions"):
        get_task("cartpole", action_dim=3)
