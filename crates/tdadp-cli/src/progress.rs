//! Progress bars on stderr (only when it is a terminal, and only for work that takes longer
//! than a second), fed by the library's [`Progress`] reports.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tdadp::experiment::Progress;

/// A bar that appears after a second of work.
pub struct Bar {
    label: String,
    unit: &'static str,
    start: Instant,
    total: AtomicU64,
    done: AtomicU64,
    bar: Mutex<Option<ProgressBar>>,
    terminal: bool,
}

impl Bar {
    /// A bar labelled `label` counting `unit` (`steps`, `runs`).
    pub fn new(label: impl Into<String>, unit: &'static str) -> Self {
        Bar {
            label: label.into(),
            unit,
            start: Instant::now(),
            total: AtomicU64::new(0),
            done: AtomicU64::new(0),
            bar: Mutex::new(None),
            terminal: std::io::stderr().is_terminal(),
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(b) = self.bar.lock().unwrap_or_else(|e| e.into_inner()).take() {
            b.finish_and_clear();
        }
    }
}

impl Progress for Bar {
    fn start(&self, total: u64) {
        self.total.fetch_add(total, Ordering::Relaxed);
    }

    fn advance(&self, n: u64) {
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        if !self.terminal {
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
