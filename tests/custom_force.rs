//! A force system from outside the crate (examples/custom_force.rs) is
//! registered by name, built from the RON file that names it, and acts.

#[allow(dead_code)]
#[path = "../examples/custom_force.rs"]
mod custom_force;

use cellflow::prelude::*;
use std::path::Path;

#[test]
fn body_force_from_ron_drifts_the_cell_at_force_over_drag() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/custom_force.ron");
    let mut sim = cellflow::scenario::simulation(
        &file,
        &["time.stop=1e-3".into()],
        &custom_force::registry(),
    )
    .unwrap();
    assert!(sim.pipeline.contains("BodyForce"));
    let mut c0 = DVec2::ZERO;
    sim.for_each_cell(|_, m| c0 = centroid(&m.positions));
    let steps = sim.setup.time.total_steps();
    sim.proceed(steps).unwrap();
    let mut c1 = DVec2::ZERO;
    sim.for_each_cell(|_, m| c1 = centroid(&m.positions));
    // per_node = 1e-7 N/µm = 0.1 N/m, drag 1 g/(cm s) = 0.1 Pa s: 1 m/s for 1 µs.
    // A circle feels no internal force, so the drift is exact up to round-off
    // of the positions (1e-5 m × 1e-15).
    let expected = DVec2::new(1.0 * sim.res.clock.time, 0.0);
    assert!(
        ((c1 - c0) - expected).length() < 1e-18,
        "moved {:?}, expected {expected:?}",
        c1 - c0
    );
}

/// The example's own `main` is the whole command line: `run` of the
/// scenario naming BodyForce (with `--set` and `--out`), `--resume` to
/// extend it, `check` and `systems`, all through `cellflow::cli` with the
/// user's registry; the example's `verify` then finds every cells.csv row
/// moving at force/drag (to 1e-9). The built-in registry refuses the
/// scenario (exit 2), so the user's system is what ran.
#[test]
fn a_user_main_on_cellflow_cli_runs_its_system_and_resumes() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/custom_force.ron");
    let file = file.to_str().unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("custom_force_cli");
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("run");
    let out = out.to_str().unwrap();
    let cli = |args: &[&str]| {
        let mut all = vec!["custom_force"];
        all.extend_from_slice(args);
        cellflow::cli::main_from(all, custom_force::registry())
    };
    let code = |c: std::process::ExitCode| format!("{c:?}");
    let ok = code(std::process::ExitCode::SUCCESS);
    let sets = [
        "--set",
        "outputs.png=None",
        "--set",
        "outputs.csv=(every: Steps(50))",
    ];
    let mut run = vec!["run", file, "--out", out, "--quiet", "--steps", "300"];
    run.extend_from_slice(&sets);
    assert_eq!(code(cli(&run)), ok);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("run/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 300);
    assert_eq!(
        code(cli(&["run", "--resume", out, "--steps", "600", "--quiet"])),
        ok
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("run/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 600);
    let worst = custom_force::verify(&dir.join("run")).unwrap_or_else(|e| panic!("{e}"));
    assert!(worst < 1e-9, "{worst:e}");
    let csv = std::fs::read_to_string(dir.join("run/cells.csv")).unwrap();
    assert!(
        csv.lines().any(|l| l.split(',').nth(1) == Some("600")),
        "row of step 600:\n{csv}"
    );
    assert_eq!(code(cli(&["check", file])), ok);
    assert_eq!(code(cli(&["systems"])), ok);
    // the built-in command line does not know BodyForce
    let builtin = cellflow::cli::main_from(["cellflow", "check", file], Registry::builtin());
    assert_eq!(code(builtin), code(std::process::ExitCode::from(2)));
}

/// Puts a NaN into one fluid force value at a given step (writes: FluidGrid.force).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct PoisonFluid {
    at_step: u64,
    node: usize,
}

impl System for PoisonFluid {
    fn name(&self) -> &'static str {
        "PoisonFluid"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        if ctx.res.clock.step == self.at_step {
            ctx.res.fluid.force[self.node].y = f64::NAN;
        }
        Ok(())
    }

    fn writes(&self) -> Access {
        Access::FLUID_FORCE
    }
}

impl Configurable for PoisonFluid {
    const DOC: &'static str = "a NaN in the fluid force at one step (a test of NanCheck)";
    const PARAMS: &'static [ParamDoc] = &[];
}

/// NanCheck stops the run at the system that wrote a non-finite fluid
/// value, at that step, wherever the value is (last node, odd node: the
/// check sums the fields in partial sums and a remainder).
#[test]
fn nan_check_names_the_system_that_wrote_a_nan_into_the_fluid() {
    let mut r = Registry::builtin();
    r.force::<PoisonFluid>("PoisonFluid");
    let text = "Scenario(name: \"nan\", units: (base: Seed), domain: (size: (10.0, 10.0), h: 0.5),
        fluid: Stokes(viscosity: 0.012), materials: {}, bodies: [],
        systems: [PoisonFluid(at_step: 3, node: 0)], time: (dt: 1e-5, stop: 1e-4), outputs: (csv: None))";
    let nodes = 21 * 21;
    for node in [0, 1, 230, nodes - 2, nodes - 1] {
        let sets = [format!("systems[0].node={node}")];
        let loaded = cellflow::scenario::load_str(Path::new("nan.ron"), text, &sets, &r).unwrap();
        let mut sim = Simulation::new(loaded).unwrap();
        assert_eq!(sim.res.fluid.len(), nodes);
        match sim.proceed(10) {
            Err(SimError::NonFinite { system, step, .. }) => {
                assert_eq!((system.as_str(), step), ("PoisonFluid", 3), "node {node}")
            }
            other => panic!("node {node}: expected NonFinite, got {other:?}"),
        }
    }
}

#[allow(dead_code)]
#[path = "../examples/porous_drag.rs"]
mod porous_drag;

/// The user's fluid-coupled system (examples/porous_drag.rs), named in RON,
/// turns Poiseuille flow into Brinkman's: the centre-line speed within 1e-3
/// of (G ℓ²/µ)(1 − 1/cosh(H/2ℓ)) (measured 2.3e-4 at 32 cells across, second
/// order; a drag 1 % off moves it by about 3e-3, and none at all by 42 %).
#[test]
fn porous_drag_from_ron_gives_the_brinkman_profile() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/porous_drag.ron");
    let mut sim = cellflow::scenario::simulation(&file, &[], &porous_drag::registry())
        .expect("the example scenario loads");
    let steps = sim.setup.time.total_steps();
    sim.proceed(steps).expect("it runs");
    let (predicted, measured) = porous_drag::centre_speeds(&sim, sim.setup.domain.size.y / 2.0);
    assert!(
        (measured / predicted - 1.0).abs() < 1e-3,
        "centre-line speed {measured:e} m/s against Brinkman's {predicted:e} m/s"
    );
}
