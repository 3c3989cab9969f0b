//! The per-step overhead of the pipeline itself: a step with no systems, and
//! with one system that does nothing, no bodies.

use criterion::{Criterion, criterion_group, criterion_main};

mod common;

fn empty_pipeline(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    let mut sim = common::simulation(&common::scenario(0, false, ""));
    g.bench_function("empty_pipeline", |b| b.iter(|| sim.step().unwrap()));
    let mut sim = common::simulation(&common::scenario(0, false, "IntegrateMembranes"));
    g.bench_function("one_idle_system", |b| b.iter(|| sim.step().unwrap()));
    g.finish();
}

criterion_group!(benches, empty_pipeline);
criterion_main!(benches);
