//! The scenario file format, as written (file units). See `scenarios/README.md`.
//!
//! Every struct rejects unknown fields. Values carry the file's units; they are
//! converted to SI once, in `super::resolve`.

use std::collections::BTreeMap;

use glam::DVec2;
use serde::Deserialize;

use crate::setup::{CellFill, FrameField};
use crate::units::UnitsSpec;

fn yes() -> bool {
    true
}

/// `Scenario(name: ..., domain: ..., fluid: ..., time: ..., ...)`
#[derive(Debug, Deserialize)]
#[serde(rename = "Scenario", deny_unknown_fields)]
pub struct ScenarioFile {
    /// Names the default output folder `out/<name>/`.
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Units of the numbers below; SI when absent.
    #[serde(default)]
    pub units: UnitsSpec,
    pub domain: DomainSpec,
    pub fluid: FluidSpec,
    /// A window that moves with a cell (docs/method.md §9); fixed when absent.
    #[serde(default)]
    pub window: WindowSpec,
    /// Named membrane materials, used by cells.
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialSpec>,
    #[serde(default)]
    pub bodies: Vec<BodySpec>,
    /// Start from the fluid model's default pipeline (true) or from nothing.
    #[serde(default = "yes")]
    pub default_systems: bool,
    /// Systems added to (or replacing, by name, those of) the default pipeline.
    /// Each entry is `Name` or `Name(param: value, ...)`; they are built by the
    /// registry from the file text, so this only checks the list's shape.
    #[serde(default)]
    pub systems: Vec<serde::de::IgnoredAny>,
    pub time: TimeSpec,
    #[serde(default)]
    pub outputs: OutputsSpec,
    /// Check every system's writes for non-finite values (default true).
    #[serde(default = "yes")]
    pub nan_check: bool,
}

/// `domain: (size: (L, H), h: ..., periodic: (true, false))`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// L × H \[length\]
    pub size: DVec2,
    /// Grid spacing h \[length\]; L/h and H/h must be whole numbers.
    pub h: f64,
    /// Periodic in (x, y); a non-periodic direction has walls.
    #[serde(default)]
    pub periodic: (bool, bool),
    /// Lower-left corner \[length\].
    #[serde(default)]
    pub origin: DVec2,
}

/// What the computational window follows (docs/method.md §9).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum WindowSpec {
    /// The window stays where it is.
    #[default]
    Fixed,
    /// The window moves right with the centroid of cell `cell` (the index
    /// among the scenario's cells, compound vesicles included, from 0).
    FollowCell { cell: usize },
    /// The window moves right with the interface of `flow: Interface(speed:
    /// U)`, which starts at its right end: its right end is the interface
    /// (within 2h).
    FollowInterface,
}

/// The fluid model.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum FluidSpec {
    /// No fluid solve: each membrane node moves at its force divided by `drag`
    /// (overdamped, free-draining dynamics). The grid stays at rest.
    FreeDraining {
        /// γ \[viscosity\]: drag per unit length, node velocity = force / γ.
        drag: f64,
    },
    /// Steady Stokes each step (docs/method.md §7a without particles): −µΔu + ∇p = f, ∇·u = 0.
    Stokes {
        /// µ \[viscosity\]
        #[serde(alias = "mu")]
        viscosity: f64,
        #[serde(default)]
        flow: FlowSpec,
        #[serde(default)]
        left: LeftSpec,
        #[serde(default)]
        initial: InitialSpec,
        /// The saddle solver of the fluid-step system (`Uzawa`, `Direct`),
        /// unless its entry in `systems` names its own.
        #[serde(default)]
        solver: Option<crate::fluid::Solver>,
    },
    /// Navier–Stokes by the Lie scheme of docs/method.md §7b: advection (wave-like
    /// equation method), then a quasi-Stokes problem.
    NavierStokes {
        /// ρ \[density\]
        #[serde(alias = "rho")]
        density: f64,
        /// µ \[viscosity\]
        #[serde(alias = "mu")]
        viscosity: f64,
        #[serde(default)]
        flow: FlowSpec,
        #[serde(default)]
        left: LeftSpec,
        #[serde(default)]
        initial: InitialSpec,
        /// The saddle solver of the fluid-step system (`Uzawa`, `Direct`),
        /// unless its entry in `systems` names its own.
        #[serde(default)]
        solver: Option<crate::fluid::Solver>,
    },
}

/// The undisturbed flow: it sets the walls, the Dirichlet ends and (with
/// `initial: Undisturbed`) the initial field.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum FlowSpec {
    /// Walls and fluid at rest.
    #[default]
    Rest,
    /// u = γ̇ (y − H/2): walls at ∓γ̇H/2.
    Shear {
        /// γ̇ \[rate\]
        rate: f64,
    },
    /// u = 4U y(H − y)/H², walls at rest; driven by a body force 8µU/H² when
    /// x is periodic, by the Dirichlet ends otherwise.
    Poiseuille {
        /// U \[velocity\], the centre-line speed.
        centre_speed: f64,
    },
    /// u = U everywhere, the walls sliding at U: a plug flow that carries
    /// bodies without deforming them (tests of the moving window).
    Uniform {
        /// U \[velocity\]
        speed: f64,
    },
    /// A flat interface advancing at U: the right end moves the fluid at U,
    /// the walls are at rest (seed §3.3.2, with `left: DoNothing` and
    /// `window: FollowInterface`).
    Interface {
        /// U \[velocity\]
        speed: f64,
    },
}

/// The left end of a domain that is not periodic in x.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum LeftSpec {
    /// The undisturbed flow's velocity.
    #[default]
    Dirichlet,
    /// Do-nothing: µ∂u/∂n − p n = 0.
    DoNothing,
}

/// The initial velocity field.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum InitialSpec {
    /// The undisturbed flow everywhere.
    #[default]
    Undisturbed,
    /// At rest except the Dirichlet nodes (start-up flows).
    Rest,
}

/// Membrane elastic constants \[force\]; the defaults are the seed's (docs/method.md §2).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// k_l \[force\], eq. 3.2.6
    #[serde(alias = "kl", default = "MaterialSpec::kl")]
    pub stretch_stiffness: f64,
    /// k_b \[force\], eq. 3.2.7
    #[serde(alias = "kb", default = "MaterialSpec::kb")]
    pub bending_stiffness: f64,
    /// k_s \[force\], eq. 3.2.9
    #[serde(alias = "ks", default = "MaterialSpec::ks")]
    pub area_stiffness: f64,
}

impl MaterialSpec {
    fn kl() -> f64 {
        5e-8
    }
    fn kb() -> f64 {
        5e-10
    }
    fn ks() -> f64 {
        1e-5
    }
}

fn default_nodes() -> usize {
    76
}

fn no_stretch() -> (f64, f64) {
    (1.0, 1.0)
}

fn half() -> f64 {
    0.5
}

fn angle_jitter() -> f64 {
    0.2
}

fn one_u64() -> u64 {
    1
}

fn one() -> f64 {
    1.0
}

/// A body placed at the start.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum BodySpec {
    /// A membrane generated from the N-gon in the circle of radius R0, shrunk to
    /// the swelling ratio s* (docs/method.md §3).
    Cell {
        /// A key of `materials`.
        material: String,
        /// R0 \[length\]
        radius: f64,
        /// N, the number of nodes (and springs).
        #[serde(default = "default_nodes")]
        nodes: usize,
        /// s* = se / (π R0²), in (0, 1].
        #[serde(alias = "s_star", default = "one")]
        swelling_ratio: f64,
        /// Centroid \[length\].
        centre: DVec2,
        /// Rotation of the rest shape \[rad\].
        #[serde(default)]
        angle: f64,
        /// Initial deformation: the rest shape scaled by (sx, sy) along its
        /// own axes before it is rotated (a stretched ring relaxes back).
        #[serde(default = "no_stretch")]
        stretch: (f64, f64),
    },
    /// A compound vesicle (docs/method.md §8, seed §2.3.2): a cell generated as
    /// `Cell` with a rigid disk at its centre whose area is `filling_fraction`
    /// times the membrane's enclosed area.
    CompoundVesicle {
        /// A key of `materials`.
        material: String,
        /// R0 \[length\]
        radius: f64,
        #[serde(default = "default_nodes")]
        nodes: usize,
        #[serde(alias = "s_star", default = "one")]
        swelling_ratio: f64,
        /// φ = particle area / enclosed area, in (0, 0.9).
        #[serde(alias = "phi")]
        filling_fraction: f64,
        /// Centre of the vesicle and of its particle \[length\].
        centre: DVec2,
        /// Rotation of the membrane's rest shape \[rad\].
        #[serde(default)]
        angle: f64,
        /// ρs \[density\] of the particle; 1000 kg/m³ when absent.
        #[serde(default)]
        particle_density: Option<f64>,
    },
    /// `count` cells generated as `Cell` (no stretch), placed in a grid of
    /// `rows` × `columns` slots tiling `region`: the slots that get a cell
    /// are drawn by `seed`, and each cell is turned by up to `angle_jitter`
    /// and moved within its slot by up to `jitter` of its free margin, so
    /// no two cells overlap. Deterministic: the same fields give the same
    /// placement on every machine.
    CellArray {
        material: String,
        /// R0 \[length\]
        radius: f64,
        #[serde(default = "default_nodes")]
        nodes: usize,
        #[serde(alias = "s_star", default = "one")]
        swelling_ratio: f64,
        /// Lower-left and upper-right corners \[length\].
        region: (DVec2, DVec2),
        rows: usize,
        columns: usize,
        /// Cells placed (default: one per slot).
        #[serde(default)]
        count: Option<usize>,
        /// Fraction of each slot's free margin a centre may move by, in [0, 1] (default 0.5).
        #[serde(default = "half")]
        jitter: f64,
        /// Largest rotation of a cell \[rad\] (default 0.2).
        #[serde(default = "angle_jitter")]
        angle_jitter: f64,
        /// Seed of the draws (SplitMix64).
        #[serde(default = "one_u64")]
        seed: u64,
    },
    /// A rigid particle.
    Particle {
        shape: ShapeSpec,
        /// G \[length\]
        centre: DVec2,
        /// θ \[rad\]
        #[serde(default)]
        angle: f64,
        /// ρs \[density\]; 1000 kg/m³ (water, plasma) when absent.
        #[serde(default)]
        density: Option<f64>,
    },
}

/// A rigid particle's shape \[length\].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ShapeSpec {
    Disk { radius: f64 },
    Ellipse { semi_major: f64, semi_minor: f64 },
}

/// `time: (dt: ..., stop: ...)`: at least one of `stop` and `max_steps`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Δt \[time\]
    pub dt: f64,
    /// Simulated time to stop at \[time\].
    #[serde(default)]
    pub stop: Option<f64>,
    /// Steps to stop after.
    #[serde(default)]
    pub max_steps: Option<u64>,
}

/// How often an output is written.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub enum Every {
    Steps(u64),
    /// Simulated time \[time\].
    Time(f64),
    /// At these simulated times \[time\], ascending (a frame at each of a
    /// paper's figure times, say).
    Times(Vec<f64>),
}

/// `outputs: (csv: (every: Steps(100)), vtk: ..., png: ...)`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputsSpec {
    /// cells.csv, particles.csv, domain.csv (default every 100 steps).
    #[serde(default = "OutputsSpec::csv_default")]
    pub csv: Option<FrameSpec>,
    /// VTK XML frames (off by default).
    #[serde(default)]
    pub vtk: Option<FrameSpec>,
    /// PNG frames (off by default).
    #[serde(default)]
    pub png: Option<PngSpec>,
    /// Each cell's rest shape as `rest_shape_<cell>.png` with its dimensions,
    /// and all of them in `rest_shapes.json`, written once at the start.
    #[serde(default)]
    pub rest_shapes: bool,
    /// `checkpoint.bin`, the state to continue from with `run --resume`
    /// (default: every 10 minutes of wall time, and at the end).
    #[serde(default)]
    pub checkpoint: Option<FrameSpec>,
}

impl OutputsSpec {
    fn csv_default() -> Option<FrameSpec> {
        Some(FrameSpec {
            every: Every::Steps(100),
        })
    }
}

impl Default for OutputsSpec {
    fn default() -> Self {
        OutputsSpec {
            csv: Self::csv_default(),
            vtk: None,
            png: None,
            rest_shapes: false,
            checkpoint: None,
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSpec {
    pub every: Every,
}

fn default_width() -> u32 {
    1200
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PngSpec {
    pub every: Every,
    /// Image width in pixels; the height follows the domain's aspect ratio.
    #[serde(default = "default_width")]
    pub width: u32,
    /// Draw this cell (index among the cells, from 0) in red and the
    /// others in grey, to follow it (the seed's "red" cell); all red when absent.
    #[serde(default)]
    pub highlight: Option<usize>,
    /// The colour map: `Speed` (default), `Ux`, `Uy`, `Pressure` or `Vorticity`.
    #[serde(default)]
    pub field: FrameField,
    /// Velocity arrows over the field (default false).
    #[serde(default)]
    pub arrows: bool,
    /// The cells: `Neutral` (default) or `Strain` (the membrane coloured
    /// by its local stretch, with a second colour bar).
    #[serde(default)]
    pub cells: CellFill,
}
