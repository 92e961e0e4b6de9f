//! The step-by-step environment, its vector version and the evaluation of an external policy:
//! a built-in controller driven through the environment gives the bits of `experiment::run`;
//! resets reproduce; N vector environments are N single ones whatever the thread count; the
//! reward is eq. (20)'s stage cost; an external policy's rows equal `compare`'s.

// Exact equalities on purpose: the environment must reproduce values bit for bit.
#![allow(clippy::float_cmp)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tdadp::Real;
use tdadp::control::ModelKnowledge;
use tdadp::experiment::compare::{self, CompareOptions};
use tdadp::experiment::env::{BuiltinPolicy, Distribution, Env, EnvOptions, ScenarioDraw};
use tdadp::experiment::external;
use tdadp::experiment::vector_env::{VectorEnv, VectorOutputs};
use tdadp::experiment::{self, ControllerSource, RunOptions};
use tdadp::scenario::{CheckedScenario, presets};
use tdadp::sim::RunResult;

fn checked(preset: &str, overrides: &[(&str, &str)]) -> CheckedScenario {
    presets::find(preset)
        .unwrap()
        .checked_with(overrides)
        .unwrap()
}

/// Drives `env` with the scenario's own controller to the end; the run's result.
fn drive_builtin(env: &mut Env, seed: u64) -> RunResult {
    let mut obs = vec![0.0; env.layout().len()];
    env.reset(Some(seed), &mut obs).unwrap();
    let mut policy = BuiltinPolicy::new(env, None, Some(seed)).unwrap();
    let mut u = vec![0.0; env.spec().input_dim];
    loop {
        policy.act(&obs, &mut u).unwrap();
        let out = env.step(&u, &mut obs).unwrap();
        if out.terminated || out.truncated {
            break;
        }
    }
    env.finish().unwrap()
}

#[test]
fn a_builtin_controller_driven_step_by_step_gives_the_bits_of_run() {
    for (preset, seed) in [("paper", 3), ("paper-pid", 4), ("paper-noise", 5)] {
        let c = checked(preset, &[("steps", "3000")]).with_seed(seed);
        let options = RunOptions {
            record: true,
            weights: None,
        };
        let run = experiment::run(&c, &ControllerSource::Scenario, &options).unwrap();
        let env_options = EnvOptions {
            record: true,
            ..EnvOptions::default()
        };
        let mut env = Env::new(&c, &env_options).unwrap();
        let result = drive_builtin(&mut env, seed);
        assert_eq!(result.termination, run.result.termination, "{preset}");
        assert_eq!(result.metrics, run.result.metrics, "{preset}: metrics");
        let (a, b) = (result.trajectory.unwrap(), run.result.trajectory.unwrap());
        // The same columns except the controller's diagnostics (the env's controller is the
        // agent, which reports none): compare every shared column bit for bit.
        let mut shared = 0;
        for name in &a.columns {
            if let (Some(x), Some(y)) = (a.column(name), b.column(name)) {
                let same = x.iter().zip(&y).all(|(p, q)| p.to_bits() == q.to_bits());
                assert!(same, "{preset}: column {name} differs");
                shared += 1;
            }
        }
        assert!(shared >= 15, "{preset}: only {shared} shared columns");
    }
}

/// Random actions in the action box, from `rng`; the observations and rewards of `steps` steps.
fn rollout(env: &mut Env, seed: Option<u64>, steps: usize, rng: &mut ChaCha8Rng) -> Vec<Real> {
    let mut obs = vec![0.0; env.layout().len()];
    env.reset(seed, &mut obs).unwrap();
    let mut out = obs.clone();
    let bound = env.spec().action_bound;
    let mut u = vec![0.0; env.spec().input_dim];
    for _ in 0..steps {
        for x in &mut u {
            *x = rng.random_range(-bound..=bound);
        }
        let s = env.step(&u, &mut obs).unwrap();
        out.extend_from_slice(&obs);
        out.push(s.reward);
        if s.terminated || s.truncated {
            break;
        }
    }
    out
}

fn bits(v: &[Real]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn reset_with_a_seed_reproduces_an_episode_bit_for_bit_and_seeds_differ() {
    let c = checked("paper-noise", &[("steps", "400")]);
    let mut env = Env::new(&c, &EnvOptions::default()).unwrap();
    let a = rollout(&mut env, Some(11), 400, &mut ChaCha8Rng::seed_from_u64(1));
    let b = rollout(&mut env, Some(11), 400, &mut ChaCha8Rng::seed_from_u64(1));
    assert_eq!(bits(&a), bits(&b));
    let other = rollout(&mut env, Some(12), 400, &mut ChaCha8Rng::seed_from_u64(1));
    assert_ne!(bits(&a), bits(&other), "another seed draws other noise");
    // Unseeded resets after a seeded one follow the seeded stream: the same sequence again.
    let _ = rollout(&mut env, Some(11), 1, &mut ChaCha8Rng::seed_from_u64(1));
    let next1 = rollout(&mut env, None, 50, &mut ChaCha8Rng::seed_from_u64(2));
    let _ = rollout(&mut env, Some(11), 1, &mut ChaCha8Rng::seed_from_u64(1));
    let next2 = rollout(&mut env, None, 50, &mut ChaCha8Rng::seed_from_u64(2));
    assert_eq!(bits(&next1), bits(&next2));
}

#[test]
fn observation_holds_state_reference_and_commands_in_flight_and_reward_is_eq_20() {
    let c = checked("paper", &[("steps", "100")]);
    let mut env = Env::new(&c, &EnvOptions::default()).unwrap();
    let l = env.layout().clone();
    // paper: t, 2 states, 2 lug phases, 4 × 2 reference values, 14 × 2 commands in flight.
    assert_eq!(l.len(), 1 + 2 + 2 + 8 + 28, "{:?}", l.names);
    assert_eq!(env.spec().delay_estimates, (18, 12));
    let mut obs = vec![0.0; l.len()];
    env.reset(Some(1), &mut obs).unwrap();
    let reference = c.scenario().reference.build(0.001, 2);
    let mut xd = [0.0; 2];
    let mut sent: Vec<[Real; 2]> = Vec::new();
    let w = env.weights().clone();
    // The paper tracker's weights: p1 = 1, p3 = 0.1, s1 = 0.002, the others 0.
    assert_eq!(w.q[0].0, vec![1.0, 1.0]);
    assert_eq!(w.r[0].0, vec![0.002, 0.002]);
    for k in 0..40usize {
        assert_eq!(obs[0], k as Real * 0.001);
        assert_eq!(&obs[1..3], env.true_state(), "no sensor noise in paper");
        for (b, at) in [k, k + 1, k + 12, k + 13].into_iter().enumerate() {
            reference.desired(at, &mut xd);
            let r = l.reference_offset() + 2 * b;
            assert_eq!(&obs[r..r + 2], &xd, "reference block {b} at k = {k}");
        }
        for j in 1..=14 {
            let f = l.in_flight_offset() + 2 * (j - 1);
            let want = if j <= sent.len() {
                sent[sent.len() - j]
            } else {
                [0.0; 2]
            };
            assert_eq!(&obs[f..f + 2], &want, "τ(k − {j}) at k = {k}");
        }
        let e: Vec<Real> = env.tracking_error().to_vec();
        let e_del = if k >= 18 { None } else { Some(e.clone()) };
        let u = [0.5 + k as Real * 0.1, -1.0];
        let u_del = if k >= 12 { sent[k - 12] } else { [0.0; 2] };
        let out = env.step(&u, &mut obs).unwrap();
        if let Some(e_del) = e_del {
            // Before T̂1 samples the delayed error is e(0) = e(k) only at k = 0; check k = 0.
            if k == 0 {
                let want = (1.0 * e[0] * e[0] + 0.1 * e_del[0] * e_del[0])
                    + (1.0 * e[1] * e[1] + 0.1 * e_del[1] * e_del[1])
                    + 0.002 * (u[0] * u[0] + u[1] * u[1])
                    + 0.0 * u_del[0];
                assert_eq!(out.reward, -want, "reward at k = 0");
            }
        }
        assert!(out.reward < 0.0 && out.reward.is_finite());
        assert!(!out.terminated && !out.truncated);
        sent.push(u);
    }
}

#[test]
fn a_diverging_command_terminates_with_a_finite_penalty_and_the_last_step_truncates() {
    let c = checked("paper", &[("steps", "5")]);
    let mut env = Env::new(&c, &EnvOptions::default()).unwrap();
    let mut obs = vec![0.0; env.layout().len()];
    env.reset(Some(1), &mut obs).unwrap();
    let out = env.step(&[Real::NAN, 0.0], &mut obs).unwrap();
    assert!(out.terminated && !out.truncated);
    assert!(
        out.reward.is_finite() && out.reward < -1e6,
        "{}",
        out.reward
    );
    assert!(
        env.step(&[0.0, 0.0], &mut obs).is_err(),
        "stepping past the end"
    );
    env.reset(Some(1), &mut obs).unwrap();
    let flags: Vec<bool> = (0..5)
        .map(|_| env.step(&[0.0, 0.0], &mut obs).unwrap().truncated)
        .collect();
    assert_eq!(flags, [false, false, false, false, true]);
    let err = env.step(&[0.0], &mut obs).unwrap_err();
    assert_eq!(err.key(), Some("action"));
}

#[test]
fn normalized_actions_are_scaled_to_the_actuator_limit() {
    let c = checked("paper", &[("steps", "50")]);
    let mut plain = Env::new(&c, &EnvOptions::default()).unwrap();
    let options = EnvOptions {
        normalized_actions: true,
        ..EnvOptions::default()
    };
    let mut norm = Env::new(&c, &options).unwrap();
    assert_eq!(norm.spec().action_bound, 10.0);
    let mut a = vec![0.0; plain.layout().len()];
    let mut b = a.clone();
    plain.reset(Some(2), &mut a).unwrap();
    norm.reset(Some(2), &mut b).unwrap();
    for _ in 0..20 {
        let ra = plain.step(&[5.0, -2.5], &mut a).unwrap();
        let rb = norm.step(&[0.5, -0.25], &mut b).unwrap();
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(ra, rb);
    }
}

/// N single environments stepped as the vector one does (autoreset on the next step).
fn singles(
    c: &CheckedScenario,
    n: usize,
    seed: u64,
    actions: &[Vec<Real>],
    o: &EnvOptions,
) -> Vec<Real> {
    let mut out = Vec::new();
    let mut envs: Vec<Env> = (0..n).map(|_| Env::new(c, o).unwrap()).collect();
    let d = envs[0].layout().len();
    let mut obs = vec![vec![0.0; d]; n];
    let mut done = vec![false; n];
    for (i, e) in envs.iter_mut().enumerate() {
        e.reset(Some(seed + i as u64), &mut obs[i]).unwrap();
        out.extend_from_slice(&obs[i]);
    }
    for a in actions {
        for (i, e) in envs.iter_mut().enumerate() {
            let (r, t, u) = if done[i] {
                e.reset(None, &mut obs[i]).unwrap();
                (0.0, false, false)
            } else {
                let s = e.step(&a[2 * i..2 * i + 2], &mut obs[i]).unwrap();
                (s.reward, s.terminated, s.truncated)
            };
            done[i] = t || u;
            out.extend_from_slice(&obs[i]);
            out.extend_from_slice(&[r, t as u8 as Real, u as u8 as Real]);
            out.extend_from_slice(e.tracking_error());
        }
    }
    out
}

fn vector(
    c: &CheckedScenario,
    n: usize,
    seed: u64,
    actions: &[Vec<Real>],
    o: &EnvOptions,
) -> Vec<Real> {
    let mut v = VectorEnv::new(c, n, o).unwrap();
    let d = v.env(0).layout().len();
    let mut obs = vec![0.0; n * d];
    let mut err = vec![0.0; n * 2];
    let seeds: Vec<u64> = (0..n as u64).map(|i| seed + i).collect();
    v.reset(Some(&seeds), &mut obs, &mut err).unwrap();
    let mut out = obs.clone();
    let (mut rew, mut term, mut trunc) = (vec![0.0; n], vec![false; n], vec![false; n]);
    for a in actions {
        let outputs = VectorOutputs {
            observations: &mut obs,
            rewards: &mut rew,
            terminated: &mut term,
            truncated: &mut trunc,
            errors: &mut err,
        };
        v.step(a, outputs).unwrap();
        for i in 0..n {
            out.extend_from_slice(&obs[i * d..(i + 1) * d]);
            out.extend_from_slice(&[rew[i], term[i] as u8 as Real, trunc[i] as u8 as Real]);
            out.extend_from_slice(&err[2 * i..2 * i + 2]);
        }
    }
    out
}

#[test]
fn the_vector_env_is_n_single_envs_bit_for_bit_whatever_the_thread_count() {
    // 30-step episodes so that autoresets happen; one env diverges at step 3.
    let c = checked("paper-noise", &[("steps", "30")]);
    let n = 37;
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let actions: Vec<Vec<Real>> = (0..75)
        .map(|k| {
            (0..2 * n)
                .map(|j| {
                    if k == 3 && j == 10 {
                        Real::INFINITY
                    } else {
                        rng.random_range(-10.0..=10.0)
                    }
                })
                .collect()
        })
        .collect();
    let draws = vec![
        ScenarioDraw {
            key: "plant.soil.k_rc".into(),
            distribution: Distribution::Uniform(0.05, 0.2),
        },
        ScenarioDraw {
            key: "plant.delay.input_max".into(),
            distribution: Distribution::Integers(12, 14),
        },
    ];
    for o in [
        EnvOptions::default(),
        EnvOptions {
            draws,
            ..EnvOptions::default()
        },
    ] {
        let want = singles(&c, n, 100, &actions, &o);
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let got = pool.install(|| vector(&c, n, 100, &actions, &o));
            assert_eq!(
                bits(&got),
                bits(&want),
                "{threads} threads, draws {:?}",
                o.draws.len()
            );
        }
        // Autoreset did happen: at steps 31 and 62 every env restarts (reward 0, t = 0).
        let d = Env::new(&c, &o).unwrap().layout().len();
        let row = d + 3 + 2;
        let start = n * d;
        let at = |k: usize, i: usize| start + (k * n + i) * row;
        assert_eq!(want[at(30, 0)], 0.0, "t = 0 after the autoreset");
        assert_eq!(want[at(30, 0) + d], 0.0, "reward 0 at the autoreset");
        assert_eq!(want[at(29, 0) + d + 2], 1.0, "truncated at step 30");
        assert_eq!(want[at(3, 5) + d + 1], 1.0, "env 5 terminated at step 3");
        assert_eq!(want[at(4, 5)], 0.0, "env 5 reset at step 4");
    }
}

#[test]
fn scenario_draws_stay_in_their_ranges_depend_on_the_seed_and_bad_draws_name_the_key() {
    let c = checked("paper", &[("steps", "10")]);
    let o = EnvOptions {
        draws: vec![
            ScenarioDraw {
                key: "plant.soil.k_rc".into(),
                distribution: Distribution::Uniform(0.05, 0.2),
            },
            ScenarioDraw {
                key: "plant.delay.input_max".into(),
                distribution: Distribution::Integers(12, 14),
            },
        ],
        ..EnvOptions::default()
    };
    let mut env = Env::new(&c, &o).unwrap();
    let mut obs = vec![0.0; env.layout().len()];
    let mut seen = Vec::new();
    for seed in 0..20 {
        env.reset(Some(seed), &mut obs).unwrap();
        let t = env.episode().unwrap().scenario().to_table();
        let k_rc = t["plant"]["soil"]["k_rc"].as_float().unwrap();
        let t2 = t["plant"]["delay"]["input_max"].as_integer().unwrap();
        assert!((0.05..=0.2).contains(&k_rc) && (12..=14).contains(&t2));
        env.reset(Some(seed), &mut obs).unwrap();
        let again = env.episode().unwrap().scenario().to_table();
        assert_eq!(again["plant"]["soil"]["k_rc"].as_float(), Some(k_rc));
        seen.push(k_rc.to_bits());
    }
    seen.sort();
    seen.dedup();
    assert!(seen.len() > 15, "draws vary with the seed");
    let bad = EnvOptions {
        draws: vec![ScenarioDraw {
            key: "plant.soil.k_rcc".into(),
            distribution: Distribution::Uniform(0.05, 0.2),
        }],
        ..EnvOptions::default()
    };
    let err = Env::new(&c, &bad).err().expect("an unknown key is refused");
    assert!(err.to_string().contains("k_rcc"), "{err}");
    let bad = EnvOptions {
        draws: vec![ScenarioDraw {
            key: "plant.mass_kg".into(),
            distribution: Distribution::Uniform(-2.0, -1.0),
        }],
        ..EnvOptions::default()
    };
    let err = Env::new(&c, &bad)
        .err()
        .expect("a negative mass is refused");
    assert_eq!(err.key(), Some("plant.mass_kg"), "{err}");
}

#[test]
fn an_external_policy_gets_the_rows_compare_gives_the_builtin_controller() {
    let c = checked("paper", &[("steps", "1500")]);
    let plan = external::plan(&c, 2, true, 10).unwrap();
    let jobs = plan.jobs();
    assert_eq!(jobs.len(), 2 * (1 + plan.corner_labels().len()));
    let mut results = Vec::new();
    let mut obs = Vec::new();
    for job in &jobs {
        let mut env = plan.env(job, &mut obs).unwrap();
        let mut policy = BuiltinPolicy::new(&env, None, Some(job.seed)).unwrap();
        let mut u = vec![0.0; 2];
        loop {
            policy.act(&obs, &mut u).unwrap();
            let s = env.step(&u, &mut obs).unwrap();
            if s.terminated || s.truncated {
                break;
            }
        }
        results.push(env.finish().unwrap());
    }
    let row = plan
        .variant("mine", "all", ModelKnowledge::Nominal, results)
        .unwrap();
    let options = CompareOptions {
        seeds: 2,
        only: Some(vec!["adp".into()]),
        ..CompareOptions::default()
    };
    let cmp = compare::compare(&c, &options).unwrap();
    let adp = &cmp.variants[0];
    assert_eq!(adp.name, "adp");
    assert_eq!(row.runs, adp.runs);
    assert_eq!(row.corner_runs, adp.corner_runs);
    let both = plan
        .comparison(Some(vec!["adp".into()]), vec![row])
        .unwrap();
    assert_eq!(both.variants.len(), 2);
    assert_eq!(both.seeds, cmp.seeds);
    assert!(both.markdown().contains("mine"));
}

#[test]
fn every_run_of_an_evaluation_shows_the_policy_the_same_observation_layout() {
    let c = checked("paper", &[("steps", "10")]);
    let plan = external::plan(&c, 1, true, 10).unwrap();
    let mut obs = Vec::new();
    let base = Env::new(&c, &EnvOptions::default()).unwrap();
    for job in plan.jobs() {
        let env = plan.env(&job, &mut obs).unwrap();
        assert_eq!(env.layout(), base.layout(), "{}", job.label);
        assert_eq!(env.spec().delay_estimates, (18, 12), "{}", job.label);
    }
}
