//! Cells behind a moving interface (seed §3.3.2; `capillary_12.ron` at
//! full resolution): the coarse tier, and the exact hematocrit of a strip.

use cellflow::prelude::*;

const CAPILLARY: &str = include_str!("../scenarios/capillary_12.ron");

/// The strip area of a polygon is exact: a unit square cut anywhere, a
/// non-convex (biconcave) rest shape split into strips that add up to it.
#[test]
fn strip_areas_are_exact() {
    let square = [
        DVec2::new(0.0, 0.0),
        DVec2::new(1.0, 0.0),
        DVec2::new(1.0, 1.0),
        DVec2::new(0.0, 1.0),
    ];
    // exact cuts of a unit square: round-off of values below 1
    assert!((area_in_strip(&square, 0.25, 0.6) - 0.35).abs() < 1e-15);
    assert!((area_in_strip(&square, -1.0, 2.0) - 1.0).abs() < 1e-15);
    assert_eq!(area_in_strip(&square, 1.5, 2.0), 0.0);
    let loaded =
        cellflow::scenario::load_str("c.ron".as_ref(), CAPILLARY, &[], &Registry::builtin())
            .unwrap();
    let sim = Simulation::new(loaded).unwrap();
    sim.for_each_cell(|_, m| {
        let p = &m.positions;
        let whole = polygon_area(p);
        let (lo, hi) = p
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                (a.min(q.x), b.max(q.x))
            });
        let cuts: Vec<f64> = (0..=7)
            .map(|k| lo - 1e-7 + (hi - lo + 2e-7) * k as f64 / 7.0)
            .collect();
        let parts: f64 = cuts.windows(2).map(|w| area_in_strip(p, w[0], w[1])).sum();
        // round-off of ~20 clipped shoelace sums of terms ~1e-10 m²
        assert!(
            (parts - whole).abs() < 1e-12 * whole,
            "{parts:e} vs {whole:e}"
        );
    });
}

/// Six cells (3 rows × 2 columns) in a 40 µm window on a grid of 32 points
/// per 10 µm, Δt = 5e-5 ms, for 1 ms: away from the interface the flow is
/// Poiseuille-like, so the cells of the middle row (on the centre line)
/// outrun those of the rows next to the walls: the first sign of the slug.
/// In fully developed Poiseuille flow of mean U a centred cell moves at
/// ≥ 0.89 u_max = 1.34 U (validation.md §7) and a cell centred 0.21 H from
/// a wall at most at the local 6·0.21·0.79 U = 1.0 U, a lead of ≥ 0.34 U t =
/// 9 µm; within about a channel height of the interface the flow is
/// plug-like, so half of it, 4.5 µm, is asserted. Measured: the middle row
/// advances 35.6 µm, the wall rows 26.9 µm (the interface 26.7 µm), a lead
/// of 8.8 µm. No node may enter another cell, pass a wall or the
/// interface at any check (every 10 steps).
#[test]
fn central_cells_overtake_the_wall_cells_without_overlap() {
    let sets: Vec<String> = [
        "domain.size=(40.0, 10.0)",
        "domain.h=0.3125",
        "bodies[0].region=((2.0, 0.7), (38.0, 9.3))",
        "bodies[0].columns=2",
        "time.dt=5e-5",
        "time.stop=1.0",
        "systems=[MorseRepulsion(kr: 1e-9), Hematocrit, OverlapCheck(every: 10)]",
        "outputs.png=None",
        "outputs.csv=None",
    ]
    .map(String::from)
    .to_vec();
    let loaded =
        cellflow::scenario::load_str("c.ron".as_ref(), CAPILLARY, &sets, &Registry::builtin())
            .unwrap();
    let mut sim = Simulation::new(loaded).unwrap();
    let start = centroids(&sim);
    assert_eq!(start.len(), 6);
    let steps = sim.setup.time.total_steps();
    sim.proceed(steps).unwrap();
    let end = centroids(&sim);
    assert_eq!(end.len(), 6, "no cell left the window");
    // rows: cells 0, 1 (bottom), 2, 3 (middle), 4, 5 (top), in slot order
    let advance =
        |ids: &[usize]| ids.iter().map(|&k| end[k].x - start[k].x).sum::<f64>() / ids.len() as f64;
    let (middle, walls) = (advance(&[2, 3]), advance(&[0, 1, 4, 5]));
    eprintln!(
        "advance over 1 ms: middle row {:.2} um, wall rows {:.2} um",
        middle * 1e6,
        walls * 1e6
    );
    assert!(
        middle - walls > 4.5e-6,
        "middle {middle:e} m, walls {walls:e} m"
    );
    let c = &sim.res.counters;
    for k in ["nodes_in_cells", "nodes_beyond_walls", "nodes_beyond_ends"] {
        let n = c.get(&format!("OverlapCheck.{k}")).unwrap();
        assert!(n.samples >= 100 && n.max == 0.0, "{k}: {n:?}");
    }
    // the series against what it should say, recomputed here: the
    // interface at the window's right end, which has followed the meniscus
    // moving at U (the window shifts by whole h, on its own schedule: within
    // 2h of x0 + U t, as hematocrit.rs says; 1.33 h measured); φ_w
    // the cells' area in [x_i − w, x_i] over w H (exact clipping: to
    // round-off, 1e-12); ν_eff/ν = 1/(1 − φ/φm)² and K/K₀ = 1 − φ/φm with
    // φm = 0.6, the defaults
    let s = &sim.res.series["interface"];
    let col = |name: &str| s.values[s.columns.iter().position(|c| c == name).unwrap()];
    let d = &sim.res.domain;
    let (right, height) = (
        d.origin.x + d.cells[0] as f64 * d.h,
        d.cells[1] as f64 * d.h,
    );
    let x_i = col("x_interface");
    assert_eq!(x_i, right, "the interface is the window's right end");
    let meniscus = 40e-6 + 2.6666666666666665e-2 * sim.res.clock.time;
    assert!(
        (x_i - meniscus).abs() <= 2.0 * d.h,
        "interface at {x_i:e} m, meniscus at {meniscus:e} m"
    );
    for w in [4e-6, 6e-6, 8e-6] {
        let mut area = 0.0;
        sim.for_each_cell(|_, m| area += area_in_strip(&m.positions, right - w, right));
        let phi = area / (w * height);
        let name = format!("{}um", (w * 1e6).round());
        let got = col(&format!("phi_{name}"));
        assert!(
            (got - phi).abs() <= 1e-12 * phi.max(1e-3),
            "phi_{name}: {got} vs {phi}"
        );
        assert!(phi > 0.05, "cells reach the {name} strip (phi {phi})");
        let nu = col(&format!("nu_ratio_{name}"));
        assert!(
            (nu - 1.0 / (1.0 - phi / 0.6).powi(2)).abs() <= 1e-12 * nu,
            "nu_ratio_{name}"
        );
        let k = col(&format!("k_ratio_{name}"));
        assert!((k - (1.0 - phi / 0.6)).abs() <= 1e-12, "k_ratio_{name}");
    }
}

fn centroids(sim: &Simulation) -> Vec<DVec2> {
    let mut v = Vec::new();
    sim.for_each_cell(|_, m| v.push(centroid(&m.positions)));
    v
}
