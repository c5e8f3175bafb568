"""One observation or a VecEnv batch: the split every policy wrapper makes the same way."""

from __future__ import annotations

from typing import Any

import numpy as np


def per_env(
    observation: dict[str, Any], episode_start: Any = None
) -> tuple[bool, list[tuple[int, dict[str, Any], bool]]]:
    """Split SB3's ``predict`` arguments into one ``(index, observation, start)`` per env.

    A Dict observation whose ``pose`` is 1-D is one env's (index 0, the observation itself,
    started if any entry of `episode_start` is true); a 2-D ``pose`` is a batch of
    ``pose.shape[0]`` envs, each with its own row of every entry and of `episode_start`
    (broadcast; None means no env starts).

    Returns:
        ``(batched, items)``: whether the observation was a batch, and the items in env order.
    """
    pose = np.asarray(observation["pose"])
    if pose.ndim == 1:
        return False, [(0, observation, episode_start is not None and bool(np.any(episode_start)))]
    n = pose.shape[0]
    starts = (
        np.zeros(n, bool)
        if episode_start is None
        else np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,))
    )
    return True, [
        (i, {k: np.asarray(v)[i] for k, v in observation.items()}, bool(starts[i]))
        for i in range(n)
    ]


__all__ = ["per_env"]
