//! Whole steps: the per-step overhead of the pipeline itself (no systems, or
//! one that does nothing, no bodies), and one full step of the seed's
//! 12-cell capillary (`step/capillary_12`, 33 345 grid nodes and 912
//! membrane nodes, throughput in membrane nodes).

use criterion::{Criterion, criterion_group, criterion_main};

mod common;

use cellflow::prelude::*;

fn empty_pipeline(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    let mut sim = common::simulation(&common::scenario(0, false, ""));
    g.bench_function("empty_pipeline", |b| b.iter(|| sim.step().unwrap()));
    let mut sim = common::simulation(&common::scenario(0, false, "IntegrateMembranes"));
    g.bench_function("one_idle_system", |b| b.iter(|| sim.step().unwrap()));
    g.finish();
}

/// One full pipeline step of scenarios/capillary_12.ron (forces, repulsion,
/// spread, Navier–Stokes, interpolate, integrate, window, hematocrit,
/// overlap check), after 200 steps so the flow has developed from rest.
fn capillary_12(c: &mut Criterion) {
    let text = include_str!("../scenarios/capillary_12.ron");
    let sets = [
        "outputs.png=None".to_string(),
        "outputs.csv=None".to_string(),
    ];
    let loaded = cellflow::scenario::load_str(
        "capillary_12.ron".as_ref(),
        text,
        &sets,
        &Registry::builtin(),
    )
    .unwrap();
    let mut sim = Simulation::new(loaded).unwrap();
    sim.proceed(200).unwrap();
    let mut nodes = 0;
    sim.for_each_cell(|_, m| nodes += m.len());
    let mut g = c.benchmark_group("step");
    g.throughput(criterion::Throughput::Elements(nodes as u64));
    g.sample_size(20);
    g.bench_function("capillary_12", |b| b.iter(|| sim.step().unwrap()));
    g.finish();
}

criterion_group!(benches, empty_pipeline, capillary_12);
criterion_main!(benches);
