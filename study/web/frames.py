"""What the participant sees each step: one binary websocket message per frame.

Layout: 4 bytes (big-endian) header length, the header as JSON, then the picture (JPEG) or nothing.
The header carries the step, the id of the key event whose effect the frame is the first to show
(``ack``, for the input-to-effect latency), the keys used this step (the feedback indicator) and, for
tasks drawn in the browser, the observation.

Why JPEG from ``env.render()`` for CartPole and LunarLander: it is exactly gymnasium's picture, and
render + encode cost ~2.5 + 1.1 ms (600x400, 7-8 KB at quality 80) of a 75/80 ms step here. Why the
browser draws Reacher from the observation: MuJoCo renders in software here (EGL on llvmpipe), ~20 ms
mean and ~30 ms p99 for its 480x480 frame, half of the 50 ms step; the arm is two links and a target,
which the observation fully describes (joint angles as cos/sin, target position), drawn top-down with
x to the right and y up, the directions the arrow keys name. Robot fishing is drawn in the browser for
the same reason (static/fishing.js): a MuJoCo frame takes 80-90 ms (mean; ~115 ms p99) of its 100 ms step here.
"""

from __future__ import annotations

import io
import json
from typing import Any

import numpy as np
from PIL import Image

from tips.envs import FISHING_ID
from tips.tasks import Task

JPEG_QUALITY = 80


def drawn_in_browser(task: Task) -> str | None:
    """The browser's drawing for this task ("reacher", "fishing"), or None when frames are rendered images."""
    if task.env_id == FISHING_ID:
        return "fishing"
    return "reacher" if task.env_id.startswith("Reacher") else None


def render_mode_for(task: Task) -> str | None:
    """The render mode the session should use for this task (None: no server-side rendering)."""
    return None if drawn_in_browser(task) else "rgb_array"


def encode_jpeg(frame: np.ndarray, quality: int = JPEG_QUALITY) -> bytes:
    """An RGB frame (H x W x 3, uint8) as JPEG bytes."""
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(frame)).save(buffer, "JPEG", quality=quality)
    return buffer.getvalue()


def pack(header: dict[str, Any], picture: bytes = b"") -> bytes:
    """One frame message: length-prefixed JSON header, then the picture."""
    head = json.dumps(header, separators=(",", ":")).encode()
    return len(head).to_bytes(4, "big") + head + picture
