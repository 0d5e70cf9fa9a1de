"""The agents against the pseudo-code: labels, buffers, update schedules, checkpoints."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from study.state_format import load_state, serialise_state
from tips.agents import METHOD_NAMES, make_agent
from tips.dynamics import explore_once, inverse_dynamics
from tips.feedback import NO_FEEDBACK, Feedback
from tips.tasks import get_task
from tips.teachers import TeacherParams

TINY = {"n_explore": 120, "fdm_epochs": 2, "fdm_updates_per_episode": 4, "n_action_samples": 40}


def adam_steps(optimiser: torch.optim.Optimizer) -> int:
    """How many optimiser steps have been taken (Adam keeps a step count per parameter)."""
    states = list(optimiser.state.values())
    return int(states[0]["step"]) if states else 0


def observations(task, n: int, seed: int = 0) -> list[np.ndarray]:
    env = task.make_env()
    obs, _ = env.reset(seed=seed)
    out = []
    rng = np.random.default_rng(seed)
    for _ in range(n):
        out.append(obs)
        if task.discrete:
            action = int(rng.integers(2))
        else:
            action = rng.uniform(*task.action_bounds()).astype(np.float32)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
    return out


def script(n: int, dims: int, seed: int = 1) -> list[Feedback]:
    """Feedback on about half the steps, random signs."""
    rng = np.random.default_rng(seed)
    return [Feedback(h=rng.choice([-1, 1], size=dims).astype(np.int8)) if rng.random() < 0.5
            else NO_FEEDBACK for _ in range(n)]


def test_dcoach_labels_and_schedule_follow_algorithm_1() -> None:
    task = get_task("reacher", policy_batch=4, t_update=3, **TINY)
    agent = make_agent("dcoach", task, seed=0)
    low, high = task.action_bounds()
    expected_updates, buffer_len = 0, 0
    for t, (obs, fb) in enumerate(zip(observations(task, 40), script(40, 2), strict=True), start=1):
        a = agent.policy(obs)
        executed = agent.act(obs, fb)
        if fb.given:
            label = np.clip(a + fb.h * task.dcoach_error, low, high)
            np.testing.assert_allclose(executed, label, rtol=1e-6)  # the correction acts at once
            np.testing.assert_allclose(agent.learner.demos.all()["action"][-1], label, rtol=1e-6)
            np.testing.assert_allclose(agent.learner.demos.all()["obs"][-1], obs, rtol=1e-6)
            expected_updates += 1 + (buffer_len >= 4)  # pair, then a batch of B (before appending)
            buffer_len += 1
        else:
            np.testing.assert_allclose(executed, a)
        if t % 3 == 0 and buffer_len >= 4:
            expected_updates += 1
        assert adam_steps(agent.learner.optimiser) == expected_updates, t
    assert len(agent.learner.demos) == buffer_len


def test_dcoach_feedback_picks_the_cartpole_action() -> None:
    task = get_task("cartpole", **TINY)
    agent = make_agent("dcoach", task, seed=0)
    obs = observations(task, 1)[0]
    assert agent.act(obs, Feedback(h=np.array([1], dtype=np.int8))) == 1
    assert agent.act(obs, Feedback(h=np.array([-1], dtype=np.int8))) == 0
    assert agent.learner.demos.all()["action"].tolist() == [1.0, 0.0]


def test_dcoach_previous_state_option_labels_the_last_step() -> None:
    task = get_task("reacher", dcoach_label_state="previous", **TINY)
    agent = make_agent("dcoach", task, seed=0)
    o1, o2 = observations(task, 2)
    a1 = agent.act(o1, NO_FEEDBACK)
    agent.act(o2, Feedback(h=np.array([1, -1], dtype=np.int8)))
    demos = agent.learner.demos.all()
    np.testing.assert_allclose(demos["obs"][0], o1, rtol=1e-6)
    np.testing.assert_allclose(demos["action"][0], np.clip(a1 + [0.15, -0.15], -0.5, 0.5), rtol=1e-6)


def test_tips_labels_and_schedule_follow_algorithm_3() -> None:
    task = get_task("cartpole", policy_batch=4, t_update=3, **TINY)
    agent = make_agent("tips", task, seed=0)
    agent.prepare(task.make_env())
    expected_updates, buffer_len = 0, 0
    for t, (obs, fb) in enumerate(zip(observations(task, 40), script(40, 1), strict=True), start=1):
        executed = agent.act(obs, fb)
        if fb.given:
            predicted = agent.dynamics.predict(obs, np.array([0, 1]))
            a_des = inverse_dynamics(torch.as_tensor(obs, dtype=torch.float32), predicted, fb.h,
                                     task.feature_fn, task.error_constant, task.cost_norm,
                                     task.tie_tolerance, agent.dynamics.model.in_std[:4])
            assert executed == a_des
            assert agent.learner.demos.all()["action"][-1] == a_des
            buffer_len += 1
            expected_updates += 1 + (buffer_len >= 4)  # D includes the new pair (appended first)
        else:
            assert executed == agent.policy(obs)
        if t % 3 == 0 and buffer_len >= 4:
            expected_updates += 1
        assert adam_steps(agent.learner.optimiser) == expected_updates, t
        agent.observe(obs)


def test_the_old_codes_five_immediate_and_five_replay_updates_are_taken_when_set() -> None:
    task = get_task("lunarlander", policy_batch=2, t_update=1000, immediate_updates=5, replay_updates=5, **TINY)
    agent = make_agent("tips", task, seed=0)
    agent.prepare(task.make_env())
    obs = observations(task, 3)
    fb = Feedback(h=np.array([1, 0], dtype=np.int8))
    agent.act(obs[0], fb)
    assert adam_steps(agent.learner.optimiser) == 5  # D holds one pair: no batch yet
    agent.act(obs[1], fb)
    assert adam_steps(agent.learner.optimiser) == 15


def test_experience_and_fdm_updates_every_episode() -> None:
    task = get_task("reacher", **TINY)
    agent = make_agent("tips", task, seed=0)
    agent.prepare(task.make_env())
    assert len(agent.dynamics.experience) == 120
    fdm_steps = adam_steps(agent.dynamics.optimiser)
    for obs in observations(task, 10):
        agent.act(obs, NO_FEEDBACK)
        agent.observe(obs)
    assert len(agent.dynamics.experience) == 130
    agent.end_episode()
    assert adam_steps(agent.dynamics.optimiser) == fdm_steps + 4
    frozen = make_agent("tips", get_task("reacher", update_fdm_every_episode=False, **TINY), seed=0)
    frozen.prepare(task.make_env())
    before = adam_steps(frozen.dynamics.optimiser)
    frozen.end_episode()
    assert adam_steps(frozen.dynamics.optimiser) == before


@pytest.mark.parametrize("method", METHOD_NAMES)
@pytest.mark.parametrize("name", ["cartpole", "reacher"])
def test_checkpoint_round_trip_continues_bit_for_bit(method: str, name: str) -> None:
    task = get_task(name, policy_batch=4, **TINY)
    n_dims = task.n_features if method in ("tips", "teleop_state") else (1 if task.discrete else 2)
    obs = observations(task, 60, seed=3)
    fbs = script(60, n_dims, seed=4)
    original = make_agent(method, task, seed=11)
    original.prepare(task.make_env())
    for o, fb in zip(obs[:30], fbs[:30], strict=True):
        original.act(o, fb)
        original.observe(o)
    original.end_episode()
    blob = serialise_state(original.state_dict())
    resumed = make_agent(method, task, seed=999)  # a different seed: everything must come from the file
    resumed.load_state_dict(load_state(blob))
    for o, fb in zip(obs[30:], fbs[30:], strict=True):
        a, b = original.act(o, fb), resumed.act(o, fb)
        np.testing.assert_array_equal(a, b)
        original.observe(o)
        resumed.observe(o)
    original.end_episode()
    resumed.end_episode()
    a_state, b_state = original.state_dict(), resumed.state_dict()
    if hasattr(original, "learner"):
        for key, value in a_state["learner"]["net"].items():
            assert torch.equal(value, b_state["learner"]["net"][key])
    if hasattr(original, "dynamics"):
        for key, value in a_state["dynamics"]["model"].items():
            assert torch.equal(value, b_state["dynamics"]["model"][key])


def test_same_seed_same_agent_different_seed_different() -> None:
    task = get_task("reacher", **TINY)
    agents = [make_agent("tips", task, seed=s) for s in (5, 5, 6)]
    for agent in agents:
        agent.prepare(task.make_env())
    obs = observations(task, 1)[0]
    fb = Feedback(h=np.array([1, 1], dtype=np.int8))
    actions = [agent.act(obs, fb) for agent in agents]
    np.testing.assert_array_equal(actions[0], actions[1])
    assert not np.array_equal(actions[0], actions[2])


def test_action_teleoperation_maps_keys_and_idles_per_task() -> None:
    reacher = make_agent("teleop_action", get_task("reacher"), seed=0)
    obs = np.zeros(10)
    np.testing.assert_allclose(reacher.act(obs, Feedback(h=np.array([1, -1], dtype=np.int8))), [0.2, -0.2])
    assert reacher.last.demonstrated
    np.testing.assert_array_equal(reacher.act(obs, NO_FEEDBACK), [0.0, 0.0])
    assert reacher.last.demonstrated and not reacher.last.feedback
    lander = make_agent("teleop_action", get_task("lunarlander"), seed=0)
    np.testing.assert_array_equal(lander.act(np.zeros(8), NO_FEEDBACK), [-1.0, 0.0])
    np.testing.assert_array_equal(lander.act(np.zeros(8), Feedback(h=np.array([1, -1], dtype=np.int8))),
                                  [1.0, -1.0])
    cart = make_agent("teleop_action", get_task("cartpole"), seed=0)
    idle = [cart.act(np.zeros(4), NO_FEEDBACK) for _ in range(200)]
    assert set(idle) == {0, 1} and not cart.last.demonstrated  # random, and not a demonstration
    assert cart.act(np.zeros(4), Feedback(h=np.array([-1], dtype=np.int8))) == 0
    with pytest.raises(TypeError, match="no policy"):
        cart.policy(np.zeros(4))


def test_state_teleoperation_holds_the_features_without_a_key() -> None:
    task = get_task("cartpole", **TINY)
    agent = make_agent("teleop_state", task, seed=0)
    agent.prepare(task.make_env())
    obs = observations(task, 1)[0]
    expected = agent.dynamics.choose_action(obs, np.zeros(1, dtype=np.int8))
    assert agent.act(obs, NO_FEEDBACK) == expected and agent.last.demonstrated


def test_unknown_method_lists_the_methods() -> None:
    with pytest.raises(ValueError, match="tips, dcoach, teleop_state, teleop_action"):
        make_agent("gail", get_task("cartpole"), seed=0)


@pytest.mark.parametrize("method", ["tips", "dcoach"])
def test_a_short_seeded_cartpole_run_with_a_simulated_teacher_improves_the_policy(method: str) -> None:
    from tips.rollout import Evaluator, teach

    task = get_task("cartpole")
    seeds = (101, 102, 103)
    history = teach(task, method, seed=4, max_episodes=4, eval_seeds=seeds,
                    teacher_params=TeacherParams(min_episodes=4))
    untaught = make_agent(method, task, 4)
    untaught.prepare(task.make_env())
    before = float(Evaluator(task, seeds).returns(untaught.policy).mean())
    after = max(e.evaluation for e in history)
    assert len(history) == 4 and after >= before + 50, (before, [e.evaluation for e in history])


def test_agents_that_explore_can_start_from_one_shared_exploration() -> None:
    task = get_task("cartpole", **TINY)
    env = task.make_env()
    explored = explore_once(task, 5, env)
    again = explore_once(task, 5, env)
    other = explore_once(task, 6, env)
    e = explored["experience"]["data"]
    np.testing.assert_array_equal(e["obs"], again["experience"]["data"]["obs"])  # from the seed alone
    assert len(e["obs"]) == task.n_explore and not np.array_equal(e["obs"], other["experience"]["data"]["obs"])
    tips, teleop = make_agent("tips", task, seed=1), make_agent("teleop_state", task, seed=2)
    assert tips.explores and teleop.explores and not make_agent("dcoach", task, seed=3).explores
    tips.prepare(env, explored)
    teleop.prepare(env, explored)
    for agent in (tips, teleop):
        np.testing.assert_array_equal(agent.dynamics.experience.all()["obs"], e["obs"])
        for name, value in agent.dynamics.model.state_dict().items():
            torch.testing.assert_close(value, explored["model"][name], rtol=0, atol=0)
    before = {k: v.clone() for k, v in teleop.dynamics.model.state_dict().items()}
    for obs in observations(task, 20):  # TIPS learns: its FDM and E change, its sharers' do not
        tips.act(obs, Feedback(h=np.array([1, 0], dtype=np.int8)))
        tips.observe(obs)
    tips.end_episode()
    assert len(tips.dynamics.experience) == task.n_explore + 20 == len(e["obs"]) + 20
    assert len(teleop.dynamics.experience) == task.n_explore
    changed = [k for k, v in tips.dynamics.model.state_dict().items() if not torch.equal(v, before[k])]
    assert changed and all(torch.equal(v, before[k]) for k, v in teleop.dynamics.model.state_dict().items())
    assert all(torch.equal(v, again["model"][k]) for k, v in explored["model"].items())
