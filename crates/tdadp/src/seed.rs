//! Seed streams: every random process of a run (delay profiles, probing noise, resets,
//! measurement noise) draws from its own stream, derived from the scenario seed and a fixed
//! stream number, so that adding a random process never changes the draws of another.
//!
//! | stream | what |
//! |---|---|
//! | 1 | the true state delay T1(k) |
//! | 2 | the true input delay T2(k) |
//! | 3 | the ADP regulator (resets, probing noise) |
//! | 4 | the ADP tracker (noise phases, resets) |
//! | 5 | measurement noise |
//! | 6 | the ADP servo (critic start perturbation, probing) |

/// The stream of the true state delay's profile.
pub const STATE_DELAY: u64 = 1;
/// The stream of the true input delay's profile.
pub const INPUT_DELAY: u64 = 2;
/// The stream of the ADP regulator.
pub const REGULATOR: u64 = 3;
/// The stream of the ADP tracker.
pub const TRACKER: u64 = 4;
/// The stream of the measurement noise.
pub const MEASUREMENT_NOISE: u64 = 5;
/// The stream of the ADP servo.
pub const SERVO: u64 = 6;

/// Derives an independent seed for one random stream of a run (SplitMix64 of seed and stream).
///
/// ```
/// use tdadp::seed::stream_seed;
/// assert_ne!(stream_seed(1, 1), stream_seed(1, 2));
/// assert_eq!(stream_seed(7, 3), stream_seed(7, 3));
/// ```
pub fn stream_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
