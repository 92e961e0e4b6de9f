"""Built-in controllers as Python policies ``policy(obs) -> action`` on a :class:`WMREnv`.

>>> env = tdadp.envs.WMREnv("paper")
>>> policy = tdadp.policies.builtin(env)            # the scenario's own ADP tracker
>>> pid = tdadp.policies.builtin(env, "paper-pid")  # the PID of another preset, same plant

A policy decodes the step, the measured state and the measurements from the observation and
runs the library's controller on them; an episode that starts again (step 0) starts a fresh
controller. Driven on an environment reset with seed s and the policy reset with the same
seed, it gives the bits of ``tdadp.run(scenario, seed=s)``.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from . import _tdadp

__all__ = ["BuiltinPolicy", "builtin"]


class BuiltinPolicy:
    """A library controller as a callable ``policy(obs) -> action`` (float64 array)."""

    def __init__(self, env: Any, controller: Any = None, *, seed: Optional[int] = None):
        core = getattr(getattr(env, "unwrapped", env), "core", env)
        self._core = _tdadp.BuiltinPolicy(core, controller, seed=seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self._core(obs)

    def reset(self, seed: Optional[int] = None) -> None:
        """A fresh controller for a new episode (seeded with ``seed``)."""
        self._core.reset(seed)

    @property
    def name(self) -> str:
        """The controller's kind."""
        return self._core.name

    def __repr__(self) -> str:
        return f"BuiltinPolicy({self.name!r})"


def builtin(env: Any, controller: Any = None, *, seed: Optional[int] = None) -> BuiltinPolicy:
    """The scenario's own controller (``controller=None``), the ``[controller]`` of a preset or
    scenario file named by ``controller``, or a ``[controller]`` dict, as a policy on ``env``."""
    return BuiltinPolicy(env, controller, seed=seed)
