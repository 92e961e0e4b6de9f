//! The `tdadp` command: run, check, show and plot time-delayed ADP control scenarios.
//!
//! Exit codes: 0 success, 1 an I/O or internal error, 2 bad input (nothing written),
//! 3 the run diverged (what ran is written, the step and signal are in `summary.json`).

/// `print!` to stdout, where a reader that went away (`tdadp … | head`) is not an error: the
/// work goes on and the rest of the text is dropped. Any other write error (a full disk,
/// `> /dev/full`) is reported on stderr once and makes the exit code 1.
macro_rules! say_text {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut out = std::io::stdout().lock();
        if let Err(e) = write!(out, $($arg)*).and_then(|_| out.flush()) {
            $crate::stdout_failed(e);
        }
    }};
}

/// `eprintln!` that never panics: a message that cannot be written to stderr is dropped (the
/// exit code still tells).
macro_rules! tell {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// Whether a write to stdout failed (other than a closed pipe).
static STDOUT_FAILED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Records a failed write to stdout: reported once, exit code 1 at the end.
fn stdout_failed(e: std::io::Error) {
    use std::sync::atomic::Ordering;
    if e.kind() != std::io::ErrorKind::BrokenPipe && !STDOUT_FAILED.swap(true, Ordering::SeqCst) {
        tell!("error: cannot write to stdout: {e}");
    }
}

/// [`say_text!`] with a newline, in place of `println!`.
macro_rules! say {
    () => { say_text!("\n") };
    ($($arg:tt)*) => {{
        say_text!($($arg)*);
        say_text!("\n");
    }};
}

mod bench;
mod compare;
mod load;
mod plot;
mod progress;
mod results;
mod run;
mod soil;
mod sweep;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Online ADP tracking control of nonlinear systems with state and input time delays.
#[derive(Parser, Debug)]
#[command(name = "tdadp", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scenario (a TOML file or a built-in preset; default: the `paper` preset) and
    /// write trajectory.csv, summary.json, scenario.toml and the figures.
    Run {
        /// A scenario file or preset name.
        scenario: Option<String>,
        /// Output folder (default: runs/NAME, or runs/NAME-2, … if that exists).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scenario key, e.g. --set plant.soil.k_rc=0.2 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Replace the output folder if it exists.
        #[arg(long)]
        force: bool,
        /// Also write SVG figures.
        #[arg(long)]
        svg: bool,
    },
    /// Run several controllers on one scenario (the ADP tracker and its ablations, tuned PID
    /// baselines, feedforward only) and write a table (compare.md, compare.json) and overlays.
    Compare {
        /// A scenario file or preset name (default: paper).
        scenario: Option<String>,
        /// Output folder (default: runs/compare-NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scenario key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Repeat every controller over this many seeds (scenario seed, seed + 1, …).
        #[arg(long, default_value_t = 1)]
        seeds: usize,
        /// A folder of stored tunings: reused where they match, new ones written there
        /// (default: the project's docs/results/tunings when run from a clone, read only).
        #[arg(long, value_name = "DIR", conflicts_with = "retune")]
        tunings: Option<PathBuf>,
        /// Tune every baseline afresh (no stored tunings read).
        #[arg(long)]
        retune: bool,
        /// Tune the baselines over a small search (a quick look; not for tables).
        #[arg(long)]
        quick: bool,
        /// Skip the runs at the corners of the declared delays (no worst-corner column).
        #[arg(long)]
        no_corners: bool,
        /// Run only these variants (comma-separated names): the ADP tracker's `adp`, `adp-ls`,
        /// `adp-frozen`, `adp-identifier-only`, `adp-no-critic-learning`,
        /// `adp-no-action-learning`, `adp-no-resistance-learning`,
        /// `adp-no-identifier-learning`, `adp-no-delay-comp`; the servo's `adp-servo`,
        /// `adp-servo-observer`, `adp-servo-frozen`; the tuned baselines `pid`, `pid-preview`,
        /// `smith-pi`, `lqi`, and with the servo's observer `smith-pi-dob`, `lqi-dob`; and
        /// `feedforward-only`.
        #[arg(long, value_delimiter = ',', value_name = "NAMES")]
        variants: Option<Vec<String>>,
        /// Also run the delay-margin curves (tail RMS at T2 = T̂2 + δ and T1 = T̂1 + δ,
        /// δ = −4 … 4): a table in compare.md and delay_margin.png.
        #[arg(long)]
        delay_margin: bool,
        /// Also tune and run the `-dob` baselines (the servo's disturbance observer and lug
        /// model: its same-knowledge counterparts; always in on a servo scenario).
        #[arg(long)]
        observer_baselines: bool,
        /// Steps of every evaluation run (default: the scenario's; the baselines are tuned
        /// on the scenario's own length).
        #[arg(long, value_name = "N")]
        steps: Option<usize>,
        /// Replace the output folder if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Regenerate docs/results.md: every comparison of the built-in scenarios, reusing the
    /// stored tunings of the baselines.
    Results {
        /// The file written (replaced as a whole).
        #[arg(long, default_value = "docs/results.md")]
        out: PathBuf,
        /// The folder of stored tunings (read, and new tunings written).
        #[arg(long, default_value = "docs/results/tunings")]
        tunings: PathBuf,
        /// Evaluation seeds per scenario.
        #[arg(long, default_value_t = tdadp_output::results::SEEDS)]
        seeds: usize,
        /// Steps of every evaluation run (the baselines are tuned on the presets' own length).
        #[arg(long, default_value_t = tdadp_output::results::STEPS)]
        steps: usize,
    },
    /// Measure closed-loop steps per second for the paper preset and each controller.
    Bench {
        /// Timed samples per case (the best and the median are reported).
        #[arg(long, default_value_t = 5)]
        repeats: usize,
    },
    /// Run a parameter sweep (a grid and/or seeded random samples over scenario keys) in
    /// parallel; resumable; one row per run in results.csv.
    Sweep {
        /// The sweep file.
        file: PathBuf,
        /// Output folder (default: runs/sweep-NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Run only shard I of N (default: SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT if set).
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Write a ready `sbatch --array` script instead of running.
        #[arg(long)]
        slurm: bool,
        /// With --slurm: runs per array task.
        #[arg(long, default_value_t = 50)]
        runs_per_task: usize,
        /// Check every run and print the run table, without running anything.
        #[arg(long)]
        dry_run: bool,
    },
    /// Join the shard outputs of a sweep into results.csv (in the first folder).
    Merge {
        /// Sweep output folders.
        dirs: Vec<PathBuf>,
    },
    /// Validate a scenario without running it.
    Check {
        /// A scenario file or preset name.
        scenario: String,
        /// Override a scenario key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// List or print the built-in scenarios.
    Scenario {
        #[command(subcommand)]
        action: ScenarioAction,
    },
    /// The field plant's wheel–soil contact (Wong–Reece terramechanics).
    Soil {
        #[command(subcommand)]
        action: SoilAction,
    },
    /// Redraw the figures of a finished run from its files, or draw a sweep's metrics against
    /// its swept keys.
    Plot {
        /// The run's or the sweep's output folder.
        dir: PathBuf,
        /// Also write SVG figures.
        #[arg(long)]
        svg: bool,
    },
}

#[derive(Subcommand, Debug)]
enum SoilAction {
    /// Write the wheel–soil curve of a built-in soil (sinkage, DP/W, T/(W r_s) and the
    /// resistance coefficient against slip 0…0.9) as soil_curve.csv and a figure.
    Curve {
        /// The soil: toyoura-sand, lunar, dry-sand or mars-regolith.
        soil: String,
        /// Wheel radius r, m.
        #[arg(long, default_value_t = 0.09)]
        radius_m: f64,
        /// Wheel width b, m.
        #[arg(long, default_value_t = 0.11)]
        width_m: f64,
        /// Vertical load per wheel W, N.
        #[arg(long, default_value_t = 64.7)]
        load_n: f64,
        /// Lug height h, m (shearing radius r + λ_s h).
        #[arg(long, default_value_t = 0.01)]
        lug_height_m: f64,
        /// Lug effectiveness λ_s.
        #[arg(long, default_value_t = 0.5)]
        lug_ratio: f64,
        /// Gravity, m/s² (the Reece form's ρ g).
        #[arg(long, default_value_t = 9.81)]
        gravity_m_s2: f64,
        /// Slips from 0 to 0.9.
        #[arg(long, default_value_t = 91)]
        points: usize,
        /// Output folder (default: runs/soil-SOIL).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also write an SVG figure.
        #[arg(long)]
        svg: bool,
        /// Replace the output folder if it exists.
        #[arg(long)]
        force: bool,
    },
}

#[derive(Subcommand, Debug)]
enum ScenarioAction {
    /// List the built-in scenarios.
    List,
    /// Print a built-in scenario as TOML that can be copied, edited and run.
    Show {
        /// Preset name.
        name: String,
    },
    /// Rewrite a version-1 scenario file for the current format (the original is kept as
    /// FILE.v1).
    Upgrade {
        /// The scenario file.
        file: PathBuf,
    },
}

/// An error with the exit code it maps to.
#[derive(Debug)]
pub struct Failure {
    /// Process exit code.
    pub code: u8,
    /// The message (printed as `error: …`).
    pub error: anyhow::Error,
}

impl Failure {
    /// Bad input: exit code 2.
    pub fn input(error: impl Into<anyhow::Error>) -> Self {
        Failure {
            code: 2,
            error: error.into(),
        }
    }
    /// Anything else: exit code 1.
    pub fn other(error: impl Into<anyhow::Error>) -> Self {
        Failure {
            code: 1,
            error: error.into(),
        }
    }
}

/// On SIGINT or SIGTERM: remove this process's staging folders (no half-written result is
/// left) and exit with 128 + the signal's number (130, 143). Finished results are never in a
/// staging folder when this runs: a commit and this cleanup exclude each other.
fn handle_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    if let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) {
        std::thread::spawn(move || {
            if let Some(signal) = signals.forever().next() {
                tdadp_output::folder::remove_staging_folders();
                std::process::exit(128 + signal);
            }
        });
    }
}

/// The command line, or the exit for a bad one: clap's error in one line (exit 2), or the
/// help and version texts as clap prints them (exit 0).
fn parse() -> Result<Cli, ExitCode> {
    Cli::try_parse().map_err(|e| {
        use clap::error::ErrorKind;
        if matches!(
            e.kind(),
            ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
        ) {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
        // The message without clap's tip, usage and help lines, joined into one line.
        let text = e.render().to_string();
        let words: Vec<&str> = text
            .lines()
            .map(str::trim)
            .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
            .filter(|l| !l.is_empty() && !l.starts_with("tip:"))
            .collect();
        let line = words.join(" ");
        let line = line.strip_prefix("error: ").unwrap_or(&line);
        tell!(
            "error: {} (see `tdadp --help`)",
            tdadp::config::truncated_to(line, 300)
        );
        ExitCode::from(2)
    })
}

fn main() -> ExitCode {
    handle_signals();
    let cli = match parse() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    let result = match cli.command {
        Command::Run {
            scenario,
            out,
            set,
            seed,
            force,
            svg,
        } => run::run(
            scenario.as_deref().unwrap_or("paper"),
            out,
            &set,
            seed,
            force,
            svg,
        ),
        Command::Check { scenario, set } => run::check(&scenario, &set),
        Command::Bench { repeats } => bench::bench(repeats),
        Command::Results {
            out,
            tunings,
            seeds,
            steps,
        } => results::results(&out, &tunings, seeds, steps),
        Command::Sweep {
            file,
            out,
            jobs,
            shard,
            slurm,
            runs_per_task,
            dry_run,
        } => sweep::sweep(sweep::SweepArgs {
            file: &file,
            out,
            jobs,
            shard: shard.as_deref(),
            slurm,
            runs_per_task,
            dry_run,
        }),
        Command::Merge { dirs } => sweep::merge(&dirs),
        Command::Compare {
            scenario,
            out,
            set,
            seeds,
            tunings,
            retune,
            quick,
            no_corners,
            variants,
            delay_margin,
            observer_baselines,
            steps,
            force,
        } => compare::compare(
            scenario.as_deref().unwrap_or("paper"),
            out,
            &set,
            compare::Settings {
                seeds,
                tunings: match (tunings, retune) {
                    (Some(dir), _) => compare::StoredTunings::Folder(dir),
                    (None, true) => compare::StoredTunings::None,
                    (None, false) => compare::StoredTunings::Shipped,
                },
                quick,
                corners: !no_corners,
                variants,
                delay_margin,
                observer_baselines,
                steps,
            },
            force,
        ),
        Command::Scenario {
            action: ScenarioAction::List,
        } => {
            let presets = tdadp::scenario::presets::PRESETS;
            let width = presets.iter().map(|p| p.name.len()).max().unwrap_or(0);
            for p in presets {
                say!("{:<width$}  {}", p.name, p.summary);
            }
            Ok(0)
        }
        Command::Scenario {
            action: ScenarioAction::Show { name },
        } => match tdadp::scenario::presets::find(&name) {
            Some(p) => {
                say_text!("{}", p.text());
                Ok(0)
            }
            None => Err(Failure::input(load::unknown_preset(&name))),
        },
        Command::Scenario {
            action: ScenarioAction::Upgrade { file },
        } => load::upgrade(&file),
        Command::Plot { dir, svg } => plot::plot(&dir, svg),
        Command::Soil {
            action:
                SoilAction::Curve {
                    soil,
                    radius_m,
                    width_m,
                    load_n,
                    lug_height_m,
                    lug_ratio,
                    gravity_m_s2,
                    points,
                    out,
                    svg,
                    force,
                },
        } => soil::curve(
            &tdadp::plant::terramechanics::CurveSettings {
                soil,
                radius_m,
                width_m,
                load_n,
                lug_height_m,
                lug_ratio,
                gravity_m_s2,
                points,
            },
            out,
            svg,
            force,
        ),
    };
    let failed = STDOUT_FAILED.load(std::sync::atomic::Ordering::SeqCst);
    match result {
        Ok(0) if failed => ExitCode::from(1),
        Ok(code) => ExitCode::from(code),
        Err(f) => {
            let chain: Vec<String> = f.error.chain().map(|e| e.to_string()).collect();
            tell!("error: {}", chain.join(": "));
            ExitCode::from(f.code)
        }
    }
}
