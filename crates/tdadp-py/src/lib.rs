//! Python bindings of tdadp (the extension module `tdadp._tdadp`): a thin layer over the
//! library. Scenarios, runs, comparisons and sweeps call `tdadp::experiment`; the environment,
//! its vector version, built-in policies and the evaluation of a Python policy call
//! `tdadp::experiment::{env, vector_env, external}`; files and figures call `tdadp-output`.
//! Long work runs with the interpreter detached (other Python threads go on).
//!
//! The pure-Python part of the package (`python/tdadp/`) wraps these classes in the Gymnasium
//! API and documents the whole surface; docs/python.md is the user's guide.

#![deny(missing_docs)]

mod arrays;
mod convert;
mod env;
mod results;

use convert::{ScenarioError, error_for, overrides, scenario_error, to_toml, toml_to_py};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use tdadp::error::ConfigError;
use tdadp::experiment::Progress;
use tdadp::scenario::{CheckedScenario, Scenario as LibScenario, presets};
use toml::Value;

/// A checked scenario: a plant with its true delays, actuator, sensor, reference and
/// controller. Make one from a preset name, a file, TOML text or a dict; every error names
/// the key (`ScenarioError.key`).
#[pyclass(module = "tdadp", frozen)]
#[derive(Clone)]
pub struct Scenario {
    pub(crate) checked: CheckedScenario,
}

fn check(s: Result<LibScenario, ConfigError>) -> PyResult<CheckedScenario> {
    s.and_then(LibScenario::check)
        .and_then(|c| c.cold_start_only("Python").map(|()| c))
        .map_err(scenario_error)
}

/// Reads a scenario file (a version-2 TOML scenario).
fn read_file(path: &Path, o: &[(String, Value)]) -> PyResult<CheckedScenario> {
    let text = tdadp::budget::read_file(path, tdadp::budget::SCENARIO_FILE_BYTES)
        .map_err(|e| error_for("scenario", e.to_string()))?;
    check(LibScenario::from_toml(
        &text,
        &path.display().to_string(),
        o,
    ))
}

/// A preset name or a file path.
fn from_name(name: &str, o: &[(String, Value)]) -> PyResult<CheckedScenario> {
    match presets::find(name) {
        Some(p) => check(p.load_with(o)),
        None if Path::new(name).is_file() => read_file(Path::new(name), o),
        None => Err(scenario_error(ConfigError::invalid(
            "scenario",
            name,
            format!(
                "a scenario file or a built-in preset: {}",
                presets::PRESETS
                    .iter()
                    .map(|p| p.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ))),
    }
}

/// What `scenario` arguments accept: a `Scenario`, a preset name, a path, or a dict; with
/// `seed` and `overrides` applied.
pub(crate) fn resolve(
    scenario: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
    extra: Option<&Bound<'_, PyDict>>,
) -> PyResult<CheckedScenario> {
    let mut o = overrides(extra)?;
    if let Some(s) = seed {
        o.push(("seed".into(), Value::Integer(s as i64)));
    }
    let Some(scenario) = scenario.filter(|s| !s.is_none()) else {
        return from_name("paper", &o);
    };
    if let Ok(s) = scenario.cast::<Scenario>() {
        let c = &s.get().checked;
        return if o.is_empty() {
            Ok(c.clone())
        } else {
            check(c.scenario().with_overrides(&o))
        };
    }
    if let Ok(d) = scenario.cast::<PyDict>() {
        let Value::Table(t) = to_toml(d.as_any(), "")? else {
            unreachable!("a dict converts to a table")
        };
        return check(LibScenario::from_table(t).and_then(|s| s.with_overrides(&o)));
    }
    if let Ok(name) = scenario.extract::<String>() {
        return from_name(&name, &o);
    }
    if let Ok(path) = scenario.extract::<PathBuf>() {
        return read_file(&path, &o);
    }
    Err(error_for(
        "scenario",
        "a tdadp.Scenario, a preset name, a path or a dict",
    ))
}

#[pymethods]
impl Scenario {
    /// A scenario from a preset name, a file path or a dict of scenario keys, with
    /// `overrides` (dotted keys → values) applied.
    #[new]
    #[pyo3(signature = (source, *, overrides=None))]
    fn new(source: &Bound<'_, PyAny>, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(Scenario {
            checked: resolve(Some(source), None, overrides)?,
        })
    }

    /// A scenario from TOML text (the format of `tdadp scenario show`).
    #[staticmethod]
    #[pyo3(signature = (text, *, overrides=None))]
    fn from_toml(text: &str, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let o = convert::overrides(overrides)?;
        Ok(Scenario {
            checked: check(LibScenario::from_toml(text, "<text>", &o))?,
        })
    }

    /// The same scenario with `overrides` (dotted keys → values) and/or another seed.
    #[pyo3(signature = (overrides=None, *, seed=None))]
    fn with_overrides(
        slf: &Bound<'_, Self>,
        overrides: Option<&Bound<'_, PyDict>>,
        seed: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let seed = convert::seed_arg(seed)?;
        Ok(Scenario {
            checked: resolve(Some(slf.as_any()), seed, overrides)?,
        })
    }

    /// The resolved scenario as TOML (every key that applies, defaults included).
    fn to_toml(&self) -> String {
        self.checked.scenario().to_toml()
    }

    /// The resolved scenario as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        toml_to_py(py, &Value::Table(self.checked.scenario().to_table()))
    }

    /// Name.
    #[getter]
    fn name(&self) -> String {
        self.checked.scenario().name.clone()
    }

    /// Steps of a run.
    #[getter]
    fn steps(&self) -> usize {
        self.checked.scenario().steps
    }

    /// Seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.checked.scenario().seed
    }

    /// Sampling period T, s.
    #[getter]
    fn dt_s(&self) -> f64 {
        self.checked.scenario().dt_s
    }

    /// The controller's kind.
    #[getter]
    fn controller(&self) -> String {
        self.checked.scenario().controller.kind().to_string()
    }

    /// Allowed but questionable settings, as (key, message) pairs.
    #[getter]
    fn warnings(&self) -> Vec<(String, String)> {
        self.checked
            .warnings()
            .iter()
            .map(|w| (w.key.clone(), w.message.clone()))
            .collect()
    }

    /// Pickles as its resolved table, a dict (a scenario is immutable): unpickling makes it
    /// from that table, no TOML text in between.
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyAny>,))> {
        let make = py.get_type::<Scenario>().into_any();
        Ok((make, (self.to_dict(py)?,)))
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    fn __repr__(&self) -> String {
        let s = self.checked.scenario();
        format!(
            "Scenario(name={:?}, plant={:?}, controller={:?}, steps={}, seed={})",
            s.name,
            s.plant.kind(),
            s.controller.kind(),
            s.steps,
            s.seed
        )
    }
}

/// The built-in presets, as (name, summary) pairs.
#[pyfunction]
fn preset_list() -> Vec<(String, String)> {
    presets::PRESETS
        .iter()
        .map(|p| (p.name.to_string(), p.summary.to_string()))
        .collect()
}

/// A preset's TOML, as `tdadp scenario show NAME` prints it.
#[pyfunction]
fn preset_show(name: &str) -> PyResult<String> {
    presets::find(name).map(|p| p.text()).ok_or_else(|| {
        from_name(name, &[])
            .err()
            .unwrap_or_else(|| error_for("scenario", name))
    })
}

/// The wheel–soil curve of a built-in soil (Wong–Reece, direct quadrature) over slip 0…0.9:
/// a dict of NumPy arrays `slip`, `sinkage_m`, `drawbar_per_load`, `torque_per_load_radius`,
/// `resistance_coefficient`, as `tdadp soil curve` writes them. Bad arguments raise
/// `ScenarioError` naming the argument.
#[pyfunction]
#[pyo3(signature = (soil, *, radius_m = 0.09, width_m = 0.11, load_n = 64.7, lug_height_m = 0.01, lug_ratio = 0.5, gravity_m_s2 = 9.81, points = 91))]
#[allow(clippy::too_many_arguments)]
fn soil_curve<'py>(
    py: Python<'py>,
    soil: &str,
    radius_m: f64,
    width_m: f64,
    load_n: f64,
    lug_height_m: f64,
    lug_ratio: f64,
    gravity_m_s2: f64,
    points: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let settings = tdadp::plant::terramechanics::CurveSettings {
        soil: soil.to_string(),
        radius_m,
        width_m,
        load_n,
        lug_height_m,
        lug_ratio,
        gravity_m_s2,
        points,
    };
    let curve = py.detach(|| settings.curve()).map_err(scenario_error)?;
    let out = PyDict::new(py);
    type Field = fn(&tdadp::plant::terramechanics::CurvePoint) -> f64;
    let fields: [(&str, Field); 5] = [
        ("slip", |p| p.slip),
        ("sinkage_m", |p| p.sinkage_m),
        ("drawbar_per_load", |p| p.drawbar_per_load),
        ("torque_per_load_radius", |p| p.torque_per_load_radius),
        ("resistance_coefficient", |p| p.resistance_coefficient),
    ];
    for (name, f) in fields {
        let column: Vec<f64> = curve.iter().map(f).collect();
        out.set_item(name, numpy::PyArray1::from_vec(py, column))?;
    }
    Ok(out)
}

/// How often the calling thread checks for a signal while work runs: Ctrl-C is answered
/// within this and the executors' polling interval (a few milliseconds), well inside 0.2 s.
const SIGNAL_CHECK: std::time::Duration = std::time::Duration::from_millis(20);

/// Runs `work` on a worker thread while the calling thread (Python's main thread, where
/// signal handlers run) checks for signals every [`SIGNAL_CHECK`] with the interpreter
/// detached in between. On a signal whose handler raises (Ctrl-C: `KeyboardInterrupt`), the
/// library's executors are told to stop (`tdadp::experiment::cancel`), the worker is joined
/// (it returns within milliseconds, and nothing it made is kept), and the exception is
/// raised.
pub(crate) fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    use std::sync::atomic::AtomicBool;
    let _scope = tdadp::experiment::cancel::Scope::enter();
    let done = AtomicBool::new(false);
    std::thread::scope(|s| {
        let handle = std::thread::Builder::new()
            .name("tdadp-work".into())
            // As much stack as a main thread: the work ran there before.
            .stack_size(8 << 20)
            .spawn_scoped(s, || {
                let out = work();
                done.store(true, Ordering::SeqCst);
                out
            })
            .map_err(|e| {
                pyo3::exceptions::PyRuntimeError::new_err(format!(
                    "cannot start a worker thread: {e}"
                ))
            })?;
        loop {
            py.detach(|| {
                let start = std::time::Instant::now();
                while !done.load(Ordering::SeqCst) && start.elapsed() < SIGNAL_CHECK {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
            });
            if handle.is_finished() {
                break;
            }
            if let Err(e) = py.check_signals() {
                tdadp::experiment::cancel::request();
                // The worker needs no interpreter; it stops within milliseconds.
                let _ = handle.join();
                return Err(e);
            }
        }
        handle
            .join()
            .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("the worker thread panicked"))
    })
}

/// Progress printed to standard error as `label: done/total`, at most every percent.
pub(crate) struct Printed {
    label: String,
    on: bool,
    total: AtomicU64,
    done: AtomicU64,
    shown: AtomicU64,
}

impl Printed {
    pub(crate) fn new(label: &str, on: bool) -> Self {
        Printed {
            label: label.into(),
            on,
            total: AtomicU64::new(0),
            done: AtomicU64::new(0),
            shown: AtomicU64::new(u64::MAX),
        }
    }

    fn show(&self) {
        let (done, total) = (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed).max(1),
        );
        let percent = (100 * done / total).min(100);
        if self.on && self.shown.swap(percent, Ordering::Relaxed) != percent {
            eprint!("\r{}: {done}/{total} ({percent} %)", self.label);
            if percent == 100 {
                eprintln!();
            }
        }
    }
}

impl Progress for Printed {
    fn start(&self, total: u64) {
        self.total.fetch_add(total, Ordering::Relaxed);
        self.show();
    }
    fn advance(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
        self.show();
    }
}

/// The extension module.
#[pymodule]
fn _tdadp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Scenario>()?;
    m.add_function(wrap_pyfunction!(preset_list, m)?)?;
    m.add_function(wrap_pyfunction!(preset_show, m)?)?;
    m.add_function(wrap_pyfunction!(soil_curve, m)?)?;
    results::register(m)?;
    env::register(m)?;
    let names: Vec<&str> = presets::PRESETS.iter().map(|p| p.name).collect();
    m.add("PRESETS", PyList::new(py, names)?)?;
    Ok(())
}
