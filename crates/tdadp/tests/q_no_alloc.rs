//! The Q-function critic's step allocates nothing after construction, including the steps
//! that close a window (the LSTD-Q solve and the policy improvement run inside the step).
//! One test on purpose: the counting allocator is global to the process.

// A global allocator is unsafe to implement; this wrapper only counts and defers to System.
#![allow(unsafe_code)]

use nalgebra::DMatrix;
use tdadp::learning::q_function::{QCritic, QCriticSettings};

#[path = "common/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::{Counting, allocations};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_q_critic_step_and_its_window_solve_allocate_nothing() {
    // The WMR servo's size (the defaults): a 4-dim error and integral, 2 inputs, D̄ = 14;
    // and a small case with a state history.
    for (n, m, d_bar, h) in [(4, 2, 14, 0), (2, 1, 3, 1)] {
        let settings = QCriticSettings {
            state_weights: vec![1.0; n],
            input_weights: vec![0.5; m],
            input_delay_bound: d_bar,
            state_history: h,
            ..QCriticSettings::default()
        };
        let ds = settings.state_dim();
        // A stable toy loop: x(k+1) = 0.9 x(k) + 0.1 (shifted x) + u(k − 2) on the first inputs.
        let mut k0 = DMatrix::zeros(m, ds);
        k0[(0, 0)] = 0.1;
        let mut critic = QCritic::new(&settings, &k0, 5).unwrap();
        let steps = 3 * critic.window() + 7;
        let mut x = [0.0f64; 4];
        x[0] = 1.0;
        let mut u = [0.0f64; 2];
        let mut register = [[0.0f64; 2]; 3];
        let before = allocations();
        for _ in 0..steps {
            critic.step(&x[..n], &mut u[..m]).unwrap();
            register = [[u[0], u[m - 1]], register[0], register[1]];
            let applied = register[2];
            let mut next = [0.0; 4];
            for i in 0..n {
                next[i] = 0.9 * x[i] + 0.1 * x[(i + 1) % n] + 0.2 * applied[i % m];
            }
            x = next;
        }
        let during = allocations() - before;
        assert!(critic.evaluations() + critic.rejections().0 >= 3);
        assert_eq!(
            during, 0,
            "n {n} m {m} D̄ {d_bar} H {h}: {during} allocations"
        );
    }
}
