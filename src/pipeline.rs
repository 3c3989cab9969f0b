//! Systems and the scheduled pipeline that runs them, timing each one.
//!
//! A step runs the stages in a fixed order; within a stage, systems run in
//! insertion order. Parallelism lives inside systems (rayon), never between
//! them, so the order of every floating-point operation is fixed. After each
//! system the pipeline checks that what it declares it writes is finite, so a
//! blow-up is reported by the system that caused it.

use std::fmt;
use std::time::Instant;

use glam::DVec2;
use hecs::World;
use rayon::prelude::*;
use serde::Serialize;

use crate::components::{CellId, Membrane, ParticleId, RigidParticle};
use crate::error::SimError;
use crate::fluid::parallel::PAR_ELEMS;
use crate::resources::Resources;

/// The stages of a step, in run order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum Stage {
    ClearForces,
    Forces,
    Spread,
    Fluid,
    Interpolate,
    Integrate,
    Domain,
    Diagnostics,
}

impl Stage {
    pub const ALL: [Stage; 8] = [
        Stage::ClearForces,
        Stage::Forces,
        Stage::Spread,
        Stage::Fluid,
        Stage::Interpolate,
        Stage::Integrate,
        Stage::Domain,
        Stage::Diagnostics,
    ];
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

/// Parts of the state a system reads or writes ([`System::reads`],
/// [`System::writes`]): the contract a test holds every built-in system to
/// (run alone, it changes nothing outside `writes()`, and what it writes
/// does not depend on anything outside `reads()`). The finite check after a
/// system looks only at what it writes. The clock, `Params` and the
/// membranes' rest data (rest length, target area, radius, material) are
/// read-only for every system and not listed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Access(u16);

impl Access {
    pub const NOTHING: Access = Access(0);
    /// Membrane node positions.
    pub const MEMBRANE_POSITIONS: Access = Access(1);
    /// Membrane node velocities.
    pub const MEMBRANE_VELOCITIES: Access = Access(1 << 1);
    /// Membrane force accumulators.
    pub const MEMBRANE_FORCES: Access = Access(1 << 2);
    /// Rigid particle pose and velocities (centre, angle, V, ω).
    pub const PARTICLE_MOTION: Access = Access(1 << 3);
    /// Rigid particle loads (force and torque accumulators).
    pub const PARTICLE_LOADS: Access = Access(1 << 4);
    /// The grid velocity.
    pub const FLUID_VELOCITY: Access = Access(1 << 5);
    /// The grid pressure.
    pub const FLUID_PRESSURE: Access = Access(1 << 6);
    /// The grid force density.
    pub const FLUID_FORCE: Access = Access(1 << 7);
    /// The window: the domain's origin and shifts.
    pub const DOMAIN: Access = Access(1 << 8);
    /// Which bodies exist (spawned or despawned during the run).
    pub const BODIES: Access = Access(1 << 9);
    /// Counters, series and the stop request (diagnostics for the outputs).
    pub const DIAGNOSTICS: Access = Access(1 << 10);

    /// Every membrane array.
    pub const MEMBRANES: Access = Access(0b111);
    /// Every particle field.
    pub const PARTICLES: Access = Access(0b11 << 3);
    /// Every grid field.
    pub const FLUID: Access = Access(0b111 << 5);
    pub const ALL: Access = Access((1 << 11) - 1);

    /// Whether every part of `other` is in `self`.
    pub fn contains(self, other: Access) -> bool {
        self.0 & other.0 == other.0
    }

    /// Whether `self` and `other` share a part.
    pub fn intersects(self, other: Access) -> bool {
        self.0 & other.0 != 0
    }

    /// The named parts, for messages.
    pub fn names(self) -> Vec<&'static str> {
        const NAMES: [&str; 11] = [
            "membrane positions",
            "membrane velocities",
            "membrane forces",
            "particle motion",
            "particle loads",
            "fluid velocity",
            "fluid pressure",
            "fluid force",
            "domain",
            "bodies",
            "diagnostics",
        ];
        (0..11)
            .filter(|k| self.0 & (1 << k) != 0)
            .map(|k| NAMES[k])
            .collect()
    }
}

impl std::ops::BitOr for Access {
    type Output = Access;
    fn bitor(self, o: Access) -> Access {
        Access(self.0 | o.0)
    }
}

/// A force system's linearisation on one membrane: what the semi-implicit
/// coupling (`crate::coupling`) asks of a force system (through
/// [`System::jacobian`]).
pub trait MembraneJacobian: Sync {
    /// Adds K v to `out`, K the linearisation of the force the system's
    /// `run` adds to `m.forces` with respect to `m.positions`, at the
    /// membrane's current positions, along the node displacements `v`:
    /// linear in `v`, depending on nothing but `m` and `v`, symmetric and
    /// negative semi-definite (so that I − Δt Sᵀ L⁻¹ S K, which the
    /// coupling solves, is definite). The exact Jacobian ∂F/∂X where it is
    /// so; else its negative semi-definite part (the built-in springs drop
    /// a compressed spring's transverse term, the area penalty its
    /// pressure-like term): what is dropped stays explicit. Not a
    /// difference quotient.
    fn add_jvp(&self, m: &Membrane, v: &[DVec2], out: &mut [DVec2]);
}

/// The force systems that ran before a fluid system, as its coupling sees
/// them: the linearisations of those that have one, and the names of those
/// that have none (their force is taken explicitly).
#[derive(Default)]
pub struct Linearised<'a> {
    pub jacobians: Vec<&'a dyn MembraneJacobian>,
    /// The names of the systems of `jacobians`, in order.
    pub implicit: Vec<&'static str>,
    pub explicit: Vec<&'static str>,
}

/// What a system sees while it runs: the world and the resources, and for
/// a fluid-stage system the force systems' linearisations.
pub struct StepCtx<'a> {
    pub world: &'a mut World,
    pub res: &'a mut Resources,
    /// The force stage's linearisations (empty outside the fluid stage).
    pub forces: Linearised<'a>,
    items: u64,
}

impl<'a> StepCtx<'a> {
    pub fn new(world: &'a mut World, res: &'a mut Resources) -> Self {
        StepCtx {
            world,
            res,
            forces: Linearised::default(),
            items: 0,
        }
    }

    /// Reports `n` items processed (nodes, grid points): the timing table's throughput.
    pub fn processed(&mut self, n: usize) {
        self.items += n as u64;
    }
}

/// One unit of work in the step.
///
/// The contract:
/// - `setup` runs once, after every body is spawned and the resources are
///   built, before the first step and before `load_state`; it may build
///   caches (factorisations) from them and refuse a setting that cannot run.
/// - `run` runs once a step, in its stage, after every system of the
///   stages before. It changes only what [`System::writes`] lists, and what
///   it writes depends only on what [`System::reads`] lists (and on its own
///   carried state). Force systems only add (`+=`) to force accumulators;
///   `ClearForces` zeroes them.
/// - `save_state` covers everything `run` keeps from one step to the next
///   beside the world and the resources, so that a resumed run is bit for
///   bit an uninterrupted one.
pub trait System: Send {
    /// The name used in scenario files, timers and benches.
    fn name(&self) -> &'static str;

    /// Called once, after every body is spawned and before the first step.
    fn setup(&mut self, _world: &mut World, _res: &mut Resources) -> Result<(), SimError> {
        Ok(())
    }

    /// One step's work.
    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError>;

    /// A force system's Jacobian–vector product, for the semi-implicit
    /// coupling (the default: none, and the coupling takes this system's
    /// force explicitly, at Xⁿ). A plug-in force provides one by
    /// implementing [`MembraneJacobian`] and returning `Some(self)`.
    fn jacobian(&self) -> Option<&dyn MembraneJacobian> {
        None
    }

    /// The stability estimates of `Setup::stability` (by name) that this
    /// system's scheme is not bound by, so that `check` and `run` do not
    /// warn about a Δt past them (the default: none).
    fn lifted_limits(&self) -> &'static [&'static str] {
        &[]
    }

    /// What `run` may read of the world and the resources. Its writes
    /// must not depend on anything else (the default: everything).
    fn reads(&self) -> Access {
        Access::ALL
    }

    /// What `run` may change (checked for non-finite values after it
    /// runs); it must change nothing else (the default: everything).
    fn writes(&self) -> Access {
        Access::ALL
    }

    /// The bytes `setup` will allocate beyond the grid, the membranes and
    /// the particles that [`crate::setup::Setup::memory_estimate`] counts
    /// (a solver's factorisation), estimated before anything is allocated
    /// so that a run too large for the machine is refused up front (the
    /// default: nothing).
    fn memory_estimate(&self, _setup: &crate::setup::Setup) -> u64 {
        0
    }

    /// What the system carries from one step to the next beside the world
    /// and the resources (warm starts, histories), for checkpoints. A system
    /// whose `run` depends on anything it kept from earlier steps must save
    /// it here, or a resumed run will differ from an uninterrupted one.
    fn save_state(&self) -> crate::state::State {
        crate::state::State::new()
    }

    /// Restores what [`System::save_state`] saved (called after `setup`).
    fn load_state(&mut self, _state: &crate::state::State) -> Result<(), String> {
        Ok(())
    }
}

/// Wall time, calls and items processed of one system.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Timing {
    pub calls: u64,
    pub seconds: f64,
    pub items: u64,
}

impl Timing {
    fn add(&mut self, seconds: f64, items: u64) {
        self.calls += 1;
        self.seconds += seconds;
        self.items += items;
    }
}

struct Entry {
    stage: Stage,
    system: Box<dyn System>,
    /// The resolved parameters, for `check` and summary.json.
    params: String,
    timing: Timing,
}

/// The ordered systems of a simulation.
pub struct Pipeline {
    entries: Vec<Entry>,
    /// Check for non-finite values after each system (on by default).
    pub nan_check: bool,
    nan_timing: Timing,
}

impl Default for Pipeline {
    fn default() -> Self {
        Pipeline {
            entries: Vec::new(),
            nan_check: true,
            nan_timing: Timing::default(),
        }
    }
}

/// One row of the timing table.
#[derive(Clone, Debug, Serialize)]
pub struct TimingRow {
    pub system: String,
    pub stage: Option<Stage>,
    #[serde(flatten)]
    pub timing: Timing,
}

impl Pipeline {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `system` at the end of `stage`.
    pub fn add(&mut self, stage: Stage, system: Box<dyn System>, params: String) {
        let at = self
            .entries
            .iter()
            .position(|e| e.stage > stage)
            .unwrap_or(self.entries.len());
        self.entries.insert(
            at,
            Entry {
                stage,
                system,
                params,
                timing: Timing::default(),
            },
        );
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Names in run order.
    pub fn names(&self) -> Vec<&'static str> {
        self.entries.iter().map(|e| e.system.name()).collect()
    }

    pub fn contains(&self, name: &str) -> bool {
        self.entries.iter().any(|e| e.system.name() == name)
    }

    /// `(stage, name, params)` in run order.
    pub fn schedule(&self) -> Vec<(Stage, &'static str, &str)> {
        self.entries
            .iter()
            .map(|e| (e.stage, e.system.name(), e.params.as_str()))
            .collect()
    }

    pub fn setup(&mut self, world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        for e in &mut self.entries {
            e.system.setup(world, res)?;
        }
        Ok(())
    }

    /// Runs every system once, in order. The clock is advanced by the caller.
    pub fn run_step(&mut self, world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        for k in 0..self.entries.len() {
            let (before, rest) = self.entries.split_at_mut(k);
            let e = &mut rest[0];
            let t0 = Instant::now();
            let mut ctx = StepCtx::new(world, res);
            if e.stage == Stage::Fluid {
                ctx.forces = linearised(before);
            }
            e.system.run(&mut ctx)?;
            let items = ctx.items;
            e.timing.add(t0.elapsed().as_secs_f64(), items);
            if self.nan_check {
                let t1 = Instant::now();
                check_finite(world, res, e.system.writes(), e.system.name())?;
                self.nan_timing.add(t1.elapsed().as_secs_f64(), 0);
            }
        }
        Ok(())
    }

    /// Every system's carried state and timing, keyed by its position and name.
    pub fn save_state(&self) -> crate::state::State {
        let mut s = crate::state::State::new();
        for (k, e) in self.entries.iter().enumerate() {
            let key = format!("{k}.{}", e.system.name());
            s.nest(&key, e.system.save_state());
            let t = e.timing;
            s.put(
                format!("{key}.timing"),
                vec![t.calls as f64, t.seconds, t.items as f64],
            );
        }
        s
    }

    /// Restores [`Pipeline::save_state`]; the pipeline must be the one saved
    /// (the same scenario).
    pub fn load_state(&mut self, s: &crate::state::State) -> Result<(), String> {
        for (k, e) in self.entries.iter_mut().enumerate() {
            let key = format!("{k}.{}", e.system.name());
            e.system
                .load_state(&s.sub(&key))
                .map_err(|m| format!("{}: {m}", e.system.name()))?;
            let t = s.get_len(&format!("{key}.timing"), Some(3))?;
            e.timing = Timing {
                calls: t[0] as u64,
                seconds: t[1],
                items: t[2] as u64,
            };
        }
        Ok(())
    }

    /// The force systems, split as a fluid system's coupling sees them:
    /// those with a linearisation ([`System::jacobian`]) and those without.
    pub fn force_linearisation(&self) -> Linearised<'_> {
        linearised(&self.entries)
    }

    /// The stability estimates some system lifts, each with the system's name.
    pub fn lifted_limits(&self) -> Vec<(&'static str, &'static str)> {
        self.entries
            .iter()
            .flat_map(|e| {
                e.system
                    .lifted_limits()
                    .iter()
                    .map(|l| (*l, e.system.name()))
            })
            .collect()
    }

    /// The systems' [`System::memory_estimate`]s, summed.
    pub fn memory_estimate(&self, setup: &crate::setup::Setup) -> u64 {
        self.entries
            .iter()
            .map(|e| e.system.memory_estimate(setup))
            .fold(0, u64::saturating_add)
    }

    /// Per-system timing in run order, then the finite check.
    pub fn timings(&self) -> Vec<TimingRow> {
        let mut rows: Vec<TimingRow> = self
            .entries
            .iter()
            .map(|e| TimingRow {
                system: e.system.name().to_string(),
                stage: Some(e.stage),
                timing: e.timing,
            })
            .collect();
        if self.nan_check {
            rows.push(TimingRow {
                system: "NanCheck".into(),
                stage: None,
                timing: self.nan_timing,
            });
        }
        rows
    }
}

impl fmt::Display for Pipeline {
    /// The schedule, one system per line: `stage  name  params`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, (stage, name, params)) in self.schedule().into_iter().enumerate() {
            writeln!(
                f,
                "{:>3}. {:<12} {:<22} {}",
                i + 1,
                stage.to_string(),
                name,
                params
            )?;
        }
        if self.nan_check {
            writeln!(f, "     (NanCheck after each system)")?;
        }
        Ok(())
    }
}

/// The force stage's linearisations among `entries`.
fn linearised(entries: &[Entry]) -> Linearised<'_> {
    let mut out = Linearised::default();
    for e in entries.iter().filter(|e| e.stage == Stage::Forces) {
        match e.system.jacobian() {
            Some(j) => {
                out.jacobians.push(j);
                out.implicit.push(e.system.name());
            }
            None => out.explicit.push(e.system.name()),
        }
    }
    out
}

/// The sum of every component of `f`, in tasks of `PAR_ELEMS` nodes each
/// summed in four partial sums (not one chain of dependent adds), the
/// tasks' sums added in order.
fn finite_sum(f: &[DVec2]) -> f64 {
    let lanes = |f: &[DVec2]| {
        let mut acc = [0.0_f64; 4];
        let mut chunks = f.chunks_exact(2);
        for c in &mut chunks {
            acc[0] += c[0].x;
            acc[1] += c[0].y;
            acc[2] += c[1].x;
            acc[3] += c[1].y;
        }
        let rest: f64 = chunks.remainder().iter().map(|v| v.x + v.y).sum();
        acc.iter().sum::<f64>() + rest
    };
    let parts: Vec<f64> = f.par_chunks(PAR_ELEMS).map(lanes).collect();
    parts.iter().sum()
}

/// Finds the first non-finite value among what `writes` covers.
pub fn check_finite(
    world: &mut World,
    res: &Resources,
    writes: Access,
    system: &str,
) -> Result<(), SimError> {
    let fail = |entity: String| SimError::NonFinite {
        system: system.to_string(),
        entity,
        step: res.clock.step,
    };
    if writes.intersects(Access::MEMBRANES) {
        let arrays = [
            Access::MEMBRANE_POSITIONS,
            Access::MEMBRANE_VELOCITIES,
            Access::MEMBRANE_FORCES,
        ]
        .map(|a| writes.contains(a));
        for (id, m) in world.query_mut::<(&CellId, &Membrane)>() {
            let s: f64 = [&m.positions, &m.velocities, &m.forces]
                .into_iter()
                .zip(arrays)
                .filter(|(_, on)| *on)
                .flat_map(|(a, _)| a.iter())
                .map(|v| v.x + v.y)
                .sum();
            if !s.is_finite() {
                return Err(fail(format!("cell {}", id.0)));
            }
        }
    }
    if writes.intersects(Access::PARTICLES) {
        for (id, p) in world.query_mut::<(&ParticleId, &RigidParticle)>() {
            let s = p.centre.x
                + p.centre.y
                + p.angle
                + p.velocity.x
                + p.velocity.y
                + p.angular_velocity;
            if !s.is_finite() {
                return Err(fail(format!("particle {}", id.0)));
            }
        }
    }
    // only the fields the system writes (each is a pass over the grid,
    // after every system that writes it); a NaN or an infinity anywhere
    // makes the sum non-finite
    let fields = [
        (Access::FLUID_VELOCITY, &res.fluid.velocity),
        (Access::FLUID_FORCE, &res.fluid.force),
    ];
    for (access, field) in fields {
        if writes.intersects(access) && !finite_sum(field).is_finite() {
            return Err(fail("the fluid grid".to_string()));
        }
    }
    Ok(())
}
