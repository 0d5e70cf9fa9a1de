"""The FDM and the indirect inverse dynamics."""

from __future__ import annotations

import numpy as np
import torch

from tips.dynamics import Dynamics, inverse_dynamics
from tips.tasks import get_task


def first_two(obs: torch.Tensor) -> torch.Tensor:
    return obs[..., :2]


def linear_predictions(obs: np.ndarray, actions: np.ndarray, b: np.ndarray) -> torch.Tensor:
    return torch.as_tensor(obs + actions @ b.T, dtype=torch.float32)


def test_picks_the_true_argmin_on_a_known_linear_model() -> None:
    rng = np.random.default_rng(0)
    b = rng.normal(size=(4, 2))
    for trial in range(50):
        obs = rng.normal(size=4)
        actions = rng.uniform(-1, 1, size=(200, 2))
        h = rng.integers(-1, 2, size=2)
        predicted = linear_predictions(obs, actions, b)
        for norm in ("l2", "l1"):
            chosen = inverse_dynamics(torch.as_tensor(obs, dtype=torch.float32), predicted, h,
                                      first_two, 0.5, norm, tie_tolerance=0.0)
            diff = (obs + actions @ b.T)[:, :2] - (obs[:2] + 0.5 * h)
            cost = np.abs(diff).sum(1) if norm == "l1" else np.linalg.norm(diff, axis=1)
            assert chosen == int(np.argmin(cost)), (trial, norm)


def test_l1_and_l2_can_disagree() -> None:
    obs = torch.zeros(2)
    predicted = torch.tensor([[0.9, 0.9], [0.0, 1.3]])  # l2 prefers the first, l1 the second
    h = np.array([0, 0])
    assert inverse_dynamics(obs, predicted, h, first_two, 1.0, "l2", 0.0) == 0
    assert inverse_dynamics(obs, predicted, h, first_two, 1.0, "l1", 0.0) == 1


def test_ties_go_to_the_least_predicted_change_of_the_full_state() -> None:
    obs = torch.zeros(4)
    # all three reach the desired features (+0.1, 0); they differ in the unobserved dimensions
    predicted = torch.tensor([[0.1, 0.0, 2.0, 0.0], [0.1, 0.0, 0.3, 0.1], [0.1, 0.0, -1.0, 1.0]])
    h = np.array([1, 0])
    assert inverse_dynamics(obs, predicted, h, first_two, 0.1, "l2", tie_tolerance=0.01) == 1
    # just outside the tolerance a candidate drops out of the tie, however small its change
    predicted[1, 0] = 0.1 + 0.1 * 0.011
    assert inverse_dynamics(obs, predicted, h, first_two, 0.1, "l2", tie_tolerance=0.01) == 2
    # the change is measured per dimension in units of the state scale
    scale = torch.tensor([1.0, 1.0, 100.0, 1.0])
    predicted[1, 0] = 0.1
    assert inverse_dynamics(obs, predicted, h, first_two, 0.1, "l2", 0.01, scale) == 0


def test_hold_still_asks_the_features_to_stay() -> None:
    obs = torch.zeros(2)
    predicted = torch.tensor([[0.05, 0.0], [0.001, 0.0], [-0.03, 0.0]])
    assert inverse_dynamics(obs, predicted, np.zeros(2), first_two, 0.1, "l2", 0.0) == 1


def test_fdm_fits_a_linear_system() -> None:
    task = get_task("reacher", n_explore=0, fdm_epochs=200, fdm_batch=64, fdm_layers=(32, 32), fdm_lr=0.003)
    dyn = Dynamics(task, seed=0, rng=np.random.default_rng(0))
    rng = np.random.default_rng(1)
    a_mat = np.eye(10) + 0.05 * rng.normal(size=(10, 10))
    b_mat = 0.1 * rng.normal(size=(10, 2))
    obs = rng.normal(size=(2000, 10)).astype(np.float32)
    act = rng.uniform(-0.5, 0.5, size=(2000, 2)).astype(np.float32)
    nxt = (obs @ a_mat.T + act @ b_mat.T).astype(np.float32)
    dyn.experience.extend(obs=obs, action=act, next_obs=nxt)
    dyn.fit_initial()
    test_obs = rng.normal(size=(200, 10)).astype(np.float32)
    test_act = rng.uniform(-0.5, 0.5, size=(200, 2)).astype(np.float32)
    true_delta = test_obs @ a_mat.T + test_act @ b_mat.T - test_obs
    pairs = zip(test_obs, test_act, strict=True)
    pred_delta = np.stack([dyn.predict(o, a[None]).numpy()[0] for o, a in pairs]) - test_obs
    rel = np.linalg.norm(pred_delta - true_delta) / np.linalg.norm(true_delta)
    assert rel < 0.1
    # and the action's effect alone is learnt: the model must tell actions apart
    effect = dyn.predict(test_obs[0], np.array([[0.5, 0.0], [-0.5, 0.0]])).numpy()
    np.testing.assert_allclose(effect[0] - effect[1], b_mat[:, 0], atol=0.03)


def test_exploration_fills_experience_with_seeded_transitions() -> None:
    task = get_task("lunarlander", n_explore=60, fdm_epochs=1, exploration="held", exploration_hold=5)
    runs = []
    for _ in range(2):
        dyn = Dynamics(task, seed=3, rng=np.random.default_rng(3))
        dyn.explore(task.make_env())
        runs.append(dyn.experience.all())
    assert len(runs[0]["obs"]) == 60
    np.testing.assert_array_equal(runs[0]["action"], runs[1]["action"])
    np.testing.assert_array_equal(runs[0]["next_obs"], runs[1]["next_obs"])
    actions = runs[0]["action"]
    assert all((actions[i] == actions[i - i % 5]).all() for i in range(60))  # held 5 steps
    assert len({tuple(a) for a in actions}) == 12


def test_sparse_exploration_is_zero_between_random_actions() -> None:
    task = get_task("reacher", n_explore=30, fdm_epochs=1, exploration="sparse", exploration_hold=3)
    dyn = Dynamics(task, seed=0, rng=np.random.default_rng(0))
    dyn.explore(task.make_env())
    actions = dyn.experience.all()["action"]
    assert np.all(actions[[i for i in range(30) if i % 3]] == 0)
    assert np.all(np.abs(actions[::3]) > 0)
