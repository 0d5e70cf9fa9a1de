"""Replay buffers: the experience buffer E (grows) and the demonstration buffer D (FIFO)."""

from __future__ import annotations

from typing import Any

import numpy as np


class ArrayBuffer:
    """Rows of named float32 arrays; FIFO once ``capacity`` rows are held (None: unbounded)."""

    def __init__(self, shapes: dict[str, tuple[int, ...]], capacity: int | None = None) -> None:
        self.shapes = {k: tuple(v) for k, v in shapes.items()}
        self.capacity = capacity
        start = capacity if capacity is not None else 1024
        self._data = {k: np.zeros((start, *s), dtype=np.float32) for k, s in self.shapes.items()}
        self._size = 0
        self._next = 0  # FIFO write position

    def __len__(self) -> int:
        return self._size

    def append(self, **row: Any) -> None:
        if self.capacity is None and self._size == len(next(iter(self._data.values()))):
            self._data = {k: np.concatenate([v, np.zeros_like(v)]) for k, v in self._data.items()}
        i = self._next
        for key, arr in self._data.items():
            arr[i] = row[key]
        if self.capacity is None:
            self._size = self._next = i + 1
        else:
            self._size = min(self._size + 1, self.capacity)
            self._next = (i + 1) % self.capacity

    def extend(self, **rows: np.ndarray) -> None:
        n = len(next(iter(rows.values())))
        for i in range(n):
            self.append(**{k: v[i] for k, v in rows.items()})

    def sample(self, rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
        """``n`` rows drawn uniformly with replacement."""
        idx = rng.integers(0, self._size, size=n)
        return {k: v[idx] for k, v in self._data.items()}

    def all(self) -> dict[str, np.ndarray]:
        """Every stored row (a FIFO buffer's rows in storage order)."""
        return {k: v[: self._size] for k, v in self._data.items()}

    def state_dict(self) -> dict[str, Any]:
        return {"data": {k: v[: max(self._size, self._next)].copy() for k, v in self._data.items()},
                "size": self._size, "next": self._next}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        size = len(next(iter(state["data"].values())))
        room = self.capacity if self.capacity is not None else max(1024, size)
        self._data = {}
        for key, shape in self.shapes.items():
            arr = np.zeros((room, *shape), dtype=np.float32)
            arr[:size] = state["data"][key]
            self._data[key] = arr
        self._size = int(state["size"])
        self._next = int(state["next"])
