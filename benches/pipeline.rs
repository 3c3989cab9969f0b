//! Whole steps: the per-step overhead of the pipeline itself (no systems, or
//! one that does nothing, no bodies), and one full step of the seed's
//! 12-cell capillary (`step/capillary_12`, 33 345 grid nodes and 912
//! membrane nodes, throughput in membrane nodes), explicit at the seed's
//! Δt and with `coupling: Implicit` at 10 and 100 times it
//! (`step/capillary_12_implicit/10x`, `/100x`; the GMRES products a step
//! are printed after each), and one tank-treading cell explicit at the
//! seed's Δt (`step/tank_treading`) and implicit at 200 times it
//! (`step/tank_treading_implicit/200x`). A step's cost over its Δt is the
//! cost of simulated time: compare `capillary_12` × 10 with
//! `implicit/10x`.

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

/// A shipped scenario's simulation without outputs, with `sets`, after
/// `warm` steps.
fn warmed(file: &str, text: &str, sets: &[String], warm: u64) -> Simulation {
    let mut sets = sets.to_vec();
    sets.extend([
        "outputs.png=None".to_string(),
        "outputs.csv=None".to_string(),
    ]);
    let loaded =
        cellflow::scenario::load_str(file.as_ref(), text, &sets, &Registry::builtin()).unwrap();
    let mut sim = Simulation::new(loaded).unwrap();
    sim.proceed(warm).unwrap();
    sim
}

/// One full pipeline step of scenarios/capillary_12.ron (forces, repulsion,
/// spread, Navier–Stokes, interpolate, integrate, window, hematocrit,
/// overlap check), after 200 steps so the flow has developed from rest.
fn capillary_12(c: &mut Criterion) {
    let text = include_str!("../scenarios/capillary_12.ron");
    let mut sim = warmed("capillary_12.ron", text, &[], 200);
    let mut nodes = 0;
    sim.for_each_cell(|_, m| nodes += m.len());
    let mut g = c.benchmark_group("step");
    g.throughput(criterion::Throughput::Elements(nodes as u64));
    g.sample_size(20);
    g.bench_function("capillary_12", |b| b.iter(|| sim.step().unwrap()));
    g.finish();
}

/// The steps of `text` with the fluid system `implicit` (`coupling:
/// Implicit`) at `factors` times its own Δt `dt` [ms], after `warm` steps
/// each; prints the GMRES products a step after each.
fn implicit_steps(
    c: &mut Criterion,
    (name, text): (&str, &str),
    (systems, implicit): (&str, &str),
    dt: f64,
    factors: &[u32],
    warm: u64,
) {
    let text = text.replace(systems, &format!("{systems}\n        {implicit},"));
    assert!(
        text.contains(implicit),
        "{name}: no place for the fluid system"
    );
    let mut g = c.benchmark_group(format!("step/{name}_implicit"));
    g.sample_size(10);
    for &factor in factors {
        let sets = [format!("time.dt={:e}", dt * f64::from(factor))];
        let mut sim = warmed(&format!("{name}.ron"), &text, &sets, warm);
        g.bench_function(format!("{factor}x"), |b| b.iter(|| sim.step().unwrap()));
        let its = sim
            .res
            .counters
            .get("NavierStokesStep.coupling_iterations")
            .unwrap();
        eprintln!(
            "step/{name}_implicit/{factor}x: {:.2} GMRES products a step over {} steps (at most {})",
            its.sum / its.samples as f64,
            its.samples,
            its.max
        );
    }
    g.finish();
}

/// The capillary's step with the implicit coupling (`solver: Direct`,
/// `coupling: Implicit`) at 10 and 100 times the seed's Δt, after 20
/// steps from rest.
fn capillary_12_implicit(c: &mut Criterion) {
    implicit_steps(
        c,
        (
            "capillary_12",
            include_str!("../scenarios/capillary_12.ron"),
        ),
        (
            "        OverlapCheck(every: 100),",
            "NavierStokesStep(solver: Direct, coupling: Implicit)",
        ),
        1e-5,
        &[10, 100],
        20,
    );
}

/// One tank-treading cell (scenarios/tank_treading.ron, case II, 640 × 56,
/// 76 nodes): the explicit step at the seed's Δt after 200 steps, and the
/// implicit one at 200 times it after 20 (one cell: its block is the
/// operator's own part, exact up to the window's ends).
fn tank_treading(c: &mut Criterion) {
    let text = include_str!("../scenarios/tank_treading.ron");
    let mut sim = warmed("tank_treading.ron", text, &[], 200);
    let mut g = c.benchmark_group("step");
    g.sample_size(20);
    g.bench_function("tank_treading", |b| b.iter(|| sim.step().unwrap()));
    g.finish();
    implicit_steps(
        c,
        ("tank_treading", text),
        (
            "        OverlapCheck(every: 1000),",
            "NavierStokesStep(solver: Direct, coupling: Implicit)",
        ),
        1e-5,
        &[200],
        20,
    );
}

criterion_group! {
    name = benches;
    config = common::criterion();
    targets = empty_pipeline, capillary_12, capillary_12_implicit, tank_treading
}

criterion_main!(benches);
