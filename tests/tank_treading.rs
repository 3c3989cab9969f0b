//! The coarse tier of `cellflow validate tank_treading`: a red cell (s* =
//! 0.7) tank-treading in shear between walls, 2R0/H = 0.8, boundary case II
//! (Dirichlet ends), on a grid twice as coarse (h = 0.25 µm) in a 20 µm
//! window, Δt = 4e-5 ms (half its stable limit there: 8e-5 runs, 1.6e-4
//! blows up), for 3 strain units; and on the same grid, the seed's three
//! boundary cases against each other over the first eighth of a strain
//! unit.

use cellflow::prelude::*;

const TANK_TREADING: &str = include_str!("../scenarios/tank_treading.ron");

/// The coarse tier's simulation: h = 0.25 µm, Δt = 4e-5 ms, repulsion only
/// (no SteadyState, no outputs), with the further `--set`s `extra` (the
/// window, the cell's place, the stop, the ends).
fn coarse_sim(extra: &[&str]) -> Simulation {
    let sets: Vec<String> = [
        "domain.h=0.25",
        "time.dt=4e-5",
        "systems=[MorseRepulsion(kr: 1e-9)]",
        "outputs.png=None",
        "outputs.csv=None",
    ]
    .iter()
    .chain(extra)
    .map(|s| s.to_string())
    .collect();
    let loaded = cellflow::scenario::load_str(
        "tt.ron".as_ref(),
        TANK_TREADING,
        &sets,
        &Registry::builtin(),
    )
    .unwrap();
    Simulation::new(loaded).unwrap()
}

/// Cell 0's diagnostics every `every` steps (from step 0) and at the end.
fn history(sim: &mut Simulation, every: u64) -> Vec<CellDiagnostics> {
    let steps = sim.setup.time.total_steps();
    let shear = sim.res.params.shear_rate;
    let mut out = Vec::new();
    for step in 0..steps {
        if step % every == 0 {
            sim.for_each_cell(|_, m| out.push(CellDiagnostics::of(m, shear)));
        }
        sim.step().unwrap();
    }
    sim.for_each_cell(|_, m| out.push(CellDiagnostics::of(m, shear)));
    out
}

/// (ψ [deg], v_tt/(γ̇R0/2), largest spring strain) of cell 0 at 3 strain
/// units, in the 20 µm window.
fn coarse_run() -> (f64, f64, f64) {
    let mut sim = coarse_sim(&[
        "domain.size=(20.0, 7.0)",
        "bodies[0].centre=(10.0, 3.5)",
        "time.stop=10.909090909090908",
    ]);
    let h = history(&mut sim, 1000);
    let last = h.last().unwrap();
    let worst = h.iter().map(|d| d.max_strain).fold(0.0, f64::max);
    (last.angle.to_degrees(), last.tt_velocity.abs(), worst)
}

/// At 3 strain units the cell is still turning towards its steady
/// inclination (ψ rises ~0.5° per strain unit then, relaxing over ~1.2
/// strain units), so the coarse run is compared with the full-resolution
/// run at the same time: h = 0.125 µm, the seed's 80 µm window, Δt = 2e-5
/// ms (`validate tank_treading`, then folder II_s0.70_dt2e-5, later
/// case=II_s=0.7, now s=0.7_dt=2e-5) gives ψ = 17.173° and v_tt/(γ̇R0/2) = 0.5106 at 3 strain
/// units (interpolated between its samples at 2.9975 and 3.0030). This
/// coarse run measures ψ = 17.283° (+0.11°) and v_tt = 0.4842 (−5.2 %: the
/// wider kernel of the coarse grid smears the membrane's tangential
/// motion, an offset of the grid, not an error to be tolerated either
/// way). So ψ is bounded by twice its difference plus the comparison's
/// resolution, 0.32° (1.9 % of ψ), and v_tt to the coarse grid's offset,
/// −5.2 % ± 1.5 % (the full run's interpolation, 0.5 %, and the two Δt):
/// a v_tt 10 % off in either direction, or 5 %, fails (the bound was ±11 %
/// around the full run, which a 10 % error passed). The spring strain
/// stays below the seed's 0.01 % (8.4e-5 measured; the rest shape has
/// 8.3e-5 already).
#[test]
fn a_coarse_tank_treading_cell_inclines_like_the_full_run() {
    const FULL_PSI: f64 = 17.173;
    const FULL_VTT: f64 = 0.5106;
    let (psi, vtt, strain) = coarse_run();
    eprintln!(
        "coarse tank-treading at 3 strain units: psi = {psi:.3} deg, v_tt = {vtt:.4}, max strain {strain:.2e}"
    );
    assert!(
        (psi - FULL_PSI).abs() < 0.32,
        "psi = {psi} deg, full run {FULL_PSI}"
    );
    // the coarse grid's offset from the full run (see above)
    const COARSE_OFFSET: f64 = -0.052;
    assert!(
        (vtt / FULL_VTT - 1.0 - COARSE_OFFSET).abs() < 0.015,
        "v_tt = {vtt}, full run {FULL_VTT}: {:+.1} % (the coarse grid's offset is {:+.1} %)",
        100.0 * (vtt / FULL_VTT - 1.0),
        100.0 * COARSE_OFFSET
    );
    assert!(strain < 1e-4, "max spring strain {strain:e}");
}

/// The seed's boundary cases differ only at the window's ends: I a longer
/// window, III a do-nothing left end. Along a channel a Stokes disturbance
/// decays like e^(−4.21 x/H) (the slowest Papkovich–Fadle mode), so what
/// an end d from the cell does reaches it weakened by about
/// e^(−2 · 4.21 d/H).
///
/// In a 40 µm window the cell's tips are 16 µm from the ends: 4e-9. That
/// and the fluid solver's tolerance (a relative residual of 1e-8) put the
/// differences near 1e-8 of ψ's 1.4°, some 1e-8°. So the three cases, II
/// (40 µm), III (40 µm, do-nothing left) and I (56 µm, the seed's 112/80),
/// are one problem and agree to 1e-6° and 1e-6 γ̇R0/2 (two orders above
/// the estimate) at every sample over the first eighth of a strain unit,
/// where ψ rises from 0 to 1.4° (the full run's 1.42° at that time) and the
/// flow changes fastest. In the seed's 80 µm window the tips are 36 µm from
/// the ends, and the full runs agree to 1e-10°.
///
/// That the comparison sees the ends at all: in a 20 µm window the tips
/// are 6 µm from them, e^(−2 · 4.21 · 6/7) ≈ 7e-4 of ψ's 1.4°, some 1e-3°,
/// so there cases II and III differ by more than 1e-4°. (Were the
/// do-nothing end not applied, they would be the same to the bit.)
#[test]
fn the_boundary_cases_agree_when_the_ends_are_far_from_the_cell() {
    const STOP: &str = "time.stop=0.45454545454545453"; // an eighth of a strain unit
    let run = |extra: &[&str]| history(&mut coarse_sim(&[extra, &[STOP]].concat()), 250);
    // the largest differences of ψ [deg] and v_tt over the samples
    let worst = |a: &[CellDiagnostics], b: &[CellDiagnostics]| {
        assert_eq!(a.len(), b.len());
        a.iter().zip(b).fold((0.0_f64, 0.0_f64), |(p, v), (x, y)| {
            (
                p.max((x.angle - y.angle).abs().to_degrees()),
                v.max((x.tt_velocity - y.tt_velocity).abs()),
            )
        })
    };
    let window = |l: f64| {
        [
            format!("domain.size=({l}, 7.0)"),
            format!("bodies[0].centre=({}, 3.5)", l / 2.0),
        ]
    };
    let with = |l: f64, more: &[&str]| {
        let w = window(l);
        run(&[&[w[0].as_str(), w[1].as_str()], more].concat())
    };
    let two = with(40.0, &[]);
    let end = two.last().unwrap().angle.to_degrees();
    // the comparison is over a turning cell, not one at rest
    assert!(end > 1.0, "the cell turned to {end} deg only");
    for (case, h) in [
        ("III", with(40.0, &["fluid.left=DoNothing"])),
        ("I", with(56.0, &[])),
    ] {
        let (dpsi, dv) = worst(&h, &two);
        eprintln!(
            "case {case} against II over {} samples to psi = {end:.2} deg: max |dpsi| = {dpsi:.1e} deg, max |dv_tt| = {dv:.1e}",
            h.len()
        );
        assert!(dpsi < 1e-6, "case {case}: max |dpsi| = {dpsi:e} deg");
        assert!(dv < 1e-6, "case {case}: max |dv_tt| = {dv:e}");
    }
    let (near, _) = worst(&with(20.0, &["fluid.left=DoNothing"]), &with(20.0, &[]));
    eprintln!("cases III and II in a 20 um window: max |dpsi| = {near:.1e} deg");
    assert!(near > 1e-4, "20 um window: max |dpsi| = {near:e} deg");
}
