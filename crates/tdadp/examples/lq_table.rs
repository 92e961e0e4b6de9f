//! Prints the LQ learning table of the ADP core: for each linear test system, the relative
//! errors of the learned P and K against the Riccati solution after 20,000 steps and the step
//! from which both stay within 5 %, with the default settings and with the literal paper
//! settings (window = number of critic weights, no state resets, probing noise instead, the
//! actor learning from the first step).
//!
//! `cargo run --release -p tdadp --example lq_table`

#[path = "../tests/common/mod.rs"]
mod common;

fn main() {
    let literal = |l: usize| {
        format!("window = {l}\nreset_every = 0\nnoise_amplitude = 0.5\nactor_start_step = 0")
    };
    println!(
        "| system | P error | K error | within 5 % from step | literal: P error | K error | within 5 % |"
    );
    println!("|---|---|---|---|---|---|---|");
    for case in common::cases() {
        let n = case.a.nrows();
        let l = n * (n + 1) / 2;
        let (ep, ek, at) = common::learn(&case, 20_000, "");
        let lit = std::panic::catch_unwind(|| common::learn(&case, 20_000, &literal(l)));
        let lit = match lit {
            Ok((p, k, at)) => format!(
                "{p:.2e} | {k:.2e} | {}",
                at.map_or("never".into(), |s| s.to_string())
            ),
            Err(_) => "diverged | – | never".into(),
        };
        println!(
            "| {} | {ep:.2e} | {ek:.2e} | {} | {lit} |",
            case.name,
            at.map_or("never".into(), |s| s.to_string())
        );
    }
}
