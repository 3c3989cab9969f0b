//! The simulation: the world, the resources, the pipeline and the outputs.
//!
//! [`Simulation::step`] takes one step (the model); [`Simulation::run`] owns
//! the stop criteria, the output schedules, progress and interruption (the
//! simulation).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::DVec2;
use hecs::World;
use serde::Serialize;

use crate::components::{CellId, DomainShifter, Membrane, ParticleId, RigidParticle};
use crate::error::SimError;
use crate::pipeline::Pipeline;
use crate::resources::{Clock, Counter, Counters, FluidGrid, Params, Resources, TypeMap};
use crate::setup::{Body, FluidModel, Setup};
use crate::state::State;

/// A loaded scenario: its setup and its pipeline.
pub struct Loaded {
    pub setup: Setup,
    pub pipeline: Pipeline,
}

impl Loaded {
    /// The run's estimated memory \[bytes\]: the grid, membranes, particles
    /// and frames ([`Setup::memory_estimate`]) and what the systems' set-up
    /// allocates (a solver's factorisation).
    pub fn memory_estimate(&self) -> u64 {
        self.setup
            .memory_estimate()
            .saturating_add(self.pipeline.memory_estimate(&self.setup))
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Running,
    Done,
    Interrupted,
    /// A system ended the run before its stop time (the reason).
    Stopped(String),
    Failed(String),
}

/// A run's output writers ([`crate::output::Outputs`] is the built-in
/// set): sampled after each step on their own schedules, finished once.
pub trait OutputWriter {
    /// Whether these outputs continue a run whose first sample is written.
    fn is_resumed(&self) -> bool;
    /// Writes what is due after the step just taken (everything when `all`).
    fn sample(&mut self, sim: &Simulation, all: bool) -> Result<(), SimError>;
    /// Writes the end of the run (`status`): summary, last checkpoint.
    fn finish(&mut self, sim: &Simulation, status: &Status) -> Result<(), SimError>;
}

/// Told about each step (progress bars, loggers).
pub trait Observer {
    fn on_step(&mut self, _sim: &Simulation, _total_steps: u64) {}
    fn on_end(&mut self, _sim: &Simulation, _status: &Status) {}
}

impl Observer for () {}

/// A world of bodies, its resources and the pipeline that advances them.
pub struct Simulation {
    pub world: World,
    pub res: Resources,
    pub pipeline: Pipeline,
    pub setup: Setup,
    /// Wall time spent in `step` \[s\].
    pub wall_seconds: f64,
    /// This process's steps' wall times (not kept in checkpoints).
    pub step_times: StepTimes,
}

/// Step wall times in bins 1 % wide on a log scale from 1 µs: the median
/// step to within half a percent in a few kB, whatever the run's length.
/// The median is the figure to compare on a shared machine, where stalls
/// of other work move the mean (IB2d's timing harness, the peer measured
/// against, reports medians too).
#[derive(Default, Clone, Debug)]
pub struct StepTimes {
    bins: Vec<u64>,
    count: u64,
}

impl StepTimes {
    const FLOOR: f64 = 1e-6;
    const WIDTH: f64 = 1.01;

    pub fn record(&mut self, seconds: f64) {
        let i = if seconds > Self::FLOOR {
            ((seconds / Self::FLOOR).ln() / Self::WIDTH.ln()) as usize
        } else {
            0
        };
        if i >= self.bins.len() {
            self.bins.resize(i + 1, 0);
        }
        self.bins[i] += 1;
        self.count += 1;
    }

    /// The median step \[s\] (the geometric centre of its bin), or None
    /// before the first step.
    pub fn median(&self) -> Option<f64> {
        let half = self.count.div_ceil(2);
        let mut seen = 0;
        self.bins
            .iter()
            .position(|b| {
                seen += b;
                self.count > 0 && seen >= half
            })
            .map(|i| Self::FLOOR * Self::WIDTH.powf(i as f64 + 0.5))
    }
}

/// Starts the global worker pool with `threads` workers (0: rayon's
/// default, `RAYON_NUM_THREADS` or the core count), the calling thread
/// being the first of them. A step's parallel loops then start on the
/// thread that calls [`Simulation::step`] instead of being handed to a
/// pool thread and waited for: a wake-up of each thread a step, which the
/// 2-core machine's virtual cores make dear (docs/solver-measurements.md:
/// 4–10 % of the rubber band's step at 256² on two threads). The answer
/// does not change: the loops split their work the same way.
/// Fails if the global pool has been started already.
pub fn start_workers(threads: usize) -> Result<(), rayon::ThreadPoolBuildError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .use_current_thread()
        .build_global()
}

impl Simulation {
    /// Spawns the bodies and sets the systems up.
    pub fn new(loaded: Loaded) -> Result<Self, SimError> {
        let Loaded {
            setup,
            mut pipeline,
        } = loaded;
        let mut world = World::new();
        let (mut ncell, mut npart) = (0u32, 0u32);
        for b in &setup.bodies {
            match b {
                Body::Cell(c) => {
                    let n = c.positions.len();
                    world.spawn((
                        CellId(ncell),
                        Membrane {
                            positions: c.positions.clone(),
                            velocities: vec![DVec2::ZERO; n],
                            forces: vec![DVec2::ZERO; n],
                            rest_length: c.rest_shape.rest_length,
                            target_area: c.rest_shape.target_area,
                            radius: c.radius,
                            material: c.material,
                        },
                    ));
                    ncell += 1;
                }
                Body::Particle(p) => {
                    world.spawn((
                        ParticleId(npart),
                        RigidParticle::new(p.shape, p.centre, p.angle, p.density),
                    ));
                    npart += 1;
                }
            }
        }
        if let Some(follow) = setup.window {
            let x =
                crate::query::followed_x(&follow, &world, 0.0).ok_or_else(|| SimError::Setup {
                    system: "AdvanceDomain".into(),
                    message: format!("the window follows {follow:?}, which does not exist"),
                })?;
            world.spawn((DomainShifter {
                follow,
                anchor: x - setup.domain.origin.x,
            },));
        }
        let (params, fluid) = match &setup.fluid {
            FluidModel::FreeDraining { drag } => (
                Params {
                    drag: Some(*drag),
                    ..Params::default()
                },
                FluidGrid::at_rest(&setup.domain),
            ),
            FluidModel::Stokes {
                viscosity,
                boundary,
                undisturbed,
            } => (
                Params {
                    viscosity: *viscosity,
                    shear_rate: boundary.flow.shear_rate(),
                    ..Params::default()
                },
                FluidGrid::new(&setup.domain, *boundary, *undisturbed),
            ),
            FluidModel::NavierStokes {
                density,
                viscosity,
                boundary,
                undisturbed,
            } => (
                Params {
                    density: *density,
                    viscosity: *viscosity,
                    shear_rate: boundary.flow.shear_rate(),
                    drag: None,
                },
                FluidGrid::new(&setup.domain, *boundary, *undisturbed),
            ),
        };
        let mut res = Resources {
            clock: Clock {
                time: 0.0,
                step: 0,
                dt: setup.time.dt,
            },
            fluid,
            domain: setup.domain.clone(),
            params,
            counters: Counters::default(),
            stop: None,
            series: Default::default(),
            user: TypeMap::default(),
        };
        pipeline.setup(&mut world, &mut res)?;
        Ok(Simulation {
            world,
            res,
            pipeline,
            setup,
            wall_seconds: 0.0,
            step_times: StepTimes::default(),
        })
    }

    /// One step of every system, then the clock.
    pub fn step(&mut self) -> Result<(), SimError> {
        let t0 = Instant::now();
        // Run the step on a pool thread (in place where this thread is one,
        // `start_workers`): the systems' parallel loops then split work
        // among the workers instead of handing every loop over from a
        // thread outside the pool (a wake-up per loop).
        let (pipeline, world, res) = (&mut self.pipeline, &mut self.world, &mut self.res);
        let r = rayon::scope(|_| pipeline.run_step(world, res));
        let seconds = t0.elapsed().as_secs_f64();
        self.wall_seconds += seconds;
        self.step_times.record(seconds);
        r?;
        self.res.clock.step += 1;
        // t = n Δt, not a running sum, so long runs do not drift
        self.res.clock.time = self.res.clock.step as f64 * self.res.clock.dt;
        Ok(())
    }

    /// Steps until `steps` more have been taken (or an error).
    pub fn proceed(&mut self, steps: u64) -> Result<(), SimError> {
        for _ in 0..steps {
            self.step()?;
        }
        Ok(())
    }

    /// Runs to the stop criterion (or `max_steps`, when given, whichever the
    /// caller asks), sampling outputs on their schedules and stopping cleanly
    /// after the current step when `interrupt` is set.
    pub fn run(
        &mut self,
        total_steps: u64,
        mut outputs: Option<&mut dyn OutputWriter>,
        interrupt: &AtomicBool,
        observer: &mut dyn Observer,
    ) -> Result<Status, SimError> {
        if let Some(o) = outputs.as_deref_mut()
            && !o.is_resumed()
            && let Err(e) = o.sample(self, true)
        {
            return Err(self.failed(outputs, observer, e));
        }
        let mut status = Status::Done;
        while self.res.clock.step < total_steps {
            if interrupt.load(Ordering::SeqCst) {
                status = Status::Interrupted;
                break;
            }
            if let Err(e) = self.step() {
                return Err(self.failed(outputs, observer, e));
            }
            if let Some(o) = outputs.as_deref_mut()
                && let Err(e) = o.sample(self, false)
            {
                return Err(self.failed(outputs, observer, e));
            }
            observer.on_step(self, total_steps);
            if let Some(reason) = self.res.stop.take() {
                status = Status::Stopped(reason);
                break;
            }
        }
        if let Some(o) = outputs {
            o.finish(self, &status)?;
        }
        observer.on_end(self, &status);
        Ok(status)
    }

    /// Ends a run that failed with `e` (a system's error, or an output that
    /// could not be written): the outputs record the failure (the summary
    /// says `failed`; the last checkpoint is kept), best effort, since the
    /// disk may be what failed; then `e` is returned.
    fn failed(
        &mut self,
        outputs: Option<&mut dyn OutputWriter>,
        observer: &mut dyn Observer,
        e: SimError,
    ) -> SimError {
        let status = Status::Failed(e.to_string());
        if let Some(o) = outputs {
            let _ = o.finish(self, &status);
        }
        observer.on_end(self, &status);
        e
    }

    /// The whole state of the run (see [`crate::output::checkpoint`]).
    pub fn save_state(&self) -> State {
        let mut s = State::new();
        let r = &self.res;
        s.put("clock.step", vec![r.clock.step as f64]);
        s.put(
            "domain",
            vec![r.domain.origin.x, r.domain.origin.y, r.domain.shifts as f64],
        );
        s.put_vec2("fluid.velocity", &r.fluid.velocity);
        s.put_vec2("fluid.force", &r.fluid.force);
        s.put("fluid.pressure", r.fluid.pressure.clone());
        // the bodies still in the window (a moving window drops some)
        let (mut cells, mut particles) = (Vec::new(), Vec::new());
        self.for_each_cell(|id, _| cells.push(id.0 as f64));
        self.for_each_particle(|id, _| particles.push(id.0 as f64));
        s.put("cells", cells);
        s.put("particles", particles);
        self.for_each_cell(|id, m| {
            let k = format!("cell.{}", id.0);
            s.put_vec2(format!("{k}.positions"), &m.positions);
            s.put_vec2(format!("{k}.velocities"), &m.velocities);
            s.put_vec2(format!("{k}.forces"), &m.forces);
        });
        self.for_each_particle(|id, p| {
            s.put(
                format!("particle.{}", id.0),
                vec![
                    p.centre.x,
                    p.centre.y,
                    p.angle,
                    p.velocity.x,
                    p.velocity.y,
                    p.angular_velocity,
                    p.force.x,
                    p.force.y,
                    p.torque,
                ],
            );
        });
        for (name, c) in &r.counters.0 {
            s.put(
                format!("counter.{name}"),
                vec![c.last, c.sum, c.max, c.samples as f64],
            );
        }
        s.put("wall_seconds", vec![self.wall_seconds]);
        s.nest("systems", self.pipeline.save_state());
        s
    }

    /// Puts the run back in the state [`Simulation::save_state`] saved. The
    /// simulation must be built from the same scenario (same bodies, grid and
    /// pipeline); a mismatch is an error naming the section.
    pub fn restore(&mut self, s: &State) -> Result<(), String> {
        let step = s.get_len("clock.step", Some(1))?[0] as u64;
        let d = s.get_len("domain", Some(3))?;
        let r = &mut self.res;
        r.clock.step = step;
        r.clock.time = step as f64 * r.clock.dt;
        r.domain.origin = DVec2::new(d[0], d[1]);
        r.domain.shifts = d[2] as u64;
        s.fill_vec2("fluid.velocity", &mut r.fluid.velocity)?;
        s.fill_vec2("fluid.force", &mut r.fluid.force)?;
        let p = s.get_len("fluid.pressure", Some(r.fluid.pressure.len()))?;
        r.fluid.pressure.copy_from_slice(p);
        // despawn the bodies the window had dropped (absent lists: none dropped)
        let kept = |name: &str| {
            s.get(name)
                .ok()
                .map(|v| v.iter().map(|x| *x as u32).collect::<Vec<_>>())
        };
        let (cells, particles) = (kept("cells"), kept("particles"));
        let mut gone: Vec<hecs::Entity> = Vec::new();
        for (e, id) in self.world.query_mut::<(hecs::Entity, &CellId)>() {
            if cells.as_ref().is_some_and(|c| !c.contains(&id.0)) {
                gone.push(e);
            }
        }
        for (e, id) in self.world.query_mut::<(hecs::Entity, &ParticleId)>() {
            if particles.as_ref().is_some_and(|c| !c.contains(&id.0)) {
                gone.push(e);
            }
        }
        for e in gone {
            let _ = self.world.despawn(e);
        }
        for (id, m) in self.world.query_mut::<(&CellId, &mut Membrane)>() {
            let k = format!("cell.{}", id.0);
            s.fill_vec2(&format!("{k}.positions"), &mut m.positions)?;
            s.fill_vec2(&format!("{k}.velocities"), &mut m.velocities)?;
            s.fill_vec2(&format!("{k}.forces"), &mut m.forces)?;
        }
        for (id, p) in self.world.query_mut::<(&ParticleId, &mut RigidParticle)>() {
            let v = s.get_len(&format!("particle.{}", id.0), Some(9))?;
            p.centre = DVec2::new(v[0], v[1]);
            p.angle = v[2];
            p.velocity = DVec2::new(v[3], v[4]);
            p.angular_velocity = v[5];
            p.force = DVec2::new(v[6], v[7]);
            p.torque = v[8];
        }
        let mut counters = Counters::default();
        for name in s.names().filter_map(|n| n.strip_prefix("counter.")) {
            let v = s.get_len(&format!("counter.{name}"), Some(4))?;
            counters.0.insert(
                name.to_string(),
                Counter {
                    last: v[0],
                    sum: v[1],
                    max: v[2],
                    samples: v[3] as u64,
                },
            );
        }
        self.res.counters = counters;
        self.wall_seconds = s.get_len("wall_seconds", Some(1))?[0];
        self.pipeline.load_state(&s.sub("systems"))
    }

    /// Calls `f` for each membrane in cell-id order, without copying.
    pub fn for_each_cell(&self, mut f: impl FnMut(CellId, &Membrane)) {
        let mut q = self.world.query::<(&CellId, &Membrane)>();
        let mut v: Vec<(CellId, &Membrane)> = q.iter().map(|(id, m)| (*id, m)).collect();
        v.sort_by_key(|(id, _)| *id);
        for (id, m) in v {
            f(id, m);
        }
    }

    /// Calls `f` for each rigid particle in id order.
    pub fn for_each_particle(&self, mut f: impl FnMut(ParticleId, &RigidParticle)) {
        let mut q = self.world.query::<(&ParticleId, &RigidParticle)>();
        let mut v: Vec<(ParticleId, &RigidParticle)> = q.iter().map(|(id, p)| (*id, p)).collect();
        v.sort_by_key(|(id, _)| *id);
        for (id, p) in v {
            f(id, p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::StepTimes;

    /// The median of the recorded times to within the bins' half width
    /// (0.5 %), unmoved by a few long stalls that double the mean: 90 steps
    /// of 10–12 ms and 10 of 1 s.
    #[test]
    fn the_median_step_ignores_the_stalls() {
        let mut t = StepTimes::default();
        assert_eq!(t.median(), None);
        let mut times: Vec<f64> = (0..90).map(|i| 0.010 + 0.002 * i as f64 / 89.0).collect();
        times.extend([1.0; 10]);
        for s in &times {
            t.record(*s);
        }
        let mut sorted = times.clone();
        sorted.sort_by(f64::total_cmp);
        let want = sorted[49];
        let got = t.median().unwrap();
        assert!(
            (got / want - 1.0).abs() < 0.005,
            "median {got} against {want}"
        );
    }
}
