"""Gymnasium environments of any tdadp scenario (the flagship: the wheeled robot on soil with
state and input delays), registered as ``tdadp/WMR-v0``.

- :class:`WMREnv` (``gymnasium.make("tdadp/WMR-v0", scenario="paper")``): one robot.
- :class:`WMRVectorEnv` (``gymnasium.make_vec("tdadp/WMR-v0", num_envs=1024)``): N robots
  stepped in one call in Rust, in parallel, with the interpreter detached; next-step autoreset
  as Gymnasium 1.x does by default.

Action: the plant's commanded inputs τ(k) (the WMR's two wheel torques, N·m), a Box at the
actuator limit (``normalized_actions=True``: a Box [-1, 1] scaled to it). The command reaches
the plant T2(k) samples later, saturated; the true delays stay hidden.

Observation (float64; ``env.observation_names`` lists them; docs/python.md): time ``t_s``,
the measured state, the declared measurements (the lug phases), the reference at k, k+1,
k+T̂2 and k+T̂2+1, and the last D commands sent (D = the declared input-delay bound, most
recent first), which may still be in flight.

Reward: −r(k), the stage cost of eq. (20) on the tracking error and the command with the
scenario's weights (P1–P3, S1–S3 of its ADP tracker; ``env.reward_weights``). ``terminated``
when the run diverges (a signal non-finite or beyond its bound; the reward is then the cost
at the bounds), ``truncated`` at the scenario's ``steps``. ``info``: ``tracking_error`` (true
ξ − ξ_d after the step) and ``step``.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _tdadp

ENV_ID = "tdadp/WMR-v0"

__all__ = ["ENV_ID", "WMREnv", "WMRVectorEnv", "register_envs"]


def _refuse_render_mode(name: str, render_mode: Optional[str]) -> None:
    """The environments draw no frames: a ``render_mode`` is refused with a ``TypeError``
    (the error of an argument a callable does not take), which is what Stable-Baselines3's
    ``make_vec_env`` expects of such an environment (it passes ``render_mode="rgb_array"`` and
    retries without it on a ``TypeError``). Figures come from ``RunResult.plot()``."""
    if render_mode is not None:
        raise TypeError(
            f"{name}() got an unexpected keyword argument 'render_mode' ({render_mode!r}): "
            "it draws no frames; use RunResult.plot() on finish()"
        )


def _refuse_unknown(what: str, unknown: Dict[str, Any]) -> None:
    """A :class:`tdadp.ScenarioError` naming the first keyword argument ``what`` does not take
    (``.key`` is its name), rather than a silently ignored setting."""
    if unknown:
        name = sorted(unknown)[0]
        err = _tdadp.ScenarioError(
            f"invalid value for `{name}`: {unknown[name]!r} (allowed: a keyword argument of "
            f"{what}; the unknown ones: {', '.join(sorted(unknown))})"
        )
        err.key = name
        raise err


def _spaces(core: Any, normalized: bool) -> Tuple[spaces.Box, spaces.Box]:
    obs = spaces.Box(
        low=np.asarray(core.observation_low, dtype=np.float64),
        high=np.asarray(core.observation_high, dtype=np.float64),
        dtype=np.float64,
    )
    bound = 1.0 if normalized else core.action_bound
    act = spaces.Box(low=-bound, high=bound, shape=(core.input_dim,), dtype=np.float64)
    return obs, act


class WMREnv(gym.Env):
    """One robot (any scenario's plant) as a Gymnasium environment. See the module docs.

    Args:
        scenario: a preset name, a path, a :class:`tdadp.Scenario` or a dict (default ``paper``).
        overrides: dotted keys → values applied to the scenario.
        normalized_actions: actions in [-1, 1] scaled to the actuator limit.
        draws: scenario keys drawn anew at every reset from the episode's seed:
            ``{"plant.soil.k_rc": (0.05, 0.2), "plant.delay.input_max": (12, 14)}``
            (a float pair: uniform; an int pair: integers low..=high; a list: one of the values).
        record: keep the trajectory of the episode for :meth:`finish`.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: Any = "paper",
        *,
        overrides: Optional[Dict[str, Any]] = None,
        normalized_actions: bool = False,
        draws: Optional[Dict[str, Any]] = None,
        record: bool = False,
        render_mode: Optional[str] = None,
        **unknown: Any,
    ):
        _refuse_unknown("WMREnv", unknown)
        _refuse_render_mode("WMREnv", render_mode)
        self.core = _tdadp.Env(
            scenario,
            overrides=overrides,
            normalized_actions=normalized_actions,
            draws=draws,
            record=record,
        )
        self.observation_space, self.action_space = _spaces(self.core, normalized_actions)
        self.observation_names = self.core.observation_names
        self.reward_weights = self.core.reward_weights
        self.delay_estimates = self.core.delay_estimates
        self.render_mode = None

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Any]:
        """Start an episode: ``seed`` gives that run of the scenario bit for bit; without it,
        the next seed of the last seeded reset's stream (the scenario's seed at first)."""
        super().reset(seed=seed)
        return self.core.reset(seed)

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Any]:
        """Apply ``action`` as τ(k): (obs, reward, terminated, truncated, info)."""
        return self.core.step(action)

    def finish(self) -> "_tdadp.RunResult":
        """End the episode: its :class:`tdadp.RunResult` (metrics; the trajectory and
        ``.plot()`` if made with ``record=True``)."""
        return self.core.finish()

    def close(self) -> None:
        pass


class WMRVectorEnv(VectorEnv):
    """N robots of one scenario stepped in one call in Rust, in parallel, the interpreter
    detached. Environment i is a :class:`WMREnv` reset with ``seed + i`` (bit for bit), then
    autoreset without a seed (next-step mode: the step after an episode ends returns the new
    episode's first observation, reward 0, neither flag set, and ignores that action).
    ``draws`` (as for :class:`WMREnv`) give every environment and episode its own soil, delays…
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: Any = "paper",
        *,
        overrides: Optional[Dict[str, Any]] = None,
        normalized_actions: bool = False,
        draws: Optional[Dict[str, Any]] = None,
        render_mode: Optional[str] = None,
        **unknown: Any,
    ):
        _refuse_unknown("WMRVectorEnv", unknown)
        _refuse_render_mode("WMRVectorEnv", render_mode)
        self.core = _tdadp.VectorEnv(
            scenario,
            num_envs,
            overrides=overrides,
            normalized_actions=normalized_actions,
            draws=draws,
        )
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = _spaces(
            self.core, normalized_actions
        )
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_names = self.core.observation_names
        self.render_mode = None

    def reset(
        self, *, seed: Any = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        """Reset every environment (``seed``: an int, env i gets seed + i; or a list)."""
        super().reset(seed=seed if isinstance(seed, int) else None)
        obs, errors = self.core.reset(seed)
        return obs, {"tracking_error": errors}

    def step(
        self, actions: Any
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Dict[str, Any]]:
        """Step every environment: (obs, rewards, terminations, truncations, infos)."""
        a = np.ascontiguousarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
        obs, rewards, terminated, truncated, errors = self.core.step(a)
        return obs, rewards, terminated, truncated, {"tracking_error": errors}

    def close_extras(self, **kwargs: Any) -> None:
        pass


def _make_vec(num_envs: int = 1, **kwargs: Any) -> WMRVectorEnv:
    return WMRVectorEnv(num_envs=num_envs, **kwargs)


def register_envs() -> None:
    """Register ``tdadp/WMR-v0`` (single and vector entry points) with Gymnasium."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="tdadp.envs:WMREnv",
        vector_entry_point="tdadp.envs:_make_vec",
        disable_env_checker=False,
    )
