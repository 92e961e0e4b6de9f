//! The servo's kinded sections: the initial policy, the critic law, the probing and the error
//! filter, each with its settings.

use super::*;

settings! {
    /// The LQI recipe of the initial policy (docs/servo.md §4): the bandwidth rule, the
    /// Riccati design of the reduced model, the critic and actor started from it.
    pub struct LqiStart {
        /// κ of ω_n = min(ω_max, κ / (T̂2 T)).
        bandwidth_delay_product: Real = 1.3; "–"; Rule::POSITIVE,
        /// ω_n follows T̂2 by the rule (false: ω_n = ω_max).
        bandwidth_from_delay: bool = true; "–"; Rule::ANY,
        /// ω_max per channel [v, ω].
        bandwidth_max_rad_s: [Real; 2] = [150.0, 150.0]; "rad/s"; Rule::POSITIVE,
        /// ζ of the designed poles.
        damping: Real = 1.0; "–"; Rule::POSITIVE,
        /// The critic starts at the design's value times this.
        critic_scale: Real = 1.0; "–"; Rule::POSITIVE,
        /// … and each of its weights times (1 + p·u), u uniform in [−1, 1], seeded.
        critic_perturbation: Real = 0.0; "–"; Rule::NON_NEGATIVE,
        /// The actor starts at the design's gain times this.
        actor_scale: Real = 1.0; "–"; Rule::POSITIVE,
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

settings! {
    /// The model critic's settings (HDP with the identifier as model network).
    pub struct ModelCriticSettings {
        /// RLS forgetting λ (memory 1/(1 − λ) updates).
        forgetting: Real = 0.999; "–"; Rule::open_closed(0.0, 1.0).says("λ in (0, 1]"),
        /// p0 of the initial covariance p0·I, in scaled value units whose design diagonal is
        /// 1 (the default: a weak prior); its trace is capped at 10 · p0 · 10.
        initial_covariance: Real = 1e3; "–"; Rule::POSITIVE,
        /// Virtual states per step beside the visited one, cycled from 64 Halton points of
        /// the scaled box s̃ ∈ [−1, 1]⁴.
        virtual_states: usize = 1; "–"; Rule::samples(64).says("0 ..= 64"),
    }
}

settings! {
    /// The LSTD critic's settings (measured transitions; docs/servo.md §10).
    pub struct LstdCriticSettings {
        /// Ridge ρ toward the initial weights.
        ridge: Real = 1e-3; "–"; Rule::POSITIVE,
        /// Column length without probing (with probing the probe's hold).
        period: usize = 1; "samples"; Rule::count(100_000),
        /// The critic and actor learn only while probing.
        only_while_probing: bool = false; "–"; Rule::ANY,
    }
}

settings! {
    /// The Q-function critic law's settings (docs/servo.md §5b): the data-driven critic of
    /// `learning::q_function` on the measured error, its integral and the register of the
    /// feedback commands sent, its policy the servo's feedback.
    pub struct QServoSettings {
        /// σ_e: the white Gaussian probing added to each feedback torque while learning (0:
        /// none, and the critic learns only where the loop excites it).
        probing_std_nm: Real = 0.05; "N·m"; Rule::NON_NEGATIVE,
        /// D̄: the declared upper bound of the input delay, the register's length (the
        /// default T̂2 + δ, δ the identifier's delay uncertainty: 14 at the paper's T̂2 = 12;
        /// at least T̂2; dim z = 4 + 2(D̄ + 1) ≤ 64).
        #[serde(skip_serializing_if = "Option::is_none")]
        input_delay_bound: Option<usize> = None; shown "T̂2 + δ"; "samples"; Rule::ANY,
        /// N, transitions per policy evaluation (the default twice the unknowns
        /// dim z (dim z + 1) / 2 + 1: 1 192 at D̄ = 14).
        #[serde(skip_serializing_if = "Option::is_none")]
        window: Option<usize> = None; shown "2 × unknowns"; "transitions"; Rule::ANY,
        /// Apply the policy improvement K = H_uu⁻¹ H_us after each evaluation (false: the
        /// frozen twin that probes and evaluates the design policy but never changes it).
        improve: bool = true; "–"; Rule::ANY,
        /// The critic learns and probes from max(`critic_start_step`, `actor_start_step`) to
        /// this fraction of the run, then its last gain is kept (0.5: the last quarter, the
        /// tail, is free of probing).
        learn_fraction: Real = 0.5; "–"; Rule::closed(0.0, 1.0).says("a fraction in [0, 1]"),
        /// The trust region: an improved gain that moves by more than this fraction
        /// ‖K_new − K‖_F / ‖K‖_F is rejected (`inf`: no limit).
        max_gain_change: Real = 0.25; "–";
            Rule::open_closed(0.0, Real::INFINITY).says("a fraction > 0, or inf (no trust region)"),
        /// The measured-cost guard: a window under a newly improved gain whose mean stage cost
        /// exceeds (1 + this) × the window before restores the old gain and stops improvement
        /// (`inf`: no guard).
        cost_guard: Real = 0.5; "–";
            Rule::closed(0.0, Real::INFINITY).says("a relative rise ≥ 0, or inf (no guard)"),
        /// A scaled error or command beyond this magnitude is divergence (≤ 1e12).
        divergence_bound: Real = 1e8; "–"; Rule::ANY,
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

settings! {
    /// Gaussian probing torque.
    pub struct GaussianProbing {
        /// Standard deviation per wheel torque.
        std_nm: Real = 0.5; "N·m"; Rule::NON_NEGATIVE,
        /// Probe over this first fraction of the run.
        fraction: Real = 0.5; "–"; Rule::closed(0.0, 1.0).says("a fraction in [0, 1]"),
        /// Each draw is held this many samples.
        #[serde(skip_serializing_if = "Option::is_none")]
        hold_steps: Option<usize> = None; shown "T̂2 + 1"; "samples"; Rule::count(100_000),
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

settings! {
    /// The error filter's settings.
    pub struct KalmanErrorFilter {
        /// Process-noise standard deviation per step: the one-step accuracy of the model with
        /// the identifier.
        process_std: Real = 3e-6; "state units/step"; Rule::POSITIVE,
        /// σ integrates the filtered error (false: the measured one).
        integrate_filtered: bool = true; "–"; Rule::ANY,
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
