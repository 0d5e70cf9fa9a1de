"""The simulation-based fit: Optuna studies per task, space and method, then the NASA-TLX model.

Stages, per task of the people's store:

1. perception (per feedback space): `space.PERCEPTION` and their spread, on ``teleop_return`` and
   ``teleop_agreement`` and, in action space and CartPole's state space, its ``teleop_lag`` (where the
   people's steps were recorded: `agreement`) of the space's teleoperation condition (short teleoperation
   runs, ``perception_teleop_episodes``, no teaching): a cheap first estimate, where stage 2 starts;
2. teaching (per method, jointly with the perception of the method's space): `space.PERCEPTION`,
   `space.teaching_params` and one spread, on the space's teleoperation targets and the method's
   ``episodes``, ``feedback_first`` and ``feedback_run``; every simulated person teleoperates and
   teaches with the same drawn parameters, so their teleoperation constrains how they teach (fixing
   the perception first would leave the teaching parameters able only to lower the feedback a
   person's perception allows). Two starts are enqueued: the perception fit with `space.TEACHING_START`,
   and the same with the stop rule the people's episode counts give (`space.stop_rule_start`); where
   every person taught to the cap, the stop rule is instead fixed there (`space.stop_rule_fixed`: the
   only rule with no spread between people) and the rest searched with one start. With
   ``perception_held_trials``, the study's first trials hold the perception parameters and their spread
   at the perception study's choice and search the teaching parameters alone (`held_perception`). With
   ``correction_band``, it also searches how large an error a person corrects, relative to the dead band
   they steer by (`TeacherParams.correction_band_scale`): the band itself stays shared. Runs
   are whole (to the teacher's own stop or the people's cap) on both sides unless ``horizon`` cuts
   them (a cut run cannot show how long people teach);
3. how many teleoperation episodes people do: the people's mean and spread directly (no simulation:
   `teleop_counts`). Stage 2 and the check simulation already draw them so (``teleop_episodes`` None):
   a set's mean return and agreement then average over as many episodes as a person's did, so that
   they are like the people's - state-space teleoperation improves over its episodes as its model of
   the dynamics learns, and over 3 episodes each the episodes' own noise would widen the spread
   between simulated people, which the fit would make up for by narrowing the people's spread;
4. the NASA-TLX response model (per task): bounded least squares of the people's mean rating per
   condition and subscale on the simulated experiences (feedback rate, returns seen, failures seen,
   episodes, minutes) of a check simulation of the fitted teachers, with no per-method or per-space
   constant; the between-person and answer noise from the people's residuals.

Every group of simulated people (a trial's, the selection's below, the check simulation's) draws the
profile's variation stratified over the group (`draws`: each person uniform over each range, the group
covering it), so that a few people stand for the spread between people with less luck; the check
simulation's people are other than the trials' (another seed for their draws and their simulator).

A study's best trial on a few simulated people is partly its luckiest, so its best few trials (3, a
`Settings` field) are simulated again with other simulated people (6, or as many as a trial's where
those are more), and the best of them there is chosen; its loss there is the study's loss (with none
to judge again: the best trial as it stands).

Each study runs ``budget`` trials, and a cheap one (a trial at most 1/``cheap_ratio`` of the fit's dearest,
by `TRIAL_SECONDS`) ``cheap_factor`` times as many, a quarter of them random draws before TPE models the
losses (`study_trials`, `startup_trials`): at the default budget CartPole's and LunarLander's action-space
perception and CartPole's D-COACH teaching, whose 48 trials took 7-58 s in a fit whose dearest study took
31 minutes; with 48 trials and 6 random ones, CartPole's action-space perception settled in the worse of
two valleys (`benchmarks/perception_reach`). At 48 trials a fit of the 2020 store took 3815 s on 2 workers
of 2 cores, over the hour; at 42, 3154 s, and 6 more trials left its acceptance as it was (README).

Every Optuna study is seeded (TPE, multivariate) and sequential, so its result depends only on the
data, the seed and the budget; ``workers`` run different studies at once. The studies live in one
SQLite storage file: running again with the same file resumes each study where it stopped (a
resumed study's sampler is reseeded, so its later trials differ from an uninterrupted run's; a trial a
killed run left running is marked failed, and a start among them is enqueued again). A study
records what its objective was made of (targets, settings other than the budget, the fit's version);
a storage whose study was made of something else is refused, never mixed into.

The loss of a target is ``z_mean**2 + z_sd**2`` (`targets.compare`), summed over the study's targets. The
mean's distance is scaled by the larger of the people's sd and the sd the other tasks' people suggest for that
target (`targets.mean_scales`: a sd from 2-5 people may be tiny by chance); the sd is held against the
people's own.
The acceptance (`benchmarks/calibration.py`, the check table) uses the people's sd as it is.
"""

from __future__ import annotations

import json
import math
import os
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.calibration import agreement, draws, simulate, space, targets
from study.errors import UsageError
from study.executors import worker_start
from tips.seeding import stable_hash
from tips.tasks import Task, get_task
from tips.teachers.tlx import (
    DURATION_SUBSCALES,
    ERROR_SUBSCALES,
    FEEDBACK_SUBSCALES,
    PERFORMANCE_SUBSCALES,
    SUBSCALE_IDS,
    TIME_SUBSCALES,
    TIME_UNIT_MINUTES,
)

SPACE_OF_TELEOP = {"state": "teleop_state", "action": "teleop_action"}
OBJECTIVE_VERSION = 15  # 2: joint perception and teaching studies on whole runs; 3: a press's duration;
# 4: the stop rule's own spread, and teaching studies also start from the stop rule the people's episode counts give;
# 5: where every person taught to the cap, the stop rule is fixed there, not searched;
# 6: teleoperation's agreement with the perceived rule, on recorded steps, a target beside its return;
# 7: the error probability varies between people too;
# 8: simulated people teleoperate as many episodes as the people did (drawn as the profile draws them);
# 9: the lag of teleoperation's agreement, a target beside it; 10: that lag in action space only;
# 11: no agreement target in Reacher's state space; 12: the lag a target in CartPole's state space too, and each
# simulated person explores on their own (`simulate.TaskSimulator`); a group of simulated people draws the
# variation stratified (`draws`), and the check simulation's people are others than the trials';
# 13: CartPole's agreement and lag on the keyed steps only, as the 2020 recordings hold them (`agreement`);
# 14: D-COACH's teachers may press without taking in what the controls already do (`notices_controls`);
# 15: a mean's distance scaled by at least the sd the other tasks' people suggest for its target (`mean_scales`)
METHOD_SPACE = {"tips": "state", "dcoach": "action"}


@dataclass(frozen=True)
class Settings:
    """The size of the fit. ``budget``: Optuna trials per study (4 studies per task)."""

    budget: int = 42  # the 2020 store (5 people, 3 tasks) on 2 workers of 2 cores: 48 took 3815 s on a quiet day
    seed: int = 0
    people: int = 8  # simulated people per trial of a perception study, and of the check simulation
    people_teaching: int = 6  # simulated people per trial of a teaching study (twice 4 / 3: judged better, fit_noise)
    teleop_episodes: int | None = None  # per simulated person of a teaching study and the check (None: the people's)
    perception_teleop_episodes: int | None = 3  # per simulated person of a perception study (None: the people's)
    horizon: int | None = None  # teaching episodes per person and trial, people's runs cut there too (None: whole)
    workers: int = 1
    select: int = 3  # a study's best trials simulated again with ``select_people`` other people; the best then wins
    select_people: int = 6  # at least as many as a trial's people: a noisier judgement than the trials' would not help
    cheap_factor: int = 4  # trials of a cheap study (`study_trials`), in units of ``budget``
    cheap_ratio: float = 30.0  # a study is cheap where its trial costs at most 1/cheap_ratio of the fit's dearest
    perception_held_trials: int | None = 0  # a teaching study's first trials, its perception held at its start
    # (`run_study`; None: every trial; 12 and every trial were measured: README)
    correction_band: bool = False  # teaching studies also search `TeacherParams.correction_band_scale` (README)


@dataclass
class Job:
    """One Optuna study, as a worker runs it."""

    storage: str
    name: str
    stage: str  # "perception" or "teaching"
    task: str
    overrides: dict[str, Any]
    unit: str  # space (perception) or method (teaching)
    people: dict[str, tuple[float, float]]  # target -> (mean, sd)
    settings: Settings
    cap: int
    start: dict[str, Any] = field(default_factory=dict)  # the first trial's values (default: the stage's start)
    also: tuple[dict[str, Any], ...] = ()  # more trials enqueued after the first: changes to its values
    fixed: dict[str, Any] = field(default_factory=dict)  # teacher fields set, not searched (`space.stop_rule_fixed`)
    teleop: dict[str, Any] = field(default_factory=dict)  # the people's teleoperation episodes (`teleop_counts`)
    trials: int | None = None  # this study's trials (None: ``settings.budget``; `study_trials` sets it in a fit)
    scales: dict[str, float] = field(default_factory=dict)  # target -> its mean's scale (`targets.mean_scales`)

    @property
    def budget(self) -> int:
        return self.settings.budget if self.trials is None else self.trials


@dataclass
class StudyResult:
    name: str
    profile: dict[str, Any]
    loss: float
    trials: int
    seconds: float
    values: dict[str, float]
    params: dict[str, Any] = field(default_factory=dict)  # the chosen trial's values
    resumed: int = 0  # trials the storage held before this run (their time is not in ``seconds``)
    selected: int | None = None  # the chosen trial's number
    trial_loss: float | None = None  # its loss on the fit's own people (``loss``: on the selection's, if any)


def loss_of(people: dict[str, tuple[float, float]], sim: pd.DataFrame, scales: dict[str, float] | None = None
            ) -> tuple[float, dict[str, float]]:
    """The fit's loss of simulated per-set values ``sim`` against the people's (mean, sd) per target, and
    its part per target (``z_mean**2 + z_sd**2``, the mean's distance over ``scales`` where that is larger
    than the people's sd: `targets.mean_scales`; a target the simulation lacks costs 10)."""
    summary = targets.summarise(sim).set_index("target")
    total, parts = 0.0, {}
    for target, (mean, sd) in people.items():
        if target in summary.index:
            row = summary.loc[target]
            c = targets.compare(target, mean, sd, float(row["mean"]), float(row["sd"]), (scales or {}).get(target, 0.0))
        else:
            c = targets.Comparison(10.0, 0.0)
        parts[target] = c.loss
        total += c.loss
    return total, parts


def teaching_episodes(settings: Settings, cap: int) -> int:
    """Episodes a simulated person may teach in the fit: the people's cap, or the horizon below it."""
    return cap if settings.horizon is None else min(settings.horizon, cap)


def fit_people(job: Job) -> range:
    """The simulated people of every trial of ``job``'s study."""
    s = job.settings
    return range(1, (s.people if job.stage == "perception" else s.people_teaching) + 1)


def selection_people(job: Job) -> range:
    """The simulated people the best trials are simulated again with: others than the trials'."""
    trial = fit_people(job)
    return range(trial.stop, trial.stop + max(job.settings.select_people, len(trial)))


def simulate_people(job: Job, sim: simulate.TaskSimulator, profile: dict[str, Any], people: range) -> pd.DataFrame:
    """``people`` simulated with ``profile`` as a trial of ``job``'s study simulates them: their per-set
    target values (`targets.per_set`, teleoperation agreement included where ``job`` has that target)."""
    s = job.settings
    rows: list[dict[str, Any]] = []
    teleop = SPACE_OF_TELEOP[job.unit if job.stage == "perception" else METHOD_SPACE[job.unit]]
    steps: list[pd.DataFrame] | None = [] if f"teleop_agreement/{teleop}" in job.people else None
    n = teleop_episodes(job)
    # None: as the fitted profile will have it, the teacher stops teleoperating at this person's drawn count
    profile = with_teleop_counts(profile, job.teleop) if n is None else profile
    teachers = draws.stratified_teachers(profile["teacher"], profile["variation"], s.seed, people)
    for person in people:
        params = teachers[person]
        rows += sim.run(teleop, params, person, job.cap if n is None else n, stop=n is None, steps=steps)
        if job.stage == "teaching":
            rows += sim.run(job.unit, params, person, teaching_episodes(s, job.cap))
    values = targets.per_set(simulate.frame(rows))
    if steps:
        values = pd.concat([values, agreement.values(pd.concat(steps, ignore_index=True), {sim.task.name: sim.task})],
                           ignore_index=True)
    return values


def with_teleop_counts(profile: dict[str, Any], counts: dict[str, Any]) -> dict[str, Any]:
    """``profile`` whose teacher stops teleoperating after the people's episode count (`teleop_counts`),
    drawn per person from its range where the people's counts differ; ``profile`` itself for no counts."""
    if not counts:
        return profile
    teacher = {**profile["teacher"], "teleop_episodes": counts["teleop_episodes"]}
    variation = dict(profile["variation"])
    if counts["range"][0] != counts["range"][1]:
        variation["teleop_episodes"] = list(counts["range"])
    return {**profile, "teacher": teacher, "variation": variation}


def run_study(job: Job) -> StudyResult:
    """Run (or resume) one study to ``job.budget`` trials; the best profile and its loss. A study of more
    trials than ``settings.budget`` (a cheap one, `study_trials`) begins with a quarter of them drawn at
    random (seeded) rather than 6: its landscape may have more than one valley, and TPE's few first draws
    settle in the first it meets (CartPole's action-space teleoperation: `benchmarks/perception_reach`)."""
    import optuna
    import torch

    torch.set_num_threads(1)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    started = time.perf_counter()
    task = get_task(job.task, **job.overrides)
    sim = simulate.TaskSimulator(task, job.settings.seed)
    base = {"action_model": "perceived", **job.fixed}
    if job.stage == "perception":
        params, start = space.PERCEPTION, space.PERCEPTION_START
        varied = {"spread": space.PERCEPTION_VARIED}
    else:
        teaching = space.teaching_params(job.cap, job.unit, job.settings.correction_band)
        params = tuple(p for p in (*space.PERCEPTION, *teaching) if p.name not in job.fixed)
        stop_varied = tuple(f for f in space.STOP_VARIED if f not in job.fixed)
        varied = {"spread": (*space.PERCEPTION_VARIED, *space.TEACHING_VARIED),
                  **({"stop_spread": stop_varied} if stop_varied else {})}
        start = {**space.PERCEPTION_START, **space.TEACHING_START}
    searched = {p.name for p in params} | set(varied)
    start = {k: v for k, v in {**start, **job.start}.items() if k in searched}
    sampler = optuna.samplers.TPESampler(seed=job.settings.seed + stable_hash(job.name) % 100_000,
                                         multivariate=True, n_startup_trials=startup_trials(job))
    study = optuna.create_study(study_name=job.name, storage=open_storage(job.storage), sampler=sampler,
                                direction="minimize", load_if_exists=True)
    made_of = json.loads(json.dumps(objective_of(job)))  # as the storage gives it back
    if study.trials and study.user_attrs.get("objective") != made_of:
        had = study.user_attrs.get("objective")
        differ = (f"other {', '.join(k for k in sorted({*made_of, *had}) if had.get(k) != made_of.get(k))}" if had
                  else "an earlier version of the fit")
        raise UsageError(f"{job.storage.removeprefix('sqlite:///')}: its study {job.name!r} was fitted with "
                         f"{differ}; give --out another path (or remove that file) to fit afresh")
    for stale in study.trials:
        if stale.state == optuna.trial.TrialState.RUNNING:
            # a killed run's trial, never finished (`calibrate_store` lets one fit at a time write a storage):
            # marked failed, and a start it was running is enqueued again
            study.tell(stale.number, state=optuna.trial.TrialState.FAIL)
            if "fixed_params" in stale.system_attrs:
                study.enqueue_trial(stale.system_attrs["fixed_params"])
    if not study.trials:
        study.set_user_attr("objective", made_of)
        for values in (start, *({**start, **change} for change in job.also)):
            study.enqueue_trial(_within_ranges(params, values))

    def profile_for(values: dict[str, Any]) -> dict[str, Any]:
        mine = space.profile_of(values, params, varied)
        mine["teacher"] = {**base, **mine["teacher"]}
        return mine

    def objective(trial: Any) -> float:
        values = {p.name: p.suggest(trial) for p in params}
        for spread in varied:
            values[spread] = space.SPREADS[spread].suggest(trial)
        loss, parts = loss_of(job.people, simulate_people(job, sim, profile_for(values), fit_people(job)), job.scales)
        for target, part in parts.items():
            trial.set_user_attr(target, part)
        return loss

    def completed() -> int:
        return sum(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)

    done = completed()
    held = held_perception(job, params, start)
    if held and completed() < held_trials(job):
        with warnings.catch_warnings():  # experimental since optuna 2.4, unchanged since; tested here
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            study.sampler = optuna.samplers.PartialFixedSampler(held, sampler)
        study.optimize(objective, n_trials=held_trials(job) - completed())
        study.sampler = sampler
    if completed() < job.budget:
        study.optimize(objective, n_trials=job.budget - completed())
    complete = sorted((t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE),
                      key=lambda t: (float(t.value), t.number))
    best, loss, parts = complete[0], float(complete[0].value), dict(complete[0].user_attrs)
    if job.settings.select > 0 and job.settings.select_people > 0:
        # the best of many trials on few simulated people is partly the luckiest: the best few are
        # judged again on others, and the best of them there is chosen (and its loss there reported)
        finalists = complete[:job.settings.select]
        judged = {t.number: _judge_again(job, study, sim, t, profile_for(dict(t.params))) for t in finalists}
        best = min(finalists, key=lambda t: judged[t.number][0])
        loss, parts = judged[best.number]
    sim.close()
    return StudyResult(job.name, profile_for(dict(best.params)), loss, len(complete),
                       time.perf_counter() - started, {k: float(v) for k, v in parts.items()},
                       dict(best.params), done, best.number, float(best.value))


def held_perception(job: Job, params: tuple[space.Param, ...], start: dict[str, Any]) -> dict[str, Any]:
    """What a teaching study's first ``perception_held_trials`` trials hold at ``start`` (the perception
    study's choice): the perception parameters and their spread, so that those trials search the teaching
    parameters alone and TPE's later, joint trials begin near a teacher whose feedback fits. Empty for a
    perception study or none held."""
    if held_trials(job) == 0:
        return {}
    names = [p.name for p in space.PERCEPTION] + ["spread"]
    return _within_ranges(params, {k: start[k] for k in names if k in start and _param(params, k)})


def held_trials(job: Job) -> int:
    """How many of ``job``'s trials hold the perception at its start: ``perception_held_trials`` of a
    teaching study's (None: all of them), none of a perception study's."""
    held = job.settings.perception_held_trials
    if job.stage != "teaching":
        return 0
    return job.budget if held is None else min(max(held, 0), job.budget)


def startup_trials(job: Job) -> int:
    """Random trials before TPE models the losses: 6, or a quarter of a cheap study's (`run_study`)."""
    if job.budget > job.settings.budget:
        return max(6, job.budget // 4)
    return min(6, job.budget)


def _judge_again(job: Job, study: Any, sim: simulate.TaskSimulator, trial: Any, profile: dict[str, Any]
                 ) -> tuple[float, dict[str, float]]:
    """``trial``'s loss and its parts on the selection's people; kept in ``study``, so that a resumed fit
    does not simulate it again."""
    key = f"selection/{len(selection_people(job))}/{trial.number}"
    if key not in study.user_attrs:
        loss, parts = loss_of(job.people, simulate_people(job, sim, profile, selection_people(job)), job.scales)
        study.set_user_attr(key, {"loss": loss, "parts": parts})
    judged = study.user_attrs[key]
    return float(judged["loss"]), {k: float(v) for k, v in judged["parts"].items()}


def teleop_episodes(job: Job) -> int | None:
    """Teleoperation episodes of each simulated person in ``job``'s study (None: the people's, drawn)."""
    s = job.settings
    return s.perception_teleop_episodes if job.stage == "perception" else s.teleop_episodes


def objective_of(job: Job) -> dict[str, Any]:
    """What a study's losses depend on, apart from the budget: resuming is only sound when it is equal."""
    s = job.settings
    return {"version": OBJECTIVE_VERSION, "stage": job.stage, "task": job.task, "overrides": job.overrides,
            "unit": job.unit, "cap": job.cap, "also": [dict(sorted(a.items())) for a in job.also],
            "fixed": dict(sorted(job.fixed.items())),
            "seed": s.seed, "people": s.people,
            "people_teaching": s.people_teaching, "horizon": s.horizon, "teleop_episodes": teleop_episodes(job),
            "teleop": job.teleop if teleop_episodes(job) is None else {},
            **({"perception_held_trials": "all" if s.perception_held_trials is None else s.perception_held_trials}
               if held_trials(job) > 0 else {}),
            **({"correction_band": True} if job.stage == "teaching" and s.correction_band else {}),
            "targets": {k: [round(float(v), 12) for v in ms] for k, ms in sorted(job.people.items())},
            "scales": {k: round(float(v), 12) for k, v in sorted(job.scales.items())}}


def open_storage(url: str) -> Any:
    """Optuna's SQLite storage; writers of other processes are waited for (up to a minute)."""
    import optuna

    return optuna.storages.RDBStorage(url, engine_kwargs={"connect_args": {"timeout": 60}})


def _param(params: tuple[space.Param, ...], name: str) -> space.Param | None:
    for p in (*params, *space.SPREADS.values()):
        if p.name == name:
            return p
    return None


def _within_ranges(params: tuple[space.Param, ...], values: dict[str, Any]) -> dict[str, Any]:
    """``values`` with each searched parameter's (and spread's) value clipped to its search range."""
    return {k: min(max(v, p.low), p.high) if (p := _param(params, k)) else v for k, v in values.items()}


def _teleop_targets(condition: str) -> tuple[str, str, str]:
    """A teleoperation condition's fit targets: its return, its keys' agreement with the perceived rule and
    the lag of that agreement."""
    return f"teleop_return/{condition}", f"teleop_agreement/{condition}", f"teleop_lag/{condition}"


def _people_targets(values: pd.DataFrame, task: str, wanted: Callable[[str], bool]) -> dict[str, tuple[float, float]]:
    summary = targets.summarise(values[values["task"] == task])
    return {r.target: (float(r.mean), float(r.sd)) for r in summary.itertuples() if wanted(r.target)}


def _scales(values: pd.DataFrame, task: str, people: dict[str, tuple[float, float]]) -> dict[str, float]:
    """The mean's scale of each of ``people``'s targets, over the tasks of ``values`` (`targets.mean_scales`)."""
    scales = targets.mean_scales(targets.summarise(values), task)
    return {k: scales[k] for k in people if k in scales}


def perception_job(storage: str, task: str, space_name: str, values: pd.DataFrame, overrides: dict[str, Any],
                   counts: dict[str, Any], settings: Settings, cap: int) -> Job:
    """The perception study of ``task`` in a feedback space, on the people's teleoperation targets of that
    space in ``values`` (`targets.per_set` rows, agreement included); ``counts``: `teleop_counts`."""
    condition = SPACE_OF_TELEOP[space_name]
    people = _people_targets(values, task, lambda x: x in _teleop_targets(condition))
    return Job(storage, f"{task}/perception/{space_name}", "perception", task, overrides, space_name, people,
               settings, cap, teleop=counts, scales=_scales(values, task, people))


def teaching_job(storage: str, task: str, method: str, values: pd.DataFrame, overrides: dict[str, Any],
                 counts: dict[str, Any], fixed: dict[str, Any], start: dict[str, Any], settings: Settings,
                 cap: int) -> Job:
    """The teaching study of ``task`` and ``method``: the method's space's teleoperation targets and the
    method's episodes and feedback rates; ``fixed``: `space.stop_rule_fixed`; ``start``: the perception
    study's chosen values. Without a fixed stop rule, a second start takes it from the people's counts."""
    condition = SPACE_OF_TELEOP[METHOD_SPACE[method]]

    def wanted(target: str) -> bool:
        return target in _teleop_targets(condition) or (
            target.split("/")[0] in ("episodes", "feedback_first", "feedback_run") and target.endswith(f"/{method}"))

    also = () if fixed else tuple(a for a in [space.stop_rule_start(episode_counts(values, task, method), cap)] if a)
    people = _people_targets(values, task, wanted)
    return Job(storage, f"{task}/teaching/{method}", "teaching", task, overrides, method, people, settings, cap,
               start=start, also=also, fixed=fixed, teleop=counts, scales=_scales(values, task, people))


def judge(job: Job, profile: dict[str, Any], people: range, sim: simulate.TaskSimulator | None = None
          ) -> tuple[float, dict[str, float]]:
    """The loss of ``profile`` on ``job``'s targets and its parts, simulated with ``people`` (ids other than
    the fit's and the selection's give a judgement free of the search's luck); ``sim``: a simulator of
    ``job``'s task and seed to reuse (its prepared agents), else one of its own."""
    import torch

    torch.set_num_threads(1)
    own = None if sim is not None else simulate.TaskSimulator(get_task(job.task, **job.overrides), job.settings.seed)
    try:
        return loss_of(job.people, simulate_people(job, sim or own, profile, people), job.scales)
    finally:
        if own is not None:
            own.close()


def people_values(episodes: pd.DataFrame, steps: pd.DataFrame | None, tasks: dict[str, Task],
                  horizon: int | None = None) -> pd.DataFrame:
    """The people's per-set target values (`targets.per_set` of their episodes, cut at ``horizon``) with their
    teleoperation's agreement where their ``steps`` were recorded (`agreement.values`)."""
    return pd.concat([targets.per_set(_cut(episodes, horizon)), agreement.values(steps, tasks)], ignore_index=True)


def episode_counts(values: pd.DataFrame, task: str, method: str) -> list[float]:
    """The people's episodes taught with ``method`` on ``task``, one per set (`targets.per_set` values)."""
    return values[(values["task"] == task) & (values["target"] == f"episodes/{method}")]["value"].tolist()


def _cut(episodes: pd.DataFrame, horizon: int | None) -> pd.DataFrame:
    return episodes if horizon is None else episodes[episodes["episode"] <= horizon]


def teleop_counts(episodes: pd.DataFrame, task: str, condition: str, cap: int) -> dict[str, Any]:
    """``teleop_episodes`` and its variation from the people's counts: a uniform range with their mean and sd."""
    counts = episodes[(episodes["task"] == task) & (episodes["condition"] == condition)].groupby(
        "participant").size().astype(float)
    mean = float(counts.mean())
    sd = float(counts.std(ddof=1)) if len(counts) > 1 else 0.0
    lo = int(min(max(round(mean - math.sqrt(3) * sd), 1), cap))
    hi = int(min(max(round(mean + math.sqrt(3) * sd), 1), cap))
    return {"teleop_episodes": int(min(max(round(mean), 1), cap)), "range": [lo, hi]}


# ---------------------------------------------------------------------------- NASA-TLX


def experiences(rows: pd.DataFrame, step_ms: int, cap: int) -> pd.DataFrame:
    """Per condition the mean experience of its sets (the TLX model's drivers; NaN where the data lack
    it): f feedback rate, poor = 1 - returns seen, d = episodes / cap, q failures seen, m minutes / 10,
    and ``per_episode`` minutes / 10 of one episode."""
    out = []
    for (p, c), g in rows.groupby(["participant", "condition"]):
        lengths = g["length"].astype(float)
        minutes = float(lengths.sum()) * step_ms / 60_000.0 / TIME_UNIT_MINUTES if lengths.notna().all() else np.nan
        rate = float(np.clip(g["feedback_rate"].astype(float).mean(), 0, 1))
        out.append({"participant": p, "condition": c, "f": rate,
                    "poor": 1.0 - float(np.clip(g["normalised_return"].mean(), 0, 1)), "d": len(g) / cap,
                    "q": float(g["terminated"].astype(float).mean()) if g["terminated"].notna().all() else np.nan,
                    "m": minutes, "per_episode": minutes / len(g)})
    return pd.DataFrame(out).groupby("condition")[["f", "poor", "d", "q", "m", "per_episode"]].mean()


def people_experiences(people: pd.DataFrame, simulated: pd.DataFrame, cap: int) -> pd.DataFrame:
    """The people's mean experience per condition, with what their data lack (feedback rates of
    teleoperation, failures, episode lengths) taken from the simulated people of the fitted profile
    (minutes: the simulated minutes of one episode times the people's episodes)."""
    out = people.copy()
    sim = simulated.reindex(out.index)
    for col in ("f", "q"):
        out[col] = out[col].fillna(sim[col])
    out["m"] = out["m"].fillna(sim["per_episode"] * out["d"] * cap)
    return out


def fit_tlx(people_tlx: pd.DataFrame, means: pd.DataFrame) -> dict[str, Any]:
    """TLX model settings for one task: bounded least squares of people's mean ratings (0-1) per
    condition and subscale on the mean experience of that condition (`people_experiences`)."""
    from scipy.optimize import lsq_linear

    ratings = people_tlx[people_tlx["item"].isin(SUBSCALE_IDS)].assign(x=lambda f: f["value"] / 10.0)
    cell = ratings.groupby(["condition", "item"])["x"].mean()
    weights = ["feedback_weight", "performance_weight", "duration_weight", "error_weight", "time_weight"]
    drivers = {"feedback_weight": ("f", FEEDBACK_SUBSCALES), "performance_weight": ("poor", PERFORMANCE_SUBSCALES),
               "duration_weight": ("d", DURATION_SUBSCALES), "error_weight": ("q", ERROR_SUBSCALES),
               "time_weight": ("m", TIME_SUBSCALES)}
    rows, y = [], []
    for (condition, item), value in cell.items():
        if condition not in means.index:
            continue
        base = [1.0 if item == j else 0.0 for j in SUBSCALE_IDS]
        rows.append(base + [float(means.loc[condition, drivers[w][0]]) * (item in drivers[w][1]) for w in weights])
        y.append(float(value))
    if not rows:
        return {}
    fit = lsq_linear(np.array(rows), np.array(y), bounds=(0.0, 1.0))
    coef = fit.x
    resid = ratings.assign(fitted=[float(np.dot(_row(r.condition, r.item, means, drivers, weights), coef))
                                   if r.condition in means.index else np.nan for r in ratings.itertuples()])
    resid["r"] = resid["x"] - resid["fitted"]
    offsets = resid.groupby("participant")["r"].mean()
    participant_sd = float(offsets.std(ddof=1)) if len(offsets) > 1 else 0.0
    noise_sd = float((resid["r"] - resid["participant"].map(offsets)).std(ddof=1))
    return {"base": {j: round(float(coef[i]), 4) for i, j in enumerate(SUBSCALE_IDS)},
            **{w: round(float(coef[6 + i]), 4) for i, w in enumerate(weights)},
            "participant_sd": round(min(participant_sd, 1.0), 4), "noise_sd": round(min(noise_sd, 1.0), 4)}


def _row(condition: str, item: str, means: pd.DataFrame, drivers: dict[str, Any], weights: list[str]) -> list[float]:
    base = [1.0 if item == j else 0.0 for j in SUBSCALE_IDS]
    return base + [float(means.loc[condition, drivers[w][0]]) * (item in drivers[w][1]) for w in weights]


# ---------------------------------------------------------------------------- the whole fit


@dataclass
class Calibration:
    """What `calibrate` found: the profile file's content and the fit's record."""

    profile: dict[str, Any]
    studies: list[StudyResult]
    check: pd.DataFrame  # people vs the check simulation, per target (`targets.comparison_table`)
    seconds: float


def _pool_map(fn: Callable[[Job], StudyResult], jobs: list[Job], workers: int) -> list[StudyResult]:
    if workers <= 1 or len(jobs) <= 1:
        return [fn(j) for j in jobs]
    # the longest studies first, so that the pool ends together
    order = sorted(range(len(jobs)), key=lambda i: -trial_seconds(jobs[i]) * jobs[i].budget)
    with _pool(workers) as pool:
        futures = {i: pool.submit(fn, jobs[i]) for i in order}
        return [futures[i].result() for i in range(len(jobs))]


def _pool(workers: int) -> ProcessPoolExecutor:
    """Spawned workers that exit as soon as this process is gone (`study.executors.worker_start`): a killed
    fit leaves none behind to go on writing trials into its storage."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=worker_start,
                               initargs=(os.getpid(),))


# Seconds per trial of each study of a fit of the 2020 store at the default settings, 48 trials each, on 2
# workers of a 2-core machine (the record of a fit of 3410 s in all, two profiles before the shipped one: each
# study's seconds over its trials, the judging of its finalists included; later fits' studies ran 0.9-1.3 times
# as long, LunarLander's D-COACH 1.6 times in the shipped fit, whose teachers there give more feedback). They
# order the pool's studies and say which are cheap (`study_trials`), the same on any machine; a study not here
# is estimated.
TRIAL_SECONDS: dict[tuple[str, str, str], float] = {
    ("cartpole", "perception", "state"): 1.31, ("cartpole", "perception", "action"): 0.15,
    ("reacher", "perception", "state"): 6.67, ("reacher", "perception", "action"): 1.29,
    ("lunarlander", "perception", "state"): 3.35, ("lunarlander", "perception", "action"): 0.23,
    ("cartpole", "teaching", "tips"): 11.7, ("cartpole", "teaching", "dcoach"): 1.21,
    ("reacher", "teaching", "tips"): 38.6, ("reacher", "teaching", "dcoach"): 24.3,
    ("lunarlander", "teaching", "tips"): 37.3, ("lunarlander", "teaching", "dcoach"): 6.6,
}


def trial_seconds(job: Job) -> float:
    """A trial's expected seconds (`TRIAL_SECONDS`; else from its episodes, state space dearer: its simulated
    people learn a model of the dynamics as they go), for the default numbers of simulated people."""
    known = TRIAL_SECONDS.get((job.task, job.stage, job.unit))
    if known is not None:
        return known
    space_name = job.unit if job.stage == "perception" else METHOD_SPACE[job.unit]
    teleop = teleop_episodes(job) or job.teleop.get("teleop_episodes", 1)
    episodes = teleop + teaching_episodes(job.settings, job.cap) if job.stage == "teaching" else teleop
    return 0.05 * episodes * (8.0 if space_name == "state" else 1.0)


def study_trials(jobs: list[Job], dearest: float) -> list[Job]:
    """``jobs`` with their trials: ``budget``, and ``cheap_factor`` times it for a cheap study, one whose trial
    costs at most 1/``cheap_ratio`` of ``dearest`` (the fit's dearest trial, `trial_seconds`). The fit's time
    is its dearest studies'; a search of 7-15 parameters in 48 trials can stop short of what more trials
    find (CartPole's action space: `benchmarks/perception_reach`), and where a trial costs next to nothing
    the longer search costs next to nothing."""
    return [replace(j, trials=j.settings.budget * (j.settings.cheap_factor
                                                   if trial_seconds(j) * j.settings.cheap_ratio <= dearest else 1))
            for j in jobs]


def calibrate(episodes: pd.DataFrame, tlx: pd.DataFrame, tasks: dict[str, Task], overrides: dict[str, dict[str, Any]],
              cap: int, storage: Path, settings: Settings,
              on_stage: Callable[[str], None] | None = None, steps: pd.DataFrame | None = None) -> Calibration:
    """Fit every task in ``tasks`` to the people's ``episodes``, ``tlx`` and teleoperation ``steps`` (where
    recorded: their agreement with the perceived rule, `agreement`; see the module docstring)."""
    started = time.perf_counter()
    say = on_stage or (lambda _msg: None)
    url = f"sqlite:///{storage}"
    open_storage(url)  # its tables are made here, once, before any worker opens it
    cut = people_values(episodes, steps, tasks, settings.horizon)
    whole = targets.per_set(episodes)  # whether people taught to the cap is read off their whole runs
    fixed = {(t, m): space.stop_rule_fixed(episode_counts(whole, t, m), cap) for t in tasks for m in METHOD_SPACE}
    counts = {(t, sp): teleop_counts(episodes, t, SPACE_OF_TELEOP[sp], cap) for t in tasks for sp in SPACE_OF_TELEOP}
    jobs = [perception_job(url, t, sp, cut, overrides[t], counts[(t, sp)], settings, cap)
            for t in tasks for sp in ("state", "action")]

    def teaching_jobs(start: Callable[[str, str], dict[str, Any]]) -> list[Job]:
        return [teaching_job(url, t, m, cut, overrides[t], counts[(t, sp)], fixed[(t, m)], start(t, sp), settings,
                             cap) for t in tasks for m, sp in METHOD_SPACE.items()]

    dearest = max(trial_seconds(j) for j in [*jobs, *teaching_jobs(lambda _t, _sp: {})])
    jobs = study_trials(jobs, dearest)
    say(f"perception: {len(jobs)} studies of {_trial_counts(jobs)} trials")
    perception = {(j.task, j.unit): r for j, r in zip(jobs, _pool_map(run_study, jobs, settings.workers), strict=True)}
    jobs = study_trials(teaching_jobs(lambda t, sp: perception[(t, sp)].params), dearest)
    say(f"teaching: {len(jobs)} studies of {_trial_counts(jobs)} trials")
    teaching = {(j.task, METHOD_SPACE[j.unit]): r
                for j, r in zip(jobs, _pool_map(run_study, jobs, settings.workers), strict=True)}
    profile_tasks: dict[str, Any] = {}
    for t in tasks:
        profile_tasks[t] = {}
        for sp in ("state", "action"):
            profile_tasks[t][sp] = _clean(with_teleop_counts(teaching[(t, sp)].profile, counts[(t, sp)]))
    say("NASA-TLX model and the check simulation")
    check_rows, check_agreeing = _check_simulation(tasks, overrides, profile_tasks, settings, cap)
    for t, task in tasks.items():
        sim_exp = experiences(check_rows[check_rows["task"] == t], task.step_ms, cap)
        exp = people_experiences(experiences(episodes[episodes["task"] == t], task.step_ms, cap), sim_exp, cap)
        profile_tasks[t]["tlx"] = fit_tlx(tlx[tlx["task"] == t], exp)
    people = targets.summarise(cut)
    simulated = targets.summarise(pd.concat([targets.per_set(_cut(check_rows, settings.horizon)), check_agreeing],
                                            ignore_index=True))
    check = targets.comparison_table(people[~people["target"].str.startswith("tlx/")], simulated)
    studies = [*perception.values(), *teaching.values()]
    seconds = time.perf_counter() - started
    profile = {
        "calibration": {
            "optimiser": f"optuna {_optuna_version()} TPESampler (multivariate, seeded per study)",
            "settings": asdict(settings), "seconds": round(seconds, 1), "storage": storage.name,
            "loss": {r.name: round(r.loss, 4) for r in studies},
            "trials": {r.name: r.trials for r in studies},
            **({"resumed_trials": {r.name: r.resumed for r in studies}} if any(r.resumed for r in studies) else {}),
            "sets": {t: int(episodes[episodes["task"] == t]["participant"].nunique()) for t in tasks},
        },
        "tasks": profile_tasks,
    }
    return Calibration(profile, studies, check, seconds)


def _trial_counts(jobs: list[Job]) -> str:
    counts = sorted({j.budget for j in jobs})
    if len(counts) == 1:
        return str(counts[0])
    return " or ".join(str(c) for c in counts) + " (" + ", ".join(
        f"{j.name} {j.budget}" for j in jobs if j.budget != jobs[0].settings.budget) + ")"


def _check_simulation(tasks: dict[str, Task], overrides: dict[str, dict[str, Any]], profile_tasks: dict[str, Any],
                      settings: Settings, cap: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every condition of ``settings.people`` fitted simulated people per task, teaching whole runs (or to
    the horizon): their episodes, and their teleoperation's agreement (`agreement.values`)."""
    jobs = [(t, overrides[t], profile_tasks[t], settings, cap) for t in tasks]
    if settings.workers > 1 and len(jobs) > 1:
        with _pool(settings.workers) as pool:
            results = list(pool.map(_check_task, jobs))
    else:
        results = [_check_task(j) for j in jobs]
    return (pd.concat([r[0] for r in results], ignore_index=True),
            pd.concat([r[1] for r in results], ignore_index=True))


def _check_task(job: tuple[str, dict[str, Any], dict[str, Any], Settings, int]) -> tuple[pd.DataFrame, pd.DataFrame]:
    import torch

    torch.set_num_threads(1)
    name, over, prof, settings, cap = job
    sim = simulate.TaskSimulator(get_task(name, **over), settings.seed + 1)
    rows: list[dict[str, Any]] = []
    steps: list[pd.DataFrame] = []
    people = range(1, settings.people + 1)
    # other people than the trials': the simulator's seed and the draws' seed are both the fit's + 1
    teachers = {sp: draws.stratified_teachers(prof[sp]["teacher"], prof[sp]["variation"], settings.seed + 1, people)
                for sp in ("action", "state")}
    for person in people:
        for method, sp in (("teleop_action", "action"), ("teleop_state", "state"), ("dcoach", "action"),
                           ("tips", "state")):
            params = teachers[sp][person]
            teleop = method.startswith("teleop")
            if not teleop:
                rows += sim.run(method, params, person, teaching_episodes(settings, cap))
            else:  # the profile's drawn count stops the teacher, or a fixed count of settings
                n = settings.teleop_episodes
                rows += sim.run(method, params, person, cap if n is None else min(n, cap), stop=n is None,
                                steps=steps)
    sim.close()
    return simulate.frame(rows), agreement.values(pd.concat(steps, ignore_index=True), {name: sim.task})


def _clean(profile: dict[str, Any]) -> dict[str, Any]:
    def plain(v: Any) -> Any:
        if isinstance(v, float):
            return round(v, 4)
        if isinstance(v, list):
            return [plain(x) for x in v]
        return v

    return {"teacher": {k: plain(v) for k, v in profile["teacher"].items()},
            "variation": {k: plain(v) for k, v in profile["variation"].items()}}


def _optuna_version() -> str:
    import optuna

    return optuna.__version__


def default_workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))
