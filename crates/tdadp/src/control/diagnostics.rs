//! The naming convention of controller diagnostics, in one place: controllers name their
//! diagnostics with these functions, and the learning log, the summary and the figures (Fig. 5)
//! read them back with [`kind_of`] — also from a `trajectory.csv`, whose columns carry the same
//! names.
//!
//! | name | meaning |
//! |---|---|
//! | `norm_NETWORK[_CHANNEL]` | ‖Ŵ‖ of a network (critic, action, resistance, identifier, …) |
//! | `residual_critic[_CHANNEL]` | RMS Bellman residual over the critic's window |
//! | `residual_initial_critic[_CHANNEL]` | the same with the initial critic weights |
//! | `excitation_critic[_CHANNEL]` | λ_min(ΔΦΔΦᵀ) / ‖ΔΦΔΦᵀ + I‖_F, the excitation of the window |
//! | `ident_error[_CHANNEL]` | \|ξ̃\|, the identifier's one-step prediction error |
//!
//! Channels are numbered from 1; a single-channel controller may leave the suffix out.

/// What a diagnostic measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiagnosticKind<'a> {
    /// ‖Ŵ‖ of the named network.
    WeightNorm {
        /// The network (`critic`, `action`, …).
        network: &'a str,
    },
    /// The RMS Bellman residual over the critic's window.
    BellmanResidual,
    /// The Bellman residual with the initial critic weights.
    BellmanResidualInitial,
    /// The excitation measure of the critic's window.
    Excitation,
    /// The identifier's prediction error.
    IdentifierError,
    /// Anything else.
    Other,
}

/// `base` with the channel suffix (`channel` counted from 0; None: no suffix).
fn with_channel(base: String, channel: Option<usize>) -> String {
    match channel {
        Some(c) => format!("{base}_{}", c + 1),
        None => base,
    }
}

/// `norm_NETWORK[_CHANNEL]`.
pub fn weight_norm(network: &str, channel: Option<usize>) -> String {
    with_channel(format!("norm_{network}"), channel)
}

/// `residual_critic[_CHANNEL]`.
pub fn bellman_residual(channel: Option<usize>) -> String {
    with_channel("residual_critic".into(), channel)
}

/// `residual_initial_critic[_CHANNEL]`.
pub fn bellman_residual_initial(channel: Option<usize>) -> String {
    with_channel("residual_initial_critic".into(), channel)
}

/// `excitation_critic[_CHANNEL]`.
pub fn excitation(channel: Option<usize>) -> String {
    with_channel("excitation_critic".into(), channel)
}

/// `ident_error[_CHANNEL]`.
pub fn identifier_error(channel: Option<usize>) -> String {
    with_channel("ident_error".into(), channel)
}

/// The name without a trailing `_CHANNEL` number.
fn strip_channel(name: &str) -> &str {
    match name.rsplit_once('_') {
        Some((base, c)) if !c.is_empty() && c.bytes().all(|b| b.is_ascii_digit()) => base,
        _ => name,
    }
}

/// What the diagnostic called `name` measures.
///
/// ```
/// use tdadp::control::diagnostics::{DiagnosticKind, kind_of};
/// assert_eq!(kind_of("norm_critic_2"), DiagnosticKind::WeightNorm { network: "critic" });
/// assert_eq!(kind_of("residual_initial_critic"), DiagnosticKind::BellmanResidualInitial);
/// ```
pub fn kind_of(name: &str) -> DiagnosticKind<'_> {
    match strip_channel(name) {
        "residual_critic" => DiagnosticKind::BellmanResidual,
        "residual_initial_critic" => DiagnosticKind::BellmanResidualInitial,
        "excitation_critic" => DiagnosticKind::Excitation,
        "ident_error" => DiagnosticKind::IdentifierError,
        base => match base.strip_prefix("norm_") {
            Some(network) if !network.is_empty() => DiagnosticKind::WeightNorm { network },
            _ => DiagnosticKind::Other,
        },
    }
}

/// The channel label of a diagnostic name (`"2"` for `norm_critic_2`), if it has one.
pub fn channel_of(name: &str) -> Option<&str> {
    let base = strip_channel(name);
    (base.len() < name.len()).then(|| &name[base.len() + 1..])
}
