//! The delay line against a naive history, and the schedules' bounds, shapes and seeds.

use super::*;

#[test]
fn line_returns_history_then_pushed_values_at_every_delay() {
    for max_delay in [0usize, 1, 12, 18, 40] {
        let mut line = DelayLine::new(2, max_delay, &[-1.0, -2.0]);
        for k in 0..100usize {
            line.push(&[k as Real, 10.0 * k as Real]);
            for d in 0..=max_delay {
                let got = line.delayed(d);
                if d <= k {
                    assert_eq!(got, &[(k - d) as Real, 10.0 * (k - d) as Real]);
                } else {
                    assert_eq!(got, &[-1.0, -2.0]);
                }
            }
        }
    }
}

#[test]
fn time_varying_delays_never_leave_their_bounds() {
    for profile in [DelayShape::RandomWalk, DelayShape::Jump, DelayShape::Sine] {
        for (min, max, hold) in [(10, 14, 1), (16, 20, 3), (0, 40, 7), (12, 12, 5)] {
            let mut s = DelaySchedule::new(min, max, profile, hold, 42);
            let mut seen = std::collections::BTreeSet::new();
            for _ in 0..20_000 {
                let d = s.next_delay();
                assert!(
                    (min..=max).contains(&d),
                    "{profile:?} gave {d} outside [{min}, {max}]"
                );
                seen.insert(d);
            }
            // Over 20,000 steps a varying profile must actually vary (when it can: a sine
            // sampled once per period, hold = 1, is constant by construction).
            if max > min && !(profile == DelayShape::Sine && hold < 4) {
                assert!(seen.len() > 1, "{profile:?} never varied");
            }
        }
    }
}

#[test]
fn fast_jumps_change_no_more_often_than_their_hold() {
    let mut s = DelaySchedule::new(0, 4, DelayShape::Jump, 5, 3);
    let v: Vec<usize> = (0..1000).map(|_| s.next_delay()).collect();
    for (k, w) in v.windows(2).enumerate() {
        if (k + 1) % 5 != 0 {
            assert_eq!(w[0], w[1], "changed inside a hold period at {k}");
        }
    }
}

fn square(hold_steps: usize, order: &[Corner]) -> DelayConfig {
    DelayConfig {
        state_nominal: 15,
        state_min: 16,
        state_max: 20,
        input_nominal: 10,
        input_min: 10,
        input_max: 14,
        profile: Box::new(DelayProfile::Square(Square {
            hold_steps,
            order: order.to_vec(),
        })),
        ..DelayConfig::default()
    }
}

fn pairs(config: &DelayConfig, seeds: (u64, u64), steps: usize) -> Vec<(usize, usize)> {
    let (mut t1, mut t2) = config.schedules(seeds.0, seeds.1);
    (0..steps)
        .map(|_| (t1.next_delay(), t2.next_delay()))
        .collect()
}

#[test]
fn square_profile_holds_each_corner_of_its_order_for_hold_steps_samples() {
    use Corner::*;
    // (hold, order): the default cycle, a repeated corner, a single corner, odd holds.
    for (hold, order) in [
        (500, Corner::CYCLE.to_vec()),
        (1, Corner::CYCLE.to_vec()),
        (7, vec![MaxMax, MinMin, MaxMax, MinMax, MaxMin]),
        (3, vec![MaxMin]),
    ] {
        let config = square(hold, &order);
        config.check(2, 2).unwrap();
        let cycles = 3;
        let v = pairs(&config, (1, 2), hold * order.len() * cycles);
        // Expected: corner i of the order during samples [i·hold, (i + 1)·hold) of each
        // cycle, its bounds read off the declared box (T1 ∈ {16, 20}, T2 ∈ {10, 14}).
        for (k, &(t1, t2)) in v.iter().enumerate() {
            let c = order[(k / hold) % order.len()];
            let want = (
                if c.state_at_max() { 20 } else { 16 },
                if c.input_at_max() { 14 } else { 10 },
            );
            assert_eq!((t1, t2), want, "hold {hold}, order {order:?}, k = {k}");
        }
        // The runs: every run of equal pairs is a whole number of holds long (adjacent
        // equal corners merge), and over whole cycles each corner gets hold × its count.
        for c in Corner::CYCLE {
            let want = (
                if c.state_at_max() { 20 } else { 16 },
                if c.input_at_max() { 14 } else { 10 },
            );
            let samples = v.iter().filter(|&&p| p == want).count();
            let count = order.iter().filter(|&&o| o == c).count();
            assert_eq!(samples, hold * count * cycles, "{c:?} in {order:?}");
        }
    }
}

#[test]
fn square_profile_is_the_same_for_every_seed_and_stays_in_its_bounds() {
    let config = square(5, &Corner::CYCLE);
    let reference = pairs(&config, (0, 0), 2000);
    for seeds in [(1, 2), (42, 43), (u64::MAX, 7), (1001, 1001)] {
        assert_eq!(pairs(&config, seeds, 2000), reference, "seeds {seeds:?}");
    }
    for &(t1, t2) in &reference {
        assert!((16..=20).contains(&t1) && (10..=14).contains(&t2));
    }
    // Only the bounds themselves are ever used (a square wave has no interior values).
    assert!(
        reference
            .iter()
            .all(|&(t1, t2)| (t1 == 16 || t1 == 20) && (t2 == 10 || t2 == 14))
    );
}

#[test]
fn declared_corner_square_visits_the_four_corners_of_the_declared_box() {
    let declared = DelayConfig {
        state_min: 3,
        state_max: 9,
        input_min: 2,
        input_max: 4,
        profile: Box::new(DelayProfile::RandomWalk(Hold { hold_steps: 50 })),
        state_history: Some(vec![1.0, 2.0]),
        ..DelayConfig::default()
    };
    let sq = declared_corner_square(&declared, 11);
    sq.check(2, 2).unwrap();
    assert_eq!(sq.state_history, declared.state_history);
    let v = pairs(&sq, (5, 6), 44);
    assert_eq!(
        [v[0], v[11], v[22], v[33]],
        [(3, 2), (3, 4), (9, 4), (9, 2)],
        "the order of Corner::CYCLE"
    );
    assert!(v.chunks(11).all(|c| c.iter().all(|&p| p == c[0])));
}

#[test]
fn bad_square_settings_name_their_key() {
    let msg = |c: DelayConfig| c.check(2, 2).unwrap_err().to_string();
    let m = msg(square(0, &Corner::CYCLE));
    assert!(
        m.contains("plant.delay.profile.hold_steps") && m.contains("≥ 1"),
        "{m}"
    );
    let m = msg(square(5, &[]));
    assert!(
        m.contains("plant.delay.profile.order") && m.contains("1 ..= 16"),
        "{m}"
    );
    let m = msg(square(5, &[Corner::MinMax; MAX_SQUARE_CORNERS + 1]));
    assert!(
        m.contains("plant.delay.profile.order") && m.contains("17"),
        "{m}"
    );
}

#[test]
fn same_seed_same_schedule() {
    let a: Vec<usize> = {
        let mut s = DelaySchedule::new(1, 5, DelayShape::RandomWalk, 2, 9);
        (0..500).map(|_| s.next_delay()).collect()
    };
    let b: Vec<usize> = {
        let mut s = DelaySchedule::new(1, 5, DelayShape::RandomWalk, 2, 9);
        (0..500).map(|_| s.next_delay()).collect()
    };
    assert_eq!(a, b);
}

#[test]
fn an_array_read_is_the_slice_read_copied() {
    // A 2-vector line of max delay 3: after pushing 1..=5 (as [k, −k]), delay d holds 5 − d;
    // delay 3 is the oldest kept (the history is gone after four pushes).
    let mut line = DelayLine::new(2, 3, &[0.0; 2]);
    for k in 1..=5 {
        let v = k as Real;
        line.push(&[v, -v]);
    }
    for d in 0..=3 {
        let want = (5 - d) as Real;
        let bits = line.delayed_array::<2>(d).map(Real::to_bits);
        assert_eq!(bits, [want.to_bits(), (-want).to_bits()]);
        assert_eq!(&line.delayed_array::<2>(d)[..], line.delayed(d));
    }
}

#[test]
#[should_panic(expected = "exceeds the line's maximum")]
fn an_array_read_beyond_the_line_is_refused() {
    let line = DelayLine::new(2, 3, &[0.0; 2]);
    let _ = line.delayed_array::<2>(4);
}
