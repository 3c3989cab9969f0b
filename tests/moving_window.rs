//! The moving window (docs/method.md §9, `AdvanceDomain`): a shift keeps the fields on
//! the kept columns bit for bit; a cell in plug flow keeps its place in the
//! window; a shift does not perturb the solution; bodies left behind are
//! dropped; a run with shifts resumes to the same bytes.

mod common;
use common::*;

use std::path::Path;

use cellflow::fluid::{Boundary, Flow, XBoundary};
use cellflow::prelude::*;
use cellflow::resources::FluidGrid;

/// A stokes scenario in a channel 10 µm high with one cell (s* = 0.7,
/// R0 = 2 µm, 50 nodes, centre `(x, 4 µm)`), µ = 1 g/(cm s), h = 0.25 µm,
/// Δt = 5e-4 ms: cheap and stable.
fn channel(length: f64, x: f64, flow: &str, window: bool, stop_ms: f64) -> String {
    format!(
        r#"Scenario(
    name: "window",
    units: (base: Seed),
    domain: (size: ({length:?}, 10.0), h: 0.25),
    fluid: Stokes(viscosity: 1.0, flow: {flow}),
    {window}
    materials: {{"rbc": ()}},
    bodies: [
        Cell(material: "rbc", radius: 2.0, nodes: 50, swelling_ratio: 0.7, centre: ({x:?}, 4.0)),
    ],
    time: (dt: 5e-4, stop: {stop_ms:?}),
    outputs: (csv: (every: Steps(50))),
)"#,
        window = if window {
            "window: FollowCell(cell: 0),"
        } else {
            ""
        },
    )
}

fn rows(path: &Path) -> Vec<std::collections::HashMap<String, f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            head.iter()
                .zip(l.split(','))
                .map(|(k, v)| (k.to_string(), v.parse().unwrap_or(f64::NAN)))
                .collect()
        })
        .collect()
}

#[test]
fn a_shift_keeps_the_kept_columns_bit_for_bit() {
    let domain = Domain {
        size: DVec2::new(12.0, 4.0),
        h: 0.5,
        cells: [24, 8],
        periodic: [false, false],
        origin: DVec2::ZERO,
        shifts: 0,
    };
    for x in [XBoundary::Dirichlet, XBoundary::DoNothingLeft] {
        let boundary = Boundary {
            x,
            periodic_y: false,
            flow: Flow::Poiseuille { centre_speed: 2.0 },
            body_force: DVec2::ZERO,
        };
        let mut g = FluidGrid::new(&domain, boundary, true);
        let mut rng = Rng(7);
        for v in g.velocity.iter_mut().chain(g.force.iter_mut()) {
            *v = DVec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        }
        for p in g.pressure.iter_mut() {
            *p = rng.uniform(-1.0, 1.0);
        }
        let before = g.clone();
        g.shift_columns(1, &domain);
        let [nx, ny] = g.nodes;
        for j in 0..ny {
            let first = usize::from(x == XBoundary::Dirichlet);
            for i in first..nx - 2 {
                let (a, b) = (g.idx(i, j), before.idx(i + 2, j));
                assert_eq!(g.velocity[a].to_array(), before.velocity[b].to_array());
                assert_eq!(g.force[a].to_array(), before.force[b].to_array());
            }
            // the new right columns (and a Dirichlet left end) carry the undisturbed flow
            let u0 = boundary.flow.velocity(j as f64 * domain.h, domain.size.y);
            for i in [nx - 2, nx - 1] {
                assert_eq!(g.velocity[g.idx(i, j)], u0);
                assert_eq!(g.force[g.idx(i, j)], DVec2::ZERO);
            }
            if x == XBoundary::Dirichlet {
                assert_eq!(g.velocity[g.idx(0, j)], u0);
            }
        }
        let [cx, cy] = g.pressure_nodes;
        for j in 0..cy {
            let row = &g.pressure[j * cx..(j + 1) * cx];
            let old = &before.pressure[j * cx..(j + 1) * cx];
            assert_eq!(&row[..cx - 1], &old[1..]);
            // the new coarse column continues the row linearly
            let expect = 2.0 * old[cx - 1] - old[cx - 2];
            assert!(
                (row[cx - 1] - expect).abs() <= 1e-15,
                "{} vs {expect}",
                row[cx - 1]
            );
        }
    }
}

/// In plug flow (walls and fluid at U) a cell is carried rigidly at U: the
/// window follows it two columns at a time, so its centroid stays within
/// [anchor, anchor + 2h) of the window's left edge.
#[test]
fn a_cell_in_plug_flow_keeps_its_place_in_the_window() {
    let o = run_dir_ok(
        "window_plug",
        &channel(20.0, 6.0, "Uniform(speed: 1.0)", true, 1.0),
    );
    let (cells, domain) = (rows(&o.join("cells.csv")), rows(&o.join("domain.csv")));
    let (h, u) = (0.25e-6, 1e-2);
    let anchor = cells[0]["cx"] - domain[0]["x_origin"];
    for (c, d) in cells.iter().zip(&domain) {
        let rel = c["cx"] - d["x_origin"] - anchor;
        // 1e-12 m: the round-off of positions ~1e-5 m
        assert!(
            (-1e-12..2.0 * h + 1e-12).contains(&rel),
            "t = {}: {rel:e} m from the anchor",
            c["t"]
        );
        // the cell moves with the plug flow: 1e-6 of the distance allows for
        // the solver tolerance (1e-8) and round-off, not for a lag
        let moved = c["cx"] - cells[0]["cx"];
        assert!(
            (moved - u * c["t"]).abs() <= 1e-6 * u * c["t"] + 1e-15,
            "t = {}: moved {moved:e} m",
            c["t"]
        );
        assert_eq!(d["shifts"], 2.0 * (d["x_origin"] / (2.0 * h)).round());
    }
    // 10 µm travelled: 19 shifts of 0.5 µm (the 20th is due at exactly 1 ms)
    let last = domain.last().unwrap();
    assert!(
        (38.0..=40.0).contains(&last["shifts"]),
        "{} columns",
        last["shifts"]
    );
}

/// A cell in Poiseuille flow followed by a 40 µm window against the same
/// cell in a fixed 100 µm channel. Measured over 2 ms (18.8 µm travelled,
/// same grid): the largest centroid difference is 0.023 µm with a 20 µm
/// window, 5.4e-4 µm with 30 µm, 1.5e-6 µm with 40 µm and 4e-8 µm with
/// 60 µm (against a fixed 120 µm channel). The difference is the window's
/// Dirichlet ends, whose influence decays with their distance from the
/// cell, not the shifts (70 of them there). This test's case (40 µm
/// against 100 µm, 1 ms, 36 columns shifted) measures 2.0e-7 µm in x and
/// 3.7e-7 µm in y; the bound 1e-4 µm leaves a margin of ~270 and would still
/// catch a shift that disturbed the flow near the cell.
#[test]
fn a_shift_does_not_perturb_the_solution() {
    let flow = "Poiseuille(centre_speed: 1.0)";
    let w = run_dir_ok("window_moving", &channel(40.0, 16.0, flow, true, 1.0));
    let f = run_dir_ok("window_fixed", &channel(100.0, 40.0, flow, false, 1.0));
    let (a, b) = (rows(&w.join("cells.csv")), rows(&f.join("cells.csv")));
    assert_eq!(a.len(), b.len());
    let shifts = rows(&w.join("domain.csv")).last().unwrap()["shifts"];
    assert!(shifts >= 30.0, "the window moved ({shifts} columns)");
    for (p, q) in a.iter().zip(&b) {
        let dx = (p["cx"] + 24e-6 - q["cx"]).abs();
        let dy = (p["cy"] - q["cy"]).abs();
        assert!(
            dx < 1e-10 && dy < 1e-10,
            "t = {}: differs by ({dx:e}, {dy:e}) m",
            p["t"]
        );
    }
}

/// Two cells; the one near the wall lags and leaves the window behind: it is
/// dropped and its time recorded. Stopped and resumed across the drop and
/// several shifts, the run writes the same bytes as an uninterrupted one.
#[test]
fn a_run_with_shifts_and_a_dropped_cell_resumes_to_the_same_bytes() {
    let text = channel(20.0, 8.0, "Poiseuille(centre_speed: 1.0)", true, 0.5)
        .replace(
            "    ],",
            "        Cell(material: \"rbc\", radius: 1.2, nodes: 30, swelling_ratio: 0.8, centre: (1.8, 2.0)),\n    ],",
        )
        .replace("csv: (every: Steps(50))", "csv: (every: Steps(7)), checkpoint: (every: Steps(100))");
    let dir = temp_dir("window_resume");
    let f = dir.join("s.ron");
    std::fs::write(&f, text).unwrap();
    let (full, part) = (dir.join("full"), dir.join("part"));
    run_into(&f, &full, &[]);
    let summary = read_json(&full.join("summary.json"));
    let dropped = summary["counters"]["AdvanceDomain.dropped.cell1"]["last"]
        .as_f64()
        .expect("cell 1 was dropped");
    let cells = rows(&full.join("cells.csv"));
    assert!(cells.iter().any(|r| r["cell"] == 1.0) && cells.last().unwrap()["cell"] == 0.0);
    assert!(
        cells
            .iter()
            .filter(|r| r["cell"] == 1.0)
            .all(|r| r["t"] < dropped),
        "no rows for cell 1 after it was dropped at {dropped:e} s"
    );
    // stop after the drop (at 0.11 ms, step 215) and resume to the end
    assert!(
        dropped < 700.0 * 5e-7,
        "dropped before the stop, at {dropped:e} s"
    );
    run_into(&f, &part, &["--steps", "700"]);
    ok(&["run", "--resume", part.to_str().unwrap(), "--quiet"]);
    for file in ["cells.csv", "domain.csv"] {
        assert!(
            std::fs::read(full.join(file)).unwrap() == std::fs::read(part.join(file)).unwrap(),
            "{file} differs between the resumed and the uninterrupted run"
        );
    }
    assert_eq!(
        read_json(&part.join("summary.json"))["counters"],
        summary["counters"]
    );
}
