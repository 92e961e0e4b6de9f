"""tdadp: online ADP tracking control of time-delayed nonlinear systems, from Python.

The library (Rust) runs everything; this package is a thin layer over it:

- ``tdadp.run(scenario, seed=..., overrides=...)`` -> :class:`RunResult` (trajectory as NumPy
  arrays, a structured array ``.to_numpy()`` or a pandas DataFrame, the summary as a typed
  dict (:class:`tdadp.types.Summary`), learned weights, ``.plot()``, the LQ check's
  ``value_matrix`` P and ``gain`` K);
- ``tdadp.compare(...)`` -> :class:`Comparison`, ``tdadp.sweep(...)`` -> :class:`SweepResult`,
  their rows as NumPy structured arrays (``.to_numpy()``: named fields, float64/int64 and
  string columns) and pandas DataFrames;
- :mod:`tdadp.types`: the TypedDicts of every result (``Summary``, ``RunRecord``,
  ``ComparisonDocument``, ``SoilCurve``, …);
- ``tdadp.scenario.list()`` / ``tdadp.scenario.show(name)``, :class:`Scenario`;
- ``tdadp.soil_curve(soil, radius_m=..., width_m=..., load_n=...)``: the field plant's
  wheel–soil curve (sinkage, DP/W, T/(W r_s), R_C against slip) as a dict of NumPy arrays;
- the Gymnasium environment ``tdadp/WMR-v0`` (:class:`tdadp.envs.WMREnv`), the vector
  environment stepped in Rust (:class:`tdadp.envs.WMRVectorEnv`), built-in controllers as
  policies (:func:`tdadp.policies.builtin`), and ``tdadp.evaluate(policy, scenario, seeds)``
  putting a Python policy into the table of ``compare``.

Errors in scenarios and arguments raise :class:`ScenarioError` (a ``ValueError``) whose
``key`` names the offending dotted key. docs/python.md is the guide.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Union

from . import _tdadp
from ._tdadp import (
    Comparison,
    RunResult,
    Scenario,
    ScenarioError,
    SweepResult,
    __version__,
    soil_curve,
)
from . import scenario, types
from .evaluate import evaluate
from .types import ComparisonDocument, RunRecord, SoilCurve, Summary

__all__ = [
    "Comparison",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "SweepResult",
    "ComparisonDocument",
    "RunRecord",
    "SoilCurve",
    "Summary",
    "compare",
    "evaluate",
    "run",
    "scenario",
    "soil_curve",
    "sweep",
    "to_pandas",
    "types",
    "__version__",
]


def run(
    scenario: Any = "paper",
    *,
    seed: Optional[int] = None,
    overrides: Optional[Dict[str, Any]] = None,
    record: bool = True,
    progress: bool = False,
) -> RunResult:
    """Run a scenario to the end and return its :class:`RunResult`.

    ``scenario`` is a preset name (``tdadp.scenario.list()``), a path to a scenario file, a
    :class:`Scenario` or a dict of scenario keys; ``seed`` replaces the scenario's seed and
    ``overrides`` maps dotted keys to values (as ``tdadp run --set``). The run is the same
    bytes as ``tdadp run`` with the same scenario and seed.
    """
    return _tdadp.run(scenario, seed=seed, overrides=overrides, record=record, progress=progress)


def compare(
    scenario: Any = "paper",
    *,
    seeds: int = 1,
    variants: Optional[List[str]] = None,
    corners: bool = True,
    seed: Optional[int] = None,
    overrides: Optional[Dict[str, Any]] = None,
    record_every: int = 10,
    progress: bool = True,
) -> Comparison:
    """Compare the controller catalogue (or the named ``variants``) on a scenario over
    ``seeds`` evaluation seeds, as ``tdadp compare`` does (baselines tuned by the protocol on
    the tuning seeds, runs at the corners of the declared delays if ``corners``)."""
    return _tdadp.compare(
        scenario,
        seeds=seeds,
        variants=variants,
        corners=corners,
        seed=seed,
        overrides=overrides,
        record_every=record_every,
        progress=progress,
    )


def sweep(definition: str, *, jobs: int = 0, progress: bool = True) -> SweepResult:
    """Run a sweep (a sweep file's path or its TOML text, docs/sweeps.md) on ``jobs`` threads
    (0: one per core); the rows are the same bytes whatever ``jobs``."""
    return _tdadp.sweep(str(definition), jobs=jobs, progress=progress)


def to_pandas(result: Union[RunResult, Comparison, SweepResult]) -> Any:
    """A :class:`RunResult`'s trajectory, a :class:`Comparison`'s or a :class:`SweepResult`'s
    rows as a pandas DataFrame (pandas is needed only for this): the columns of
    ``trajectory.csv``, ``compare.csv`` or ``results.csv``, made from ``result.to_numpy()``
    (the structured array of the library's values, no CSV text in between)."""
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_pandas needs pandas: pip install pandas") from e
    return pd.DataFrame(result.to_numpy())


# Registers tdadp/WMR-v0 with Gymnasium.
from . import envs  # noqa: E402
from . import policies  # noqa: E402
from . import wrappers  # noqa: E402

envs.register_envs()
