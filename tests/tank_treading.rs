//! The coarse tier of `cellflow validate tank_treading`: a red cell (s* =
//! 0.7) tank-treading in shear between walls, 2R0/H = 0.8, boundary case II
//! (Dirichlet ends), on a grid twice as coarse (h = 0.25 µm) in a 20 µm
//! window, Δt = 4e-5 ms (half its stable limit there: 8e-5 runs, 1.6e-4
//! blows up), for 3 strain units.

use cellflow::prelude::*;

const TANK_TREADING: &str = include_str!("../scenarios/tank_treading.ron");

/// (ψ [deg], v_tt/(γ̇R0/2), largest spring strain) of cell 0 at 3 strain units.
fn coarse_run() -> (f64, f64, f64) {
    let sets: Vec<String> = [
        "domain.h=0.25",
        "domain.size=(20.0, 7.0)",
        "bodies[0].centre=(10.0, 3.5)",
        "time.dt=4e-5",
        "time.stop=10.909090909090908",
        "systems=[MorseRepulsion(kr: 1e-9)]",
        "outputs.png=None",
        "outputs.csv=None",
    ]
    .map(String::from)
    .to_vec();
    let loaded = cellflow::scenario::load_str(
        "tt.ron".as_ref(),
        TANK_TREADING,
        &sets,
        &Registry::builtin(),
    )
    .unwrap();
    let mut sim = Simulation::new(loaded).unwrap();
    let steps = sim.setup.time.total_steps();
    let shear = sim.res.params.shear_rate;
    let mut worst = 0.0_f64;
    for step in 0..steps {
        sim.step().unwrap();
        if step % 1000 == 0 {
            sim.for_each_cell(|_, m| worst = worst.max(CellDiagnostics::of(m, shear).max_strain));
        }
    }
    let mut out = (0.0, 0.0, worst);
    sim.for_each_cell(|_, m| {
        let d = CellDiagnostics::of(m, shear);
        out = (
            d.angle.to_degrees(),
            d.tt_velocity.abs(),
            worst.max(d.max_strain),
        );
    });
    out
}

/// At 3 strain units the cell is still turning towards its steady
/// inclination (ψ rises ~0.5° per strain unit then, relaxing over ~1.2
/// strain units), so the coarse run is compared with the full-resolution
/// run at the same time: h = 0.125 µm, the seed's 80 µm window, Δt = 2e-5
/// ms (`validate tank_treading`, folder II_s0.70_dt2e-5) gives ψ = 17.174°
/// and v_tt/(γ̇R0/2) = 0.5106 at 3 strain units (interpolated between its
/// samples at 2.9975 and 3.0030). This coarse run measures ψ = 17.283°
/// (+0.11°) and v_tt = 0.4842 (−5.2 %: the wider kernel of the coarse grid
/// smears the membrane's tangential motion). The bounds are twice those
/// differences plus the comparison's resolution (0.1°, 0.5 %): 0.32° and
/// 11 %. The spring strain stays below the seed's 0.01 % (8.4e-5 measured;
/// the rest shape has 8.3e-5 already).
#[test]
fn a_coarse_tank_treading_cell_inclines_like_the_full_run() {
    const FULL_PSI: f64 = 17.174;
    const FULL_VTT: f64 = 0.5106;
    let (psi, vtt, strain) = coarse_run();
    eprintln!(
        "coarse tank-treading at 3 strain units: psi = {psi:.3} deg, v_tt = {vtt:.4}, max strain {strain:.2e}"
    );
    assert!(
        (psi - FULL_PSI).abs() < 0.32,
        "psi = {psi} deg, full run {FULL_PSI}"
    );
    assert!(
        (vtt / FULL_VTT - 1.0).abs() < 0.11,
        "v_tt = {vtt}, full run {FULL_VTT}"
    );
    assert!(strain < 1e-4, "max spring strain {strain:e}");
}
