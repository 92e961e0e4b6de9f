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
    /// The 95 % confidence interval of the mean over the seeds (a point for one run).
    pub interval: Option<(Real, Real)>,
}

/// The outcome of one channel: a winner whose interval is clear of every other's, or a tie.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Verdict {
    /// The best's 95 % interval lies below every other variant's.
    Winner {
        /// The winner.
        name: String,
        /// Its mean.
        value: Real,
        /// The runner-up and the ratio of its mean to the winner's.
        second: Option<(String, Real)>,
    },
    /// The best's interval overlaps the runner-up's.
    Tie {
        /// The variants whose intervals overlap the best's, best first, with their means.
        names: Vec<(String, Real)>,
    },
    /// Every variant diverged.
    None,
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
                interval: value.and(self.variants[i].tail_rms(c).interval()),
            })
            .collect()
    }

    /// Channel `c`'s outcome: the best names a winner only when its 95 % interval over the
    /// seeds does not overlap the runner-up's (nor any other's); otherwise a tie of the
    /// variants whose intervals overlap the best's.
    pub fn channel_verdict(&self, c: usize) -> Verdict {
        let r = self.ranking(c);
        let Some((best, value, (_, hi))) = r.first().and_then(|b| Some((b, b.value?, b.interval?)))
        else {
            return Verdict::None;
        };
        let overlapping: Vec<(String, Real)> = r[1..]
            .iter()
            .filter_map(|o| Some((o, o.value?, o.interval?)))
            .filter(|(_, _, (lo, _))| *lo <= hi)
            .map(|(o, v, _)| (o.name.clone(), v))
            .collect();
        if overlapping.is_empty() {
            Verdict::Winner {
                name: best.name.clone(),
                value,
                second: r.get(1).and_then(|s| Some((s.name.clone(), s.ratio?))),
            }
        } else {
            let mut names = vec![(best.name.clone(), value)];
            names.extend(overlapping);
            Verdict::Tie { names }
        }
    }

    /// Who wins each channel and by how much, and which variants diverged, in one line.
    pub fn verdict(&self) -> String {
        let mut parts = Vec::new();
        for (c, (ch, unit)) in self.channels.iter().zip(&self.units).enumerate() {
            let text = match self.channel_verdict(c) {
                Verdict::Winner {
                    name,
                    value,
                    second: Some((second, ratio)),
                } => format!(
                    "e_{}: `{name}` wins ({} {unit}), {ratio:.2}× ahead of `{second}`",
                    pretty(ch),
                    sci(value)
                ),
                Verdict::Winner { name, value, .. } => {
                    format!("e_{}: `{name}` alone ({} {unit})", pretty(ch), sci(value))
                }
                Verdict::Tie { names } => format!(
                    "e_{}: tie (95 % intervals overlap) between {}",
                    pretty(ch),
                    names
                        .iter()
                        .map(|(n, v)| format!("`{n}` ({})", sci(*v)))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                Verdict::None => format!("e_{}: every variant diverged", pretty(ch)),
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
        if !self.corners.is_empty() || self.outside_declared {
            for c in &self.channels {
                head.push(format!("worst declared e_{}", pretty(c)));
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
        let mut cells = vec![v.name.clone(), v.learning.clone(), v.knowledge_label()];
        cells.extend((0..n).map(|c| v.tail_rms(c).text()));
        if self.outside_declared {
            cells.extend((0..n).map(|_| "true delays outside the declared set".to_string()));
        } else if !self.corners.is_empty() {
            cells.extend((0..n).map(|c| v.worst_declared(c).map_or("–".into(), sci)));
        }
        cells.extend((0..n).map(|c| v.tail_max(c).text()));
        cells.push(v.peak_input().text());
        cells.push(v.rms_input().text());
        let runs = v.runs.len();
        cells.push(if runs < seeds {
            format!("{}/{runs} (seed-independent: one run)", v.diverged())
        } else {
            format!("{}/{runs}", v.diverged())
        });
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
        let _ = write!(
            md,
            " Cells: mean ± 95 % confidence interval over the seeds (Student's t); a run that does not depend on the seed (bit-identical on two seeds) is one run."
        );
        if self.outside_declared {
            md.push_str(" The true delays lie outside the declared set: no worst declared condition is given for it.");
        } else if !self.corners.is_empty() {
            let _ = write!(
                md,
                " Worst declared: the largest tail RMS (mean over the seeds) over the scenario's own delays and the declared conditions {}.",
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
        md.push_str(&self.margin_markdown());
        md
    }

    /// The delay-margin tables (empty without curves): per delay, the tail RMS of every
    /// channel at each offset, `*` where every channel stays within 2× of the variant's own
    /// tail at δ = 0.
    pub fn margin_markdown(&self) -> String {
        let Some(m) = &self.delay_margin else {
            return String::new();
        };
        let mut md = format!(
            "\n### Delay margin\n\nTail RMS ({}) at constant delays δ samples from the estimates T̂1 = {}, T̂2 = {} (the other delay at its estimate); `*`: within 2× of the variant's own tail at δ = 0 in every channel.\n",
            self.channels
                .iter()
                .map(|c| format!("e_{}", pretty(c)))
                .collect::<Vec<_>>()
                .join(" / "),
            m.estimates.0,
            m.estimates.1
        );
        for (which, offsets, curves) in [
            ("T2 − T̂2", &m.input_offsets, &m.input),
            ("T1 − T̂1", &m.state_offsets, &m.state),
        ] {
            let _ = write!(md, "\n| variant \\ {which} |");
            for d in offsets.iter() {
                let _ = write!(md, " {d:+} |");
            }
            let _ = writeln!(md, "\n|---|{}", "---|".repeat(offsets.len()));
            for curve in curves.iter() {
                let within = curve.within(offsets);
                let _ = write!(md, "| {} |", curve.name);
                for (row, ok) in curve.tail_rms.iter().zip(within) {
                    let cells: Vec<String> = row
                        .iter()
                        .map(|x| x.map_or("diverged".into(), sci))
                        .collect();
                    let _ = write!(md, " {}{} |", cells.join(" / "), if ok { " *" } else { "" });
                }
                md.push('\n');
            }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ModelKnowledge;
    use crate::experiment::RunSummary;
    use crate::sim::Termination;

    fn summary(v: Real) -> RunSummary {
        RunSummary {
            termination: Termination::Completed { steps: 10 },
            channels: vec!["v".into()],
            tail_rms: vec![Some(v)],
            tail_max: vec![Some(v)],
            rms: vec![v],
            iae: vec![v],
            peak_input: 1.0,
            rms_input: 1.0,
        }
    }

    fn variant(name: &str, tails: &[Real]) -> VariantResult {
        VariantResult {
            name: name.into(),
            family: "baseline".into(),
            learning: "–".into(),
            knowledge: ModelKnowledge::Nominal,
            lug_model: None,
            runs: tails.iter().map(|&v| summary(v)).collect(),
            corner_runs: Vec::new(),
            recorded: Vec::new(),
        }
    }

    fn comparison(variants: Vec<VariantResult>) -> Comparison {
        Comparison {
            scenario: "s".into(),
            steps: 10,
            seeds: vec![1, 2, 3],
            tuning_seeds: Vec::new(),
            declared: String::new(),
            corners: Vec::new(),
            outside_declared: false,
            channels: vec!["v".into()],
            units: vec!["m/s".into()],
            input_unit: "N·m".into(),
            variants,
            skipped: Vec::new(),
            tuning: Vec::new(),
            delay_margin: None,
        }
    }

    #[test]
    fn the_interval_is_students_t() {
        // [1, 2, 3]: mean 2, s = 1, t_{0.975, 2} = 4.303: half-width 4.303 / √3.
        let s = super::super::Stat::of([1.0, 2.0, 3.0].into_iter().map(Some));
        assert_eq!(s.n, 3);
        assert!((s.ci95.unwrap() - 4.303 / 3f64.sqrt()).abs() < 1e-12);
        // One value: no interval, the value alone.
        let one = super::super::Stat::of([5.0].into_iter().map(Some));
        assert_eq!((one.ci95, one.text()), (None, "5.00e0".to_string()));
        // Beyond the table the expansion continues it: t_{0.975, 30} = 2.042, t_∞ = 1.960.
        let t = super::super::student_t95;
        assert!((t(31) - 2.040).abs() < 2e-3 && t(31) < t(30));
        assert!((t(100_000) - 1.960).abs() < 1e-3);
    }

    #[test]
    fn a_winner_only_where_the_intervals_do_not_overlap() {
        // a: 1.0 ± 0.25; b: 1.5 ± 0.25 (t 4.303 · 0.1 / √3 each): clear of each other.
        let clear = comparison(vec![
            variant("b", &[1.4, 1.5, 1.6]),
            variant("a", &[0.9, 1.0, 1.1]),
        ]);
        match clear.channel_verdict(0) {
            Verdict::Winner { name, second, .. } => {
                assert_eq!(name, "a");
                assert_eq!(second.unwrap().0, "b");
            }
            other => panic!("{other:?}"),
        }
        assert!(clear.verdict().contains("`a` wins"), "{}", clear.verdict());
        // b: 1.2 ± 0.25 overlaps a's interval: a tie, however far apart the means.
        let close = comparison(vec![
            variant("a", &[0.9, 1.0, 1.1]),
            variant("b", &[1.1, 1.2, 1.3]),
            variant("c", &[5.0, 5.0, 5.0]),
        ]);
        match close.channel_verdict(0) {
            Verdict::Tie { names } => {
                let who: Vec<&str> = names.iter().map(|n| n.0.as_str()).collect();
                assert_eq!(who, ["a", "b"]);
            }
            other => panic!("{other:?}"),
        }
        assert!(close.verdict().contains("tie"), "{}", close.verdict());
    }
}
