//! Output writers, each on its own schedule, flushed as the run goes.
//!
//! A run folder holds `scenario.ron` (the resolved scenario), `manifest.json`,
//! `summary.json`, the CSV time series and, when asked for, `vtk/` and `png/`
//! frames. Whole files are written atomically (a temporary file renamed into
//! place); CSV rows are appended and flushed after every sample, so an
//! interrupted run leaves complete rows.

mod csv;
pub mod png;
pub mod progress;
mod summary;
pub mod vtk;

use std::io;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime};

use crate::error::{ScenarioError, SimError};
use crate::scenario::Schedule;
use crate::sim::{Simulation, Status};

pub use summary::{Manifest, Summary, fnv1a64, utc_timestamp};

/// Writes `bytes` to `path` atomically: a sibling temporary file renamed over it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    {
        use std::io::Write;
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// A frame or time-series writer.
pub trait Writer {
    fn write(&mut self, sim: &Simulation) -> Result<(), SimError>;
    fn flush(&mut self) -> Result<(), SimError> {
        Ok(())
    }
}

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
}

impl Outputs {
    /// Creates `dir` and its files for `sim`'s setup.
    pub fn create(dir: &Path, sim: &Simulation, threads: usize) -> Result<Self, ScenarioError> {
        let err = |source| ScenarioError::Output {
            dir: dir.to_path_buf(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(err)?;
        let setup = &sim.setup;
        write_atomic(&dir.join("scenario.ron"), setup.text.as_bytes()).map_err(err)?;
        let manifest = Manifest {
            cellflow_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: setup.file.display().to_string(),
            scenario_hash: format!("{:016x}", fnv1a64(setup.text.as_bytes())),
            overrides: setup.overrides.clone(),
            threads,
            started: utc_timestamp(SystemTime::now()),
            ended: None,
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
        if let Some(s) = setup.outputs.csv {
            add(
                s,
                Box::new(csv::CsvFiles::create(dir, has_cells, has_particles).map_err(err)?),
            );
        }
        if let Some(s) = setup.outputs.vtk {
            add(s, Box::new(vtk::VtkWriter::create(dir).map_err(err)?));
        }
        if let Some((s, width)) = setup.outputs.png {
            add(
                s,
                Box::new(png::PngWriter::create(dir, width).map_err(err)?),
            );
        }
        if setup.outputs.rest_shapes {
            png::write_rest_shapes(dir, setup).map_err(err)?;
        }
        let o = Outputs {
            dir: dir.to_path_buf(),
            writers,
            manifest,
            last_summary: Instant::now(),
        };
        o.write_summary(sim, &Status::Running).map_err(err)?;
        Ok(o)
    }

    /// Writes whatever is due after the current step (everything when `all`).
    pub fn sample(&mut self, sim: &Simulation, all: bool) -> Result<(), SimError> {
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
        Ok(())
    }

    /// The final state (where the last step was not sampled), summary and manifest.
    pub fn finish(&mut self, sim: &Simulation, status: &Status) -> Result<(), SimError> {
        let step = sim.res.clock.step;
        for s in &mut self.writers {
            if s.last != Some(step) {
                s.writer.write(sim)?;
                s.last = Some(step);
            }
            s.writer.flush()?;
        }
        self.write_summary(sim, status)?;
        self.manifest.ended = Some(utc_timestamp(SystemTime::now()));
        self.manifest.write(&self.dir)?;
        Ok(())
    }

    fn write_summary(&self, sim: &Simulation, status: &Status) -> io::Result<()> {
        let s = Summary::of(sim, status);
        let json = serde_json::to_vec_pretty(&s).map_err(io::Error::other)?;
        write_atomic(&self.dir.join("summary.json"), &json)
    }
}
