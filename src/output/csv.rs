//! cells.csv, particles.csv and domain.csv: long-format time series.

use std::fs::File;
use std::io::{self, Seek, Write};
use std::path::{Path, PathBuf};

use super::Writer;
use crate::components::CellDiagnostics;
use crate::error::SimError;
use crate::pipeline::Stage;
use crate::sim::Simulation;

const CELLS_HEADER: &str =
    "t,step,cell,cx,cy,angle,angle_far,tt_velocity,area_rel_err,max_strain,perimeter,aspect_ratio";
const PARTICLES_HEADER: &str = "t,step,particle,gx,gy,theta,vx,vy,omega";
const DOMAIN_HEADER: &str = "t,step,x_origin,shifts,max_speed,fluid_iterations,fluid_residual";

/// The header of a CSV file every run writes when it has something for it
/// (`cells.csv`, `particles.csv`, `domain.csv`); `None` for another name
/// (a system's own series).
pub fn header(file: &str) -> Option<&'static str> {
    match file {
        "cells.csv" => Some(CELLS_HEADER),
        "particles.csv" => Some(PARTICLES_HEADER),
        "domain.csv" => Some(DOMAIN_HEADER),
        _ => None,
    }
}

pub struct CsvFiles {
    cells: Option<Appended>,
    particles: Option<Appended>,
    domain: Appended,
    /// The systems' series (`Resources::series`): (stem, file name, writer).
    series: Vec<(String, String, Appended)>,
    row: String,
}

/// A CSV file written a whole sample at a time: a failed write (a full
/// disk, a file-size limit) cuts the file back to its last complete sample,
/// so it never ends in a half row, and the error names the file.
struct Appended {
    file: File,
    path: PathBuf,
    /// The length after the last complete sample.
    committed: u64,
}

impl Appended {
    fn new(mut file: File, path: PathBuf) -> io::Result<Self> {
        let committed = file.seek(io::SeekFrom::End(0))?;
        Ok(Appended {
            file,
            path,
            committed,
        })
    }

    /// Appends `text` whole, or not at all.
    fn write_all(&mut self, text: &[u8]) -> io::Result<()> {
        match self.file.write_all(text) {
            Ok(()) => {
                self.committed += text.len() as u64;
                Ok(())
            }
            Err(e) => {
                // cutting back needs no space
                let _ = self.file.set_len(self.committed);
                let _ = self.file.seek(io::SeekFrom::Start(self.committed));
                Err(io::Error::new(
                    e.kind(),
                    format!("{}: {e}", self.path.display()),
                ))
            }
        }
    }

    fn len(&self) -> u64 {
        self.committed
    }
}

/// Creates `name` with its header, or (resuming) opens it cut back to the
/// length it had at the checkpoint, `at[name]`.
fn open(
    dir: &Path,
    name: &str,
    header: &str,
    at: Option<&serde_json::Value>,
) -> io::Result<Appended> {
    let path = dir.join(name);
    if let Some(at) = at {
        let len = at
            .get(name)
            .and_then(serde_json::Value::as_u64)
            .ok_or_else(|| {
                io::Error::other(format!(
                    "the checkpoint does not record the length of {name}"
                ))
            })?;
        let f = std::fs::OpenOptions::new().write(true).open(&path)?;
        if f.metadata()?.len() < len {
            return Err(io::Error::other(format!(
                "{} is shorter than at the checkpoint ({len} bytes)",
                path.display()
            )));
        }
        f.set_len(len)?;
        return Appended::new(f, path);
    }
    let mut w = Appended::new(File::create(&path)?, path)?;
    w.write_all(format!("{header}\n").as_bytes())?;
    Ok(w)
}

impl CsvFiles {
    /// Creates the files that have something to hold (cells.csv only with
    /// cells, …); resuming from writer position `at`, reopens them instead.
    pub fn create(
        dir: &Path,
        cells: bool,
        particles: bool,
        series: &std::collections::BTreeMap<String, crate::resources::Series>,
        at: Option<&serde_json::Value>,
    ) -> io::Result<Self> {
        let series = series
            .iter()
            .map(|(stem, s)| {
                let name = format!("{stem}.csv");
                let header = format!("t,step,{}", s.columns.join(","));
                open(dir, &name, &header, at).map(|w| (stem.clone(), name, w))
            })
            .collect::<io::Result<_>>()?;
        Ok(CsvFiles {
            series,
            cells: cells
                .then(|| open(dir, "cells.csv", CELLS_HEADER, at))
                .transpose()?,
            particles: particles
                .then(|| open(dir, "particles.csv", PARTICLES_HEADER, at))
                .transpose()?,
            domain: open(dir, "domain.csv", DOMAIN_HEADER, at)?,
            row: String::new(),
        })
    }

    fn append(&mut self, sim: &Simulation) -> io::Result<()> {
        use std::fmt::Write as _;
        let (t, step) = (sim.res.clock.time, sim.res.clock.step);
        let shear = sim.res.params.shear_rate;
        if let Some(w) = &mut self.cells {
            let row = &mut self.row;
            row.clear();
            sim.for_each_cell(|id, m| {
                let d = CellDiagnostics::of(m, shear);
                let _ = writeln!(
                    row,
                    "{t},{step},{},{},{},{},{},{},{},{},{},{}",
                    id.0,
                    d.cx,
                    d.cy,
                    d.angle,
                    d.angle_far,
                    d.tt_velocity,
                    d.area_rel_err,
                    d.max_strain,
                    d.perimeter,
                    d.aspect_ratio
                );
            });
            w.write_all(row.as_bytes())?;
        }
        if let Some(w) = &mut self.particles {
            let row = &mut self.row;
            row.clear();
            sim.for_each_particle(|id, p| {
                let _ = writeln!(
                    row,
                    "{t},{step},{},{},{},{},{},{},{}",
                    id.0,
                    p.centre.x,
                    p.centre.y,
                    p.angle,
                    p.velocity.x,
                    p.velocity.y,
                    p.angular_velocity
                );
            });
            w.write_all(row.as_bytes())?;
        }
        let d = &sim.res.domain;
        // the fluid system's last iteration count and residual, when it
        // records them (`<system>.iterations`, as `FluidSolve` does)
        let c = &sim.res.counters;
        let schedule = sim.pipeline.schedule();
        let fluid = schedule.iter().find(|(stage, _, _)| *stage == Stage::Fluid);
        let last = |suffix: &str| {
            fluid
                .and_then(|(_, name, _)| c.get(&format!("{name}.{suffix}")))
                .map(|x| x.last.to_string())
                .unwrap_or_default()
        };
        let row = &mut self.row;
        row.clear();
        let _ = writeln!(
            row,
            "{t},{step},{},{},{},{},{}",
            d.origin.x,
            d.shifts,
            sim.res.fluid.max_speed(),
            last("iterations"),
            last("residual")
        );
        self.domain.write_all(row.as_bytes())?;
        for (stem, _, w) in &mut self.series {
            // a series the system stopped publishing leaves no row
            let Some(s) = sim.res.series.get(stem.as_str()) else {
                continue;
            };
            let row = &mut self.row;
            row.clear();
            let _ = write!(row, "{t},{step}");
            for v in &s.values {
                let _ = write!(row, ",{v}");
            }
            row.push('\n');
            w.write_all(row.as_bytes())?;
        }
        Ok(())
    }
}

impl Writer for CsvFiles {
    /// Appends one sample (one row per entity), whole or not at all.
    fn write(&mut self, sim: &Simulation) -> Result<(), SimError> {
        Ok(self.append(sim)?)
    }

    /// The files' lengths.
    fn position(&mut self) -> Result<serde_json::Value, SimError> {
        let mut m = serde_json::Map::new();
        for (name, w) in [
            ("cells.csv", self.cells.as_mut()),
            ("particles.csv", self.particles.as_mut()),
            ("domain.csv", Some(&mut self.domain)),
        ] {
            if let Some(w) = w {
                m.insert(name.into(), w.len().into());
            }
        }
        for (_, name, w) in &mut self.series {
            m.insert(name.clone(), w.len().into());
        }
        Ok(m.into())
    }
}
