//! Tests of the disturbance observer.

use super::*;

#[test]
fn the_default_observers_text_is_the_derived_form_the_stored_tunings_read() {
    // The fingerprints of the stored `-dob` tunings hash this text (Family::fingerprint_text):
    // it must stay the derived `Debug` form of the fields the observer had before the
    // ripple basis existed, with the basis shown only when it is not the lug model.
    let old = "ObserverConfig { state_delay_estimate: 18, input_delay_estimate: 12, lug_count: 15, ripple_harmonics: 1, ripple_preview: true, bias_drift_std: [1e-6, 1e-6], ripple_drift_std: 1e-7, bias_prior_std: 0.001, ripple_prior_std: 0.001, bias_gain_delay_product: 1.2, bias_jump_sigmas: 0.0, noise_smoothing: 0.001, identifier_calibration_steps: 50, identifier_delay_uncertainty: None, saturation_holdoff: None }";
    assert_eq!(format!("{:?}", ObserverConfig::default()), old);
    let fourier = ObserverConfig {
        ripple_basis: RippleBasis::WheelFourier(WheelFourierBasis::default()),
        ..ObserverConfig::default()
    };
    assert!(
        format!("{fourier:?}").contains(
            "ripple_basis: WheelFourier(WheelFourierBasis { min_order: 10, max_order: 20, harmonics: 1 })"
        ),
        "{fourier:?}"
    );
}

#[test]
fn the_fourier_orders_are_the_union_of_the_multiples() {
    // 10 ..= 20 (11 orders); doubled: + 22, 24, …, 40 (10 more; 20 is already in).
    let basis = |harmonics| WheelFourierBasis {
        harmonics,
        ..WheelFourierBasis::default()
    };
    let (orders, n) = basis(1).orders();
    assert_eq!(&orders[..n], &(10..=20).collect::<Vec<_>>()[..]);
    let (orders, n) = basis(2).orders();
    let mut want: Vec<u32> = (10..=20).chain((22..=40).step_by(2)).collect();
    want.sort_unstable();
    assert_eq!(&orders[..n], &want[..]);
    // Tripled: + the odd multiples of 3 in 33 … 39 and every multiple of 3 in 42 … 60.
    let (_, n) = basis(3).orders();
    assert_eq!(n, 21 + 2 + 7);
}
