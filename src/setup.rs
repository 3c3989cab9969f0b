//! The resolved problem: a scenario validated and converted to SI, as plain
//! data. The scenario loader ([`crate::scenario`]) builds a [`Setup`]; the
//! simulation spawns its bodies and keeps it for the outputs and
//! checkpoints. Nothing here parses or writes a file.

use std::collections::BTreeMap;
use std::path::PathBuf;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::components::{Follow, Material, ParticleShape};
use crate::fluid::Boundary;
use crate::membrane::RestShape;
use crate::resources::Domain;

/// The fluid model, resolved.
#[derive(Clone, Debug, Serialize)]
pub enum FluidModel {
    FreeDraining {
        /// γ [Pa·s]
        drag: f64,
    },
    Stokes {
        /// µ [Pa·s]
        viscosity: f64,
        boundary: Boundary,
        /// Whether the initial field is the undisturbed flow (else rest).
        undisturbed: bool,
    },
    NavierStokes {
        /// ρ [kg/m³]
        density: f64,
        /// µ [Pa·s]
        viscosity: f64,
        boundary: Boundary,
        undisturbed: bool,
    },
}

impl FluidModel {
    /// The boundary conditions of a fluid solve (`None` for free draining).
    pub fn boundary(&self) -> Option<&Boundary> {
        match self {
            FluidModel::FreeDraining { .. } => None,
            FluidModel::Stokes { boundary, .. } | FluidModel::NavierStokes { boundary, .. } => {
                Some(boundary)
            }
        }
    }
}

/// A cell, resolved: its generated rest shape placed at its centre and angle.
#[derive(Clone, Debug, Serialize)]
pub struct CellSetup {
    pub material_name: String,
    pub material: Material,
    /// R0 \[m\]
    pub radius: f64,
    pub nodes: usize,
    pub swelling_ratio: f64,
    pub centre: DVec2,
    pub angle: f64,
    /// How the rest shape was generated.
    pub rest_shape: RestShape,
    /// Node positions in the lab frame \[m\].
    #[serde(skip)]
    pub positions: Vec<DVec2>,
}

#[derive(Clone, Debug, Serialize)]
pub struct ParticleSetup {
    pub shape: ParticleShape,
    pub centre: DVec2,
    pub angle: f64,
    /// ρs [kg/m³]
    pub density: f64,
}

#[derive(Clone, Debug, Serialize)]
pub enum Body {
    Cell(CellSetup),
    Particle(ParticleSetup),
}

/// When an output is written.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Schedule {
    Steps(u64),
    /// Simulated time \[s\].
    Time(f64),
    /// At these simulated times \[s\], ascending: the step ending at or
    /// first after each.
    Times(Vec<f64>),
}

impl Schedule {
    /// Whether a sample is due after the step that ended at (`step`, `time`),
    /// `dt` being the step.
    pub fn due(&self, step: u64, time: f64, dt: f64) -> bool {
        match *self {
            Schedule::Steps(n) => step.is_multiple_of(n),
            // due when a multiple of `every` lies in (t − dt, t]
            Schedule::Time(every) => {
                let k = (time / every + 1e-9).floor();
                k * every > time - dt + 1e-12 * every
            }
            // due when a listed time lies in (t − dt, t]
            Schedule::Times(ref at) => at
                .iter()
                .any(|&a| a <= time + 1e-9 * dt && a > time - dt + 1e-9 * dt),
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct OutputsSetup {
    pub rest_shapes: bool,
    pub csv: Option<Schedule>,
    pub vtk: Option<Schedule>,
    pub png: Option<PngSetup>,
    /// When `checkpoint.bin` is written (None: by wall time).
    pub checkpoint: Option<Schedule>,
}

/// The PNG frames: when, how large, what they show.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PngSetup {
    pub every: Schedule,
    /// Image width in pixels.
    pub width: u32,
    /// The cell drawn in red (the others in grey); all red when `None`.
    pub highlight: Option<u32>,
    pub field: FrameField,
    /// Velocity arrows over the field.
    pub arrows: bool,
    pub cells: CellFill,
}

/// The fluid field a PNG frame shows as its colour map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrameField {
    /// |u|, from 0 to the frame's largest.
    #[default]
    Speed,
    /// u_x, symmetric about 0.
    Ux,
    /// u_y, symmetric about 0.
    Uy,
    /// p, symmetric about 0 (the pressure is defined up to a constant; the
    /// solvers fix its mean at 0).
    Pressure,
    /// ω = ∂u_y/∂x − ∂u_x/∂y, symmetric about 0.
    Vorticity,
}

impl FrameField {
    /// The field's name and symbol, for labels.
    pub fn describe(self) -> &'static str {
        match self {
            FrameField::Speed => "speed |u|",
            FrameField::Ux => "velocity u_x",
            FrameField::Uy => "velocity u_y",
            FrameField::Pressure => "pressure p",
            FrameField::Vorticity => "vorticity ω",
        }
    }
}

/// How a PNG frame fills the cells.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum CellFill {
    /// One neutral colour inside, the outline in red (or grey, see
    /// `highlight`).
    #[default]
    Neutral,
    /// The membrane coloured by its local strain, l/l0 − 1 of the springs
    /// next to each node, with its own colour bar.
    Strain,
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct TimeSetup {
    /// Δt \[s\]
    pub dt: f64,
    /// Stop time \[s\].
    pub stop: Option<f64>,
    pub max_steps: Option<u64>,
}

impl TimeSetup {
    /// The step count the stop criteria give (the smaller of the two).
    pub fn total_steps(&self) -> u64 {
        let by_time = self
            .stop
            .map(|t| (t / self.dt - 1e-9).ceil().max(0.0) as u64);
        match (by_time, self.max_steps) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) => a,
            (None, Some(b)) => b,
            (None, None) => 0,
        }
    }
}

/// A validated scenario in SI.
#[derive(Clone, Debug, Serialize)]
pub struct Setup {
    pub name: String,
    pub description: String,
    /// The file it came from.
    pub file: PathBuf,
    /// The scenario text with overrides applied (written to `scenario.ron`).
    #[serde(skip)]
    pub text: String,
    /// The `--set` arguments applied, in order.
    pub overrides: Vec<String>,
    pub units: UnitsReport,
    pub domain: Domain,
    pub fluid: FluidModel,
    /// What the window follows, when it moves.
    pub window: Option<Follow>,
    pub bodies: Vec<Body>,
    pub time: TimeSetup,
    pub outputs: OutputsSetup,
    pub nan_check: bool,
    /// Stability estimates: name → largest stable Δt \[s\].
    pub stability: BTreeMap<String, f64>,
}

/// The name of the explicit immersed-boundary estimate in `Setup::stability`
/// (a fluid system with `coupling: Implicit` is not bound by it:
/// `System::lifted_limits`).
pub const IB_ESTIMATE: &str = "immersed boundary (explicit membrane forces, an estimate)";
/// The name of the advection estimate: past it `NavierStokesStep` needs more
/// than its default 1000 sub-steps of CFL 0.5 and fails.
pub const CFL_ESTIMATE: &str =
    "advection (1000 sub-steps of CFL 0.5 at the largest undisturbed speed)";

/// Bytes one grid node costs in a fluid model: the fields, the solvers'
/// work arrays and the fast solvers' factors. Measured: 378 B per node for
/// Navier–Stokes on grids of 5e4 to 2e5 nodes (peak RSS); 450 leaves room.
const FLUID_BYTES_PER_NODE: u128 = 450;
/// The free-draining model keeps only the grid's velocity and force.
const FREE_DRAINING_BYTES_PER_NODE: u128 = 64;
/// A membrane node: positions, velocities, forces, rest shape, diagnostics.
const MEMBRANE_BYTES_PER_NODE: u128 = 256;
/// A rigid particle's dense multiplier block, at its largest
/// (`GREEN_MAX_POINTS` points, packed).
const PARTICLE_BYTES: u128 = 8 << 20;
/// The program itself, its tables and buffers.
const BASE_BYTES: u128 = 16 << 20;

impl Setup {
    /// The memory the run will take, estimated before anything is
    /// allocated \[bytes\]: per grid node, per membrane node, per particle,
    /// and a PNG frame. Saturates at `u64::MAX`.
    pub fn memory_estimate(&self) -> u64 {
        let grid: u128 = self.domain.cells.iter().map(|c| *c as u128 + 1).product();
        let per_node = match self.fluid {
            FluidModel::FreeDraining { .. } => FREE_DRAINING_BYTES_PER_NODE,
            _ => FLUID_BYTES_PER_NODE,
        };
        let mut bytes = BASE_BYTES + grid * per_node;
        for b in &self.bodies {
            bytes += match b {
                Body::Cell(c) => c.nodes as u128 * MEMBRANE_BYTES_PER_NODE,
                Body::Particle(_) => PARTICLE_BYTES,
            };
        }
        if let Some(png) = &self.outputs.png {
            let aspect = self.domain.size.y / self.domain.size.x;
            let height = (f64::from(png.width) * aspect).ceil().min(1e9) as u128;
            bytes += 8 * u128::from(png.width) * height;
        }
        u64::try_from(bytes).unwrap_or(u64::MAX)
    }
}

/// The conversion factors used, for the record.
#[derive(Clone, Debug, Serialize)]
pub struct UnitsReport {
    pub length: f64,
    pub time: f64,
    pub velocity: f64,
    pub rate: f64,
    pub density: f64,
    pub viscosity: f64,
    pub force: f64,
    /// The units' names, for printing values in the scenario's units.
    pub names: crate::units::UnitNames,
}

impl UnitsReport {
    /// An SI value of `dim` in the scenario's units, to four significant
    /// figures, with its unit: `80 µm`, `1e-5 ms`, `0.012 g/(cm s)`.
    pub fn show(&self, dim: crate::units::Dim, si: f64) -> String {
        let unit = self.names.of_dim(dim);
        let v = crate::units::round_sig(si / self.factor(dim), 4);
        if unit.is_empty() {
            v
        } else {
            format!("{v} {unit}")
        }
    }

    /// An SI value of `dim` in the scenario's units, as a number.
    pub fn value(&self, dim: crate::units::Dim, si: f64) -> String {
        crate::units::round_sig(si / self.factor(dim), 4)
    }

    /// The record of the resolved factors `u` and the units' `names`.
    pub fn new(u: &crate::units::Units, names: crate::units::UnitNames) -> Self {
        UnitsReport {
            length: u.length,
            time: u.time,
            velocity: u.velocity,
            rate: u.rate,
            density: u.density,
            viscosity: u.viscosity,
            force: u.force,
            names,
        }
    }

    /// The factor that turns a scenario value of `dim` into SI.
    pub fn factor(&self, dim: crate::units::Dim) -> f64 {
        crate::units::Units {
            length: self.length,
            time: self.time,
            velocity: self.velocity,
            rate: self.rate,
            density: self.density,
            viscosity: self.viscosity,
            force: self.force,
        }
        .factor(dim)
    }
}

#[cfg(test)]
mod tests {
    use super::Schedule;

    /// The steps (of Δt = 1e-5 s from t = 0) at which `s` is due, to step `n`.
    fn due_steps(s: &Schedule, n: u64) -> Vec<u64> {
        let dt = 1e-5;
        (1..=n).filter(|&k| s.due(k, k as f64 * dt, dt)).collect()
    }

    /// Each listed time is met exactly once, by the step ending at it or
    /// first after it; a time on a step boundary (within round-off of
    /// k Δt) belongs to that step, not the next.
    #[test]
    fn times_are_each_due_once_at_the_first_step_reaching_them() {
        let s = Schedule::Times(vec![1e-5, 1.8e-4, 1.85e-4, 3.0e-4, 5.37e-4]);
        assert_eq!(due_steps(&s, 100), vec![1, 18, 19, 30, 54]);
    }

    /// `Time(every)` and the equivalent list agree.
    #[test]
    fn a_regular_list_matches_time_every() {
        let list = Schedule::Times((1..=12).map(|k| k as f64 * 2.5e-5).collect());
        let every = Schedule::Time(2.5e-5);
        assert_eq!(due_steps(&list, 30), due_steps(&every, 30));
    }
}
