//! PNG frames: the speed as a colour map, walls, membranes, particles, a
//! scale bar and the time, readable without any other tool.

use std::path::{Path, PathBuf};
use std::sync::Once;

use glam::DVec2;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::Writer;
use crate::error::SimError;
use crate::setup::{CellFill, FluidModel, FrameField, PngSetup};
use crate::sim::Simulation;
use crate::units::Dim;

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
    png: PngSetup,
    /// Frames written (kept in the checkpoint).
    frame: usize,
}

impl PngWriter {
    pub fn create(run_dir: &Path, png: PngSetup) -> std::io::Result<Self> {
        let dir = run_dir.join("png");
        std::fs::create_dir_all(&dir)?;
        register_font();
        Ok(PngWriter { dir, png, frame: 0 })
    }
}

/// The file of the frame written after `step`: `png/step_00025000.png`.
pub fn frame_name(step: u64) -> String {
    format!("step_{step:08}.png")
}

impl Writer for PngWriter {
    fn write(&mut self, sim: &Simulation) -> Result<(), SimError> {
        let path = self.dir.join(frame_name(sim.res.clock.step));
        super::replace_atomic(&path, |tmp| {
            draw_frame(sim, tmp, &self.png).map_err(SimError::Output)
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

/// The colour at t in [0, 1] of a map given by its stops, linear between.
fn from_stops(stops: &[(f64, [f64; 3]); 5], t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let k = stops.iter().position(|(s, _)| *s >= t).unwrap_or(4).max(1);
    let ((t0, c0), (t1, c1)) = (stops[k - 1], stops[k]);
    let w = (t - t0) / (t1 - t0);
    let c = |i: usize| (c0[i] + w * (c1[i] - c0[i])).round() as u8;
    RGBColor(c(0), c(1), c(2))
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
    from_stops(&STOPS, t)
}

/// A diverging colour map (blue → light grey → red), t in [0, 1], 0.5 the
/// middle: for fields of either sign, drawn symmetric about zero.
pub fn diverging(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [59.0, 76.0, 192.0]),
        (0.25, [141.0, 176.0, 254.0]),
        (0.5, [221.0, 221.0, 221.0]),
        (0.75, [244.0, 154.0, 123.0]),
        (1.0, [180.0, 4.0, 38.0]),
    ];
    from_stops(&STOPS, t)
}

/// A round length (1, 2 or 5 × 10^k) near a fifth of `span`.
pub fn scale_bar_length(span: f64) -> f64 {
    round_step(span / 5.0)
}

/// The largest 1, 2 or 5 × 10^k not above `target` (> 0).
pub fn round_step(target: f64) -> f64 {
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

/// A frame's field at every velocity node in the scenario's units, with
/// its unit and whether it is signed (drawn symmetric about zero). `None`
/// without a fluid.
fn field_values(sim: &Simulation, field: FrameField) -> Option<(Vec<f64>, String, bool)> {
    if matches!(sim.setup.fluid, FluidModel::FreeDraining { .. }) {
        return None;
    }
    let f = &sim.res.fluid;
    let u = &sim.setup.units;
    let [nx, ny] = f.nodes;
    let periodic = sim.res.domain.periodic;
    let h = sim.res.domain.h;
    let speed = u.factor(Dim::Velocity);
    let values: Vec<f64> = match field {
        FrameField::Speed => f.velocity.iter().map(|v| v.length() / speed).collect(),
        FrameField::Ux => f.velocity.iter().map(|v| v.x / speed).collect(),
        FrameField::Uy => f.velocity.iter().map(|v| v.y / speed).collect(),
        FrameField::Pressure => {
            let [px, py] = f.pressure_nodes;
            // bilinear between the coarse nodes (every other fine node)
            let at = |i: usize, j: usize| {
                let i = if periodic[0] { i % px } else { i.min(px - 1) };
                let j = if periodic[1] { j % py } else { j.min(py - 1) };
                f.pressure[j * px + i]
            };
            let mut v = Vec::with_capacity(nx * ny);
            for j in 0..ny {
                for i in 0..nx {
                    let (ci, cj) = (i / 2, j / 2);
                    let (wi, wj) = ((i % 2) as f64 * 0.5, (j % 2) as f64 * 0.5);
                    v.push(
                        (1.0 - wi) * (1.0 - wj) * at(ci, cj)
                            + wi * (1.0 - wj) * at(ci + 1, cj)
                            + (1.0 - wi) * wj * at(ci, cj + 1)
                            + wi * wj * at(ci + 1, cj + 1),
                    );
                }
            }
            v
        }
        FrameField::Vorticity => {
            let step = |k: usize, n: usize, wrap: bool| {
                if wrap {
                    ((k + n - 1) % n, (k + 1) % n, 2.0)
                } else {
                    // one-sided at the walls and ends
                    let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
                    (a, b, (b - a) as f64)
                }
            };
            let mut v = Vec::with_capacity(nx * ny);
            for j in 0..ny {
                let (jd, ju, sy) = step(j, ny, periodic[1]);
                for i in 0..nx {
                    let (il, ir, sx) = step(i, nx, periodic[0]);
                    let duy = f.velocity[f.idx(ir, j)].y - f.velocity[f.idx(il, j)].y;
                    let dux = f.velocity[f.idx(i, ju)].x - f.velocity[f.idx(i, jd)].x;
                    v.push((duy / (sx * h) - dux / (sy * h)) / u.factor(Dim::Rate));
                }
            }
            v
        }
    };
    let unit = match field {
        FrameField::Pressure => "Pa".to_string(),
        FrameField::Vorticity => u.names.rate.clone(),
        _ => u.names.velocity.clone(),
    };
    Some((values, unit, field != FrameField::Speed))
}

/// Each membrane node's strain: the mean of l/l0 − 1 of its two springs.
pub fn node_strain(m: &crate::components::Membrane) -> Vec<f64> {
    let n = m.positions.len();
    let seg = |k: usize| (m.positions[(k + 1) % n] - m.positions[k]).length() / m.rest_length - 1.0;
    (0..n)
        .map(|k| 0.5 * (seg(k) + seg((k + n - 1) % n)))
        .collect()
}

/// Tick positions for an axis from `lo` to `hi`, about one per
/// `px_per_tick` of its `px` pixels, at round values.
fn ticks(lo: f64, hi: f64, px: i32, px_per_tick: i32) -> Vec<f64> {
    let n = (px / px_per_tick).max(2) as f64;
    let step = round_step((hi - lo) / n);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// Pixels below the plot for the x axis's ticks and label.
const AXIS_BAND: i32 = 44;

/// Where a frame's plot lies in its image, in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameLayout {
    /// The plot's left and top edges.
    pub left: i32,
    pub top: i32,
    pub plot_w: i32,
    pub plot_h: i32,
    /// The image's height.
    pub height: u32,
}

impl FrameLayout {
    /// The layout of a frame `png.width` wide of a domain of `size`.
    pub fn of(size: DVec2, png: &PngSetup) -> FrameLayout {
        let (left, right, top) = (66, 18, 26);
        let plot_w = png.width as i32 - left - right;
        let plot_h = ((size.y * plot_w as f64 / size.x).round() as i32).max(20);
        let footer = if png.cells == CellFill::Strain {
            84
        } else {
            58
        };
        FrameLayout {
            left,
            top,
            plot_w,
            plot_h,
            height: (top + plot_h + AXIS_BAND + footer) as u32,
        }
    }

    /// The pixel of the point `(fx, fy)` of the plot, fractions of its
    /// width and height from its lower left corner.
    pub fn pixel(&self, fx: f64, fy: f64) -> (u32, u32) {
        (
            (self.left as f64 + fx * self.plot_w as f64) as u32,
            (self.top as f64 + (1.0 - fy) * self.plot_h as f64) as u32,
        )
    }
}

/// The plot's frame of reference: where the domain lies in the image.
struct Plot<'a> {
    d: &'a crate::resources::Domain,
    layout: FrameLayout,
    /// Pixels per metre.
    scale: f64,
}

impl Plot<'_> {
    fn to_px(&self, p: DVec2) -> (i32, i32) {
        let q = p - self.d.origin;
        (
            self.layout.left + (q.x * self.scale).round() as i32,
            self.layout.top + self.layout.plot_h - (q.y * self.scale).round() as i32,
        )
    }

    /// The velocity node nearest the centre of plot pixel (px, py).
    fn node_of(&self, f: &crate::resources::FluidGrid, px: i32, py: i32) -> usize {
        let [nx, ny] = f.nodes;
        let x = (px as f64 + 0.5) / self.scale;
        let y = (self.layout.plot_h as f64 - py as f64 - 0.5) / self.scale;
        let i = ((x / self.d.h).round() as usize).min(nx - 1);
        let j = ((y / self.d.h).round() as usize).min(ny - 1);
        f.idx(i, j)
    }
}

type Area<'b> = DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>;

fn ink<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    e.to_string()
}

/// The field in scenario units, its unit, whether signed, and the largest
/// |value| over the fluid outside the particles (and more than h from
/// them): inside, the fictitious-domain fluid carries the multipliers'
/// pressure, which would set the scale of the whole frame.
type Scaled = (Vec<f64>, String, bool, f64);

fn scaled_field(sim: &Simulation, field: FrameField) -> Option<Scaled> {
    let (v, unit, signed) = field_values(sim, field)?;
    let d = &sim.res.domain;
    let nx = sim.res.fluid.nodes[0];
    let mut particles = Vec::new();
    sim.for_each_particle(|_, p| particles.push(p.clone()));
    let outside = |k: usize| {
        let x = d.origin + d.h * DVec2::new((k % nx) as f64, (k / nx) as f64);
        particles.iter().all(|p| p.surface_point(x).1 > d.h)
    };
    let m = v
        .iter()
        .enumerate()
        .filter(|(k, _)| particles.is_empty() || outside(*k))
        .fold(0.0f64, |a, (_, x)| a.max(x.abs()));
    Some((v, unit, signed, m))
}

/// Draws one frame of `sim` to `path`: the chosen field as a colour map
/// (none without a fluid), optional velocity arrows, walls, particles with
/// their orientation, cells, axes in the scenario's length unit, colour
/// bars and the time in the scenario's time unit.
pub fn draw_frame(sim: &Simulation, path: &Path, png: &PngSetup) -> Result<(), String> {
    let d = &sim.res.domain;
    let layout = FrameLayout::of(d.size, png);
    let plot = Plot {
        d,
        layout,
        scale: layout.plot_w as f64 / d.size.x,
    };
    let root = BitMapBackend::new(path, (png.width, layout.height)).into_drawing_area();
    root.fill(&WHITE).map_err(ink)?;
    let field = scaled_field(sim, png.field);
    draw_field(&root, sim, &plot, field.as_ref())?;
    if png.arrows && field.is_some() {
        draw_arrows(&root, sim, &plot, png.field)?;
    }
    draw_walls(&root, sim, &plot, field.is_some())?;
    draw_particles(&root, sim, &plot)?;
    let strain = draw_cells(&root, sim, &plot, png)?;
    draw_axes(&root, sim, &plot)?;
    draw_footer(&root, sim, &plot, png, field.as_ref(), strain)?;
    root.present().map_err(ink)?;
    Ok(())
}

/// The field, nearest grid node per pixel; light grey without a fluid.
fn draw_field(
    root: &Area,
    sim: &Simulation,
    plot: &Plot,
    field: Option<&Scaled>,
) -> Result<(), String> {
    let l = plot.layout;
    let f = &sim.res.fluid;
    for py in 0..l.plot_h {
        for px in 0..l.plot_w {
            let c = match field {
                Some((v, _, signed, m)) => {
                    let x = v[plot.node_of(f, px, py)];
                    match (*m > 0.0, *signed) {
                        (false, true) => diverging(0.5),
                        (false, false) => colormap(0.0),
                        (true, true) => diverging(0.5 + 0.5 * x / m),
                        (true, false) => colormap(x / m),
                    }
                }
                None => RGBColor(245, 245, 245),
            };
            root.draw_pixel((l.left + px, l.top + py), &c)
                .map_err(ink)?;
        }
    }
    Ok(())
}

/// Velocity arrows on a lattice, their length in proportion to the speed.
fn draw_arrows(
    root: &Area,
    sim: &Simulation,
    plot: &Plot,
    field: FrameField,
) -> Result<(), String> {
    let l = plot.layout;
    let f = &sim.res.fluid;
    let vmax = f.max_speed();
    let spacing = (l.plot_w / 36).max(14);
    let ink_colour = if field == FrameField::Speed {
        WHITE
    } else {
        BLACK
    };
    for py in (spacing / 2..l.plot_h).step_by(spacing as usize) {
        for px in (spacing / 2..l.plot_w).step_by(spacing as usize) {
            let v = f.velocity[plot.node_of(f, px, py)];
            let len = 0.9 * spacing as f64 * v.length() / vmax.max(1e-300);
            if len < 2.0 {
                continue;
            }
            let dir = v / v.length();
            let (x0, y0) = ((l.left + px) as f64, (l.top + py) as f64);
            let tip = (x0 + len * dir.x, y0 - len * dir.y);
            let barb = |a: f64| {
                let (s, c) = a.sin_cos();
                let (bx, by) = (-dir.x * c + dir.y * s, -dir.y * c - dir.x * s);
                (
                    (tip.0 + 0.35 * len * bx) as i32,
                    (tip.1 - 0.35 * len * by) as i32,
                )
            };
            let t = (tip.0 as i32, tip.1 as i32);
            root.draw(&PathElement::new(
                vec![(x0 as i32, y0 as i32), t],
                ink_colour,
            ))
            .map_err(ink)?;
            root.draw(&PathElement::new(
                vec![barb(0.45), t, barb(-0.45)],
                ink_colour,
            ))
            .map_err(ink)?;
        }
    }
    Ok(())
}

/// The walls and Dirichlet ends; a thin frame only without a fluid (the
/// free-draining model has none).
fn draw_walls(root: &Area, sim: &Simulation, plot: &Plot, fluid: bool) -> Result<(), String> {
    let l = plot.layout;
    let d = plot.d;
    let wall = ShapeStyle::from(&BLACK).stroke_width(4);
    let (x0, y0) = (l.left, l.top + l.plot_h);
    let (x1, y1) = (l.left + l.plot_w, l.top);
    if !fluid {
        return root
            .draw(&Rectangle::new([(x0, y1), (x1, y0)], BLACK.stroke_width(1)))
            .map_err(ink);
    }
    if !d.periodic[1] {
        root.draw(&PathElement::new(vec![(x0, y0), (x1, y0)], wall))
            .map_err(ink)?;
        root.draw(&PathElement::new(vec![(x0, y1), (x1, y1)], wall))
            .map_err(ink)?;
    }
    if !d.periodic[0] {
        // a do-nothing left end is open: no line there
        if sim.res.fluid.boundary.x != crate::fluid::XBoundary::DoNothingLeft {
            root.draw(&PathElement::new(vec![(x0, y0), (x0, y1)], wall))
                .map_err(ink)?;
        }
        root.draw(&PathElement::new(vec![(x1, y0), (x1, y1)], wall))
            .map_err(ink)?;
    }
    Ok(())
}

/// Particles, with a radius along the body's x axis so the spin shows.
fn draw_particles(root: &Area, sim: &Simulation, plot: &Plot) -> Result<(), String> {
    let mut err = Ok(());
    sim.for_each_particle(|_, p| {
        let outline = p.shape.outline(p.centre, p.angle, 64);
        let rim = plot.to_px(outline[0]);
        let pts: Vec<(i32, i32)> = outline.into_iter().map(|q| plot.to_px(q)).collect();
        let c = plot.to_px(p.centre);
        if err.is_ok() {
            err = root
                .draw(&Polygon::new(pts, RGBColor(110, 110, 110).filled()))
                .and_then(|()| root.draw(&PathElement::new(vec![c, rim], WHITE.stroke_width(2))))
                .and_then(|()| root.draw(&Circle::new(c, 3, WHITE.filled())))
                .map_err(ink);
        }
    });
    err
}

/// Cells: one neutral colour inside; the outline red (or grey when another
/// cell is highlighted), or coloured by the membrane's strain. Returns the
/// largest |strain| drawn (for its colour bar), if the cells show strain.
fn draw_cells(
    root: &Area,
    sim: &Simulation,
    plot: &Plot,
    png: &PngSetup,
) -> Result<Option<f64>, String> {
    let strains: Vec<Vec<f64>> = if png.cells == CellFill::Strain {
        let mut v = Vec::new();
        sim.for_each_cell(|_, m| v.push(node_strain(m)));
        v
    } else {
        Vec::new()
    };
    let smax = strains
        .iter()
        .flatten()
        .fold(0.0f64, |a, x| a.max(x.abs()))
        .max(1e-12);
    let mut err = Ok(());
    let mut k = 0;
    sim.for_each_cell(|id, m| {
        let red = png.highlight.is_none_or(|h| h == id.0);
        let line = if red {
            RGBColor(190, 0, 0)
        } else {
            RGBColor(60, 60, 60)
        };
        let pts: Vec<(i32, i32)> = m.positions.iter().map(|p| plot.to_px(*p)).collect();
        let n = pts.len();
        if err.is_ok() {
            err = root
                .draw(&Polygon::new(pts.clone(), RGBColor(250, 246, 240).filled()))
                .map_err(ink);
        }
        for i in 0..n {
            let (c, w) = match strains.get(k) {
                // the spring between nodes i and i + 1
                Some(s) => (diverging(0.5 + 0.25 * (s[i] + s[(i + 1) % n]) / smax), 4),
                None => (line, 2),
            };
            if err.is_ok() {
                err = root
                    .draw(&PathElement::new(
                        vec![pts[i], pts[(i + 1) % n]],
                        c.stroke_width(w),
                    ))
                    .map_err(ink);
            }
        }
        k += 1;
    });
    err.map(|()| (!strains.is_empty()).then_some(smax))
}

/// Text in the frames' font.
fn text(root: &Area, s: String, at: (i32, i32)) -> Result<(), String> {
    let font = ("sans-serif", 15).into_font().color(&BLACK);
    root.draw(&Text::new(s, at, font)).map_err(ink)
}

/// Ticks and labels in the scenario's length unit, in the lab frame.
fn draw_axes(root: &Area, sim: &Simulation, plot: &Plot) -> Result<(), String> {
    let (d, l, u) = (plot.d, plot.layout, &sim.setup.units);
    let (x0, y0) = (l.left, l.top + l.plot_h);
    let lu = u.factor(Dim::Length);
    for x in ticks(d.origin.x / lu, (d.origin.x + d.size.x) / lu, l.plot_w, 90) {
        let (px, _) = plot.to_px(DVec2::new(x * lu, d.origin.y));
        root.draw(&PathElement::new(vec![(px, y0 + 2), (px, y0 + 8)], BLACK))
            .map_err(ink)?;
        let label = crate::units::round_sig(x, 6);
        let w = 4 * label.chars().count() as i32;
        text(root, label, (px - w, y0 + 11))?;
    }
    text(
        root,
        format!("x [{}]", u.names.length),
        (l.left + l.plot_w / 2 - 20, y0 + 27),
    )?;
    for y in ticks(d.origin.y / lu, (d.origin.y + d.size.y) / lu, l.plot_h, 60) {
        let (_, py) = plot.to_px(DVec2::new(d.origin.x, y * lu));
        root.draw(&PathElement::new(vec![(x0 - 8, py), (x0 - 2, py)], BLACK))
            .map_err(ink)?;
        let label = crate::units::round_sig(y, 6);
        let w = 8 * label.chars().count() as i32;
        text(root, label, (x0 - 12 - w, py - 8))?;
    }
    text(root, format!("y [{}]", u.names.length), (4, 4))
}

/// The field's colour bar (and the strain's, `strain` its largest), then
/// the scenario, the time in its time unit and the step.
fn draw_footer(
    root: &Area,
    sim: &Simulation,
    plot: &Plot,
    png: &PngSetup,
    field: Option<&Scaled>,
    strain: Option<f64>,
) -> Result<(), String> {
    let l = plot.layout;
    let fy = l.top + l.plot_h + AXIS_BAND + 4;
    let cb_x = l.left + 60;
    let bar = |y: i32, signed: bool| -> Result<(), String> {
        for k in 0..200 {
            let t = f64::from(k) / 199.0;
            let c = if signed { diverging(t) } else { colormap(t) };
            root.draw(&Rectangle::new(
                [(cb_x + k, y), (cb_x + k + 1, y + 12)],
                c.filled(),
            ))
            .map_err(ink)?;
        }
        Ok(())
    };
    let ends = |lo: String, hi: String, label: String, y: i32| -> Result<(), String> {
        text(
            root,
            lo.clone(),
            (cb_x - 6 - 8 * lo.chars().count() as i32, y - 2),
        )?;
        text(root, format!("{hi}   {label}"), (cb_x + 208, y - 2))
    };
    match field {
        Some((_, unit, signed, m)) => {
            bar(fy, *signed)?;
            let hi = crate::units::round_sig(*m, 3);
            let lo = if *signed {
                format!("-{hi}")
            } else {
                "0".into()
            };
            ends(lo, hi, format!("{} [{unit}]", png.field.describe()), fy)?;
        }
        None => text(
            root,
            "free draining: no fluid field".into(),
            (l.left, fy - 2),
        )?,
    }
    let mut ty = fy + 26;
    if let Some(smax) = strain {
        bar(ty, true)?;
        let s = crate::units::round_sig(smax, 3);
        ends(format!("-{s}"), s, "membrane strain l/l0 - 1".into(), ty)?;
        ty += 26;
    }
    let c = &sim.res.clock;
    text(
        root,
        format!(
            "{}    t = {}    step {}",
            sim.setup.name,
            sim.setup.units.show(Dim::Time, c.time),
            c.step
        ),
        (l.left, ty),
    )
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
    // rim thickness, across the rim: at the highest node on the right
    let rim = nodes
        .iter()
        .filter(|p| p.x > 0.0)
        .fold(DVec2::ZERO, |a, p| if p.y > a.y { *p } else { a });
    let half_r = d.rim_thickness / 2.0;
    let (a, b) = (
        px(DVec2::new(rim.x, -half_r)),
        px(DVec2::new(rim.x, half_r)),
    );
    root.draw(&PathElement::new(vec![a, b], BLUE.stroke_width(2)))
        .map_err(e)?;
    for y in [a.1, b.1] {
        root.draw(&PathElement::new(
            vec![(a.0 - 8, y), (a.0 + 8, y)],
            BLUE.stroke_width(2),
        ))
        .map_err(e)?;
    }
    root.draw(&Text::new(
        format!("rim {}", um(d.rim_thickness)),
        (a.0 + 12, b.1 - 26),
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
