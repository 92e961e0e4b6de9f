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
//! ## Layout: floors, each using only the floors below it
//!
//! | floor | module | what |
//! |---|---|---|
//! | experiments | [`experiment`] | run, compare (variant catalogue, tuned baselines), sweep (numbering, validation, resume rows, aggregation) |
//! | file format | [`scenario`] | TOML scenarios: parse through a [`scenario::Registry`] of kinds, check, build; presets; version upgrade |
//! | closed loop | [`sim`] | the executor, [`sim::DelayedPlant`] (eq. (1) with the true delays), observers (metrics, recorder, learning log) |
//! | controllers | [`control`] | the [`control::Controller`] trait; one module per kind with its settings, checks and builder: ADP tracker and regulator, PID, Smith-predictor PI, LQ servo, open loop; design helpers |
//! | systems and learning | [`plant`] | the [`plant::Plant`] trait and nominal [`plant::Model`]s; the WMR (eq. (70)–(73)), soil and slope; linear plants |
//! | | [`delay`] | ring-buffer delay lines, bounded time-varying delay profiles |
//! | | [`mod@reference`] | desired trajectories (the paper's v_d = 1.2, ω_d = 1.2 cos(kT), …) |
//! | | [`approx`] | bases (Gaussian RBF, zero-shifted, quadratic, linear) with Jacobians |
//! | | [`learning`] | the update laws: critic eq. (21)–(22), (53); action and resistance eq. (28), (37), (56), (59); identifier eq. (65) |
//! | foundations | [`config`] | reading settings: typed values, kinded sections, errors that name the key |
//! | | [`metrics`] | RMS/IAE/max tracking error per channel and window, control effort |
//! | | [`lq`] | Riccati references (LQR, LQ game, Lyapunov) |
//! | | [`seed`], [`error`] | seed streams; typed errors |
//!
//! `tests/architecture.rs` checks the floors from the sources (no module uses one above it,
//! none two use each other).
//!
//! The hot loops of a step (the Gaussians, the critic's window sweep of eq. (22)) are vector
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
//! | eq. (16)–(18), eq. (49)–(52) | [`approx`] bases, [`learning::critic::Critic::value`] |
//! | eq. (20), eq. (46) | [`learning::cost::StageCost`] (the regulator's full matrices, the tracker's and the reward's diagonals) |
//! | eq. (21)–(22), eq. (53) | [`learning::critic::Critic::update`] |
//! | eq. (26)–(28), eq. (55)–(56) | [`learning::regression::TargetRegression`] (action) |
//! | eq. (34)–(37), eq. (58)–(59) | [`learning::regression::TargetRegression`] (resistance) |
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
//! use tdadp::experiment::{self, ControllerSource, RunOptions};
//! let paper = tdadp::scenario::presets::find("paper").unwrap();
//! let checked = paper.checked_with(&[("steps", "1000")]).unwrap();
//! let run = experiment::run(&checked, &ControllerSource::Scenario, &RunOptions::default()).unwrap();
//! assert!(!run.result.termination.diverged());
//! println!("RMS error in v: {}", run.summary.rms[0]);
//! ```
//!
//! A controller of your own goes wherever a built-in one does: `examples/custom_controller.rs`.

#![deny(missing_docs)]

/// The floating-point type of every computation.
pub type Real = f64;

pub mod approx;
pub mod budget;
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
