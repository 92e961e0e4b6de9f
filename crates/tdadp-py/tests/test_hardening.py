"""Issue 21 from Python: no argument crashes the interpreter, every entry point is under the
library's budgets, and Ctrl-C interrupts long work within 0.2 s."""

import os
import signal
import threading
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tdadp
from tdadp import _tdadp


def deep(n):
    d = {}
    for _ in range(n):
        d = {"plant": d}
    return d


def cyclic_dict():
    d = {"schema": 2}
    d["plant"] = d
    return d


def cyclic_list():
    a = [1.0]
    a.append(a)
    return a


# Each of these segfaulted the interpreter (defect 1): a cycle or 5,000 levels of nesting.
@pytest.mark.parametrize("make", [cyclic_dict, lambda: deep(5000)])
def test_a_cyclic_or_deep_scenario_dict_is_a_scenario_error(make):
    with pytest.raises(tdadp.ScenarioError, match="nested more than"):
        tdadp.run(make())
    with pytest.raises(tdadp.ScenarioError, match="nested more than"):
        tdadp.Scenario(make())


@pytest.mark.parametrize("value", [cyclic_list, cyclic_dict, lambda: deep(5000)])
def test_cyclic_or_deep_overrides_draws_and_controller_tables_are_scenario_errors(value):
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.Scenario("paper-pid", overrides={"plant.mass_kg": value()})
    assert e.value.key.startswith("plant.mass_kg")
    with pytest.raises(tdadp.ScenarioError):
        _tdadp.VectorEnv("paper-pid", 1, draws={"plant.mass_kg": value()})
    env = _tdadp.Env("paper-pid")
    with pytest.raises(tdadp.ScenarioError):
        _tdadp.BuiltinPolicy(env, value())


def test_an_int_beyond_i64_is_a_scenario_error_naming_the_key():
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.Scenario("paper-pid", overrides={"seed": 2**70})
    assert e.value.key == "seed"


# Defect 2: seeds=10**12 aborted on an 8 TB allocation, 2**64 - 1 raised PanicException.
@pytest.mark.parametrize("seeds", [0, 1001, 10**12, 2**64 - 1])
def test_compare_and_evaluate_seed_counts_are_within_the_budget(seeds):
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.compare("paper-pid", seeds=seeds, progress=False)
    assert e.value.key == "seeds"
    with pytest.raises(tdadp.ScenarioError) as e:
        _tdadp.EvaluationPlan("paper-pid", seeds=seeds)
    assert e.value.key == "seeds"


def test_evaluation_seeds_that_would_wrap_past_i64_are_refused():
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.compare("paper-pid", seeds=2, seed=2**63 - 1, progress=False)
    assert e.value.key == "seed"


# Defect 3: 10**6 environments aborted at 3 GB; 256 at the largest delay bound aborted.
def test_the_vector_environment_count_and_memory_are_within_the_budget():
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.envs.WMRVectorEnv(10**6, "paper-pid")
    assert e.value.key == "num_envs"
    big_delay = {"plant.delay.input_max": 100_000}
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.envs.WMRVectorEnv(256, "paper-pid", overrides=big_delay)
    assert e.value.key == "num_envs" and "budget" in str(e.value)
    assert tdadp.envs.WMRVectorEnv(4, "paper-pid").num_envs == 4



# Issue 18 item 5: an unknown keyword argument of an environment (a misspelt `overides=`) was
# swallowed by the vector environment; both environments now refuse it, naming it, also
# through Gymnasium's `make` and `make_vec` (which pass their kwargs on).
@pytest.mark.parametrize(
    "make",
    [
        lambda **kw: tdadp.envs.WMREnv("paper-pid", **kw),
        lambda **kw: tdadp.envs.WMRVectorEnv(2, "paper-pid", **kw),
        lambda **kw: __import__("gymnasium").make("tdadp/WMR-v0", scenario="paper-pid", **kw),
        lambda **kw: __import__("gymnasium").make_vec(
            "tdadp/WMR-v0", num_envs=2, scenario="paper-pid", **kw
        ),
    ],
)
def test_unknown_keyword_arguments_of_the_environments_are_refused_by_name(make):
    with pytest.raises(tdadp.ScenarioError) as e:
        make(overides={"steps": 10})
    assert e.value.key == "overides" and "overides" in str(e.value)

def test_sweep_jobs_are_capped():
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.sweep("base = 'open-loop'\n[controllers]\na = 'open-loop'\n", jobs=10**6)
    assert e.value.key == "jobs"


def interrupt_after(delay_s):
    """Sends SIGINT to this process after `delay_s`; returns a list that gets the time sent.

    Python's own SIGINT handler is installed first: a process started in the background of a
    non-interactive shell inherits SIGINT ignored, and the signal would then never arrive (the
    loop below waiting for it would run forever)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    sent = []

    def fire():
        time.sleep(delay_s)
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=fire, daemon=True).start()
    return sent


# Defect: Ctrl-C did nothing until the Rust call returned (13.8 s late on run, 31 s on
# compare). The bound: KeyboardInterrupt within 0.2 s of the signal.
@pytest.mark.parametrize(
    "work",
    [
        lambda: tdadp.run("paper", overrides={"steps": 2_000_000}, record=False),
        lambda: tdadp.compare("paper", seeds=3, progress=False),
        lambda: tdadp.sweep(
            "base = 'paper'\nsamples = 1\nsweep_seed = 0\ntrajectories = false\n"
            "[parameters]\nsteps = [1000000]\nseed = { range = [0, 8] }\n"
            "[controllers]\na = 'paper'\n",
            progress=False,
        ),
    ],
    ids=["run", "compare", "sweep"],
)
def test_ctrl_c_interrupts_long_work_within_0_2_s(work):
    sent = interrupt_after(0.5)
    with pytest.raises(KeyboardInterrupt):
        work()
    late = time.monotonic() - sent[0]
    assert late < 0.2, f"KeyboardInterrupt {late:.3f} s after the signal"
    # The cancellation is over: the next call runs.
    assert tdadp.run("paper-pid", overrides={"steps": 100}).steps_run == 100


def test_ctrl_c_interrupts_a_vector_step_loop_within_0_2_s():
    import numpy as np

    env = tdadp.envs.WMRVectorEnv(64, "paper-pid")
    env.reset(seed=0)
    actions = np.zeros((64, 2))
    sent = interrupt_after(0.3)
    with pytest.raises(KeyboardInterrupt):
        while True:
            env.step(actions)
    assert time.monotonic() - sent[0] < 0.2


# Any nesting of Python values as a scenario, an override or draws: a result or a
# ScenarioError (or TypeError for a type the API does not take), never a crash.
leaves = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
trees = st.recursive(
    leaves,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.tuples(inner, inner),
        st.dictionaries(st.text(max_size=6), inner, max_size=4),
    ),
    max_leaves=40,
)
keys = st.sampled_from(
    ["plant.mass_kg", "steps", "seed", "controller", "plant", "controller.kp", "x.y", ""]
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario=trees, key=keys, value=trees)
def test_any_python_tree_as_an_argument_is_a_result_or_a_clean_error(scenario, key, value):
    for call in (
        lambda: tdadp.Scenario(scenario),
        lambda: tdadp.Scenario("paper-pid", overrides={key: value}),
        lambda: _tdadp.VectorEnv("open-loop", 1, draws={key: value}),
        lambda: _tdadp.EvaluationPlan("open-loop", seeds=1, overrides={key: value}),
    ):
        try:
            call()
        except (tdadp.ScenarioError, TypeError, OverflowError):
            pass


# Low defects: `seed=-1` raised OverflowError (not the documented ScenarioError); stepping
# the vector environment before reset() silently reset it (Gymnasium raises).
@pytest.mark.parametrize("seed", [-1, 2**63, 2**64, True, "3", 1.5])
def test_a_bad_seed_is_a_scenario_error_naming_seed(seed):
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.run("paper-pid", seed=seed, overrides={"steps": 10})
    assert e.value.key == "seed"
    with pytest.raises(tdadp.ScenarioError) as e:
        _tdadp.Env("paper-pid").reset(seed)
    assert e.value.key == "seed"


def test_the_vector_environment_must_be_reset_before_it_steps():
    import numpy as np

    core = _tdadp.VectorEnv("paper-pid", 2)
    with pytest.raises(tdadp.ScenarioError, match="reset"):
        core.step(np.zeros((2, 2)))
    core.reset(0)
    core.step(np.zeros((2, 2)))


def test_initial_weights_are_refused_by_python_at_once():
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.Scenario("paper", overrides={"controller.initial_weights": "w.json"})
    assert e.value.key == "controller.initial_weights"
