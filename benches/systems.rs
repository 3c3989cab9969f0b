//! Throughput of each system, `system/<name>/<cells>`, elements = membrane nodes.
//! Each system is set up (as in a run) and then run alone.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

use cellflow::prelude::*;

mod common;

/// One system run alone over `cells` cells of 76 nodes.
struct SystemBench {
    sim: Simulation,
    system: Box<dyn System>,
    nodes: u64,
}

impl SystemBench {
    fn new(name: &str, cells: usize) -> Self {
        let mut sim = common::simulation(&common::scenario(cells, false, ""));
        let registry = Registry::builtin();
        let units = cellflow::units::Units::SI;
        let system = registry
            .get(name)
            .unwrap()
            .build("()", &units)
            .unwrap()
            .system;
        let mut system = system;
        system.setup(&mut sim.world, &mut sim.res).unwrap();
        SystemBench {
            sim,
            system,
            nodes: 76 * cells as u64,
        }
    }

    fn run(&mut self) {
        let mut ctx = StepCtx::new(&mut self.sim.world, &mut self.sim.res);
        self.system.run(&mut ctx).unwrap();
    }
}

fn systems(c: &mut Criterion) {
    let mut g = c.benchmark_group("system");
    g.sample_size(30);
    for (name, id) in [
        ("SpringForce", "spring_force"),
        ("BendingForce", "bending_force"),
        ("AreaPenalty", "area_penalty"),
        ("SpreadForces", "spread_forces"),
        ("InterpolateVelocity", "interpolate_velocity"),
    ] {
        for cells in [1usize, 16, 256] {
            let mut b = SystemBench::new(name, cells);
            g.throughput(Throughput::Elements(b.nodes));
            g.bench_function(BenchmarkId::new(id, cells), |bn| bn.iter(|| b.run()));
        }
    }
    // the capillary cases' cell counts; cells on a lattice 8 µm apart, each
    // within reach (2h) of its neighbours along x
    for cells in [12usize, 68] {
        let mut b = SystemBench::new("MorseRepulsion", cells);
        g.throughput(Throughput::Elements(b.nodes));
        g.bench_function(BenchmarkId::new("morse_repulsion", cells), |bn| {
            bn.iter(|| b.run())
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion();
    targets = systems
}
criterion_main!(benches);
