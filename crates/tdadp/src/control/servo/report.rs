//! What the servo reports: the diagnostics beyond the convention's weight norms, residuals and
//! identifier errors (allocation-free, every step), and the end-of-run report of
//! `summary.json` (`controller_report`): the design, the learning counters, the critic on a
//! fixed test set against its start and the Riccati value, the identifier's settling over the
//! tail, and the resistance network's first harmonic against the nominal lug term.

use super::AdpServo;
use super::learning::{CRITIC_LEN, quad_features};
use crate::Real;
use crate::control::ControllerReport;
use crate::control::disturbance::MAX_FEATURES;
use serde_json::{Value, json};

/// The servo's own diagnostics, each with a channel suffix `_1` (v), `_2` (ω): the bias
/// weight (state units per step), the ripple's first-harmonic amplitude with both sides at one
/// phase, the reduced state's error and integral parts, the filtered error and the identified
/// input-gain error.
pub const EXTRA_DIAGNOSTICS: [&str; 6] = [
    "bias",
    "ripple_amplitude",
    "reduced_error",
    "reduced_integral",
    "filtered_error",
    "gain_error",
];

/// ‖now − then‖ / ‖now‖ (None without a snapshot or when `now` is zero).
fn relative_change(now: &[Real], then: Option<&[Real]>) -> Option<Real> {
    let then = then?;
    let diff: Real = now.iter().zip(then).map(|(a, b)| (a - b).powi(2)).sum();
    let norm: Real = now.iter().map(|a| a * a).sum();
    (norm > 0.0).then(|| (diff / norm).sqrt())
}

/// Max and mean of |a_i − b_i| / |b_i|.
fn relative_differences(a: &[Real], b: &[Real]) -> Value {
    let r: Vec<Real> = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / y.abs())
        .collect();
    json!({
        "max": r.iter().copied().fold(0.0, Real::max),
        "mean": r.iter().sum::<Real>() / r.len().max(1) as Real,
    })
}

impl AdpServo {
    /// Writes [`EXTRA_DIAGNOSTICS`] (two values each) into `out`.
    pub(super) fn extra_diagnostics(&self, out: &mut [Real]) {
        let b = self.bias();
        let amp = self.ripple_amplitude_common_phase();
        let dl = self.gain_errors();
        let st = &self.state;
        let values = [
            b,
            amp,
            [st.s_now[0], st.s_now[1]],
            [st.s_now[2], st.s_now[3]],
            st.e_filt,
            dl,
        ];
        for (i, v) in values.iter().enumerate() {
            out[2 * i] = v[0];
            out[2 * i + 1] = v[1];
        }
    }

    /// The ripple weights of channel c.
    fn ripple_slice(&self, c: usize) -> &[Real] {
        match self.observer.layout.ripple {
            Some((lo, hi)) => &self.observer.filters[c].theta[lo..hi],
            None => &[],
        }
    }

    /// First-harmonic amplitude per channel of the learned ripple when both sides share one
    /// phase (the `paper` lug phase ϑ = kT): |Σ_i (a_ci, b_ci)|, in ξ(k+1) units. With the
    /// wheel-angle Fourier basis, the largest such amplitude over its orders.
    pub fn ripple_amplitude_common_phase(&self) -> [Real; 2] {
        let blocks = self.observer.fourier_orders().map_or(1, <[u32]>::len);
        [0, 1].map(|c| {
            let r = self.ripple_slice(c);
            let mut best: Real = 0.0;
            for q in 0..blocks {
                let Some(w) = r.get(4 * q..4 * q + 4) else {
                    break;
                };
                let a = w[0] + w[2];
                let b = w[1] + w[3];
                let amplitude = (a * a + b * b).sqrt();
                if q == 0 {
                    best = amplitude;
                } else {
                    best = best.max(amplitude);
                }
            }
            best
        })
    }

    /// With the wheel-angle Fourier basis, per order of the basis and channel, the learned
    /// amplitude of each side, |(a_qci, b_qci)| (in ξ(k+1) units), and per channel the order
    /// whose larger side is strongest: the lug count the resistance network found without
    /// being told it. None with the lug model.
    pub fn fourier_ripple(&self) -> Option<Value> {
        let orders = self.observer.fourier_orders()?;
        let amplitude = [0, 1].map(|c| {
            let r = self.ripple_slice(c);
            (0..orders.len())
                .map(|q| {
                    [0, 1].map(|side| {
                        let i = 4 * q + 2 * side;
                        r.get(i..i + 2).map_or(0.0, |ab| ab[0].hypot(ab[1]))
                    })
                })
                .collect::<Vec<_>>()
        });
        let strongest = amplitude.clone().map(|per_order| {
            let mut best = (0, 0.0);
            for (q, a) in per_order.iter().enumerate() {
                let m = a[0].max(a[1]);
                if m > best.1 {
                    best = (q, m);
                }
            }
            orders.get(best.0).copied().unwrap_or(0)
        });
        Some(json!({
            "basis": "wheel-fourier",
            "orders": orders,
            "amplitude_per_order_per_side": amplitude,
            "strongest_order": strongest,
        }))
    }

    /// First-harmonic amplitude per channel and side, |(a_ci, b_ci)| (the `wheel` lug phase,
    /// where the sides' phases differ and each side is identifiable).
    pub fn ripple_amplitude_per_side(&self) -> [[Real; 2]; 2] {
        [0, 1].map(|c| {
            let r = self.ripple_slice(c);
            [0, 1].map(|side| {
                if r.len() < 4 {
                    return 0.0;
                }
                (r[2 * side].powi(2) + r[2 * side + 1].powi(2)).sqrt()
            })
        })
    }

    /// The first-harmonic amplitude per side that a lug ripple of unit A_RC adds to ξ(k+1) in
    /// the nominal model, on flat ground at speed (sgn ≈ 1): T F_N / (m cos β) on v and
    /// T d F_N / I on ω, F_N = m g / 2 (docs/servo.md §6). The learned amplitude over this is
    /// the A_RC the resistance network found (per side; the sum of the sides at one phase).
    pub fn ripple_per_unit_lug_term(&self) -> [Real; 2] {
        let p = &self.model.params;
        let fa = p.mass_kg * p.gravity_m_s2 / 2.0 * self.derived.dt;
        [
            fa / (p.mass_kg * p.body_pitch_deg.to_radians().cos()),
            fa * p.half_track_m / p.inertia_kg_m2,
        ]
    }

    /// J = wᵀφ(s̃) at every test point.
    fn values_at_test_points(&self, w: &[Real; CRITIC_LEN]) -> Vec<Real> {
        let mut phi = [0.0; CRITIC_LEN];
        self.virtual_states
            .iter()
            .map(|s| {
                quad_features(s, &mut phi);
                phi.iter().zip(w).map(|(a, b)| a * b).sum()
            })
            .collect()
    }

    /// The critic at the end against its start and against the Riccati value of the nominal
    /// (linearized) reduced model, on the 64 Halton points of s̃ ∈ [−1, 1]⁴.
    fn critic_test(&self) -> Value {
        let end = self.values_at_test_points(self.critic_weights());
        let start = self.values_at_test_points(&self.critic_start);
        let riccati = self.values_at_test_points(&self.riccati);
        json!({
            "test_points": self.virtual_states.len(),
            "end_vs_start": relative_differences(&end, &start),
            "end_vs_riccati": relative_differences(&end, &riccati),
            "start_vs_riccati": relative_differences(&start, &riccati),
        })
    }

    /// Relative change of the weights over the tail, ‖W(end) − W(tail start)‖ / ‖W(end)‖, by
    /// network and block.
    fn settling(&self) -> Value {
        let now = [
            self.observer.filters[0].theta,
            self.observer.filters[1].theta,
        ];
        let then = self.log.tail_theta.as_ref();
        let id = self.observer.layout.identifier_len();
        let len = self.observer.layout.len;
        let cat = |t: &[[Real; MAX_FEATURES]; 2], r: std::ops::Range<usize>| {
            [&t[0][r.clone()], &t[1][r]].concat()
        };
        let change = |r: std::ops::Range<usize>| {
            relative_change(&cat(&now, r.clone()), then.map(|t| cat(t, r)).as_deref())
        };
        let block = |idx: Option<usize>| idx.and_then(|i| change(i..i + 1));
        let critic = relative_change(
            self.critic_weights(),
            self.log.tail_critic.as_ref().map(|t| &t[..]),
        );
        let actor = relative_change(
            self.actor.k.as_flattened(),
            self.log.tail_actor.as_ref().map(|t| t.as_flattened()),
        );
        json!({
            "identifier": change(0..id),
            "identifier_bias": block(self.observer.layout.bias),
            "identifier_gain_error": block(self.observer.layout.gain),
            "resistance": change(id..len),
            "identifier_and_resistance": change(0..len),
            "critic": critic,
            "actor": actor,
        })
    }

    /// The design's numbers.
    fn design_report(&self) -> Value {
        let d = &self.design;
        json!({
            "omega_n_rad_s": d.weights.omega_n,
            "q_e": d.weights.q_e,
            "q_sigma": d.weights.q_sigma,
            "r": d.r,
            "a": d.a,
            "riccati_value_matrix": d.p,
            "lqr_gain": d.k,
            "closed_loop_radius": d.closed_loop_radius,
            "scale": self.scale,
            "holdoff_steps": self.derived.holdoff,
            "operating_point": self.operating_point,
        })
    }

    /// The learning counters and estimates.
    fn learning_report(&self) -> Value {
        let n = self.log.innovation_n.max(1) as Real;
        let f = &self.observer.filters;
        let st = &self.state;
        json!({
            "critic_model_updates": self.model_critic.updates,
            "critic_model_residual_rms": self.model_critic.residual_rms,
            "critic_model_residual_rms_initial_weights": self.model_critic.residual_initial_rms,
            "critic_columns": self.lstd.columns,
            "critic_average_cost": self.lstd.average_cost,
            "critic_energy": self.lstd.energy,
            "actor_updates": self.actor.applied,
            "actor_rejected_by_projection": self.actor.rejected,
            "actor_last_curvature": self.actor.curvature,
            "innovation_rms_tail": [
                (self.log.innovation_sq[0] / n).sqrt(),
                (self.log.innovation_sq[1] / n).sqrt(),
            ],
            "bias": self.bias(),
            "input_gain_relative_error": self.gain_errors(),
            "noise_std_estimate": [f[0].noise_var.sqrt(), f[1].noise_var.sqrt()],
            "bias_jumps": [f[0].jumps, f[1].jumps],
            "saturated_steps": self.log.saturated_steps,
            "learning_steps": self.log.learning_steps,
            "first_learning_step": self.log.first_learning_step,
            "error_filter_gain": st.filter_gain,
            "innovation_autocovariance": [st.cov0, st.cov1],
            "max_column_energy": self.log.max_column_energy,
        })
    }

    /// The q law's report: the learned gain (raw units: N·m per m/s, rad/s, m, rad and per
    /// N·m of the register), its start, its relative change from the start and over the
    /// tail, the windows evaluated and rejected, the probing's cost and the divergence.
    fn q_report(&self) -> Option<Value> {
        let q = self.q_law.as_ref()?;
        let c = &q.critic;
        let rel = |a: &nalgebra::DMatrix<Real>, b: &nalgebra::DMatrix<Real>| {
            let n = b.norm();
            (n > 0.0).then(|| (a - b).norm() / n)
        };
        let rows = |m: &nalgebra::DMatrix<Real>| -> Vec<Vec<Real>> {
            (0..m.nrows())
                .map(|i| m.row(i).iter().copied().collect())
                .collect()
        };
        let (rejections, last) = c.rejections();
        let sigma2 = q.u_unit * q.u_unit;
        Some(json!({
            "input_delay_bound": c.settings().input_delay_bound,
            "window": c.window(),
            "improve": c.settings().improve,
            "learning_steps": [q.learn_from, q.learn_until],
            "probing_std_nm": if c.settings().probing_std > 0.0 { q.u_unit } else { 0.0 },
            "gain": rows(&q.raw_gain(c.gain())),
            "initial_gain": rows(&q.raw_gain(&q.initial_gain)),
            "gain_change_from_initial": rel(c.gain(), &q.initial_gain),
            "gain_change_tail": q.tail_gain_taken.then(|| rel(c.gain(), &q.tail_gain)).flatten(),
            "evaluations": c.evaluations(),
            "rejections": rejections,
            "last_rejection": last.map(|r| format!("{r:?}")),
            "cost_guard_stopped": c.guard_stopped(),
            "pivot_ratio": c.pivot_ratio(),
            // λ and σ_e² tr(H_uu) are in the critic's cost units (the servo's over σ_e²).
            "average_cost": c.average_cost() * sigma2,
            "probing_cost_per_step": c.probing_cost() * sigma2,
            "divergence": q.divergence.map(|d| d.to_string()),
        }))
    }

    /// The end-of-run report (`controller_report` of `summary.json`).
    pub(super) fn report_map(&self) -> ControllerReport {
        let per_unit = self.ripple_per_unit_lug_term();
        let sides = self.ripple_amplitude_per_side();
        let estimate = [0, 1].map(|c| sides[c].map(|a| a / per_unit[c]));
        let ripple = self.fourier_ripple().unwrap_or_else(|| {
            json!({
                "first_harmonic_common_phase": self.ripple_amplitude_common_phase(),
                "first_harmonic_per_side": sides,
                "nominal_per_unit_lug_ripple": per_unit,
                "lug_ripple_estimate_per_side": estimate,
            })
        });
        let mut report = json!({
            "design": self.design_report(),
            "learning": self.learning_report(),
            "critic_test": self.critic_test(),
            "relative_change_tail": self.settling(),
            "ripple": ripple,
        });
        if let (Some(q), Value::Object(map)) = (self.q_report(), &mut report) {
            map.insert("q_critic".into(), q);
        }
        match report {
            Value::Object(map) => ControllerReport(map),
            _ => ControllerReport::default(),
        }
    }
}
