//! Controllers behind the small [`Controller`] trait.
//!
//! - [`adp_tracker::AdpTracker`]: the near-optimal tracker of Section IV (eq. (67));
//! - [`servo::AdpServo`]: the ADP servo tracker on the delay-compensated, integral-augmented
//!   error (docs/servo.md);
//! - [`adp_regulator::AdpRegulator`]: the Section III learners on a linear plant;
//! - [`pid::Pid`]: PID with nominal-model feedforward and anti-windup, the baseline a control
//!   engineer would use on the WMR;
//! - [`smith_pi::SmithPi`]: a discrete Smith-predictor PI on the nominal WMR model;
//! - [`lqi::Lqi`]: an LQ servo with integral action on the delay-augmented nominal model;
//! - [`open_loop::OpenLoop`]: a torque schedule, for model validation.
//!
//! # Writing a controller
//!
//! A controller gets, at every step k, an [`Observation`]: the measured state ξ(k) (in the
//! plant's state units: m/s and rad/s for the WMR), the plant's declared extra measurements
//! (for the WMR the wheels' lug phases in rad, as its encoders give them), and the known
//! reference ξ_d, which it may evaluate at any step (ahead of k for preview). It writes the
//! command τ(k) in the plant's input units (N·m per wheel side for the WMR). It never sees the
//! true delays: the command reaches the plant T2(k) samples later, saturated to the actuator
//! limit.
//!
//! ```
//! use tdadp::Real;
//! use tdadp::control::{Controller, Observation};
//!
//! /// A proportional law on each channel: τ_i = gain · (ξ_d,i − ξ_i), in N·m per unit error.
//! struct Proportional {
//!     gain: Real,
//!     desired: Vec<Real>,
//! }
//!
//! impl Controller for Proportional {
//!     fn name(&self) -> &str {
//!         "proportional"
//!     }
//!     fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
//!         obs.reference.desired(obs.step, &mut self.desired);
//!         for (i, u) in command.iter_mut().enumerate() {
//!             *u = self.gain * (self.desired[i] - obs.state[i]);
//!         }
//!     }
//! }
//! ```
//!
//! `control` is the hot path: it must not allocate, lock or do I/O (size every buffer when the
//! controller is built). The other methods have defaults; a learning controller reports its
//! diagnostics and exposes its weights through them.
//!
//! # Built-in kinds
//!
//! Each kind is one module holding its settings (the `[controller]` section of a scenario,
//! checked there), its builder and the controller; [`CONTROLLERS`] lists them. Adding a kind is
//! one module and one line in [`CONTROLLERS`]. A controller of your own needs none of that to
//! run on any scenario's plant, delays and reference: see `tdadp::experiment`.

pub mod adp_regulator;
pub mod adp_tracker;
mod baseline;
mod controller;
pub mod design;
pub mod diagnostics;
pub mod disturbance;
pub mod lqi;
pub mod nominal;
pub mod open_loop;
pub mod pid;
pub mod servo;
pub mod smith_pi;

mod registry;

plain_setting!(disturbance::ObserverConfig);

pub(crate) use controller::mat_vec;
pub use controller::{
    Controller, ControllerReport, EpisodeResets, Observation, Weights, weights_of,
};
pub use registry::{
    Built, CONTROLLERS, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge,
    ReadSettings, SettingsObject, read_settings,
};
