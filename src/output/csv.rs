//! cells.csv, particles.csv and domain.csv: long-format time series.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use super::Writer;
use crate::error::SimError;
use crate::membrane::CellDiagnostics;
use crate::sim::Simulation;

const CELLS_HEADER: &str =
    "t,step,cell,cx,cy,angle,angle_far,tt_velocity,area_rel_err,max_strain,perimeter,aspect_ratio";
const PARTICLES_HEADER: &str = "t,step,particle,gx,gy,theta,vx,vy,omega";
const DOMAIN_HEADER: &str = "t,step,x_origin,shifts,max_speed,fluid_iterations,fluid_residual";

pub struct CsvFiles {
    cells: Option<BufWriter<File>>,
    particles: Option<BufWriter<File>>,
    domain: BufWriter<File>,
    row: String,
}

fn open(dir: &Path, name: &str, header: &str) -> io::Result<BufWriter<File>> {
    let mut w = BufWriter::new(File::create(dir.join(name))?);
    writeln!(w, "{header}")?;
    w.flush()?;
    Ok(w)
}

impl CsvFiles {
    /// Creates the files that have something to hold (cells.csv only with cells, …).
    pub fn create(dir: &Path, cells: bool, particles: bool) -> io::Result<Self> {
        Ok(CsvFiles {
            cells: cells
                .then(|| open(dir, "cells.csv", CELLS_HEADER))
                .transpose()?,
            particles: particles
                .then(|| open(dir, "particles.csv", PARTICLES_HEADER))
                .transpose()?,
            domain: open(dir, "domain.csv", DOMAIN_HEADER)?,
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
            w.flush()?;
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
            w.flush()?;
        }
        let d = &sim.res.domain;
        // the fluid solver's last iteration count and residual, when there is one
        let c = &sim.res.counters;
        let last = |suffix: &str| {
            ["StokesStep", "NavierStokesStep"]
                .iter()
                .find_map(|s| c.get(&format!("{s}.{suffix}")))
                .map(|x| x.last.to_string())
                .unwrap_or_default()
        };
        writeln!(
            self.domain,
            "{t},{step},{},{},{},{},{}",
            d.origin.x,
            d.shifts,
            sim.res.fluid.max_speed(),
            last("iterations"),
            last("residual")
        )?;
        self.domain.flush()
    }
}

impl Writer for CsvFiles {
    /// Appends one sample (one row per entity) and flushes.
    fn write(&mut self, sim: &Simulation) -> Result<(), SimError> {
        Ok(self.append(sim)?)
    }
}
