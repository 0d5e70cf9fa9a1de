"""The software a session ran with, recorded beside its data.

The same protocol, seed and code give the same data only with the same numerical libraries: another
NumPy, PyTorch, Gymnasium, MuJoCo or Box2D can round differently, and a learning run that rounds
differently soon takes another path. The store keeps the code's commit per session; this adds the
versions of the libraries that compute the data, and the interpreter and processor they ran on.
"""

from __future__ import annotations

import platform
from functools import lru_cache
from importlib import metadata

# the distributions whose arithmetic reaches the stored data (environments, networks, baselines)
PACKAGES = ("numpy", "torch", "gymnasium", "mujoco", "box2d", "stable-baselines3")
NOT_INSTALLED = "not installed"


@lru_cache(maxsize=1)
def software_versions() -> dict[str, str]:
    """Python, the processor architecture and each of `PACKAGES`' installed version."""
    out = {"python": platform.python_version(), "machine": platform.machine() or "unknown"}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = NOT_INSTALLED
    return out


def distinct(records: list[dict[str, str]]) -> list[tuple[dict[str, str], int]]:
    """Each distinct record, in order of first appearance, with how many records are equal to it."""
    counts: dict[tuple[tuple[str, str], ...], int] = {}
    for r in records:
        key = tuple(r.items())
        counts[key] = counts.get(key, 0) + 1
    return [(dict(key), n) for key, n in counts.items()]


def differences(records: list[dict[str, str]]) -> dict[str, dict[str, int]]:
    """Per entry that is not the same in every record: each value and how many records have it."""
    keys = sorted({k for r in records for k in r})
    out: dict[str, dict[str, int]] = {}
    for key in keys:
        counts: dict[str, int] = {}
        for r in records:
            value = r.get(key, "not recorded")
            counts[value] = counts.get(value, 0) + 1
        if len(counts) > 1:
            out[key] = counts
    return out
