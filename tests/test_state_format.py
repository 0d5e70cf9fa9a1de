"""The checkpoint format: what goes in comes out, of every kind a state holds, and torch.save's
files still load."""

from __future__ import annotations

import io
import warnings

import numpy as np
import pytest
import torch

from study.state_format import HEADER, load_state, serialise_state, tensor_from_array


def assert_same(a: object, b: object) -> None:
    assert type(a) is type(b)
    if isinstance(a, dict):
        assert list(a) == list(b)
        for key in a:
            assert_same(a[key], b[key])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            assert_same(x, y)
    elif isinstance(a, torch.Tensor):
        assert (a.dtype, a.shape, a.requires_grad) == (b.dtype, b.shape, b.requires_grad)
        assert torch.equal(a.detach(), b.detach())
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b


def a_state() -> dict:
    net = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.ReLU(), torch.nn.Linear(4, 2))
    optimiser = torch.optim.Adam(net.parameters())
    net(torch.ones(5, 3)).sum().backward()
    optimiser.step()
    base = torch.arange(12, dtype=torch.float64).reshape(3, 4)
    return {
        "net": net.state_dict(), "optimiser": optimiser.state_dict(),
        "kinds": [torch.tensor(3), torch.tensor([True, False]), torch.zeros(0, 2),
                  torch.tensor(2.5, dtype=torch.float16), torch.tensor([1.0, 2.0], dtype=torch.bfloat16),
                  base.t(), base[1:, ::2],
                  torch.nn.Parameter(torch.ones(2)), torch.ones(2, requires_grad=True)],
        "rng": np.random.default_rng(4).bit_generator.state,
        "buffer": {"obs": np.arange(6, dtype=np.float32).reshape(2, 3)},
        "t": 7, "name": "tips", "nothing": None,
    }


def test_every_kind_of_value_a_state_holds_comes_back_equal() -> None:
    state = a_state()
    blob = serialise_state(state)
    assert blob.startswith(HEADER)
    back = load_state(blob)
    assert_same(state, back)
    assert type(back["kinds"][7]) is torch.nn.Parameter  # pickled the usual way, still a Parameter


def test_loaded_tensors_are_their_own_and_shared_ones_stay_shared() -> None:
    state = {"w": torch.ones(3), "again": None}
    state["again"] = state["w"]
    back = load_state(serialise_state(state))
    assert back["again"] is back["w"]
    back["w"] += 1
    assert torch.equal(state["w"], torch.ones(3))


def test_a_read_only_array_becomes_a_writable_tensor() -> None:
    array = np.ones(3, dtype=np.float32)
    array.flags.writeable = False
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # torch warns about tensors on read-only memory
        tensor = tensor_from_array(array)
    tensor += 1
    np.testing.assert_array_equal(array, np.ones(3))


def test_an_agent_restored_from_it_continues_like_the_original() -> None:
    torch.manual_seed(0)
    net = torch.nn.Linear(3, 1)
    optimiser = torch.optim.Adam(net.parameters(), lr=0.1)
    blob = serialise_state({"net": net.state_dict(), "optimiser": optimiser.state_dict()})
    twin = torch.nn.Linear(3, 1)
    twin_optimiser = torch.optim.Adam(twin.parameters(), lr=0.1)
    state = load_state(blob)
    twin.load_state_dict(state["net"])
    twin_optimiser.load_state_dict(state["optimiser"])
    x = torch.arange(6.0).reshape(2, 3)
    for model, opt in ((net, optimiser), (twin, twin_optimiser)):
        for _ in range(3):
            opt.zero_grad()
            model(x).pow(2).sum().backward()
            opt.step()
    assert torch.equal(net.weight, twin.weight) and torch.equal(net.bias, twin.bias)


@pytest.mark.parametrize("zip_layout", [True, False])
def test_files_written_by_torch_save_still_load(tmp_path, zip_layout: bool) -> None:
    state = a_state()
    path = tmp_path / "old.pt"
    torch.save(state, path, _use_new_zipfile_serialization=zip_layout)
    assert_same(state, load_state(path))
    buffer = io.BytesIO()
    torch.save(state, buffer, _use_new_zipfile_serialization=zip_layout)
    assert_same(state, load_state(buffer.getvalue()))

