//! Progress of a run on stderr: a bar on a terminal; without one (a batch job, a pipe, a log
//! file) a line every [`LINE_PERCENT`] % of the run or every [`LINE_SECONDS`] s, whichever
//! comes first, so that a log shows a run is alive and when it will end.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

/// Percent of the run between two progress lines without a terminal.
pub const LINE_PERCENT: u64 = 5;
/// Longest gap between two progress lines without a terminal (a slow run still says it is
/// alive, and a fast one does not fill the log: lines come at most every [`MIN_LINE_SECONDS`]).
pub const LINE_SECONDS: f64 = 30.0;
/// Shortest gap between two progress lines without a terminal.
pub const MIN_LINE_SECONDS: f64 = 1.0;

/// What stderr gets while the shear steps run.
pub struct Progress {
    bar: Option<ProgressBar>,
    start: Instant,
    start_step: u64,
    end: u64,
    last_line: Instant,
    last_percent: u64,
}

impl Progress {
    /// Progress of the steps from `start_step` to `end`.
    pub fn new(start_step: u64, end: u64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(end);
            bar.set_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {msg}  eta {eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar.set_position(start_step);
            bar
        });
        let now = Instant::now();
        Self {
            bar,
            start: now,
            start_step,
            end,
            last_line: now,
            last_percent: percent(start_step, end),
        }
    }

    /// Report that the run is at `step` with accumulated `strain` (call every few steps).
    pub fn update(&mut self, step: u64, strain: f64) {
        if let Some(bar) = &self.bar {
            bar.set_position(step);
            bar.set_message(format!("strain {strain:.2}"));
            return;
        }
        let now = Instant::now();
        let since = now.duration_since(self.last_line).as_secs_f64();
        let pc = percent(step, self.end);
        let due = pc >= self.last_percent + LINE_PERCENT || since >= LINE_SECONDS;
        if due && since >= MIN_LINE_SECONDS && step < self.end {
            eprintln!("{}", self.line(step, strain, now));
            self.last_line = now;
            self.last_percent = pc - pc % LINE_PERCENT;
        }
    }

    /// The progress line: step, strain, percent done, rate and time left.
    fn line(&self, step: u64, strain: f64, now: Instant) -> String {
        let elapsed = now.duration_since(self.start).as_secs_f64();
        let rate = (step - self.start_step) as f64 / elapsed.max(1e-9);
        let eta = (self.end - step) as f64 / rate.max(1e-9);
        format!(
            "step {step}/{} ({} %)  strain {strain:.2}  {rate:.3e} steps/s  eta {}",
            self.end,
            percent(step, self.end),
            duration(eta)
        )
    }

    /// Remove the bar (no-op without a terminal).
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

fn percent(step: u64, end: u64) -> u64 {
    (100 * step).checked_div(end).unwrap_or(100)
}

/// Seconds as `42 s`, `7 min 3 s` or `2 h 5 min`.
fn duration(s: f64) -> String {
    let s = s.round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, s / 60 % 60),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_in_the_largest_useful_units() {
        assert_eq!(duration(42.4), "42 s");
        assert_eq!(duration(423.0), "7 min 3 s");
        assert_eq!(duration(7500.0), "2 h 5 min");
    }

    #[test]
    fn a_progress_line_names_step_percent_rate_and_eta() {
        let mut p = Progress::new(0, 1000);
        p.bar = None;
        p.start = Instant::now() - std::time::Duration::from_secs(10);
        let line = p.line(250, 1.25, Instant::now());
        assert!(
            line.starts_with("step 250/1000 (25 %)  strain 1.25  2.5"),
            "{line}"
        );
        assert!(line.ends_with("eta 30 s"), "{line}");
    }
}
