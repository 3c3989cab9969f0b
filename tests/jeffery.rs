//! Coarse tiers of the Jeffery-orbit validations (`cellflow validate
//! jeffery_circle | jeffery_ellipse` runs them at full resolution): a rigid
//! circle and a rigid ellipse centred between walls in Couette flow,
//! Stokes, DLM/FD, against the confined Stokes reference
//! (docs/references.md §1–§2).

use cellflow::prelude::*;

const CIRCLE: &str = include_str!("../scenarios/jeffery_circle.ron");
const ELLIPSE: &str = include_str!("../scenarios/jeffery_ellipse.ron");

fn sim(text: &str, sets: &[&str]) -> Simulation {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let loaded =
        cellflow::scenario::load_str("jeffery.ron".as_ref(), text, &sets, &Registry::builtin())
            .unwrap();
    Simulation::new(loaded).unwrap()
}

fn particle(sim: &Simulation) -> (f64, f64) {
    let mut out = (0.0, 0.0);
    sim.for_each_particle(|_, p| out = (p.angle, p.angular_velocity));
    out
}

/// The seed's circle a = 0.15 (κ = 0.15) at h = 1/64: |ω|/(Gs/2) within
/// 0.5 % of the confined value 0.987473. The full validation measures
/// +0.02 % here and +0.22 % at h = 1/128 in the seed's domain (−0.21 % and
/// 0.00 % with periodic length 4); 0.5 % is the target for the
/// full resolution, which this grid already meets for this radius.
#[test]
fn circle_turns_at_the_confined_stokes_rate() {
    let mut s = sim(
        CIRCLE,
        &["domain.h=0.015625", "outputs.csv=None", "outputs.png=None"],
    );
    let (mut sum, mut n) = (0.0, 0);
    for step in 1..=150 {
        s.step().unwrap();
        if step > 100 {
            sum += particle(&s).1;
            n += 1;
        }
    }
    let ratio = (sum / n as f64).abs() / 0.5;
    let err = ratio / 0.987473 - 1.0;
    eprintln!(
        "circle h = 1/64: |omega|/(Gs/2) = {ratio:.5} ({:+.3} %)",
        100.0 * err
    );
    assert!(err.abs() < 0.005, "|omega|/(Gs/2) = {ratio}");
}

/// Half an orbit of the ellipse 0.1 × 0.05 from θ0 = π/4 at h = 1/64,
/// Δt = 1e-2 and solver tolerance 1e-4 (ten times the seed's Δt and the
/// scenario's tolerance, to keep the test at seconds): the extremes of the
/// fitted ω(θ) (`validate::fitted_extremes`: the grid-locking jitter averaged
/// out) and twice the time to turn by π, against the confined reference
/// |ω|max = 0.80139, |ω|min = 0.19617, period 15.8509.
///
/// Tolerances from the validation runs: at this h with Δt = 1e-3 and
/// tolerance 1e-5 (`validate jeffery_ellipse --quick`) the errors are
/// −0.35 % and +0.81 %; this tier measures −0.50 %, +1.35 % and −0.35 % on
/// the period, the larger Δt and looser tolerance moving the extremes by up
/// to 0.55 %. Asserted: 1 % on |ω|max and the period (the target),
/// 2 % on |ω|min, whose discretisation error on this grid is 0.8 %.
#[test]
fn ellipse_follows_the_confined_jeffery_orbit() {
    let sets = [
        "domain.h=0.015625",
        "time.dt=1e-2",
        "outputs.csv=None",
        "outputs.png=None",
        "systems[0]=StokesStep(tolerance: 1e-4, max_iterations: 3000)",
    ];
    let mut s = sim(ELLIPSE, &sets);
    let theta0 = particle(&s).0;
    let target = theta0 - std::f64::consts::PI;
    let mut samples = Vec::new();
    let mut half_period = None;
    let mut last = (0.0, theta0);
    while half_period.is_none() && s.res.clock.time < 9.0 {
        s.step().unwrap();
        let (th, w) = particle(&s);
        let t = s.res.clock.time;
        if t >= 0.05 {
            samples.push((th, w));
        }
        if last.1 > target && th <= target {
            half_period = Some(last.0 + (t - last.0) * (last.1 - target) / (last.1 - th));
        }
        last = (t, th);
    }
    let (hi, lo, noise) = cellflow::cli::validate::fitted_extremes(&samples);
    let period = 2.0 * half_period.expect("the ellipse turned by pi");
    let e = |x: f64, r: f64| x / r - 1.0;
    eprintln!(
        "ellipse h = 1/64: |omega| max {hi:.5} ({:+.2} %), min {lo:.5} ({:+.2} %), period {period:.4} ({:+.2} %), noise {noise:.4}",
        100.0 * e(hi, 0.80139),
        100.0 * e(lo, 0.19617),
        100.0 * e(period, 15.8509)
    );
    assert!(e(hi, 0.80139).abs() < 0.01, "|omega|max {hi}");
    assert!(e(lo, 0.19617).abs() < 0.02, "|omega|min {lo}");
    assert!(e(period, 15.8509).abs() < 0.01, "period {period}");
}
