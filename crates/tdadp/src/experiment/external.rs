//! A policy outside the library (a Python agent, a hardware loop) through the same runs,
//! metrics, table rows and figures as [`super::compare`] gives the built-in controllers.
//!
//! [`plan`] lists the runs a comparison would make of one variant: every evaluation seed (the
//! scenario's seed and the next ones, disjoint from the tuning seeds) under the scenario's
//! delays, recorded, and (if asked) at every constant-delay corner of the declared
//! uncertainty. The caller drives the policy on each run's [`Env`] and hands the finished runs
//! to [`EvaluationPlan::variant`]; [`EvaluationPlan::comparison`] puts the rows beside the
//! built-in variants it names.

use super::compare::{self, CompareOptions, Comparison, VariantResult};
use super::env::{Env, EnvOptions};
use super::tuning::{Bench, Condition, Protocol};
use super::{NoProgress, RunSummary};
use crate::control::ModelKnowledge;
use crate::error::ConfigError;
use crate::scenario::{CheckedScenario, DeclaredDelay};
use crate::sim::RunResult;
use toml::Value;

/// One run of an evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct EvaluationJob {
    /// 0: the scenario's own delays (recorded); c > 0: corner c − 1 of the declared delays.
    pub condition: usize,
    /// The run's seed.
    pub seed: u64,
    /// `scenario` or the corner's label (`T1=16,T2=10`).
    pub label: String,
}

/// The runs of one variant's evaluation. See the module docs.
#[derive(Debug, Clone)]
pub struct EvaluationPlan {
    checked: CheckedScenario,
    seeds: Vec<u64>,
    corners: Vec<Condition>,
    record_every: usize,
}

/// The plan of an evaluation of `checked` over `seeds` evaluation seeds, at the corners if
/// `corners`, recording every `record_every` steps (as [`CompareOptions`] has them).
pub fn plan(
    checked: &CheckedScenario,
    seeds: usize,
    corners: bool,
    record_every: usize,
) -> Result<EvaluationPlan, ConfigError> {
    checked.cold_start_only("an evaluation")?;
    let s = checked.scenario();
    let seeds = compare::evaluation_seeds(s, seeds)?;
    // As the comparison has them: none when the true delays lie outside the declared set.
    let bench = Bench::new(&Protocol::default(), s);
    let corners = if corners && crate::experiment::tuning::inside(&s.delay, bench.declared()) {
        bench.corners()
    } else {
        Vec::new()
    };
    Ok(EvaluationPlan {
        checked: checked.clone(),
        seeds,
        corners,
        record_every: record_every.max(1),
    })
}

impl EvaluationPlan {
    /// The evaluation seeds.
    pub fn seeds(&self) -> &[u64] {
        &self.seeds
    }

    /// The corners' labels.
    pub fn corner_labels(&self) -> Vec<String> {
        self.corners.iter().map(|c| c.label.clone()).collect()
    }

    /// Every run, in the order [`EvaluationPlan::variant`] takes the results: condition by
    /// condition (the scenario first), seed by seed.
    pub fn jobs(&self) -> Vec<EvaluationJob> {
        (0..=self.corners.len())
            .flat_map(|c| {
                self.seeds.iter().map(move |&seed| EvaluationJob {
                    condition: c,
                    seed,
                    label: match c {
                        0 => "scenario".to_string(),
                        _ => self.corners[c - 1].label.clone(),
                    },
                })
            })
            .collect()
    }

    /// The scenario of one run: the one [`super::compare`] runs for this seed and condition.
    pub fn scenario(&self, job: &EvaluationJob) -> Result<CheckedScenario, ConfigError> {
        let mut o = vec![(
            "output.record_every".to_string(),
            Value::Integer(self.record_every as i64),
        )];
        if job.condition > 0 {
            let delay = Value::try_from(&self.corners[job.condition - 1].delay)
                .expect("a delay configuration serializes to TOML");
            o.push(("plant.delay".into(), delay));
            // The designer's declaration stays that of the scenario, so that every run shows
            // the policy the same observation (its delay estimates and commands in flight);
            // a run does not read it otherwise.
            let s = self.checked.scenario();
            let d = s.tuning.declared(&s.delay);
            let declared = DeclaredDelay {
                state_min: d.state_min,
                state_max: d.state_max,
                input_min: d.input_min,
                input_max: d.input_max,
                profile: d.profile,
            };
            o.push((
                "tuning.declared_delay".into(),
                Value::try_from(&declared).expect("a delay declaration serializes to TOML"),
            ));
        }
        o.push(("seed".into(), Value::Integer(job.seed as i64)));
        self.checked.scenario().with_overrides(&o)?.check()
    }

    /// The environment of one run, reset (recorded under the scenario's delays): drive it to
    /// the end and [`Env::finish`] it.
    pub fn env(&self, job: &EvaluationJob, obs: &mut Vec<crate::Real>) -> Result<Env, ConfigError> {
        let checked = self.scenario(job)?;
        let options = EnvOptions {
            record: job.condition == 0,
            ..EnvOptions::default()
        };
        let mut env = Env::new(&checked, &options)?;
        obs.clear();
        obs.resize(env.layout().len(), 0.0);
        env.reset(Some(job.seed), obs)?;
        Ok(env)
    }

    /// The table row of the variant called `name` from its finished runs, in
    /// [`EvaluationPlan::jobs`] order.
    pub fn variant(
        &self,
        name: &str,
        learning: &str,
        knowledge: ModelKnowledge,
        results: Vec<RunResult>,
    ) -> Result<VariantResult, ConfigError> {
        let want = (1 + self.corners.len()) * self.seeds.len();
        if results.len() != want {
            return Err(ConfigError::invalid(
                "results",
                format!("{} runs", results.len()),
                format!("{want} runs, one per job of the plan"),
            ));
        }
        let mut row = VariantResult {
            name: name.to_string(),
            family: "custom".into(),
            learning: learning.to_string(),
            knowledge,
            lug_model: None,
            runs: Vec::with_capacity(self.seeds.len()),
            corner_runs: vec![Vec::with_capacity(self.seeds.len()); self.corners.len()],
            recorded: Vec::new(),
        };
        for (job, result) in self.jobs().iter().zip(results) {
            let summary = RunSummary::of(&result);
            if job.condition == 0 {
                row.runs.push(summary);
                row.recorded.push(result);
            } else {
                row.corner_runs[job.condition - 1].push(summary);
            }
        }
        // As in `compare`: a condition whose runs do not depend on the seed counts as one run.
        if compare::seed_independent(&row.runs) {
            row.runs.truncate(1);
            row.recorded.truncate(1);
        }
        for runs in &mut row.corner_runs {
            if compare::seed_independent(runs) {
                runs.truncate(1);
            }
        }
        Ok(row)
    }

    /// The comparison of the built-in variants named in `builtin` (None: the whole catalogue;
    /// an empty list: none) with the rows of `external` after them, on the same seeds and
    /// corners.
    pub fn comparison(
        &self,
        builtin: Option<Vec<String>>,
        external: Vec<VariantResult>,
    ) -> Result<Comparison, ConfigError> {
        let options = CompareOptions {
            seeds: self.seeds.len(),
            record_every: self.record_every,
            corners: !self.corners.is_empty(),
            only: builtin,
            ..CompareOptions::default()
        };
        let mut c = compare::compare_with_progress(&self.checked, &options, &NoProgress)?;
        c.variants.extend(external);
        Ok(c)
    }
}
