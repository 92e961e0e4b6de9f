"""Issue 18 item 5: the results are typed (tdadp.types TypedDicts, checked here against real
results key by key, so the stubs cannot drift from the Rust side), comparisons and sweeps are
NumPy structured arrays with names, and pandas is built from those arrays."""

import csv
import io
import pickle
import typing

import numpy as np
import pytest

import tdadp
from tdadp import types


def check(value, hint, path="result"):
    """Fails unless ``value`` has exactly the shape of the type ``hint``: a TypedDict's
    required keys all present, no key it does not declare, every value of its type; lists,
    dicts, unions, Optional, Literal and NumPy arrays likewise. Returns nothing."""
    origin = typing.get_origin(hint)
    if hint is typing.Any:
        return
    if typing.is_typeddict(hint):
        assert isinstance(value, dict), f"{path}: {type(value).__name__}, expected a dict"
        declared = typing.get_type_hints(hint)
        missing = hint.__required_keys__ - value.keys()
        extra = value.keys() - declared.keys()
        assert not missing, f"{path}: keys {sorted(missing)} of {hint.__name__} missing"
        assert not extra, f"{path}: keys {sorted(extra)} not declared in {hint.__name__}"
        for k, v in value.items():
            check(v, declared[k], f"{path}.{k}")
        return
    if origin is typing.Union:
        errors = []
        for alternative in typing.get_args(hint):
            try:
                check(value, alternative, path)
                return
            except AssertionError as e:
                errors.append(str(e))
        raise AssertionError(f"{path}: none of {hint} fits: {errors}")
    if origin is typing.Literal:
        assert value in typing.get_args(hint), f"{path}: {value!r} not in {hint}"
        return
    if origin is list:
        assert isinstance(value, list), f"{path}: {type(value).__name__}, expected a list"
        (item,) = typing.get_args(hint)
        for i, v in enumerate(value):
            check(v, item, f"{path}[{i}]")
        return
    if origin is dict:
        assert isinstance(value, dict), f"{path}: {type(value).__name__}, expected a dict"
        key, item = typing.get_args(hint)
        for k, v in value.items():
            check(k, key, f"{path} key")
            check(v, item, f"{path}[{k!r}]")
        return
    if origin is np.ndarray:
        assert isinstance(value, np.ndarray), f"{path}: {type(value).__name__}, expected an array"
        (scalar,) = typing.get_args(typing.get_args(hint)[1])
        assert value.dtype == scalar, f"{path}: dtype {value.dtype}, expected {scalar}"
        return
    if hint is type(None):
        assert value is None, f"{path}: {value!r}, expected None"
        return
    # bool is an int in Python: an int field must not hold a bool, nor a float an int.
    assert type(value) is hint, f"{path}: {type(value).__name__} {value!r}, expected {hint.__name__}"


def short(preset, steps, **extra):
    o = {"steps": steps}
    o.update(extra)
    return tdadp.Scenario(preset, overrides=o)


@pytest.fixture(scope="module")
def comparison():
    # Two seeds and the corners, a fixed law and a tuned baseline: every part of compare.json
    # (a tuning record, corner runs) appears.
    return tdadp.compare(
        short("paper-pid", 300), seeds=2, variants=["feedforward-only", "pid"], progress=False
    )


SWEEP = """
base = "paper-pid"
[parameters]
steps = [300, 400]
"plant.soil.k_rc" = [0.06, 0.2]
description = ["plain", "with, a comma"]
[controllers]
pid = "paper-pid"
open = "open-loop"
"""


@pytest.fixture(scope="module")
def swept():
    return tdadp.sweep(SWEEP, jobs=2, progress=False)


@pytest.mark.parametrize("preset", ["paper", "paper-pid", "lq-check"])
def test_a_run_summary_and_metrics_are_their_typed_dicts(preset):
    r = tdadp.run(short(preset, 400))
    check(r.summary, types.Summary, "summary")
    check(r.metrics, types.RunRecord, "metrics")


def test_a_diverged_run_is_the_diverged_termination():
    r = tdadp.run(short("paper-pid", 400, **{"controller.kp": [1e9, 1e9]}))
    assert r.diverged
    check(r.summary, types.Summary, "summary")
    check(r.metrics, types.RunRecord, "metrics")
    assert r.summary["termination"]["status"] == "diverged"
    assert r.metrics["tail_rms"] == [None, None]


def test_a_comparison_document_and_rows_are_their_typed_dicts(comparison):
    doc = comparison.document()
    check(doc, types.ComparisonDocument, "document")
    assert doc["comparison"]["tuning"], "a tuned baseline's record was checked"
    for name, rows in comparison.runs().items():
        check(rows, typing.List[types.RunRecord], f"runs[{name}]")
    for name, rows in comparison.corner_runs().items():
        check(rows, typing.List[typing.List[types.RunRecord]], f"corner_runs[{name}]")


# A sweep's rows have no dict form: their types are the structured array's dtype, checked in
# test_a_sweep_as_numpy_types_its_columns.
def test_the_soil_curve_and_the_step_info_are_their_typed_dicts():
    check(tdadp.soil_curve("lunar", points=5), types.SoilCurve, "soil_curve")
    env = tdadp.envs.WMREnv("paper-pid")
    check(env.reset(seed=1)[1], types.StepInfo, "reset info")
    check(env.step(np.zeros(2))[4], types.StepInfo, "step info")


def test_the_checker_refuses_a_key_the_type_does_not_declare_or_lacks():
    r = tdadp.run(short("paper-pid", 100))
    m = dict(r.metrics)
    m["new_key"] = 1.0
    with pytest.raises(AssertionError, match="new_key"):
        check(m, types.RunRecord)
    del m["new_key"], m["rms"]
    with pytest.raises(AssertionError, match="rms"):
        check(m, types.RunRecord)
    with pytest.raises(AssertionError, match="expected float"):
        check({**r.metrics, "peak_input": 10}, types.RunRecord)


def test_a_comparison_as_numpy_has_the_csv_columns_and_values(comparison):
    a = comparison.to_numpy()
    header = comparison.csv().splitlines()[0].split(",")
    assert list(a.dtype.names) == header
    assert a.dtype["seed"] == np.int64 and a.dtype["schema_version"] == np.int64
    assert a.dtype["tail_rms_v"] == np.float64 and a.dtype["variant"].kind == "U"
    # One row per variant, delay condition (the scenario's and each corner) and seed.
    runs, corners = comparison.runs(), comparison.corner_runs()
    assert len(a) == sum(len(runs[v]) + sum(map(len, corners[v])) for v in comparison.variants)
    # The rows are the runs' own values, bit for bit.
    first = runs[comparison.variants[0]]
    rows = a[(a["variant"] == comparison.variants[0]) & (a["delays"] == "scenario")]
    # (compare.csv zips a variant's runs with the seeds: a deterministic scenario may hold
    # fewer runs than seeds.)
    assert len(rows) == len(first) and list(rows["seed"]) == comparison.seeds[: len(first)]
    for row, run in zip(rows, first):
        assert row["rms_v"] == run["rms"][0] and row["peak_input"] == run["peak_input"]


def test_a_sweep_as_numpy_types_its_columns(swept):
    a = swept.to_numpy()
    header = swept.csv().splitlines()[0].split(",")
    assert list(a.dtype.names) == header and len(a) == len(swept) == 16
    assert a.dtype["run"] == np.int64 and a.dtype["steps"] == np.int64
    assert a.dtype["plant.soil.k_rc"] == np.float64
    assert a.dtype["description"].kind == "U" and a.dtype["controller"].kind == "U"
    assert set(a["description"]) == {"plain", "with, a comma"}
    assert a.dtype["steps_run"] == np.int64 and a.dtype["diverged_step"] == np.float64
    np.testing.assert_array_equal(a["run"], np.arange(16))
    assert set(a["controller"]) == {"pid", "open"}
    # A completed run has no divergence step (NaN, as pandas reads the empty field).
    done = a["termination"] == "completed"
    assert done.any() and np.isnan(a["diverged_step"][done]).all()


def test_a_run_as_numpy_is_its_trajectory():
    r = tdadp.run(short("paper-pid", 200))
    a = r.to_numpy()
    assert list(a.dtype.names) == r.columns and len(a) == 200
    for j, name in enumerate(r.columns):
        assert a[name].tobytes() == np.ascontiguousarray(r.data[:, j]).tobytes()


def same_as_csv(array, text):
    """Every field of the CSV ``text`` equals the array's value: numbers parsed by ``float``
    (exact: the CSV prints floats shortest round-trip; an empty field is NaN), the rest as
    strings. Needs no pandas."""
    rows = list(csv.reader(io.StringIO(text)))
    assert tuple(rows[0]) == array.dtype.names and len(rows) - 1 == len(array)
    for i, fields in enumerate(rows[1:]):
        for name, field in zip(rows[0], fields):
            value = array[name][i]
            where = f"row {i}, {name}"
            if array.dtype[name].kind in "fi":
                want = float(field) if field else np.nan
                assert float(value) == want or (np.isnan(want) and np.isnan(value)), where
            elif array.dtype[name].kind == "b":
                assert str(bool(value)).lower() == field, where
            else:
                assert str(value) == field, where


@pytest.mark.parametrize("which", ["comparison", "sweep"])
def test_the_arrays_hold_the_csv_values(which, comparison, swept):
    result = comparison if which == "comparison" else swept
    same_as_csv(result.to_numpy(), result.csv())


@pytest.mark.parametrize("which", ["comparison", "sweep"])
def test_to_pandas_from_the_arrays_equals_the_csv_path(which, comparison, swept):
    pd = pytest.importorskip("pandas")
    result = comparison if which == "comparison" else swept
    new = tdadp.to_pandas(result)
    # today's path. The CSV's floats are printed shortest round-trip, and pandas reads them
    # back exactly (its default parser since pandas 3): the values must be equal, bit for bit.
    old = pd.read_csv(io.StringIO(result.csv()))
    assert list(new.columns) == list(old.columns) and len(new) == len(old)
    for col in old.columns:
        a, b = new[col].to_numpy(), old[col].to_numpy()
        if b.dtype.kind in "fi":
            # pandas infers int64 for a float column whose every value is integral
            # (peak_input at saturation, 10): the values are compared, not the dtype.
            np.testing.assert_array_equal(a.astype(np.float64), b.astype(np.float64), err_msg=col)
        else:
            assert [str(x) for x in a] == [str(x) for x in b], col


def test_to_pandas_of_a_run_is_its_trajectory():
    pd = pytest.importorskip("pandas")
    r = tdadp.run(short("paper-pid", 200))
    df = tdadp.to_pandas(r)
    assert list(df.columns) == r.columns
    assert df.to_numpy().tobytes() == r.data.tobytes()


@pytest.mark.parametrize("preset", [name for name, _ in tdadp.scenario.list()])
def test_a_scenario_pickles_through_its_table(preset):
    s = tdadp.Scenario(preset)
    assert pickle.loads(pickle.dumps(s)).to_toml() == s.to_toml()


def test_unknown_override_keywords_of_scenario_load_are_refused_by_name():
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.scenario.load("paper-pid", plant__soil__k_rcc=0.2)
    assert e.value.key == "plant.soil.k_rcc"
    assert tdadp.scenario.load("paper-pid", plant__soil__k_rc=0.2).to_dict()["plant"]["soil"][
        "k_rc"
    ] == 0.2
