//! The simulation: the world, the resources, the pipeline and the outputs.
//!
//! [`Simulation::step`] takes one step (the model); [`Simulation::run`] owns
//! the stop criteria, the output schedules, progress and interruption (the
//! simulation).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::DVec2;
use hecs::World;
use serde::Serialize;

use crate::components::{CellId, Membrane, ParticleId, RigidParticle};
use crate::error::{ScenarioError, SimError};
use crate::fluid::FluidGrid;
use crate::output::Outputs;
use crate::pipeline::Pipeline;
use crate::resources::{Clock, Counters, Params, Resources, TypeMap};
use crate::scenario::{self, Body, FluidModel, Loaded, Setup, registry::Registry};

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Running,
    Done,
    Interrupted,
    Failed(String),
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
    /// Wall time spent in `step` [s].
    pub wall_seconds: f64,
}

impl Simulation {
    /// Loads a scenario file (with `--set` overrides) using `registry`.
    pub fn from_file(
        file: &Path,
        sets: &[String],
        registry: &Registry,
    ) -> Result<Self, ScenarioError> {
        let loaded = scenario::load(file, sets, registry)?;
        Self::new(loaded).map_err(|e| ScenarioError::Invalid {
            file: file.to_path_buf(),
            location: crate::error::Location::Whole,
            path: "systems".into(),
            message: e.to_string(),
        })
    }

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
            user: TypeMap::default(),
        };
        pipeline.setup(&mut world, &mut res)?;
        Ok(Simulation {
            world,
            res,
            pipeline,
            setup,
            wall_seconds: 0.0,
        })
    }

    /// One step of every system, then the clock.
    pub fn step(&mut self) -> Result<(), SimError> {
        let t0 = Instant::now();
        // Run the step on a pool thread: the systems' parallel loops then
        // split work among the workers instead of handing every loop over
        // from the main thread (a wake-up per loop).
        let (pipeline, world, res) = (&mut self.pipeline, &mut self.world, &mut self.res);
        let r = rayon::scope(|_| pipeline.run_step(world, res));
        self.wall_seconds += t0.elapsed().as_secs_f64();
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
        mut outputs: Option<&mut Outputs>,
        interrupt: &AtomicBool,
        observer: &mut dyn Observer,
    ) -> Result<Status, SimError> {
        if let Some(o) = outputs.as_deref_mut() {
            o.sample(self, true)?;
        }
        let mut status = Status::Done;
        while self.res.clock.step < total_steps {
            if interrupt.load(Ordering::SeqCst) {
                status = Status::Interrupted;
                break;
            }
            if let Err(e) = self.step() {
                status = Status::Failed(e.to_string());
                if let Some(o) = outputs.as_deref_mut() {
                    o.finish(self, &status)?;
                }
                observer.on_end(self, &status);
                return Err(e);
            }
            if let Some(o) = outputs.as_deref_mut() {
                o.sample(self, false)?;
            }
            observer.on_step(self, total_steps);
        }
        if let Some(o) = outputs {
            o.finish(self, &status)?;
        }
        observer.on_end(self, &status);
        Ok(status)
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
