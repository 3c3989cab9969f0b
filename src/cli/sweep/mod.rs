//! Ensembles: `cellflow sweep SWEEP.ron` runs a base scenario over axes of
//! `--set` overrides, each point in a run folder of its own; `cellflow
//! collect DIR` gathers the points' metrics into one table and a plot.
//!
//! A point is one run, continued rather than repeated ([`point`]): running
//! a sweep again skips the points that have ended and resumes the
//! checkpointed ones, so a sweep killed in any way (SIGKILL, a node lost)
//! is finished by running it again. Locally, `--jobs N` runs N points at
//! once in this process, each on a rayon pool of one thread (a point's
//! result is bitwise the same for any thread count, so nothing depends on
//! how the points are scheduled); a failed point is reported and the others
//! go on. On a cluster the batch system schedules: `--slurm` writes a job
//! array whose task k runs `cellflow sweep SWEEP.ron --point k` ([`slurm`]),
//! and a collecting job after it. Nothing here schedules across machines.
//!
//! The sweep's folder holds `sweep.json` (the expanded points, what
//! `collect` reads), one folder per point named by its axis values
//! (`swelling_ratio=0.7`), and `sweep.md`, `sweep.csv`, `sweep.png` once
//! collected. The file format is in scenarios/README.md.

pub mod collect;
pub mod file;
pub mod point;
pub mod slurm;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

pub use file::{Point, Sweep};
use point::{Folder, folder_state, run_in_folder};

use crate::prelude::*;
use crate::sim::{Observer, Status};

/// The name of the expanded sweep in its folder.
pub const SWEEP_JSON: &str = "sweep.json";

/// How one point went.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// It had ended before this sweep: not run again.
    Before,
    /// It ran to its end now (done, or stopped by a system).
    Ended(Status),
    /// Stopped by a signal after a step, with a checkpoint.
    Interrupted,
    /// It failed (the message: what and where).
    Failed(String),
}

/// The folder of a sweep: `--out`, else `out/sweeps/<sweep name>/`.
pub fn folder(sweep: &Sweep, out: Option<PathBuf>) -> PathBuf {
    out.unwrap_or_else(|| Path::new("out/sweeps").join(&sweep.name))
}

/// Writes `dir/sweep.json` (atomically): what `collect` reads back.
pub fn write_expanded(sweep: &Sweep, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let json = serde_json::to_vec_pretty(sweep).map_err(|e| e.to_string())?;
    let path = dir.join(SWEEP_JSON);
    crate::output::write_atomic(&path, &json).map_err(|e| format!("{}: {e}", path.display()))
}

/// Reads `dir/sweep.json` back.
pub fn read_expanded(dir: &Path) -> Result<Sweep, String> {
    let path = dir.join(SWEEP_JSON);
    let text = std::fs::read(&path).map_err(|e| {
        format!(
            "{}: {e} (a sweep's folder holds the sweep.json that `cellflow sweep` writes)",
            path.display()
        )
    })?;
    serde_json::from_slice(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Runs point `p` of `sweep` in its folder under `dir` on the current
/// rayon pool, telling `observer` of each step.
pub fn run_point(
    sweep: &Sweep,
    dir: &Path,
    p: &Point,
    interrupt: &AtomicBool,
    observer: &mut dyn Observer,
    registry: &Registry,
) -> Outcome {
    let loaded =
        match crate::scenario::load_str(&sweep.scenario, &sweep.base_text, &p.sets, registry) {
            Ok(l) => l,
            Err(e) => return Outcome::Failed(e.to_string()),
        };
    let here = dir.join(&p.folder);
    let state = folder_state(&here, &loaded);
    match state {
        Folder::Ended => return Outcome::Before,
        Folder::Other => {
            return Outcome::Failed(format!(
                "{}: holds a run of another scenario (was the sweep file changed?); remove the folder or give the sweep another --out",
                here.display()
            ));
        }
        Folder::Fresh | Folder::Resumable => {}
    }
    match run_in_folder(&here, loaded, state, None, interrupt, observer, registry) {
        Ok((_, Status::Interrupted)) => Outcome::Interrupted,
        Ok((_, status)) => Outcome::Ended(status),
        Err(e) => Outcome::Failed(e),
    }
}

/// What a local sweep did, point by point (index, outcome).
pub struct Tally(pub Vec<(usize, Outcome)>);

impl Tally {
    pub fn count(&self, f: impl Fn(&Outcome) -> bool) -> usize {
        self.0.iter().filter(|(_, o)| f(o)).count()
    }
}

/// A point's steps so far and in all, shared with the progress line.
struct Steps {
    done: AtomicU64,
    total: AtomicU64,
}

/// Tells a point's [`Steps`] of each step.
struct StepObserver<'a>(&'a Steps);

impl Observer for StepObserver<'_> {
    fn on_step(&mut self, sim: &Simulation, total: u64) {
        self.0.done.store(sim.res.clock.step, Ordering::Relaxed);
        self.0.total.store(total.max(1), Ordering::Relaxed);
    }
}

enum Event {
    Started(usize),
    Ended(usize, Outcome, f64),
}

/// Runs every point of `sweep` in `dir`, `jobs` at a time in this process,
/// each on one thread; prints a line per point and, unless `quiet`, the
/// ensemble's progress every `every`. A point that fails does not stop the
/// others; `interrupt` stops the running ones after a step (with
/// checkpoints) and starts no more.
pub fn run_local(
    sweep: &Sweep,
    dir: &Path,
    jobs: usize,
    quiet: bool,
    every: Duration,
    interrupt: &AtomicBool,
    registry: &Registry,
) -> Tally {
    let n = sweep.points.len();
    let steps: Vec<Steps> = (0..n)
        .map(|_| Steps {
            done: AtomicU64::new(0),
            total: AtomicU64::new(0),
        })
        .collect();
    let next = AtomicU64::new(0);
    let (tx, rx) = mpsc::channel::<Event>();
    let mut outcomes = Vec::new();
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(n) {
            let (tx, steps, next) = (tx.clone(), &steps, &next);
            scope.spawn(move || {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build();
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst) as usize;
                    if i >= n || interrupt.load(Ordering::SeqCst) {
                        break;
                    }
                    let _ = tx.send(Event::Started(i));
                    let t0 = Instant::now();
                    let p = &sweep.points[i];
                    let run = || {
                        run_point(
                            sweep,
                            dir,
                            p,
                            interrupt,
                            &mut StepObserver(&steps[i]),
                            registry,
                        )
                    };
                    // a worker whose pool could not start fails its points
                    let outcome = match &pool {
                        Ok(pool) => std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                            pool.install(run)
                        }))
                        .unwrap_or_else(|e| {
                            Outcome::Failed(format!("panicked: {}", panic_text(&e)))
                        }),
                        Err(e) => Outcome::Failed(format!("no worker thread: {e}")),
                    };
                    let _ = tx.send(Event::Ended(i, outcome, t0.elapsed().as_secs_f64()));
                }
            });
        }
        drop(tx);
        let mut show = Ensemble::new(sweep, &steps, quiet);
        loop {
            match rx.recv_timeout(every) {
                Ok(Event::Started(i)) => show.started(i),
                Ok(Event::Ended(i, outcome, secs)) => {
                    show.ended(i, &outcome, secs);
                    outcomes.push((i, outcome));
                }
                Err(mpsc::RecvTimeoutError::Timeout) => show.line(),
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    });
    outcomes.sort_by_key(|o| o.0);
    Tally(outcomes)
}

fn panic_text(e: &Box<dyn std::any::Any + Send>) -> String {
    e.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| e.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into())
}

/// A point's axis values, `s=0.7, case=II`.
pub fn describe(sweep: &Sweep, p: &Point) -> String {
    sweep
        .axes
        .iter()
        .zip(&p.labels)
        .map(|(a, l)| format!("{}={l}", a.name))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The ensemble's progress on stderr: a line per point that starts or
/// ends, and a line of counts and an ETA every so often.
struct Ensemble<'a> {
    sweep: &'a Sweep,
    steps: &'a [Steps],
    quiet: bool,
    start: Instant,
    running: Vec<usize>,
    /// Points ended by this sweep, and those that had ended before.
    ended: usize,
    before: usize,
    failed: usize,
    /// Each running point's progress when this sweep took it up (a
    /// resumed point's earlier steps are not this sweep's work).
    first: Vec<Option<f64>>,
}

impl<'a> Ensemble<'a> {
    fn new(sweep: &'a Sweep, steps: &'a [Steps], quiet: bool) -> Self {
        Ensemble {
            sweep,
            steps,
            quiet,
            start: Instant::now(),
            running: Vec::new(),
            ended: 0,
            before: 0,
            failed: 0,
            first: vec![None; steps.len()],
        }
    }

    fn fraction(&self, i: usize) -> f64 {
        let s = &self.steps[i];
        let total = s.total.load(Ordering::Relaxed);
        if total == 0 {
            0.0
        } else {
            (s.done.load(Ordering::Relaxed) as f64 / total as f64).min(1.0)
        }
    }

    fn started(&mut self, i: usize) {
        self.running.push(i);
    }

    fn ended(&mut self, i: usize, outcome: &Outcome, secs: f64) {
        self.running.retain(|&r| r != i);
        let p = &self.sweep.points[i];
        let what = format!("point {i} ({})", describe(self.sweep, p));
        let steps = self.steps[i].done.load(Ordering::Relaxed);
        match outcome {
            Outcome::Before => {
                self.before += 1;
                if !self.quiet {
                    eprintln!("{what}: ended before, not run again");
                }
            }
            Outcome::Ended(status) => {
                self.ended += 1;
                let how = match status {
                    Status::Stopped(why) => format!("stopped at step {steps} ({why})"),
                    _ => format!("done, step {steps}"),
                };
                if !self.quiet {
                    eprintln!("{what}: {how}, {secs:.1} s");
                }
            }
            Outcome::Interrupted => eprintln!("{what}: interrupted at step {steps}"),
            Outcome::Failed(e) => {
                self.failed += 1;
                eprintln!("{what}: failed: {e}");
            }
        }
        self.line();
    }

    /// `sweep: 3/8 ended, 2 running, 1 failed, ETA 4 min`.
    fn line(&mut self) {
        if self.quiet {
            return;
        }
        let n = self.sweep.points.len();
        let work: Vec<(usize, f64)> = self
            .running
            .iter()
            .map(|&i| (i, self.fraction(i)))
            .collect();
        for &(i, f) in &work {
            self.first[i].get_or_insert(f);
        }
        let ended = self.ended + self.before + self.failed;
        // this sweep's work: the points it ended, and the running ones'
        // progress since it took them up
        let since: f64 = work
            .iter()
            .map(|&(i, f)| f - self.first[i].unwrap_or(f))
            .sum();
        let done = self.ended as f64 + since;
        let left = (n - ended) as f64 - work.iter().map(|w| w.1).sum::<f64>();
        let secs = self.start.elapsed().as_secs_f64();
        let eta = if done > 0.0 {
            format!(", ETA {}", duration(left.max(0.0) * secs / done))
        } else {
            String::new()
        };
        eprintln!(
            "sweep {}: {ended}/{n} ended ({} before), {} running, {} failed{eta}",
            self.sweep.name,
            self.before,
            self.running.len(),
            self.failed
        );
    }
}

/// `42 s`, `3 min 5 s`, `2 h 10 min`.
fn duration(secs: f64) -> String {
    let s = secs.round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, s % 3600 / 60),
    }
}
