//! The coordinate search over (a, ρ) per channel: the coarse grid extended while the best lies
//! on its edge, the refinement around it, every candidate scored once.

use super::{Bench, Family, Protocol, Score};
use crate::Real;
use crate::experiment::Progress;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::Mutex;

/// The search space (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchSpace {
    /// Exponents of the first coarse grid a = 2^lo … 2^hi.
    pub exponents: (i32, i32),
    /// Hard limits of the extension.
    pub hard_limits: (i32, i32),
    /// ρ values of the coarse grid (1/s).
    pub ratios: Vec<Real>,
    /// Refinement half-width j = −n … n.
    pub refine: i32,
    /// Channels tuned in turn.
    pub passes: Vec<usize>,
}

impl Default for SearchSpace {
    fn default() -> Self {
        SearchSpace {
            exponents: (0, 14),
            hard_limits: (-6, 22),
            ratios: vec![0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0],
            refine: 4,
            passes: vec![0, 1, 0],
        }
    }
}

impl SearchSpace {
    /// A small space for quick looks and tests: a = 2^4 … 2^7, ρ ∈ {0, 30}, no refinement,
    /// each channel once (17 candidates with the start). Not what the tables use.
    pub fn quick() -> Self {
        SearchSpace {
            exponents: (4, 7),
            hard_limits: (4, 7),
            ratios: vec![0.0, 30.0],
            refine: 0,
            passes: vec![0, 1],
        }
    }

    /// The candidates a search scores if no grid is extended and none repeats (for a
    /// progress estimate): the start, then per pass the coarse grid and the refinement.
    pub fn planned_candidates(&self) -> usize {
        let coarse = (self.exponents.1 - self.exponents.0 + 1).max(0) as usize * self.ratios.len();
        let refine = if self.refine > 0 {
            (2 * self.refine as usize + 1).pow(2)
        } else {
            0
        };
        1 + self.passes.len() * (coarse + refine)
    }
}

/// The result of a tuning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tuned {
    /// The variant's name (`pid`, `pid-preview`, `smith-pi`, `lqi`).
    pub name: String,
    /// The scenario it was tuned on (for the reader; not part of the fingerprint).
    pub scenario: String,
    /// [`Bench::fingerprint`] of the tuning (a record is reused only where it matches).
    pub fingerprint: String,
    /// The family tuned.
    pub family: Family,
    /// a per channel.
    pub a: [Real; 2],
    /// ρ per channel.
    pub rho: [Real; 2],
    /// Its score.
    pub score: Score,
    /// The conditions of the objective.
    pub conditions: Vec<String>,
    /// The tuning seeds.
    pub seeds: Vec<u64>,
    /// The protocol.
    pub protocol: Protocol,
    /// Candidates scored (distinct).
    pub candidates: usize,
    /// Simulation runs executed.
    pub runs: usize,
    /// Whether a channel's coarse search ended at a hard limit.
    pub at_search_limit: [bool; 2],
}

impl Tuned {
    /// The two tuned parameters per channel, in words (`Kp = [76.1, 64.0] 1/s, Ki = …`).
    pub fn gains_text(&self) -> String {
        self.family.parameters_text(self.a, self.rho)
    }
}

fn key(a: [Real; 2], rho: [Real; 2]) -> [u64; 4] {
    [
        a[0].to_bits(),
        a[1].to_bits(),
        rho[0].to_bits(),
        rho[1].to_bits(),
    ]
}

/// Scores the candidates in parallel, reusing scores already known; returns the index of the
/// best (first on ties) and its score.
fn best_of(
    bench: &Bench,
    family: &Family,
    cands: &[([Real; 2], [Real; 2])],
    memo: &Mutex<HashMap<[u64; 4], Score>>,
    progress: &dyn Progress,
) -> (usize, Score) {
    let todo: Vec<([Real; 2], [Real; 2])> = {
        let m = memo.lock().unwrap_or_else(|e| e.into_inner());
        let mut seen = std::collections::HashSet::new();
        cands
            .iter()
            .filter(|(a, r)| !m.contains_key(&key(*a, *r)) && seen.insert(key(*a, *r)))
            .copied()
            .collect()
    };
    progress.start((todo.len() * bench.runs_per_score()) as u64);
    let scores: Vec<Score> = todo
        .par_iter()
        .map(|(a, r)| {
            let s = bench.score(family, *a, *r);
            progress.advance(s.runs as u64);
            s
        })
        .collect();
    let mut m = memo.lock().unwrap_or_else(|e| e.into_inner());
    for ((a, r), s) in todo.iter().zip(scores) {
        m.insert(key(*a, *r), s);
    }
    let mut best = (0, m[&key(cands[0].0, cands[0].1)].clone());
    for (i, c) in cands.iter().enumerate().skip(1) {
        let s = &m[&key(c.0, c.1)];
        if s.objective < best.1.objective {
            best = (i, s.clone());
        }
    }
    best
}

/// The grid of one coarse pass over channel `ch`.
fn coarse_grid(
    space: &SearchSpace,
    (a, rho): ([Real; 2], [Real; 2]),
    ch: usize,
    (lo, hi): (i32, i32),
) -> Vec<([Real; 2], [Real; 2])> {
    let mut cands = Vec::new();
    for e in lo..=hi {
        for r in &space.ratios {
            let (mut a2, mut r2) = (a, rho);
            a2[ch] = 2f64.powi(e);
            r2[ch] = *r;
            cands.push((a2, r2));
        }
    }
    cands
}

/// The refinement grid around the incumbent on channel `ch`.
fn refined_grid(
    space: &SearchSpace,
    (a, rho): ([Real; 2], [Real; 2]),
    ch: usize,
) -> Vec<([Real; 2], [Real; 2])> {
    let (a0, r0) = (a[ch], rho[ch]);
    let mut cands = Vec::new();
    for i in -space.refine..=space.refine {
        for j in -space.refine..=space.refine {
            let (mut a2, mut r2) = (a, rho);
            a2[ch] = a0 * 2f64.powf(i as Real / 4.0);
            r2[ch] = if r0 > 0.0 {
                r0 * 3f64.powf(j as Real / 4.0)
            } else {
                j.max(0) as Real * 0.25
            };
            cands.push((a2, r2));
        }
    }
    cands
}

/// Tunes `family` (called `name`) on `bench` from the start point (a, ρ) by the search of
/// the module docs.
pub fn tune(
    bench: &Bench,
    name: &str,
    family: &Family,
    start: ([Real; 2], [Real; 2]),
    space: &SearchSpace,
    progress: &dyn Progress,
) -> Tuned {
    let memo = Mutex::new(HashMap::new());
    let mut point = start;
    let (_, mut incumbent) = best_of(bench, family, &[point], &memo, progress);
    let mut limit = [false; 2];
    for &ch in &space.passes {
        let (mut lo, mut hi) = space.exponents;
        loop {
            let cands = coarse_grid(space, point, ch, (lo, hi));
            let (i, s) = best_of(bench, family, &cands, &memo, progress);
            if s.objective < incumbent.objective {
                point = cands[i];
                incumbent = s;
            }
            let e = cands[i].0[ch].log2().round() as i32;
            if e == lo && lo > space.hard_limits.0 {
                lo = (lo - 4).max(space.hard_limits.0);
            } else if e == hi && hi < space.hard_limits.1 {
                hi = (hi + 4).min(space.hard_limits.1);
            } else {
                limit[ch] = e == space.hard_limits.0 || e == space.hard_limits.1;
                break;
            }
        }
        if space.refine > 0 {
            let cands = refined_grid(space, point, ch);
            let (i, s) = best_of(bench, family, &cands, &memo, progress);
            if s.objective < incumbent.objective {
                point = cands[i];
                incumbent = s;
            }
        }
    }
    let memo = memo.into_inner().unwrap_or_else(|e| e.into_inner());
    Tuned {
        name: name.into(),
        scenario: bench.base.name.clone(),
        fingerprint: bench.fingerprint(family, start, space),
        family: family.clone(),
        a: point.0,
        rho: point.1,
        runs: memo.values().map(|s| s.runs).sum(),
        candidates: memo.len(),
        score: incumbent,
        conditions: bench.conditions().iter().map(|c| c.label.clone()).collect(),
        seeds: bench.base.tuning.seeds.clone(),
        protocol: bench.protocol.clone(),
        at_search_limit: limit,
    }
}
