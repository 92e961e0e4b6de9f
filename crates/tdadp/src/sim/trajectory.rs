//! A recorded trajectory: named columns, one row per recorded step.

use super::RunLayout;
use crate::Real;

/// Rows of a run in memory, row-major, with column names.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Column names.
    pub columns: Vec<String>,
    /// Row-major data, `columns.len()` values per row.
    pub data: Vec<Real>,
}

impl Trajectory {
    /// The column layout of a run: `step, t_s`, the states, the desired states (`*_d`), the
    /// errors (`e_*` = ξ − ξ_d, eq. (44)), the measured states (`*_meas`, only when the sensor
    /// is noisy), commanded and applied inputs, the pose of actual and desired motion (with
    /// `pose`), the true delays, the plant's signals and the controller's diagnostics.
    pub fn columns(layout: &RunLayout, pose: bool) -> Vec<String> {
        let states = &layout.state_names;
        let mut c: Vec<String> = vec!["step".into(), "t_s".into()];
        c.extend(states.iter().cloned());
        c.extend(states.iter().map(|s| format!("{s}_d")));
        c.extend(states.iter().map(|s| format!("e_{s}")));
        if layout.noisy_measurements {
            c.extend(states.iter().map(|s| format!("{s}_meas")));
        }
        c.extend(layout.input_names.iter().map(|s| format!("{s}_cmd")));
        c.extend(layout.input_names.iter().map(|s| format!("{s}_applied")));
        if pose {
            for s in [
                "x_m",
                "y_m",
                "heading_rad",
                "x_d_m",
                "y_d_m",
                "heading_d_rad",
            ] {
                c.push(s.into());
            }
        }
        c.push("state_delay".into());
        c.push("input_delay".into());
        c.extend(layout.signal_names.iter().cloned());
        c.extend(layout.diagnostic_names.iter().cloned());
        c
    }

    /// An empty trajectory with room for `rows` rows.
    pub fn with_capacity(columns: Vec<String>, rows: usize) -> Self {
        let n = columns.len();
        Trajectory {
            columns,
            data: Vec::with_capacity(rows * n),
        }
    }

    /// Appends one row (its length must equal the number of columns).
    pub fn push_row(&mut self, row: &[Real]) {
        debug_assert_eq!(row.len(), self.columns.len());
        self.data.extend_from_slice(row);
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        if self.columns.is_empty() {
            0
        } else {
            self.data.len() / self.columns.len()
        }
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Index of a column by name.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// A column's values by name.
    pub fn column(&self, name: &str) -> Option<Vec<Real>> {
        let j = self.column_index(name)?;
        let n = self.columns.len();
        Some(self.data.chunks_exact(n).map(|row| row[j]).collect())
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[Real] {
        let n = self.columns.len();
        &self.data[i * n..(i + 1) * n]
    }
}
