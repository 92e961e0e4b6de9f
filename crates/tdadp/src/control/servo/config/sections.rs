//! The servo's kinded sections: the initial policy, the critic law, the probing and the error
//! filter, each with its settings.

use super::*;

/// The LQI recipe of the initial policy (docs/servo.md §4): the bandwidth rule, the Riccati
/// design of the reduced model, the critic and actor started from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqiStart {
    /// κ of the rule ω_n = min(ω_max, κ / (T̂2 T)) (default 1.3).
    pub bandwidth_delay_product: Real,
    /// Whether ω_n follows the delay estimate by the rule (default true); false: ω_n = ω_max.
    pub bandwidth_from_delay: bool,
    /// ω_max per channel [v, ω], rad/s (default [150, 150]).
    pub bandwidth_max_rad_s: [Real; 2],
    /// ζ of the designed poles (default 1).
    pub damping: Real,
    /// The critic starts at the design's value times this (default 1).
    pub critic_scale: Real,
    /// … and each of its weights times (1 + p·u), u uniform in [−1, 1], seeded (default 0).
    pub critic_perturbation: Real,
    /// The actor starts at the design's gain times this (default 1).
    pub actor_scale: Real,
}

impl Default for LqiStart {
    fn default() -> Self {
        LqiStart {
            bandwidth_delay_product: 1.3,
            bandwidth_from_delay: true,
            bandwidth_max_rad_s: [150.0, 150.0],
            damping: 1.0,
            critic_scale: 1.0,
            critic_perturbation: 0.0,
            actor_scale: 1.0,
        }
    }
}

kinded! {
    /// How the servo's initial policy is made (`initial_policy`).
    pub enum InitialPolicy {
        /// The LQI design of the nominal reduced model, its weights from the bandwidth rule.
        "lqi" => Lqi(LqiStart),
    }
}

impl Default for InitialPolicy {
    fn default() -> Self {
        InitialPolicy::Lqi(LqiStart::default())
    }
}

/// The model critic's settings (HDP with the identifier as model network).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelCriticSettings {
    /// RLS forgetting λ in (0, 1] (memory 1/(1 − λ) updates; default 0.999).
    pub forgetting: Real,
    /// Initial covariance p0 · I, in scaled value units whose design diagonal is 1 (default
    /// 1e3: a weak prior); its trace is capped at 10 · p0 · 10.
    pub initial_covariance: Real,
    /// Virtual states per step beside the visited one, cycled from 64 Halton points of the
    /// scaled box s̃ ∈ [−1, 1]⁴ (default 1).
    pub virtual_states: usize,
}

impl Default for ModelCriticSettings {
    fn default() -> Self {
        ModelCriticSettings {
            forgetting: 0.999,
            initial_covariance: 1e3,
            virtual_states: 1,
        }
    }
}

/// The LSTD critic's settings (measured transitions; docs/servo.md §10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LstdCriticSettings {
    /// Ridge ρ toward the initial weights (default 1e-3).
    pub ridge: Real,
    /// Column length without probing, samples (default 1; with probing the probe's hold).
    pub period: usize,
    /// The critic and actor learn only while probing (default false).
    pub only_while_probing: bool,
}

impl Default for LstdCriticSettings {
    fn default() -> Self {
        LstdCriticSettings {
            ridge: 1e-3,
            period: 1,
            only_while_probing: false,
        }
    }
}

/// The Q-function critic law's settings (docs/servo.md §5b): the data-driven critic of
/// `learning::q_function` on the measured error, its integral and the register of the
/// feedback commands sent, its policy the servo's feedback.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QServoSettings {
    /// σ_e, N·m: the white Gaussian probing added to each feedback torque while learning
    /// (default 0.05; 0: none, and the critic learns only where the loop excites it).
    pub probing_std_nm: Real,
    /// D̄, samples: the declared upper bound of the input delay, the register's length
    /// (default T̂2 + the identifier's delay uncertainty δ: 14 at the paper's T̂2 = 12; at
    /// least T̂2, so that the design policy is expressible on the register).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_delay_bound: Option<usize>,
    /// N, transitions per policy evaluation (default twice the unknowns
    /// dim z (dim z + 1) / 2 + 1: 1 192 at D̄ = 14).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window: Option<usize>,
    /// Apply the policy improvement K = H_uu⁻¹ H_us after each evaluation (default true;
    /// false: the frozen twin that probes and evaluates the design policy but never changes
    /// it).
    pub improve: bool,
    /// The critic learns and probes from max(`critic_start_step`, `actor_start_step`) to this
    /// fraction of the run, then its last gain is kept (default 0.5: the tail, the last
    /// quarter, is free of probing).
    pub learn_fraction: Real,
    /// The trust region: an improved gain that moves by more than this fraction
    /// ‖K_new − K‖_F / ‖K‖_F is rejected (default 0.25; `inf`: no limit).
    pub max_gain_change: Real,
    /// The measured-cost guard: a window under a newly improved gain whose mean stage cost
    /// exceeds (1 + this) × the window before restores the old gain and stops improvement
    /// (default 0.5; `inf`: no guard).
    pub cost_guard: Real,
    /// A scaled error or command beyond this magnitude is divergence (default 1e8).
    pub divergence_bound: Real,
}

impl Default for QServoSettings {
    fn default() -> Self {
        QServoSettings {
            probing_std_nm: 0.05,
            input_delay_bound: None,
            window: None,
            improve: true,
            learn_fraction: 0.5,
            max_gain_change: 0.25,
            cost_guard: 0.5,
            divergence_bound: 1e8,
        }
    }
}

kinded! {
    /// How the critic evaluates the policy (`critic_law`).
    pub enum ServoCriticLaw {
        /// HDP with the identifier as model network: the normalized Bellman residual of the
        /// current policy on the identified reduced model, by recursive least squares.
        "model" => Model(ModelCriticSettings),
        /// LSTD on measured transitions (needs probing; measured biased under delay errors).
        "lstd" => Lstd(LstdCriticSettings),
        /// The Q-function of the feedback over the measured error, its integral and the
        /// register of the commands sent, from measured transitions only; the feedback is
        /// its policy (docs/servo.md §5b).
        "q" => Q(QServoSettings),
    }
}

impl Default for ServoCriticLaw {
    fn default() -> Self {
        ServoCriticLaw::Model(ModelCriticSettings::default())
    }
}

/// Gaussian probing torque.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaussianProbing {
    /// Standard deviation per wheel torque, N·m (default 0.5).
    pub std_nm: Real,
    /// Over this first fraction of the run (default 0.5).
    pub fraction: Real,
    /// Each draw is held this many samples (default T̂2 + 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_steps: Option<usize>,
}

impl Default for GaussianProbing {
    fn default() -> Self {
        GaussianProbing {
            std_nm: 0.5,
            fraction: 0.5,
            hold_steps: None,
        }
    }
}

kinded! {
    /// Persistent excitation added to the feedback (`probing`).
    pub enum Probing {
        /// None (the model critic needs none).
        "none" => None(NoSettings),
        /// Held white Gaussian torque.
        "gaussian" => Gaussian(GaussianProbing),
    }
}

impl Default for Probing {
    fn default() -> Self {
        Probing::None(NoSettings {})
    }
}

/// The error filter's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KalmanErrorFilter {
    /// Process-noise standard deviation per step, state units: the one-step accuracy of the
    /// model with the identifier (default 3e-6).
    pub process_std: Real,
    /// σ integrates the filtered error (default true; false: the measured one).
    pub integrate_filtered: bool,
}

impl Default for KalmanErrorFilter {
    fn default() -> Self {
        KalmanErrorFilter {
            process_std: 3e-6,
            integrate_filtered: true,
        }
    }
}

kinded! {
    /// The filter on the measured tracking error (`error_filter`), for sensor noise.
    pub enum ErrorFilter {
        /// The measured error is used as it is.
        "none" => None(NoSettings),
        /// A Kalman filter on e(k+1) = A e + G u(k − D) + (identified residual), its
        /// measurement-noise level from the identifier's innovations.
        "kalman" => Kalman(KalmanErrorFilter),
    }
}

impl Default for ErrorFilter {
    fn default() -> Self {
        ErrorFilter::Kalman(KalmanErrorFilter::default())
    }
}
