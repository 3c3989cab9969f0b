//! PNG frames: the speed as a colour map, walls, membranes, particles, a
//! scale bar and the time, readable without any other tool.

use std::path::{Path, PathBuf};
use std::sync::Once;

use glam::DVec2;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::Writer;
use crate::error::SimError;
use crate::sim::Simulation;

static FONT: Once = Once::new();

/// Registers the embedded DejaVu Sans as plotters' "sans-serif" (once).
pub fn register_font() {
    FONT.call_once(|| {
        // the embedded font is valid; a failure would only lose the labels
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

pub struct PngWriter {
    dir: PathBuf,
    width: u32,
    /// The cell drawn in red (the others in grey).
    highlight: Option<u32>,
    frame: usize,
}

impl PngWriter {
    pub fn create(run_dir: &Path, width: u32, highlight: Option<u32>) -> std::io::Result<Self> {
        let dir = run_dir.join("png");
        std::fs::create_dir_all(&dir)?;
        register_font();
        Ok(PngWriter {
            dir,
            width,
            highlight,
            frame: 0,
        })
    }
}

impl Writer for PngWriter {
    fn write(&mut self, sim: &Simulation) -> Result<(), SimError> {
        let path = self.dir.join(format!("frame_{:06}.png", self.frame));
        super::replace_atomic(&path, |tmp| {
            draw_frame(sim, tmp, self.width, self.highlight).map_err(SimError::Output)
        })?;
        self.frame += 1;
        Ok(())
    }

    fn position(&mut self) -> Result<serde_json::Value, SimError> {
        Ok(serde_json::json!({ "frame": self.frame }))
    }

    fn resume(&mut self, at: &serde_json::Value) -> Result<(), String> {
        self.frame = at
            .get("frame")
            .and_then(serde_json::Value::as_u64)
            .ok_or("the checkpoint has no PNG frame count")? as usize;
        Ok(())
    }
}

/// A perceptually ordered colour map (dark blue → teal → yellow), t in [0, 1].
pub fn colormap(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let t = t.clamp(0.0, 1.0);
    let k = STOPS.iter().position(|(s, _)| *s >= t).unwrap_or(4).max(1);
    let ((t0, c0), (t1, c1)) = (STOPS[k - 1], STOPS[k]);
    let w = (t - t0) / (t1 - t0);
    let c = |i: usize| (c0[i] + w * (c1[i] - c0[i])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// A round length (1, 2 or 5 × 10^k) near a fifth of `span`.
pub fn scale_bar_length(span: f64) -> f64 {
    let target = span / 5.0;
    let p = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|l| *l <= target)
        .unwrap_or(p)
}

/// Formats a length \[m\] with a readable unit.
pub fn format_length(x: f64) -> String {
    if x >= 1e-3 {
        format!("{} mm", x * 1e3)
    } else if x >= 1e-6 {
        format!("{} µm", (x * 1e6 * 1e6).round() / 1e6)
    } else {
        format!("{x:e} m")
    }
}

/// Draws one frame of `sim` to `path`: membranes in red, or, with a
/// `highlight`ed cell, that one in red and the others in grey.
pub fn draw_frame(
    sim: &Simulation,
    path: &Path,
    width: u32,
    highlight: Option<u32>,
) -> Result<(), String> {
    let d = &sim.res.domain;
    let f = &sim.res.fluid;
    let margin = 20i32;
    let plot_w = width as i32 - 2 * margin;
    let scale = plot_w as f64 / d.size.x;
    let plot_h = ((d.size.y * scale).round() as i32).max(20);
    let footer = 70i32;
    let height = (plot_h + 2 * margin + footer) as u32;
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let to_px = |p: DVec2| -> (i32, i32) {
        let q = p - d.origin;
        (
            margin + (q.x * scale).round() as i32,
            margin + plot_h - (q.y * scale).round() as i32,
        )
    };

    // speed colour map, nearest grid node per pixel
    let vmax = f.max_speed();
    let [nx, ny] = f.nodes;
    for py in 0..plot_h {
        for px in 0..plot_w {
            let x = (px as f64 + 0.5) / scale;
            let y = (plot_h as f64 - py as f64 - 0.5) / scale;
            let i = ((x / d.h).round() as usize).min(nx - 1);
            let j = ((y / d.h).round() as usize).min(ny - 1);
            let s = f.velocity[f.idx(i, j)].length();
            let c = colormap(if vmax > 0.0 { s / vmax } else { 0.0 });
            root.draw_pixel((margin + px, margin + py), &c).map_err(e)?;
        }
    }
    // walls
    let wall = ShapeStyle::from(&BLACK).stroke_width(4);
    let (x0, y0) = (margin, margin + plot_h);
    let (x1, y1) = (margin + plot_w, margin);
    if !d.periodic[1] {
        root.draw(&PathElement::new(vec![(x0, y0), (x1, y0)], wall))
            .map_err(e)?;
        root.draw(&PathElement::new(vec![(x0, y1), (x1, y1)], wall))
            .map_err(e)?;
    }
    if !d.periodic[0] {
        // a do-nothing left end is open: no line there
        if f.boundary.x != crate::fluid::XBoundary::DoNothingLeft {
            root.draw(&PathElement::new(vec![(x0, y0), (x0, y1)], wall))
                .map_err(e)?;
        }
        root.draw(&PathElement::new(vec![(x1, y0), (x1, y1)], wall))
            .map_err(e)?;
    }
    // particles, then membranes
    let mut err = Ok(());
    sim.for_each_particle(|_, p| {
        let pts: Vec<(i32, i32)> = p
            .shape
            .outline(p.centre, p.angle, 64)
            .into_iter()
            .map(to_px)
            .collect();
        if err.is_ok() {
            err = root
                .draw(&Polygon::new(pts, RGBColor(120, 120, 120).filled()))
                .map_err(e);
        }
    });
    sim.for_each_cell(|id, m| {
        let red = highlight.is_none_or(|k| k == id.0);
        let (fill, line) = if red {
            (RGBColor(220, 60, 60).mix(0.35), RGBColor(170, 0, 0))
        } else {
            (RGBColor(235, 235, 235).mix(0.6), RGBColor(60, 60, 60))
        };
        let mut pts: Vec<(i32, i32)> = m.positions.iter().map(|p| to_px(*p)).collect();
        if err.is_ok() {
            err = root
                .draw(&Polygon::new(pts.clone(), fill.filled()))
                .map_err(e);
        }
        pts.push(pts[0]);
        if err.is_ok() {
            err = root
                .draw(&PathElement::new(pts, line.stroke_width(2)))
                .map_err(e);
        }
    });
    err?;

    // footer: scale bar, colour bar, time
    let font = ("sans-serif", 16).into_font().color(&BLACK);
    let fy = margin + plot_h + 22;
    let bar = scale_bar_length(d.size.x);
    let bar_px = (bar * scale).round() as i32;
    root.draw(&Rectangle::new(
        [(margin, fy), (margin + bar_px, fy + 6)],
        BLACK.filled(),
    ))
    .map_err(e)?;
    root.draw(&Text::new(
        format_length(bar),
        (margin, fy + 12),
        font.clone(),
    ))
    .map_err(e)?;
    let cb_x = width as i32 / 2 - 100;
    for k in 0..200 {
        root.draw(&Rectangle::new(
            [(cb_x + k, fy), (cb_x + k + 1, fy + 12)],
            colormap(k as f64 / 199.0).filled(),
        ))
        .map_err(e)?;
    }
    root.draw(&Text::new("0", (cb_x - 14, fy - 2), font.clone()))
        .map_err(e)?;
    root.draw(&Text::new(
        format!("{vmax:.3e} m/s  |u|"),
        (cb_x + 206, fy - 2),
        font.clone(),
    ))
    .map_err(e)?;
    let c = &sim.res.clock;
    root.draw(&Text::new(
        format!(
            "{}   t = {:.6e} s   step {}",
            sim.setup.name, c.time, c.step
        ),
        (margin, fy + 34),
        font,
    ))
    .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// One cell's rest shape, its dimensions and how it was generated.
#[derive(serde::Serialize)]
struct RestShapeReport<'a> {
    cell: usize,
    swelling_ratio: f64,
    nodes: usize,
    radius: f64,
    #[serde(flatten)]
    dimensions: crate::membrane::ShapeDimensions,
    #[serde(flatten)]
    generation: &'a crate::membrane::RestShape,
}

/// Writes `rest_shape_<cell>.png` (the outline with its length and its rim
/// and centre thickness drawn and labelled) and `rest_shapes.json`.
pub fn write_rest_shapes(dir: &Path, setup: &crate::scenario::Setup) -> std::io::Result<()> {
    register_font();
    let mut reports = Vec::new();
    let cells = setup.bodies.iter().filter_map(|b| match b {
        crate::scenario::Body::Cell(c) => Some(c),
        _ => None,
    });
    for (k, c) in cells.enumerate() {
        let nodes = &c.rest_shape.nodes;
        let dims = crate::membrane::dimensions(nodes, 0.0);
        super::replace_atomic(&dir.join(format!("rest_shape_{k}.png")), |tmp| {
            draw_rest_shape(tmp, nodes, &dims, c).map_err(std::io::Error::other)
        })?;
        reports.push(RestShapeReport {
            cell: k,
            swelling_ratio: c.swelling_ratio,
            nodes: c.nodes,
            radius: c.radius,
            dimensions: dims,
            generation: &c.rest_shape,
        });
    }
    let json = serde_json::to_vec_pretty(&reports).map_err(std::io::Error::other)?;
    super::write_atomic(&dir.join("rest_shapes.json"), &json)
}

fn draw_rest_shape(
    path: &Path,
    nodes: &[DVec2],
    d: &crate::membrane::ShapeDimensions,
    c: &crate::scenario::CellSetup,
) -> Result<(), String> {
    let (w, h) = (900u32, 560u32);
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let span = 2.4 * c.radius.max(0.5 * d.length);
    let scale = (w as f64 - 80.0) / (2.0 * span) * 1.6;
    let (cx, cy) = (w as i32 / 2, 250i32);
    let px = |p: DVec2| {
        (
            cx + (p.x * scale).round() as i32,
            cy - (p.y * scale).round() as i32,
        )
    };
    let mut pts: Vec<(i32, i32)> = nodes.iter().map(|p| px(*p)).collect();
    root.draw(&Polygon::new(
        pts.clone(),
        RGBColor(220, 60, 60).mix(0.3).filled(),
    ))
    .map_err(e)?;
    pts.push(pts[0]);
    root.draw(&PathElement::new(pts, RGBColor(170, 0, 0).stroke_width(2)))
        .map_err(e)?;
    for p in nodes {
        root.draw(&Circle::new(px(*p), 2, BLACK.filled()))
            .map_err(e)?;
    }
    let font = ("sans-serif", 18).into_font().color(&BLACK);
    let um = |x: f64| format!("{:.3} µm", x * 1e6);
    // length, below the shape
    let (xmin, xmax) = nodes
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.x), b.max(p.x)));
    let ymin = nodes.iter().fold(f64::MAX, |a, p| a.min(p.y));
    let yl = px(DVec2::new(0.0, ymin)).1 + 30;
    let (x0, x1) = (px(DVec2::new(xmin, 0.0)).0, px(DVec2::new(xmax, 0.0)).0);
    root.draw(&PathElement::new(
        vec![(x0, yl), (x1, yl)],
        BLUE.stroke_width(2),
    ))
    .map_err(e)?;
    for x in [x0, x1] {
        root.draw(&PathElement::new(
            vec![(x, yl - 8), (x, yl + 8)],
            BLUE.stroke_width(2),
        ))
        .map_err(e)?;
    }
    root.draw(&Text::new(
        format!("length {}", um(d.length)),
        (cx - 70, yl + 12),
        font.clone(),
    ))
    .map_err(e)?;
    // centre thickness, on the axis
    let half_c = d.centre_thickness / 2.0;
    let (a, b) = (px(DVec2::new(0.0, -half_c)), px(DVec2::new(0.0, half_c)));
    root.draw(&PathElement::new(vec![a, b], BLUE.stroke_width(2)))
        .map_err(e)?;
    root.draw(&Text::new(
        format!("centre {}", um(d.centre_thickness)),
        (cx + 8, cy - 10),
        font.clone(),
    ))
    .map_err(e)?;
    root.draw(&Text::new(
        format!("rim {}", um(d.rim_thickness)),
        (x1 - 60, 60),
        font.clone(),
    ))
    .map_err(e)?;
    root.draw(&Text::new(
        format!(
            "s* = {}, N = {}, R0 = {}; area error {:.2e}, perimeter error {:.2e}; {} iterations, {:.0} ms",
            c.swelling_ratio, c.nodes, um(c.radius), c.rest_shape.area_error, c.rest_shape.perimeter_error,
            c.rest_shape.iterations, c.rest_shape.seconds * 1e3
        ),
        (20, h as i32 - 40),
        ("sans-serif", 15).into_font().color(&BLACK),
    ))
    .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
