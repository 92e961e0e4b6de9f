//! A plant with its true delay lines, actuator limit and sensor: eq. (1) as a stepper that can
//! be driven by the closed loop ([`super::Simulation`]) or from outside, one command at a time
//! (a reinforcement-learning environment, a hardware-in-the-loop harness).

use super::Divergence;
use crate::Real;
use crate::delay::{DelayLine, DelaySchedule};
use crate::plant::{Plant, PlantInput};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// White Gaussian noise on the measured state: the controller sees `ξ(k) + σ ∘ n(k)` with
/// `n(k) ~ N(0, I)` drawn independently every step; the plant, the metrics and the recorded
/// state stay true.
#[derive(Debug, Clone)]
pub struct MeasurementNoise {
    /// Standard deviation per state channel, in the state's units.
    pub std: Vec<Real>,
    /// Seed of the noise stream.
    pub seed: u64,
}

/// Everything [`DelayedPlant::new`] needs besides the plant.
#[derive(Debug, Clone)]
pub struct PlantSetup {
    /// The true state delay T1(k).
    pub state_delay: DelaySchedule,
    /// The true input delay T2(k).
    pub input_delay: DelaySchedule,
    /// ξ(k) for k < 0 (length n).
    pub state_history: Vec<Real>,
    /// τ(k) for k < 0 (length m).
    pub input_history: Vec<Real>,
    /// |τ_i| limit on the applied input (None: no saturation).
    pub input_limit: Option<Real>,
    /// Divergence bound on |ξ_i|.
    pub state_abs_max: Real,
    /// Divergence bound on |τ_i| commanded.
    pub command_abs_max: Real,
    /// Noise on the measured state (None: exact measurements).
    pub measurement_noise: Option<MeasurementNoise>,
}

/// The plant of eq. (1) with its true, possibly time-varying delays: at each step it takes the
/// command τ(k), applies `sat(τ(k − T2(k)))` with the state history `ξ(k − T1(k))`, and
/// produces ξ(k+1). It owns the truth the controller never sees (the delays, the exact state
/// when the sensor is noisy). Allocation-free after [`DelayedPlant::new`].
pub struct DelayedPlant {
    plant: Box<dyn Plant>,
    setup: PlantSetup,
    state_line: DelayLine,
    input_line: DelayLine,
    noise_rng: Option<ChaCha8Rng>,
    k: usize,
    x: Vec<Real>,
    x_next: Vec<Real>,
    measured: Vec<Real>,
    measurements: Vec<Real>,
    applied: Vec<Real>,
    aux: Vec<Real>,
    signals: Vec<Real>,
    delays: (usize, usize),
    state_names: Vec<String>,
    input_names: Vec<String>,
}

impl DelayedPlant {
    /// The plant at k = 0, its delay lines filled with the histories. The lengths of the
    /// histories and of the noise must match the plant (checked by the scenario layer).
    pub fn new(plant: Box<dyn Plant>, setup: PlantSetup) -> Self {
        let (n, m) = (plant.state_dim(), plant.input_dim());
        let x = plant.initial_state();
        let state_line = DelayLine::new(n, setup.state_delay.max(), &setup.state_history);
        let input_line = DelayLine::new(m, setup.input_delay.max(), &setup.input_history);
        let noise_rng = setup
            .measurement_noise
            .as_ref()
            .map(|noise| ChaCha8Rng::seed_from_u64(noise.seed));
        let mut delayed = DelayedPlant {
            aux: plant.initial_aux(),
            signals: vec![0.0; plant.signal_names().len()],
            measurements: vec![0.0; plant.measurement_names().len()],
            state_names: plant.state_names(),
            input_names: (1..=m).map(|i| format!("tau{i}")).collect(),
            x_next: vec![0.0; n],
            measured: x.clone(),
            applied: vec![0.0; m],
            x,
            plant,
            setup,
            state_line,
            input_line,
            noise_rng,
            k: 0,
            delays: (0, 0),
        };
        delayed.measure();
        delayed
    }

    /// The plant itself.
    pub fn plant(&self) -> &dyn Plant {
        self.plant.as_ref()
    }

    /// Step index k of the current state.
    pub fn step_index(&self) -> usize {
        self.k
    }

    /// The true ξ(k).
    pub fn state(&self) -> &[Real] {
        &self.x
    }

    /// What a controller measures of the state at k: ξ(k), plus noise if the sensor is noisy.
    pub fn measured_state(&self) -> &[Real] {
        &self.measured
    }

    /// The plant's declared extra measurements at k (e.g. the WMR's wheel lug phases).
    pub fn measurements(&self) -> &[Real] {
        &self.measurements
    }

    /// Names of the state components.
    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }

    /// Names of the inputs (`tau1`, `tau2`, …).
    pub fn input_names(&self) -> &[String] {
        &self.input_names
    }

    /// The applied input `sat(τ(k − T2(k)))` of the last [`DelayedPlant::apply`].
    pub fn applied(&self) -> &[Real] {
        &self.applied
    }

    /// The true (T1(k), T2(k)) of the last [`DelayedPlant::apply`].
    pub fn delays(&self) -> (usize, usize) {
        self.delays
    }

    /// The plant's extra signals of the last step (e.g. the soil resistance torques).
    pub fn signals(&self) -> &[Real] {
        &self.signals
    }

    /// Whether the sensor adds noise to the measured state.
    pub fn has_measurement_noise(&self) -> bool {
        self.setup.measurement_noise.is_some()
    }

    /// The actuator limit on the applied input.
    pub fn input_limit(&self) -> Option<Real> {
        self.setup.input_limit
    }

    /// Takes the command τ(k) and computes the applied input and ξ(k+1) (made current by
    /// [`DelayedPlant::advance`]). A non-finite command, or one beyond the command bound, is a
    /// divergence at step k and changes nothing.
    pub fn apply(&mut self, command: &[Real]) -> Result<(), Divergence> {
        let k = self.k;
        for (i, &u) in command.iter().enumerate() {
            if !u.is_finite() || u.abs() > self.setup.command_abs_max {
                let signal = format!("command {}", self.input_names[i]);
                return Err(Divergence::new(k, signal, u, self.setup.command_abs_max));
            }
        }
        self.input_line.push(command);
        self.state_line.push(&self.x);
        let t2 = self.setup.input_delay.next_delay();
        let t1 = self.setup.state_delay.next_delay();
        self.delays = (t1, t2);
        self.applied.copy_from_slice(self.input_line.delayed(t2));
        if let Some(limit) = self.setup.input_limit {
            for u in &mut self.applied {
                *u = u.clamp(-limit, limit);
            }
        }
        let input = PlantInput {
            step: k,
            state: &self.x,
            delayed_state: self.state_line.delayed(t1),
            applied_input: &self.applied,
        };
        self.plant
            .step(&input, &mut self.aux, &mut self.x_next, &mut self.signals);
        Ok(())
    }

    /// Makes ξ(k+1) current. A non-finite state, or one beyond the state bound, is a
    /// divergence at step k + 1 (and the state stays at ξ(k)).
    pub fn advance(&mut self) -> Result<(), Divergence> {
        for (i, &x) in self.x_next.iter().enumerate() {
            if !x.is_finite() || x.abs() > self.setup.state_abs_max {
                let signal = format!("state {}", self.state_names[i]);
                return Err(Divergence::new(
                    self.k + 1,
                    signal,
                    x,
                    self.setup.state_abs_max,
                ));
            }
        }
        std::mem::swap(&mut self.x, &mut self.x_next);
        self.k += 1;
        self.measure();
        Ok(())
    }

    /// One whole step: [`DelayedPlant::apply`] then [`DelayedPlant::advance`].
    pub fn step(&mut self, command: &[Real]) -> Result<(), Divergence> {
        self.apply(command)?;
        self.advance()
    }

    /// A fresh episode from `state` (an excitation reset: the system re-placed by hand): the
    /// state history restarts from it and the input history from zero.
    pub fn restart(&mut self, state: &[Real]) {
        self.x.copy_from_slice(state);
        self.state_line.fill(&self.x);
        self.applied.fill(0.0);
        self.input_line.fill(&self.applied);
        self.measure();
    }

    /// Reads the sensor at the current step.
    fn measure(&mut self) {
        self.measured.copy_from_slice(&self.x);
        if let (Some(rng), Some(noise)) = (&mut self.noise_rng, &self.setup.measurement_noise) {
            for (y, s) in self.measured.iter_mut().zip(&noise.std) {
                *y += s * standard_normal(rng);
            }
        }
        self.plant
            .measure(self.k, &self.x, &self.aux, &mut self.measurements);
    }
}

/// One N(0, 1) draw by the Box–Muller transform (one of its pair; deterministic and
/// allocation-free).
fn standard_normal(rng: &mut ChaCha8Rng) -> Real {
    // u1 in (0, 1] so that ln(u1) is finite.
    let u1: Real = 1.0 - rng.random::<Real>();
    let u2: Real = rng.random::<Real>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_normal_draws_have_unit_variance() {
        // 200,000 draws: the sample mean has standard error 1/√n ≈ 2.2e-3 and the sample
        // variance about √(2/n) ≈ 3.2e-3; five standard errors bound both.
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 200_000;
        let xs: Vec<Real> = (0..n).map(|_| standard_normal(&mut rng)).collect();
        let mean = xs.iter().sum::<Real>() / n as Real;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / (n - 1) as Real;
        assert!(mean.abs() < 5.0 * 2.3e-3, "mean {mean}");
        assert!((var - 1.0).abs() < 5.0 * 3.2e-3, "variance {var}");
    }
}
