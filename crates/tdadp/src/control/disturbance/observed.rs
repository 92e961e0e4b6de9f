//! A baseline with the disturbance observer (the `-dob` variants): the wrapper controller, its
//! check against the plant and its assembly.

use super::*;

/// A baseline with the disturbance observer (the `-dob` variants): the inner controller's
/// command minus `g⁻¹ ŵ(k+D|k)`, the observer's bias and ripple previewed by D. The inner
/// controller is unchanged; its register holds its own command (equal to what the plant gets
/// minus the observer's correction while nothing saturates).
pub struct Observed {
    inner: Box<dyn Controller>,
    observer: DisturbanceObserver,
    torque_limit: Option<Real>,
    name: String,
}

impl Observed {
    /// `inner` with `observer`, the plant's torque limit known.
    pub fn new(
        inner: Box<dyn Controller>,
        observer: DisturbanceObserver,
        torque_limit: Option<Real>,
    ) -> Self {
        let name = format!("{}+dob", inner.name());
        Observed {
            inner,
            observer,
            torque_limit,
            name,
        }
    }
}

impl Controller for Observed {
    fn name(&self) -> &str {
        &self.name
    }

    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
        if obs.new_episode {
            self.observer.start_episode();
        }
        let x = [obs.state[0], obs.state[1]];
        let phase = self.observer.phase_of(obs);
        self.observer.observe(x, phase, None);
        self.inner.control(obs, command);
        let mut xd = [0.0; 2];
        obs.reference.desired(obs.step + self.observer.d, &mut xd);
        let w = self.observer.preview(phase, xd);
        let correction = self.observer.model.g_inv_times(w);
        let mut saturated = false;
        let mut applied = [0.0; 2];
        for c in 0..2 {
            command[c] -= correction[c];
            applied[c] = command[c];
            if let Some(l) = self.torque_limit
                && command[c].abs() > l
            {
                saturated = true;
                applied[c] = command[c].clamp(-l, l);
            }
        }
        self.observer.record(applied, saturated, phase, x);
    }

    fn diagnostic_names(&self) -> Vec<String> {
        self.inner.diagnostic_names()
    }

    fn diagnostics(&self, out: &mut [Real]) {
        self.inner.diagnostics(out);
    }

    fn visit_weights(&self, f: &mut dyn FnMut(&str, usize, &[Real])) {
        self.inner.visit_weights(f);
    }

    fn load_weights(&mut self, w: &Weights) -> Result<(), String> {
        self.inner.load_weights(w)
    }

    fn report(&self) -> ControllerReport {
        let mut report = self.inner.report();
        report.0.insert(
            "disturbance_observer".into(),
            serde_json::json!({
                "bias": self.observer.bias(),
                "learning_updates": self.observer.learn_updates,
            }),
        );
        report
    }
}

/// Checks a baseline's `[controller.disturbance_observer]` (if any) against the plant: its
/// ranges and, with a ripple block, the lug-phase measurements.
pub(crate) fn check_observer(
    config: Option<&ObserverConfig>,
    ctx: &crate::control::ControllerContext<'_>,
) -> Result<(), ConfigError> {
    if let Some(o) = config {
        o.check(OBSERVER_KEY)?;
        DisturbanceObserver::phase_indices(
            &ctx.measurement_names,
            o.has_ripple_block(),
            &format!("{OBSERVER_KEY}.{}", o.ripple_key()),
        )?;
    }
    Ok(())
}

/// Where a baseline declares its observer.
pub const OBSERVER_KEY: &str = "controller.disturbance_observer";

/// A baseline's controller with its observer (the `-dob` variants), or unchanged without
/// one. The observer predicts with the same nominal model as the baseline.
pub(crate) fn with_observer(
    config: Option<&ObserverConfig>,
    ctx: &crate::control::ControllerContext<'_>,
    model: &crate::plant::wmr::WmrModel,
    built: crate::control::Built,
) -> Result<crate::control::Built, ConfigError> {
    let Some(o) = config else {
        return Ok(built);
    };
    o.check(OBSERVER_KEY)?;
    let phases = DisturbanceObserver::phase_indices(
        &ctx.measurement_names,
        o.has_ripple_block(),
        &format!("{OBSERVER_KEY}.{}", o.ripple_key()),
    )?;
    let nominal = NominalWmr::new(
        model.params.clone(),
        model.dt_s,
        crate::control::servo::design::Knowledge::Nominal,
    );
    let terms = ExtraTerms {
        bias: true,
        ripple: true,
        ..ExtraTerms::default()
    };
    let observer = DisturbanceObserver::new(o, terms, nominal, [0.0; 2], phases);
    Ok(crate::control::Built {
        controller: Box::new(Observed::new(built.controller, observer, ctx.input_limit)),
        resets: built.resets,
    })
}
