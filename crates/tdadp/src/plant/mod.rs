//! Plants: the systems under control, behind the small [`Plant`] trait.
//!
//! A plant is immutable during a run (its parameters are fixed); everything that changes lives
//! in explicit state the simulation owns: the state vector, the delay lines, and an optional
//! auxiliary vector for plant-internal states such as the lug phase of a wheel.
//!
//! - [`wmr::Wmr`]: the wheeled mobile robot on deformable soil of the seed paper's Section V,
//!   eq. (70)–(73).
//! - [`linear::LinearPlant`]: `x(k+1) = A x(k − T1) + B u(k − T2)` of any size.

pub mod linear;
pub mod terrain;
pub mod wmr;

use crate::Real;

/// What a plant needs to advance one sample: the current and delayed state and the input that
/// actually reaches it (already delayed and saturated by the simulation).
#[derive(Debug, Clone, Copy)]
pub struct PlantInput<'a> {
    /// Step index k.
    pub step: usize,
    /// ξ(k).
    pub state: &'a [Real],
    /// ξ(k − T1(k)), with the true state delay.
    pub delayed_state: &'a [Real],
    /// τ(k − T2(k)) after saturation, with the true input delay.
    pub applied_input: &'a [Real],
}

/// A discrete-time plant `ξ(k+1) = F(k, ξ(k), ξ(k − T1), τ(k − T2))`, eq. (1).
///
/// The simulation owns the delay lines and hands the plant the delayed signals; the plant never
/// sees the controller or its estimates.
pub trait Plant: Send + Sync {
    /// Dimension n of the state ξ.
    fn state_dim(&self) -> usize;
    /// Dimension m of the input τ.
    fn input_dim(&self) -> usize;
    /// Sampling period T in seconds.
    fn dt_s(&self) -> Real;
    /// Column names of the state components (e.g. `v`, `omega`).
    fn state_names(&self) -> Vec<String>;
    /// ξ(0).
    fn initial_state(&self) -> Vec<Real>;
    /// Length of the auxiliary internal state (0 if none).
    fn aux_dim(&self) -> usize {
        0
    }
    /// The auxiliary state at k = 0.
    fn initial_aux(&self) -> Vec<Real> {
        vec![0.0; self.aux_dim()]
    }
    /// Names of extra signals the plant reports each step (e.g. the soil resistance torques).
    fn signal_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Names of what a controller may measure besides ξ(k) (e.g. the wheel angles its
    /// encoders give), in [`Plant::measure`] order. Default: nothing.
    fn measurement_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Writes the declared measurements at step `step` with state `state` and auxiliary state
    /// `aux`. Must not allocate.
    fn measure(&self, _step: usize, _state: &[Real], _aux: &[Real], _out: &mut [Real]) {}
    /// Advances one sample: writes ξ(k+1) to `next` and the extra signals of step k to
    /// `signals`, and updates `aux` in place. Must not allocate.
    fn step(
        &self,
        input: &PlantInput<'_>,
        aux: &mut [Real],
        next: &mut [Real],
        signals: &mut [Real],
    );
}
