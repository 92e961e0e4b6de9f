"""The types of tdadp's results: what ``RunResult.summary``, ``.metrics``,
``Comparison.document()``, ``.runs()``, ``.corner_runs()`` and ``soil_curve()`` return.

They are :class:`typing.TypedDict` s: the values stay the plain dicts and lists they always
were (``json.dumps`` them, index them by key), and a type checker knows every key and its
type. The shapes are the library's (``summary.json`` and ``compare.json`` of the command
line); a test checks real results against them key by key, so a key added on the Rust side
and not here fails it.

A key that only some results have (``Summary.plant_facts``, ``Summary.learning``,
``ComparisonData.delay_margin``, a family's ``observer``) is a non-required key. Parts whose
keys depend on the controller or plant (``controller_report``, ``plant_facts``, a family's
``observer``) are plain ``Dict[str, Any]``.
"""

from __future__ import annotations

from typing import Any, Dict, List, Literal, Optional, TypedDict, Union

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ChannelMetrics",
    "Completed",
    "ComparisonData",
    "ComparisonDocument",
    "DelayMargin",
    "Diverged",
    "EffortMetrics",
    "Family",
    "LearningSummary",
    "MarginCurve",
    "Metrics",
    "Protocol",
    "RunRecord",
    "Score",
    "Skipped",
    "SoilCurve",
    "StepInfo",
    "Summary",
    "Termination",
    "Tool",
    "Tuned",
    "TuningRecord",
    "VariantRow",
    "Warning",
    "WindowMetrics",
]


class Tool(TypedDict):
    """The program that made a result."""

    name: str
    version: str
    commit: str


class Completed(TypedDict):
    """A run whose planned steps all ran."""

    status: Literal["completed"]
    steps: int


class Diverged(TypedDict):
    """A run stopped where a signal became non-finite or left its bound."""

    status: Literal["diverged"]
    step: int
    signal: str
    value: str
    bound: float


Termination = Union[Completed, Diverged]
"""How a run ended (``status`` tells which)."""


class WindowMetrics(TypedDict):
    """Error statistics of one channel over one window (the whole run or its tail)."""

    rms: float
    iae: float
    max_abs: float
    samples: int


class ChannelMetrics(TypedDict):
    """Tracking-error statistics of one state channel; ``tail`` None if the run stopped
    before its last 25 %."""

    channel: str
    whole: WindowMetrics
    tail: Optional[WindowMetrics]


class EffortMetrics(TypedDict):
    """Control effort of one input (applied: delayed and saturated)."""

    input: str
    rms: float
    peak: float
    peak_commanded: float
    energy: float


class Metrics(TypedDict):
    """All metrics of a run (``Summary["metrics"]``)."""

    tracking: List[ChannelMetrics]
    effort: List[EffortMetrics]
    initial_error_norm: float
    tail_max_error_norm: Optional[float]


class Warning(TypedDict):  # noqa: A001 - the library's name; shadows the builtin only here
    """An allowed but questionable setting."""

    key: str
    message: str


class LearningSummary(TypedDict):
    """The learning log's findings (a learning controller's run; None where a window had
    no samples)."""

    bellman_residual_mean_head: Optional[float]
    bellman_residual_mean_tail: Optional[float]
    bellman_residual_mean_run: Optional[float]
    bellman_residual_mean_tail_initial_critic: Optional[float]
    bellman_residual_mean_run_initial_critic: Optional[float]
    identifier_error_rms_head: Optional[float]
    identifier_error_rms_tail: Optional[float]
    relative_weight_change_tail: Dict[str, float]


class _SummaryKeys(TypedDict):
    schema_version: int
    tool: Tool
    scenario: str
    description: str
    controller: str
    model_knowledge: str
    seed: int
    steps: int
    steps_run: int
    dt_s: float
    termination: Termination
    metrics: Metrics
    warnings: List[Warning]
    controller_report: Dict[str, Any]


class Summary(_SummaryKeys, total=False):
    """``RunResult.summary``: ``summary.json`` of the run (``plant_facts`` when the plant has
    any, ``learning`` when the controller learns)."""

    plant_facts: Dict[str, Any]
    learning: LearningSummary


class RunRecord(TypedDict):
    """One run's row of metrics (``RunResult.metrics``, an entry of ``Comparison.runs()``):
    per state channel in the plant's order; a diverged run's tail values are None."""

    termination: Termination
    channels: List[str]
    tail_rms: List[Optional[float]]
    tail_max: List[Optional[float]]
    rms: List[float]
    iae: List[float]
    peak_input: float
    rms_input: float


class VariantRow(TypedDict):
    """One variant of a comparison: its runs on the evaluation seeds and at each corner."""

    name: str
    family: str
    learning: str
    knowledge: str
    lug_model: Optional[int]
    runs: List[RunRecord]
    corner_runs: List[List[RunRecord]]


class Skipped(TypedDict):
    """A catalogue variant left out, and why."""

    name: str
    reason: str


class _FamilyKeys(TypedDict):
    family: str


class Family(_FamilyKeys, total=False):
    """A tuned baseline's family (``pid`` with ``preview_steps``; ``smith-pi`` and ``lqi``
    with ``input_delay_estimate`` and, for the disturbance-observer variants, ``observer``)."""

    preview_steps: int
    input_delay_estimate: int
    observer: Dict[str, Any]


class Score(TypedDict):
    """A candidate's score: the objective, the worst tail RMS per channel, per condition."""

    objective: float
    worst: List[float]
    per_condition: List[List[float]]
    runs: int


class Protocol(TypedDict):
    """The tuning protocol."""

    targets: List[float]
    divergence_penalty: float


class Tuned(TypedDict):
    """A tuned baseline: its two parameters (a, ρ) per channel and how they were found."""

    name: str
    scenario: str
    fingerprint: str
    family: Family
    a: List[float]
    rho: List[float]
    score: Score
    conditions: List[str]
    seeds: List[int]
    protocol: Protocol
    candidates: int
    runs: int
    at_search_limit: List[bool]


class TuningRecord(TypedDict):
    """A tuning of the comparison, ``reused`` if read from a stored tuning."""

    tuned: Tuned
    reused: bool


class MarginCurve(TypedDict):
    """One variant's tail RMS per channel at each delay offset (None: diverged)."""

    name: str
    tail_rms: List[List[Optional[float]]]


class DelayMargin(TypedDict):
    """The delay-margin sweep of a comparison."""

    input_offsets: List[int]
    state_offsets: List[int]
    estimates: List[int]
    input: List[MarginCurve]
    state: List[MarginCurve]


class _ComparisonKeys(TypedDict):
    scenario: str
    steps: int
    seeds: List[int]
    tuning_seeds: List[int]
    declared: str
    corners: List[str]
    outside_declared: bool
    channels: List[str]
    units: List[str]
    input_unit: str
    variants: List[VariantRow]
    skipped: List[Skipped]
    tuning: List[TuningRecord]


class ComparisonData(_ComparisonKeys, total=False):
    """The comparison itself (``delay_margin`` when it was measured)."""

    delay_margin: DelayMargin


class ComparisonDocument(TypedDict):
    """``Comparison.document()``: ``compare.json``."""

    schema_version: int
    tool: Tool
    comparison: ComparisonData


class SoilCurve(TypedDict):
    """``soil_curve()``: the wheel–soil curve against slip, one float64 array per key."""

    slip: NDArray[np.float64]
    sinkage_m: NDArray[np.float64]
    drawbar_per_load: NDArray[np.float64]
    torque_per_load_radius: NDArray[np.float64]
    resistance_coefficient: NDArray[np.float64]


class StepInfo(TypedDict):
    """The ``info`` of ``Env.reset`` and ``Env.step``: the true tracking error ξ − ξ_d after
    the step, and the step index."""

    tracking_error: NDArray[np.float64]
    step: int
