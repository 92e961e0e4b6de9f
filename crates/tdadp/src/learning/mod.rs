//! The learning laws of Sections III and IV.
//!
//! - [`critic::Critic`]: the windowed Bellman-residual critic, eq. (21)–(22) (regulation) and
//!   eq. (53) (tracking, the same law on the error coordinates);
//! - [`regression::TargetRegression`]: the normalized regression of a network's output toward
//!   a target built from the critic's gradient: the action network, eq. (26)–(28) and eq. (55)–(56),
//!   and the resistance network, eq. (34)–(37) and eq. (58)–(59);
//! - [`curvature`]: the regulator's steps normalized by their curvature: the actor's by the
//!   critic's Hessian along ĝ ([`curvature::ActorCurvature`]), which keeps the lagged actor
//!   iteration contracting, and the critic's eq. (22) by `(G + I)⁻¹`
//!   ([`curvature::NewtonCritic`]);
//! - [`identifier::IdentifierChannel`]: the online identifier of the internal dynamics,
//!   eq. (61)–(65), behind the feedforward eq. (66).
//!
//! Every law is applied with the causal, lagged timing of RESOLVED-7.12: at step k a learner
//! uses the sample k − 1 and the measured ξ(k) (see `docs/method.md`).

pub mod critic;
pub mod curvature;
pub mod identifier;
pub mod regression;
