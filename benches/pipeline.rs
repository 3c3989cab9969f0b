//! Whole steps: the per-step overhead of the pipeline itself (no systems, or
//! one that does nothing, no bodies), and one full step of the seed's
//! 12-cell capillary (`step/capillary_12`, 33 345 grid nodes and 912
//! membrane nodes, throughput in membrane nodes), explicit at the seed's
//! Δt and with `coupling: Implicit` at 10 and 100 times it
//! (`step/capillary_12_implicit/10x`, `/100x`; the GMRES products a step
//! are printed after each). A step's cost over its Δt is the cost of
//! simulated time: compare `capillary_12` × 10 with `implicit/10x`.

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

/// The capillary's step with the implicit coupling (`solver: Direct`,
/// `coupling: Implicit`) at 10 and 100 times the seed's Δt, after 20
/// steps from rest.
fn capillary_12_implicit(c: &mut Criterion) {
    let text = include_str!("../scenarios/capillary_12.ron").replace(
        "        OverlapCheck(every: 100),",
        "        OverlapCheck(every: 100),\n        NavierStokesStep(solver: Direct, coupling: Implicit),",
    );
    let mut g = c.benchmark_group("step/capillary_12_implicit");
    g.sample_size(10);
    for factor in [10, 100] {
        let sets = [
            "outputs.png=None".to_string(),
            "outputs.csv=None".to_string(),
            format!("time.dt={:e}", 1e-5 * factor as f64),
        ];
        let loaded = cellflow::scenario::load_str(
            "capillary_12.ron".as_ref(),
            &text,
            &sets,
            &Registry::builtin(),
        )
        .unwrap();
        let mut sim = Simulation::new(loaded).unwrap();
        sim.proceed(20).unwrap();
        g.bench_function(format!("{factor}x"), |b| b.iter(|| sim.step().unwrap()));
        let its = sim
            .res
            .counters
            .get("NavierStokesStep.coupling_iterations")
            .unwrap();
        eprintln!(
            "step/capillary_12_implicit/{factor}x: {:.2} GMRES products a step over {} steps (at most {})",
            its.sum / its.samples as f64,
            its.samples,
            its.max
        );
    }
    g.finish();
}

criterion_group!(benches, empty_pipeline, capillary_12, capillary_12_implicit);
criterion_main!(benches);
