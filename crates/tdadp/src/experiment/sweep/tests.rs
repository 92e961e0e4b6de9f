//! The pairing of random draws across a sweep's controllers.

use super::*;
use crate::scenario::presets;

fn sweep(extra: &str, controllers: &str) -> Sweep {
    let text = format!(
        "base = \"paper-pid\"\nsamples = 3\nsweep_seed = 7\n{extra}\n[parameters]\n\
         \"plant.soil.k_rc\" = {{ uniform = [0.06, 0.2] }}\n\"plant.mass_kg\" = [25.0, 30.0]\n{controllers}"
    );
    let load = |name: &str| {
        presets::find(name)
            .map(|p| p.load())
            .expect("a preset of this test")
    };
    Sweep::from_toml(&text, "test", &load).expect("a valid sweep")
}

const TWO: &str = "[controllers]\npid = \"paper-pid\"\nlqi = \"paper-servo\"";

#[test]
fn controllers_share_their_random_draws_unless_told_not_to() {
    let paired = sweep("", TWO);
    // 2 controllers × 2 grid points × 3 samples; run i of the second controller is i + 6.
    assert_eq!(paired.total(), 12);
    for i in 0..6 {
        let (a, b) = (paired.point(i), paired.point(i + 6));
        assert_eq!((a.0, b.0), (0, 1));
        assert_eq!(a.1, b.1, "run {i}: the controllers drew differently");
    }
    // Within a controller the draws still differ from run to run.
    assert_ne!(paired.point(0).1, paired.point(1).1);
    let independent = sweep("paired_draws = false", TWO);
    assert_ne!(independent.point(0).1, independent.point(6).1);
    assert_ne!(paired.fingerprint(), independent.fingerprint());
}

#[test]
fn one_controller_draws_as_before_pairing() {
    // With one controller the stream of run i is i either way: the same draws and the same
    // fingerprint as a sweep file written before `paired_draws` existed.
    let (a, b) = (sweep("", ""), sweep("paired_draws = false", ""));
    for i in 0..a.total() {
        assert_eq!(a.point(i), b.point(i));
    }
    assert_eq!(a.fingerprint(), b.fingerprint());
}

#[test]
fn paired_draws_must_be_a_boolean() {
    let text = "base = \"paper-pid\"\npaired_draws = 1\n";
    let load = |name: &str| presets::find(name).map(|p| p.load()).expect("a preset");
    let e = Sweep::from_toml(text, "test", &load).unwrap_err();
    assert_eq!(e.key(), Some("paired_draws"), "{e}");
}
