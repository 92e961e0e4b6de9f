//! The environment's step, with a built-in controller as the policy, allocates nothing after
//! the reset. One test on purpose: the counting allocator is global to the process.

// A global allocator is unsafe to implement; this wrapper only counts and defers to System.
#![allow(unsafe_code)]

use tdadp::experiment::env::{BuiltinPolicy, Env, EnvOptions};
use tdadp::scenario::presets;

#[path = "common/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::{Counting, allocations};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn env_steps_and_builtin_policies_allocate_nothing_after_the_reset() {
    for (preset, record) in [
        ("paper", false),
        ("paper", true),
        ("paper-pid", false),
        ("paper-noise", true),
    ] {
        let checked = presets::find(preset)
            .unwrap()
            .checked_with(&[("steps", "3000")])
            .unwrap();
        let options = EnvOptions {
            record,
            ..EnvOptions::default()
        };
        let mut env = Env::new(&checked, &options).unwrap();
        let mut obs = vec![0.0; env.layout().len()];
        env.reset(Some(3), &mut obs).unwrap();
        let mut policy = BuiltinPolicy::new(&env, None, Some(3)).unwrap();
        let mut u = vec![0.0; 2];
        let before = allocations();
        let mut steps = 0;
        loop {
            policy.act(&obs, &mut u).unwrap();
            let s = env.step(&u, &mut obs).unwrap();
            steps += 1;
            if s.terminated || s.truncated {
                break;
            }
        }
        let after = allocations();
        assert_eq!(steps, 3000, "{preset}");
        assert_eq!(
            after - before,
            0,
            "{preset} (record {record}): allocations while stepping"
        );
    }
}
