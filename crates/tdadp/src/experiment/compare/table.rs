//! The comparison as a reader meets it: the table, a ranking per channel with the ratio to
//! the best, and a one-line verdict.

use super::{Comparison, VariantResult};
use crate::Real;
use serde::Serialize;
use std::fmt::Write as _;

/// One place of a ranking.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ranked {
    /// The variant.
    pub name: String,
    /// Its mean tail RMS over the seeds (None: a seed diverged).
    pub value: Option<Real>,
    /// `value` / the best value (None where `value` is).
    pub ratio: Option<Real>,
}

/// `omega` → `ω` for table headers.
fn pretty(channel: &str) -> String {
    match channel {
        "omega" => "ω".into(),
        other => other.into(),
    }
}

/// A ratio to the best: two decimals, in powers of ten from 100 on.
fn ratio_text(x: Real) -> String {
    if x < 100.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.1e}")
    }
}

fn sci(x: Real) -> String {
    if x.is_finite() {
        format!("{x:.2e}")
    } else {
        "diverged".into()
    }
}

impl Comparison {
    /// The variants ranked by their mean tail RMS of channel `c` (best first; variants with
    /// a diverged seed last, in catalogue order).
    pub fn ranking(&self, c: usize) -> Vec<Ranked> {
        let mut order: Vec<(usize, Option<Real>)> = self
            .variants
            .iter()
            .enumerate()
            .map(|(i, v)| (i, v.mean_tail_rms(c)))
            .collect();
        // Stable: equal values keep catalogue order.
        order.sort_by(|a, b| match (a.1, b.1) {
            (Some(x), Some(y)) => x.total_cmp(&y),
            (Some(_), None) => std::cmp::Ordering::Less,
            (None, Some(_)) => std::cmp::Ordering::Greater,
            (None, None) => std::cmp::Ordering::Equal,
        });
        let best = order.first().and_then(|o| o.1);
        order
            .into_iter()
            .map(|(i, value)| Ranked {
                name: self.variants[i].name.clone(),
                value,
                ratio: value.zip(best).map(|(v, b)| v / b),
            })
            .collect()
    }

    /// Who wins each channel and by how much, and which variants diverged, in one line.
    pub fn verdict(&self) -> String {
        let mut parts = Vec::new();
        for (c, (ch, unit)) in self.channels.iter().zip(&self.units).enumerate() {
            let r = self.ranking(c);
            let text = match (r.first(), r.get(1)) {
                (
                    Some(Ranked {
                        name,
                        value: Some(v),
                        ..
                    }),
                    Some(second),
                ) => match second.ratio {
                    Some(ratio) => format!(
                        "e_{}: `{name}` wins ({} {unit}), {ratio:.2}× ahead of `{}`",
                        pretty(ch),
                        sci(*v),
                        second.name
                    ),
                    None => format!(
                        "e_{}: `{name}` wins ({} {unit}); every other variant diverged",
                        pretty(ch),
                        sci(*v)
                    ),
                },
                (
                    Some(Ranked {
                        name,
                        value: Some(v),
                        ..
                    }),
                    None,
                ) => {
                    format!("e_{}: `{name}` alone ({} {unit})", pretty(ch), sci(*v))
                }
                _ => format!("e_{}: every variant diverged", pretty(ch)),
            };
            parts.push(text);
        }
        let seeds = self.seeds.len();
        let diverged: Vec<String> = self
            .variants
            .iter()
            .filter(|v| v.diverged() > 0)
            .map(|v| format!("`{}` ({}/{seeds} seeds)", v.name, v.diverged()))
            .collect();
        parts.push(if diverged.is_empty() {
            "no variant diverged".into()
        } else {
            format!("diverged: {}", diverged.join(", "))
        });
        let at_corners: Vec<String> = self
            .variants
            .iter()
            .filter(|v| v.diverged() == 0 && v.corner_runs.iter().flatten().any(|r| r.diverged()))
            .map(|v| format!("`{}`", v.name))
            .collect();
        if !at_corners.is_empty() {
            parts.push(format!(
                "diverged only at a declared corner: {}",
                at_corners.join(", ")
            ));
        }
        parts.join("; ") + "."
    }

    fn header_cells(&self) -> Vec<String> {
        let mut head = vec!["variant".to_string(), "learning".into(), "model".into()];
        for (c, u) in self.channels.iter().zip(&self.units) {
            head.push(format!("tail RMS e_{} ({u})", pretty(c)));
        }
        if !self.corners.is_empty() {
            for c in &self.channels {
                head.push(format!("worst corner e_{}", pretty(c)));
            }
        }
        for c in &self.channels {
            head.push(format!("tail max e_{}", pretty(c)));
        }
        head.push(format!("peak τ ({})", self.input_unit));
        head.push(format!("RMS τ ({})", self.input_unit));
        head.push("diverged".into());
        head
    }

    fn row_cells(&self, v: &VariantResult) -> Vec<String> {
        let seeds = self.seeds.len();
        let n = self.channels.len();
        let mut cells = vec![
            v.name.clone(),
            v.learning.clone(),
            v.knowledge.label().into(),
        ];
        cells.extend((0..n).map(|c| v.tail_rms(c).text(seeds)));
        if !self.corners.is_empty() {
            cells.extend((0..n).map(|c| v.worst_corner(c).map_or("–".into(), sci)));
        }
        cells.extend((0..n).map(|c| v.tail_max(c).text(seeds)));
        cells.push(v.peak_input().text(seeds));
        cells.push(v.rms_input().text(seeds));
        cells.push(format!("{}/{seeds}", v.diverged()));
        cells
    }

    /// The table as markdown (what `tdadp compare` prints and writes to `compare.md`): the
    /// set-up, the verdict, the table, the ranking, the tuned baselines and the skipped.
    pub fn markdown(&self) -> String {
        let range = |s: &[u64]| match (s.first(), s.last()) {
            (Some(a), Some(b)) if a == b => format!("{a}"),
            (Some(a), Some(b)) => format!("{a}..{b}"),
            _ => "none".into(),
        };
        let mut md = format!(
            "Comparison on `{}` ({} steps); evaluation seeds {}; tail = last 25 % of the run.",
            self.scenario,
            self.steps,
            range(&self.seeds)
        );
        if !self.tuning.is_empty() {
            let _ = write!(
                md,
                " Baselines tuned on seeds {} over the declared delays {}.",
                range(&self.tuning_seeds),
                self.declared
            );
        }
        if !self.corners.is_empty() {
            let _ = write!(
                md,
                " Worst corner: the largest tail RMS (mean over the seeds) at the constant delays {}.",
                self.corners.join("; ")
            );
        }
        let _ = write!(md, "\n\n**Verdict.** {}\n\n", self.verdict());
        let head = self.header_cells();
        let _ = writeln!(
            md,
            "| {} |\n|{}",
            head.join(" | "),
            "---|".repeat(head.len())
        );
        for v in &self.variants {
            let _ = writeln!(md, "| {} |", self.row_cells(v).join(" | "));
        }
        md.push_str(&self.ranking_markdown());
        if !self.tuning.is_empty() {
            md.push_str("\nTuned baselines (the protocol of docs/method.md §8):\n\n");
            for r in &self.tuning {
                let t = &r.tuned;
                let _ = writeln!(
                    md,
                    "- `{}`: {}; J = {:.3e}, worst condition W = [{:.3e}, {:.3e}]; {} candidates, {} runs ({}).",
                    t.name,
                    t.gains_text(),
                    t.score.objective,
                    t.score.worst[0],
                    t.score.worst[1],
                    t.candidates,
                    t.runs,
                    if r.reused {
                        "a stored tuning"
                    } else {
                        "tuned now"
                    }
                );
            }
        }
        for s in &self.skipped {
            let _ = write!(md, "\nSkipped `{}`: {}.\n", s.name, s.reason);
        }
        md
    }

    fn ranking_markdown(&self) -> String {
        let n = self.channels.len();
        let rankings: Vec<Vec<Ranked>> = (0..n).map(|c| self.ranking(c)).collect();
        let mut md =
            String::from("\nRanking by mean tail RMS (× = ratio to the best):\n\n| rank |");
        for ch in &self.channels {
            let _ = write!(md, " e_{} | × |", pretty(ch));
        }
        let _ = writeln!(md, "\n|---|{}", "---|---|".repeat(n));
        for place in 0..self.variants.len() {
            let _ = write!(md, "| {} |", place + 1);
            for r in &rankings {
                let p = &r[place];
                let _ = write!(
                    md,
                    " {} {} | {} |",
                    p.name,
                    p.value.map_or("diverged".into(), sci),
                    p.ratio.map_or("–".into(), ratio_text)
                );
            }
            md.push('\n');
        }
        md
    }
}
