//! `tdadp bench`: closed-loop steps per second on this machine for the cases of
//! `tdadp::experiment::bench`, with the ratio to the plant alone measured in the same process.

use crate::Failure;
use tdadp::experiment::bench::{
    CASES, Q_CRITIC_LABEL, q_critic_steps_per_second, steps_per_second,
};

/// `tdadp bench`.
pub fn bench(repeats: usize) -> Result<u8, Failure> {
    say!(
        "{:<52} {:>14} {:>12} {:>14} {:>14}",
        "case",
        "best steps/s",
        "µs/step",
        "× plant-only",
        "median µs/step"
    );
    let mut base = None;
    for case in CASES {
        let (best, median) =
            steps_per_second(case, repeats).map_err(|e| Failure::other(anyhow::anyhow!(e)))?;
        let base_rate = *base.get_or_insert(best);
        say!(
            "{:<52} {best:>14.0} {:>12.3} {:>14.1} {:>14.3}",
            case.label,
            1e6 / best,
            base_rate / best,
            1e6 / median
        );
    }
    // A component, not a closed loop: the Q-function critic's learning step.
    let (best, median) =
        q_critic_steps_per_second(repeats).map_err(|e| Failure::other(anyhow::anyhow!(e)))?;
    let base_rate = base.unwrap_or(best);
    say!(
        "{:<52} {best:>14.0} {:>12.3} {:>14.1} {:>14.3}",
        Q_CRITIC_LABEL,
        1e6 / best,
        base_rate / best,
        1e6 / median
    );
    Ok(0)
}
