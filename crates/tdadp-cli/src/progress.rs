//! Progress on stderr, fed by the library's [`Progress`] reports: a bar when stderr is a
//! terminal (for work that takes longer than a second); otherwise (a pipe, a log file, a batch
//! job) one plain line every [`LINE_INTERVAL`] of work, so that long work is never silent.
//! Neither touches stdout, whose bytes stay the same whatever the timing.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tdadp::experiment::Progress;

/// How often a progress line is written when stderr is not a terminal (the environment
/// variable `TDADP_PROGRESS_INTERVAL_MS` sets another interval, in milliseconds).
pub const LINE_INTERVAL: Duration = Duration::from_secs(10);

/// The interval of progress lines: [`LINE_INTERVAL`] unless `TDADP_PROGRESS_INTERVAL_MS` says.
fn line_interval() -> Duration {
    std::env::var("TDADP_PROGRESS_INTERVAL_MS")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .map_or(LINE_INTERVAL, Duration::from_millis)
}

/// `1 min 05 s`, `42 s`: a duration for a progress line.
fn clock(d: Duration) -> String {
    let s = d.as_secs();
    if s >= 60 {
        format!("{} min {:02} s", s / 60, s % 60)
    } else {
        format!("{s} s")
    }
}

/// A bar that appears after a second of work.
pub struct Bar {
    label: String,
    unit: &'static str,
    start: Instant,
    total: AtomicU64,
    done: AtomicU64,
    bar: Mutex<Option<ProgressBar>>,
    terminal: bool,
    /// Without a terminal: the interval of progress lines, and the elapsed milliseconds at
    /// which the next one is due.
    interval: Duration,
    next_line_ms: AtomicU64,
}

impl Bar {
    /// A bar labelled `label` counting `unit` (`steps`, `runs`).
    pub fn new(label: impl Into<String>, unit: &'static str) -> Self {
        let interval = line_interval();
        Bar {
            label: label.into(),
            unit,
            start: Instant::now(),
            total: AtomicU64::new(0),
            done: AtomicU64::new(0),
            bar: Mutex::new(None),
            terminal: std::io::stderr().is_terminal(),
            interval,
            next_line_ms: AtomicU64::new(interval.as_millis() as u64),
        }
    }

    /// Removes the bar; without a terminal, a last line for work that wrote progress lines.
    pub fn finish(&self) {
        if let Some(b) = self.bar.lock().unwrap_or_else(|e| e.into_inner()).take() {
            b.finish_and_clear();
        }
        if !self.terminal && self.start.elapsed() >= self.interval {
            let done = self.done.load(Ordering::Relaxed);
            tell!(
                "{}: {done} {} done in {}",
                self.label,
                self.unit,
                clock(self.start.elapsed())
            );
        }
    }

    /// Without a terminal: a line saying how far the work is, when one is due (one thread
    /// wins the due line; the others skip it).
    fn line(&self, done: u64) {
        let now = self.start.elapsed();
        let now_ms = now.as_millis() as u64;
        let due = self.next_line_ms.load(Ordering::Relaxed);
        if now_ms < due {
            return;
        }
        let next = now_ms + self.interval.as_millis().max(1) as u64;
        if self
            .next_line_ms
            .compare_exchange(due, next, Ordering::Relaxed, Ordering::Relaxed)
            .is_err()
        {
            return;
        }
        let total = self.total.load(Ordering::Relaxed);
        if total == 0 {
            tell!("{}: {done} {}, {}", self.label, self.unit, clock(now));
            return;
        }
        let fraction = done as f64 / total as f64;
        let eta = if fraction > 0.0 {
            format!(
                ", about {} left",
                clock(now.mul_f64((1.0 - fraction).max(0.0) / fraction))
            )
        } else {
            String::new()
        };
        tell!(
            "{}: {done}/{total} {} ({:.0} %), {}{eta}",
            self.label,
            self.unit,
            100.0 * fraction,
            clock(now)
        );
    }
}

impl Progress for Bar {
    fn start(&self, total: u64) {
        self.total.fetch_add(total, Ordering::Relaxed);
    }

    fn advance(&self, n: u64) {
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        if !self.terminal {
            self.line(done);
            return;
        }
        let mut bar = self.bar.lock().unwrap_or_else(|e| e.into_inner());
        if bar.is_none() && self.start.elapsed() > Duration::from_secs(1) {
            let b = ProgressBar::new(self.total.load(Ordering::Relaxed));
            b.set_style(
                ProgressStyle::with_template(&format!(
                    "{{prefix}} [{{bar:40}}] {{pos}}/{{len}} {}, {{per_sec}}, ETA {{eta}}",
                    self.unit
                ))
                .expect("a valid template")
                .progress_chars("=> "),
            );
            b.set_prefix(self.label.clone());
            *bar = Some(b);
        }
        if let Some(b) = bar.as_ref() {
            b.set_length(self.total.load(Ordering::Relaxed));
            b.set_position(done);
        }
    }
}
