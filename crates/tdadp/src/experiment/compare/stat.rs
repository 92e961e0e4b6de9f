//! A metric over seeds: mean, sample standard deviation and the Student-t 95 % interval of its
//! finite values.

use crate::Real;
use serde::Serialize;

/// Mean, sample standard deviation and 95 % confidence interval of the finite values, and how
/// many there were.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Mean (None if no value was finite).
    pub mean: Option<Real>,
    /// Sample standard deviation (0 for one value).
    pub std: Option<Real>,
    /// Half-width of the 95 % confidence interval of the mean, t_{0.975, n−1} · std / √n
    /// (Student's t; None for fewer than two values).
    pub ci95: Option<Real>,
    /// How many finite values.
    pub n: usize,
}

/// t_{0.975, df}: the two-sided 95 % quantile of Student's t with `df` degrees of freedom
/// (tabulated to df = 30, the Cornish–Fisher expansion beyond, within 1e-3 there).
pub fn student_t95(df: usize) -> Real {
    const TABLE: [Real; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => Real::INFINITY,
        1..=30 => TABLE[df - 1],
        _ => {
            let (z, n): (Real, Real) = (1.959_964, df as Real);
            z + (z.powi(3) + z) / (4.0 * n)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * n * n)
        }
    }
}

impl Stat {
    /// Of the values given (diverged runs give None and are left out).
    pub fn of(values: impl Iterator<Item = Option<Real>>) -> Self {
        let finite: Vec<Real> = values.flatten().filter(|x| x.is_finite()).collect();
        if finite.is_empty() {
            return Stat {
                mean: None,
                std: None,
                ci95: None,
                n: 0,
            };
        }
        let n = finite.len() as Real;
        let mean = finite.iter().sum::<Real>() / n;
        let std = if finite.len() > 1 {
            (finite.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        let ci95 = (finite.len() > 1).then(|| student_t95(finite.len() - 1) * std / n.sqrt());
        Stat {
            mean: Some(mean),
            std: Some(std),
            ci95,
            n: finite.len(),
        }
    }

    /// The 95 % interval [mean − ci, mean + ci] (a point for one value).
    pub fn interval(&self) -> Option<(Real, Real)> {
        let m = self.mean?;
        let h = self.ci95.unwrap_or(0.0);
        Some((m - h, m + h))
    }

    /// As the table prints it: `mean ± ci95` over several seeds, the value alone for one run,
    /// `–` if none.
    pub fn text(&self) -> String {
        match (self.mean, self.ci95) {
            (Some(m), Some(h)) => format!("{m:.2e} ± {h:.1e}"),
            (Some(m), None) => format!("{m:.2e}"),
            _ => "–".into(),
        }
    }
}
