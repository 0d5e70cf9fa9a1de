"""Robot fishing: the real MuJoCo model and environment, the teacher, the browser drawing's numbers, the
report's figure, and a simulated participant through the real CLI."""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from helpers import study

from analysis.fishing import REFERENCE_ENV, figure_specs, fishing_runs, load_reference
from benchmarks.fishing import bar, bar_by_episode
from benchmarks.fishing_labels import SOURCES, clone_run, labeler
from study.protocol import load_protocol
from study.tables import load_tables
from study.web.testing import CHROMIUM, BrowserParticipant, StudyServer, launch_chromium
from tips.agents import make_agent
from tips.envs.fishing import (
    BASE_HEIGHT,
    JOINT_LIMITS,
    MIN_EE_HEIGHT,
    SEGMENTS,
    end_effector,
    end_effector_velocity,
    model_path,
    scene,
)
from tips.tasks import get_task
from tips.teachers import TeacherParams, make_teacher
from tips.teachers.fishing import fishing_action, fishing_state_signs, fishing_wanted, heights, jacobian

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = ROOT / "protocols" / "fishing.yaml"
TASK = get_task("fishing")


def random_episode_actions(rng: np.random.Generator) -> np.ndarray:
    """Uniform actions with a third at the bounds' corners (the hardest pushes against the limits)."""
    actions = rng.uniform(-0.3, 0.3, size=(TASK.max_steps, 3))
    corners = rng.random(TASK.max_steps) < 0.3
    actions[corners] = 0.3 * rng.choice([-1.0, 1.0], size=(int(corners.sum()), 3))
    return actions


def test_the_model_loads_steps_and_its_kinematics_are_the_iiwa_segments() -> None:
    env = TASK.make_env()
    obs, info = env.reset(seed=0)
    assert obs.shape == (12,) and env.observation_space.contains(obs)
    assert info == {"in_cup": False, "success": False}
    obs2, reward, terminated, truncated, _ = env.step(np.zeros(3, dtype=np.float32))
    assert math.isfinite(reward) and reward < 0 and not terminated and not truncated
    # the observed flange is the model's flange site, and the analytic kinematics match the MJCF
    sim = env.unwrapped
    model, data = sim.model, sim.data
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(obs2[10:12], data.site("flange").xpos[[0, 2]], atol=1e-6)
    rng = np.random.default_rng(1)
    for q in rng.uniform(*JOINT_LIMITS, size=(20, 3)):
        data.qpos[:3] = q
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(end_effector(q), data.site("flange").xpos[[0, 2]], atol=1e-9)
    assert data.body("segment2").xpos[2] == pytest.approx(BASE_HEIGHT)
    assert SEGMENTS == (0.400, 0.400, 0.126)
    # the feedback features (torch) are the same kinematics, also for a batch
    batch = rng.uniform(*JOINT_LIMITS, size=(5, 12)).astype(np.float32)
    np.testing.assert_allclose(TASK.phi(batch), end_effector(batch[:, :3]), atol=1e-5)
    env.close()


def test_joint_limits_and_the_flange_height_hold_under_random_actions() -> None:
    env = TASK.make_env()
    sim = env.unwrapped
    s = scene()
    lowest_flange, q_low, q_high, lowest_ball, longest = np.inf, np.inf, -np.inf, np.inf, 0.0
    for episode in range(4):
        env.reset(seed=episode)
        for action in random_episode_actions(np.random.default_rng(episode)):
            obs, *_ = env.step(action)
            lowest_flange = min(lowest_flange, float(obs[11]))
            q_low, q_high = min(q_low, float(obs[:3].min())), max(q_high, float(obs[:3].max()))
            lowest_ball = min(lowest_ball, float(obs[7]))
            longest = max(longest, float(sim.data.ten_length[0]))
    assert lowest_flange >= MIN_EE_HEIGHT  # measured, not commanded
    assert lowest_flange < MIN_EE_HEIGHT + 0.01  # the random actions did press against the limit
    assert q_low >= JOINT_LIMITS[0] - math.radians(0.1) and q_high <= JOINT_LIMITS[1] + math.radians(0.1)
    assert q_low < math.radians(1) and q_high > math.radians(89)  # ... and against the joint limits
    assert lowest_ball - s.ball_radius > 0.04  # the ball never comes near the floor
    assert longest < s.thread_length * 1.03  # the thread stretches by at most 3 % when whipped
    env.close()


@pytest.mark.parametrize("where", ["cup", "floor"])
def test_a_dropped_ball_cannot_fall_through_the_cup_or_the_floor(where: str) -> None:
    """The ball, its thread cut, thrown down at 6 m/s at the model's own timestep: it comes to rest on
    the cup's bottom (or the floor beside the stand), never deeper than a few millimetres."""
    s = scene()
    model = mujoco.MjModel.from_xml_path(str(model_path()))
    assert model.opt.timestep == pytest.approx(0.002)
    model.tendon_limited[:] = 0  # no thread
    data = mujoco.MjData(model)
    data.qpos[:3] = (0.0, 0.0, 0.0)  # the arm upright, out of the way
    x = s.cup_x if where == "cup" else s.cup_x - 0.3
    surface = s.cup_bottom if where == "cup" else 0.0
    bx, bz = model.jnt_qposadr[model.joint("ball_x").id], model.jnt_qposadr[model.joint("ball_z").id]
    data.qpos[bx], data.qpos[bz] = x, surface + 0.6
    data.qvel[model.jnt_dofadr[model.joint("ball_z").id]] = -6.0
    lowest = np.inf
    for _ in range(int(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        lowest = min(lowest, float(data.qpos[bz]))
    assert lowest > surface + s.ball_radius - 0.004
    assert data.qpos[bz] == pytest.approx(surface + s.ball_radius, abs=0.002)
    assert abs(float(data.qpos[bx]) - x) < 0.01
    assert np.linalg.norm(data.qvel[3:5]) < 0.01
    if where == "cup":
        assert s.ball_in_cup(np.array([data.qpos[bx], data.qpos[bz]]))


def test_the_environment_is_deterministic_per_seed_and_the_start_motion_varies() -> None:
    actions = random_episode_actions(np.random.default_rng(7))[:60]

    def run(seed: int) -> np.ndarray:
        env = TASK.make_env()
        out = [env.reset(seed=seed)[0]]
        out += [env.step(a)[0] for a in actions]
        env.close()
        return np.stack(out)

    np.testing.assert_array_equal(run(3), run(3))
    starts = np.stack([TASK.make_env().reset(seed=k)[0] for k in range(12)])
    assert np.unique(starts[:, :3].round(4), axis=0).shape[0] == 12  # twelve different arm poses
    assert np.ptp(starts[:, 8]) > 0.2  # and the ball swinging differently
    s = scene()
    assert not any(s.ball_in_cup(o[6:8]) for o in starts)
    assert (starts[:, :3] >= JOINT_LIMITS[0] - 1e-3).all() and (starts[:, :3] <= JOINT_LIMITS[1] + 1e-3).all()


def test_the_oracle_lands_the_ball_and_an_arm_left_still_does_not() -> None:
    """The task can be done at this step and with these limits, and the success flag and reward say so."""
    env = TASK.make_env()
    landed, returns, still_returns = [], [], []
    for seed in range(6):
        obs, _ = env.reset(seed=100 + seed)
        total, success = 0.0, False
        for _ in range(TASK.max_steps):
            obs, r, _, _, info = env.step(fishing_action(obs))
            total += r
            success |= info["success"]
        landed.append(success and info["in_cup"])
        returns.append(total)
    for seed in range(2):
        env.reset(seed=100 + seed)
        rollout = [env.step(np.zeros(3)) for _ in range(TASK.max_steps)]
        assert not any(step[4]["success"] for step in rollout)
        still_returns.append(sum(step[1] for step in rollout))
    assert sum(landed) >= 5
    assert np.mean(returns) > -30 and max(still_returns) < TASK.return_range[0]  # -50
    env.close()


def _pose(x: float, z: float) -> np.ndarray:
    """Joint angles with the flange at (x, z) (damped least squares from the middle of the range)."""
    q = np.full(3, math.pi / 4)
    for _ in range(200):
        jac = jacobian(q)
        q = np.clip(q + jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(2), np.array((x, z)) - end_effector(q)),
                    *JOINT_LIMITS)
    assert np.allclose(end_effector(q), (x, z), atol=1e-4)
    return q


def _obs(q: np.ndarray, ball: tuple[float, float], ball_v: tuple[float, float] = (0.0, 0.0),
         dq: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    return np.concatenate((q, dq, ball, ball_v, end_effector(q))).astype(np.float32)


def test_the_fishing_teacher_carries_waits_lowers_and_holds_still() -> None:
    s = scene()
    carry, rest = heights()
    bands = np.array((0.03, 0.04))

    def signs(obs: np.ndarray) -> list[int] | None:
        h = fishing_state_signs(obs, 0.0, bands, 0.05, 0.15, True)
        return None if h is None else h.tolist()

    behind = _pose(0.5, 0.45)
    assert signs(_obs(behind, (0.5, 0.45 - s.thread_length))) == [1, 1]  # forward and up to the carry height
    above = _pose(s.cup_x, carry)
    hanging = (s.cup_x, carry - s.thread_length)
    assert signs(_obs(above, hanging)) == [0, -1]  # the ball hangs still over the cup: lower it
    swinging = (s.cup_x + 0.08, hanging[1])
    assert signs(_obs(above, swinging)) is None  # it swings out beside the cup: wait, the arm still
    assert signs(_obs(above, swinging, dq=(0.0, 0.4, 0.0))) == [0, 0]  # ... and hold it still if it moves
    assert fishing_state_signs(_obs(above, swinging, dq=(0.0, 0.4, 0.0)), 0.0, bands, 0.05, 0.15,
                               False) is None  # no hold key: nothing to say
    low_beside = _pose(s.cup_x, rest + 0.02)
    assert signs(_obs(low_beside, (s.cup_x + s.cup_half_width + 0.03, 0.12))) == [0, 1]  # caught beside: lift
    resting = (s.cup_x, s.cup_bottom + s.ball_radius)
    at_rest = _pose(s.cup_x, rest)
    assert signs(_obs(at_rest, resting)) is None  # the ball lies in the cup and all is still: nothing to say
    assert signs(_obs(at_rest, resting, dq=(0.0, 0.0, 2.0))) == [0, 0]  # the wrist turns (0.2 rad a step): hold still
    # the person judges what the arm does, not the command: a large command that the height limit stops is not seen
    teacher = make_teacher("state", TASK, TeacherParams(reaction_delay=0, feedback_probability=1.0,
                                                        error_probability=0.0), seed=0)
    assert not teacher.feedback(_obs(at_rest, resting), np.full(3, 0.3, dtype=np.float32)).given
    assert teacher.feedback(_obs(at_rest, resting, dq=(0.5, 0.0, 0.0)), np.zeros(3, dtype=np.float32)).h.tolist() \
        == [0, 0]
    moving = _obs(at_rest, resting, dq=(0.5, 0.0, 0.0))
    assert float(np.linalg.norm(end_effector_velocity(moving[:3], moving[3:6]))) > 0.05
    assert signs(moving) == [0, 0]
    assert signs(_obs(_pose(s.cup_x + 0.06, rest), resting)) == [-1, 0]  # drifting off the cup: back over it


def test_the_fdm_models_the_joint_angles_and_keeps_the_rest_of_the_state() -> None:
    task = get_task("fishing", n_explore=200, fdm_epochs=1)
    agent = make_agent("tips", task, seed=0)
    agent.prepare(task.make_env())
    obs = agent.dynamics.experience.all()["obs"][50]
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, size=(4, 3)).astype(np.float32)
    predicted = agent.dynamics.predict(obs, actions).numpy()
    np.testing.assert_array_equal(predicted[:, 3:], np.broadcast_to(obs[3:], (4, 9)))
    assert np.abs(predicted[:, :3] - obs[:3]).max() > 1e-3
    assert agent.dynamics.state_scale().shape == (12,)
    with pytest.raises(ValueError, match="fdm_state"):
        get_task("fishing", fdm_state=[0, 0])


def test_the_policies_see_the_exploration_states_standardised() -> None:
    """The task's fixed input centre and scale still standardise the states an exploration (of a seed they
    were not taken from) visits, and every policy of the task goes through them."""
    task = get_task("fishing", n_explore=2000, fdm_epochs=0)
    agent = make_agent("tips", task, seed=7)
    agent.prepare(task.make_env())
    obs = agent.dynamics.experience.all()["obs"]
    seen = agent.learner.net.inputs(torch.as_tensor(obs)).numpy()
    assert np.abs(seen.mean(0)).max() < 0.35, seen.mean(0)
    assert np.all((seen.std(0) > 0.6) & (seen.std(0) < 1.6)), seen.std(0)
    assert np.abs(obs.std(0)).max() / np.abs(obs.std(0)).min() > 5  # raw, the dimensions differ tenfold
    raw = make_agent("tips", get_task("reacher"), seed=7).learner.net
    np.testing.assert_array_equal(raw.inputs(torch.as_tensor(obs[:5, :10])).numpy(), obs[:5, :10])


def test_the_browser_drawing_uses_the_models_numbers() -> None:
    text = (ROOT / "study" / "web" / "static" / "fishing.js").read_text()
    block = text[text.index("const FISHING = {"):text.index("};")]
    values = {k: v for k, v in re.findall(r"(\w+):\s*([-\d.]+),", block)}
    s = scene()
    model = mujoco.MjModel.from_xml_path(str(model_path()))
    assert float(values["base"]) == pytest.approx(BASE_HEIGHT)
    segments = [float(v) for v in re.search(r"segments: \[([^\]]+)\]", block).group(1).split(",")]
    assert segments == pytest.approx(list(SEGMENTS))
    assert float(values["cupX"]) == pytest.approx(s.cup_x)
    assert float(values["cupBottom"]) == pytest.approx(s.cup_bottom)
    assert float(values["cupRim"]) == pytest.approx(s.cup_rim)
    assert float(values["cupHalfWidth"]) == pytest.approx(s.cup_half_width)
    assert float(values["ball"]) == pytest.approx(s.ball_radius)
    assert float(values["wall"]) == pytest.approx(2 * model.geom_size[model.geom("cup_wall_front").id, 0])
    assert float(values["standHalfWidth"]) == pytest.approx(model.geom_size[model.geom("stand").id, 0])
    support = model.geom("support_left").id
    assert float(values["supportHalfWidth"]) == pytest.approx(model.geom_size[support, 0])
    assert float(values["supportTop"]) == pytest.approx(model.geom_pos[support, 2] + model.geom_size[support, 2])


def test_the_real_robot_reference_is_read_or_the_problem_named(tmp_path: Path) -> None:
    good = tmp_path / "run.csv"
    good.write_text("iteration,reward,feedback_rate(/sec)\n1, -23.9, 0.46,\n2,-24.7,0.56\n")
    ref = load_reference(good)
    assert ref.problem == "" and ref.frame["reward"].tolist() == [-23.9, -24.7]
    assert ref.frame["feedback_per_s"].tolist() == [0.46, 0.56]
    wrong = tmp_path / "wrong.csv"
    wrong.write_text("iteration,average_reward\n1,-3\n")
    assert "feedback_rate(/sec)" in load_reference(wrong).problem and load_reference(wrong).frame is None
    junk = tmp_path / "junk.csv"
    junk.write_text("iteration,reward,feedback_rate(/sec)\n1,-3,0.1\n2,oops,0.2\n")
    assert "data line 2" in load_reference(junk).problem
    assert "not found" in load_reference(tmp_path / "missing.csv").problem


def tiny_protocol(tmp_path: Path) -> Path:
    """protocols/fishing.yaml cut down: one participant, 2 short episodes per condition, a small N_e."""
    data = yaml.safe_load(PROTOCOL.read_text())
    data["name"] = "tiny-fishing"
    data["tasks"] = [{"task": "fishing", "participants": 1,
                      "overrides": {"max_steps": 40, "n_explore": 300, "fdm_epochs": 2}}]
    data["episodes"] = {"max_per_condition": 2, "evaluation_rollouts": 2, "practice": 0}
    path = tmp_path / "tiny-fishing.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_simulated_participant_fishes_through_the_cli_and_the_report_has_figure_5_3b(tmp_path: Path) -> None:
    protocol = tiny_protocol(tmp_path)
    data = tmp_path / "data"
    study("run", "--participant", "1", "--simulated", "--protocol", str(protocol), "--data-dir", str(data))
    tables = load_tables(data)
    episodes = tables["episodes"]
    assert list(zip(episodes["condition"], episodes["episode"], episodes["length"], episodes["status"],
                    strict=True)) == [("teleop_state", 0, 40, "completed"), ("teleop_state", 1, 40, "completed"),
                                      ("tips", 0, 40, "completed"), ("tips", 1, 40, "completed")]
    steps = tables["steps"]
    assert len(steps) == 160 and [c for c in steps if c.startswith("obs_")] == [f"obs_{j}" for j in range(12)]
    assert steps.filter(like="obs_").notna().all().all()
    assert len(tables["evaluations"]) == 2  # TIPS only
    assert len(tables["questionnaires"]) == 2
    out = tmp_path / "report"
    study("analyze", "--skip-baselines", "--protocol", str(protocol), "--data-dir", str(data), "--out", str(out))
    for suffix in ("svg", "pdf", "png"):
        assert (out / "figures" / f"fishing.{suffix}").stat().st_size > 1000
    page = (out / "index.html").read_text()
    assert 'id="figure-fishing"' in page and "analogue of Figure 5.3b" in page
    if load_reference().frame is not None:  # the shared real run is on this machine: it is drawn
        assert "real KUKA robot, 2020" in (out / "figures" / "fishing.svg").read_text()
    else:
        assert "The real robot&#39;s curve is not shown" in page


def test_the_report_names_a_bad_reference_file_instead_of_failing(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("iteration,reward\n1,-3\n")
    monkeypatch.setenv(REFERENCE_ENV, str(bad))
    protocol = load_protocol(PROTOCOL)
    episodes = pd.DataFrame({"participant": [1, 1], "task": ["fishing"] * 2, "condition": ["tips"] * 2,
                             "method": ["tips"] * 2, "episode": [1, 2], "eval_return": [-40.0, -20.0],
                             "return": [-30.0, -25.0], "feedback_steps": [30, 10], "length": [300, 300]})
    runs = fishing_runs(episodes, protocol)
    assert runs["feedback_per_s"].tolist() == pytest.approx([1.0, 1.0 / 3])
    assert runs["eval_rolling"].tolist() == [-40.0, -30.0]
    ((stem, _, figure, caption, _),) = figure_specs(episodes, protocol)
    assert stem == "fishing" and "lacks the column(s) feedback_rate(/sec)" in caption
    assert len(figure.axes) == 2


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"no Chromium at {CHROMIUM}")
def test_a_person_teaches_in_the_browser_and_sees_the_arm_drawn(tmp_path: Path) -> None:
    """The real server and page in headless Chromium: the fishing scene is drawn from the observation at the
    step rate, the arrow keys and Z give state-space feedback, and the round lands in the store."""
    from playwright.sync_api import sync_playwright

    data = yaml.safe_load(tiny_protocol(tmp_path).read_text())
    data["conditions"] = [c for c in data["conditions"] if c["id"] == "tips"]
    data["tasks"][0]["overrides"]["max_steps"] = 30
    data["episodes"]["max_per_condition"] = 1
    protocol = tmp_path / "browser.yaml"
    protocol.write_text(yaml.safe_dump(data, sort_keys=False))
    store = tmp_path / "data"
    shots = ROOT / "reports" / "ui" / "fishing"
    with sync_playwright() as pw, StudyServer(protocol, store, 1) as server:
        browser = launch_chromium(pw)
        page = browser.new_page(viewport={"width": 1280, "height": 860})
        errors: list[str] = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        b = BrowserParticipant(page, shots)
        page.goto(server.wait_url())
        b.wait_for("welcome")
        b.click("#continue")
        b.wait_for("start", ready="true")
        b.click("#start-button")
        b.wait_for("episode")
        page.keyboard.down("ArrowRight")
        page.wait_for_selector("#feedback-text.on", timeout=20_000)  # a loaded machine is slow
        b.shot("episode-fishing")
        drawn = page.evaluate("""() => {
            const c = document.getElementById("view");
            const px = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
            let ball = 0, joints = 0;
            for (let i = 0; i < px.length; i += 4) {
              if (px[i] === 214 && px[i + 1] === 40 && px[i + 2] === 40) ball++;
              if (px[i] === 240 && px[i + 1] === 138 && px[i + 2] === 0) joints++;
            }
            return {w: c.width, h: c.height, ball, joints};
        }""")
        b.hold([], 0.5)
        page.keyboard.up("ArrowRight")
        b.hold(["z"], 0.5)
        b.finish_episode()
        if b.state()["page"] == "summary":
            b.click("#next")
        b.fill_tlx({"mental": 5, "physical": 1, "temporal": 4, "performance": 6, "effort": 5, "frustration": 2})
        b.submit_tlx()
        b.wait_for("thanks")
        assert server.wait(60) == 0, server.output
        browser.close()
    assert not errors, errors
    assert drawn["w"] == 600 and drawn["h"] == 420
    assert drawn["ball"] > 50 and drawn["joints"] > 50, drawn  # the ball and the three joints are on the canvas
    steps = load_tables(store)["steps"].sort_values("t")
    feedback = steps[["feedback_0", "feedback_1"]].to_numpy()
    assert len(feedback) == 30 and (feedback == [1, 0]).all(axis=1).any() and (feedback == [0, 0]).all(axis=1).any()


def test_the_label_diagnostic_labels_what_each_rule_says() -> None:
    task = get_task("fishing", n_explore=300, fdm_epochs=2, n_action_samples=50)
    env = task.make_env()
    tips = make_agent("tips", task, 0)
    tips.prepare(env)
    obs, _ = env.reset(seed=20_000)
    for _ in range(task.max_steps):  # the plan executed: the ball ends at rest in the cup, the arm still
        obs, *_ = env.step(fishing_action(obs))
    params = TeacherParams()
    h, phase = fishing_wanted(obs, params.look_ahead("fishing"), np.asarray(params.dead_bands("fishing", "state", 2)))
    assert phase == "rest" and not h.any()
    labels = {s: labeler(s, tips, params) for s in SOURCES}
    assert labels["tips_corrections"](obs) is None and labels["tips_hold"](obs) is None
    assert labels["tips_all"](obs) is not None  # a stay label
    np.testing.assert_array_equal(labels["oracle"](obs), np.zeros(3))
    moving = obs.copy()
    # the flange at 0.1 m/s (visible motion; 1 cm in the teacher's one-step look-ahead, inside the band)
    moving[3:6] = np.linalg.pinv(jacobian(obs[0:3])) @ np.array([0.1, 0.0])
    assert labels["tips_hold"](moving) is not None and labels["tips_corrections"](moving) is None
    run = clone_run(("tips_all", 0, 2, 1, 5, 0.3, 1, {"n_explore": 300, "fdm_epochs": 2, "n_action_samples": 50}))
    assert [(h["iteration"], h["labels"]) for h in run["history"]] == [(0, task.max_steps), (1, 2 * task.max_steps)]


def test_the_benchmark_shows_how_much_of_its_bar_is_one_episodes_luck() -> None:
    """The bar reads one episode; beside it, the same count after every episode of the second half."""
    rng = np.random.default_rng(0)
    landed = rng.choice([0.0, 0.3, 0.6, 0.9], size=(8, 100))
    landed[:, 89] = [0.6] * 5 + [0.0] * 3  # exactly 5 of 8 after episode 90
    runs = [{"episodes": [{"landed": float(x), "carried": False} for x in row]} for row in landed]
    verdict, _ = bar(runs, 100)
    around = bar_by_episode(runs, 100)
    expected = [int((landed[:, k] >= 0.5).sum()) for k in range(50, 100)]
    assert verdict == "PASS" and around["counts"] == expected and around["counts"][39] == 5
    assert around["episodes"] == [51, 100] and around["min"] == min(expected) and around["max"] == max(expected)
    assert around["episodes_meeting"] == sum(c >= 5 for c in expected) < 50
    assert f"after {around['episodes_meeting']} of 50 episodes" in around["line"]
