"""Forward dynamics: exploration, FDM training, and the indirect inverse dynamics of TIPS.

The FDM (`tips.models.ForwardModel`) predicts the normalised change of state from [s, a], with a
one-hot a for discrete actions; its normaliser is fitted once on the exploration data and then
kept, so later updates refine one fixed parametrisation.

Indirect inverse dynamics (section 3.2): for N_a candidate actions (every action when discrete)
predict s' = f(s, a), and choose the candidate whose features phi(s') are closest to the desired
features phi(s) + h * e. Costs within ``tie_tolerance * e`` of the best are ties; a tie goes to
the candidate with the least predicted change of the full state, measured in units of the
exploration data's standard deviation per dimension.

A task may model only part of the state (``Task.fdm_state``, e.g. robot fishing's joint angles and
velocities, "a forward dynamics model in the joint-angle space", section 4.2.2): the FDM then maps
[those dimensions, a] to their change, and predicts the other dimensions unchanged.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from tips.buffers import ArrayBuffer
from tips.models import ForwardModel, seeded
from tips.tasks import Task
from tips.training import AdamStep, adam, train_mse


def inverse_dynamics(
    obs: torch.Tensor,
    predicted: torch.Tensor,
    h: np.ndarray,
    feature_fn: Callable[[torch.Tensor], torch.Tensor],
    error_constant: float,
    cost_norm: str = "l2",
    tie_tolerance: float = 0.01,
    state_scale: torch.Tensor | None = None,
) -> int:
    """Index of the chosen candidate, given the predicted next state of each candidate.

    ``obs`` is the current state (obs_dim,), ``predicted`` the candidates' next states
    (N, obs_dim), ``h`` the signs per feature. A zero ``h`` asks the features to stay put.
    """
    phi_des = feature_fn(obs) + torch.as_tensor(h, dtype=torch.float32) * error_constant
    diff = feature_fn(predicted) - phi_des
    cost = diff.abs().sum(-1) if cost_norm == "l1" else diff.norm(dim=-1)
    ties = cost <= cost.min() + tie_tolerance * error_constant
    change = predicted - obs
    if state_scale is not None:
        change = change / state_scale
    change = change.norm(dim=-1).masked_fill(~ties, float("inf"))
    return int(change.argmin())


def explore_once(task: Task, seed: int, env: gym.Env) -> dict[str, Any]:
    """The exploration phase (N_e samples, the first FDM fit) from ``seed`` alone, as a `Dynamics.state_dict`
    that exploring agents start from (``prepare(env, explored)``): one exploration shared by several of them."""
    rng_seed, fdm_seed = (int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(2))
    dynamics = Dynamics(task, fdm_seed, np.random.Generator(np.random.PCG64(rng_seed)))
    dynamics.explore(env)
    return dynamics.state_dict()


class Dynamics:
    """The FDM, its experience buffer E and optimiser, and action choice through it."""

    def __init__(self, task: Task, seed: int, rng: np.random.Generator) -> None:
        self.task = task
        self.rng = rng
        enc_dim = task.action_dim  # discrete: one-hot width; continuous: dimensions
        self.dims = list(range(task.obs_dim)) if task.fdm_state is None else list(task.fdm_state)
        with seeded(seed):
            self.model = ForwardModel(len(self.dims), enc_dim, task.fdm_layers)
        self.optimiser = adam(self.model.parameters(), task.fdm_lr)
        self._adam = AdamStep(self.optimiser)
        self.experience = ArrayBuffer(
            {"obs": (task.obs_dim,), "action": task.action_shape, "next_obs": (task.obs_dim,)}
        )
        if task.discrete:
            self._all_actions = np.arange(task.action_dim)
        else:
            self.low, self.high = task.action_bounds()
        self.trained = False
        self._executed: tuple[np.ndarray, Any] | None = None  # (s, a) waiting for its s'

    # ---- data

    def encode(self, actions: np.ndarray) -> torch.Tensor:
        """Actions as FDM inputs: one-hot for discrete, as they are for continuous."""
        a = torch.as_tensor(np.asarray(actions), dtype=torch.float32)
        if self.task.discrete:
            return torch.nn.functional.one_hot(a.long(), self.task.action_dim).float()
        return a.reshape(-1, self.task.action_dim)

    def add(self, obs: np.ndarray, action: Any, next_obs: np.ndarray) -> None:
        self.experience.append(obs=obs, action=action, next_obs=next_obs)

    def executed(self, obs: np.ndarray, action: Any) -> None:
        """The action an agent just took in ``obs``; its outcome arrives with `observe`."""
        self._executed = (np.asarray(obs, dtype=np.float32), action)

    def observe(self, next_obs: np.ndarray) -> None:
        """The outcome of the executed action: (s, a, s') goes into E."""
        if self._executed is not None:
            self.add(*self._executed, next_obs)
            self._executed = None

    def random_action(self) -> np.ndarray | int:
        if self.task.discrete:
            return int(self.rng.integers(self.task.action_dim))
        return self.rng.uniform(self.low, self.high).astype(np.float32)

    def explore(self, env: gym.Env) -> None:
        """Fill E with ``task.n_explore`` transitions of the exploration policy, then fit the FDM.

        uniform: a new random action every step; held: each random action held
        ``exploration_hold`` steps; sparse: a random action every ``exploration_hold``-th step,
        zero otherwise. With ``exploration_reset`` > 0 the env is also reset every that many steps.
        """
        task = self.task
        obs, _ = env.reset(seed=int(self.rng.integers(2**31)))
        action = self.random_action()
        since_reset = 0
        for i in range(task.n_explore):
            k = task.exploration_hold
            if task.exploration == "uniform" or i % k == 0:
                action = self.random_action()
            elif task.exploration == "sparse":
                action = np.zeros(task.action_dim, dtype=np.float32)
            next_obs, _, terminated, truncated, _ = env.step(action)
            self.add(obs, action, next_obs)
            obs = next_obs
            since_reset += 1
            if terminated or truncated or (task.exploration_reset and since_reset >= task.exploration_reset):
                obs, _ = env.reset(seed=int(self.rng.integers(2**31)))
                since_reset = 0
        self.fit_initial()

    # ---- training

    def fit_initial(self) -> None:
        """Fit the normaliser on E, then ``fdm_epochs`` passes of batch steps over E."""
        data = self.experience.all()
        obs = torch.as_tensor(data["obs"])[:, self.dims]
        inputs = torch.cat([obs, self.encode(data["action"])], dim=-1)
        self.model.fit_normaliser(inputs, torch.as_tensor(data["next_obs"])[:, self.dims] - obs)
        steps = self.task.fdm_epochs * -(-len(self.experience) // self.task.fdm_batch)
        self.train_steps(steps)
        self.trained = True

    def train_steps(self, steps: int) -> float:
        """``steps`` Adam steps on batches drawn from E with replacement; returns the last loss."""
        if steps <= 0:
            return float("nan")
        # E as the network's inputs and targets once, each batch indexed from them: the rows a per-batch
        # conversion and scaling would give, without their cost per step
        data = self.experience.all()
        obs = torch.as_tensor(data["obs"])[:, self.dims]
        inputs = self.model.scaled_inputs(torch.cat([obs, self.encode(data["action"])], dim=-1))
        targets = self.model.scaled_deltas(torch.as_tensor(data["next_obs"])[:, self.dims] - obs)
        size, batch, draw = len(obs), self.task.fdm_batch, self.rng.integers
        batches = (torch.from_numpy(draw(0, size, size=batch)) for _ in range(steps))
        return float(train_mse(self.model.net, self._adam, inputs, targets, batches))

    def end_episode(self) -> None:
        """Algorithm 3's per-episode FDM update from E (unless the task freezes the model)."""
        self._executed = None
        if self.task.update_fdm_every_episode and self.trained:
            self.train_steps(self.task.fdm_updates_per_episode)

    # ---- prediction and action choice

    @torch.no_grad()
    def predict(self, obs: np.ndarray, actions: np.ndarray) -> torch.Tensor:
        """Predicted next states of one state under many actions."""
        enc = self.encode(actions)
        s = torch.as_tensor(np.asarray(obs), dtype=torch.float32).expand(len(enc), -1)
        if self.task.fdm_state is None:
            return self.model.predict(s, torch.cat([s, enc], dim=-1))
        part = s[:, self.dims]
        out = s.clone()
        out[:, self.dims] = self.model.predict(part, torch.cat([part, enc], dim=-1))
        return out

    def candidates(self) -> np.ndarray:
        """Every action (discrete) or N_a uniform samples within the action bounds."""
        if self.task.discrete:
            return self._all_actions
        n = self.task.n_action_samples
        return self.rng.uniform(self.low, self.high, size=(n, self.task.action_dim)).astype(np.float32)

    @torch.no_grad()
    def choose_action(self, obs: np.ndarray, h: np.ndarray) -> np.ndarray | int:
        """The action that best realises the feature change ``h`` from ``obs``."""
        cands = self.candidates()
        predicted = self.predict(obs, cands)
        i = inverse_dynamics(
            torch.as_tensor(np.asarray(obs), dtype=torch.float32),
            predicted,
            h,
            self.task.feature_fn,
            self.task.error_constant,
            self.task.cost_norm,
            self.task.tie_tolerance,
            self.state_scale(),
        )
        return int(cands[i]) if self.task.discrete else cands[i].copy()

    def state_scale(self) -> torch.Tensor:
        """Per state dimension, the exploration data's spread (1 where the FDM models nothing)."""
        n = len(self.dims)
        if self.task.fdm_state is None:
            return self.model.in_std[:n]
        scale = torch.ones(self.task.obs_dim)
        scale[self.dims] = self.model.in_std[:n]
        return scale

    # ---- checkpoints

    def state_dict(self) -> dict[str, Any]:
        return {"model": self.model.state_dict(), "optimiser": self.optimiser.state_dict(),
                "experience": self.experience.state_dict(), "trained": self.trained, "executed": self._executed}

    def prepare(self, env: gym.Env, explored: dict[str, Any] | None = None) -> None:
        """The exploration phase (`explore`), or continue from a shared one (`explore_once`) instead: a deep
        copy of ``explored``, so its sharers stay apart."""
        if explored is None:
            self.explore(env)
        else:
            self.load_state_dict(copy.deepcopy(explored))

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.model.load_state_dict(state["model"])
        self.optimiser.load_state_dict(state["optimiser"])
        self.experience.load_state_dict(state["experience"])
        self.trained = bool(state["trained"])
        self._executed = state.get("executed")  # absent in checkpoints written before it lived here
