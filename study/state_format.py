"""The bytes of a checkpoint: an agent's and a simulated participant's state after an episode.

A checkpoint is a pickle (protocol 5) behind a short header, with every plain CPU tensor written as
its numpy array and made a tensor again on load. ``torch.save`` calls a Python hook for every
object it pickles (each int of a generator's state, each entry of a state dict), which made it
2-4 ms for a 40 KB TIPS checkpoint against 0.4 ms like this (and 2.3 ms against 0.4 ms to read).
Files without the header are read with ``torch.load``: checkpoints written before (by ``torch.save``,
zip or legacy layout) still resume.
"""

from __future__ import annotations

import io
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import torch

HEADER = b"study-state 1\n"


def tensor_from_array(array: np.ndarray) -> torch.Tensor:
    """The tensor a checkpoint stored as ``array`` (a writable copy when the array is read-only)."""
    return torch.from_numpy(array if array.flags.writeable else array.copy())


class _StatePickler(pickle.Pickler):
    def reducer_override(self, obj: Any) -> Any:
        # only exact, plain CPU tensors: a Parameter, a tensor that needs grad, or a dtype numpy does
        # not have (bfloat16) is pickled the usual way
        if type(obj) is torch.Tensor and not obj.requires_grad and obj.layout == torch.strided:
            try:
                array = obj.numpy()
            except (TypeError, RuntimeError):
                return NotImplemented
            return tensor_from_array, (array,)
        return NotImplemented


def serialise_state(state: Any) -> bytes:
    """``state`` as the bytes of a checkpoint (read back by `load_state`)."""
    buffer = io.BytesIO()
    buffer.write(HEADER)
    _StatePickler(buffer, protocol=5).dump(state)
    return buffer.getvalue()


def load_state(source: bytes | Path) -> Any:
    """The state in a checkpoint's bytes or file: this module's format, or ``torch.save``'s."""
    data = source if isinstance(source, bytes) else Path(source).read_bytes()
    if data.startswith(HEADER):
        return pickle.loads(memoryview(data)[len(HEADER):])
    return torch.load(io.BytesIO(data), weights_only=False)
