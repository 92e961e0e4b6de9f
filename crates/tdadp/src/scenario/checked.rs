//! A scenario that passed every check, and what is built from it: the simulation, with the
//! scenario's controller or a caller's.

use super::*;

/// A scenario that passed every check; the only way to build a simulation.
#[derive(Debug, Clone)]
pub struct CheckedScenario {
    pub(super) scenario: Scenario,
    pub(super) warnings: Vec<Warning>,
}

impl CheckedScenario {
    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Allowed but questionable settings.
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// The same checked scenario with another seed (no rule depends on the seed): what an
    /// environment's seeded reset runs.
    pub fn with_seed(&self, seed: u64) -> CheckedScenario {
        let mut c = self.clone();
        c.scenario.seed = seed;
        c
    }

    /// Calls `f` with the context the scenario's controller is checked against and built
    /// with (for designs and custom controllers).
    pub fn with_context<R>(&self, f: impl FnOnce(&ControllerContext<'_>) -> R) -> R {
        let s = &self.scenario;
        let parts = s.parts();
        f(&s.context(&parts, s.plant.names(s.dt_s).measurements))
    }

    /// Builds the simulation, recording the trajectory if `record` is true.
    pub fn build(&self, record: bool) -> Result<Simulation, ConfigError> {
        self.build_with_weights(record, None)
    }

    /// Builds the simulation with a learning controller starting from `weights` (the
    /// `weights.json` of an earlier run; required when the scenario names
    /// `controller.initial_weights`, whose file the caller reads).
    pub fn build_with_weights(
        &self,
        record: bool,
        weights: Option<&Weights>,
    ) -> Result<Simulation, ConfigError> {
        self.build_with_controller(record, |ctx| self.scenario.controller.build(ctx, weights))
    }

    /// Builds the simulation of this scenario's plant, delays, sensor and reference under a
    /// controller of the caller's, made by `make` from the same context (and so the same
    /// seeds) the scenario's own controller would get.
    ///
    /// ```
    /// use tdadp::control::{Built, open_loop::OpenLoop};
    /// let paper = tdadp::scenario::presets::find("paper").unwrap();
    /// let checked = paper.checked_with(&[("steps", "100")]).unwrap();
    /// let mut sim = checked
    ///     .build_with_controller(false, |ctx| {
    ///         let zero = OpenLoop { dt_s: ctx.dt_s, times_s: vec![0.0], torques: vec![vec![0.0; 2]] };
    ///         Ok(Built::new(Box::new(zero)))
    ///     })
    ///     .unwrap();
    /// sim.run();
    /// assert_eq!(sim.finish().termination.steps_run(), 100);
    /// ```
    ///
    /// With `output.trajectory = false` nothing is recorded whatever `record` says.
    pub fn build_with_controller(
        &self,
        record: bool,
        make: impl FnOnce(&ControllerContext<'_>) -> Result<Built, ConfigError>,
    ) -> Result<Simulation, ConfigError> {
        let s = &self.scenario;
        let sim = self.simulation(make)?;
        if !(record && s.output.trajectory) {
            return Ok(sim);
        }
        self.check_recording(sim.layout())?;
        Ok(sim.record(s.output.record_every, s.plant.planar_pose()))
    }

    /// `Ok` unless the scenario names `controller.initial_weights`: for the callers that
    /// start every run cold (`what`: a comparison, a sweep, Python), which would otherwise
    /// accept it here and fail at the first build.
    pub fn cold_start_only(&self, what: &str) -> Result<(), ConfigError> {
        match self.scenario.controller.initial_weights() {
            None => Ok(()),
            Some(path) => Err(ConfigError::invalid(
                "controller.initial_weights",
                path,
                format!(
                    "none here: only `tdadp run` reads a weights file, {what} starts every run cold (remove the key)"
                ),
            )),
        }
    }

    /// Builds the simulation once without running it and checks what only a build knows (the
    /// recorded trajectory's size): [`Scenario::check`] does this for a scenario without
    /// `controller.initial_weights`; a caller that read that file passes its weights here.
    pub fn check_build(&self, weights: Option<&Weights>) -> Result<(), ConfigError> {
        let sim = self.simulation(|ctx| self.scenario.controller.build(ctx, weights))?;
        if self.scenario.output.trajectory {
            self.check_recording(sim.layout())?;
        }
        Ok(())
    }

    /// The recorded trajectory (rows × columns of 8 bytes, held until the run ends) against
    /// [`crate::budget::RECORDING_BYTES`].
    pub(super) fn check_recording(
        &self,
        layout: &crate::sim::RunLayout,
    ) -> Result<(), ConfigError> {
        let s = &self.scenario;
        let columns = crate::sim::Trajectory::columns(layout, s.plant.planar_pose()).len();
        let row_bytes = columns.max(1).saturating_mul(std::mem::size_of::<Real>());
        let rows = s.steps / s.output.record_every + 1;
        let max_rows = (crate::budget::RECORDING_BYTES / row_bytes).max(2);
        crate::budget::check_bytes(
            "output.record_every",
            s.output.record_every,
            &format!("a recorded trajectory ({rows} rows of {columns} columns)"),
            rows.saturating_mul(row_bytes),
            crate::budget::RECORDING_BYTES,
            &format!(
                "output.record_every ≥ {}, or output.trajectory = false to keep the metrics only",
                s.steps / (max_rows - 1) + 1
            ),
        )
    }

    /// The simulation, not recording.
    fn simulation(
        &self,
        make: impl FnOnce(&ControllerContext<'_>) -> Result<Built, ConfigError>,
    ) -> Result<Simulation, ConfigError> {
        let s = &self.scenario;
        let plant = s.plant.build(s.dt_s);
        let parts = s.parts();
        let controller = make(&s.context(&parts, plant.measurement_names()))?;
        let Parts { reference, .. } = parts;
        let (state_delay, input_delay) = s.delay.schedules(
            stream_seed(s.seed, seed::STATE_DELAY),
            stream_seed(s.seed, seed::INPUT_DELAY),
        );
        let setup = PlantSetup {
            state_delay,
            input_delay,
            state_history: s
                .delay
                .state_history
                .clone()
                .unwrap_or_else(|| plant.initial_state()),
            input_history: s
                .delay
                .input_history
                .clone()
                .unwrap_or_else(|| vec![0.0; plant.input_dim()]),
            input_limit: s.actuator.torque_limit_nm,
            state_abs_max: s.limits.state_abs_max,
            command_abs_max: s.limits.command_abs_max,
            measurement_noise: s.sensor.noise_std.clone().map(|std| MeasurementNoise {
                std,
                seed: stream_seed(s.seed, seed::MEASUREMENT_NOISE),
            }),
        };
        Ok(Simulation::new(
            DelayedPlant::new(plant, setup),
            controller,
            reference,
            s.steps,
            s.limits.diagnostic_abs_max,
        )
        .log_learning())
    }
}
