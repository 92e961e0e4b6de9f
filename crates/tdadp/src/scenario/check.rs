//! Every range and consistency rule of a scenario, checked once.

use super::{ControllerConfig, DelayConfig, PlantConfig, Scenario};
use crate::Real;
use crate::control::adp_regulator::AdpRegulatorConfig;
use crate::delay::DelayProfile;
use crate::error::{ConfigError, Warning};
use crate::plant::terrain::SlopeKind;
use crate::reference::ReferenceKind;
use nalgebra::DMatrix;

type R = Result<(), ConfigError>;

fn finite(key: &str, v: Real) -> R {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::invalid(key, v, "a finite number"))
    }
}

fn positive(key: &str, v: Real) -> R {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(key, v, "a finite number > 0"))
    }
}

fn non_negative(key: &str, v: Real) -> R {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(key, v, "a finite number ≥ 0"))
    }
}

fn all_finite(key: &str, v: &[Real]) -> R {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{key}[{i}]"), *x)?;
    }
    Ok(())
}

fn length(key: &str, v: &[Real], n: usize) -> R {
    if v.len() == n {
        all_finite(key, v)
    } else {
        Err(ConfigError::invalid(
            key,
            format!("{v:?}"),
            format!("{n} values (one per state or input)"),
        ))
    }
}

/// A row-major nested array as a matrix (shape already checked).
pub(super) fn matrix(rows: &[Vec<Real>]) -> DMatrix<Real> {
    let n = rows.len();
    let m = rows.first().map_or(0, |r| r.len());
    DMatrix::from_fn(n, m, |i, j| rows[i][j])
}

/// Checks a nested array is an `rows × cols` matrix (cols = None: any, but rectangular) of
/// finite numbers.
pub(super) fn check_matrix(key: &str, a: &[Vec<Real>], rows: usize, cols: Option<usize>) -> R {
    let width = cols.unwrap_or_else(|| a.first().map_or(0, |r| r.len()));
    let shape_ok = a.len() == rows && width > 0 && a.iter().all(|r| r.len() == width);
    if !shape_ok {
        let want = match cols {
            Some(c) if c == rows => {
                format!("a square {rows} × {rows} matrix ({rows} rows of {rows} values)")
            }
            Some(c) => format!("a {rows} × {c} matrix given as {rows} rows"),
            None => format!("a matrix with {rows} rows of equal length"),
        };
        return Err(ConfigError::invalid(key, format!("{a:?}"), want));
    }
    for (i, r) in a.iter().enumerate() {
        for (j, x) in r.iter().enumerate() {
            finite(&format!("{key}[{i}][{j}]"), *x)?;
        }
    }
    Ok(())
}

/// Symmetric within rounding, and its smallest eigenvalue ≥ 0 (`strict`: > 0).
fn check_definite(key: &str, m: &DMatrix<Real>, strict: bool) -> R {
    let scale = m.norm().max(1.0);
    if (m - m.transpose()).norm() > 1e-12 * scale {
        return Err(ConfigError::invalid(
            key,
            format!("{m:?}").replace('\n', " "),
            "a symmetric matrix",
        ));
    }
    let lambda = m
        .clone()
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(Real::INFINITY, Real::min);
    let ok = if strict {
        lambda > 1e-12 * scale
    } else {
        lambda >= -1e-12 * scale
    };
    if ok {
        Ok(())
    } else {
        let what = if strict {
            "positive definite"
        } else {
            "positive semidefinite"
        };
        Err(ConfigError::invalid(
            key,
            format!("smallest eigenvalue {lambda:.3e}"),
            format!("a {what} matrix"),
        ))
    }
}

fn rate(key: &str, v: Real) -> R {
    if v.is_finite() && v > 0.0 && v < 1.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(key, v, "a learning rate in (0, 1)"))
    }
}

fn block(a: &DMatrix<Real>, b: &DMatrix<Real>, c: &DMatrix<Real>) -> DMatrix<Real> {
    let n = a.nrows();
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    m.view_mut((0, 0), (n, n)).copy_from(a);
    m.view_mut((0, n), (n, n)).copy_from(b);
    m.view_mut((n, 0), (n, n)).copy_from(&b.transpose());
    m.view_mut((n, n), (n, n)).copy_from(c);
    m
}

fn check_regulator(
    c: &AdpRegulatorConfig,
    l: &crate::scenario::LinearConfig,
    warnings: &mut Vec<Warning>,
) -> R {
    use crate::control::adp_regulator::BasisChoice as B;
    let n = l.a.len();
    let m = l.b[0].len();
    if c.disturbance_inputs >= m {
        return Err(ConfigError::invalid(
            "controller.disturbance_inputs",
            c.disturbance_inputs,
            format!("fewer than the plant's {m} inputs (the rest are controlled)"),
        ));
    }
    let m_u = m - c.disturbance_inputs;
    if c.q.is_empty() {
        return Err(ConfigError::invalid(
            "controller.q",
            "missing",
            format!("Q1, a {n} × {n} matrix"),
        ));
    }
    if c.r.is_empty() {
        return Err(ConfigError::invalid(
            "controller.r",
            "missing",
            format!("R1, a {m_u} × {m_u} matrix"),
        ));
    }
    if c.initial_gain.is_empty() {
        return Err(ConfigError::invalid(
            "controller.initial_gain",
            "missing",
            format!("K0, a {m_u} × {n} matrix with τ = −K0 ξ"),
        ));
    }
    check_matrix("controller.q", &c.q, n, Some(n))?;
    check_matrix("controller.r", &c.r, m_u, Some(m_u))?;
    check_matrix("controller.initial_gain", &c.initial_gain, m_u, Some(n))?;
    let q1 = matrix(&c.q);
    let r1 = matrix(&c.r);
    check_definite("controller.q", &q1, false)?;
    check_definite("controller.r", &r1, true)?;
    let mut qs = [q1, DMatrix::zeros(n, n), DMatrix::zeros(n, n)];
    for (i, (key, v)) in [("controller.q2", &c.q2), ("controller.q3", &c.q3)]
        .into_iter()
        .enumerate()
    {
        if let Some(v) = v {
            check_matrix(key, v, n, Some(n))?;
            qs[i + 1] = matrix(v);
        }
    }
    let mut rs = [r1, DMatrix::zeros(m_u, m_u), DMatrix::zeros(m_u, m_u)];
    for (i, (key, v)) in [("controller.r2", &c.r2), ("controller.r3", &c.r3)]
        .into_iter()
        .enumerate()
    {
        if let Some(v) = v {
            check_matrix(key, v, m_u, Some(m_u))?;
            rs[i + 1] = matrix(v);
        }
    }
    check_definite("controller.q3", &qs[2], false)?;
    check_definite("controller.r3", &rs[2], false)?;
    check_definite("controller.q2", &block(&qs[0], &qs[1], &qs[2]), false).map_err(|_| {
        ConfigError::invalid(
            "controller.q2",
            "[[Q1, Q2], [Q2ᵀ, Q3]] indefinite",
            "Q2 with [[Q1, Q2], [Q2ᵀ, Q3]] ≥ 0",
        )
    })?;
    check_definite("controller.r2", &block(&rs[0], &rs[1], &rs[2]), false).map_err(|_| {
        ConfigError::invalid(
            "controller.r2",
            "[[R1, R2], [R2ᵀ, R3]] indefinite",
            "R2 with [[R1, R2], [R2ᵀ, R3]] ≥ 0",
        )
    })?;
    let h1 = &rs[0] + &rs[1] + rs[1].transpose() + &rs[2];
    check_definite("controller.r", &h1, true).map_err(|_| {
        ConfigError::invalid(
            "controller.r",
            "H1 = R1 + R2 + R2ᵀ + R3 singular",
            "weights with H1 positive definite",
        )
    })?;
    if let Some(q0) = &c.q0 {
        let q = if c.disturbance_inputs > 0 {
            c.disturbance_inputs
        } else {
            n
        };
        check_matrix("controller.q0", q0, q, Some(q))?;
        check_definite("controller.q0", &matrix(q0), true)?;
    } else if c.disturbance_inputs > 0 {
        return Err(ConfigError::invalid(
            "controller.q0",
            "missing",
            "Q0 when controller.disturbance_inputs > 0",
        ));
    }
    rate("controller.critic_rate", c.critic_rate)?;
    rate("controller.action_rate", c.action_rate)?;
    rate("controller.resistance_rate", c.resistance_rate)?;
    // Upper bounds keep set-up memory sane (a window is stored, a delay is a buffer).
    for (key, v, max) in [
        ("controller.window", c.window, 100_000),
        ("controller.learning_period", c.learning_period, 100_000),
        ("controller.rbf_count", c.rbf_count, 10_000),
        (
            "controller.state_delay_estimate",
            c.state_delay_estimate.max(1),
            100_000,
        ),
        (
            "controller.input_delay_estimate",
            c.input_delay_estimate.max(1),
            100_000,
        ),
    ] {
        if v == 0 || v > max {
            return Err(ConfigError::invalid(
                key,
                v,
                format!("an integer in 1 ..= {max}"),
            ));
        }
    }
    positive("controller.rbf_width", c.rbf_width)?;
    positive("controller.rbf_box", c.rbf_box)?;
    if c.reset_every > 0 {
        positive("controller.reset_amplitude", c.reset_amplitude)?;
    }
    non_negative("controller.noise_amplitude", c.noise_amplitude)?;
    if let Some(t) = c.noise_decay_s {
        positive("controller.noise_decay_s", t)?;
    }
    if matches!(c.critic_basis, B::Linear | B::LinearRbf) {
        return Err(ConfigError::invalid(
            "controller.critic_basis",
            "\"linear\"",
            "\"quadratic\", \"rbf\" or \"quadratic+rbf\" (a cost is not linear)",
        ));
    }
    if !matches!(c.action_basis, B::Linear | B::LinearRbf) {
        return Err(ConfigError::invalid(
            "controller.action_basis",
            format!("{:?}", c.action_basis),
            "\"linear\" or \"linear+rbf\" (the initial gain must be representable)",
        ));
    }
    if matches!(c.resistance_basis, B::Quadratic | B::QuadraticRbf) {
        return Err(ConfigError::invalid(
            "controller.resistance_basis",
            format!("{:?}", c.resistance_basis),
            "\"linear\", \"rbf\" or \"linear+rbf\"",
        ));
    }
    if let Some(w) = &c.initial_critic {
        let len = crate::control::adp_regulator::make_basis(c.critic_basis, n, c).len();
        length("controller.initial_critic", w, len)?;
    }
    // The initial policy must be admissible (Theorem 1): A − B_u K0 Schur.
    let a = matrix(&l.a);
    let b_u = matrix(&l.b).columns(0, m_u).into_owned();
    let closed = &a - &b_u * matrix(&c.initial_gain);
    let rho = crate::lq::spectral_radius(&closed);
    if rho >= 1.0 {
        return Err(ConfigError::invalid(
            "controller.initial_gain",
            format!("spectral radius of A − B K0 = {rho:.4}"),
            "a gain that stabilizes the plant (spectral radius < 1)",
        ));
    }
    let d = &l.delay;
    if d.state_max > 0 || d.input_max > 0 {
        warnings.push(Warning {
            key: "controller.initial_gain".into(),
            message: "the stability check of K0 ignores the plant's delays".into(),
        });
    }
    Ok(())
}

fn check_delay(d: &DelayConfig, n: usize, m: usize) -> R {
    const MAX: usize = 100_000;
    for (which, nominal, min, max) in [
        ("state", d.state_nominal, d.state_min, d.state_max),
        ("input", d.input_nominal, d.input_min, d.input_max),
    ] {
        if min < nominal {
            return Err(ConfigError::invalid(
                format!("plant.delay.{which}_min"),
                min,
                format!(
                    "≥ plant.delay.{which}_nominal = {nominal} (the total delay bound cannot be below its nominal part)"
                ),
            ));
        }
        if max < min {
            return Err(ConfigError::invalid(
                format!("plant.delay.{which}_max"),
                max,
                format!("≥ plant.delay.{which}_min = {min}"),
            ));
        }
        if max > MAX {
            return Err(ConfigError::invalid(
                format!("plant.delay.{which}_max"),
                max,
                format!("≤ {MAX} samples"),
            ));
        }
        if d.profile == DelayProfile::Constant && min != max {
            return Err(ConfigError::invalid(
                format!("plant.delay.{which}_max"),
                max,
                format!(
                    "= plant.delay.{which}_min = {min} when plant.delay.profile = \"constant\""
                ),
            ));
        }
    }
    if d.hold_steps == 0 {
        return Err(ConfigError::invalid(
            "plant.delay.hold_steps",
            0,
            "≥ 1 sample",
        ));
    }
    if let Some(h) = &d.state_history {
        length("plant.delay.state_history", h, n)?;
    }
    if let Some(h) = &d.input_history {
        length("plant.delay.input_history", h, m)?;
    }
    Ok(())
}

/// Checks the scenario; returns its warnings.
pub(super) fn check(s: &Scenario) -> Result<Vec<Warning>, ConfigError> {
    let mut warnings = Vec::new();
    if s.steps == 0 || s.steps > 1_000_000_000 {
        return Err(ConfigError::invalid(
            "steps",
            s.steps,
            "an integer in 1 ..= 1e9",
        ));
    }
    positive("dt_s", s.dt_s)?;
    if s.name.trim().is_empty() || s.name.contains(['/', '\\']) {
        return Err(ConfigError::invalid(
            "name",
            format!("\"{}\"", s.name),
            "a non-empty name without slashes",
        ));
    }
    let (n, m) = match &s.plant {
        PlantConfig::Wmr(w) => {
            let p = &w.params;
            positive("plant.mass_kg", p.mass_kg)?;
            positive("plant.inertia_kg_m2", p.inertia_kg_m2)?;
            positive("plant.wheel_radius_m", p.wheel_radius_m)?;
            non_negative("plant.lug_height_m", p.lug_height_m)?;
            non_negative("plant.lug_ratio", p.lug_ratio)?;
            positive("plant.half_track_m", p.half_track_m)?;
            finite("plant.com_offset_m", p.com_offset_m)?;
            non_negative("plant.gravity_m_s2", p.gravity_m_s2)?;
            finite("plant.body_pitch_deg", p.body_pitch_deg)?;
            if p.body_pitch_deg.abs() >= 90.0 {
                return Err(ConfigError::invalid(
                    "plant.body_pitch_deg",
                    p.body_pitch_deg,
                    "|β| < 90",
                ));
            }
            non_negative("plant.viscous_v_n_s_m", p.viscous_v_n_s_m)?;
            non_negative("plant.viscous_omega_n_m_s", p.viscous_omega_n_m_s)?;
            let soil = &p.soil;
            non_negative("plant.soil.rc0", soil.rc0)?;
            non_negative("plant.soil.k_rc", soil.k_rc)?;
            non_negative("plant.soil.lug_ripple", soil.lug_ripple)?;
            all_finite(
                "plant.soil.lug_phase_offset_rad",
                &soil.lug_phase_offset_rad,
            )?;
            non_negative("plant.soil.slip", soil.slip)?;
            if soil.slip >= 1.0 {
                return Err(ConfigError::invalid(
                    "plant.soil.slip",
                    soil.slip,
                    "a slip ratio in [0, 1)",
                ));
            }
            positive("plant.soil.sign_epsilon_m_s", soil.sign_epsilon_m_s)?;
            match (soil.k_rc_step_time_s, soil.k_rc_after_step) {
                (Some(t), Some(k)) => {
                    non_negative("plant.soil.k_rc_step_time_s", t)?;
                    non_negative("plant.soil.k_rc_after_step", k)?;
                }
                (None, None) => {}
                (Some(t), None) => {
                    return Err(ConfigError::invalid(
                        "plant.soil.k_rc_step_time_s",
                        t,
                        "only together with plant.soil.k_rc_after_step",
                    ));
                }
                (None, Some(k)) => {
                    return Err(ConfigError::invalid(
                        "plant.soil.k_rc_after_step",
                        k,
                        "only together with plant.soil.k_rc_step_time_s",
                    ));
                }
            }
            let slope = &p.slope;
            finite(
                "plant.slope.heading_to_fall_line_deg",
                slope.heading_to_fall_line_deg,
            )?;
            match slope.kind {
                SlopeKind::Flat => {}
                SlopeKind::Constant => {
                    finite("plant.slope.angle_deg", slope.angle_deg)?;
                    if slope.angle_deg.abs() >= 90.0 {
                        return Err(ConfigError::invalid(
                            "plant.slope.angle_deg",
                            slope.angle_deg,
                            "|θ| < 90",
                        ));
                    }
                }
                SlopeKind::Sine => {
                    finite("plant.slope.amplitude_deg", slope.amplitude_deg)?;
                    if slope.amplitude_deg.abs() >= 90.0 {
                        return Err(ConfigError::invalid(
                            "plant.slope.amplitude_deg",
                            slope.amplitude_deg,
                            "|amplitude| < 90",
                        ));
                    }
                    positive("plant.slope.period_s", slope.period_s)?;
                }
            }
            all_finite("plant.initial_state", &w.initial_state)?;
            check_delay(&w.delay, 2, 2)?;
            (2, 2)
        }
        PlantConfig::Linear(l) => {
            let n = l.a.len();
            if n == 0 {
                return Err(ConfigError::invalid(
                    "plant.a",
                    "[]",
                    "a non-empty square matrix",
                ));
            }
            check_matrix("plant.a", &l.a, n, Some(n))?;
            check_matrix("plant.b", &l.b, n, None)?;
            let m = l.b[0].len();
            length("plant.x0", &l.x0, n)?;
            check_delay(&l.delay, n, m)?;
            (n, m)
        }
    };
    if let Some(limit) = s.actuator.torque_limit_nm {
        positive("actuator.torque_limit_nm", limit)?;
    }
    positive("limits.state_abs_max", s.limits.state_abs_max)?;
    positive("limits.command_abs_max", s.limits.command_abs_max)?;
    positive("limits.diagnostic_abs_max", s.limits.diagnostic_abs_max)?;
    if s.output.record_every == 0 {
        return Err(ConfigError::invalid("output.record_every", 0, "≥ 1"));
    }
    let r = &s.reference;
    match r.kind {
        ReferenceKind::Paper | ReferenceKind::FigureEight if n != 2 => {
            return Err(ConfigError::invalid(
                "reference.kind",
                format!("{:?}", r.kind),
                "a reference for 2 states [v, ω] only with the wmr plant",
            ));
        }
        ReferenceKind::FigureEight => {
            positive("reference.size_m", r.size_m)?;
            positive("reference.period_s", r.period_s)?;
        }
        ReferenceKind::Constant => length("reference.value", &r.value, n)?,
        ReferenceKind::Sinusoid => {
            length("reference.offset", &r.offset, n)?;
            length("reference.amplitude", &r.amplitude, n)?;
            length("reference.frequency_rad_s", &r.frequency_rad_s, n)?;
            length("reference.phase_rad", &r.phase_rad, n)?;
        }
        ReferenceKind::Paper | ReferenceKind::Zero => {}
    }
    match &s.controller {
        ControllerConfig::Pid(c) => {
            if !matches!(s.plant, PlantConfig::Wmr(_)) {
                return Err(ConfigError::invalid(
                    "controller.kind",
                    "\"pid\"",
                    "\"pid\" needs plant.kind = \"wmr\" (its nominal model)",
                ));
            }
            for (key, v) in [("kp", c.kp), ("ki", c.ki), ("kd", c.kd)] {
                for (i, x) in v.iter().enumerate() {
                    non_negative(&format!("controller.{key}[{i}]"), *x)?;
                }
            }
            non_negative("controller.derivative_filter_s", c.derivative_filter_s)?;
            positive("controller.anti_windup_time_s", c.anti_windup_time_s)?;
            if c.preview_steps > 100_000 {
                return Err(ConfigError::invalid(
                    "controller.preview_steps",
                    c.preview_steps,
                    "≤ 100000 samples",
                ));
            }
        }
        ControllerConfig::AdpRegulator(c) => {
            let PlantConfig::Linear(l) = &s.plant else {
                return Err(ConfigError::invalid(
                    "controller.kind",
                    "\"adp-regulator\"",
                    "\"adp-regulator\" needs plant.kind = \"linear\" (use adp-tracker for the wmr)",
                ));
            };
            check_regulator(c, l, &mut warnings)?;
        }
        ControllerConfig::AdpTracker(c) => super::tracker::check_tracker(c, s, &mut warnings)?,
        ControllerConfig::OpenLoop(c) => {
            if c.times_s.len() != c.torques.len() {
                return Err(ConfigError::invalid(
                    "controller.torques",
                    format!("{} entries", c.torques.len()),
                    format!(
                        "one torque vector per entry of controller.times_s ({})",
                        c.times_s.len()
                    ),
                ));
            }
            for (i, t) in c.times_s.iter().enumerate() {
                non_negative(&format!("controller.times_s[{i}]"), *t)?;
                if i > 0 && *t <= c.times_s[i - 1] {
                    return Err(ConfigError::invalid(
                        format!("controller.times_s[{i}]"),
                        t,
                        "strictly increasing times",
                    ));
                }
            }
            for (i, tau) in c.torques.iter().enumerate() {
                length(&format!("controller.torques[{i}]"), tau, m)?;
            }
        }
    }
    Ok(warnings)
}
