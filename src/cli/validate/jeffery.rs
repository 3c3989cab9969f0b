//! The Jeffery-orbit cases: a rigid circle and a rigid ellipse centred
//! between walls in shear, Stokes, DLM/FD (seed §2.3.1, Figs. 2.3 and 2.4;
//! docs/references.md §1–§2).

use std::path::Path;
use std::time::Instant;

use super::{Options, Table, cell, read_columns, run_folder_to, scenario_text};
use crate::prelude::*;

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
    /// The periodic length L of the channel.
    length: f64,
    h: f64,
    radius: f64,
    steps: u64,
    omega: f64,
    reference: f64,
    iterations: f64,
    seconds: f64,
}

/// The circle at each radius and grid, in the seed's periodic length L = 2
/// and in L = 4: with L = 2 = H the periodic images of the circle slow it
/// less than a lone circle in an infinite channel (the reference), by up to
/// +0.6 % at a = 0.25.
pub fn circle(opts: &Options, registry: &Registry) -> Result<(), String> {
    let (lengths, grids, radii, steps, window): (&[f64], &[f64], &[f64], u64, u64) = if opts.quick {
        (&[2.0], &[1.0 / 32.0, 1.0 / 64.0], &[0.1, 0.15], 150, 50)
    } else {
        (
            &[2.0, 4.0],
            &[1.0 / 64.0, 1.0 / 128.0],
            &[0.1, 0.15, 0.2, 0.25],
            300,
            100,
        )
    };
    let mut rows: Vec<CircleRow> = Vec::new();
    for &length in lengths {
        for &h in grids {
            for &a in radii {
                let sets = vec![
                    format!("domain.size=({length}, 2.0)"),
                    format!("bodies[0].centre=({}, 1.0)", length / 2.0),
                    format!("domain.h={h}"),
                    format!("bodies[0].shape=Disk(radius: {a})"),
                    "outputs.csv=None".into(),
                    "outputs.png=None".into(),
                    format!("time.max_steps={steps}"),
                ];
                let loaded = scenario_text(opts, "jeffery_circle", &sets, registry)?;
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
                    length,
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
                opts.say(format_args!(
                    "jeffery_circle L = {length}, h = 1/{:.0}, a = {a}: |omega|/(Gs/2) = {:.5} (reference {:.5}, {:+.2} %), {:.1} iterations/step, {:.0} s",
                    1.0 / h,
                    row.omega,
                    row.reference,
                    100.0 * (row.omega / row.reference - 1.0),
                    row.iterations,
                    row.seconds
                ));
                rows.push(row);
                write_circle_tables(&opts.out, &rows, window)?;
            }
        }
    }
    super::save_plot(&opts.out.join("jeffery_circle.png"), |path| {
        plot_circle(path, &rows)
    })
}

/// The circle's tolerance against the confined reference [%].
const CIRCLE_TOLERANCE_PCT: f64 = 0.5;

/// The ellipse's tolerance on |ω|max, |ω|min and the period against the
/// confined reference [%]: the seed's 0.795 and 0.201 against Jeffery's
/// 0.8 and 0.2 are within 0.6 % and 0.5 %.
const ELLIPSE_TOLERANCE_PCT: f64 = 1.0;

fn write_circle_tables(dir: &Path, rows: &[CircleRow], window: u64) -> Result<(), String> {
    let mut t = Table::new(
        &format!(
            "# jeffery_circle: circle centred between walls in shear (H = 2, Gs = 1, Stokes)\n\n\
             |ω|/(Gs/2) averaged over the last {window} steps, against the confined Stokes reference: a lone\n\
             circle in an infinite channel of the same H, by boundary integrals (docs/references.md §1; no periodic\n\
             images). Tolerance: ±{CIRCLE_TOLERANCE_PCT} % (the seed's 1 % against Gs/2, halved: the reference is\n\
             exact to 0.2 %).\n\n"
        ),
        &[
            ("L", "length"),
            ("h", "h"),
            ("a", "a"),
            ("κ = 2a/H", "kappa"),
            ("steps", "steps"),
            ("measured", "omega_scaled"),
            ("reference", "reference"),
            ("error", "rel_error"),
            ("verdict", "verdict"),
            ("Uzawa its/step", "iterations"),
            ("wall s", "seconds"),
        ],
    );
    for r in rows {
        let err = r.omega / r.reference - 1.0;
        let verdict =
            super::Verdict::default().check("|ω|", err.abs() <= 0.01 * CIRCLE_TOLERANCE_PCT);
        t.row(&[
            cell(r.length, r.length),
            cell(format!("1/{:.0}", 1.0 / r.h), r.h),
            cell(r.radius, r.radius),
            cell(r.radius, r.radius),
            cell(r.steps, r.steps),
            cell(format!("{:.5}", r.omega), r.omega),
            cell(format!("{:.5}", r.reference), r.reference),
            cell(format!("{:+.2} %", 100.0 * err), err),
            verdict.cell(),
            cell(format!("{:.1}", r.iterations), r.iterations),
            cell(format!("{:.0}", r.seconds), r.seconds),
        ]);
    }
    t.write(dir, "jeffery_circle")
}

fn plot_circle(path: &Path, rows: &[CircleRow]) -> Result<(), String> {
    use plotters::prelude::*;
    let root = super::canvas(path, (900, 600))?;
    let mut chart = super::chart(
        &root,
        "circle between walls in shear: |ω|/(Gs/2) vs κ = 2a/H",
        0.0..0.3,
        0.94..1.01,
        ("κ = 2a/H", "|ω| / (Gs/2)"),
    )?;
    chart
        .draw_series(LineSeries::new(
            CONFINED_CIRCLE.iter().copied(),
            BLACK.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label("confined Stokes reference")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    let colors = [RED, BLUE, GREEN, MAGENTA];
    let mut series: Vec<(f64, f64)> = rows.iter().map(|r| (r.length, r.h)).collect();
    series.dedup();
    for (k, (length, h)) in series.iter().enumerate() {
        let c = colors[k % colors.len()];
        let filled = *length > 2.0;
        let style = if filled {
            c.filled()
        } else {
            c.stroke_width(2)
        };
        chart
            .draw_series(
                rows.iter()
                    .filter(|r| (r.length, r.h) == (*length, *h))
                    .map(move |r| Circle::new((r.radius, r.omega), 5, style)),
            )
            .map_err(|e| e.to_string())?
            .label(format!("cellflow, L = {length}, h = 1/{:.0}", 1.0 / h))
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, style));
    }
    super::legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
    root.present().map_err(|e| e.to_string())
}

/// The ellipse's semi-axes, start angle and shear rate (validation.md §2).
const ELLIPSE: (f64, f64, f64, f64) = (0.1, 0.05, std::f64::consts::FRAC_PI_4, 1.0);
/// |ω|max, |ω|min and the period of the ellipse centred between walls at H = 2 (B).
const CONFINED_ELLIPSE: (f64, f64, f64) = (0.80139, 0.19617, 15.8509);

/// Jeffery's unbounded orbit: θ(t), continuous, and |ω|max, |ω|min, period.
pub fn jeffery_theta(t: f64) -> f64 {
    let (a, b, theta0, gs) = ELLIPSE;
    let phi = -gs * a * b * t / (a * a + b * b) + ((a / b) * theta0.tan()).atan();
    // atan2 keeps θ in φ's quadrant; the difference θ − φ stays within ±π/2
    let d = (b * phi.sin()).atan2(a * phi.cos()) - phi;
    phi + (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// What one ellipse run gives.
struct EllipseRow {
    /// The periodic length L of the channel.
    length: f64,
    h: f64,
    orbit: Orbit,
    /// |ω|max and |ω|min of the fit of ω(θ) (see [`fit_omega`]).
    max_omega: f64,
    min_omega: f64,
    /// The same of the raw samples (grid noise included).
    raw_max: f64,
    raw_min: f64,
    /// The rms of the samples about the fit: the grid-locking noise.
    noise: f64,
    /// The time θ takes to fall by 2π, or twice the time it takes to fall
    /// by π for half an orbit (interpolated between samples); None if the
    /// run has not got that far.
    period: Option<f64>,
    steps: u64,
    iterations: f64,
    seconds: f64,
    /// (t, θ, ω) samples.
    history: Vec<(f64, f64, f64)>,
}

/// Half an orbit of the ellipse (Gs = 1): θ falls by π in about 7.9. ω(θ)
/// has period π, and the ellipse, centred on a grid node, is symmetric
/// under the half turn (so are its interior collocation nodes), so the second
/// half of an orbit repeats the first: at h = 1/128, twice the half-orbit
/// time is 15.7760 against 15.7744 for the full orbit, and the fits over
/// either half give |ω|max and |ω|min within 0.02 % of the full orbit's.
const HALF_ORBIT: f64 = 8.5;
/// [`HALF_ORBIT`] in steps of `jeffery_ellipse.ron` (Δt = 1e-3).
const HALF_ORBIT_STEPS: u64 = 8500;

/// The ellipse 0.1 × 0.05 from θ0 = π/4 in the seed's periodic length
/// L = 2, at h = 1/128 through one orbit and at h = 1/192 through half an
/// orbit ([`HALF_ORBIT`]: with the `Green` multiplier preconditioner about
/// 0.5 s a step, 118 Uzawa iterations over the first 100 steps; 5 s and 330
/// with `Local`), the h = 1/128 run also measured over its first half, like
/// for like; and in L = 4 at 1/64 and 1/128 through half an orbit (folders
/// `L4_h64`, `L4_h128`): with L = 2 = H the periodic images turn the
/// ellipse faster as it lies along the flow (|ω|min), as they slow the
/// circle, and the reference has none. `--quick`: L = 2 at 1/32 and 1/64
/// and L = 4 at 1/32, half an orbit. Each run is a run folder under the
/// output folder, checkpointed: rerunning the validation continues
/// unfinished runs instead of starting over.
pub fn ellipse(opts: &Options, registry: &Registry) -> Result<(), String> {
    // (periodic length L, h, whether the run covers half an orbit)
    let runs: &[(f64, f64, bool)] = if opts.quick {
        &[
            (2.0, 1.0 / 32.0, true),
            (2.0, 1.0 / 64.0, true),
            (4.0, 1.0 / 32.0, true),
        ]
    } else {
        &[
            (2.0, 1.0 / 128.0, false),
            (2.0, 1.0 / 192.0, true),
            (4.0, 1.0 / 64.0, true),
            (4.0, 1.0 / 128.0, true),
        ]
    };
    let (mut rows, mut plotted) = (Vec::new(), Vec::new());
    for &(length, h, half) in runs {
        let (dir, sets, limit) = if length == 2.0 {
            // the scenario's own domain. Debug formatting writes 16.0 as
            // `16.0`, as the override was typed when the h = 1/128 run of
            // the validation was started by hand; the half-orbit run at
            // 1/192 keeps that scenario and ends at a step limit
            let stop = if opts.quick { HALF_ORBIT } else { 16.0 };
            let sets = vec![format!("domain.h={h:?}"), format!("time.stop={stop:?}")];
            let limit = (half && !opts.quick).then_some(HALF_ORBIT_STEPS);
            (opts.out.join(format!("h{:.0}", 1.0 / h)), sets, limit)
        } else {
            // the overrides of the runs first made by hand (VALIDATION.md),
            // whose folders this validation continues or reads back; no
            // frames (the L = 2 runs show the same orbit)
            let sets = vec![
                format!("domain.h={h:?}"),
                format!("domain.size=({length:?}, 2.0)"),
                format!("bodies[0].centre=({:?}, 1.0)", length / 2.0),
                format!("time.stop={HALF_ORBIT:?}"),
                "outputs.png=None".to_string(),
            ];
            let dir = opts.out.join(format!("L{length:.0}_h{:.0}", 1.0 / h));
            (dir, sets, None)
        };
        let t0 = Instant::now();
        let Some(sim) = run_folder_to(opts, &dir, "jeffery_ellipse", &sets, limit, registry)?
        else {
            continue;
        };
        let history: Vec<(f64, f64, f64)> = read_columns(
            &dir.join("particles.csv"),
            Some(("particle", "0")),
            &["t", "theta", "omega"],
        )?
        .into_iter()
        .map(|r| (r[0], r[1], r[2]))
        .collect();
        let seconds = t0.elapsed().as_secs_f64();
        let orbit = if half { Orbit::Half } else { Orbit::Full };
        let row = ellipse_row((length, h), &sim, history.clone(), seconds, orbit);
        opts.say(format_args!(
            "jeffery_ellipse L = {length}, h = 1/{:.0}: |omega| max {:.5}, min {:.5} (fit; raw {:.5}, {:.5}), period {}, {:.0} iterations/step",
            1.0 / h,
            row.max_omega,
            row.min_omega,
            row.raw_max,
            row.raw_min,
            row.period
                .map_or("not reached".into(), |p| format!("{p:.4}")),
            row.iterations
        ));
        rows.push(row);
        if !half {
            let first: Vec<_> = history.into_iter().filter(|s| s.0 <= HALF_ORBIT).collect();
            let mut first_half = ellipse_row((length, h), &sim, first, seconds, Orbit::FirstHalf);
            first_half.steps = HALF_ORBIT_STEPS.min(sim.res.clock.step);
            rows.push(first_half);
        }
        plotted.push(rows.len() - 1 - usize::from(!half));
        opts.tabulate(|| write_ellipse_tables(&opts.out, &rows))?;
    }
    let plotted: Vec<&EllipseRow> = plotted.into_iter().map(|k| &rows[k]).collect();
    super::save_plot(&opts.out.join("jeffery_ellipse.png"), |path| {
        plot_ellipse(path, &plotted)
    })
}

/// What part of an orbit an ellipse row measures.
#[derive(Clone, Copy, PartialEq)]
enum Orbit {
    Full,
    /// A run of half an orbit: the period is twice the time θ takes to fall by π.
    Half,
    /// The first half of a full-orbit run, measured as [`Orbit::Half`].
    FirstHalf,
}

impl Orbit {
    fn label(self) -> &'static str {
        match self {
            Orbit::Full => "full",
            Orbit::Half => "half",
            Orbit::FirstHalf => "first half of the full",
        }
    }
}

/// Least-squares fit of ω as a function of θ by 1, cos 2θ, sin 2θ, cos 4θ,
/// sin 4θ (ω(θ) has period π; Jeffery's is c0 + c1 cos 2θ). As the body
/// turns over the fixed grid its interior nodes come and go, which makes ω
/// jitter about the smooth orbit (±5 % at h = 1/64, ±1 % at 1/128); the
/// extremes of the raw samples are biased by that noise, those of the fit
/// are not. Returns the coefficients and the rms residual.
pub fn fit_omega(samples: &[(f64, f64)]) -> ([f64; 5], f64) {
    let (mut a, mut rhs) = ([[0.0; 5]; 5], [0.0; 5]);
    for (th, w) in samples {
        let b = fourier(*th);
        for i in 0..5 {
            for j in 0..5 {
                a[i][j] += b[i] * b[j];
            }
            rhs[i] += b[i] * w;
        }
    }
    let c = crate::linalg::solve_dense(a, rhs);
    let ss: f64 = samples
        .iter()
        .map(|(th, w)| (w - eval_fourier(&c, *th)).powi(2))
        .sum();
    (c, (ss / samples.len().max(1) as f64).sqrt())
}

fn fourier(th: f64) -> [f64; 5] {
    [
        1.0,
        (2.0 * th).cos(),
        (2.0 * th).sin(),
        (4.0 * th).cos(),
        (4.0 * th).sin(),
    ]
}

fn eval_fourier(c: &[f64; 5], th: f64) -> f64 {
    fourier(th).iter().zip(c).map(|(b, c)| b * c).sum()
}

/// The largest and smallest |ω| of the fit of ω(θ) to `samples` (`fit_omega`,
/// over a period of θ sampled 3600 times) and the rms of the samples about it.
pub fn fitted_extremes(samples: &[(f64, f64)]) -> (f64, f64, f64) {
    let (c, noise) = fit_omega(samples);
    let (hi, lo) = (0..3600).fold((0.0_f64, f64::INFINITY), |(hi, lo), k| {
        let w = eval_fourier(&c, std::f64::consts::PI * k as f64 / 3600.0).abs();
        (hi.max(w), lo.min(w))
    });
    (hi, lo, noise)
}

fn ellipse_row(
    (length, h): (f64, f64),
    sim: &Simulation,
    history: Vec<(f64, f64, f64)>,
    seconds: f64,
    orbit: Orbit,
) -> EllipseRow {
    let gs = ELLIPSE.3;
    // skip the spin-up from rest (the first few steps)
    let settled: Vec<(f64, f64)> = history
        .iter()
        .filter(|(t, _, _)| *t >= 0.05)
        .map(|(_, th, w)| (*th, *w))
        .collect();
    let (raw_max, raw_min) = settled
        .iter()
        .fold((0.0_f64, f64::INFINITY), |(hi, lo), (_, w)| {
            (hi.max(w.abs() / gs), lo.min(w.abs() / gs))
        });
    let (max_omega, min_omega, noise) = fitted_extremes(&settled);
    let (max_omega, min_omega) = (max_omega / gs, min_omega / gs);
    let theta0 = history.first().map_or(ELLIPSE.2, |s| s.1);
    // the time θ takes to fall by `turn`, scaled to a full turn
    let turn = match orbit {
        Orbit::Full => std::f64::consts::TAU,
        Orbit::Half | Orbit::FirstHalf => std::f64::consts::PI,
    };
    let target = theta0 - turn;
    let period = history.windows(2).find_map(|w| {
        let ((t0, a, _), (t1, b, _)) = (w[0], w[1]);
        (a > target && b <= target)
            .then(|| (t0 + (t1 - t0) * (a - target) / (a - b)) * std::f64::consts::TAU / turn)
    });
    EllipseRow {
        length,
        h,
        orbit,
        max_omega,
        min_omega,
        raw_max,
        raw_min,
        noise: noise / gs,
        period,
        steps: sim.res.clock.step,
        iterations: sim
            .res
            .counters
            .get("StokesStep.iterations")
            .map_or(0.0, |c| c.mean()),
        seconds: seconds.max(sim.wall_seconds),
        history,
    }
}

fn write_ellipse_tables(dir: &Path, rows: &[EllipseRow]) -> Result<(), String> {
    let (rmax, rmin, rper) = CONFINED_ELLIPSE;
    let pct = |x: f64, r: f64| format!("{:+.2} %", 100.0 * (x / r - 1.0));
    let mut t = Table::new(
        &format!(
            "# jeffery_ellipse: ellipse 0.1 × 0.05 from θ0 = π/4 between walls in shear (H = 2, Gs = 1, Stokes)\n\n\
             Against the confined Stokes reference (docs/references.md §2): |ω|max = {rmax}, |ω|min = {rmin},\n\
             period {rper} (unbounded Jeffery: 0.8, 0.2, 5π = 15.708). The period is the time θ takes to fall by 2π\n\
             (full orbit), or twice the time it takes to fall by π (half orbit: ω(θ) has period π and the\n\
             centred ellipse is symmetric under the half turn, so the second half repeats the first).\n\
             |ω|max and |ω|min are those of a least-squares fit of ω(θ) by 1, cos 2θ, sin 2θ, cos 4θ, sin 4θ: as the\n\
             body turns over the fixed grid, ω jitters about the smooth orbit (rms about the fit: `noise`), and the\n\
             raw extremes (in brackets) carry that noise. L is the channel's periodic length: the seed's 2 (= H),\n\
             and 4, where the ellipse's periodic images are twice as far (the reference has none). Tolerance: ±{tol} %\n\
             on each of the three (the seed's 0.795 and 0.201 are within 0.6 % of Jeffery's).\n\n",
            tol = ELLIPSE_TOLERANCE_PCT
        ),
        &[
            ("L", "length"),
            ("h", "h"),
            ("orbit", "orbit"),
            ("steps", "steps"),
            ("\\|ω\\|max (raw)", "max_omega"),
            ("error", "max_error"),
            ("\\|ω\\|min (raw)", "min_omega"),
            ("error", "min_error"),
            ("", "raw_max"),
            ("", "raw_min"),
            ("noise", "noise"),
            ("period", "period"),
            ("error", "period_error"),
            ("verdict", "verdict"),
            ("Uzawa its/step", "iterations"),
            ("wall s", "seconds"),
        ],
    );
    for r in rows {
        let within = |x: f64, r: f64| (x / r - 1.0).abs() <= 0.01 * ELLIPSE_TOLERANCE_PCT;
        let mut verdict = super::Verdict::default()
            .check("|ω|max", within(r.max_omega, rmax))
            .check("|ω|min", within(r.min_omega, rmin));
        verdict = match r.period {
            Some(p) => verdict.check("period", within(p, rper)),
            None => verdict.note("period not reached"),
        };
        let (per, per_err) = match r.period {
            Some(p) => (format!("{p:.4}"), pct(p, rper)),
            None => ("not reached".into(), "–".into()),
        };
        t.row(&[
            cell(r.length, r.length),
            cell(format!("1/{:.0}", 1.0 / r.h), r.h),
            cell(r.orbit.label(), r.orbit.label()),
            cell(r.steps, r.steps),
            cell(
                format!("{:.5} ({:.5})", r.max_omega, r.raw_max),
                r.max_omega,
            ),
            cell(pct(r.max_omega, rmax), r.max_omega / rmax - 1.0),
            cell(
                format!("{:.5} ({:.5})", r.min_omega, r.raw_min),
                r.min_omega,
            ),
            cell(pct(r.min_omega, rmin), r.min_omega / rmin - 1.0),
            cell("", r.raw_max),
            cell("", r.raw_min),
            cell(format!("{:.4}", r.noise), r.noise),
            cell(per, r.period.map_or(String::new(), |p| p.to_string())),
            cell(
                per_err,
                r.period
                    .map_or(String::new(), |p| (p / rper - 1.0).to_string()),
            ),
            verdict.cell(),
            cell(format!("{:.0}", r.iterations), r.iterations),
            cell(format!("{:.0}", r.seconds), r.seconds),
        ]);
    }
    t.write(dir, "jeffery_ellipse")
}

/// θ(t) and ω(t) of each run against Jeffery's unbounded orbit.
fn plot_ellipse(path: &Path, rows: &[&EllipseRow]) -> Result<(), String> {
    use plotters::prelude::*;
    let root = super::canvas(path, (1000, 900))?;
    let (top, bottom) = root.split_vertically(450);
    let t_end = rows
        .iter()
        .filter_map(|r| r.history.last().map(|s| s.0))
        .fold(1.0_f64, f64::max);
    let theta_lo = rows
        .iter()
        .flat_map(|r| r.history.iter().map(|s| s.1))
        .fold(jeffery_theta(t_end), f64::min)
        - 0.3;
    let jeffery: Vec<(f64, f64)> = (0..=1000)
        .map(|k| {
            let t = t_end * k as f64 / 1000.0;
            (t, jeffery_theta(t))
        })
        .collect();
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let mut chart = super::chart(
        &top,
        "ellipse between walls in shear: θ(t)",
        0.0..t_end,
        theta_lo..1.0,
        ("t Gs", "θ [rad]"),
    )?;
    chart
        .draw_series(LineSeries::new(
            jeffery.iter().copied(),
            BLACK.stroke_width(2),
        ))
        .map_err(e)?
        .label("Jeffery's orbit, unbounded shear (analytic)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    let colors = [RED, BLUE, GREEN, MAGENTA, CYAN];
    for (k, r) in rows.iter().enumerate() {
        let c = colors[k % colors.len()];
        chart
            .draw_series(LineSeries::new(r.history.iter().map(|s| (s.0, s.1)), c))
            .map_err(e)?
            .label(format!(
                "cellflow, L = {}, h = 1/{:.0}",
                r.length,
                1.0 / r.h
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
    }
    super::legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    let mut chart = super::chart(
        &bottom,
        "|ω|(t) / Gs",
        0.0..t_end,
        0.0..0.9,
        ("t Gs", "|ω| / Gs"),
    )?;
    let (a, b, _, gs) = ELLIPSE;
    let jeffery_omega = jeffery.iter().map(|(t, th)| {
        (
            *t,
            gs * (a * a * th.sin().powi(2) + b * b * th.cos().powi(2)) / (a * a + b * b),
        )
    });
    chart
        .draw_series(LineSeries::new(jeffery_omega, BLACK.stroke_width(2)))
        .map_err(e)?
        .label("Jeffery, unbounded (analytic)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    // the table's reference: the confined |ω|max and |ω|min
    let (rmax, rmin, _) = CONFINED_ELLIPSE;
    for (k, level) in [rmax, rmin].into_iter().enumerate() {
        let dashes = (0..60).map(|i| {
            let t0 = t_end * f64::from(i) / 60.0;
            PathElement::new(
                vec![(t0, level), (t0 + 0.5 * t_end / 60.0, level)],
                BLACK.stroke_width(1),
            )
        });
        let series = chart.draw_series(dashes).map_err(e)?;
        if k == 0 {
            series
                .label("confined reference |ω|max, |ω|min (the table's)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 8, y)], BLACK));
        }
    }
    for (k, r) in rows.iter().enumerate() {
        let c = colors[k % colors.len()];
        chart
            .draw_series(LineSeries::new(
                r.history
                    .iter()
                    .filter(|s| s.0 >= 0.05)
                    .map(|s| (s.0, s.2.abs() / gs)),
                c,
            ))
            .map_err(e)?;
    }
    super::legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fit recovers Jeffery's ω(θ) = c0 + c1 cos 2θ from noisy samples.
    #[test]
    fn omega_fit_recovers_a_smooth_orbit_under_noise() {
        let samples: Vec<(f64, f64)> = (0..2000)
            .map(|k| {
                let th = -0.01 * k as f64;
                let noise = 0.01 * (37.0 * th).sin();
                (th, -0.5 + 0.3 * (2.0 * th).cos() + noise)
            })
            .collect();
        let (c, rms) = fit_omega(&samples);
        assert!(
            (c[0] + 0.5).abs() < 1e-3 && (c[1] - 0.3).abs() < 1e-3,
            "{c:?}"
        );
        assert!((rms - 0.01 / 2f64.sqrt()).abs() < 1e-3, "rms {rms}");
    }

    /// Jeffery's θ(t) starts at θ0, turns clockwise at the rate of the
    /// orbit equation, and falls by 2π in one period 5π/Gs.
    #[test]
    fn jeffery_orbit_formula() {
        let (a, b, theta0, gs) = ELLIPSE;
        assert!((jeffery_theta(0.0) - theta0).abs() < 1e-14);
        let rate =
            |th: f64| -gs * (a * a * th.sin().powi(2) + b * b * th.cos().powi(2)) / (a * a + b * b);
        for t in [0.3, 2.0, 7.0, 12.5] {
            let d = 1e-5;
            let num = (jeffery_theta(t + d) - jeffery_theta(t - d)) / (2.0 * d);
            assert!((num - rate(jeffery_theta(t))).abs() < 1e-8, "t = {t}");
        }
        let period = 5.0 * std::f64::consts::PI / gs;
        assert!((jeffery_theta(period) - (theta0 - std::f64::consts::TAU)).abs() < 1e-12);
    }
}
