"""Environments of our own, registered with gymnasium on import: ``TipsFishing-v0`` (robot fishing)."""

from __future__ import annotations

import gymnasium as gym

FISHING_ID = "TipsFishing-v0"

if FISHING_ID not in gym.registry:
    gym.register(id=FISHING_ID, entry_point="tips.envs.fishing:FishingEnv")

__all__ = ["FISHING_ID"]
