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

/// The numbers of the `<DataArray ... Name="name" .../>` of a VTK XML
/// file whose data are appended, raw and zlib-compressed with UInt64
/// headers: read as VTK's readers do, from the array's offset after the
/// `_` that opens the appended data, block by block.
fn data_array(file: &[u8], name: &str) -> Vec<f64> {
    use std::io::Read;
    let text = String::from_utf8_lossy(file);
    let head = &text[..text.find("<AppendedData").expect("appended data")];
    for (k, v) in [
        ("header_type", "UInt64"),
        ("compressor", "vtkZLibDataCompressor"),
        ("byte_order", "LittleEndian"),
    ] {
        assert_eq!(attribute(head, k), v);
    }
    let key = format!("Name=\"{name}\"");
    let at = head
        .find(&key)
        .unwrap_or_else(|| panic!("no DataArray {name}"));
    let tag = &head[head[..at].rfind('<').unwrap()..at + head[at..].find('>').unwrap()];
    assert_eq!(attribute(tag, "format"), "appended");
    let offset: usize = attribute(tag, "offset").parse().unwrap();
    let start = file.windows(2).position(|w| w == b"\n_").unwrap() + 2 + offset;
    let word = |k: usize| {
        u64::from_le_bytes(file[start + 8 * k..start + 8 * k + 8].try_into().unwrap()) as usize
    };
    let (blocks, size, last) = (word(0), word(1), word(2));
    let mut bytes = Vec::new();
    let mut at = start + 8 * (3 + blocks);
    for b in 0..blocks {
        let mut block = Vec::new();
        flate2::read::ZlibDecoder::new(&file[at..at + word(3 + b)])
            .read_to_end(&mut block)
            .unwrap();
        let want = if b + 1 == blocks && last != 0 {
            last
        } else {
            size
        };
        assert_eq!(block.len(), want, "block {b} of {name}");
        bytes.extend_from_slice(&block);
        at += word(3 + b);
    }
    let width = if attribute(tag, "type").ends_with("32") {
        4
    } else {
        8
    };
    bytes
        .chunks(width)
        .map(|c| match attribute(tag, "type") {
            "Float64" => f64::from_le_bytes(c.try_into().unwrap()),
            "Int64" => i64::from_le_bytes(c.try_into().unwrap()) as f64,
            "Int32" => f64::from(i32::from_le_bytes(c.try_into().unwrap())),
            t => panic!("type {t}"),
        })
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
/// (steps 0, 5, 10) at their times, in files named by step. Exact: the
/// values are stored as their bits.
#[test]
fn vtk_frames_hold_the_run_s_own_numbers() {
    let dir = temp_dir("outputs_vtk");
    let run = dir.join("run");
    let sim = run_with_frames(&run);
    let vtk = run.join("vtk");
    let grid_file = std::fs::read(vtk.join("grid_00000010.vti")).unwrap();
    let grid = String::from_utf8_lossy(&grid_file);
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
    let u = data_array(&grid_file, "velocity");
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
    assert_eq!(data_array(&grid_file, "pressure").len(), f.velocity.len());
    let membranes_file = std::fs::read(vtk.join("membranes_00000010.vtp")).unwrap();
    let membranes = String::from_utf8_lossy(&membranes_file);
    let pts = data_array(&membranes_file, "points");
    let mut nodes = Vec::new();
    sim.for_each_cell(|_, m| nodes.extend(m.positions.iter().flat_map(|p| [p.x, p.y, 0.0])));
    assert_eq!(pts, nodes);
    assert_eq!(attribute(&membranes, "NumberOfPolys"), "2");
    assert_eq!(data_array(&membranes_file, "id"), [0.0, 1.0]);
    let n0 = nodes.len() / 3 - 40;
    assert_eq!(
        data_array(&membranes_file, "offsets"),
        [n0 as f64, (n0 + 40) as f64]
    );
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

/// The PNG frames: three, named by step (0, 5, 10), each `width` pixels
/// wide and as tall as the domain's aspect asks (plus axes and footer);
/// the highlighted cell's outline in its red (190, 0, 0) and the other's
/// in grey (60, 60, 60), both present; a speed field drawn (the sheared
/// flow: many colours of the map, not one).
#[test]
fn png_frames_draw_the_cells_and_the_field() {
    let dir = temp_dir("outputs_png");
    let run = dir.join("run");
    run_with_frames(&run);
    let frames: Vec<_> = [0, 5, 10]
        .iter()
        .map(|k| run.join("png").join(format!("step_{k:08}.png")))
        .collect();
    assert!(frames.iter().all(|f| f.exists()), "{frames:?}");
    assert_eq!(std::fs::read_dir(run.join("png")).unwrap().count(), 3);
    let img = image::open(&frames[2]).unwrap().to_rgb8();
    assert_eq!(img.width(), 400);
    assert!(
        (150..400).contains(&img.height()),
        "height {} for a 2:1 domain 400 wide",
        img.height()
    );
    let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
    assert!(count([190, 0, 0]) > 20, "the highlighted cell's outline");
    assert!(count([60, 60, 60]) > 20, "the other cell's outline");
    let colours: std::collections::BTreeSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(colours.len() > 50, "a field of {} colours", colours.len());
}

/// A frame of `text` (a scenario) after `steps` steps, with `png` as its
/// PNG output, decoded; with the simulation and the frame's layout.
fn frame(
    name: &str,
    text: &str,
    steps: u64,
    png: &str,
) -> (
    image::RgbImage,
    Simulation,
    cellflow::output::png::FrameLayout,
) {
    let dir = temp_dir(name);
    let sets = [
        format!("outputs=(csv: None, png: {png})"),
        format!("time.max_steps={steps}"),
    ];
    let loaded = cellflow::scenario::load_str("f.ron".as_ref(), text, &sets, &Registry::builtin())
        .unwrap_or_else(|e| panic!("{e}"));
    let layout = cellflow::output::png::FrameLayout::of(
        loaded.setup.domain.size,
        loaded.setup.outputs.png.as_ref().unwrap(),
    );
    let mut sim = Simulation::new(loaded).unwrap();
    let run = dir.join("run");
    let mut out =
        cellflow::output::Outputs::create(&run, &sim, 1, cellflow::output::Existing::Refuse)
            .unwrap();
    let stop = std::sync::atomic::AtomicBool::new(false);
    sim.run(steps, Some(&mut out), &stop, &mut ()).unwrap();
    let img = image::open(run.join(format!("png/step_{steps:08}.png")))
        .unwrap()
        .to_rgb8();
    assert_eq!(img.height(), layout.height);
    (img, sim, layout)
}

const SHEAR: &str = r#"Scenario(name: "f", units: (base: Seed),
    domain: (size: (20.0, 10.0), h: 0.25, periodic: (true, false)),
    fluid: Stokes(viscosity: 0.012, flow: Shear(rate: 275.0)),
    materials: {}, bodies: [], time: (dt: 1e-5, max_steps: 1))"#;

/// The field chosen per output, in shear u_x = γ̇(y − H/2): `Ux` is
/// drawn symmetric about 0, so the top of the channel is red and the
/// bottom blue in the diverging map (a sign error swaps them); `Speed`
/// draws both the same (yellow: |u| is largest at both walls).
#[test]
fn png_frames_draw_the_chosen_field() {
    let at = |img: &image::RgbImage, l: &cellflow::output::png::FrameLayout, fy: f64| {
        let (x, y) = l.pixel(0.5, fy);
        img.get_pixel(x, y).0
    };
    let (img, _, l) = frame(
        "png_ux",
        SHEAR,
        1,
        "(every: Steps(1), width: 400, field: Ux)",
    );
    let (top, bottom) = (at(&img, &l, 0.97), at(&img, &l, 0.03));
    assert!(top[0] > top[2] + 60, "u_x > 0 at the top wall: {top:?}");
    assert!(
        bottom[2] > bottom[0] + 60,
        "u_x < 0 at the bottom wall: {bottom:?}"
    );
    let (img, _, l) = frame("png_speed", SHEAR, 1, "(every: Steps(1), width: 400)");
    let (top, bottom, middle) = (at(&img, &l, 0.97), at(&img, &l, 0.03), at(&img, &l, 0.5));
    let diff = |a: [u8; 3], b: [u8; 3]| (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap();
    assert!(
        diff(top, bottom) <= 12,
        "|u| is the same at both walls: {top:?} {bottom:?}"
    );
    assert!(
        top[0] > 200 && top[1] > 200 && top[2] < 100,
        "yellow at the largest: {top:?}"
    );
    assert!(
        diff(top, middle) > 100,
        "the centre line is at rest: {middle:?}"
    );
}

/// A free-draining run has no fluid: its frames draw no field (the plot
/// is one light grey but for the cell) and no walls.
#[test]
fn free_draining_frames_draw_no_field() {
    let text = scenario(
        r#"Cell(material: "rbc", radius: 2.0, nodes: 50, centre: (10.0, 5.0))"#,
        "",
        "dt: 1e-5, max_steps: 1",
    );
    let (img, _, l) = frame("png_free", &text, 1, "(every: Steps(1), width: 400)");
    let mut plot = 0;
    let mut grey = 0;
    for py in l.top + 3..l.top + l.plot_h - 3 {
        for px in l.left + 3..l.left + l.plot_w - 3 {
            plot += 1;
            grey += usize::from(img.get_pixel(px as u32, py as u32).0 == [245, 245, 245]);
        }
    }
    // the cell (πR² of a 20 × 10 domain: 6 %) and its outline are not grey
    assert!(
        grey as f64 > 0.85 * plot as f64,
        "{grey} of {plot} plot pixels grey"
    );
    let (x, y) = l.pixel(0.5, 0.0);
    assert_ne!(img.get_pixel(x, y + 1).0, [0, 0, 0], "no wall drawn");
}

/// A rigid particle carries a white radius along its body x axis, which
/// turns with it: the white pixels inside an ellipse at 30° lie, seen from
/// its centre, along 30° (within 6°: the mark is 2 px wide and about
/// 40 px long), and a sign error in the angle puts them at −30°.
#[test]
fn a_particle_s_orientation_is_marked() {
    let text = r#"Scenario(name: "f", units: (base: SI),
        domain: (size: (2.0, 2.0), h: 0.03125, periodic: (true, false)),
        fluid: Stokes(viscosity: 1.0, flow: Shear(rate: 1.0), solver: Direct),
        materials: {},
        bodies: [Particle(shape: Ellipse(semi_major: 0.3, semi_minor: 0.15), centre: (1.0, 1.0), angle: 0.5235987755982988)],
        time: (dt: 1e-3, max_steps: 1))"#;
    let (img, sim, l) = frame("png_particle", text, 1, "(every: Steps(1), width: 400)");
    let mut angle = 0.0;
    sim.for_each_particle(|_, p| angle = p.angle);
    let (cx, cy) = l.pixel(0.5, 0.5);
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0);
    for py in cy - 60..cy + 60 {
        for px in cx - 60..cx + 60 {
            if img.get_pixel(px, py).0 == [255, 255, 255] {
                sx += f64::from(px) - f64::from(cx);
                sy += f64::from(cy) - f64::from(py);
                n += 1;
            }
        }
    }
    assert!(n > 30, "{n} white pixels");
    let seen = sy.atan2(sx);
    assert!(
        (seen - angle).abs() < 6f64.to_radians(),
        "mark at {:.1}°, particle at {:.1}°",
        seen.to_degrees(),
        angle.to_degrees()
    );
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
