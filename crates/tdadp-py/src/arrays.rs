//! NumPy structured arrays (one named field per column) built from the library's values: the
//! rows of a comparison, of a sweep and of a run's trajectory, for `to_numpy()` (and through
//! it `to_pandas()`), without going through CSV text.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyList;
use tdadp::experiment::RunSummary;
use tdadp::experiment::compare::Comparison as LibComparison;
use tdadp::experiment::sweep::{SweepRow, split_csv};
use tdadp::sim::{Termination, Trajectory};

/// One column's values; its NumPy dtype follows the variant.
pub(crate) enum Column {
    /// float64 (a missing value is NaN).
    Float(Vec<f64>),
    /// int64.
    Int(Vec<i64>),
    /// bool.
    Bool(Vec<bool>),
    /// A unicode string field as wide as the longest value (at least one character).
    Text(Vec<String>),
}

impl Column {
    fn dtype(&self) -> String {
        match self {
            Column::Float(_) => "<f8".into(),
            Column::Int(_) => "<i8".into(),
            Column::Bool(_) => "?".into(),
            Column::Text(v) => {
                let width = v.iter().map(|s| s.chars().count()).max().unwrap_or(0);
                format!("<U{}", width.max(1))
            }
        }
    }
}

/// Named columns of `rows` values each, in order.
pub(crate) struct Columns {
    rows: usize,
    columns: Vec<(String, Column)>,
}

impl Columns {
    fn new(rows: usize) -> Self {
        Columns {
            rows,
            columns: Vec::new(),
        }
    }

    fn push(&mut self, name: impl Into<String>, column: Column) {
        self.columns.push((name.into(), column));
    }

    /// The structured array: `numpy.zeros(rows, dtype=[(name, dtype), …])`, each field then
    /// filled with its column.
    pub(crate) fn into_numpy(self, py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
        let np = py.import("numpy")?;
        let fields = PyList::empty(py);
        for (name, column) in &self.columns {
            fields.append((name.as_str(), column.dtype()))?;
        }
        let dtype = np.call_method1("dtype", (fields,))?;
        let out = np.call_method1("zeros", (self.rows, dtype))?;
        for (name, column) in self.columns {
            let values = match column {
                Column::Float(v) => PyArray1::from_vec(py, v).into_any(),
                Column::Int(v) => PyArray1::from_vec(py, v).into_any(),
                Column::Bool(v) => PyArray1::from_vec(py, v).into_any(),
                Column::Text(v) => PyList::new(py, v)?.into_any(),
            };
            out.set_item(name, values)?;
        }
        Ok(out)
    }
}

/// A missing number as NaN (how a table without nulls holds it).
fn or_nan(x: Option<f64>) -> f64 {
    x.unwrap_or(f64::NAN)
}

/// The trajectory: one float64 field per column of `trajectory.csv`, one row per recorded step.
pub(crate) fn trajectory(t: Option<&Trajectory>) -> Columns {
    let Some(t) = t else {
        return Columns::new(0);
    };
    let mut out = Columns::new(t.len());
    for name in &t.columns {
        out.push(name, Column::Float(t.column(name).unwrap_or_default()));
    }
    out
}

/// The termination as `compare.csv` writes it: `completed` or `diverged at STEP: SIGNAL`.
fn comparison_status(t: &Termination) -> String {
    match t {
        Termination::Completed { .. } => "completed".into(),
        Termination::Diverged { step, signal, .. } => format!("diverged at {step}: {signal}"),
    }
}

/// One row of `compare.csv`: a variant's run at a delay condition and seed.
struct ComparisonRow<'a> {
    variant: &'a str,
    model: String,
    delays: &'a str,
    seed: u64,
    run: &'a RunSummary,
}

/// The rows of `compare.csv` (one per variant, delay condition and seed, in its order) with
/// its columns: `variant`, `model`, `delays` and `termination` strings, `seed` and
/// `schema_version` int64, the per-channel `tail_rms_*`, `tail_max_*`, `rms_*` and
/// `peak_input`, `rms_input` float64 (NaN where the CSV field is empty: a diverged run's tail).
pub(crate) fn comparison(c: &LibComparison) -> Columns {
    let rows: Vec<ComparisonRow<'_>> = c
        .run_rows()
        .map(|(v, delays, run, seed)| ComparisonRow {
            variant: &v.name,
            model: v.knowledge_label(),
            delays,
            seed,
            run,
        })
        .collect();
    let mut out = Columns::new(rows.len());
    let text =
        |f: &dyn Fn(&ComparisonRow<'_>) -> String| Column::Text(rows.iter().map(f).collect());
    out.push("variant", text(&|r| r.variant.to_string()));
    out.push("model", text(&|r| r.model.clone()));
    out.push("delays", text(&|r| r.delays.to_string()));
    // Evaluation seeds are at most 2^63 − 1 (the budget on `seed=`).
    out.push(
        "seed",
        Column::Int(rows.iter().map(|r| r.seed as i64).collect()),
    );
    out.push(
        "termination",
        text(&|r| comparison_status(&r.run.termination)),
    );
    let summaries: Vec<&RunSummary> = rows.iter().map(|r| r.run).collect();
    per_channel(&mut out, &c.channels, &summaries);
    effort(&mut out, &summaries);
    out.push(
        "schema_version",
        Column::Int(vec![tdadp::scenario::SCHEMA_VERSION as i64; rows.len()]),
    );
    out
}

/// `tail_rms_*`, `tail_max_*` and `rms_*` of every channel, as float64 columns.
fn per_channel(out: &mut Columns, channels: &[String], rows: &[&RunSummary]) {
    type Pick = fn(&RunSummary, usize) -> Option<f64>;
    let metrics: [(&str, Pick); 3] = [
        ("tail_rms", |s, i| s.tail_rms.get(i).copied().flatten()),
        ("tail_max", |s, i| s.tail_max.get(i).copied().flatten()),
        ("rms", |s, i| s.rms.get(i).copied()),
    ];
    for (metric, pick) in metrics {
        for (i, ch) in channels.iter().enumerate() {
            let values = rows.iter().map(|s| or_nan(pick(s, i))).collect();
            out.push(format!("{metric}_{ch}"), Column::Float(values));
        }
    }
}

/// `peak_input` and `rms_input`, as float64 columns.
fn effort(out: &mut Columns, rows: &[&RunSummary]) {
    out.push(
        "peak_input",
        Column::Float(rows.iter().map(|s| s.peak_input).collect()),
    );
    out.push(
        "rms_input",
        Column::Float(rows.iter().map(|s| s.rms_input).collect()),
    );
}

/// A swept key's column from its fields as the library wrote them (an integer, a float
/// printed shortest-exact, `true`/`false`, or the value's text): int64 if every field is an
/// integer, float64 if every one is a number, bool if every one is a boolean, else strings.
fn swept(fields: Vec<String>) -> Column {
    if let Some(v) = fields
        .iter()
        .map(|f| f.parse::<i64>().ok())
        .collect::<Option<Vec<_>>>()
    {
        return Column::Int(v);
    }
    if let Some(v) = fields
        .iter()
        .map(|f| f.parse::<f64>().ok())
        .collect::<Option<Vec<_>>>()
    {
        return Column::Float(v);
    }
    if let Some(v) = fields
        .iter()
        .map(|f| f.parse::<bool>().ok())
        .collect::<Option<Vec<_>>>()
    {
        return Column::Bool(v);
    }
    Column::Text(fields)
}

/// The rows of a sweep's `results.csv` with its columns: `run` int64, `controller` string,
/// each swept key typed by its values ([`swept`]), `termination` string, `diverged_step`
/// float64 (NaN for a completed run), `steps_run` int64, the metrics float64 (NaN where
/// empty) and `schema_version` int64.
///
/// The library hands a sweep's rows over as CSV lines only ([`SweepRow::line`]); this reads
/// them back with the library's own splitter, each number parsed exactly (the library prints
/// floats shortest round-trip). A typed row (the run's controller name, swept values and
/// [`RunSummary`]) belongs in the library.
pub(crate) fn sweep(header: &str, swept_keys: usize, rows: &[SweepRow]) -> Columns {
    let names = split_csv(header).unwrap_or_default();
    let lines: Vec<Vec<String>> = rows
        .iter()
        .map(|r| split_csv(&r.line).unwrap_or_default())
        .collect();
    let field = |j: usize| -> Vec<String> {
        lines
            .iter()
            .map(|l| l.get(j).cloned().unwrap_or_default())
            .collect()
    };
    let number = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
    let last = names.len().saturating_sub(1);
    let termination = 2 + swept_keys;
    let mut out = Columns::new(rows.len());
    for (j, name) in names.iter().enumerate() {
        let column = match j {
            0 => Column::Int(rows.iter().map(|r| r.run as i64).collect()),
            j if j < 2 || j == termination => Column::Text(field(j)),
            j if j < termination => swept(field(j)),
            j if j == termination + 2 || j == last => {
                Column::Int(field(j).iter().map(|s| s.parse().unwrap_or(0)).collect())
            }
            j => Column::Float(field(j).iter().map(|s| number(s)).collect()),
        };
        out.push(name, column);
    }
    out
}
