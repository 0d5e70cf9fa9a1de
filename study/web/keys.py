"""The key-layout picture: where each key sits and what it shows (the browser draws it as SVG)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

ARROWS = {"ArrowUp": (1.0, 0.0), "ArrowLeft": (0.0, 1.0), "ArrowDown": (1.0, 1.0), "ArrowRight": (2.0, 1.0)}
SYMBOLS = {"ArrowUp": "\u2191", "ArrowDown": "\u2193", "ArrowLeft": "\u2190", "ArrowRight": "\u2192",
           " ": "Space", "Shift": "Shift", "Control": "Ctrl", "Enter": "Enter"}
GAP = 0.5  # between the other keys and the arrow block, in key widths


def key_symbol(key: str) -> str:
    """What a key cap shows: an arrow, a capital letter, or the key's name."""
    return SYMBOLS.get(key, key.upper() if len(key) == 1 else key)


def key_width(key: str) -> float:
    return 1.0 if len(key_symbol(key)) <= 2 else 2.0


def key_layout(bindings: Mapping[str, tuple[int, int]], hold_key: str | None) -> list[dict[str, Any]]:
    """The keys to draw: ``{"key", "label", "x", "y", "w", "used"}`` in key-width units, top-left 0.

    The whole arrow block is drawn when any arrow is used (the unused ones greyed), so the participant
    sees which of the familiar keys matter; other keys sit on the bottom row, left of the arrows.
    """
    used = set(bindings) | ({hold_key} if hold_key else set())
    keys: list[dict[str, Any]] = []
    x = 0.0
    for key in sorted(k for k in used if k not in ARROWS):
        keys.append({"key": key, "label": key_symbol(key), "x": x, "y": 1.0, "w": key_width(key), "used": True})
        x += key_width(key) + 0.15
    if any(k in ARROWS for k in used):
        left = x + GAP if keys else 0.0
        for key, (ax, ay) in ARROWS.items():
            keys.append({"key": key, "label": key_symbol(key), "x": left + ax * 1.1, "y": ay * 1.1, "w": 1.0,
                         "used": key in used})
    return keys
