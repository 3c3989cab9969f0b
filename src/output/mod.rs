//! Output writers, each on its own schedule, flushed as the run goes.
//!
//! A run folder holds `scenario.ron` (the resolved scenario), `manifest.json`,
//! `summary.json`, the CSV time series and, when asked for, `vtk/` and `png/`
//! frames. Whole files are written atomically (a temporary file renamed into
//! place); CSV rows are appended and flushed after every sample, so an
//! interrupted run leaves complete rows.

pub mod checkpoint;
mod csv;
pub mod lock;
pub mod png;
pub mod status;
mod summary;
pub mod vtk;

use std::io;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime};

use crate::error::{ScenarioError, SimError};
use crate::scenario::Schedule;
use crate::sim::{OutputWriter, Simulation, Status};

pub use csv::header as csv_header;
pub use summary::{Manifest, Summary, fnv1a64, utc_timestamp};

/// FNV-1a 64 of `bytes` in hex: the fingerprints of scenario texts and the
/// checkpoint's section checksums.
pub fn fingerprint(bytes: &[u8]) -> String {
    format!("{:016x}", fnv1a64(bytes))
}

/// The fingerprint of a setup's resolved scenario text (manifest.json, checkpoints).
pub fn scenario_hash(setup: &crate::scenario::Setup) -> String {
    fingerprint(setup.text.as_bytes())
}

/// Writes `bytes` to `path` atomically: a sibling temporary file renamed over it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    replace_atomic(path, |tmp| {
        use std::io::Write;
        let mut f = std::fs::File::create(tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })
    .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))
}

/// Replaces `path` atomically: `write` fills a sibling temporary file, which
/// is then renamed over `path`; on error the temporary is removed and `path`
/// is left as it was.
///
/// The temporary's name is unique to this process and call, so that writers
/// of the same file (two `validate --only` runs of one case both rewrite its
/// table) each rename their own, and it keeps `path`'s extension, from which
/// a plot backend picks its image format.
pub fn replace_atomic<E: From<io::Error>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static CALLS: AtomicU64 = AtomicU64::new(0);
    let call = CALLS.fetch_add(1, Ordering::Relaxed);
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let mut name = format!(".{stem}.{}-{call}.tmp", std::process::id());
    if let Some(ext) = path.extension() {
        name = format!("{name}.{}", ext.to_string_lossy());
    }
    let tmp = path.with_file_name(name);
    let written = write(&tmp).and_then(|()| std::fs::rename(&tmp, path).map_err(E::from));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// A frame or time-series writer.
pub trait Writer {
    fn write(&mut self, sim: &Simulation) -> Result<(), SimError>;
    fn flush(&mut self) -> Result<(), SimError> {
        Ok(())
    }
    /// Where the writer stands (file lengths, frame counters), for a
    /// checkpoint; flushes first.
    fn position(&mut self) -> Result<serde_json::Value, SimError> {
        Ok(serde_json::Value::Null)
    }
    /// Continues from a checkpoint's `position`.
    fn resume(&mut self, _at: &serde_json::Value) -> Result<(), String> {
        Ok(())
    }
}

/// Removes the temporaries [`replace_atomic`] left in `dir` (and its frame
/// folders) when its process died before renaming them (killed, or by a
/// file-size limit's SIGXFSZ); a live process's are left alone.
fn remove_dead_temporaries(dir: &Path) {
    let alive = |pid: &str| Path::new("/proc").join(pid).exists();
    let folders = [dir.to_path_buf(), dir.join("png"), dir.join("vtk")];
    for entry in folders
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .flatten()
    {
        let name = entry.file_name().to_string_lossy().into_owned();
        // `.{stem}.{pid}-{call}.tmp[.ext]`
        let parts: Vec<&str> = name.split('.').collect();
        let Some(k) = parts.iter().position(|p| *p == "tmp") else {
            continue;
        };
        let dead = name.starts_with('.')
            && k >= 1
            && parts[k - 1].split_once('-').is_some_and(|(pid, call)| {
                !pid.is_empty()
                    && pid.bytes().all(|b| b.is_ascii_digit())
                    && call.bytes().all(|b| b.is_ascii_digit())
                    && !alive(pid)
            });
        if dead {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// A new run's folder, locked: when it holds a run (its `manifest.json`),
/// refused naming the run's status, or emptied of everything but the lock
/// with [`Existing::Overwrite`].
fn clear_earlier_run(dir: &Path, existing: Existing) -> Result<(), ScenarioError> {
    let io = |source| ScenarioError::Output {
        dir: dir.to_path_buf(),
        source,
    };
    if !dir.join("manifest.json").exists() {
        return Ok(());
    }
    if existing == Existing::Refuse {
        let status = std::fs::read(dir.join("summary.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .map(|v| match &v["status"] {
                serde_json::Value::String(s) => s.clone(),
                serde_json::Value::Object(o) => o.keys().cloned().collect::<Vec<_>>().join(", "),
                _ => "status unknown".into(),
            })
            .unwrap_or_else(|| "no summary".into());
        return Err(ScenarioError::Occupied {
            dir: dir.to_path_buf(),
            status,
        });
    }
    for e in std::fs::read_dir(dir).map_err(io)? {
        let p = e.map_err(io)?.path();
        if p.file_name().is_some_and(|n| n == lock::LOCK_FILE) {
            continue;
        }
        if p.is_dir() {
            std::fs::remove_dir_all(&p).map_err(io)?;
        } else {
            std::fs::remove_file(&p).map_err(io)?;
        }
    }
    Ok(())
}

/// Wall time between checkpoints when the scenario sets no schedule \[s\].
pub const CHECKPOINT_WALL_SECONDS: f64 = 600.0;

struct Scheduled {
    every: Schedule,
    /// The step last written.
    last: Option<u64>,
    writer: Box<dyn Writer>,
}

/// All writers of one run folder.
pub struct Outputs {
    pub dir: PathBuf,
    writers: Vec<Scheduled>,
    manifest: Manifest,
    last_summary: Instant,
    /// The scenario's checkpoint schedule (else every
    /// [`CHECKPOINT_WALL_SECONDS`] of wall time).
    checkpoint: Option<Schedule>,
    last_checkpoint: Instant,
    resumed: bool,
    /// This process's `run.lock`, removed when the outputs are dropped.
    _lock: lock::RunLock,
}

/// What to do with a folder that already holds a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Existing {
    /// Refuse it ([`ScenarioError::Occupied`]): nothing of it is lost.
    Refuse,
    /// Clear the folder first (`--overwrite`).
    Overwrite,
}

impl Outputs {
    /// Creates `dir` and its files for `sim`'s setup. A folder that holds a
    /// run already (its `manifest.json`) is refused or cleared, as
    /// `existing` says; any other folder is written into.
    pub fn create(
        dir: &Path,
        sim: &Simulation,
        threads: usize,
        existing: Existing,
    ) -> Result<Self, ScenarioError> {
        Self::open(dir, sim, threads, None, existing)
    }

    /// Continues the run folder `dir` from the checkpoint whose writer
    /// positions are `at` (`sim` restored from it): the time series are cut
    /// back to their lengths then, so the rows to come are written once.
    pub fn resume(
        dir: &Path,
        sim: &Simulation,
        threads: usize,
        at: &serde_json::Value,
    ) -> Result<Self, ScenarioError> {
        Self::open(dir, sim, threads, Some(at), Existing::Refuse)
    }

    fn open(
        dir: &Path,
        sim: &Simulation,
        threads: usize,
        resume: Option<&serde_json::Value>,
        existing: Existing,
    ) -> Result<Self, ScenarioError> {
        let err = |source| ScenarioError::Output {
            dir: dir.to_path_buf(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(err)?;
        // before anything in the folder is written or cut back
        let lock = lock::RunLock::acquire(dir).map_err(|e| match e {
            lock::LockError::Busy(pid) => ScenarioError::Busy {
                dir: dir.to_path_buf(),
                pid,
            },
            lock::LockError::Io(source) => err(source),
        })?;
        if resume.is_none() {
            clear_earlier_run(dir, existing)?;
        }
        remove_dead_temporaries(dir);
        let setup = &sim.setup;
        let now = utc_timestamp(SystemTime::now());
        let manifest = match resume {
            None => {
                write_atomic(&dir.join("scenario.ron"), setup.text.as_bytes()).map_err(err)?;
                Manifest {
                    cellflow_version: env!("CARGO_PKG_VERSION").to_string(),
                    build: crate::BUILD.to_string(),
                    scenario: setup.file.display().to_string(),
                    scenario_hash: scenario_hash(setup),
                    overrides: setup.overrides.clone(),
                    threads,
                    started: now,
                    ended: None,
                    resumed: Vec::new(),
                }
            }
            Some(_) => {
                let mut m = Manifest::read(dir).map_err(err)?;
                m.resumed.push(format!(
                    "{now} at step {} with {threads} threads, build {}",
                    sim.res.clock.step,
                    crate::BUILD
                ));
                m.ended = None;
                m
            }
        };
        manifest.write(dir).map_err(err)?;
        let has_cells = sim
            .world
            .query::<&crate::components::Membrane>()
            .iter()
            .next()
            .is_some();
        let has_particles = sim
            .world
            .query::<&crate::components::RigidParticle>()
            .iter()
            .next()
            .is_some();
        let mut writers = Vec::new();
        let mut add = |every: Schedule, writer: Box<dyn Writer>| {
            writers.push(Scheduled {
                every,
                last: None,
                writer,
            })
        };
        if let Some(s) = setup.outputs.csv.clone() {
            // the CSV writer, when there is one, is the first
            let at = resume.map(|r| &r["writers"][0]["at"]);
            add(
                s,
                Box::new(
                    csv::CsvFiles::create(dir, has_cells, has_particles, &sim.res.series, at)
                        .map_err(err)?,
                ),
            );
        }
        if let Some(s) = setup.outputs.vtk.clone() {
            add(s, Box::new(vtk::VtkWriter::create(dir).map_err(err)?));
        }
        if let Some(p) = setup.outputs.png.clone() {
            add(
                p.every.clone(),
                Box::new(png::PngWriter::create(dir, p).map_err(err)?),
            );
        }
        if setup.outputs.rest_shapes && resume.is_none() {
            png::write_rest_shapes(dir, setup).map_err(err)?;
        }
        if let Some(r) = resume {
            for (k, w) in writers.iter_mut().enumerate() {
                let at = &r["writers"][k];
                w.last = at["last"].as_u64();
                w.writer
                    .resume(&at["at"])
                    .map_err(|m| err(io::Error::other(m)))?;
            }
        }
        let o = Outputs {
            dir: dir.to_path_buf(),
            writers,
            manifest,
            last_summary: Instant::now(),
            checkpoint: setup.outputs.checkpoint.clone(),
            last_checkpoint: Instant::now(),
            resumed: resume.is_some(),
            _lock: lock,
        };
        o.write_summary(sim, &Status::Running).map_err(err)?;
        Ok(o)
    }

    /// Writes `checkpoint.bin`: the simulation's state and every writer's
    /// position (see [`crate::output::checkpoint`]).
    pub fn checkpoint(&mut self, sim: &Simulation) -> Result<(), SimError> {
        let mut writers = Vec::new();
        for s in &mut self.writers {
            writers.push(serde_json::json!({ "last": s.last, "at": s.writer.position()? }));
        }
        let header = crate::output::checkpoint::Header {
            format: crate::output::checkpoint::FORMAT,
            cellflow_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario_hash: scenario_hash(&sim.setup),
            step: sim.res.clock.step,
            outputs: serde_json::json!({ "writers": writers }),
            sections: Vec::new(),
            checksums: Vec::new(),
        };
        crate::output::checkpoint::write(&self.dir, header, &sim.save_state())?;
        self.last_checkpoint = Instant::now();
        Ok(())
    }

    fn write_summary(&self, sim: &Simulation, status: &Status) -> io::Result<()> {
        let s = Summary::of(sim, status);
        let json = serde_json::to_vec_pretty(&s).map_err(io::Error::other)?;
        write_atomic(&self.dir.join("summary.json"), &json)
    }
}

impl OutputWriter for Outputs {
    /// Whether this folder continues a checkpoint (its initial state is
    /// already written).
    fn is_resumed(&self) -> bool {
        self.resumed
    }

    /// Writes whatever is due after the current step (everything when `all`).
    fn sample(&mut self, sim: &Simulation, all: bool) -> Result<(), SimError> {
        let c = &sim.res.clock;
        for s in &mut self.writers {
            if all || s.every.due(c.step, c.time, c.dt) {
                s.writer.write(sim)?;
                s.last = Some(c.step);
            }
        }
        // keep summary.json current, without rewriting it every step
        if self.last_summary.elapsed().as_secs_f64() > 2.0 {
            self.write_summary(sim, &Status::Running)?;
            self.last_summary = Instant::now();
        }
        let due = match &self.checkpoint {
            Some(s) => !all && s.due(c.step, c.time, c.dt),
            None => self.last_checkpoint.elapsed().as_secs_f64() > CHECKPOINT_WALL_SECONDS,
        };
        if due {
            self.checkpoint(sim)?;
        }
        Ok(())
    }

    /// The final state (where the last step was not sampled), summary and
    /// manifest; first a checkpoint, unless the run failed (a run that was
    /// done or interrupted can then be continued with `--resume`).
    fn finish(&mut self, sim: &Simulation, status: &Status) -> Result<(), SimError> {
        if !matches!(status, Status::Failed(_)) {
            self.checkpoint(sim)?;
        }
        // a writer that fails (a full disk) does not keep the summary and
        // the manifest from saying how the run ended
        let step = sim.res.clock.step;
        let mut first_error = None;
        for s in &mut self.writers {
            let written = if s.last != Some(step) {
                s.writer.write(sim).map(|()| s.last = Some(step))
            } else {
                Ok(())
            };
            if let Err(e) = written.and_then(|()| s.writer.flush()) {
                first_error.get_or_insert(e);
            }
        }
        self.write_summary(sim, status)?;
        self.manifest.ended = Some(utc_timestamp(SystemTime::now()));
        self.manifest.write(&self.dir)?;
        first_error.map_or(Ok(()), Err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writers racing on one file (as two `validate --only` runs of a case
    /// rewrite its table) must each succeed and leave one writer's whole
    /// text. With one temporary name for all, a writer's rename finds its
    /// temporary already renamed by another and fails (ENOENT), or renames
    /// a file another is still writing.
    #[test]
    fn racing_atomic_writes_each_succeed_and_leave_a_whole_file() {
        let dir = std::env::temp_dir().join(format!("cellflow-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("table.md");
        let texts: Vec<String> = (0..4).map(|k| format!("{k}").repeat(100_000)).collect();
        let failures: usize = std::thread::scope(|s| {
            let handles: Vec<_> = texts
                .iter()
                .map(|text| {
                    let path = &path;
                    s.spawn(move || {
                        (0..200)
                            .filter(|_| write_atomic(path, text.as_bytes()).is_err())
                            .count()
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).sum()
        });
        let left = std::fs::read_to_string(&path).unwrap();
        let strays: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.path() != path)
            .collect();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(failures, 0, "atomic writes failed while racing");
        assert!(
            texts.contains(&left),
            "the file is not one writer's whole text"
        );
        assert!(strays.is_empty(), "temporaries left behind: {strays:?}");
    }
}
