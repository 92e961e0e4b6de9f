//! A controller of your own on the paper's robot: it runs on a scenario's plant, true delays
//! and reference (seeded exactly as the built-in controllers), goes into the comparison table
//! beside them, through a sweep, and gets the same figures.
//!
//! `cargo run --release -p tdadp --example custom_controller` (writes `runs/custom-*`).
//!
//! The controller is a proportional law on the tracking error with the known reference
//! previewed by the estimated input delay, mapped to wheel torques through the nominal model's
//! input gain g = T·M⁻¹B: τ(k) = g⁻¹ T K_p (ξ_d(k + T̂2) − ξ(k)) + the nominal feedforward.

use std::sync::Arc;
use tdadp::Real;
use tdadp::control::{
    Built, Controller, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge,
    Observation, Weights, read_settings,
};
use tdadp::error::{ConfigError, Warning};
use tdadp::experiment::compare::{CompareOptions, Variant, compare};
use tdadp::experiment::sweep::Sweep;
use tdadp::experiment::{self, ControllerSource, RunOptions};
use tdadp::plant::Model;

/// The controller: everything is sized when it is built, nothing allocates in `control`.
struct PreviewP {
    /// K_p per channel, 1/s.
    gain: [Real; 2],
    /// T̂2, samples.
    preview: usize,
    /// T, s.
    dt_s: Real,
    /// g⁻¹ (2 × 2, row-major) of the nominal model.
    g_inv: [[Real; 2]; 2],
    model: Box<dyn ModelHandle>,
    now: [Real; 2],
    next: [Real; 2],
}

/// The part of the nominal model the controller keeps (a boxed clone of the scenario's).
trait ModelHandle: Send {
    fn inverse(&self, x: &[Real], next: &[Real], u: &mut [Real]);
}

impl ModelHandle for tdadp::plant::wmr::WmrModel {
    fn inverse(&self, x: &[Real], next: &[Real], u: &mut [Real]) {
        Model::inverse(self, x, next, u)
    }
}

impl Controller for PreviewP {
    fn name(&self) -> &str {
        "preview-p"
    }

    /// ξ = [v (m/s), ω (rad/s)] measured; τ = [τ1, τ2] wheel torques, N·m.
    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
        let k = obs.step + self.preview;
        obs.reference.desired(k, &mut self.now);
        obs.reference.desired(k + 1, &mut self.next);
        // The nominal feedforward: the torque that takes ξ_d(k + T̂2) to ξ_d(k + T̂2 + 1).
        let mut ff = [0.0; 2];
        self.model.inverse(&self.now, &self.next, &mut ff);
        // Feedback in accelerations, then through g⁻¹ to torques.
        let dv = [
            self.dt_s * self.gain[0] * (self.now[0] - obs.state[0]),
            self.dt_s * self.gain[1] * (self.now[1] - obs.state[1]),
        ];
        for i in 0..2 {
            command[i] = ff[i] + self.g_inv[i][0] * dv[0] + self.g_inv[i][1] * dv[1];
        }
    }
}

/// The controller from a scenario's context (its nominal model and delays).
fn build(
    ctx: &ControllerContext<'_>,
    gain: [Real; 2],
    preview: usize,
) -> Result<Built, ConfigError> {
    let model = ctx
        .model()?
        .as_any()
        .downcast_ref::<tdadp::plant::wmr::WmrModel>()
        .ok_or_else(|| ConfigError::invalid("plant.kind", ctx.plant_kind, "a wmr plant"))?
        .clone();
    let g_inv =
        ctx.model()?.input_gain().try_inverse().ok_or_else(|| {
            ConfigError::invalid("controller.model", "g singular", "g invertible")
        })?;
    Ok(Built::new(Box::new(PreviewP {
        gain,
        preview,
        dt_s: ctx.dt_s,
        g_inv: [
            [g_inv[(0, 0)], g_inv[(0, 1)]],
            [g_inv[(1, 0)], g_inv[(1, 1)]],
        ],
        model: Box::new(model),
        now: [0.0; 2],
        next: [0.0; 2],
    })))
}

/// The same controller as a kind a scenario can name (`[controller] kind = "preview-p"`), so
/// that a sweep file can use it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PreviewPSettings {
    /// K_p per channel, 1/s.
    gain: [Real; 2],
    /// Preview, samples.
    preview_steps: usize,
}

impl ControllerSettings for PreviewPSettings {
    fn kind(&self) -> &'static str {
        "preview-p"
    }
    fn knowledge(&self) -> ModelKnowledge {
        ModelKnowledge::Nominal
    }
    fn check(&self, ctx: &ControllerContext<'_>) -> Result<Vec<Warning>, ConfigError> {
        build(ctx, self.gain, self.preview_steps).map(|_| Vec::new())
    }
    fn build(
        &self,
        ctx: &ControllerContext<'_>,
        _w: Option<&Weights>,
    ) -> Result<Built, ConfigError> {
        build(ctx, self.gain, self.preview_steps)
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let paper = tdadp::scenario::presets::find("paper")
        .ok_or("no paper preset")?
        .checked_with(&[("steps", "10000")])?;
    // 1. A run on the paper's plant, delays and reference, with the figures of Figs. 2–5.
    let source = ControllerSource::custom("preview-p", |ctx: &ControllerContext<'_>| {
        build(ctx, [40.0, 60.0], 12)
    });
    let run = experiment::run(
        &paper,
        &source,
        &RunOptions {
            record: true,
            weights: None,
        },
    )?;
    println!("preview-p tail RMS: {:?}", run.summary.tail_rms);
    let folder = tdadp_output::folder::free_folder("runs".as_ref(), "custom-run");
    tdadp_output::run::write_run(&folder, &paper, &run.result, false, false)?;
    println!("wrote {}", folder.display());
    // 2. Into the comparison table beside the built-in controllers.
    let options = CompareOptions {
        seeds: 2,
        extra: vec![Variant::custom(
            "preview-p",
            "–",
            ModelKnowledge::Nominal,
            source,
        )],
        // A quick look: the small search for the baselines' gains (the tables use the
        // default search, docs/method.md §8) and no runs at the declared corners.
        search: tdadp::experiment::tuning::SearchSpace::quick(),
        corners: false,
        ..CompareOptions::default()
    };
    let table = compare(&paper, &options)?;
    println!("{}", table.markdown());
    // 3. Through a sweep, as a kind a sweep file names.
    let registry = Arc::new(
        tdadp::scenario::Registry::builtin().with_controller(ControllerKind {
            name: "preview-p",
            summary: "a proportional law with preview (the custom-controller example)",
            read: read_settings::<PreviewPSettings>,
        }),
    );
    let own = tdadp::scenario::Scenario::from_toml_in(
        "schema = 2\n[plant]\nkind = \"wmr\"\n[controller]\nkind = \"preview-p\"\ngain = [40.0, 60.0]\npreview_steps = 12\n",
        "preview-p",
        &[],
        registry.clone(),
    )?;
    let mut base = paper.scenario().clone();
    base.registry = registry.clone();
    let sweep = Sweep::from_toml(
        "base = \"paper\"\n[parameters]\nsteps = [5000]\n\"controller.gain\" = [[20.0, 30.0], [40.0, 60.0]]\n[controllers]\npreview-p = \"preview-p\"\n",
        "example",
        &|name| {
            if name == "preview-p" {
                Ok(own.clone())
            } else {
                Ok(base.clone())
            }
        },
    )?;
    let mut rows = Vec::new();
    for i in 0..sweep.total() {
        rows.push(sweep.run(i)?.0);
    }
    print!(
        "{}",
        tdadp::experiment::sweep::aggregate(&sweep.header(), rows.iter())
    );
    Ok(())
}
