//! Progress on stderr: a bar on a terminal, plain periodic lines otherwise.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

use crate::sim::{Observer, Simulation, Status};

/// Reports steps, simulated time, steps/s and the ETA.
pub struct Progress {
    bar: Option<ProgressBar>,
    start: Instant,
    last_line: Instant,
    every: Duration,
    quiet: bool,
    /// The step this process started from (not 0 for a resumed run).
    first_step: Option<u64>,
}

impl Progress {
    /// A bar when stderr is a terminal, plain lines every `every` otherwise,
    /// nothing when `quiet`.
    pub fn new(total_steps: u64, quiet: bool, every: Duration) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::new(total_steps);
            b.set_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {msg}  ETA {eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b
        });
        Progress {
            bar,
            start: Instant::now(),
            last_line: Instant::now(),
            every,
            quiet,
            first_step: None,
        }
    }

    /// Steps per second of this process (a resumed run's earlier steps
    /// do not count).
    fn rate(&mut self, step: u64) -> f64 {
        let first = *self.first_step.get_or_insert(step.saturating_sub(1));
        (step - first) as f64 / self.start.elapsed().as_secs_f64().max(1e-9)
    }
}

impl Observer for Progress {
    fn on_step(&mut self, sim: &Simulation, total: u64) {
        let c = &sim.res.clock;
        let rate = self.rate(c.step);
        if let Some(b) = &self.bar {
            if c.step.is_multiple_of(16) || c.step == total {
                b.set_position(c.step);
                b.set_message(format!("t = {:.4e} s  {:.0} steps/s", c.time, rate));
            }
        } else if !self.quiet && self.last_line.elapsed() >= self.every {
            self.last_line = Instant::now();
            let eta = (total.saturating_sub(c.step)) as f64 / rate.max(1e-9);
            eprintln!(
                "step {}/{}  t = {:.4e} s  {:.0} steps/s  ETA {:.0} s",
                c.step, total, c.time, rate, eta
            );
        }
    }

    fn on_end(&mut self, _sim: &Simulation, _status: &Status) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}
