"""Teleoperation steps recorded by the 2020 code: into this platform's observations and actions, and
into episodes where the recording allows it.

A recording (``<Env>-v?.pkl``) is a dict of per-step lists: ``observations``, ``actions``,
``observations_next``; it has no episode boundaries and no rewards. `ENVIRONMENTS` maps the gym
environment it names to our task and converts each step: Reacher-v2 observed 11 numbers (the
fingertip-to-target vector had a z component, always 0), ours 10; CartPole's action was a one-hot
pair, ours the index; LunarLander's key actions were integers in {-1, 0, 1}.

`segment` finds the episode boundaries: a step whose next observation is a start state of the
task (inside the range of its reset observations, sampled from the environment) while the step
itself is not. The segments are accepted only if the recording has no gap (no change between recorded steps
larger than `STEP_FACTOR` times the largest one-step change of the task under random actions), none
is longer than the task's episode limit, and they fit the run's episodes: as many segments as
episodes, or (at least two) as many as the episodes above some return (a log that kept only the
episodes that passed a cut-off, as the 2020 code did). Otherwise the steps stay one recording of
the run (their episodes unknown).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from study.importers.legacy_logs import LayoutError
from tips.tasks import Task

RESET_SAMPLES = 200
RESET_MARGIN = 0.5  # of each dimension's reset range, beyond it on both sides
STEP_SAMPLES = (20, 100)  # random-action rollouts x steps that give the task's one-step changes
STEP_FACTOR = 3.0  # a change beyond this many times the largest sampled one is a gap in the recording


@dataclass(frozen=True)
class Environment:
    """How one recorded gym environment maps onto a task of ours."""

    task: str
    obs_dim: int
    convert_obs: Callable[[np.ndarray, str], np.ndarray]
    convert_actions: Callable[[np.ndarray, str], np.ndarray]


def _same(obs: np.ndarray, where: str) -> np.ndarray:
    return obs


def _drop_reacher_z(obs: np.ndarray, where: str) -> np.ndarray:
    z = obs[:, 10]
    if np.abs(z).max(initial=0.0) > 1e-6:
        raise LayoutError(f"{where}: Reacher observations with a non-zero 11th value (fingertip-target z, "
                          f"up to {np.abs(z).max():.3g}); expected 0 (a planar arm)")
    return obs[:, :10]


def _one_hot_index(actions: np.ndarray, where: str) -> np.ndarray:
    if actions.ndim != 2 or not np.all((actions == 0) | (actions == 1)) or not np.all(actions.sum(axis=1) == 1):
        raise LayoutError(f"{where}: CartPole actions are not one-hot pairs; expected rows like [0, 1]")
    return actions.argmax(axis=1).astype(np.float32)


def _continuous(dim: int) -> Callable[[np.ndarray, str], np.ndarray]:
    def convert(actions: np.ndarray, where: str) -> np.ndarray:
        if actions.ndim != 2 or actions.shape[1] != dim:
            raise LayoutError(f"{where}: actions of shape {actions.shape[1:]}; expected {dim} numbers per step")
        return actions.astype(np.float32)
    return convert


ENVIRONMENTS: dict[str, Environment] = {
    "CartPole": Environment("cartpole", 4, _same, _one_hot_index),
    "Reacher": Environment("reacher", 11, _drop_reacher_z, _continuous(2)),
    "LunarLanderContinuous": Environment("lunarlander", 8, _same, _continuous(2)),
}
RECORDING_NAME = re.compile(r"(?P<env>[A-Za-z]+)-v\d+\.pkl")


@dataclass
class Recording:
    """A run's recorded steps in our task's terms."""

    obs: np.ndarray  # (n, obs_dim) float32
    actions: np.ndarray  # (n,) discrete index or (n, action_dim), float32
    source: str


def read_recording(data: object, environment: Environment, where: str) -> Recording:
    """Check and convert an unpickled recording; LayoutError naming the file otherwise."""
    if not isinstance(data, dict):
        raise LayoutError(f"{where}: holds a {type(data).__name__}; expected a dict with observations and actions")
    missing = [k for k in ("observations", "actions") if k not in data]
    if missing:
        raise LayoutError(f"{where}: no {', '.join(missing)}; expected a dict with observations, actions, "
                          "observations_next")
    try:
        obs = np.asarray([np.asarray(o, dtype=np.float64).ravel() for o in data["observations"]], dtype=np.float64)
        actions = np.asarray([np.asarray(a, dtype=np.float64).ravel() for a in data["actions"]], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise LayoutError(f"{where}: observations or actions are not numeric arrays of one size ({exc})") from None
    if len(obs) != len(actions):
        raise LayoutError(f"{where}: {len(obs)} observations but {len(actions)} actions; expected one each per step")
    if len(obs) and (obs.ndim != 2 or obs.shape[1] != environment.obs_dim):
        raise LayoutError(f"{where}: observations of {obs.shape[1:]} numbers; expected {environment.obs_dim}")
    if not np.isfinite(obs).all() or not np.isfinite(actions).all():
        raise LayoutError(f"{where}: observations or actions that are not finite numbers")
    if not len(obs):
        return Recording(np.zeros((0, environment.obs_dim), np.float32), np.zeros((0,), np.float32), where)
    return Recording(environment.convert_obs(obs, where).astype(np.float32),
                     environment.convert_actions(actions, where), where)


_RESET_BOXES: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def _reset_box(task: Task) -> tuple[np.ndarray, np.ndarray]:
    """Per dimension the range of the task's start observations (seeded resets), widened by the margin."""
    key = repr(task)
    if key not in _RESET_BOXES:
        _RESET_BOXES[key] = _sample_reset_box(task)
    return _RESET_BOXES[key]


def _sample_reset_box(task: Task) -> tuple[np.ndarray, np.ndarray]:
    env = task.make_env()
    starts = np.array([env.reset(seed=i)[0] for i in range(RESET_SAMPLES)], dtype=np.float64)
    env.close()
    lo, hi = starts.min(axis=0), starts.max(axis=0)
    pad = RESET_MARGIN * (hi - lo) + 1e-6
    return lo - pad, hi + pad


_STEP_LIMITS: dict[str, np.ndarray] = {}


def _step_limit(task: Task) -> np.ndarray:
    """Per dimension the largest one-step change of the observation under random actions, times `STEP_FACTOR`."""
    key = repr(task)
    if key not in _STEP_LIMITS:
        env = task.make_env()
        env.action_space.seed(0)
        largest = np.zeros(env.observation_space.shape[0])
        for episode in range(STEP_SAMPLES[0]):
            obs, _ = env.reset(seed=10_000 + episode)
            for _ in range(STEP_SAMPLES[1]):
                nxt, _, terminated, truncated, _ = env.step(env.action_space.sample())
                largest = np.maximum(largest, np.abs(np.asarray(nxt, dtype=np.float64) - obs))
                obs = np.asarray(nxt, dtype=np.float64)
                if terminated or truncated:
                    break
        env.close()
        _STEP_LIMITS[key] = STEP_FACTOR * largest + 1e-6
    return _STEP_LIMITS[key]


@dataclass
class Segmentation:
    """Which episode of the run each segment of the recording is (None: not identifiable) and why."""

    episodes: list[int] | None  # run episode index (0-based) per segment
    bounds: list[tuple[int, int]]  # [start, end) step indices per segment
    note: str


def segment(recording: Recording, task: Task, returns: Sequence[float]) -> Segmentation:
    """Split the recording into the run's episodes (see the module docstring)."""
    obs = recording.obs.astype(np.float64)
    n = len(obs)
    if n == 0:
        return Segmentation([], [], "no recorded steps")
    lo, hi = _reset_box(task)
    at_start = np.all((obs >= lo) & (obs <= hi), axis=1)
    starts = [0] + [i + 1 for i in range(n - 1) if at_start[i + 1] and not at_start[i]]
    bounds = list(zip(starts, [*starts[1:], n], strict=True))
    s, e = len(bounds), len(returns)
    jumps = np.flatnonzero(np.any(np.abs(np.diff(obs, axis=0)) > _step_limit(task), axis=1)) + 1
    gaps = sorted(set(jumps.tolist()) - set(starts))
    if gaps:
        return Segmentation(None, bounds, f"{len(gaps)} change(s) between recorded steps larger than one step of the "
                                          f"task can make (first at step {gaps[0]}): the recording skips steps; "
                                          "episodes unknown")
    longest = max(b - a for a, b in bounds)
    if longest > task.max_steps:
        return Segmentation(None, bounds, f"{s} segment(s) by start states, one of {longest} steps (longer than an "
                                          f"episode, {task.max_steps}): the recording skips steps; episodes unknown")
    if s == e:
        return Segmentation(list(range(e)), bounds, f"{s} segments by start states, one per episode")
    order = np.argsort(-np.asarray(returns, dtype=float), kind="stable")
    if 2 <= s < e and returns[order[s - 1]] > returns[order[s]]:
        kept = sorted(int(i) for i in order[:s])
        return Segmentation(kept, bounds, f"{s} segments by start states for {e} episodes: the {s} with a return of "
                                          f"at least {returns[order[s - 1]]:g} (the next is {returns[order[s]]:g}), "
                                          "as a log that kept the episodes above a cut-off")
    return Segmentation(None, bounds, f"{s} segment(s) by start states do not fit the {e} episodes; episodes unknown")
