"""Simulated teachers: their imperfections are measurable, seeded, and the rules make sense."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tips.tasks import get_task
from tips.teachers import (
    TEACHER_KINDS,
    TeacherParams,
    lander_action,
    lander_todo,
    make_teacher,
    oracle_action,
)
from tips.teachers.oracles import cartpole_step

CARTPOLE, REACHER, LANDER = get_task("cartpole"), get_task("reacher"), get_task("lunarlander")
TARGET = np.array(REACHER.fixed_target)
EXACT = TeacherParams(reaction_delay=0, feedback_probability=1.0, error_probability=0.0, anticipation=0.0)


def cart_obs(theta: float, x: float = 0.0, x_dot: float = 0.0, theta_dot: float = 0.0) -> np.ndarray:
    return np.array([x, x_dot, theta, theta_dot])


def reacher_obs(tip: np.ndarray, qdot: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """A Reacher observation whose fingertip is at ``tip`` (elbow-up inverse kinematics)."""
    l1, l2 = 0.1, 0.11
    elbow = math.acos((tip @ tip - l1 * l1 - l2 * l2) / (2 * l1 * l2))
    shoulder = math.atan2(tip[1], tip[0]) - math.atan2(l2 * math.sin(elbow), l1 + l2 * math.cos(elbow))
    q = np.array([shoulder, elbow])
    return np.concatenate([np.cos(q), np.sin(q), TARGET, qdot, tip - TARGET])


def feed(teacher, observations, last_action=None) -> list[np.ndarray | None]:
    teacher.reset()
    return [teacher.feedback(o, last_action).h for o in observations]


def within_3_sigma(measured: float, p: float, n: int) -> bool:
    return abs(measured - p) <= 3 * math.sqrt(p * (1 - p) / n)


# ----------------------------------------------------------------------------- imperfections


def test_lapse_and_error_rates_match_parameters() -> None:
    params = TeacherParams(feedback_probability=0.7, error_probability=0.1, reaction_delay=0)
    teacher = make_teacher("state", CARTPOLE, params, seed=3)
    leaning_right = cart_obs(theta=0.3)  # wanted: tip left (-1) at every step
    hs = feed(teacher, [leaning_right] * 7000)
    given = [h for h in hs if h is not None]
    assert within_3_sigma(len(given) / 7000, 0.7, 7000)
    wrong = sum(int(h[0] == 1) for h in given)
    assert within_3_sigma(wrong / len(given), 0.1, len(given))
    c = teacher.counters
    assert (c.due, c.given, c.flipped) == (7000, len(given), wrong)


def test_errors_flip_each_dimension_independently() -> None:
    params = replace(EXACT, error_probability=0.2)
    teacher = make_teacher("state", REACHER, params, seed=5)
    obs = reacher_obs(TARGET + np.array([0.05, -0.05]))  # wanted: (-1, +1)
    given = np.array(feed(teacher, [obs] * 5000))
    wrong = given != np.array([-1, 1])
    for dim in (0, 1):
        assert within_3_sigma(wrong[:, dim].mean(), 0.2, 5000)
    assert within_3_sigma((wrong[:, 0] & wrong[:, 1]).mean(), 0.04, 5000)


def test_same_seed_same_feedback_different_seed_different() -> None:
    rng = np.random.default_rng(0)
    observations = [cart_obs(*rng.normal(0.0, [0.1, 0.5, 0.2, 0.5])) for _ in range(400)]

    def run(seed: int) -> list:
        teacher = make_teacher("state", CARTPOLE, TeacherParams(error_probability=0.2), seed=seed)
        return [None if h is None else int(h[0]) for h in feed(teacher, observations)]

    assert run(11) == run(11)
    assert run(11) != run(12)


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_feedback_judges_the_observation_delay_steps_ago(delay: int) -> None:
    # the pole leans right (wanted: tip left, -1) or left (+1) in a pattern without period
    leans = [1, 1, -1, 1, -1, -1, -1, 1, 1, -1, 1, -1]
    observations = [cart_obs(theta=0.3 * s) for s in leans]
    teacher = make_teacher("state", CARTPOLE, replace(EXACT, reaction_delay=delay), 0)
    assert [int(h[0]) for h in feed(teacher, observations)] == [-leans[max(t - delay, 0)] for t in range(12)]
    # reset forgets the last episode: until `delay` steps have passed it judges the first observation
    new = leans[2:7]
    hs = feed(teacher, observations[2:7])
    assert [int(h[0]) for h in hs] == [-new[max(t - delay, 0)] for t in range(5)]


@pytest.mark.parametrize("press", [1, 3])
def test_a_press_stays_down_its_shortest_duration_then_the_teacher_judges_again(press: int) -> None:
    # the pole leans right (tip left wanted) for one step, then stands upright (nothing to say)
    observations = [cart_obs(theta=0.3)] + [cart_obs(theta=0.0)] * 5 + [cart_obs(theta=-0.3)] + [cart_obs(0.0)] * 5
    teacher = make_teacher("state", CARTPOLE, replace(EXACT, press_steps=press), 0)
    keys = [None if h is None else int(h[0]) for h in feed(teacher, observations)]
    assert keys == ([-1] * press + [None] * (6 - press)) + ([1] * press + [None] * (6 - press))
    assert teacher.counters.wanted == 2 and teacher.counters.held == 2 * (press - 1)
    # the same holds a teleoperation key past the moment it was needed
    teleop = make_teacher("state_teleop", CARTPOLE, replace(EXACT, press_steps=press), 0)
    assert [None if h is None else int(h[0]) for h in feed(teleop, observations)] == keys


def test_no_feedback_inside_the_dead_band() -> None:
    teacher = make_teacher("state", CARTPOLE, replace(EXACT, dead_band=0.05), 0)
    tip_offset = lambda th: math.sin(th)  # noqa: E731 - x = 0, still: the tip error is -sin(theta)
    assert tip_offset(0.04) < 0.05 < tip_offset(0.06)
    assert feed(teacher, [cart_obs(0.04), cart_obs(-0.04)]) == [None, None]
    assert [int(h[0]) for h in feed(teacher, [cart_obs(0.06), cart_obs(-0.06)])] == [-1, 1]
    # Reacher: per axis; the axis inside the band gets 0, the other a correction
    teacher = make_teacher("state", REACHER, replace(EXACT, dead_band=0.02), 0)
    (h,) = feed(teacher, [reacher_obs(TARGET + np.array([0.015, -0.03]))])
    assert h.tolist() == [0, 1]
    (h,) = feed(teacher, [reacher_obs(TARGET + np.array([0.015, -0.015]))], last_action=np.zeros(2))
    assert h is None


def test_a_corrective_teacher_corrects_errors_its_correction_band_lets_through_and_teleoperation_ignores_it() -> None:
    base = replace(EXACT, dead_band=0.05, dead_band_scale=2.0)  # the band steered by: 0.1
    small, large = cart_obs(0.07), cart_obs(0.12)  # tip errors 0.07 and 0.12
    for kind in ("state", "state_teleop"):
        assert [h is None for h in feed(make_teacher(kind, CARTPOLE, base, 0), [small, large])] == [True, False]
    eager = replace(base, correction_band_scale=0.5)  # corrects what it would leave alone while steering
    assert [int(h[0]) for h in feed(make_teacher("state", CARTPOLE, eager, 0), [small, large])] == [-1, -1]
    assert [h is None for h in feed(make_teacher("state_teleop", CARTPOLE, eager, 0), [small, large])] == [True, False]
    lax = replace(base, correction_band_scale=1.5)  # a band of 0.15: neither is worth a correction
    assert feed(make_teacher("state", CARTPOLE, lax, 0), [small, large]) == [None, None]
    # a perceived D-COACH teacher judges what it sees with the same band; its teleoperation does not
    perceived = replace(base, action_model="perceived")
    for kind, scale, expected in (("action", 0.5, [1]), ("action", 1.0, None), ("action_teleop", 0.5, None)):
        teacher = make_teacher(kind, CARTPOLE, replace(perceived, correction_band_scale=scale), 0)
        (h,) = feed(teacher, [small], last_action=0)
        assert (h is None) if expected is None else h.tolist() == expected


def test_reacher_hold_still_near_the_target_while_the_arm_moves_or_chatters() -> None:
    near = TARGET + np.array([0.005, -0.005])
    teacher = make_teacher("state", REACHER, EXACT, 0)
    assert feed(teacher, [reacher_obs(near, qdot=(2.0, 0.0))])[0].tolist() == [0, 0]
    assert feed(teacher, [reacher_obs(near)], last_action=np.array([0.4, -0.4]))[0].tolist() == [0, 0]
    assert feed(teacher, [reacher_obs(near)], last_action=np.array([0.01, 0.0])) == [None]
    no_hold = make_teacher("state", REACHER, replace(EXACT, hold_still=False), 0)
    assert feed(no_hold, [reacher_obs(near, qdot=(2.0, 0.0))]) == [None]
    # LunarLander has no hold key: nothing to correct is no feedback
    lander = make_teacher("state", LANDER, EXACT, 0)
    assert feed(lander, [np.zeros(8)]) == [None]


def test_plateau_rule_stops_after_patience_and_never_before_min_episodes() -> None:
    params = TeacherParams(patience=3, min_improvement=0.05, min_episodes=2)
    teacher = make_teacher("state", CARTPOLE, params, 0)
    # normalised 0.1, 0.5, 0.52 (< best + 0.05: no improvement), 0.54, 0.53 -> stop at the 5th
    returns = [20, 100, 104, 108, 106, 200]
    assert [teacher.end_episode(r) for r in returns[:5]] == [True, True, True, True, False]
    late = make_teacher("action_teleop", CARTPOLE, TeacherParams(patience=2, min_episodes=6), 0)
    assert [late.end_episode(50) for _ in range(7)] == [True] * 5 + [False, False]
    recovered = make_teacher("state", CARTPOLE, params, 0)
    assert all(recovered.end_episode(r) for r in [20, 100, 104, 108, 150, 150, 150])


def test_thinning_reduces_the_due_rate_as_returns_rise() -> None:
    params = TeacherParams(thinning=0.6, min_rate=0.3, feedback_probability=1.0, reaction_delay=0)
    leaning = [cart_obs(theta=0.3)] * 4000
    rates = {}
    for kind in ("state", "state_teleop"):
        teacher = make_teacher(kind, CARTPOLE, params, seed=1)
        for ret in (0.0, 100.0, 200.0):  # normalised 0, 0.5, 1
            teacher.end_episode(ret)
            rates[kind, ret] = sum(h is not None for h in feed(teacher, leaning)) / 4000
    assert rates["state", 0.0] == 1.0
    assert within_3_sigma(rates["state", 100.0], 0.7, 4000)
    assert within_3_sigma(rates["state", 200.0], 0.4, 4000)
    assert all(rates["state_teleop", r] == 1.0 for r in (0.0, 100.0, 200.0))
    floor = make_teacher("action", CARTPOLE, TeacherParams(thinning=1.0, min_rate=0.25), 0)
    floor.end_episode(500.0)
    assert floor.due_rate == 0.25


# ----------------------------------------------------------------------------- rules


def test_cartpole_state_teacher_balances_through_a_one_step_controller() -> None:
    """No learning: pick the action whose one-step effect on the tip has the sign of h."""

    def episode(params: TeacherParams, seed: int) -> float:
        env = CARTPOLE.make_env()
        teacher = make_teacher("state", CARTPOLE, params, seed)
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        teacher.reset()
        total, done = 0.0, False
        while not done:
            h = teacher.feedback(obs, None).h
            state = env.unwrapped.state.copy()
            tips = [cartpole_step(state, f)[0] + math.sin(cartpole_step(state, f)[2]) for f in (-10.0, 10.0)]
            action = int(rng.integers(2)) if h is None else int(h[0] * (tips[1] - tips[0]) > 0)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += reward
            done = terminated or truncated
        return total

    assert [episode(TeacherParams(), s) for s in range(5)] == [200.0] * 5
    assert np.mean([episode(TeacherParams(anticipation=0.0), s) for s in range(5)]) < 100


def test_lander_state_signs_agree_with_the_heuristic_engines() -> None:
    teacher = make_teacher("state", LANDER, EXACT, 0)
    rng = np.random.default_rng(2)
    for _ in range(300):
        obs = np.concatenate([rng.normal(0, 0.5, 6), [0.0, 0.0]])
        h = feed(teacher, [obs])[0]
        hover, angle = lander_todo(obs)
        a = lander_action(obs)
        assert np.isclose(a[0], np.clip(hover * 20 - 1, -1, 1))
        assert np.isclose(a[1], np.clip(-angle * 20, -1, 1))
        up = 0 if h is None else h[0]
        turn = 0 if h is None else h[1]
        assert (up == 1) == (a[0] > 0.0)  # "go up" exactly when the main engine fires
        assert turn == (1 if a[1] < -0.5 else -1 if a[1] > 0.5 else 0)  # side engine on -> rotate


def test_action_teacher_corrects_toward_the_oracle() -> None:
    teacher = make_teacher("action", CARTPOLE, EXACT, 0)
    leaning_right = cart_obs(theta=0.2)  # oracle: push right (1)
    assert oracle_action(CARTPOLE, leaning_right) == 1
    assert feed(teacher, [leaning_right], last_action=None) == [None]
    assert feed(teacher, [leaning_right], last_action=1) == [None]
    assert feed(teacher, [leaning_right], last_action=0)[0].tolist() == [1]
    reacher = make_teacher("action", REACHER, EXACT, 0)
    obs = reacher_obs(TARGET + np.array([0.05, 0.05]))
    star = np.asarray(oracle_action(REACHER, obs))
    (h,) = feed(reacher, [obs], last_action=star - np.array([0.2, -0.2]))
    assert h.tolist() == [1, -1]
    assert feed(reacher, [obs], last_action=star + 0.01) == [None]  # inside the 0.05 band
    # LunarLander: both main-engine commands <= 0 are "off" to the eye: nothing to correct there
    lander = make_teacher("action", LANDER, EXACT, 0)
    obs = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # high, still: heuristic wants off
    assert lander_action(obs)[0] <= 0.0
    assert feed(lander, [obs], last_action=np.array([-0.9, 0.0])) == [None]
    assert feed(lander, [obs], last_action=np.array([0.5, 0.0]))[0].tolist() == [-1, 0]


def test_a_perceived_dcoach_teacher_that_does_not_take_in_the_controls_presses_what_the_state_wants() -> None:
    leaning_right = cart_obs(theta=0.2)  # the pole tips right: push right (+1)
    perceived = replace(EXACT, action_model="perceived")

    def keys(noticed: float, last_action: int, n: int = 2000) -> list:
        teacher = make_teacher("action", CARTPOLE, replace(perceived, notices_controls=noticed), 3)
        teacher.reset()
        return [teacher.feedback(leaning_right, last_action).h for _ in range(n)]

    assert all(h is None for h in keys(1.0, last_action=1))  # already pushing right: nothing to correct
    assert all(h.tolist() == [1] for h in keys(1.0, last_action=0))
    pressed = [h is not None for h in keys(0.3, last_action=1)]
    assert within_3_sigma(float(np.mean(pressed)), 0.7, len(pressed))
    assert all(h.tolist() == [1] for h in keys(0.3, last_action=1) if h is not None)
    assert all(h.tolist() == [1] for h in keys(0.0, last_action=1))
    # in LunarLander the engine already firing the wanted way is left alone only where it is noticed
    lander = np.array([0.0, 0.5, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0])  # falling fast: the main engine wanted
    main_on = np.array([0.9, 0.0])
    for noticed, expected in ((1.0, None), (0.0, [1, 0])):
        teacher = make_teacher("action", LANDER, replace(perceived, notices_controls=noticed), 0)
        teacher.reset()
        hs = [teacher.feedback(lander, main_on).h for _ in range(6)]
        assert (hs[-1] is None) if expected is None else hs[-1].tolist() == expected


def test_action_teacher_judges_the_mean_of_recent_actions() -> None:
    """A label flickering around a* (the teacher's own corrections) is not corrected again."""
    obs = reacher_obs(TARGET + np.array([0.01, 0.01]))
    star = np.asarray(oracle_action(REACHER, obs), dtype=np.float64)
    assert np.all(np.abs(star) < 0.3)
    flicker = [star + 0.2 * (-1) ** t for t in range(12)]

    def run(window: int) -> list:
        teacher = make_teacher("action", REACHER, replace(EXACT, action_window=window), 0)
        teacher.reset()
        return [teacher.feedback(obs, a).h for a in flicker]

    assert all(h is not None and h.tolist() == [int(-(-1) ** t)] * 2 for t, h in enumerate(run(1)))
    assert all(h is None for h in run(4)[3::2])  # window full with two of each: the mean is a*


def test_action_teleop_presses_the_nearest_key() -> None:
    reacher = make_teacher("action_teleop", REACHER, EXACT, 0)
    far = reacher_obs(TARGET + np.array([0.1, 0.0]))
    star = np.asarray(oracle_action(REACHER, far))
    (h,) = feed(reacher, [far])
    assert h.tolist() == [int(np.sign(a)) if abs(a) > 0.1 else 0 for a in star]
    at_rest_on_target = reacher_obs(TARGET)
    assert feed(reacher, [at_rest_on_target]) == [None]
    lander = make_teacher("action_teleop", LANDER, EXACT, 0)
    falling = np.array([0.0, 0.3, 0.0, -0.5, 0.0, 0.0, 0.0, 0.0])
    assert feed(lander, [falling])[0].tolist() == [1, 0]
    high = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert feed(lander, [high]) == [None]  # main engine off: no "up", and never "down" for it
    cart = make_teacher("action_teleop", CARTPOLE, EXACT, 0)
    assert [int(h[0]) for h in feed(cart, [cart_obs(0.2), cart_obs(-0.2)])] == [1, -1]


# ----------------------------------------------------------------------------- oracles


def rollout(task, policy, seed: int) -> float:
    env = task.make_env()
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total += float(reward)
        done = terminated or truncated
    return total


def test_oracles_are_good() -> None:
    assert [rollout(CARTPOLE, lambda o: oracle_action(CARTPOLE, o), s) for s in range(3)] == [200.0] * 3
    assert min(rollout(REACHER, lambda o: oracle_action(REACHER, o), s) for s in range(2)) > -10.0
    assert rollout(LANDER, lambda o: oracle_action(LANDER, o), 0) > 200.0


# ----------------------------------------------------------------------------- configuration


@pytest.mark.parametrize(
    "field, value",
    [("reaction_delay", -1), ("reaction_delay", 1.5), ("feedback_probability", 0.0),
     ("feedback_probability", 1.2), ("error_probability", 0.7), ("dead_band", -0.1),
     ("dead_band", (0.1, -1.0)), ("anticipation", -1.0), ("thinning", 2.0), ("min_rate", 0.0),
     ("patience", 0), ("action_window", 0), ("min_improvement", -0.1), ("hold_still", 1),
     ("hold_speed", float("nan"))],
)
def test_bad_parameters_name_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        TeacherParams(**{field: value})


def test_from_dict() -> None:
    p = TeacherParams.from_dict({"reaction_delay": 3, "dead_band": [0.01, 0.03], "thinning": 0})
    assert (p.reaction_delay, p.dead_band, p.thinning) == (3, (0.01, 0.03), 0)
    assert p.dead_bands("reacher", "state", 2) == (0.01, 0.03)
    with pytest.raises(ValueError, match="dead_band"):
        p.dead_bands("cartpole", "state", 1)
    with pytest.raises(ValueError, match="reaction_delays.*allowed:.*reaction_delay.*hold_still"):
        TeacherParams.from_dict({"reaction_delays": 3})


def test_make_teacher_kinds() -> None:
    assert set(TEACHER_KINDS) == {"state", "action", "state_teleop", "action_teleop"}
    assert {make_teacher(k, CARTPOLE).kind for k in TEACHER_KINDS} == set(TEACHER_KINDS)
    with pytest.raises(ValueError, match="state, action, state_teleop, action_teleop"):
        make_teacher("oracle", CARTPOLE)
