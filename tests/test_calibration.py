"""Calibrating simulated participants: the profile file, the targets, the fit's driver, the CLI's refusals."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml
from helpers import DEMO, ROOT, study

from analysis.calibration import fit, space, targets
from study.errors import UsageError
from study.importers.tips2020 import import_tips2020
from study.protocol import ProtocolError, load_protocol, parse_protocol
from study_cli.main import main
from tips.tasks import get_task
from tips.teachers import TeacherParams, make_teacher
from tips.teachers.perceived import reacher_jacobian, wanted_keys
from tips.teachers.tlx import ConditionExperience, TlxModelParams, TlxResponder

MINI = ROOT / "tests" / "fixtures" / "legacy_mini"

PROFILE = {
    "calibration": {"seed": 3},
    "tasks": {
        "cartpole": {
            "state": {"teacher": {"reaction_delay": 4, "dead_band_scale": 2.0},
                      "variation": {"feedback_probability": [0.2, 0.4]}},
            "action": {"teacher": {"reaction_delay": 1, "action_model": "perceived"},
                       "variation": {"feedback_probability": [0.6, 1.0]}},
            "tlx": {"feedback_weight": 0.1, "error_weight": 0.3},
        },
    },
}


def protocol_with(tmp_path: Path, profile: dict | None) -> Path:
    data = yaml.safe_load(DEMO.read_text())
    data["simulated"] = {"profile": "p.yaml"}
    if profile is not None:
        (tmp_path / "p.yaml").write_text(yaml.safe_dump(profile))
    path = tmp_path / "proto.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_protocol_text_reads_its_profile_file_by_an_absolute_path_only(tmp_path: Path) -> None:
    text = protocol_with(tmp_path, PROFILE).read_text()
    with pytest.raises(ProtocolError, match="'p.yaml' can only be read for a protocol file .* or as an absolute"):
        parse_protocol(text)
    absolute = parse_protocol(text.replace("profile: p.yaml", f"profile: {tmp_path / 'p.yaml'}"))
    assert absolute.simulated.per_task.keys() == load_protocol(tmp_path / "proto.yaml").simulated.per_task.keys()
    assert absolute.teacher_params(1, 11, "cartpole", "state").reaction_delay == 4


def test_a_profile_file_gives_each_task_and_space_its_teacher_and_the_store_keeps_it_inline(tmp_path: Path) -> None:
    protocol = load_protocol(protocol_with(tmp_path, PROFILE))
    state = protocol.teacher_params(1, 11, "cartpole", "state")
    action = protocol.teacher_params(1, 11, "cartpole", "action")
    assert (state.reaction_delay, state.dead_band_scale, action.reaction_delay) == (4, 2.0, 1)
    assert action.action_model == "perceived" and state.action_model == "oracle"
    # one person, one quantile in both spaces: slow in one space is slow in the other
    assert (state.feedback_probability - 0.2) / 0.2 == pytest.approx((action.feedback_probability - 0.6) / 0.4)
    assert protocol.teacher_params(1, 11, "reacher", "state") == TeacherParams()  # no entry: the defaults
    assert protocol.simulated.tlx_values("cartpole") == {"feedback_weight": 0.1, "error_weight": 0.3}
    # the stored text needs no profile file, and is the same protocol
    (tmp_path / "p.yaml").unlink()
    again = parse_protocol(protocol.source_text, "stored")
    assert again.hash() == protocol.hash()
    assert again.teacher_params(2, 5, "cartpole", "state") == protocol.teacher_params(2, 5, "cartpole", "state")


def test_a_changed_profile_changes_the_protocol_hash(tmp_path: Path) -> None:
    first = load_protocol(protocol_with(tmp_path, PROFILE)).hash()
    changed = yaml.safe_load(yaml.safe_dump(PROFILE))
    changed["tasks"]["cartpole"]["state"]["teacher"]["reaction_delay"] = 5
    assert load_protocol(protocol_with(tmp_path, changed)).hash() != first


@pytest.mark.parametrize("damage, expected", [
    (lambda p: p["tasks"]["cartpole"]["state"]["teacher"].update(reaction_dealy=3),
     "unknown teacher parameter 'reaction_dealy'"),
    (lambda p: p["tasks"]["cartpole"]["action"]["variation"].update(reaction_delay=[5, 1]), "low > high"),
    (lambda p: p["tasks"].update(juggling={}), "unknown task 'juggling'"),
    (lambda p: p["tasks"]["cartpole"]["tlx"].update(error_weight=3), "error_weight"),
])
def test_a_bad_profile_file_is_an_error_naming_the_file_and_the_field(tmp_path: Path, damage, expected) -> None:
    profile = yaml.safe_load(yaml.safe_dump(PROFILE))
    damage(profile)
    with pytest.raises(ProtocolError) as err:
        load_protocol(protocol_with(tmp_path, profile))
    assert str(tmp_path / "p.yaml") in str(err.value) and expected in str(err.value)


def test_a_missing_profile_file_is_an_error_naming_it(tmp_path: Path) -> None:
    with pytest.raises(ProtocolError, match="p.yaml.*cannot read"):
        load_protocol(protocol_with(tmp_path, None))


def test_targets_per_set_and_their_comparison() -> None:
    rows = []
    for p, (teleop, n_tips, rates) in {1: ([0.2, 0.4], 5, [0.5, 0.3, 0.1, 0.0, 0.0]),
                                       2: ([0.6, 0.8], 2, [0.4, 0.2])}.items():
        rows += [(p, "cartpole", "teleop_state", "teleop_state", "state", k + 1, r, np.nan, 10, False)
                 for k, r in enumerate(teleop)]
        rows += [(p, "cartpole", "tips", "tips", "state", k + 1, 0.5, rates[k], 10, False) for k in range(n_tips)]
    values = targets.per_set(pd.DataFrame(rows, columns=targets.EPISODE_COLUMNS))
    got = values.set_index(["target", "participant"])["value"]
    assert got[("teleop_return/teleop_state", 1)] == pytest.approx(0.3)
    assert got[("episodes/tips", 1)] == 5 and got[("episodes/tips", 2)] == 2
    assert got[("feedback_first/tips", 1)] == pytest.approx(0.3)
    assert got[("feedback_run/tips", 1)] == pytest.approx(0.18)
    summary = targets.summarise(values).set_index("target")
    assert summary.loc["episodes/tips", "sd"] == pytest.approx(math.sqrt(4.5))
    same = targets.compare("episodes/tips", 3.5, 2.12, 3.5, 2.12)
    assert same.passes and same.loss == pytest.approx(0.0)
    far = targets.compare("episodes/tips", 3.5, 2.12, 6.0, 2.12)
    assert not far.passes and far.z_mean == pytest.approx(2.5 / 2.12)
    # people who agree exactly: measured against the floor (1 episode), not against 0
    exact = targets.compare("episodes/tips", 50.0, 0.0, 49.5, 0.3)
    assert exact.passes and exact.z_mean == pytest.approx(-0.5)


def test_the_fit_scales_a_mean_by_at_least_the_median_sd_of_its_target_over_the_tasks() -> None:
    # two LunarLander people who happened to agree; the other tasks' people differ as people do
    sds = {"cartpole": [0.2, 0.4, 0.6], "reacher": [0.1, 0.15, 0.2], "lunarlander": [0.42, 0.44]}
    values = pd.DataFrame([{"task": t, "target": "feedback_first/dcoach", "participant": i + 1, "value": v}
                           for t, vs in sds.items() for i, v in enumerate(vs)]
                          + [{"task": "lunarlander", "target": "episodes/dcoach", "participant": i + 1, "value": v}
                             for i, v in enumerate([40.0, 50.0])])
    summary = targets.summarise(values)
    scales = targets.mean_scales(summary, "lunarlander")
    assert scales == pytest.approx({"feedback_first/dcoach": 0.05, "episodes/dcoach": math.sqrt(50)})
    assert targets.mean_scales(summary, "cartpole") == pytest.approx({"feedback_first/dcoach": 0.05})
    # a task whose values are a tenth of the others' is not measured against their absolute spread
    rates = {"cartpole": [0.1, 0.5], "lunarlander": [0.2, 0.6], "reacher": [0.01, 0.03]}
    small = targets.summarise(pd.DataFrame([{"task": t, "target": "feedback_run/tips", "participant": i + 1,
                                             "value": v} for t, vs in rates.items() for i, v in enumerate(vs)]))
    assert targets.mean_scales(small, "reacher") == pytest.approx({"feedback_run/tips": 0.01 * 2 ** 0.5})  # its own sd
    # the mean's distance shrinks by the scale, the sd's is held against the people's own
    plain = targets.compare("feedback_first/dcoach", 0.43, 0.0141, 0.33, 0.05)
    scaled = targets.compare("feedback_first/dcoach", 0.43, 0.0141, 0.33, 0.05, scales["feedback_first/dcoach"])
    assert (plain.z_mean, scaled.z_mean) == (pytest.approx(-0.1 / 0.02), pytest.approx(-0.1 / 0.05))
    assert scaled.z_sd == plain.z_sd
    # a scale below the people's sd changes nothing
    assert targets.compare("episodes/dcoach", 45.0, 7.07, 40.0, 7.0, 1.0) == targets.compare(
        "episodes/dcoach", 45.0, 7.07, 40.0, 7.0)
    sim = values[values["task"] == "lunarlander"].assign(value=lambda v: v["value"] - 0.1)
    people = {"feedback_first/dcoach": (0.43, 0.0141)}
    assert fit.loss_of(people, sim, scales)[0] < fit.loss_of(people, sim)[0]


def test_a_spread_becomes_a_range_within_the_search_bounds() -> None:
    p = space.Param("reaction_delay", "int", 0, 10)
    assert p.spread(4, 0.5) == [2, 6] and p.spread(8, 0.5) == [4, 10]
    prof = space.profile_of({**space.PERCEPTION_START, "reaction_delay": 0}, space.PERCEPTION,
                            {"spread": space.PERCEPTION_VARIED})
    assert "reaction_delay" not in prof["variation"]  # 0 +- 30 % is no range
    assert prof["variation"]["dead_band_scale"] == pytest.approx([0.7, 1.3])
    params = (*space.PERCEPTION, *space.teaching_params(50, "dcoach"))
    values = {**space.PERCEPTION_START, **space.TEACHING_START, "min_episodes": 40, "stop_spread": 0.1}
    prof = space.profile_of(values, params, {"spread": space.PERCEPTION_VARIED, "stop_spread": space.STOP_VARIED})
    assert prof["variation"]["min_episodes"] == [36, 44]  # each group by its own spread
    assert prof["variation"]["dead_band_scale"] == pytest.approx([0.7, 1.3])
    assert "min_episodes" not in space.profile_of({**values, "stop_spread": 0.0}, params, {
        "stop_spread": space.STOP_VARIED})["variation"]


def test_the_fit_driver_is_seeded_and_resumes_its_optuna_study(tmp_path: Path) -> None:
    people = {"teleop_return/teleop_action": (0.5, 0.1)}
    settings = fit.Settings(budget=2, seed=1, people=2, perception_teleop_episodes=1, select=0)  # the best trial wins
    job = fit.Job(f"sqlite:///{tmp_path / 's.db'}", "cartpole/perception/action", "perception", "cartpole", {},
                  "action", people, settings, cap=50)
    first = fit.run_study(job)
    assert first.trials == 2 and first.resumed == 0 and math.isfinite(first.loss)
    assert first.profile["teacher"]["action_model"] == "perceived"
    twin = fit.run_study(fit.Job(f"sqlite:///{tmp_path / 't.db'}", *list(vars(job).values())[1:]))
    assert twin.loss == first.loss and twin.profile == first.profile  # same seed, same data: same fit
    more = fit.run_study(fit.Job(job.storage, job.name, job.stage, job.task, {}, job.unit, people,
                                 fit.Settings(budget=3, seed=1, people=2, perception_teleop_episodes=1, select=0), 50))
    assert more.trials == 3 and more.loss <= first.loss  # resumed: one trial more, the best kept
    assert more.resumed == 2  # and it says how many trials its time does not include
    other = fit.Settings(budget=4, seed=1, people=2, perception_teleop_episodes=2)  # another objective: never mixed in
    with pytest.raises(UsageError, match="teleop_episodes"):
        fit.run_study(fit.Job(job.storage, job.name, job.stage, job.task, {}, job.unit, people, other, 50))
    with pytest.raises(UsageError, match="targets"):
        fit.run_study(fit.Job(job.storage, job.name, job.stage, job.task, {}, job.unit,
                              {"teleop_return/teleop_action": (0.6, 0.1)}, settings, 50))


def test_cheap_studies_get_more_trials_beginning_with_more_random_ones(tmp_path: Path) -> None:
    import optuna

    settings = fit.Settings(budget=3, seed=1, people=2, perception_teleop_episodes=1, select=0, cheap_factor=2)
    people = {"teleop_return/teleop_action": (0.5, 0.1)}

    def job(task: str, stage: str, unit: str) -> fit.Job:
        return fit.Job(f"sqlite:///{tmp_path / 's.db'}", f"{task}/{stage}/{unit}", stage, task, {}, unit, people,
                       settings, cap=50)

    jobs = [job("cartpole", "perception", "action"), job("cartpole", "perception", "state"),
            job("reacher", "teaching", "tips")]
    seconds = [fit.trial_seconds(j) for j in jobs]
    assert seconds[0] * settings.cheap_ratio <= seconds[2] < seconds[1] * settings.cheap_ratio
    assert [j.budget for j in fit.study_trials(jobs, max(seconds))] == [6, 3, 3]
    assert [j.budget for j in fit.study_trials(jobs, seconds[1])] == [3, 3, 3]  # cheap only beside a dear one
    unknown = job("pendulum", "perception", "state")  # a task not measured: estimated, state space dearer
    assert fit.trial_seconds(unknown) > fit.trial_seconds(job("pendulum", "perception", "action")) > 0
    assert [fit.startup_trials(j) for j in fit.study_trials(jobs, max(seconds))] == [6, 3, 3]
    long = dataclasses.replace(jobs[0], trials=40)
    assert fit.startup_trials(long) == 10  # a quarter of a cheap study's trials drawn at random
    result = fit.run_study(fit.study_trials(jobs, max(seconds))[0])
    assert result.trials == 6
    assert len(optuna.load_study(study_name=jobs[0].name, storage=jobs[0].storage).trials) == 6


def test_a_perception_study_simulates_the_agreement_of_its_teleoperation_keys(tmp_path: Path) -> None:
    people = {"teleop_return/teleop_action": (0.5, 0.1), "teleop_agreement/teleop_action": (0.85, 0.05)}
    settings = fit.Settings(budget=2, seed=1, people=2, perception_teleop_episodes=1, select=0)
    job = fit.Job(f"sqlite:///{tmp_path / 's.db'}", "cartpole/perception/action", "perception", "cartpole", {},
                  "action", people, settings, cap=50)
    result = fit.run_study(job)
    assert set(result.values) == set(people)
    assert result.values["teleop_agreement/teleop_action"] != 10.0  # simulated (exactly 10: the target missing)
    sim = fit.simulate.TaskSimulator(get_task("cartpole"), 1)
    steps: list[pd.DataFrame] = []
    rows = sim.run("teleop_action", TeacherParams(error_probability=0.4), 1, 1, stop=False, steps=steps)
    assert len(steps) == 1 and len(steps[0]) == rows[0]["length"]  # every step of the episode, kept
    sloppy = fit.agreement.values(steps[0], {"cartpole": sim.task})["value"].iloc[0]
    steps = []
    sim.run("teleop_action", TeacherParams(error_probability=0.0), 1, 1, stop=False, steps=steps)
    careful = fit.agreement.values(steps[0], {"cartpole": sim.task})["value"].iloc[0]
    assert careful > sloppy + 0.1  # wrong keys lower it


def test_a_slower_simulated_reaction_shows_as_a_longer_teleoperation_lag() -> None:
    sim = fit.simulate.TaskSimulator(get_task("cartpole"), 1)
    lags = {}
    for delay in (1, 8):
        steps: list[pd.DataFrame] = []
        params = TeacherParams(reaction_delay=delay, error_probability=0.0, decision_interval=1, press_steps=1)
        sim.run("teleop_action", params, 1, 2, stop=False, steps=steps)
        lags[delay] = fit.agreement.values(pd.concat(steps), {"cartpole": sim.task}).set_index(
            "target")["value"]["teleop_lag/teleop_action"]
    sim.close()
    assert lags[8] >= lags[1] + 5, lags  # the lag target reads the reaction delay off the keys


def test_each_simulated_person_of_the_fit_explores_on_their_own_and_in_any_order() -> None:
    task = get_task("cartpole", n_explore=200, fdm_epochs=2)
    sim = fit.simulate.TaskSimulator(task, 1)

    def fdm(agent: Any) -> np.ndarray:
        return next(agent.dynamics.model.parameters()).detach().numpy().copy()

    tips_1, teleop_1, tips_2 = sim.agent("tips", 1), sim.agent("teleop_state", 1), sim.agent("tips", 2)
    assert np.array_equal(fdm(tips_1), fdm(teleop_1))  # one exploration per person, as in a study's set
    assert not np.array_equal(fdm(tips_1), fdm(tips_2))  # another person, another exploration
    params = TeacherParams(action_model="perceived", min_episodes=2)
    first = [sim.run("teleop_state", params, person, 2, stop=False) for person in (1, 2)]
    sim.close()
    other = fit.simulate.TaskSimulator(task, 1)
    later = [other.run("teleop_state", params, person, 2, stop=False) for person in (2, 1)]
    other.close()
    assert first == later[::-1]  # a person's runs do not depend on who was simulated before


def test_a_longer_press_in_cartpole_state_space_shows_as_a_longer_teleoperation_lag() -> None:
    sim = fit.simulate.TaskSimulator(get_task("cartpole"), 1)
    lags = {}
    for press in (1, 9):
        steps: list[pd.DataFrame] = []
        params = TeacherParams(reaction_delay=2, error_probability=0.0, decision_interval=1, press_steps=press,
                               action_model="perceived")
        sim.run("teleop_state", params, 1, 3, stop=False, steps=steps)
        lags[press] = fit.agreement.values(pd.concat(steps), {"cartpole": sim.task}).set_index(
            "target")["value"]["teleop_lag/teleop_state"]
    sim.close()
    assert lags[9] >= lags[1] + 4, lags  # a key held down turns the model's push late


def test_the_best_trials_are_judged_again_on_other_people_and_the_best_there_is_chosen(tmp_path: Path) -> None:
    import optuna

    people = {"teleop_return/teleop_action": (0.5, 0.1)}
    settings = fit.Settings(budget=4, seed=1, people=2, perception_teleop_episodes=1, select=2, select_people=2)
    job = fit.Job(f"sqlite:///{tmp_path / 's.db'}", "cartpole/perception/action", "perception", "cartpole", {},
                  "action", people, settings, cap=50)
    assert (list(fit.fit_people(job)), list(fit.selection_people(job))) == ([1, 2], [3, 4])  # others
    more = fit.Job(**{**vars(job), "settings": fit.Settings(people=3, select_people=2)})
    assert list(fit.selection_people(more)) == [4, 5, 6]  # never fewer than a trial's people
    result = fit.run_study(job)
    study = optuna.load_study(study_name=job.name, storage=job.storage)
    best_two = sorted(study.trials, key=lambda t: (t.value, t.number))[:2]
    judged = {t.number: study.user_attrs[f"selection/2/{t.number}"]["loss"] for t in best_two}
    assert sorted(k for k in study.user_attrs if k.startswith("selection/")) == sorted(
        f"selection/2/{n}" for n in judged)  # the best two only
    assert any(judged[t.number] != t.value for t in best_two)  # simulated anew, not the trials' people
    assert result.selected == min(best_two, key=lambda t: judged[t.number]).number
    chosen = study.trials[result.selected]
    assert (result.loss, result.trial_loss, result.params) == (judged[chosen.number], chosen.value, chosen.params)
    again = fit.run_study(job)  # resumed: the stored judgements give the same choice
    assert (again.selected, again.loss, again.profile) == (result.selected, result.loss, result.profile)



def _per_set(rows: dict[str, list[float]]) -> pd.DataFrame:
    return pd.DataFrame([{"task": "cartpole", "target": t, "participant": i + 1, "value": v}
                         for t, values in rows.items() for i, v in enumerate(values)])


def test_a_study_is_made_of_its_own_targets_and_a_chosen_profile_can_be_judged_on_other_people(
        tmp_path: Path) -> None:
    values = _per_set({"teleop_return/teleop_action": [0.3, 0.5, 0.4], "teleop_return/teleop_state": [0.6, 0.7, 0.5],
                       "episodes/dcoach": [4.0, 8.0, 12.0], "feedback_run/dcoach": [0.3, 0.2, 0.4],
                       "feedback_run/tips": [0.5, 0.4, 0.3]})
    counts = {"teleop_episodes": 2, "range": [2, 2]}
    settings = fit.Settings(budget=2, seed=1, people=2, perception_teleop_episodes=1, select=0)
    url = f"sqlite:///{tmp_path / 's.db'}"
    job = fit.perception_job(url, "cartpole", "action", values, {}, counts, settings, 50)
    assert (job.name, set(job.people)) == ("cartpole/perception/action", {"teleop_return/teleop_action"})
    assert job.people["teleop_return/teleop_action"] == pytest.approx((0.4, 0.1))
    assert job.scales == pytest.approx({"teleop_return/teleop_action": 0.1})  # one task: its own sd
    teaching = fit.teaching_job(url, "cartpole", "dcoach", values, {}, counts, {}, {"reaction_delay": 3}, settings, 50)
    assert set(teaching.people) == {"teleop_return/teleop_action", "episodes/dcoach", "feedback_run/dcoach"}
    assert teaching.also == (space.stop_rule_start([4.0, 8.0, 12.0], 50),) and teaching.start == {"reaction_delay": 3}
    fixed = space.stop_rule_fixed([50.0, 50.0], 50)
    assert fit.teaching_job(url, "cartpole", "dcoach", values, {}, counts, fixed, {}, settings, 50).also == ()

    result = fit.run_study(job)
    on_its_people, parts = fit.judge(job, result.profile, fit.fit_people(job))
    assert (on_its_people, parts) == (pytest.approx(result.trial_loss), pytest.approx(result.values))  # the fit's loss
    on_others, _ = fit.judge(job, result.profile, range(1000, 1002))
    assert on_others != pytest.approx(on_its_people)

def test_a_teaching_study_fits_perception_and_teaching_together_starting_from_the_perception_fit(
        tmp_path: Path) -> None:
    import optuna

    people = {"teleop_return/teleop_action": (0.4, 0.1), "episodes/dcoach": (3.0, 1.0),
              "feedback_run/dcoach": (0.3, 0.1)}
    settings = fit.Settings(budget=2, seed=1, people=2, people_teaching=2, teleop_episodes=1, horizon=3)
    start = {**space.PERCEPTION_START, "reaction_delay": 5, "dead_band_scale": 2.0, "spread": 0.1}
    job = fit.Job(f"sqlite:///{tmp_path / 's.db'}", "cartpole/teaching/dcoach", "teaching", "cartpole", {}, "dcoach",
                  people, settings, cap=50, start=start, also=({"min_episodes": 7, "patience": 9},))
    result = fit.run_study(job)
    assert result.trials == 2 and set(result.values) == set(people)
    assert result.values["teleop_return/teleop_action"] < 10.0  # teleoperation was simulated (10: target missing)
    fitted = {p.name for p in (*space.PERCEPTION, *space.teaching_params(50, "dcoach"))}
    assert fitted <= set(result.profile["teacher"]) and result.profile["teacher"]["action_model"] == "perceived"
    first = optuna.load_study(study_name=job.name, storage=job.storage).trials[0].params
    assert (first["reaction_delay"], first["dead_band_scale"], first["spread"]) == (5, 2.0, 0.1)
    assert first["min_episodes"] == space.TEACHING_START["min_episodes"]
    second = optuna.load_study(study_name=job.name, storage=job.storage).trials[1].params
    assert (second["min_episodes"], second["patience"], second["reaction_delay"]) == (7, 9, 5)  # the start, changed
    assert second["thinning"] == space.TEACHING_START["thinning"]
    with pytest.raises(UsageError, match="also"):  # other starts: another study, never resumed into
        fit.run_study(fit.Job(job.storage, job.name, job.stage, job.task, {}, job.unit, people, settings, 50,
                              start=start, also=({"min_episodes": 8},)))


def test_a_teaching_study_may_hold_its_perception_at_its_start_for_its_first_trials(tmp_path: Path) -> None:
    import optuna

    people = {"teleop_return/teleop_action": (0.4, 0.1), "feedback_run/dcoach": (0.3, 0.1)}
    settings = fit.Settings(budget=3, seed=1, people=2, people_teaching=2, teleop_episodes=1, horizon=2, select=0,
                            perception_held_trials=2)
    start = {**space.PERCEPTION_START, "reaction_delay": 5, "dead_band_scale": 2.0, "spread": 0.1}
    job = fit.Job(f"sqlite:///{tmp_path / 's.db'}", "cartpole/teaching/dcoach", "teaching", "cartpole", {}, "dcoach",
                  people, settings, cap=50, start=start)
    fit.run_study(job)
    trials = optuna.load_study(study_name=job.name, storage=job.storage).trials
    perception = [p.name for p in space.PERCEPTION] + ["spread"]
    held = {k: start[k] for k in perception}
    assert [{k: t.params[k] for k in perception} for t in trials[:2]] == [held, held]
    assert trials[1].params["engagement"] != trials[0].params["engagement"]  # the teaching parameters searched
    assert {k: trials[2].params[k] for k in perception} != held  # then everything
    assert fit.held_perception(dataclasses.replace(job, stage="perception"), space.PERCEPTION, start) == {}
    with pytest.raises(UsageError, match="perception_held_trials"):  # held otherwise: another study
        fit.run_study(dataclasses.replace(job, settings=dataclasses.replace(settings, perception_held_trials=1)))
    with pytest.raises(UsageError, match="perception_held_trials"):  # or none held
        fit.run_study(dataclasses.replace(job, settings=dataclasses.replace(settings, perception_held_trials=0)))
    every = dataclasses.replace(job, storage=f"sqlite:///{tmp_path / 'all.db'}",
                                settings=dataclasses.replace(settings, perception_held_trials=None))
    fit.run_study(every)
    trials = optuna.load_study(study_name=job.name, storage=every.storage).trials
    assert len(trials) == 3 and all({k: t.params[k] for k in perception} == held for t in trials)  # None: all held
    assert fit.held_trials(every) == 3 and fit.objective_of(every)["perception_held_trials"] == "all"


def test_a_teaching_study_may_search_the_band_a_person_corrects_by_apart_from_the_band_they_steer_by(
        tmp_path: Path) -> None:
    import optuna

    people = {"teleop_return/teleop_state": (0.4, 0.1), "feedback_run/tips": (0.3, 0.1)}
    settings = fit.Settings(budget=2, seed=1, people=2, people_teaching=2, teleop_episodes=1, horizon=2, select=0,
                            correction_band=True)
    job = fit.Job(f"sqlite:///{tmp_path / 's.db'}", "cartpole/teaching/tips", "teaching", "cartpole", {}, "tips",
                  people, settings, cap=50, start=dict(space.PERCEPTION_START))
    result = fit.run_study(job)
    trials = optuna.load_study(study_name=job.name, storage=job.storage).trials
    assert trials[0].params["correction_band_scale"] == 1.0  # the start: the band steered by
    assert trials[1].params["correction_band_scale"] != 1.0
    assert result.profile["teacher"]["correction_band_scale"] == trials[result.selected].params["correction_band_scale"]
    assert "correction_band_scale" not in {p.name for p in space.teaching_params(50, "tips")}  # off: not searched
    with pytest.raises(UsageError, match="correction_band"):  # searched or not: another study, never mixed
        fit.run_study(dataclasses.replace(job, settings=dataclasses.replace(settings, correction_band=False)))


def test_a_teaching_study_teleoperates_as_many_episodes_as_the_people_did_drawn_per_person() -> None:
    counts = {"teleop_episodes": 3, "range": [1, 5]}
    settings = fit.Settings(seed=1, people_teaching=6, horizon=1)  # teleop_episodes None: the people's counts
    job = fit.Job("", "cartpole/teaching/dcoach", "teaching", "cartpole", {}, "dcoach",
                  {"teleop_return/teleop_action": (0.4, 0.1)}, settings, cap=50, teleop=counts)
    assert fit.teleop_episodes(job) is None
    profile: dict = {"teacher": {"action_model": "perceived", "error_probability": 0.3, "reaction_delay": 4},
                     "variation": {}}  # a sloppy teleoperator: every episode's return its own
    sim = fit.simulate.TaskSimulator(get_task("cartpole"), 1)
    rows: list[dict] = []
    counted = fit.with_teleop_counts(profile, counts)
    drawn = fit.draws.stratified_teachers(counted["teacher"], counted["variation"], settings.seed, fit.fit_people(job))
    for person in fit.fit_people(job):
        rows += sim.run("teleop_action", drawn[person], person, 50, stop=True)
    episodes = pd.DataFrame(rows).groupby("participant")
    assert set(episodes.size()) <= set(range(1, 6)) and episodes.size().nunique() >= 4  # drawn over the range
    assert episodes["normalised_return"].nunique().max() > 1
    values = fit.simulate_people(job, sim, profile, fit.fit_people(job))
    sim.close()
    teleop = values[values["target"] == "teleop_return/teleop_action"].set_index("participant")["value"]
    assert teleop.to_dict() == pytest.approx(episodes["normalised_return"].mean().to_dict())  # those episodes
    short = fit.Job(**{**vars(job), "settings": fit.Settings(seed=1, people_teaching=6, horizon=1,
                                                             teleop_episodes=1)})
    assert fit.teleop_episodes(short) == 1 and fit.objective_of(short)["teleop"] == {}
    assert fit.objective_of(job)["teleop"] == counts  # a study made with other counts is never resumed into


def test_the_stop_rule_start_never_stops_before_the_fewest_episodes_any_person_taught() -> None:
    start = space.stop_rule_start([12.0, 4.0, 8.0], 50)
    assert start == {"min_episodes": 4, "stop_spread": pytest.approx(math.sqrt(3) * 4.0 / 8.0)}
    assert space.stop_rule_start([50.0, 50.0, 50.0], 50) == {"min_episodes": 50, "stop_spread": 0.0}
    assert space.stop_rule_start([4.0, 50.0], 50)["stop_spread"] == space.STOP_SPREAD.high  # within its range
    assert space.stop_rule_start([0.0, 3.0], 50)["min_episodes"] == 1
    assert space.stop_rule_start([], 50) == {}


def test_where_every_person_taught_to_the_cap_the_stop_rule_is_fixed_there() -> None:
    assert space.stop_rule_fixed([50.0, 50.0], 50) == {"min_episodes": 50, "patience": 50,
                                                         "satisfied_return": space.TEACHING_NEVER_CONTENT,
                                                         "satisfied_episodes": 1}
    assert space.stop_rule_fixed([50.0, 49.0], 50) == {}  # one stopped early: the rule is searched
    assert space.stop_rule_fixed([], 50) == {}


def test_a_fixed_stop_rule_is_not_searched_and_every_simulated_person_teaches_to_the_cap(tmp_path: Path) -> None:
    import optuna

    cap = 3
    people = {"teleop_return/teleop_action": (0.4, 0.1), "episodes/dcoach": (3.0, 0.0)}
    settings = fit.Settings(budget=2, seed=1, people=2, people_teaching=2, teleop_episodes=1, select=1,
                            select_people=2)
    fixed = space.stop_rule_fixed([3.0, 3.0], cap)
    start = {**space.PERCEPTION_START, "min_episodes": 1, "satisfied_return": 0.3}  # a start that would stop at 1
    job = fit.Job(f"sqlite:///{tmp_path / 's.db'}", "cartpole/teaching/dcoach", "teaching", "cartpole", {}, "dcoach",
                  people, settings, cap=cap, start=start, fixed=fixed)
    result = fit.run_study(job)
    trials = optuna.load_study(study_name=job.name, storage=job.storage).trials
    assert all(not set(t.params) & {*fixed, "stop_spread"} for t in trials)  # searched: everything else
    assert {k: result.profile["teacher"][k] for k in fixed} == fixed
    assert not set(result.profile["variation"]) & set(fixed)
    assert result.values["episodes/dcoach"] == 0.0  # every simulated person taught exactly the cap
    with pytest.raises(UsageError, match="fixed"):  # a study made with another fixed rule is never resumed into
        fit.run_study(fit.Job(job.storage, job.name, job.stage, job.task, {}, job.unit, people, settings, cap,
                              start=start))


def test_teleoperation_agreement_finds_the_lag_and_counts_wrong_keys_within_episodes_only() -> None:
    from analysis.calibration import agreement

    task = get_task("cartpole")
    rng = np.random.default_rng(0)
    obs = rng.normal(0.0, [0.5, 0.5, 0.1, 0.5], size=(400, 4))
    want = agreement.wanted(task, obs)[:, 0]
    assert set(np.unique(want)) == {-1, 0, 1}
    lag = 3
    pushed = np.roll(want, lag)  # the key the state 3 steps before wanted
    pushed[pushed == 0] = 1  # inside the dead band: a push anyway
    wrong = rng.random(len(pushed)) < 0.2
    pushed = np.where(wrong, -pushed, pushed)
    frame = pd.DataFrame({"participant": 1, "task": "cartpole", "condition": "teleop_action",
                          "episode": np.repeat([1, 2], 200), "t": np.tile(np.arange(200), 2),
                          **{f"obs_{i}": obs[:, i] for i in range(4)}, "action_0": (pushed > 0).astype(float)})
    row = agreement.per_set(frame, {"cartpole": task}).iloc[0]
    assert row["target"] == "teleop_agreement/teleop_action" and row["lag"] == lag
    as_targets = agreement.values(frame, {"cartpole": task}).set_index("target")["value"]
    assert as_targets.to_dict() == {"teleop_agreement/teleop_action": row["value"], "teleop_lag/teleop_action": lag}
    in_state = agreement.values(frame.assign(condition="teleop_state"), {"cartpole": task}).set_index("target")
    assert in_state["value"].to_dict() == {"teleop_agreement/teleop_state": row["value"],
                                           "teleop_lag/teleop_state": lag}  # CartPole's state lag follows the press
    lander = get_task("lunarlander")
    lander_obs = rng.normal(0.0, 0.5, size=(100, lander.obs_dim))
    lander_obs[:, 6:] = 0.0  # in flight: no leg touches
    side = pd.DataFrame({"participant": 1, "task": "lunarlander", "condition": "teleop_state", "episode": 1,
                         "t": np.arange(100), **{f"obs_{i}": lander_obs[:, i] for i in range(lander.obs_dim)},
                         "action_0": rng.normal(size=100), "action_1": rng.choice([-1.0, 1.0], size=100)})
    assert agreement.values(side, {"lunarlander": lander})["target"].tolist() == [
        "teleop_agreement/teleop_state"]  # no lag target where the IDM's timing is the lag
    compared = (np.roll(want, lag) != 0)[lag:200].sum() + (np.roll(want, lag) != 0)[200 + lag:].sum()
    assert row["pairs"] == compared  # no pair across the episodes' boundary
    assert abs(row["value"] - (1 - wrong[want != 0].mean())) < 0.05
    side = agreement.directions("lunarlander", np.array([[1.0, 0.4], [-1.0, -0.9], [0.2, 0.7]]))
    assert side.ravel().tolist() == [0, -1, 1]  # side engines only, off within +-0.5


def test_cartpole_agreement_compares_the_keyed_steps_only_as_one_record_like_the_2020_recordings() -> None:
    from analysis.calibration import agreement

    task = get_task("cartpole")
    rng = np.random.default_rng(2)
    obs = rng.normal(0.0, [0.5, 0.5, 0.1, 0.5], size=(300, 4))
    want = agreement.wanted(task, obs)[:, 0]
    keyed = rng.random(300) < 0.5
    pushed = np.where(keyed, np.where(want == 0, 1, want), -np.where(want == 0, 1, want))  # wrong between keys
    frame = pd.DataFrame({"participant": 1, "task": "cartpole", "condition": "teleop_action",
                          "episode": np.repeat([1, 2, 3], 100), "t": np.tile(np.arange(100), 3),
                          **{f"obs_{i}": obs[:, i] for i in range(4)}, "action_0": (pushed > 0).astype(float)})
    every = agreement.per_set(frame, {"cartpole": task}).iloc[0]
    assert every["value"] < 0.7  # the steps between keys count where the keys are not known
    as_recorded = agreement.per_set(frame.assign(keyed=keyed), {"cartpole": task}).iloc[0]
    assert as_recorded["value"] == 1.0 and as_recorded["lag"] == 0
    assert as_recorded["pairs"] == int((keyed & (want != 0)).sum())
    h = np.where(keyed, np.sign(pushed), np.nan)  # a study's store: the key's sign, NaN without one
    from_store = agreement.per_set(frame.assign(feedback_0=h), {"cartpole": task}).iloc[0]
    assert from_store[["value", "lag", "pairs"]].tolist() == as_recorded[["value", "lag", "pairs"]].tolist()
    delayed = frame.assign(keyed=keyed)
    k = np.flatnonzero(keyed)
    delayed.loc[k[2:], "action_0"] = (pushed[k[:-2]] > 0).astype(float)  # two keys behind, across episodes
    lagged = agreement.per_set(delayed, {"cartpole": task}).iloc[0]
    assert lagged["lag"] == 2 and lagged["value"] > 0.95  # one record: the lag counts keys and crosses episodes
    reacher = get_task("reacher")
    r_obs = rng.normal(0.0, 0.5, size=(60, reacher.obs_dim))
    r_frame = pd.DataFrame({"participant": 1, "task": "reacher", "condition": "teleop_action", "episode": 1,
                            "t": np.arange(60), **{f"obs_{i}": r_obs[:, i] for i in range(reacher.obs_dim)},
                            "action_0": rng.normal(size=60), "action_1": rng.normal(size=60)})
    some = r_frame.assign(keyed=rng.random(60) < 0.3)
    assert agreement.per_set(some, {"reacher": reacher}).equals(agreement.per_set(r_frame, {"reacher": reacher}))
    short = agreement.per_set(frame.assign(keyed=np.arange(300) < 5), {"cartpole": task})  # a record of 5 keys
    assert len(short) <= 1 and (short.empty or short["lag"].iloc[0] < 5)


def test_a_simulated_teleoperation_records_which_steps_had_a_key() -> None:
    sim = fit.simulate.TaskSimulator(get_task("cartpole"), 3)
    steps: list[pd.DataFrame] = []
    rows = sim.run("teleop_action", TeacherParams(feedback_probability=0.5), 1, 1, stop=False, steps=steps)
    sim.close()
    assert 0.0 < steps[0]["keyed"].mean() < 1.0
    assert steps[0]["keyed"].mean() == pytest.approx(rows[0]["feedback_rate"])  # the keys the episode counted


def test_reacher_state_space_agreement_is_measured_but_no_target() -> None:
    from analysis.calibration import agreement

    task = get_task("reacher")
    rng = np.random.default_rng(1)
    obs = rng.normal(0.0, 0.5, size=(120, task.obs_dim))
    frame = pd.DataFrame({"participant": 2, "task": "reacher", "episode": np.repeat([1, 2], 60),
                          "t": np.tile(np.arange(60), 2), **{f"obs_{i}": obs[:, i] for i in range(task.obs_dim)},
                          "action_0": rng.normal(size=120), "action_1": rng.normal(size=120)})
    both = pd.concat([frame.assign(condition="teleop_state"), frame.assign(condition="teleop_action")])
    measured = agreement.per_set(both, {"reacher": task})
    assert sorted(measured["target"]) == ["teleop_agreement/teleop_action", "teleop_agreement/teleop_state"]
    as_targets = agreement.values(both, {"reacher": task})
    assert sorted(as_targets["target"]) == ["teleop_agreement/teleop_action", "teleop_lag/teleop_action"]
    assert agreement.values(frame.assign(condition="teleop_state"), {"reacher": task}).empty


@pytest.fixture(scope="module")
def mini_people(tmp_path_factory: pytest.TempPathFactory) -> Path:
    people = tmp_path_factory.mktemp("mini") / "people"
    import_tips2020(MINI, people)
    return people


def test_the_fit_noise_benchmark_judges_each_seed_and_size_on_fresh_people(mini_people: Path, tmp_path: Path,
                                                                          capsys) -> None:
    from benchmarks import fit_noise

    out = tmp_path / "noise.json"
    assert fit_noise.main(["--sizes", "2x1,2x2", "--seeds", "0,1", "--judge", "2", "--data-dir", str(mini_people),
                           "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert [(r["seed"], r["trials"], r["people"]) for r in report["runs"]] == [
        (0, 2, 1), (0, 2, 2), (1, 2, 1), (1, 2, 2)]
    assert all(math.isfinite(r["judged_loss"]) and r["judged_loss"] != r["trial_loss"] for r in report["runs"])
    assert [s["runs"] for s in report["sizes"]] == [2, 2]
    assert fit_noise.main(["--sizes", "48", "--data-dir", str(mini_people)]) == 2
    assert "TRIALSxPEOPLE" in capsys.readouterr().err
    assert fit_noise.main(["--study", "cartpole/teaching/bc", "--data-dir", str(mini_people)]) == 2
    assert "TASK/teaching/(tips|dcoach)" in capsys.readouterr().err


def test_the_fit_noise_benchmark_can_start_a_teaching_study_where_a_fits_perception_study_ended(
        mini_people: Path, tmp_path: Path, capsys) -> None:
    from benchmarks import fit_noise

    storage = tmp_path / "fit.optuna.db"
    perception = dataclasses.replace(fit_noise.make_job("cartpole/perception/state", mini_people, fit.Settings()),
                                     storage=f"sqlite:///{storage}", trials=2)
    chosen = fit.run_study(perception).params
    before = storage.read_bytes()
    out = tmp_path / "noise.json"
    assert fit_noise.main(["--study", "cartpole/teaching/tips", "--sizes", "1x1", "--seeds", "0", "--judge", "1",
                           "--start-from", str(storage), "--held-trials", "1", "--data-dir", str(mini_people),
                           "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["start"] == chosen and report["held_trials"] == 1
    assert storage.read_bytes() == before  # the fit's storage is read, never written
    assert fit_noise.main(["--study", "cartpole/perception/state", "--start-from", str(storage),
                           "--data-dir", str(mini_people)]) == 2
    assert "only a teaching study" in capsys.readouterr().err
    assert fit_noise.main(["--study", "cartpole/teaching/dcoach", "--start-from", str(storage),
                           "--data-dir", str(mini_people)]) == 2
    assert "no study 'cartpole/perception/action'" in capsys.readouterr().err
    assert fit_noise.main(["--study", "cartpole/teaching/tips", "--held-trials", "-1",
                           "--data-dir", str(mini_people)]) == 2
    assert "--held-trials -1" in capsys.readouterr().err


def test_the_perception_reach_benchmark_judges_its_best_random_profiles_and_the_fitted_one_afresh(
        mini_people: Path, tmp_path: Path, capsys) -> None:
    from benchmarks import perception_reach

    def run(seed: int, out: Path) -> dict:
        assert perception_reach.main(["--study", "cartpole/perception/action", "--profiles", "3", "--people", "1",
                                      "--best", "2", "--judge", "3", "--seed", str(seed), "--data-dir",
                                      str(mini_people), "--out", str(out)]) == 0
        return json.loads(out.read_text())

    report = run(0, tmp_path / "a.json")
    assert report["search_episodes"] == "fit" and len(report["searched_losses"]) == 3
    assert [r["rank"] for r in report["best"]] == [1, 2]
    assert [r["search_loss"] for r in report["best"]] == sorted(report["searched_losses"])[:2]
    for row in [*report["best"], report["fitted"]]:
        assert set(row["judged"]) == set(report["people_targets"])
        assert {v["n"] for v in row["judged"].values()} == {3}  # judged on --judge simulated people
        assert math.isfinite(row["judged_loss"])
        assert row["judged_loss"] == pytest.approx(sum(row["judged_parts"].values()))
    assert report["fitted"]["teacher"]["action_model"] == "perceived"
    assert run(0, tmp_path / "b.json")["best"] == report["best"]  # seeded: the same draws and simulations
    assert [r["values"] for r in run(1, tmp_path / "c.json")["best"]] != [r["values"] for r in report["best"]]
    assert perception_reach.main(["--study", "cartpole/teaching/tips", "--data-dir", str(mini_people)]) == 2
    assert "TASK/perception/(state|action)" in capsys.readouterr().err
    assert perception_reach.main(["--profiles", "0", "--data-dir", str(mini_people)]) == 2
    assert "--profiles 0" in capsys.readouterr().err
    (tmp_path / "other.yaml").write_text("tasks: {reacher: {}}\n")
    assert perception_reach.main(["--study", "cartpole/perception/action", "--profile", str(tmp_path / "other.yaml"),
                                  "--data-dir", str(mini_people)]) == 2
    assert "no teacher for task 'cartpole'" in capsys.readouterr().err


def test_the_calibration_section_puts_each_target_beside_the_people_and_draws_each_task(mini_people: Path,
                                                                                      tmp_path: Path) -> None:
    from analysis.calibration.section import _more_trials, section
    from analysis.load import load_study

    people = load_study(mini_people)
    sec, figures = section(people, people, tmp_path)  # the same sets on both sides: every bar passes
    targets_table = next(t for t in sec.tables if t.id == "calibration_targets").frame
    assert len(targets_table) and set(targets_table["bar"]) == {"pass"}
    assert targets_table["exact"].between(0, 1).all() and targets_table["exact"].min() < 1  # few people: some fail
    said = next(p for p in sec.paragraphs if "expected to pass" in p)
    assert f"expected to pass {targets_table['exact'].sum():.1f} of {len(targets_table)}" in said
    assert {"teleop_return/teleop_action", "episodes/tips", "feedback_run/dcoach"} <= set(targets_table["target"])
    held = next(t for t in sec.tables if t.id == "calibration_held_out").frame
    assert {"tips final", "dcoach final"} <= set(held["measure"])
    assert [f["id"] for f in figures] == [f"calibration_{t}" for t in sorted(set(targets_table["task"]))]
    assert all((tmp_path / Path(p).name).exists() for f in figures for p in f["files"])
    assert "records no fit" in " ".join(sec.paragraphs)
    assert _more_trials({"trials": {"a/perception/state": 48, "a/perception/action": 192}}, 48) == (
        " (cheap studies more: a/perception/action 192)")
    assert _more_trials({"trials": {"a/perception/state": 48}}, 48) == ""


def test_calibrate_refuses_what_is_not_an_imported_store_of_people(tmp_path: Path, capsys, mini_people: Path) -> None:
    missing = study("calibrate", "--data", str(tmp_path / "nothing"), "--out", str(tmp_path / "c.yaml"), check=False)
    assert missing.returncode == 2 and str(tmp_path / "nothing") in missing.stderr
    assert missing.stderr.count("error:") == 1
    capsys.readouterr()
    assert main(["calibrate", "--data", str(ROOT / "tests" / "fixtures" / "store_v1"),
                 "--out", str(tmp_path / "c.yaml")]) == 2
    assert "not an imported store" in capsys.readouterr().err
    people = mini_people
    assert main(["calibrate", "--data", str(people), "--out", str(tmp_path / "c.yaml"), "--tasks", "lunarlander"]) == 2
    err = capsys.readouterr().err
    assert "no sets of task 'lunarlander'" in err and "study.db" in err
    assert not (tmp_path / "c.yaml").exists()


def test_the_tlx_model_rises_with_failures_seen_and_time_on_task_only_where_it_says() -> None:
    responder = TlxResponder(TlxModelParams(error_weight=0.3, time_weight=0.2), seed=1)
    calm = responder.expected(ConditionExperience("tips", "state", 0.2, 0.8, 10, 50))
    rough = responder.expected(ConditionExperience("tips", "state", 0.2, 0.8, 10, 50, errors_seen=1.0, minutes=10.0))
    rises = {j for j in calm if rough[j] > calm[j] + 1e-12}
    assert rises == {"mental", "performance", "frustration", "temporal", "physical", "effort"}
    assert rough["frustration"] - calm["frustration"] == pytest.approx(0.3)
    assert rough["temporal"] - calm["temporal"] == pytest.approx(0.2)
    with pytest.raises(ValueError, match="errors_seen"):
        ConditionExperience("tips", "state", 0.2, 0.8, 10, 50, errors_seen=1.5)


def test_perceived_reacher_keys_turn_the_joints_that_bring_the_fingertip_closer() -> None:
    task = get_task("reacher")
    rng = np.random.default_rng(0)
    bands = np.array([0.02, 0.02])
    for _ in range(20):
        q, target = rng.uniform(-math.pi, math.pi, 2), rng.uniform(-0.15, 0.15, 2)
        obs = np.array([*np.cos(q), *np.sin(q), *target, 0.0, 0.0, 0.0, 0.0])
        keys = wanted_keys(task, obs, 0.0, bands, TeacherParams(joint_share=0.0))
        if keys is None:
            continue
        tip_motion = reacher_jacobian(obs) @ keys.astype(float)
        from tips.teachers.oracles import reacher_tip
        assert float(tip_motion @ (target - reacher_tip(obs))) > 0  # the keys move the tip toward the target


def test_the_perceived_action_teacher_needs_no_expert() -> None:
    task = get_task("cartpole")
    teacher = make_teacher("action", task, TeacherParams(action_model="perceived", reaction_delay=0,
                                                         feedback_probability=1.0, error_probability=0.0), seed=0)
    leaning_right = np.array([0.0, 0.0, 0.2, 0.5])
    fb = teacher.feedback(leaning_right, 0)  # last pushed left: a person pushes right, under the pole
    assert fb.given and fb.h[0] == 1
    assert not teacher.feedback(leaning_right, 1).given  # already pushing right: nothing to correct


def test_the_shipped_protocols_use_the_calibrated_profile_as_fitted_and_the_oracle_one_is_selectable(
        tmp_path: Path) -> None:
    from benchmarks.common import with_profile

    profile = ROOT / "protocols" / "calibrated-2020.yaml"
    for name in ("tips-corl2020.yaml", "demo.yaml"):
        protocol = load_protocol(ROOT / "protocols" / name)
        assert protocol.simulated.profile == "calibrated-2020.yaml"
        assert set(protocol.simulated.per_task) == {"cartpole", "reacher", "lunarlander"}
        for task in ("cartpole", "reacher", "lunarlander"):
            for space_name in ("state", "action"):
                assert protocol.teacher_params(1, 3, task, space_name).action_model == "perceived"
            assert protocol.simulated.tlx_values(task)  # a fitted TLX model per task
        # nothing of the protocol's own over the profile: its teachers are the ones the fit simulated
        as_fitted = load_protocol(with_profile(ROOT / "protocols" / name, profile, tmp_path / name))
        for participant in protocol.participant_ids():
            group = protocol.group_of(participant).task
            assert protocol.space_teachers(participant, 3, group) == as_fitted.space_teachers(participant, 3, group)
    oracle = load_protocol(with_profile(DEMO, "oracle", tmp_path / "oracle"))  # the earlier teachers
    assert oracle.teacher_params(1, 3, "reacher", "action").action_model == "oracle"
    assert {oracle.teacher_params(1, seed, "reacher", "state").reaction_delay for seed in range(30)} == {1, 2, 3}


def test_study_calibrate_writes_a_profile_a_protocol_runs_with_that_names_the_data_it_was_fitted_on(
        tmp_path: Path, mini_people: Path) -> None:
    from analysis.load import load_study

    out = tmp_path / "fitted.yaml"
    size = ("--budget", "1", "--people", "2", "--people-teaching", "2", "--tasks", "cartpole")
    first = study("calibrate", "--data", str(mini_people), "--out", str(out), *size)
    assert "on 2 (perception) and 2 (teaching) simulated people each" in first.stdout + first.stderr
    assert "(4 times as many in cheap ones: cartpole/perception/action)" in first.stdout + first.stderr
    profile = yaml.safe_load(out.read_text())
    recorded_size = profile["calibration"]["settings"]
    assert (recorded_size["people"], recorded_size["people_teaching"]) == (2, 2)
    row = load_study(mini_people).imported["imports"].iloc[0]
    (recorded,) = profile["calibration"]["imports"]
    assert (recorded["format"], recorded["source"], recorded["files_sha256"]) == (
        row["format"], row["source"], row["files_sha256"])
    assert f"files sha256 {row['files_sha256'][:16]}" in out.read_text().splitlines()[1]
    assert out.with_suffix(".fit.json").is_file() and out.with_suffix(".optuna.db").is_file()
    assert "resumed_trials" not in profile["calibration"]
    study("calibrate", "--data", str(mini_people), "--out", str(out), *size)
    again = yaml.safe_load(out.read_text())
    assert again["tasks"] == profile["tasks"]  # the complete studies resumed: the same fit
    record = json.loads(out.with_suffix(".fit.json").read_text())["studies"]
    # CartPole's action-space perception is cheap beside its TIPS teaching: cheap_factor times the budget
    trials = {s["name"]: s["trials"] for s in record}
    assert trials == {**{s["name"]: 1 for s in record}, "cartpole/perception/action": fit.Settings().cheap_factor}
    assert again["calibration"]["resumed_trials"] == trials and {s["name"]: s["resumed"] for s in record} == trials
    assert all(0 <= s["selected"] < trials[s["name"]] and math.isfinite(s["trial_loss"]) for s in record)
    perception = {s["name"]: s["parts"] for s in record}["cartpole/perception/action"]
    assert set(perception) == {"teleop_return/teleop_action", "teleop_agreement/teleop_action",
                               "teleop_lag/teleop_action"}  # the steps' too
    other = study("calibrate", "--data", str(mini_people), "--out", str(out), "--budget", "1", "--people", "3",
                  "--tasks", "cartpole", check=False)  # trials on other numbers of people are never mixed in
    assert other.returncode == 2 and "other people" in other.stderr and "give --out another path" in other.stderr
    assert yaml.safe_load(out.read_text()) == again  # the profile written before stays
    data = yaml.safe_load(DEMO.read_text())
    data["simulated"] = {"profile": out.name}
    (tmp_path / "proto.yaml").write_text(yaml.safe_dump(data))
    protocol = load_protocol(tmp_path / "proto.yaml")
    fitted = profile["tasks"]["cartpole"]["state"]["teacher"]["reaction_delay"]
    low, high = profile["tasks"]["cartpole"]["state"]["variation"].get("reaction_delay", [fitted, fitted])
    assert low <= protocol.teacher_params(1, 3, "cartpole", "state").reaction_delay <= high
    study("run", "--participant", "1", "--simulated", "--max-episodes", "1", "--protocol", str(tmp_path / "proto.yaml"),
          "--data-dir", str(tmp_path / "data"))
    from analysis.calibration.section import section

    sec, _ = section(load_study(mini_people), load_study(tmp_path / "data"), tmp_path)
    assert f"files sha256 {row['files_sha256']})" in " ".join(sec.paragraphs)  # the report names the data too


def test_the_acceptance_can_simulate_the_learner_the_people_taught(tmp_path: Path) -> None:
    from benchmarks.common import with_profile
    from study.importers.tips2020 import OLD_CODE_TASKS

    made = with_profile(DEMO, ROOT / "protocols" / "calibrated-2020.yaml", tmp_path / "made", OLD_CODE_TASKS)
    protocol = load_protocol(made)
    assert protocol.simulated.profile == "calibrated-2020.yaml"
    for group in protocol.tasks:
        assert dict(group.overrides).items() >= OLD_CODE_TASKS[group.task].items()
    first = protocol.group_ids([g.task for g in protocol.tasks].index("cartpole"))[0]
    task = protocol.make_task(first, "cartpole")
    assert (task.update_fdm_every_episode, task.policy_lr, task.dcoach_label_state) == (False, 0.001, "previous")
    assert load_protocol(with_profile(DEMO, None, tmp_path / "own")).tasks == load_protocol(DEMO).tasks


def test_comparing_with_some_people_is_comparing_with_a_store_of_only_them(mini_people: Path, tmp_path: Path) -> None:
    from analysis.calibration.compare import fit_targets, held_out
    from analysis.load import load_study

    only = tmp_path / "only-P2"
    shutil.copytree(MINI, only, ignore=shutil.ignore_patterns("P1"))
    import_tips2020(only, tmp_path / "people-P2")
    everyone, them = load_study(mini_people, include_steps=True), load_study(tmp_path / "people-P2", include_steps=True)
    assert set(everyone.attempts["participant"]) == {1, 2}
    picked = fit_targets(everyone, everyone, None, {2})
    pd.testing.assert_frame_equal(picked, fit_targets(them, everyone))
    assert not picked.equals(fit_targets(everyone, everyone))  # P1 changes the people's side
    sort = ["task", "measure", "who"]
    pd.testing.assert_frame_equal(held_out(everyone, everyone, None, {2}).sort_values(sort).reset_index(drop=True),
                                  held_out(them, everyone).sort_values(sort).reset_index(drop=True))


def test_the_acceptance_names_the_people_it_compares_with_and_refuses_people_it_does_not_have(
        mini_people: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from benchmarks.calibration import main as acceptance
    from benchmarks.calibration import people_label

    assert (people_label([1, 2, 3, 4, 5]), people_label([6]), people_label([6, 8])) == ("P1-P5", "P6", "P6, P8")
    common = ["--legacy", str(MINI), "--data-dir", str(mini_people), "--profile", "keep", "--protocol", str(DEMO),
              "--fit-json", str(tmp_path / "none.json")]
    assert acceptance([*common, "--out", str(tmp_path / "a.json")]) == 2  # an imported store is no simulated study
    assert f"--data-dir {mini_people}: its study was not simulated with demo.yaml" in capsys.readouterr().err
    assert not (tmp_path / "a.json").exists()
    common.append("--as-it-is")
    assert acceptance([*common, "--people", "9", "--out", str(tmp_path / "a.json")]) == 2
    assert "none of the participants 9" in capsys.readouterr().err and not (tmp_path / "a.json").exists()
    acceptance([*common, "--people", "2", "--out", str(tmp_path / "b.json")])
    header = capsys.readouterr().out.splitlines()[0]
    assert header.startswith("## Fit targets: people (P2) vs simulated")
    assert "REDUCED RUN" in header  # the "simulated" store (the mini one) has fewer sets than the protocol
    assert f"the study in {mini_people} as it is" in header
    record = json.loads((tmp_path / "b.json").read_text())
    assert record["people"] == [2] and {r["n_people"] for r in record["fit_targets"]} == {1}
    assert record["reduced"] is True


def test_the_acceptance_reads_the_fit_record_of_the_profile_it_checks(
        mini_people: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from benchmarks.calibration import main as acceptance

    common = ["--legacy", str(MINI), "--data-dir", str(mini_people), "--protocol", str(DEMO), "--people", "2",
              "--as-it-is"]
    acceptance([*common, "--profile", "oracle", "--out", str(tmp_path / "oracle.json")])
    assert "profile: oracle (the earlier teachers)" in capsys.readouterr().out.splitlines()[0]
    oracle = json.loads((tmp_path / "oracle.json").read_text())
    assert oracle["profile"] == "oracle (the earlier teachers)" and oracle["fit"] is None  # not the shipped fit's
    assert not [b for b in oracle["bars"] if "within an hour" in b["text"]]
    acceptance([*common, "--profile", "keep", "--out", str(tmp_path / "own.json")])
    own = json.loads((tmp_path / "own.json").read_text())
    shipped = json.loads((ROOT / "protocols" / "calibrated-2020.fit.json").read_text())
    assert own["profile"] == "the protocol's own profile, calibrated-2020.yaml" and own["fit"] == shipped
    profile = tmp_path / "mine" / "fitted.yaml"
    profile.parent.mkdir()
    shutil.copy(ROOT / "protocols" / "calibrated-2020.yaml", profile)
    record = json.loads((ROOT / "protocols" / "calibrated-2020.fit.json").read_text())
    record["seconds"] = 123.0
    record["settings"] = {**record["settings"], **dataclasses.asdict(fit.Settings()), "workers": 2}
    (tmp_path / "mine" / "fitted.fit.json").write_text(json.dumps(record))
    acceptance([*common, "--profile", str(profile), "--out", str(tmp_path / "mine.json")])
    mine = json.loads((tmp_path / "mine.json").read_text())
    assert mine["profile"] == "fitted.yaml" and mine["fit"]["seconds"] == 123.0
    assert [b["met"] for b in mine["bars"] if "within an hour on 2 cores (123 s)" in b["text"]] == [True]
    record["settings"]["people_teaching"] = fit.Settings().people_teaching + 3  # a bigger fit: not the default's time
    (tmp_path / "mine" / "fitted.fit.json").write_text(json.dumps(record))
    acceptance([*common, "--profile", str(profile), "--out", str(tmp_path / "bigger.json")])
    bigger = json.loads((tmp_path / "bigger.json").read_text())
    hour = [b for b in bigger["bars"] if "within an hour" in b["text"]]
    assert len(hour) == 1 and not hour[0]["met"]
    assert f"people_teaching={fit.Settings().people_teaching + 3}; 123 s" in hour[0]["text"]


def test_the_fit_draws_a_group_of_simulated_people_stratified_over_each_range() -> None:
    from analysis.calibration import draws

    people = range(1, 9)
    variation = {"reaction_delay": [1, 8], "error_probability": [0.0, 0.4]}
    state = draws.stratified_teachers({"reaction_delay": 3}, variation, 0, people)
    action = draws.stratified_teachers({"dead_band_scale": 2.0}, {"reaction_delay": [0, 7]}, 0, people)
    delays = sorted(state[p].reaction_delay for p in people)
    assert delays == list(range(1, 9))  # eight people over eight integers: each exactly once
    errors = np.array([state[p].error_probability for p in people])
    assert sorted(np.floor(errors / 0.05).astype(int).tolist()) == list(range(8))  # one per stratum of 0.05
    assert all(action[p].reaction_delay == state[p].reaction_delay - 1 for p in people)  # same quantile in both
    assert all(action[p].dead_band_scale == 2.0 for p in people)  # not varied: the teacher's
    again = draws.stratified_teachers({"reaction_delay": 3}, variation, 0, people)
    assert again == state  # a function of the seed and the group
    other = draws.stratified_teachers({"reaction_delay": 3}, variation, 1, people)
    assert [other[p].reaction_delay for p in people] != [state[p].reaction_delay for p in people]
    many = np.array([q for seed in range(400) for q in draws.quantiles(seed, range(1, 4), "x").values()])
    assert abs(many.mean() - 0.5) < 0.02 and abs((many < 0.25).mean() - 0.25) < 0.03  # each person uniform
