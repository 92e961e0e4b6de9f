"""A Python policy through the metrics, table rows and figures of ``compare``."""

from __future__ import annotations

from typing import Any, Callable, Dict, Iterable, List, Optional, Union

import numpy as np

from . import _tdadp

__all__ = ["evaluate"]


def evaluate(
    policy: Callable[[np.ndarray], Any],
    scenario: Any = "paper",
    seeds: Union[int, Iterable[int]] = 1,
    *,
    name: str = "policy",
    against: Union[List[str], str, None] = None,
    corners: bool = True,
    learning: str = "–",
    overrides: Optional[Dict[str, Any]] = None,
    record_every: int = 10,
) -> "_tdadp.Comparison":
    """Evaluate ``policy(obs) -> action`` on ``scenario`` as ``compare`` evaluates a built-in
    controller: every evaluation seed (``seeds`` = how many: the scenario's seed and the next
    ones, disjoint from the tuning seeds) under the scenario's delays, recorded, and at every
    constant-delay corner of the declared delays if ``corners``. Returns a
    :class:`tdadp.Comparison` whose table holds the policy as the variant ``name`` beside the
    built-in variants named in ``against`` (``None``: none; ``"all"``: the whole catalogue,
    tuned baselines included), so ``.markdown()``, ``.csv()``, ``.plot()`` and ``.save()`` work
    as for ``compare``.

    A policy with a ``reset(seed)`` method is reset with each run's seed before it.
    """
    if not isinstance(seeds, int):
        seeds = list(seeds)
        scen = _tdadp.Scenario(scenario, overrides=overrides)
        first = scen.seed
        if seeds != list(range(first, first + len(seeds))):
            raise _tdadp.ScenarioError(
                f"seeds: the evaluation seeds are the scenario's seed and the next ones ({first}, {first + 1}, …); "
                "set the first with overrides={'seed': s} and pass seeds=N"
            )
        seeds = len(seeds)
    plan = _tdadp.EvaluationPlan(
        scenario, seeds=seeds, corners=corners, record_every=record_every, overrides=overrides
    )
    reset = getattr(policy, "reset", None)
    for i, (_condition, seed, _label) in enumerate(plan.jobs()):
        env, obs = plan.env(i)
        if callable(reset):
            reset(seed)
        while True:
            obs, _reward, terminated, truncated, _info = env.step(policy(obs))
            if terminated or truncated:
                break
        plan.record(i, env)
    builtin = None if against == "all" else [str(a) for a in (against or [])]
    return plan.comparison(name, builtin=builtin, learning=learning)
