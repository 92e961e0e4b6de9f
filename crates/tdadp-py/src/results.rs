//! Runs, comparisons and sweeps, and their results.

use crate::convert::{error_for, json_to_py, scenario_error};
use crate::{Printed, Scenario, resolve};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tdadp::experiment::Progress;
use tdadp::experiment::compare::{
    self as lib_compare, CompareOptions, Comparison as LibComparison,
};
use tdadp::experiment::sweep::{Sweep, SweepRow, aggregate};
use tdadp::experiment::{self, ControllerSource, RunOptions, RunSummary};
use tdadp::scenario::{CheckedScenario, Scenario as LibScenario, presets};
use tdadp::sim::RunResult as LibRun;

/// An output error as a Python OSError.
fn os_error(e: impl std::fmt::Display) -> PyErr {
    pyo3::exceptions::PyOSError::new_err(e.to_string())
}

/// A finished run: the trajectory as NumPy arrays, the summary as a dict, the learned weights,
/// and the figures of the command line.
#[pyclass(module = "tdadp", frozen)]
pub struct RunResult {
    pub(crate) checked: CheckedScenario,
    pub(crate) result: LibRun,
    pub(crate) summary: RunSummary,
}

impl RunResult {
    pub(crate) fn new(checked: CheckedScenario, result: LibRun) -> Self {
        RunResult {
            summary: RunSummary::of(&result),
            checked,
            result,
        }
    }

    /// A matrix of the controller report at a dotted path (`critic.value_matrix`).
    fn report_matrix<'py>(
        &self,
        py: Python<'py>,
        path: &[&str],
    ) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let mut v = self.result.report.0.get(path[0]);
        for p in &path[1..] {
            v = v.and_then(|x| x.get(*p));
        }
        let Some(rows) = v.and_then(|x| x.as_array()) else {
            return Ok(None);
        };
        let rows: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| {
                r.as_array()
                    .map(|c| c.iter().filter_map(|x| x.as_f64()).collect())
                    .unwrap_or_default()
            })
            .collect();
        Ok(Some(
            PyArray2::from_vec2(py, &rows)
                .map_err(|e| error_for(&path.join("."), e.to_string()))?,
        ))
    }
}

#[pymethods]
impl RunResult {
    /// The trajectory's column names (as `trajectory.csv`).
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.result
            .trajectory
            .as_ref()
            .map(|t| t.columns.clone())
            .unwrap_or_default()
    }

    /// The trajectory, one row per recorded step (rows × columns), float64.
    #[getter]
    fn data<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let Some(t) = &self.result.trajectory else {
            return Ok(PyArray2::zeros(py, [0, 0], false));
        };
        let cols = t.columns.len();
        PyArray1::from_slice(py, &t.data).reshape([t.len(), cols])
    }

    /// One column of the trajectory by name.
    fn column<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let t = self.result.trajectory.as_ref();
        match t.and_then(|t| t.column(name)) {
            Some(c) => Ok(PyArray1::from_vec(py, c)),
            None => Err(error_for(
                name,
                format!("a column of the trajectory: {}", self.columns().join(", ")),
            )),
        }
    }

    /// `summary.json` as a dict.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &tdadp_output::run::summary(&self.checked, &self.result))
    }

    /// The run's row of metrics (tail RMS and max, whole-run RMS and IAE per channel, input
    /// effort, termination) as a dict: what `compare` and `sweep` tabulate.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &serde_json::to_value(&self.summary).unwrap_or_default())
    }

    /// The learned weights: network → one array per channel (empty for a fixed law).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if let Some(w) = &self.result.weights {
            for (k, channels) in &w.0 {
                let arrays: Vec<_> = channels
                    .iter()
                    .map(|c| PyArray1::from_slice(py, c))
                    .collect();
                d.set_item(k, PyList::new(py, arrays)?)?;
            }
        }
        Ok(d)
    }

    /// The learned value matrix P (J = xᵀPx) of a quadratic critic (the LQ check), else None.
    #[getter]
    fn value_matrix<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        self.report_matrix(py, &["critic", "value_matrix"])
    }

    /// The learned gain K (u = −Kx) of a linear action network (the LQ check), else None.
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        self.report_matrix(py, &["action", "gain"])
    }

    /// Whether the run diverged.
    #[getter]
    fn diverged(&self) -> bool {
        self.result.termination.diverged()
    }

    /// Steps that ran.
    #[getter]
    fn steps_run(&self) -> usize {
        self.result.termination.steps_run()
    }

    /// The scenario that ran (with its seed).
    #[getter]
    fn scenario(&self) -> Scenario {
        Scenario {
            checked: self.checked.clone(),
        }
    }

    /// Draws the run's figures (`states.png`, `path.png`, `torques.png`, `weights.png`, as the
    /// command line) into `directory` (created if needed); SVG copies too if `svg`. Returns
    /// the files written.
    #[pyo3(signature = (directory, *, svg=false))]
    fn plot(&self, py: Python<'_>, directory: PathBuf, svg: bool) -> PyResult<Vec<PathBuf>> {
        let Some(t) = &self.result.trajectory else {
            return Err(error_for(
                "record",
                "a recorded run (run(..., record=True))",
            ));
        };
        std::fs::create_dir_all(&directory).map_err(os_error)?;
        let name = self.checked.scenario().name.clone();
        py.detach(|| tdadp_output::figures::draw_run(t, &directory, &name, svg))
            .map_err(os_error)?;
        let stems = tdadp_output::figures::run_figures(t, &name);
        let mut out = Vec::new();
        for (stem, _) in stems {
            out.push(directory.join(format!("{stem}.png")));
            if svg {
                out.push(directory.join(format!("{stem}.svg")));
            }
        }
        Ok(out)
    }

    /// Writes the run's folder as `tdadp run --out` does (scenario.toml, trajectory.csv,
    /// summary.json, weights.json, figures), atomically; `force` replaces a folder tdadp wrote.
    #[pyo3(signature = (directory, *, svg=false, force=false))]
    fn save(
        &self,
        py: Python<'_>,
        directory: PathBuf,
        svg: bool,
        force: bool,
    ) -> PyResult<PathBuf> {
        py.detach(|| {
            tdadp_output::run::write_run(&directory, &self.checked, &self.result, svg, force)
        })
        .map_err(os_error)
    }

    /// The trajectory as a NumPy structured array: one float64 field per column (named as
    /// `trajectory.csv`'s), one row per recorded step.
    fn to_numpy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::arrays::trajectory(self.result.trajectory.as_ref()).into_numpy(py)
    }

    /// As a pandas DataFrame (needs pandas; `tdadp.to_pandas`).
    fn to_pandas<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        slf.py()
            .import("tdadp")?
            .getattr("to_pandas")?
            .call1((slf,))
    }

    fn __repr__(&self) -> String {
        format!(
            "RunResult(scenario={:?}, steps_run={}, diverged={})",
            self.checked.scenario().name,
            self.steps_run(),
            self.diverged()
        )
    }
}

/// Runs a scenario to the end (the interpreter detached) and returns its result.
#[pyfunction]
#[pyo3(signature = (scenario=None, *, seed=None, overrides=None, record=true, progress=false))]
fn run(
    py: Python<'_>,
    scenario: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
    record: bool,
    progress: bool,
) -> PyResult<RunResult> {
    let checked = resolve(scenario, crate::convert::seed_arg(seed)?, overrides)?;
    let options = RunOptions {
        record,
        weights: None,
    };
    let printed = Printed::new(&format!("run {}", checked.scenario().name), progress);
    let out = crate::interruptible(py, || {
        experiment::run_with_progress(&checked, &ControllerSource::Scenario, &options, &printed)
    })?
    .map_err(scenario_error)?;
    Ok(RunResult::new(checked, out.result))
}

/// A comparison of controllers on one scenario: the table, its CSV, the document of
/// `compare.json`, the overlays.
#[pyclass(module = "tdadp", frozen)]
pub struct Comparison {
    pub(crate) checked: CheckedScenario,
    pub(crate) comparison: LibComparison,
}

#[pymethods]
impl Comparison {
    /// The table as markdown (`compare.md`), with the ranking and the verdict.
    fn markdown(&self) -> String {
        self.comparison.markdown()
    }

    /// `compare.csv`: one row per variant.
    fn csv(&self) -> String {
        tdadp_output::compare::csv(&self.comparison)
    }

    /// `compare.json` as a dict.
    fn document<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &tdadp_output::compare::document(&self.comparison))
    }

    /// The variants' names, in table order.
    #[getter]
    fn variants(&self) -> Vec<String> {
        self.comparison
            .variants
            .iter()
            .map(|v| v.name.clone())
            .collect()
    }

    /// The evaluation seeds.
    #[getter]
    fn seeds(&self) -> Vec<u64> {
        self.comparison.seeds.clone()
    }

    /// Per variant, its run rows (one metrics dict per evaluation seed).
    fn runs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for v in &self.comparison.variants {
            let rows = serde_json::to_value(&v.runs).unwrap_or_default();
            d.set_item(&v.name, json_to_py(py, &rows)?)?;
        }
        Ok(d)
    }

    /// Per variant, the run rows at each corner of the declared delays.
    fn corner_runs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for v in &self.comparison.variants {
            let rows = serde_json::to_value(&v.corner_runs).unwrap_or_default();
            d.set_item(&v.name, json_to_py(py, &rows)?)?;
        }
        Ok(d)
    }

    /// Draws the overlays (every variant's states, errors and inputs, mean over the seeds)
    /// into `directory`. Returns the files written.
    fn plot(&self, py: Python<'_>, directory: PathBuf) -> PyResult<Vec<PathBuf>> {
        std::fs::create_dir_all(&directory).map_err(os_error)?;
        py.detach(|| {
            let mut out = Vec::new();
            for (stem, fig) in tdadp_output::compare::overlays(&self.comparison) {
                let path = directory.join(format!("{stem}.png"));
                fig.draw(&path, tdadp_output::Format::Png)
                    .map_err(os_error)?;
                out.push(path);
            }
            Ok(out)
        })
    }

    /// Writes the comparison's folder as `tdadp compare --out` does.
    #[pyo3(signature = (directory, *, force=false))]
    fn save(&self, py: Python<'_>, directory: PathBuf, force: bool) -> PyResult<PathBuf> {
        py.detach(|| {
            tdadp_output::compare::write_comparison(
                &directory,
                &self.checked,
                &self.comparison,
                force,
            )
        })
        .map_err(os_error)
    }

    /// The rows of `compare.csv` as a NumPy structured array with its columns (strings for
    /// the names, int64 `seed` and `schema_version`, float64 metrics with NaN where the CSV
    /// field is empty), built from the comparison's values.
    fn to_numpy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::arrays::comparison(&self.comparison).into_numpy(py)
    }

    /// As a pandas DataFrame (needs pandas; `tdadp.to_pandas`).
    fn to_pandas<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        slf.py()
            .import("tdadp")?
            .getattr("to_pandas")?
            .call1((slf,))
    }

    fn __repr__(&self) -> String {
        format!(
            "Comparison(scenario={:?}, variants={:?}, seeds={:?})",
            self.comparison.scenario,
            self.variants(),
            self.comparison.seeds
        )
    }
}

/// Compares the catalogue's controllers (or the named `variants`) on a scenario over `seeds`
/// evaluation seeds, tuning the baselines by the protocol (progress on standard error).
#[pyfunction]
#[pyo3(signature = (scenario=None, *, seeds=1, variants=None, corners=true, seed=None, overrides=None, record_every=10, progress=true))]
#[allow(clippy::too_many_arguments)]
fn compare(
    py: Python<'_>,
    scenario: Option<&Bound<'_, PyAny>>,
    seeds: usize,
    variants: Option<Vec<String>>,
    corners: bool,
    seed: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
    record_every: usize,
    progress: bool,
) -> PyResult<Comparison> {
    let checked = resolve(scenario, crate::convert::seed_arg(seed)?, overrides)?;
    let options = CompareOptions {
        seeds,
        only: variants,
        corners,
        record_every,
        ..CompareOptions::default()
    };
    let printed = Printed::new(&format!("compare {}", checked.scenario().name), progress);
    let comparison = crate::interruptible(py, || {
        lib_compare::compare_with_progress(&checked, &options, &printed)
    })?
    .map_err(scenario_error)?;
    Ok(Comparison {
        checked,
        comparison,
    })
}

/// A finished sweep: `results.csv` and its aggregate table.
#[pyclass(module = "tdadp", frozen)]
pub struct SweepResult {
    header: String,
    /// How many swept keys (columns after `run` and `controller`).
    swept_keys: usize,
    rows: Vec<SweepRow>,
}

#[pymethods]
impl SweepResult {
    /// `results.csv`: a header and one row per run, in run order.
    fn csv(&self) -> String {
        let mut s = self.header.clone();
        s.push('\n');
        for r in &self.rows {
            s.push_str(&r.line);
            s.push('\n');
        }
        s
    }

    /// Mean, median and worst of every tail metric per controller, as markdown.
    fn aggregate(&self) -> String {
        aggregate(&self.header, self.rows.iter())
    }

    /// The rows of `results.csv` as a NumPy structured array with its columns (`run` and
    /// `steps_run` int64, `controller` and `termination` strings, each swept key typed by its
    /// values, the metrics float64 with NaN where the CSV field is empty).
    fn to_numpy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::arrays::sweep(&self.header, self.swept_keys, &self.rows).into_numpy(py)
    }

    /// As a pandas DataFrame (needs pandas; `tdadp.to_pandas`).
    fn to_pandas<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        slf.py()
            .import("tdadp")?
            .getattr("to_pandas")?
            .call1((slf,))
    }

    /// Number of runs.
    fn __len__(&self) -> usize {
        self.rows.len()
    }

    /// Draws the sweep's figures (tail RMS against every numeric key) into `directory`.
    fn plot(&self, py: Python<'_>, directory: PathBuf) -> PyResult<Vec<PathBuf>> {
        std::fs::create_dir_all(&directory).map_err(os_error)?;
        let csv = self.csv();
        py.detach(|| {
            let mut out = Vec::new();
            for (stem, fig) in tdadp_output::figures::sweep_figures(&csv) {
                let path = directory.join(format!("{stem}.png"));
                fig.draw(&path, tdadp_output::Format::Png)
                    .map_err(os_error)?;
                out.push(path);
            }
            Ok(out)
        })
    }
}

/// Runs a sweep: `definition` is a sweep file's path or its TOML text (docs/sweeps.md); base
/// and controller scenarios are presets or files relative to the sweep file. `jobs` worker
/// threads (0: one per core); the rows are the same bytes whatever `jobs`.
#[pyfunction]
#[pyo3(signature = (definition, *, jobs=0, progress=true))]
fn sweep(py: Python<'_>, definition: &str, jobs: usize, progress: bool) -> PyResult<SweepResult> {
    tdadp::budget::check_jobs("jobs", jobs).map_err(scenario_error)?;
    let (text, origin, dir) = if Path::new(definition).is_file() {
        let text =
            tdadp::budget::read_file(Path::new(definition), tdadp::budget::SCENARIO_FILE_BYTES)
                .map_err(os_error)?;
        let dir = Path::new(definition)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        (text, definition.to_string(), dir)
    } else {
        (
            definition.to_string(),
            "<sweep>".to_string(),
            PathBuf::from("."),
        )
    };
    let load = |name: &str| -> Result<LibScenario, tdadp::error::ConfigError> {
        if let Some(p) = presets::find(name) {
            return p.load();
        }
        let path = dir.join(name);
        let text =
            tdadp::budget::read_file(&path, tdadp::budget::SCENARIO_FILE_BYTES).map_err(|e| {
                tdadp::error::ConfigError::invalid(
                    "base",
                    name,
                    format!("a preset or a readable file ({})", e.reason),
                )
            })?;
        LibScenario::from_toml(&text, &path.display().to_string(), &[])
    };
    let sweep = Sweep::from_toml(&text, &origin, &load).map_err(scenario_error)?;
    let total = sweep.total();
    sweep.validate(0..total).map_err(scenario_error)?;
    let printed = Printed::new("sweep", progress);
    printed.start(total as u64);
    let rows = Mutex::new(Vec::with_capacity(total));
    let runs: Vec<usize> = (0..total).collect();
    crate::interruptible(py, || {
        sweep.execute(&runs, jobs, &|row, _traj| {
            rows.lock().map_err(|e| e.to_string())?.push(row);
            printed.advance(1);
            Ok(())
        })
    })?
    .map_err(|e| error_for("sweep", e))?;
    let mut rows = rows.into_inner().unwrap_or_default();
    rows.sort_by_key(|r| r.run);
    Ok(SweepResult {
        header: sweep.header(),
        swept_keys: sweep.keys().len(),
        rows,
    })
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<RunResult>()?;
    m.add_class::<Comparison>()?;
    m.add_class::<SweepResult>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    Ok(())
}
