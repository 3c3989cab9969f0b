//! The frames read back: VTK (the grid's fields and the membranes'
//! polygons are the run's own numbers, the collection lists every frame at
//! its time) and PNG (the size asked for, the highlighted cell drawn apart
//! from the others, a flow field drawn), and the rest-shape figure.

mod common;
use common::*;

use cellflow::prelude::*;
use std::path::Path;

/// Two cells in a sheared Navier–Stokes channel, VTK and PNG every 5 steps
/// (cell 1 highlighted), 10 steps, run through the engine with its outputs.
fn run_with_frames(dir: &Path) -> Simulation {
    let text = scenario(
        r#"Cell(material: "rbc", radius: 2.0, nodes: 50, centre: (6.0, 5.0), stretch: (1.2, 0.8)),
           Cell(material: "rbc", radius: 1.8, nodes: 40, centre: (14.0, 5.0))"#,
        "",
        "dt: 1e-5, max_steps: 10",
    )
    .replace(
        "fluid: FreeDraining(drag: 1.0),",
        "fluid: NavierStokes(density: 1.0, viscosity: 0.012, flow: Shear(rate: 275.0)),",
    )
    .replace(
        "outputs: (csv: (every: Steps(5))),",
        "outputs: (csv: None, vtk: (every: Steps(5)), png: (every: Steps(5), width: 400, highlight: 1)),",
    );
    let loaded = cellflow::scenario::load_str("f.ron".as_ref(), &text, &[], &Registry::builtin())
        .unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(loaded).unwrap();
    let mut out =
        cellflow::output::Outputs::create(dir, &sim, 1, cellflow::output::Existing::Refuse)
            .unwrap();
    let total = sim.setup.time.total_steps();
    sim.run(
        total,
        Some(&mut out),
        &std::sync::atomic::AtomicBool::new(false),
        &mut (),
    )
    .unwrap();
    sim
}

/// The numbers of the `<DataArray ... Name="name" ...>` of VTK XML `text`.
fn data_array(text: &str, name: &str) -> Vec<f64> {
    let key = format!("Name=\"{name}\"");
    let at = text
        .find(&key)
        .unwrap_or_else(|| panic!("no DataArray {name}"));
    let open = at + text[at..].find('>').unwrap() + 1;
    let close = open + text[open..].find("</DataArray>").unwrap();
    text[open..close]
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

/// The value of attribute `name` of the first element that has it.
fn attribute<'a>(text: &'a str, name: &str) -> &'a str {
    let key = format!("{name}=\"");
    let at = text.find(&key).unwrap_or_else(|| panic!("no {name}")) + key.len();
    &text[at..at + text[at..].find('"').unwrap()]
}

/// The last frame's grid carries the final velocity node by node (x, y, 0)
/// and its extent, origin and spacing are the domain's; its membranes'
/// points are the nodes' positions; the collection lists the three frames
/// (steps 0, 5, 10) at their times. Exact: the values are written in their
/// shortest round-trip form.
#[test]
fn vtk_frames_hold_the_run_s_own_numbers() {
    let dir = temp_dir("outputs_vtk");
    let run = dir.join("run");
    let sim = run_with_frames(&run);
    let vtk = run.join("vtk");
    let grid = std::fs::read_to_string(vtk.join("grid_000002.vti")).unwrap();
    let f = &sim.res.fluid;
    let d = &sim.res.domain;
    assert_eq!(
        attribute(&grid, "WholeExtent"),
        format!("0 {} 0 {} 0 0", f.nodes[0] - 1, f.nodes[1] - 1)
    );
    assert_eq!(
        attribute(&grid, "Origin"),
        format!("{} {} 0", d.origin.x, d.origin.y)
    );
    assert_eq!(attribute(&grid, "Spacing"), format!("{} {} 1", d.h, d.h));
    let u = data_array(&grid, "velocity");
    assert_eq!(u.len(), 3 * f.velocity.len());
    for (k, v) in f.velocity.iter().enumerate() {
        assert_eq!(
            [u[3 * k], u[3 * k + 1], u[3 * k + 2]],
            [v.x, v.y, 0.0],
            "node {k}"
        );
    }
    assert!(
        f.velocity.iter().any(|v| v.x != 0.0),
        "the flow is not at rest"
    );
    assert_eq!(data_array(&grid, "pressure").len(), f.velocity.len());
    let membranes = std::fs::read_to_string(vtk.join("membranes_000002.vtp")).unwrap();
    let pts = data_array(&membranes, "points");
    let mut nodes = Vec::new();
    sim.for_each_cell(|_, m| nodes.extend(m.positions.iter().flat_map(|p| [p.x, p.y, 0.0])));
    assert_eq!(pts, nodes);
    assert_eq!(attribute(&membranes, "NumberOfPolys"), "2");
    let pvd = std::fs::read_to_string(vtk.join("cellflow.pvd")).unwrap();
    let times: Vec<f64> = pvd
        .lines()
        .filter(|l| l.contains("grid_"))
        .map(|l| attribute(l, "timestep").parse().unwrap())
        .collect();
    assert_eq!(times.len(), 3, "{pvd}");
    for (t, want) in times.iter().zip([0.0, 5e-8, 1e-7]) {
        assert!(
            (t - want).abs() <= 1e-12 * 1e-7,
            "frame at {t}, want {want}"
        );
    }
}

/// The PNG frames: three (steps 0, 5, 10), each `width` pixels wide and as
/// tall as the domain's aspect asks (plus margins); the highlighted cell's
/// outline in its red (170, 0, 0) and the other's in grey (60, 60, 60),
/// both present; a speed field drawn (the sheared flow: many colours of
/// the map, not one).
#[test]
fn png_frames_draw_the_cells_and_the_field() {
    let dir = temp_dir("outputs_png");
    let run = dir.join("run");
    run_with_frames(&run);
    let frames: Vec<_> = (0..3)
        .map(|k| run.join("png").join(format!("frame_{k:06}.png")))
        .collect();
    assert!(!run.join("png/frame_000003.png").exists());
    let img = image::open(&frames[2]).unwrap().to_rgb8();
    assert_eq!(img.width(), 400);
    assert!(
        (150..400).contains(&img.height()),
        "height {} for a 2:1 domain 400 wide",
        img.height()
    );
    let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
    assert!(count([170, 0, 0]) > 20, "the highlighted cell's outline");
    assert!(count([60, 60, 60]) > 20, "the other cell's outline");
    let colours: std::collections::BTreeSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(colours.len() > 50, "a field of {} colours", colours.len());
}

/// The rest shape of `rbc_shape.ron` (a biconcave cell at s* = 0.481):
/// its figure, an image with the outline and labels inked (not blank, not
/// filled), and rest_shapes.json with its dimensions: a rim thicker than
/// the centre (1.98 against 1.14 µm measured), which a convex shape fails.
#[test]
fn the_rest_shape_figure_and_its_numbers_are_written() {
    let dir = temp_dir("outputs_rest_shape");
    let out = dir.join("run");
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/rbc_shape.ron");
    ok(&[
        "run",
        f.to_str().unwrap(),
        "--quiet",
        "--steps",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let img = image::open(out.join("rest_shape_0.png")).unwrap().to_rgb8();
    let ink = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(
        ink > 500 && ink < (img.width() * img.height()) as usize / 2,
        "{ink} inked pixels"
    );
    let shapes = read_json(&out.join("rest_shapes.json"));
    let s = &shapes[0];
    let (rim, centre) = (
        s["rim_thickness"].as_f64().unwrap(),
        s["centre_thickness"].as_f64().unwrap(),
    );
    assert!(
        rim > 1.5 * centre,
        "biconcave: rim {rim:e}, centre {centre:e}\n{s}"
    );
}
