//! Resources: the exactly-one things beside the ECS world.

use std::any::{Any, TypeId};
use std::collections::{BTreeMap, HashMap};

use glam::DVec2;
use serde::Serialize;

use crate::ib::Lattice;

mod fluid_grid;
pub use fluid_grid::FluidGrid;

/// Simulated time.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Clock {
    /// t \[s\]
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Δt \[s\]
    pub dt: f64,
}

/// The computational window: a rectangle `[origin, origin + size]` on a grid of spacing h.
#[derive(Clone, Debug, Serialize)]
pub struct Domain {
    /// L × H \[m\]
    pub size: DVec2,
    /// h \[m\]: the fine (velocity) grid spacing.
    pub h: f64,
    /// Grid cells per direction (size / h).
    pub cells: [usize; 2],
    /// Periodic in x, in y.
    pub periodic: [bool; 2],
    /// Lower-left corner in the lab frame \[m\]; moves when the window shifts.
    pub origin: DVec2,
    /// Columns the window has shifted by.
    pub shifts: u64,
}

impl Domain {
    /// Nodes stored per direction (a periodic direction stores its seam once).
    pub fn nodes(&self) -> [usize; 2] {
        self.lattice().nodes()
    }

    /// The window's grid, for the IB transfer ([`crate::ib`]).
    pub fn lattice(&self) -> Lattice {
        Lattice {
            origin: self.origin,
            h: self.h,
            cells: self.cells,
            periodic: self.periodic,
        }
    }

    /// Lab-frame position of grid node (i, j).
    #[inline]
    pub fn node_position(&self, i: usize, j: usize) -> DVec2 {
        self.origin + DVec2::new(i as f64, j as f64) * self.h
    }

    /// Whether `p` lies inside the window (periodic directions always contain it).
    pub fn contains(&self, p: DVec2) -> bool {
        let q = p - self.origin;
        (self.periodic[0] || (0.0..=self.size.x).contains(&q.x))
            && (self.periodic[1] || (0.0..=self.size.y).contains(&q.y))
    }

    /// The periodic shift that brings displacement `d` to its minimum image:
    /// `a + image_shift(b − a)` is the image of `a` nearest `b`.
    #[inline]
    pub fn image_shift(&self, d: DVec2) -> DVec2 {
        let mut s = DVec2::ZERO;
        for k in 0..2 {
            if self.periodic[k] {
                let l = self.size[k];
                s[k] = l * (d[k] / l).round();
            }
        }
        s
    }

    /// Shortest distance from `p` to a wall (infinite when every side is periodic).
    pub fn wall_distance(&self, p: DVec2) -> f64 {
        let q = p - self.origin;
        let mut d = f64::INFINITY;
        if !self.periodic[0] {
            d = d.min(q.x).min(self.size.x - q.x);
        }
        if !self.periodic[1] {
            d = d.min(q.y).min(self.size.y - q.y);
        }
        d
    }
}

/// Physical parameters of the fluid model, SI.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Params {
    /// ρ [kg/m³]
    pub density: f64,
    /// µ [Pa·s]
    pub viscosity: f64,
    /// γ̇ [1/s] of the imposed shear, when there is one (scales the tank-treading velocity).
    pub shear_rate: Option<f64>,
    /// Free-draining drag per unit length [Pa·s], when the fluid model is `FreeDraining`.
    pub drag: Option<f64>,
}

/// Running statistics of a per-step quantity (solver iterations, residuals, …).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Counter {
    pub last: f64,
    pub sum: f64,
    pub max: f64,
    pub samples: u64,
}

impl Counter {
    pub fn mean(&self) -> f64 {
        if self.samples == 0 {
            0.0
        } else {
            self.sum / self.samples as f64
        }
    }
}

/// Named counters, recorded by systems each step.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Counters(pub BTreeMap<String, Counter>);

impl Counters {
    pub fn record(&mut self, name: &str, value: f64) {
        let c = self.0.entry(name.to_string()).or_default();
        c.last = value;
        c.sum += value;
        c.max = if c.samples == 0 {
            value
        } else {
            c.max.max(value)
        };
        c.samples += 1;
    }

    pub fn get(&self, name: &str) -> Option<&Counter> {
        self.0.get(name)
    }
}

/// A map from type to one value of that type: resources that user systems bring.
#[derive(Default)]
pub struct TypeMap(HashMap<TypeId, Box<dyn Any + Send + Sync>>);

impl TypeMap {
    pub fn insert<T: Any + Send + Sync>(&mut self, value: T) -> Option<T> {
        self.0
            .insert(TypeId::of::<T>(), Box::new(value))
            .and_then(|b| b.downcast().ok().map(|b| *b))
    }

    pub fn get<T: Any + Send + Sync>(&self) -> Option<&T> {
        self.0
            .get(&TypeId::of::<T>())
            .and_then(|b| b.downcast_ref())
    }

    pub fn get_mut<T: Any + Send + Sync>(&mut self) -> Option<&mut T> {
        self.0
            .get_mut(&TypeId::of::<T>())
            .and_then(|b| b.downcast_mut())
    }
}

/// One row of a time series a system publishes (a diagnostics system's
/// result): the writers append it to `<name>.csv`, after `t,step`, at every
/// CSV sample. The system keeps it current from `setup` on: the files are
/// created when the outputs are (after setup), so a series first published
/// later gets no file, and a sample where a series is absent writes no row.
#[derive(Clone, Debug, Default)]
pub struct Series {
    pub columns: Vec<String>,
    pub values: Vec<f64>,
}

/// Everything beside the world that systems read and write.
pub struct Resources {
    pub clock: Clock,
    pub domain: Domain,
    pub fluid: FluidGrid,
    pub params: Params,
    pub counters: Counters,
    /// Set by a system (e.g. `SteadyState`) to end the run after this step,
    /// with the reason.
    pub stop: Option<String>,
    /// Time series published by systems, by file stem (`interface` →
    /// interface.csv).
    pub series: BTreeMap<String, Series>,
    /// User resources, by type.
    pub user: TypeMap,
}
