//! `cellflow validate CASE`: a seed case run at full resolution and compared
//! with its reference, writing a Markdown and CSV table and a PNG plot to the
//! output folder. Tables are rewritten (atomically) after every run, so an
//! interrupted validation keeps the rows it finished.
//!
//! Cases:
//! - `jeffery_circle`: the rotation rate of a circle centred between walls in
//!   shear against confinement (seed Fig. 2.3; reference/validation.md §1),
//!   for a = 0.1, 0.15, 0.2, 0.25 at h = 1/64 and 1/128 (`--quick`: a = 0.1,
//!   0.15 at h = 1/32 and 1/64).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::output::write_atomic;
use crate::prelude::*;

/// The cases `validate` knows.
pub const CASES: &[&str] = &["jeffery_circle"];

/// What a validation run is asked to do.
pub struct Options {
    pub out: PathBuf,
    /// The coarse version (minutes instead of hours).
    pub quick: bool,
}

/// Runs `case`, printing a line per run; the table and plot go to `opts.out`.
pub fn run(case: &str, opts: &Options, registry: &Registry) -> Result<(), String> {
    std::fs::create_dir_all(&opts.out).map_err(|e| format!("{}: {e}", opts.out.display()))?;
    match case {
        "jeffery_circle" => jeffery_circle(opts, registry),
        _ => Err(format!(
            "unknown case `{case}`; known: {}",
            CASES.join(", ")
        )),
    }
}

/// |ω|/(Gs/2) of a circle centred between walls, against κ = 2a/H (B, validation.md §1).
const CONFINED_CIRCLE: [(f64, f64); 9] = [
    (0.05, 0.998630),
    (0.10, 0.994486),
    (0.125, 0.991347),
    (0.15, 0.987473),
    (0.20, 0.977434),
    (0.25, 0.964158),
    (0.30, 0.947390),
    (0.40, 0.902178),
    (0.50, 0.839145),
];

fn reference_at(kappa: f64) -> f64 {
    let t = &CONFINED_CIRCLE;
    for w in t.windows(2) {
        let ((k0, v0), (k1, v1)) = (w[0], w[1]);
        if (k0..=k1).contains(&kappa) {
            return v0 + (v1 - v0) * (kappa - k0) / (k1 - k0);
        }
    }
    f64::NAN
}

struct CircleRow {
    h: f64,
    radius: f64,
    steps: u64,
    omega: f64,
    reference: f64,
    iterations: f64,
    seconds: f64,
}

fn jeffery_circle(opts: &Options, registry: &Registry) -> Result<(), String> {
    const TEXT: &str = include_str!("../../scenarios/jeffery_circle.ron");
    let (grids, radii, steps, window): (&[f64], &[f64], u64, u64) = if opts.quick {
        (&[1.0 / 32.0, 1.0 / 64.0], &[0.1, 0.15], 150, 50)
    } else {
        (
            &[1.0 / 64.0, 1.0 / 128.0],
            &[0.1, 0.15, 0.2, 0.25],
            300,
            100,
        )
    };
    let mut rows: Vec<CircleRow> = Vec::new();
    for &h in grids {
        for &a in radii {
            let sets = vec![
                format!("domain.h={h}"),
                format!("bodies[0].shape=Disk(radius: {a})"),
                "outputs.csv=None".into(),
                "outputs.png=None".into(),
                format!("time.max_steps={steps}"),
            ];
            let loaded = crate::scenario::load_str(
                Path::new("scenarios/jeffery_circle.ron"),
                TEXT,
                &sets,
                registry,
            )
            .map_err(|e| e.to_string())?;
            let mut sim = Simulation::new(loaded).map_err(|e| e.to_string())?;
            let t0 = Instant::now();
            let (mut sum, mut n) = (0.0, 0);
            for step in 1..=steps {
                sim.step().map_err(|e| e.to_string())?;
                if step > steps - window {
                    sim.for_each_particle(|_, p| sum += p.angular_velocity);
                    n += 1;
                }
            }
            let gs = sim.res.params.shear_rate.unwrap_or(1.0);
            let row = CircleRow {
                h,
                radius: a,
                steps,
                omega: (sum / n as f64).abs() / (gs / 2.0),
                reference: reference_at(2.0 * a / sim.res.domain.size.y),
                iterations: sim
                    .res
                    .counters
                    .get("StokesStep.iterations")
                    .map_or(0.0, |c| c.mean()),
                seconds: t0.elapsed().as_secs_f64(),
            };
            eprintln!(
                "jeffery_circle h = 1/{:.0}, a = {a}: |omega|/(Gs/2) = {:.5} (reference {:.5}, {:+.2} %), {:.0} iterations/step, {:.0} s",
                1.0 / h,
                row.omega,
                row.reference,
                100.0 * (row.omega / row.reference - 1.0),
                row.iterations,
                row.seconds
            );
            rows.push(row);
            write_circle_tables(&opts.out, &rows, window)?;
        }
    }
    plot_circle(&opts.out.join("jeffery_circle.png"), &rows)
}

fn write_circle_tables(dir: &Path, rows: &[CircleRow], window: u64) -> Result<(), String> {
    let mut md = format!(
        "# jeffery_circle: circle centred between walls in shear (H = 2, Gs = 1, Stokes)\n\n\
         |ω|/(Gs/2) averaged over the last {window} steps, against the confined Stokes\n\
         reference (reference/validation.md §1).\n\n\
         | h | a | κ = 2a/H | steps | measured | reference | error | Uzawa its/step | wall s |\n|---|---|---|---|---|---|---|---|---|\n"
    );
    let mut csv =
        String::from("h,a,kappa,steps,omega_scaled,reference,rel_error,iterations,seconds\n");
    for r in rows {
        let err = r.omega / r.reference - 1.0;
        let _ = writeln!(
            md,
            "| 1/{:.0} | {} | {} | {} | {:.5} | {:.5} | {:+.2} % | {:.0} | {:.0} |",
            1.0 / r.h,
            r.radius,
            r.radius,
            r.steps,
            r.omega,
            r.reference,
            100.0 * err,
            r.iterations,
            r.seconds
        );
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{}",
            r.h, r.radius, r.radius, r.steps, r.omega, r.reference, err, r.iterations, r.seconds
        );
    }
    write_atomic(&dir.join("jeffery_circle.md"), md.as_bytes()).map_err(|e| e.to_string())?;
    write_atomic(&dir.join("jeffery_circle.csv"), csv.as_bytes()).map_err(|e| e.to_string())
}

fn plot_circle(path: &Path, rows: &[CircleRow]) -> Result<(), String> {
    use plotters::prelude::*;
    crate::output::png::register_font();
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "circle between walls in shear: |ω|/(Gs/2) vs κ = 2a/H",
            ("sans-serif", 22),
        )
        .margin(20)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..0.55, 0.82..1.01)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("κ = 2a/H")
        .y_desc("|ω| / (Gs/2)")
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(
            CONFINED_CIRCLE.iter().copied(),
            BLACK.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label("confined Stokes reference")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    let colors = [RED, BLUE, GREEN];
    let mut grids: Vec<f64> = rows.iter().map(|r| r.h).collect();
    grids.dedup();
    for (k, h) in grids.iter().enumerate() {
        let c = colors[k % colors.len()];
        chart
            .draw_series(
                rows.iter()
                    .filter(|r| r.h == *h)
                    .map(|r| Circle::new((r.radius, r.omega), 5, c.filled())),
            )
            .map_err(|e| e.to_string())?
            .label(format!("cellflow, h = 1/{:.0}", 1.0 / h))
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, c.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE)
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerLeft)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}
