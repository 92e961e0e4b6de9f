//! The linear test systems of the LQ learning tests, shared with `examples/lq_table.rs`.
#![allow(dead_code)]

use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use tdadp::lq::{dare, spectral_radius};
use tdadp::scenario::Scenario;

pub fn toml_matrix(m: &DMatrix<f64>) -> String {
    let rows: Vec<String> = (0..m.nrows())
        .map(|i| {
            format!(
                "[{}]",
                (0..m.ncols())
                    .map(|j| format!("{:?}", m[(i, j)]))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    format!("[{}]", rows.join(", "))
}

pub fn matrix_of(v: &serde_json::Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

pub fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

pub struct Case {
    pub name: &'static str,
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub k0: DMatrix<f64>,
}

/// The test systems: a fixed double integrator and seeded random ones of several sizes, open
/// loop stable and unstable. Each gets a stabilizing initial gain far from the optimum: the LQR
/// gain of very different weights (Q = 0.05 I, R = 20 I), or zero where A is already stable.
pub fn cases() -> Vec<Case> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2024);
    let mut random = |n: usize, m: usize, radius: f64| {
        loop {
            let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let a = &a * (radius / spectral_radius(&a));
            let b = DMatrix::from_fn(n, m, |_, _| rng.random_range(-1.0..1.0));
            // Keep systems whose controllability matrix is well conditioned.
            let mut ctrb = DMatrix::zeros(n, n * m);
            let mut ak = DMatrix::identity(n, n);
            for i in 0..n {
                ctrb.columns_mut(i * m, m).copy_from(&(&ak * &b));
                ak = &a * ak;
            }
            let sv = ctrb.singular_values();
            if sv.min() > 0.1 {
                return (a, b);
            }
        }
    };
    let mut out = Vec::new();
    let mut push = |name: &'static str, (a, b): (DMatrix<f64>, DMatrix<f64>)| {
        let (n, m) = (a.nrows(), b.ncols());
        let k0 = if spectral_radius(&a) < 1.0 {
            DMatrix::zeros(m, n)
        } else {
            dare(
                &a,
                &b,
                &(0.05 * DMatrix::identity(n, n)),
                &(20.0 * DMatrix::identity(m, m)),
            )
            .unwrap()
            .k
        };
        assert!(spectral_radius(&(&a - &b * &k0)) < 1.0);
        out.push(Case { name, a, b, k0 });
    };
    push(
        "2x1 double integrator",
        (
            DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]),
            DMatrix::from_row_slice(2, 1, &[0.0, 0.1]),
        ),
    );
    push(
        "1x1 unstable",
        (
            DMatrix::from_element(1, 1, 1.1),
            DMatrix::from_element(1, 1, 0.5),
        ),
    );
    push("2x2 stable", random(2, 2, 0.9));
    push("3x1 unstable", random(3, 1, 1.08));
    push("3x2 stable", random(3, 2, 0.8));
    push("4x1 stable", random(4, 1, 0.95));
    push("4x2 unstable", random(4, 2, 1.1));
    out
}

pub fn scenario(case: &Case, steps: usize, extra: &str) -> String {
    let seed = extra
        .lines()
        .find_map(|l| l.strip_prefix("seed = "))
        .unwrap_or("7");
    let extra: String = extra
        .lines()
        .filter(|l| !l.starts_with("seed"))
        .collect::<Vec<_>>()
        .join("\n");
    let (n, m) = (case.a.nrows(), case.b.ncols());
    let x0 = vec!["1.0"; n].join(", ");
    format!(
        r#"schema = 2
name = "lq"
steps = {steps}
seed = {seed}
[plant]
kind = "linear"
a = {a}
b = {b}
x0 = [{x0}]
[controller]
kind = "adp-regulator"
q = {q}
r = {r}
initial_gain = {k0}
{extra}
"#,
        a = toml_matrix(&case.a),
        b = toml_matrix(&case.b),
        q = toml_matrix(&DMatrix::identity(n, n)),
        r = toml_matrix(&DMatrix::identity(m, m)),
        k0 = toml_matrix(&case.k0),
    )
}

/// Runs and returns the relative errors of P and K at the end, and the first step (in chunks
/// of 250) from which both stay below 5 %.
pub fn learn(case: &Case, steps: usize, extra: &str) -> (f64, f64, Option<usize>) {
    let (n, m) = (case.a.nrows(), case.b.ncols());
    let lqr = dare(
        &case.a,
        &case.b,
        &DMatrix::identity(n, n),
        &DMatrix::identity(m, m),
    )
    .unwrap();
    let s = Scenario::from_toml(&scenario(case, steps, extra), case.name, &[]).unwrap();
    let mut sim = s.check().unwrap().build(false).unwrap();
    let mut reached = None;
    let errors = |report: &serde_json::Value| {
        (
            rel(&matrix_of(&report["critic"]["value_matrix"]), &lqr.p),
            rel(&matrix_of(&report["action"]["gain"]), &lqr.k),
        )
    };
    while !sim.is_finished() {
        sim.run_for(250);
        let (ep, ek) = errors(&serde_json::to_value(sim.controller().report()).unwrap());
        if ep < 0.05 && ek < 0.05 {
            reached.get_or_insert(sim.steps_done());
        } else {
            reached = None;
        }
        if sim.steps_done() >= steps {
            break;
        }
    }
    let r = sim.finish();
    assert!(
        !r.termination.diverged(),
        "{}: {:?}",
        case.name,
        r.termination
    );
    let (ep, ek) = errors(&serde_json::to_value(&r.report).unwrap());
    (ep, ek, reached)
}

/// Runs a built-in preset with `key = value` overrides (values in TOML syntax) to the end.
pub fn run_preset(name: &str, overrides: &[(&str, &str)], record: bool) -> tdadp::sim::RunResult {
    let checked = tdadp::scenario::presets::find(name)
        .unwrap()
        .checked_with(overrides)
        .unwrap();
    let mut sim = checked.build(record).unwrap();
    sim.run();
    sim.finish()
}
