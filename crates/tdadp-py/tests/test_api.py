"""The library from Python: runs, scenarios, errors naming the key, the LQ check, figures,
comparisons and sweeps."""

import numpy as np
import pytest

import tdadp


def short(preset="paper", steps=2000, **extra):
    o = {"steps": steps}
    o.update(extra)
    return tdadp.Scenario(preset, overrides=o)


def test_run_gives_the_trajectory_as_arrays_and_the_summary_as_a_dict():
    r = tdadp.run(short(), seed=3)
    assert not r.diverged and r.steps_run == 2000
    assert r.columns[:4] == ["step", "t_s", "v", "omega"]
    assert r.data.shape == (2000, len(r.columns)) and r.data.dtype == np.float64
    np.testing.assert_array_equal(r.column("step"), np.arange(2000.0))
    s = r.summary
    assert s["scenario"] == "paper" and s["seed"] == 3 and s["steps_run"] == 2000
    assert s["termination"]["status"] == "completed"
    m = r.metrics
    assert len(m["tail_rms"]) == 2 and all(x > 0 for x in m["tail_rms"])
    assert set(r.weights) >= {"critic", "action", "identifier"}
    assert all(isinstance(w, np.ndarray) for w in r.weights["critic"])
    with pytest.raises(tdadp.ScenarioError) as e:
        r.column("nope")
    assert e.value.key == "nope"


def test_a_run_repeats_bit_for_bit_and_the_seed_matters():
    a = tdadp.run("paper-noise", seed=5, overrides={"steps": 1500})
    b = tdadp.run(tdadp.Scenario("paper-noise", overrides={"steps": 1500, "seed": 5}))
    assert a.data.tobytes() == b.data.tobytes()
    c = tdadp.run("paper-noise", seed=6, overrides={"steps": 1500})
    assert a.data.tobytes() != c.data.tobytes()


def test_scenarios_from_presets_toml_and_dicts_are_the_same_scenario():
    s = tdadp.Scenario("paper")
    assert s.name == "paper" and s.steps == 20000 and s.controller == "adp-tracker"
    from_dict = tdadp.Scenario(s.to_dict())
    from_text = tdadp.Scenario.from_toml(s.to_toml())
    assert from_dict.to_toml() == s.to_toml() == from_text.to_toml()
    shown = tdadp.Scenario.from_toml(tdadp.scenario.show("paper-hill"))
    assert shown.to_toml() == tdadp.Scenario("paper-hill").to_toml()
    names = [n for n, _ in tdadp.scenario.list()]
    assert names[0] == "paper" and "lq-check" in names and "paper-noise" in names
    assert s.warnings and s.warnings[0][0].startswith("controller.identifier_rate")


@pytest.mark.parametrize(
    "source, overrides, key",
    [
        ("paper", {"plant.soil.k_rcc": 0.2}, "plant.soil.k_rcc"),
        ("paper", {"plant.mass_kg": -1.0}, "plant.mass_kg"),
        ("paper", {"steps": 0}, "steps"),
        ("no-such-preset", None, "scenario"),
        ({"schema": 2, "plant": {"kind": "wmr"}, "controller": {"kind": "nope"}}, None, "controller.kind"),
    ],
)
def test_errors_are_scenario_errors_naming_the_key(source, overrides, key):
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.run(source, overrides=overrides)
    assert isinstance(e.value, ValueError)
    assert e.value.key == key, str(e.value)
    assert key in str(e.value)


def dare(a, b, q, r, iterations=20000):
    """The discrete algebraic Riccati solution by value iteration (independent of the library)."""
    p = q.copy()
    for _ in range(iterations):
        k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        p_next = a.T @ p @ a - a.T @ p @ b @ k + q
        if np.max(np.abs(p_next - p)) < 1e-15 * np.max(np.abs(p)):
            p = p_next
            break
        p = p_next
    return p, np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


def test_the_lq_check_learns_the_riccati_p_and_k():
    r = tdadp.run("lq-check")
    a = np.array([[1.0, 0.1], [0.0, 1.0]])
    b = np.array([[0.0], [0.1]])
    p, k = dare(a, b, np.eye(2), np.eye(1))
    # docs/method.md §3 measures 2.1e-13 (P) and 6.0e-13 (K) relative errors at 20,000 steps;
    # 1e-9 leaves room for summation order, far below an unconverged learner (> 1e-3).
    assert r.value_matrix.shape == (2, 2) and r.gain.shape == (1, 2)
    assert np.linalg.norm(r.value_matrix - p) / np.linalg.norm(p) < 1e-9
    assert np.linalg.norm(r.gain - k) / np.linalg.norm(k) < 1e-9
    assert tdadp.run(short("paper-pid", 100)).value_matrix is None


def test_plot_and_save_write_the_figures_of_the_command_line(tmp_path):
    r = tdadp.run(short(steps=1000))
    files = r.plot(tmp_path / "figs")
    names = sorted(p.name for p in map(__import__("pathlib").Path, files))
    assert names == ["path.png", "states.png", "torques.png", "weights.png"]
    for f in files:
        assert open(f, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    out = r.save(tmp_path / "run")
    for f in ["scenario.toml", "trajectory.csv", "summary.json", "weights.json", "states.png"]:
        assert (tmp_path / "run" / f).is_file(), f
    again = tdadp.run(tdadp.Scenario(str(tmp_path / "run" / "scenario.toml")))
    assert again.data.tobytes() == r.data.tobytes()
    assert str(out).endswith("run")


def test_to_pandas_when_pandas_is_installed():
    pd = pytest.importorskip("pandas")
    r = tdadp.run(short(steps=200))
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == r.columns


def test_compare_gives_the_table_rows_and_overlays(tmp_path):
    c = tdadp.compare(
        short("paper-pid", 1500), seeds=2, variants=["feedforward-only"], corners=False, progress=False
    )
    assert c.variants == ["feedforward-only"] and c.seeds == [1, 2]
    assert "feedforward-only" in c.markdown()
    assert c.csv().splitlines()[0].startswith("variant,")
    runs = c.runs()["feedforward-only"]
    assert len(runs) == 2 and runs[0]["termination"]["status"] == "completed"
    assert c.document()["comparison"]["scenario"] == "paper-pid"
    files = c.plot(tmp_path)
    assert files and all(open(f, "rb").read(4) == b"\x89PNG" for f in files)
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.compare(short("paper-pid", 100), variants=["nope"], progress=False)
    assert e.value.key == "variants"


SWEEP = """
base = "paper-pid"
[parameters]
steps = [300, 600]
"plant.soil.k_rc" = [0.06, 0.1, 0.2]
"""


def test_a_sweep_is_the_same_bytes_whatever_the_jobs(tmp_path):
    one = tdadp.sweep(SWEEP, jobs=1, progress=False)
    two = tdadp.sweep(SWEEP, jobs=2, progress=False)
    assert len(one) == 6
    assert one.csv() == two.csv()
    lines = one.csv().splitlines()
    assert len(lines) == 7 and "plant.soil.k_rc" in lines[0]
    assert "pid" in one.aggregate()
    path = tmp_path / "s.toml"
    path.write_text(SWEEP)
    assert tdadp.sweep(str(path), jobs=2, progress=False).csv() == one.csv()
    with pytest.raises(tdadp.ScenarioError):
        tdadp.sweep('base = "paper-pid"\n[parameters]\n"plant.nope" = [1, 2]\n', progress=False)
