//! A sweep submitted as a Slurm job array on a one-node cluster started on localhost, merged,
//! equals the same sweep run locally (tests/slurm/array_sweep.sh does the cluster work).
//!
//! Where Slurm cannot be installed the test says so and passes, unless TDADP_REQUIRE_SLURM=1
//! (as in CI, whose .ci/run installs the packages), where that is a failure.

use std::process::Command;

#[test]
fn a_sweep_run_as_a_slurm_array_merges_into_the_local_results() {
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/slurm/array_sweep.sh"
    );
    let work = tempfile::tempdir().unwrap();
    let out = Command::new("bash")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_tdadp"))
        .arg(work.path())
        .output()
        .expect("bash runs");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    match out.status.code() {
        Some(0) => assert!(stdout.contains("OK:"), "{stdout}\n{stderr}"),
        Some(77) if std::env::var("TDADP_REQUIRE_SLURM").as_deref() != Ok("1") => {
            eprintln!(
                "skipped: {}",
                stderr
                    .lines()
                    .find(|l| l.starts_with("SKIP"))
                    .unwrap_or("Slurm is not available")
            );
        }
        code => panic!("the Slurm array test failed ({code:?}):\n{stdout}\n{stderr}"),
    }
}
