"""Wrappers for learning agents."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

#: Order in which `FlattenLunarNav` concatenates the observation keys.
FLAT_KEYS = (
    "goal",
    "pose",
    "detection_range_m",
    "detection_bearing_rad",
    "detection_radius_m",
    "detection_mask",
)


class FlattenLunarNav(gym.ObservationWrapper):
    """Flatten the Dict observation into one float32 vector scaled to [-1, 1].

    Each component x with declared bounds [low, high] becomes ``2 (x - low) / (high - low) - 1``,
    keys concatenated in `FLAT_KEYS` order (goal 2, pose 3, then K values for each of
    range, bearing, radius and mask),
    so that SB3's ``MlpPolicy`` sees inputs of comparable scale. Works on any env whose
    observation space is the LunarNav Dict.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        space = env.observation_space
        if not isinstance(space, spaces.Dict) or set(space.spaces) != set(FLAT_KEYS):
            raise ValueError(
                f"FlattenLunarNav needs a Dict space with keys {FLAT_KEYS}, got {space}"
            )
        lows = [space[k].low.ravel().astype(np.float64) for k in FLAT_KEYS]
        highs = [space[k].high.ravel().astype(np.float64) for k in FLAT_KEYS]
        self._low = np.concatenate(lows)
        self._scale = 2.0 / (np.concatenate(highs) - self._low)
        n = self._low.size
        self.observation_space = spaces.Box(-1.0, 1.0, (n,), dtype=np.float32)

    def observation(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        flat = np.concatenate([np.ravel(observation[k]) for k in FLAT_KEYS]).astype(np.float64)
        out = (flat - self._low) * self._scale - 1.0
        return np.clip(out, -1.0, 1.0).astype(np.float32)
