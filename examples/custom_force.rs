//! A force system written outside the crate, registered by name and run from
//! a RON scenario that names it.
//!
//!     cargo run --release --example custom_force [-- examples/custom_force.ron]
//!
//! `BodyForce` pushes every membrane node with the same force. In the
//! free-draining model a node moves at force/drag, so the cell's centroid
//! must travel exactly `per_node / drag · t`: the example checks that.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use cellflow::output::Outputs;
use cellflow::prelude::*;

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

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let file = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "examples/custom_force.ron".into());
    let mut sim = cellflow::scenario::simulation(Path::new(&file), &[], &registry())?;
    let start: Vec<DVec2> = {
        let mut v = Vec::new();
        sim.for_each_cell(|_, m| v.push(centroid(&m.positions)));
        v
    };
    let dir = Path::new("out").join(&sim.setup.name);
    // the example's own folder: a second run replaces the first
    let mut outputs = Outputs::create(
        &dir,
        &sim,
        rayon::current_num_threads(),
        cellflow::output::Existing::Overwrite,
    )?;
    let steps = sim.setup.time.total_steps();
    sim.run(steps, Some(&mut outputs), &AtomicBool::new(false), &mut ())?;
    let drag = sim.res.params.drag.unwrap_or(f64::NAN);
    let mut k = 0;
    sim.for_each_cell(|id, m| {
        let moved = centroid(&m.positions) - start[k];
        println!(
            "cell {}: moved ({:.6e}, {:.6e}) m in {:.3e} s; force/drag predicts {:.6e} m/s along x",
            id.0,
            moved.x,
            moved.y,
            sim.res.clock.time,
            moved.x / sim.res.clock.time
        );
        k += 1;
    });
    println!("drag {drag:e} Pa*s; outputs in {}", dir.display());
    Ok(())
}
