//! The shared disturbance observer (`control/disturbance`) in the `-dob` baselines: it costs
//! little when there is nothing to observe, and it uses the lug model it is given.
//!
//! The baseline is the LQ servo with the gains the protocol tuned on `paper` (ω_p =
//! [22.6, 45.3] 1/s, ω_I = [20365, 23515] 1/s², tests/predictor_baselines.rs), on `paper-pid`'s
//! plant (the paper's delays and random walk, lug ripple A_RC = 0.01, N = 15, paper phase),
//! with and without `[controller.disturbance_observer]` (the servo's defaults).

mod common;

use tdadp::Real;
use tdadp::control::lqi::LqiConfig;
use tdadp::plant::wmr::WmrModelConfig;

fn lqi(observer: bool) -> String {
    let c = LqiConfig::from_bandwidths(
        &WmrModelConfig::default().params(),
        [22.6, 45.3],
        [20365.0, 23515.0],
    );
    format!(
        "{{ kind = \"lqi\", q_e = [{:?}, {:?}], q_sigma = [{:?}, {:?}]{} }}",
        c.q_e[0],
        c.q_e[1],
        c.q_sigma[0],
        c.q_sigma[1],
        if observer {
            ", disturbance_observer = {}"
        } else {
            ""
        }
    )
}

/// Tail RMS [e_v, e_ω] of `paper-pid` with `controller` and `overrides`.
fn tails(controller: &str, overrides: &[(&str, &str)]) -> [Real; 2] {
    let mut o = vec![("controller", controller)];
    o.extend_from_slice(overrides);
    let r = common::run_preset("paper-pid", &o, false);
    assert!(!r.termination.diverged(), "{controller}: {:?}", r.termination);
    let m = tdadp::experiment::RunSummary::of(&r);
    [m.tail_rms[0].unwrap(), m.tail_rms[1].unwrap()]
}

#[test]
fn the_observer_costs_little_without_a_ripple_and_cancels_it_when_there_is_one() {
    // No ripple: the observer has only the bias to follow (the nominal model is exact), so
    // ω stays within 2× of the plain LQ servo's (the bound: its cost when there is
    // nothing to observe).
    let off = [("plant.soil.lug_ripple", "0.0")];
    let (plain, observed) = (tails(&lqi(false), &off), tails(&lqi(true), &off));
    assert!(
        observed[1] <= 2.0 * plain[1],
        "ripple off: ω {} with the observer vs {} without",
        observed[1],
        plain[1]
    );
    // With the ripple: the plain servo's ω floor is the 15-lug ripple it has no model of
    // (≈ 1e-3 rad/s); told N and the lug phases, the observer cancels it with preview, at
    // least 10× lower.
    let (plain, observed) = (tails(&lqi(false), &[]), tails(&lqi(true), &[]));
    assert!(
        observed[1] <= 0.1 * plain[1],
        "ripple on: ω {} with the observer vs {} without",
        observed[1],
        plain[1]
    );
}

#[test]
fn a_baseline_observer_needs_the_lug_phases_and_names_its_keys() {
    // Out-of-range observer settings are refused under the observer's key.
    let bad = |controller: &str| -> String {
        tdadp::scenario::presets::find("paper-pid")
            .unwrap()
            .checked_with(&[("controller", controller)])
            .unwrap_err()
            .key()
            .unwrap_or_default()
            .to_string()
    };
    assert_eq!(
        bad("{ kind = \"lqi\", disturbance_observer = { ripple_harmonics = 4 } }"),
        "controller.disturbance_observer.ripple_harmonics"
    );
    assert_eq!(
        bad("{ kind = \"smith-pi\", disturbance_observer = { bias_prior_std = 0.0 } }"),
        "controller.disturbance_observer.bias_prior_std"
    );
    assert_eq!(
        bad("{ kind = \"pid\", disturbance_observer = { lug_count = 0 } }"),
        "controller.disturbance_observer.lug_count"
    );
}
