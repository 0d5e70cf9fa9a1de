"""How often teleoperation keys agree with what a person would see as wanted: a check on recorded steps.

A teleoperated step's executed action has a direction per action dimension; the perceived rule
(`tips.teachers.perceived.wanted_keys`, with the default teacher's look-ahead and dead bands, the same
for everyone) says which direction the state seen then wants. A set's agreement is the share of
(step, dimension) pairs where both have a direction and the two are the same, at the lag (0 to
`MAX_LAG` steps between the state and the action) where the set agrees best, so a reaction delay
does not count as disagreement; that lag is a target of its own (``teleop_lag``, in steps): a short
reaction and a long one with a better eye can agree alike, and only the lag tells them apart. The lag
is a target in action space, where a key is the action, and in CartPole's state space
(`LAG_TARGETS`). In state space the inverse dynamics model stands between the key and the action
and chooses when the action turns, so there the lag reads a person's trait only where it follows one
(`benchmarks/lag_recovery.py`, simulated people of a set trait, the rest a profile's teacher). Measured
on every step with the teachers fitted before this target, it followed the reaction delay in no state
space (slopes of lag on delay -0.13 to +0.16 in CartPole's and Reacher's; +0.59 to +1.00 in action
space), but how long a key stays down in CartPole's (+1.29 steps of lag per step of press; Reacher
+0.30, LunarLander +0.16, where the lag is the model's more than the person's): a press held for many
steps makes the model's push turn late. With CartPole's keys compared as recorded (below) and the
teachers fitted so, CartPole's state-space lag follows the delay (+0.93) and the press (+0.38). For the
same reason as the lag, Reacher's state-space agreement is no target
(`NOT_AGREEMENT_TARGETS`): there it hardly moves whatever the keys do (by 0.02-0.05 from no wrong key
to 40 % wrong keys; elsewhere by 0.10-0.60), so it measures the inverse dynamics model's torques, not
the person's keys; `per_set` still measures it. Lapses
(no key) and keys inside the dead band are not compared; wrong keys and keys the rule would not press
the other way are. The same function reads people's imported steps and simulated ones, so both are
measured alike whatever the rule gets wrong.

Compared dimensions: CartPole its push (the action is always a push: with no key the 2020 code,
like ours, pushed at random), Reacher both joints (no torque: no direction), LunarLander its side
engines only (its main engine is either fired or not, and teleoperation has no key to cut it).

Which steps are compared is the 2020 recordings' (`KEYED_RECORDINGS`): its CartPole teleoperation kept
only the steps with a key held, in both spaces, as one record per run (the recordings hold 5-66 % of the
steps their episodes' returns count, which in CartPole are the steps; Reacher's and LunarLander's hold
every step). So in CartPole only the keyed steps are compared, as one record per set in their order, on
people and on simulated steps alike wherever the keys are known (a ``keyed`` column, or ``feedback_*``
columns as a study's store has them; an imported 2020 record is keyed already): measured on every step,
the simulated state-space teleoperators of a profile fitted before this rule, who pressed rarely, agreed
0.89 with the rule through the inverse dynamics model's own pushes between their keys, and 0.52 on their
keys alone (the people 0.88).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.calibration.targets import TELEOP_CONDITIONS
from tips.tasks import Task
from tips.teachers.params import TeacherParams
from tips.teachers.perceived import wanted_keys

MAX_LAG = 15  # steps: 0.3 s at 50 Hz
LAG_CONDITIONS = ("teleop_action",)  # where the lag is a target in every task: the keys are the actions
LAG_TARGETS = (("cartpole", "teleop_state"),)  # (task, condition): also there, where it reads the person
NOT_AGREEMENT_TARGETS = (("reacher", "teleop_state"),)  # (task, condition): agreement blind to wrong keys
COMPARED = {"cartpole": (0,), "reacher": (0, 1), "lunarlander": (1,)}
KEYED_RECORDINGS = ("cartpole",)  # tasks whose 2020 teleoperation recordings kept only the keyed steps
SIDE_ENGINE_OFF = 0.5  # |a1| at or below this fires no side engine (gymnasium's LunarLander)


def directions(task: str, actions: np.ndarray) -> np.ndarray:
    """Per step and compared dimension the executed action's direction (-1, 0, +1); ``actions`` steps x dims."""
    a = np.asarray(actions, dtype=np.float64)
    if task == "cartpole":
        return np.where(a[:, :1] > 0.5, 1, -1).astype(np.int8)
    if task == "reacher":
        return np.sign(np.where(np.abs(a[:, :2]) > 1e-9, a[:, :2], 0.0)).astype(np.int8)
    if task == "lunarlander":
        side = a[:, 1:2]
        return np.where(np.abs(side) > SIDE_ENGINE_OFF, np.sign(side), 0).astype(np.int8)
    raise ValueError(f"no teleoperation agreement for task {task!r}; tasks: {', '.join(COMPARED)}")


def wanted(task: Task, observations: np.ndarray) -> np.ndarray:
    """Per step and compared dimension the direction the perceived rule wants (0: nothing)."""
    params = TeacherParams()
    bands = np.asarray(params.dead_bands(task.name, "state", task.n_features), dtype=np.float64)
    look = params.look_ahead(task.name)
    dims = list(COMPARED[task.name])
    out = np.zeros((len(observations), len(dims)), dtype=np.int8)
    for i, obs in enumerate(observations):
        keys = wanted_keys(task, obs, look, bands, params, teleop=True)
        if keys is not None:
            out[i] = keys[dims]
    return out


def best_lag_agreement(want: np.ndarray, did: np.ndarray, runs: np.ndarray) -> tuple[float, int, int]:
    """(agreement, lag, pairs) at the lag in 0..`MAX_LAG` with the highest agreement; ``runs`` labels the
    contiguous stretches (episodes) a lag must not cross. NaN agreement where no pair is compared."""
    best = (float("nan"), 0, 0)
    for lag in range(min(MAX_LAG, len(runs) - 1) + 1):  # a lag past the record pairs nothing
        same_run = runs[lag:] == runs[:len(runs) - lag]
        w, d = want[:len(want) - lag][same_run], did[lag:][same_run]
        both = (w != 0) & (d != 0)
        pairs = int(both.sum())
        if pairs == 0:
            continue
        share = float((w[both] == d[both]).mean())
        if not share <= best[0]:  # the first lag, or a better one (NaN compares false)
            best = (share, lag, pairs)
    return best


def per_set(steps: pd.DataFrame, tasks: dict[str, Task]) -> pd.DataFrame:
    """One row per (task, ``teleop_agreement/<condition>``, participant) of the teleoperation ``steps``
    (columns participant, task, condition, episode, t, obs_*, action_*), with ``value``, ``lag``, ``pairs``."""
    rows = []
    teleop = steps[steps["condition"].isin(TELEOP_CONDITIONS) & steps["task"].isin(list(tasks))]
    for (task_name, participant, condition), g in teleop.groupby(["task", "participant", "condition"], sort=True):
        task = tasks[task_name]
        g = g.sort_values(["episode", "t"], na_position="first")
        runs = g["episode"].fillna(-1).to_numpy()
        keys = keyed(g)
        if task_name in KEYED_RECORDINGS and keys is not None:
            g, runs = g[keys], np.zeros(int(keys.sum()))  # as 2020 recorded it: the keyed steps, one record
        obs = g[[f"obs_{i}" for i in range(task.obs_dim)]].to_numpy(dtype=np.float64)
        actions = g[[c for c in g.columns if c.startswith("action_")]].to_numpy(dtype=np.float64)
        share, lag, pairs = best_lag_agreement(wanted(task, obs), directions(task_name, actions), runs)
        if pairs:
            rows.append((task_name, f"teleop_agreement/{condition}", int(participant), share, lag, pairs))
    return pd.DataFrame(rows, columns=["task", "target", "participant", "value", "lag", "pairs"])


def keyed(steps: pd.DataFrame) -> np.ndarray | None:
    """Per step whether a key was held: the ``keyed`` column, else any ``feedback_*`` value; None where
    the steps do not say (an imported 2020 record, which holds what it recorded)."""
    if "keyed" in steps.columns:
        return steps["keyed"].to_numpy(dtype=bool)
    feedback = [c for c in steps.columns if c.startswith("feedback_")]
    if not feedback:
        return None
    return np.isfinite(steps[feedback].to_numpy(dtype=np.float64)).any(axis=1)  # NaN: no key


def lag_is_target(task: str, condition: str) -> bool:
    """Whether the lag of ``task``'s ``condition`` is a fit target (`LAG_CONDITIONS`, `LAG_TARGETS`)."""
    return condition in LAG_CONDITIONS or (task, condition) in LAG_TARGETS


def values(steps: pd.DataFrame | None, tasks: dict[str, Task]) -> pd.DataFrame:
    """`per_set` as `targets.per_set` rows (task, target, participant, value): per set its agreement
    (``teleop_agreement/<condition>``) and, where the lag is a target (`lag_is_target`), the lag it was found
    at (``teleop_lag/<condition>``, steps); none without steps, none for the `NOT_AGREEMENT_TARGETS`."""
    columns = ["task", "target", "participant", "value"]
    if steps is None or steps.empty:
        return pd.DataFrame(columns=columns)
    sets = per_set(steps, {t: task for t, task in tasks.items() if t in COMPARED})
    excluded = {(task, f"teleop_agreement/{condition}") for task, condition in NOT_AGREEMENT_TARGETS}
    pairs = zip(sets["task"], sets["target"], strict=True)
    sets = sets.loc[np.array([pair not in excluded for pair in pairs], dtype=bool)]
    conditions = sets["target"].str.replace("teleop_agreement/", "", regex=False)
    lagged = sets.loc[np.array([lag_is_target(t, c) for t, c in zip(sets["task"], conditions, strict=True)],
                               dtype=bool)]
    lags = lagged.assign(target=lagged["target"].str.replace("teleop_agreement/", "teleop_lag/", regex=False),
                         value=lagged["lag"].astype(float))
    return pd.concat([sets[columns], lags[columns]], ignore_index=True)
