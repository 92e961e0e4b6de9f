//! # tdadp — online ADP tracking control of time-delayed nonlinear systems
//!
//! A toolkit for the method of Li, Ding, Gao, Liu, Huang and Deng, "ADP-Based Online Tracking
//! Control of Partially Uncertain Time-Delayed Nonlinear System and Application to Wheeled
//! Mobile Robots" (IEEE Trans. Cybernetics, 2019): a discrete-time affine plant with state and
//! input delays and an unknown resistance,
//!
//! ```text
//! ξ(k+1) = f(ξ(k − T1)) + g(k) τ(k − T2) + Δ(k),   T1 = T1,0 + T1,k,  T2 = T2,0 + T2,k   (1)
//! ```
//!
//! controlled by neural networks that learn while they control, with the wheeled mobile robot
//! (WMR) on deformable soil of the paper's Section V as the flagship plant.
//!
//! ## Layout
//!
//! | module | what |
//! |---|---|
//! | [`plant`] | the [`plant::Plant`] trait; the WMR (eq. 70–73), soil and slope; linear plants |
//! | [`delay`] | ring-buffer delay lines, bounded time-varying delay profiles |
//! | [`approx`] | bases (Gaussian RBF, zero-shifted, quadratic, linear) with Jacobians |
//! | [`learning`] | the update laws: critic (21–22, 53), action/resistance (28, 37, 56, 59), identifier (65) |
//! | [`lq`] | Riccati references (LQR, LQ game, Lyapunov) |
//! | [`mod@reference`] | desired trajectories (the paper's v_d = 1.2, ω_d = 1.2 cos(kT), …) |
//! | [`control`] | the [`control::Controller`] trait; ADP regulator and tracker, PID baseline, open loop |
//! | [`sim`] | the closed loop, termination, trajectories |
//! | [`metrics`] | RMS/IAE/max tracking error per channel and window, control effort |
//! | [`scenario`] | TOML scenarios: parse, check, build; built-in presets |
//!
//! The hot loops of a step (the Gaussians, the critic's window sweep of eq. 22) are vector
//! kernels in the private module `kernels`, chosen for the CPU at run time; they give the same
//! bits on every machine (docs/method.md §10). [`approx::exp_poly`] is the exponential they use.
//!
//! ## Equation map
//!
//! | paper | item |
//! |---|---|
//! | eq. (1) | [`sim::Simulation::step`] with [`plant::Plant::step`] |
//! | eq. (70)–(71) | [`plant::wmr`] (M, A, G, B, F_R, Υ, Γ, Ω), [`plant::terrain`] (T_De) |
//! | eq. (72)–(73) | [`plant::wmr::Discretization`] |
//! | eq. (16)–(18), (49)–(52) | [`approx`] bases, [`learning::critic::Critic::value`] |
//! | eq. (20), (46) | [`control::adp_regulator::StageCost`], [`control::adp_tracker::TrackingCost`] |
//! | eq. (21)–(22), (53) | [`learning::critic::Critic::update`] |
//! | eq. (26)–(28), (55)–(56) | [`learning::regression::TargetRegression`] (action) |
//! | eq. (34)–(37), (58)–(59) | [`learning::regression::TargetRegression`] (resistance) |
//! | eq. (61)–(65) | [`learning::identifier::IdentifierChannel`] |
//! | eq. (66)–(68) | [`control::adp_tracker::AdpTracker`] (feedforward and total control) |
//! | Section III per-step algorithm | [`control::adp_regulator::AdpRegulator`] |
//! | Section IV per-step algorithm | [`control::adp_tracker::AdpTracker`] |
//!
//! ## Example
//!
//! Run the built-in `paper` scenario for one simulated second and read its metrics:
//!
//! ```
//! use tdadp::scenario::{presets, Scenario};
//! let scenario = presets::load("paper").unwrap();
//! let overrides = [("steps".to_string(), toml::Value::Integer(1000))];
//! let scenario = Scenario::from_toml(&scenario.to_toml(), "paper", &overrides).unwrap();
//! let mut sim = scenario.check().unwrap().build(false).unwrap();
//! sim.run();
//! let result = sim.finish();
//! assert!(!result.termination.diverged());
//! println!("RMS error in v: {}", result.metrics.tracking[0].whole.rms);
//! ```

#![deny(missing_docs)]

/// The floating-point type of every computation.
pub type Real = f64;

pub mod approx;
#[macro_use]
pub mod config;
pub mod control;
pub mod delay;
pub mod error;
pub mod experiment;
mod kernels;
pub mod learning;
pub mod lq;
pub mod metrics;
pub mod plant;
pub mod reference;
pub mod scenario;
pub mod seed;
pub mod sim;

pub use toml;
