//! A force system written outside the crate, registered by name, run from
//! a RON scenario that names it on the whole `cellflow` command line.
//!
//!     cargo run --release --example custom_force -- run examples/custom_force.ron
//!     cargo run --release --example custom_force -- run --resume out/custom_force --steps 2000
//!     cargo run --release --example custom_force -- check examples/custom_force.ron
//!     cargo run --release --example custom_force -- verify out/custom_force
//!
//! `main` is the user's whole program: it registers `BodyForce` on the
//! built-in systems and hands over to [`cellflow::cli::main_with`], so
//! `run`, `check`, `systems`, `validate`, `status`, `sweep`, `--set` and
//! `--resume` all know the new system. One command of its own goes in
//! front: `verify DIR` checks the run in DIR against the physics.
//!
//! `BodyForce` pushes every membrane node with the same force F. In the
//! free-draining model a node moves at force/drag, and a circle (s* = 1)
//! feels no internal force, so the cell's centroid travels exactly
//! F/γ · t: `verify` reads the run's cells.csv and says so, row by row.

use std::path::Path;
use std::process::ExitCode;

use cellflow::prelude::*;
use cellflow::scenario::FluidModel;

/// Uniform force on every membrane node. Reads: —. Writes: Membrane.forces (+=).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BodyForce {
    /// force per node [N/m]
    pub per_node: DVec2,
}

impl System for BodyForce {
    fn name(&self) -> &'static str {
        "BodyForce"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let mut n = 0;
        for m in ctx.world.query_mut::<&mut Membrane>() {
            m.forces.iter_mut().for_each(|f| *f += self.per_node);
            n += m.len();
        }
        ctx.processed(n);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::NOTHING
    }

    fn writes(&self) -> Access {
        Access::MEMBRANE_FORCES
    }
}

impl Configurable for BodyForce {
    const DOC: &'static str = "the same force on every membrane node";
    const PARAMS: &'static [ParamDoc] = &[ParamDoc {
        name: "per_node",
        dim: Dim::ForcePerLength,
        doc: "force per node (force/length in the scenario's units)",
    }];
}

/// The built-in systems plus `BodyForce`.
pub fn registry() -> Registry {
    let mut r = Registry::builtin();
    r.force::<BodyForce>("BodyForce");
    r
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("verify") {
        let dir = args.get(2).map_or("out/custom_force", String::as_str);
        return match verify(Path::new(dir)) {
            Ok(worst) => {
                println!("every row moves at force/drag (largest relative difference {worst:.1e})");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {dir}: {e}");
                ExitCode::FAILURE
            }
        };
    }
    cellflow::cli::main_with(registry())
}

/// Checks the run in `dir` (its scenario.ron and cells.csv): every cell's
/// centroid has moved by F/γ · t along F, to round-off (1e-9 relative; a
/// centroid of 1e-5 m carries 1e-21 m of it). Returns the largest
/// relative difference, or what is wrong.
pub fn verify(dir: &Path) -> Result<f64, String> {
    let loaded = cellflow::scenario::load(&dir.join("scenario.ron"), &[], &registry())
        .map_err(|e| e.to_string())?;
    let drag = match loaded.setup.fluid {
        FluidModel::FreeDraining { drag } => drag,
        _ => return Err("not a free-draining run: the drift is not force/drag".into()),
    };
    let (_, _, params) = loaded
        .pipeline
        .schedule()
        .into_iter()
        .find(|(_, name, _)| *name == "BodyForce")
        .ok_or("the run has no BodyForce")?;
    let force: BodyForce = ron::from_str(params).map_err(|e| e.to_string())?;
    let speed = force.per_node / drag;
    let csv = std::fs::read_to_string(dir.join("cells.csv")).map_err(|e| e.to_string())?;
    let mut lines = csv.lines();
    let head: Vec<&str> = lines
        .next()
        .ok_or("cells.csv is empty")?
        .split(',')
        .collect();
    let col = |name: &str| {
        head.iter()
            .position(|h| *h == name)
            .ok_or(format!("no column {name}"))
    };
    let (t, cell, cx, cy) = (col("t")?, col("cell")?, col("cx")?, col("cy")?);
    let mut start = std::collections::BTreeMap::new();
    let mut worst = 0.0f64;
    let mut rows = 0;
    for line in lines {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        let at = DVec2::new(v[cx], v[cy]);
        let &mut (t0, c0) = start.entry(v[cell] as u64).or_insert((v[t], at));
        let (moved, want) = (at - c0, speed * (v[t] - t0));
        if want.length() > 0.0 {
            worst = worst.max((moved - want).length() / want.length());
            rows += 1;
        }
    }
    if rows == 0 {
        return Err("no row after the first: nothing moved yet".into());
    }
    if worst > 1e-9 {
        return Err(format!(
            "a centroid is {worst:.2e} (relative) off force/drag · t = ({:.6e}, {:.6e}) m/s · t",
            speed.x, speed.y
        ));
    }
    Ok(worst)
}
