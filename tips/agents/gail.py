"""GAIL (GAIL*): generative adversarial imitation on stable-baselines3's PPO, with our own discriminator.

    D(s, a) = sigmoid(logit(s, a)): the probability that (s, a) is the expert's
    r(s, a) = -log(1 - D(s, a)) = softplus(logit)      ("gail", the default, as Ho & Ermon and OpenAI
                                                         baselines; always > 0: it also pays for staying alive)
              log D - log(1 - D) = logit               ("logit": no sign bias toward long or short episodes)
    repeat until the environment-step budget is spent:
        PPO collects one rollout (n_steps x n_envs steps) in task.make_env(), rewarded by r under the
        current D (a VecEnv wrapper replaces the environment's reward; the true one stays in
        info["env_reward"] and in the Monitor's episode returns)
        D: disc_steps Adam steps of binary cross-entropy, expert pairs (label 1) against pairs of
           that rollout (label 0), disc_batch of each per step
        PPO updates the policy on the rollout

The discriminator's inputs are the observation standardised by the expert data's statistics and
the action one-hot (discrete) or scaled to [-1, 1] by the task's action bounds (continuous); the
policy's continuous actions are clipped to the bounds first, as the environment executes them.
The `imitation` package is not used: it pins gymnasium 0.29 and stable-baselines3 2.2.
"""

from __future__ import annotations

import dataclasses
import random
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from torch import nn

from tips.agents.base import agent_seeds
from tips.models import mlp, seeded
from tips.tasks import Task
from tips.training import adam


@dataclass(frozen=True)
class GAILConfig:
    """PPO and discriminator settings, sized for budgets of a few thousand to a few 100k steps.

    PPO follows stable-baselines3's defaults except ``n_steps`` (1024: twice as many policy and
    discriminator rounds as 2048 for a small budget) and a smaller initial action noise
    (``log_std_init`` -0.5: std 0.6, where Reacher's actions are limited to +-0.5).
    """

    n_envs: int = 1
    n_steps: int = 1024  # environment steps per env per rollout; one discriminator round per rollout
    batch_size: int = 64  # PPO minibatch
    n_epochs: int = 10  # PPO passes over each rollout
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    net_arch: tuple[int, ...] = (64, 64)  # actor and critic, each
    log_std_init: float = -0.5  # continuous actions only
    disc_layers: tuple[int, ...] = (64, 64)
    disc_lr: float = 3e-4
    disc_batch: int = 128  # expert pairs and policy pairs, each, per discriminator step
    disc_steps: int = 16  # discriminator steps per rollout
    reward: str = "gail"  # "gail": -log(1 - D); "logit": log D - log(1 - D)

    def __post_init__(self) -> None:
        if self.reward not in ("gail", "logit"):
            raise ValueError(f"GAILConfig.reward = {self.reward!r}; allowed: gail, logit")

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


# --------------------------------------------------------------------------- the discriminator


class Discriminator(nn.Module):
    """logit(s, a) of "this pair is the expert's"; inputs normalised as the module docstring says."""

    def __init__(self, task: Task, hidden: tuple[int, ...], obs_mean: np.ndarray, obs_std: np.ndarray) -> None:
        super().__init__()
        self.discrete = task.discrete
        self.n_actions = task.action_dim
        self.net = mlp(task.obs_dim + task.action_dim, hidden, 1)
        self.register_buffer("obs_mean", torch.as_tensor(obs_mean, dtype=torch.float32))
        self.register_buffer("obs_std", torch.as_tensor(obs_std, dtype=torch.float32))
        if task.discrete:
            low = high = np.zeros(task.action_dim)
        else:
            low, high = task.action_bounds()
        self.register_buffer("act_low", torch.as_tensor(low, dtype=torch.float32))
        self.register_buffer("act_high", torch.as_tensor(high, dtype=torch.float32))

    def encode(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        x = (obs - self.obs_mean) / self.obs_std
        if self.discrete:
            a = nn.functional.one_hot(actions.reshape(-1).long(), self.n_actions).float()
        else:
            a = actions.reshape(len(obs), -1).float().clamp(self.act_low, self.act_high)
            a = 2 * (a - self.act_low) / (self.act_high - self.act_low) - 1
        return torch.cat([x, a], dim=-1)

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.net(self.encode(obs, actions)).squeeze(-1)

    @torch.no_grad()
    def reward(self, obs: np.ndarray, actions: np.ndarray, kind: str = "gail") -> np.ndarray:
        """The policy's reward for a batch of pairs: softplus(logit) = -log(1 - D), or the logit."""
        logit = self(torch.as_tensor(np.asarray(obs, dtype=np.float32)), torch.as_tensor(np.asarray(actions)))
        r = nn.functional.softplus(logit) if kind == "gail" else logit
        return r.numpy().astype(np.float32)

    @torch.no_grad()
    def probability(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """D(s, a) for a batch of pairs."""
        logit = self(torch.as_tensor(np.asarray(obs, dtype=np.float32)), torch.as_tensor(np.asarray(actions)))
        return torch.sigmoid(logit).numpy()


class DiscriminatorTrainer:
    """The discriminator, its Adam optimiser and the expert data it samples batches from."""

    def __init__(self, task: Task, expert_obs: np.ndarray, expert_actions: np.ndarray, config: GAILConfig,
                 seed: int) -> None:
        init_seed, batch_seed = agent_seeds(seed, 2)
        self.config = config
        self.rng = np.random.Generator(np.random.PCG64(batch_seed))
        self.expert_obs = torch.as_tensor(np.asarray(expert_obs, dtype=np.float32).reshape(-1, task.obs_dim))
        shape = (-1,) if task.discrete else (-1, task.action_dim)
        self.expert_actions = torch.as_tensor(np.asarray(expert_actions, dtype=np.float32).reshape(shape))
        mean = self.expert_obs.mean(0).numpy()
        std = (self.expert_obs.std(0).nan_to_num(1.0).clamp_min(1e-3).numpy() if len(self.expert_obs) > 1
               else np.ones(task.obs_dim, dtype=np.float32))
        with seeded(init_seed):
            self.net = Discriminator(task, config.disc_layers, mean, std)
        self.optimiser = adam(self.net.parameters(), config.disc_lr)

    def update(self, policy_obs: np.ndarray, policy_actions: np.ndarray, steps: int | None = None) -> dict[str, float]:
        """``steps`` BCE steps on expert vs policy batches; loss and accuracies of the last step."""
        p_obs = torch.as_tensor(np.asarray(policy_obs, dtype=np.float32))
        p_act = torch.as_tensor(np.asarray(policy_actions, dtype=np.float32))
        n = self.config.disc_batch
        stats: dict[str, float] = {}
        for _ in range(self.config.disc_steps if steps is None else steps):
            e = torch.as_tensor(self.rng.integers(len(self.expert_obs), size=n))
            p = torch.as_tensor(self.rng.integers(len(p_obs), size=n))
            logit_e = self.net(self.expert_obs[e], self.expert_actions[e])
            logit_p = self.net(p_obs[p], p_act[p])
            loss = (nn.functional.binary_cross_entropy_with_logits(logit_e, torch.ones_like(logit_e))
                    + nn.functional.binary_cross_entropy_with_logits(logit_p, torch.zeros_like(logit_p)))
            self.optimiser.zero_grad()
            loss.backward()
            self.optimiser.step()
            stats = {"disc_loss": float(loss.detach()), "expert_accuracy": float((logit_e > 0).float().mean()),
                     "policy_accuracy": float((logit_p < 0).float().mean())}
        return stats


# --------------------------------------------------------------------------- reward and callback


class DiscriminatorReward(VecEnvWrapper):
    """Replaces each step's reward by the discriminator's reward of (s_t, a_t)."""

    def __init__(self, venv: VecEnv, discriminator: Discriminator, kind: str) -> None:
        super().__init__(venv)
        self.discriminator = discriminator
        self.kind = kind
        self._obs: np.ndarray | None = None
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        self._obs = self.venv.reset()
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        self.venv.step_async(actions)

    def step_wait(self) -> Any:
        obs, env_rewards, dones, infos = self.venv.step_wait()
        rewards = self.discriminator.reward(self._obs, self._actions, self.kind)
        for info, r in zip(infos, env_rewards, strict=True):
            info["env_reward"] = float(r)
        self._obs = obs  # after a done: the next episode's first observation (auto-reset)
        return obs, rewards, dones, infos


class DiscriminatorRounds(BaseCallback):
    """After each rollout, trains the discriminator on it against expert batches."""

    def __init__(self, trainer: DiscriminatorTrainer, action_space: gym.Space) -> None:
        super().__init__()
        self.trainer = trainer
        self.action_space = action_space
        self.history: list[dict[str, float]] = []

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        buffer = self.model.rollout_buffer
        obs = buffer.observations.reshape(-1, buffer.observations.shape[-1])
        actions = buffer.actions.reshape(len(obs), -1)
        if isinstance(self.action_space, gym.spaces.Box):
            actions = np.clip(actions, self.action_space.low, self.action_space.high)
        else:
            actions = actions.reshape(-1)
        stats = self.trainer.update(obs, actions)
        returns = [ep["r"] for ep in self.model.ep_info_buffer]  # the Monitor's true episode returns
        stats.update(timesteps=float(self.num_timesteps), rollout_reward=float(buffer.rewards.mean()),
                     env_return=float(np.mean(returns)) if returns else float("nan"))
        self.history.append(stats)


# --------------------------------------------------------------------------- the trained policy


def actor_critic(task: Task, config: GAILConfig) -> ActorCriticPolicy:
    """A fresh PPO actor-critic of ``task``'s spaces, as `train_gail` builds it."""
    env = task.make_env()
    try:
        kwargs: dict[str, Any] = {"net_arch": list(config.net_arch)}
        if not task.discrete:
            kwargs["log_std_init"] = config.log_std_init
        return ActorCriticPolicy(env.observation_space, env.action_space, lambda _: config.learning_rate, **kwargs)
    finally:
        env.close()


class GAILPolicy:
    """The PPO policy GAIL trained; ``policy(obs_batch)`` gives its deterministic actions."""

    def __init__(self, task: Task, net: ActorCriticPolicy, discriminator: Discriminator,
                 history: list[dict[str, float]] | None = None, timesteps: int = 0) -> None:
        self.task = task
        self.net = net
        self.discriminator = discriminator
        self.history = history or []  # per rollout: discriminator loss/accuracies, mean true return
        self.timesteps = timesteps  # environment steps used in training

    @classmethod
    def untrained(cls, task: Task, config: GAILConfig | None = None) -> GAILPolicy:
        """Fresh networks of the right shapes, to load a `state_dict` into."""
        config = config or GAILConfig()
        disc = Discriminator(task, config.disc_layers, np.zeros(task.obs_dim), np.ones(task.obs_dim))
        return cls(task, actor_critic(task, config), disc)

    def policy(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic PPO actions (mean / argmax) for a batch of observations, clipped to the bounds."""
        obs = np.asarray(obs, dtype=np.float32).reshape(-1, self.task.obs_dim)
        actions, _ = self.net.predict(obs, deterministic=True)
        return actions.astype(np.int64 if self.task.discrete else np.float32)

    def state_dict(self) -> dict[str, Any]:
        return {"policy": self.net.state_dict(), "discriminator": self.discriminator.state_dict(),
                "history": list(self.history), "timesteps": self.timesteps}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.net.load_state_dict(state["policy"])
        self.discriminator.load_state_dict(state["discriminator"])
        self.history = list(state.get("history", []))
        self.timesteps = int(state.get("timesteps", 0))


def train_gail(task: Task, obs: np.ndarray, actions: np.ndarray, timesteps: int, seed: int,
               config: GAILConfig | None = None) -> GAILPolicy:
    """GAIL on ``task.make_env()`` for ``timesteps`` environment steps (rounded up to whole rollouts).

    Seeded: PPO's seed (its networks, sampling, the environments: ppo_seed + env index) and the discriminator's
    initialisation and batches all derive from ``seed``. PPO seeds the global generators of
    random, numpy and torch; their states are restored afterwards.
    """
    config = config or GAILConfig()
    if len(obs) == 0:
        raise ValueError("train_gail needs at least one demonstration")
    with _global_rng_kept():
        return _train_gail(task, obs, actions, timesteps, seed, config)


@contextmanager
def _global_rng_kept() -> Iterator[None]:
    py_state, np_state = random.getstate(), np.random.get_state()
    with torch.random.fork_rng(devices=[]):
        try:
            yield
        finally:
            random.setstate(py_state)
            np.random.set_state(np_state)


def _train_gail(task: Task, obs: np.ndarray, actions: np.ndarray, timesteps: int, seed: int,
                config: GAILConfig) -> GAILPolicy:
    ppo_seed, disc_seed = agent_seeds(seed, 2)
    trainer = DiscriminatorTrainer(task, obs, actions, config, disc_seed)
    n_steps = min(config.n_steps, max(config.batch_size, -(-timesteps // config.n_envs)))
    venv = DiscriminatorReward(make_vec_env(task.make_env, n_envs=config.n_envs, seed=ppo_seed),
                               trainer.net, config.reward)
    policy_kwargs: dict[str, Any] = {"net_arch": list(config.net_arch)}
    if not task.discrete:
        policy_kwargs["log_std_init"] = config.log_std_init
    model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=min(config.batch_size, n_steps * config.n_envs),
                n_epochs=config.n_epochs, learning_rate=config.learning_rate, gamma=config.gamma,
                gae_lambda=config.gae_lambda, clip_range=config.clip_range, ent_coef=config.ent_coef,
                vf_coef=config.vf_coef, max_grad_norm=config.max_grad_norm, policy_kwargs=policy_kwargs,
                seed=ppo_seed, device="cpu", verbose=0)
    # PPO's own logger would make an empty SB3-<time> folder in the system's temporary directory on every
    # run (a report's GAIL* baselines: one per set and space); this one keeps its records in memory only
    model.set_logger(Logger(folder=None, output_formats=[]))
    rounds = DiscriminatorRounds(trainer, venv.action_space)
    model.learn(total_timesteps=timesteps, callback=rounds, progress_bar=False)
    venv.close()
    model.policy.set_training_mode(False)
    return GAILPolicy(task, model.policy, trainer.net, rounds.history, int(model.num_timesteps))
