"""Delay wrappers for any Gymnasium environment: an action delay (Gymnasium has none) and an
observation delay, both of a fixed number of steps, filled at reset with a given value."""

from __future__ import annotations

from collections import deque
from typing import Any, Deque, Dict, Optional, Tuple

import gymnasium as gym
import numpy as np

__all__ = ["ActionDelay", "ObservationDelay"]


class ActionDelay(gym.ActionWrapper):
    """The wrapped environment receives the action given ``delay`` steps earlier; the first
    ``delay`` steps of an episode apply ``initial`` (default: zeros of the action space)."""

    def __init__(self, env: gym.Env, delay: int, initial: Optional[np.ndarray] = None):
        super().__init__(env)
        if delay < 0:
            raise ValueError("delay: an integer ≥ 0")
        self.delay = int(delay)
        shape: Tuple[int, ...] = tuple(env.action_space.shape or ())
        dtype = env.action_space.dtype if env.action_space.dtype is not None else np.float64
        self._initial = np.zeros(shape, dtype=dtype) if initial is None else np.asarray(initial)
        self._queue: Deque[np.ndarray] = deque()

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[Any, Dict[str, Any]]:
        self._queue = deque([self._initial.copy() for _ in range(self.delay)])
        return self.env.reset(seed=seed, options=options)

    def action(self, action: Any) -> Any:
        if self.delay == 0:
            return action
        self._queue.append(np.array(action, copy=True))
        return self._queue.popleft()


class ObservationDelay(gym.ObservationWrapper):
    """The agent sees the observation of ``delay`` steps earlier (the reset's observation for
    the first ``delay`` steps)."""

    def __init__(self, env: gym.Env, delay: int):
        super().__init__(env)
        if delay < 0:
            raise ValueError("delay: an integer ≥ 0")
        self.delay = int(delay)
        self._queue: Deque[np.ndarray] = deque()

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[Any, Dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._queue = deque([np.array(obs, copy=True) for _ in range(self.delay)])
        return np.array(obs, copy=True), info

    def observation(self, observation: Any) -> Any:
        self._queue.append(np.array(observation, copy=True))
        return self._queue.popleft()
