//! The environment, its vector version, built-in policies and the evaluation plan of a Python
//! policy (the Gymnasium classes of `tdadp.envs` wrap these).
//!
//! Each object holds its library value behind a mutex (Python objects may be shared between
//! threads); a second thread using the same object meanwhile gets a RuntimeError instead of
//! waiting with the interpreter attached.

use crate::convert::{error_for, scenario_error, to_toml};
use crate::resolve;
use crate::results::{Comparison, RunResult};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::sync::{Mutex, MutexGuard};
use tdadp::control::ModelKnowledge;
use tdadp::experiment::env::{
    BuiltinPolicy as LibPolicy, Distribution, Env as LibEnv, EnvOptions, ScenarioDraw,
};
use tdadp::experiment::external::{self, EvaluationJob, EvaluationPlan as LibPlan};
use tdadp::experiment::vector_env::{VectorEnv as LibVectorEnv, VectorOutputs};
use tdadp::sim::RunResult as LibRun;
use toml::Value;

fn lock<T>(m: &Mutex<T>) -> PyResult<MutexGuard<'_, T>> {
    m.try_lock().map_err(|_| {
        PyRuntimeError::new_err("this object is in use by another thread (or was poisoned)")
    })
}

/// Draws from Python: `{key: (low, high)}` floats → uniform, ints → integers, a list →
/// choice.
fn draws(d: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<ScenarioDraw>> {
    let Some(d) = d else { return Ok(Vec::new()) };
    let mut out = Vec::new();
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let distribution = match to_toml(&v, &key)? {
            Value::Array(a) if v.is_instance_of::<PyTuple>() && a.len() == 2 => {
                match (&a[0], &a[1]) {
                    (Value::Integer(lo), Value::Integer(hi)) => Distribution::Integers(*lo, *hi),
                    (lo, hi) => {
                        let num = |x: &Value| x.as_float().or(x.as_integer().map(|i| i as f64));
                        match (num(lo), num(hi)) {
                            (Some(lo), Some(hi)) => Distribution::Uniform(lo, hi),
                            _ => return Err(error_for(&key, "(low, high) numbers")),
                        }
                    }
                }
            }
            Value::Array(a) => Distribution::Choice(a),
            _ => {
                return Err(error_for(
                    &key,
                    "a (low, high) tuple (uniform floats, or integers low..=high) or a list of values",
                ));
            }
        };
        out.push(ScenarioDraw { key, distribution });
    }
    Ok(out)
}

/// Reads a 1-D float64 array (copied without NumPy's borrow tracking) or any sequence of
/// numbers.
fn floats(v: &Bound<'_, PyAny>, into: &mut Vec<f64>) -> PyResult<()> {
    into.clear();
    if let Ok(a) = v.cast::<PyArray1<f64>>()
        && let Ok(values) = a.to_vec()
    {
        into.extend_from_slice(&values);
        return Ok(());
    }
    let seq: Vec<f64> = v
        .extract()
        .or_else(|_| {
            let np = v.py().import("numpy")?;
            np.call_method1("asarray", (v, "float64"))?
                .call_method1("reshape", (-1,))?
                .call_method0("tolist")?
                .extract()
        })
        .map_err(|_| error_for("action", "a sequence of numbers"))?;
    into.extend(seq);
    Ok(())
}

/// The environment of one scenario: `reset(seed)` and `step(action)` as Gymnasium returns
/// them (the `tdadp.envs.WMREnv` Gymnasium class wraps it).
#[pyclass(module = "tdadp._tdadp")]
pub struct Env {
    inner: Mutex<EnvState>,
}

struct EnvState {
    env: LibEnv,
    action: Vec<f64>,
    obs: Vec<f64>,
}

fn info<'py>(py: Python<'py>, env: &LibEnv) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(
        "tracking_error",
        PyArray1::from_slice(py, env.tracking_error()),
    )?;
    d.set_item("step", env.step_index())?;
    Ok(d)
}

#[pymethods]
impl Env {
    /// The environment of `scenario` (a Scenario, preset name, path or dict); actions in
    /// [−1, 1] if `normalized_actions`; `draws` = {key: (low, high) or [values]} drawn at
    /// every reset; `record` keeps the trajectory for `finish()`.
    #[new]
    #[pyo3(signature = (scenario=None, *, overrides=None, normalized_actions=false, draws=None, record=false))]
    fn new(
        scenario: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyDict>>,
        normalized_actions: bool,
        draws: Option<&Bound<'_, PyDict>>,
        record: bool,
    ) -> PyResult<Self> {
        let checked = resolve(scenario, None, overrides)?;
        let options = EnvOptions {
            normalized_actions,
            record,
            draws: self::draws(draws)?,
        };
        let env = LibEnv::new(&checked, &options).map_err(scenario_error)?;
        Ok(Env::of(env))
    }

    /// Starts an episode (with `seed`: that run of the scenario); returns (obs, info).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
        let seed = crate::convert::seed_arg(seed)?;
        let mut guard = lock(&self.inner)?;
        let s = &mut *guard;
        s.env.reset(seed, &mut s.obs).map_err(scenario_error)?;
        Ok((PyArray1::from_slice(py, &s.obs), info(py, &s.env)?))
    }

    /// Applies `action` as the command τ(k); returns (obs, reward, terminated, truncated, info).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        f64,
        bool,
        bool,
        Bound<'py, PyDict>,
    )> {
        let mut guard = lock(&self.inner)?;
        let s = &mut *guard;
        floats(action, &mut s.action)?;
        let outcome = s.env.step(&s.action, &mut s.obs).map_err(scenario_error)?;
        Ok((
            PyArray1::from_slice(py, &s.obs),
            outcome.reward,
            outcome.terminated,
            outcome.truncated,
            info(py, &s.env)?,
        ))
    }

    /// Ends the episode; its result (metrics, and the trajectory if recorded) as `run` gives.
    fn finish(&self) -> PyResult<RunResult> {
        let mut s = lock(&self.inner)?;
        let checked = s
            .env
            .episode()
            .cloned()
            .ok_or_else(|| error_for("reset", "reset() before finish()"))?;
        let result = s
            .env
            .finish()
            .ok_or_else(|| error_for("reset", "reset() before finish()"))?;
        Ok(RunResult::new(checked, result))
    }

    /// The observation's component names (docs/python.md).
    #[getter]
    fn observation_names(&self) -> PyResult<Vec<String>> {
        Ok(lock(&self.inner)?.env.layout().names.clone())
    }

    /// Lower bounds of the observation.
    #[getter]
    fn observation_low<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(
            py,
            &lock(&self.inner)?.env.layout().low,
        ))
    }

    /// Upper bounds of the observation.
    #[getter]
    fn observation_high<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(
            py,
            &lock(&self.inner)?.env.layout().high,
        ))
    }

    /// The bound of every command component (the actuator limit).
    #[getter]
    fn action_bound(&self) -> PyResult<f64> {
        Ok(lock(&self.inner)?.env.spec().action_bound)
    }

    /// Whether actions are in [−1, 1].
    #[getter]
    fn normalized_actions(&self) -> PyResult<bool> {
        Ok(lock(&self.inner)?.env.spec().normalized_actions)
    }

    /// m.
    #[getter]
    fn input_dim(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.env.spec().input_dim)
    }

    /// n.
    #[getter]
    fn state_dim(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.env.spec().state_dim)
    }

    /// Steps of an episode.
    #[getter]
    fn steps(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.env.spec().steps)
    }

    /// T, s.
    #[getter]
    fn dt_s(&self) -> PyResult<f64> {
        Ok(lock(&self.inner)?.env.spec().dt_s)
    }

    /// (T̂1, T̂2): the middles of the declared delay bounds the observation and reward use.
    #[getter]
    fn delay_estimates(&self) -> PyResult<(usize, usize)> {
        Ok(lock(&self.inner)?.env.spec().delay_estimates)
    }

    /// The reward's weights: {"p1": …, "p2", "p3", "s1", "s2", "s3"}.
    #[getter]
    fn reward_weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = lock(&self.inner)?;
        let w = s.env.weights();
        let d = PyDict::new(py);
        for (i, name) in ["p1", "p2", "p3"].iter().enumerate() {
            d.set_item(name, PyArray1::from_slice(py, &w.q[i]))?;
        }
        for (i, name) in ["s1", "s2", "s3"].iter().enumerate() {
            d.set_item(name, PyArray1::from_slice(py, &w.r[i]))?;
        }
        Ok(d)
    }

    /// The seed of the current episode.
    #[getter]
    fn episode_seed(&self) -> PyResult<u64> {
        Ok(lock(&self.inner)?.env.episode_seed())
    }

    /// The true state ξ(k) (for diagnostics; hidden from the agent).
    #[getter]
    fn true_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(
            py,
            lock(&self.inner)?.env.true_state(),
        ))
    }

    /// The true (T1, T2) of the last step (for diagnostics; hidden from the agent).
    #[getter]
    fn true_delays(&self) -> PyResult<(usize, usize)> {
        Ok(lock(&self.inner)?.env.true_delays())
    }

    /// The scenario of the current episode (its seed and draws), or of the environment
    /// before the first reset.
    #[getter]
    fn scenario(&self) -> PyResult<crate::Scenario> {
        let s = lock(&self.inner)?;
        let checked = s.env.episode().unwrap_or(s.env.scenario()).clone();
        Ok(crate::Scenario { checked })
    }
}

impl Env {
    fn of(env: LibEnv) -> Self {
        let m = env.spec().input_dim;
        Env {
            inner: Mutex::new(EnvState {
                obs: vec![0.0; env.layout().len()],
                env,
                action: Vec::with_capacity(m),
            }),
        }
    }
}

/// N environments stepped in one call in Rust, in parallel, with the interpreter detached;
/// Gymnasium 1.x next-step autoreset (the `tdadp.envs.WMRVectorEnv` class wraps it).
#[pyclass(module = "tdadp._tdadp")]
pub struct VectorEnv {
    inner: Mutex<LibVectorEnv>,
    obs_len: usize,
    state_dim: usize,
    input_dim: usize,
    num_envs: usize,
}

#[pymethods]
impl VectorEnv {
    /// `num_envs` environments of `scenario` (see `Env`); `draws` are drawn per environment
    /// and episode from its seed.
    #[new]
    #[pyo3(signature = (scenario=None, num_envs=1, *, overrides=None, normalized_actions=false, draws=None))]
    fn new(
        scenario: Option<&Bound<'_, PyAny>>,
        num_envs: usize,
        overrides: Option<&Bound<'_, PyDict>>,
        normalized_actions: bool,
        draws: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let checked = resolve(scenario, None, overrides)?;
        let options = EnvOptions {
            normalized_actions,
            record: false,
            draws: self::draws(draws)?,
        };
        let v = LibVectorEnv::new(&checked, num_envs, &options).map_err(scenario_error)?;
        let e = v.env(0);
        Ok(VectorEnv {
            obs_len: e.layout().len(),
            state_dim: e.spec().state_dim,
            input_dim: e.spec().input_dim,
            num_envs,
            inner: Mutex::new(v),
        })
    }

    /// Resets every environment: `seed` an int (env i gets seed + i), a list (one per env) or
    /// None; returns (obs (N, d), tracking errors (N, n)).
    #[pyo3(signature = (seed=None))]
    #[allow(clippy::type_complexity)]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let n = self.num_envs;
        let seeds: Option<Vec<u64>> = match seed {
            None => None,
            Some(s) if s.is_none() => None,
            Some(s) => match s.extract::<u64>() {
                Ok(base) => Some((0..n as u64).map(|i| base.wrapping_add(i)).collect()),
                Err(_) => Some(s.extract().map_err(|_| {
                    error_for("seed", "an int, a list of one int per environment, or None")
                })?),
            },
        };
        let obs = PyArray2::zeros(py, [n, self.obs_len], false);
        let err = PyArray2::zeros(py, [n, self.state_dim], false);
        {
            let mut v = lock(&self.inner)?;
            let (mut o, mut e) = (obs.readwrite(), err.readwrite());
            let (o, e) = (
                o.as_slice_mut().expect("fresh arrays are contiguous"),
                e.as_slice_mut().expect("fresh arrays are contiguous"),
            );
            let v = &mut *v;
            py.detach(|| v.reset(seeds.as_deref(), o, e))
                .map_err(scenario_error)?;
        }
        Ok((obs, err))
    }

    /// Steps every environment with its row of `actions` (N, m), autoresetting the ones whose
    /// episode ended at the previous call; returns (obs, rewards, terminated, truncated,
    /// tracking errors).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray2<f64>>,
    )> {
        let n = self.num_envs;
        let shape = actions.shape();
        if shape != [n, self.input_dim] {
            return Err(error_for(
                "actions",
                format!("shape {shape:?}, expected ({n}, {})", self.input_dim),
            ));
        }
        let owned;
        let a: &[f64] = match actions.as_slice() {
            Ok(s) => s,
            Err(_) => {
                owned = actions.as_array().iter().copied().collect::<Vec<f64>>();
                &owned
            }
        };
        let obs = PyArray2::zeros(py, [n, self.obs_len], false);
        let rewards = PyArray1::zeros(py, n, false);
        let terminated = PyArray1::zeros(py, n, false);
        let truncated = PyArray1::zeros(py, n, false);
        let errors = PyArray2::zeros(py, [n, self.state_dim], false);
        {
            let mut v = lock(&self.inner)?;
            let v = &mut *v;
            let (mut o, mut r, mut t, mut u, mut e) = (
                obs.readwrite(),
                rewards.readwrite(),
                terminated.readwrite(),
                truncated.readwrite(),
                errors.readwrite(),
            );
            let out = VectorOutputs {
                observations: o.as_slice_mut().expect("contiguous"),
                rewards: r.as_slice_mut().expect("contiguous"),
                terminated: t.as_slice_mut().expect("contiguous"),
                truncated: u.as_slice_mut().expect("contiguous"),
                errors: e.as_slice_mut().expect("contiguous"),
            };
            py.detach(|| v.step(a, out)).map_err(scenario_error)?;
        }
        Ok((obs, rewards, terminated, truncated, errors))
    }

    /// N.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// The observation's component names.
    #[getter]
    fn observation_names(&self) -> PyResult<Vec<String>> {
        Ok(lock(&self.inner)?.env(0).layout().names.clone())
    }

    /// Lower bounds of one environment's observation.
    #[getter]
    fn observation_low<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(
            py,
            &lock(&self.inner)?.env(0).layout().low,
        ))
    }

    /// Upper bounds of one environment's observation.
    #[getter]
    fn observation_high<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(
            py,
            &lock(&self.inner)?.env(0).layout().high,
        ))
    }

    /// The bound of every command component.
    #[getter]
    fn action_bound(&self) -> PyResult<f64> {
        Ok(lock(&self.inner)?.env(0).spec().action_bound)
    }

    /// m.
    #[getter]
    fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// The seed of each environment's current episode.
    #[getter]
    fn episode_seeds(&self) -> PyResult<Vec<u64>> {
        Ok(lock(&self.inner)?
            .envs()
            .iter()
            .map(LibEnv::episode_seed)
            .collect())
    }
}

/// A built-in controller as a policy `policy(obs) -> action` on an `Env` of a scenario: the
/// scenario's own controller, or another given as a `[controller]` dict or by a preset whose
/// controller is used.
#[pyclass(module = "tdadp._tdadp")]
pub struct BuiltinPolicy {
    inner: Mutex<(LibPolicy, Vec<f64>, Vec<f64>)>,
}

#[pymethods]
impl BuiltinPolicy {
    /// The controller for observations of `env` (an `Env`), seeded with `seed` (None: the
    /// scenario's seed).
    #[new]
    #[pyo3(signature = (env, controller=None, *, seed=None))]
    fn new(
        env: &Env,
        controller: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let seed = crate::convert::seed_arg(seed)?;
        let table = match controller {
            None => None,
            Some(c) if c.is_none() => None,
            Some(c) => match c.extract::<String>() {
                Ok(name) => {
                    let s = resolve(Some(c), None, None).map_err(|_| {
                        error_for(
                            "controller",
                            format!("{name}: a preset or scenario file whose [controller] is used"),
                        )
                    })?;
                    Some(s.scenario().to_table()["controller"].clone())
                }
                Err(_) => Some(to_toml(c, "controller")?),
            },
        };
        let s = lock(&env.inner)?;
        let m = s.env.spec().input_dim;
        let n = s.env.layout().len();
        let policy = LibPolicy::new(&s.env, table, seed).map_err(scenario_error)?;
        Ok(BuiltinPolicy {
            inner: Mutex::new((policy, vec![0.0; m], Vec::with_capacity(n))),
        })
    }

    /// The command for the observation `obs`.
    fn __call__<'py>(
        &self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut g = lock(&self.inner)?;
        let (policy, u, o) = &mut *g;
        floats(obs, o).map_err(|_| error_for("observation", "an array of floats"))?;
        policy.act(o, u).map_err(scenario_error)?;
        Ok(PyArray1::from_slice(py, u))
    }

    /// A fresh controller for a new episode (with `seed`: seeded so).
    #[pyo3(signature = (seed=None))]
    fn reset(&self, seed: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let seed = crate::convert::seed_arg(seed)?;
        lock(&self.inner)?.0.reset(seed).map_err(scenario_error)
    }

    /// The controller's name (`adp-tracker`, `pid`, …).
    #[getter]
    fn name(&self) -> PyResult<String> {
        Ok(lock(&self.inner)?.0.name().to_string())
    }
}

/// The runs a comparison makes of one variant, for a Python policy: `jobs()`, an `env(i)` per
/// job to drive, `record(i, env)` the finished ones, then `comparison(...)`.
#[pyclass(module = "tdadp._tdadp")]
pub struct EvaluationPlan {
    plan: LibPlan,
    jobs: Vec<EvaluationJob>,
    results: Mutex<Vec<Option<LibRun>>>,
}

#[pymethods]
impl EvaluationPlan {
    /// The plan of `scenario` over `seeds` evaluation seeds (the scenario's seed and the next
    /// ones), at the declared delays' corners if `corners`.
    #[new]
    #[pyo3(signature = (scenario, *, seeds=1, corners=true, record_every=10, overrides=None))]
    fn new(
        scenario: &Bound<'_, PyAny>,
        seeds: usize,
        corners: bool,
        record_every: usize,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let checked = resolve(Some(scenario), None, overrides)?;
        let plan =
            external::plan(&checked, seeds, corners, record_every).map_err(scenario_error)?;
        let jobs = plan.jobs();
        Ok(EvaluationPlan {
            results: Mutex::new(vec![None; jobs.len()]),
            plan,
            jobs,
        })
    }

    /// The runs: (condition, seed, label) with condition 0 the scenario's own delays.
    fn jobs(&self) -> Vec<(usize, u64, String)> {
        self.jobs
            .iter()
            .map(|j| (j.condition, j.seed, j.label.clone()))
            .collect()
    }

    /// The environment of run `i`, already reset: (env, first observation).
    fn env<'py>(&self, py: Python<'py>, i: usize) -> PyResult<(Env, Bound<'py, PyArray1<f64>>)> {
        let job = self
            .jobs
            .get(i)
            .ok_or_else(|| error_for("job", format!("{i}: an index below {}", self.jobs.len())))?;
        let mut obs = Vec::new();
        let env = self.plan.env(job, &mut obs).map_err(scenario_error)?;
        Ok((Env::of(env), PyArray1::from_vec(py, obs)))
    }

    /// Records the finished environment of run `i`.
    fn record(&self, i: usize, env: &Env) -> PyResult<()> {
        let result = lock(&env.inner)?
            .env
            .finish()
            .ok_or_else(|| error_for("reset", "an environment that ran"))?;
        let mut r = lock(&self.results)?;
        let slot = r
            .get_mut(i)
            .ok_or_else(|| error_for("job", format!("{i}: an index below {}", self.jobs.len())))?;
        *slot = Some(result);
        Ok(())
    }

    /// The comparison: the built-in variants named in `builtin` (None: the whole catalogue,
    /// [] none) and the recorded runs as the variant `name`, on the same seeds and corners.
    #[pyo3(signature = (name, *, builtin=None, learning="–"))]
    fn comparison(
        &self,
        py: Python<'_>,
        name: &str,
        builtin: Option<Vec<String>>,
        learning: &str,
    ) -> PyResult<Comparison> {
        let results: Vec<LibRun> = lock(&self.results)?
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r.clone()
                    .ok_or_else(|| error_for("job", format!("{i}: recorded before comparison()")))
            })
            .collect::<PyResult<_>>()?;
        let row = self
            .plan
            .variant(name, learning, ModelKnowledge::None, results)
            .map_err(scenario_error)?;
        let comparison = py
            .detach(|| self.plan.comparison(builtin, vec![row]))
            .map_err(scenario_error)?;
        let job = &self.jobs[0];
        let checked = self.plan.scenario(job).map_err(scenario_error)?;
        Ok(Comparison {
            checked,
            comparison,
        })
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_class::<VectorEnv>()?;
    m.add_class::<BuiltinPolicy>()?;
    m.add_class::<EvaluationPlan>()?;
    Ok(())
}
