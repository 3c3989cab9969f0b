//! A fluid-coupled system written outside the crate, on the public API only:
//! a porous-medium (Brinkman) drag f = −(µ/ℓ²) u that depends on the local
//! flow, added to the grid's force density before each fluid solve.
//!
//!     cargo run --release --example porous_drag [-- examples/porous_drag.ron]
//!
//! In a channel of height H driven by the body force G of Poiseuille flow,
//! the steady Brinkman profile is
//! u(y) = (G ℓ²/µ) [1 − cosh((y − H/2)/ℓ) / cosh(H/(2ℓ))]:
//! the drag flattens the parabola. The drag is taken from the grid velocity
//! of the step before (the force stage runs before the fluid stage), so the
//! steps are a fixed-point iteration whose error shrinks by H²/(π²ℓ²) a step
//! (0.41 for ℓ = H/2). The example runs to the steady state and checks the
//! centre-line speed against the formula.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use cellflow::prelude::*;

/// Brinkman drag of a porous medium on the fluid. Reads: FluidGrid.velocity,
/// Params.viscosity. Writes: FluidGrid.force (+=).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PorousDrag {
    /// ℓ \[m\]: the Brinkman screening length √(µ/k) of the medium.
    pub screening_length: f64,
}

impl System for PorousDrag {
    fn name(&self) -> &'static str {
        "PorousDrag"
    }

    fn setup(&mut self, _world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        // `is_nan` too: a NaN length is refused with the rest
        if self.screening_length <= 0.0
            || self.screening_length.is_nan()
            || res.fluid.pressure.is_empty()
        {
            return Err(SimError::Setup {
                system: self.name().into(),
                message: "needs a positive screening_length and a Stokes or NavierStokes fluid"
                    .into(),
            });
        }
        Ok(())
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let k = ctx.res.params.viscosity / (self.screening_length * self.screening_length);
        let grid = &mut ctx.res.fluid;
        let n = grid.len();
        grid.force
            .par_iter_mut()
            .zip(&grid.velocity)
            .for_each(|(f, u)| *f -= *u * k);
        ctx.processed(n);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::FLUID_VELOCITY
    }

    fn writes(&self) -> Access {
        Access::FLUID_FORCE
    }
}

impl Configurable for PorousDrag {
    const DOC: &'static str = "Brinkman drag f = -(mu/l^2) u of a porous medium on the fluid";
    const PARAMS: &'static [ParamDoc] = &[ParamDoc {
        name: "screening_length",
        dim: Dim::Length,
        doc: "the Brinkman screening length l = sqrt(mu/k)",
    }];
}

/// The built-in systems plus `PorousDrag`.
pub fn registry() -> Registry {
    let mut r = Registry::builtin();
    r.force::<PorousDrag>("PorousDrag");
    r
}

/// The Brinkman centre-line speed (G ℓ²/µ)(1 − 1/cosh(H/2ℓ)) of `sim`'s
/// channel, and the one measured on its grid (the largest speed on the
/// centre row).
pub fn centre_speeds(sim: &Simulation, screening_length: f64) -> (f64, f64) {
    let (h, height) = (sim.res.domain.h, sim.res.domain.size.y);
    let g = sim.res.fluid.boundary.body_force.x;
    let mu = sim.res.params.viscosity;
    let l = screening_length;
    let predicted = g * l * l / mu * (1.0 - 1.0 / (height / (2.0 * l)).cosh());
    let [nx, _] = sim.res.fluid.nodes;
    let j = (height / (2.0 * h)).round() as usize;
    let row = &sim.res.fluid.velocity[j * nx..(j + 1) * nx];
    let measured = row.iter().fold(0.0_f64, |m, u| m.max(u.x));
    (predicted, measured)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let file = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "examples/porous_drag.ron".into());
    let mut sim = cellflow::scenario::simulation(Path::new(&file), &[], &registry())?;
    let l = sim.setup.domain.size.y / 2.0;
    let steps = sim.setup.time.total_steps();
    sim.run(steps, None, &AtomicBool::new(false), &mut ())?;
    let (predicted, measured) = centre_speeds(&sim, l);
    let poiseuille = sim.res.fluid.boundary.body_force.x * sim.setup.domain.size.y.powi(2)
        / (8.0 * sim.res.params.viscosity);
    println!(
        "centre-line speed {measured:.6e} m/s; Brinkman (l = H/2) {predicted:.6e} m/s \
         ({:+.3e} relative); Poiseuille without the drag {poiseuille:.6e} m/s",
        measured / predicted - 1.0
    );
    // second order in h: 32 cells across give 2.3e-4; a drag 1 % too
    // strong or too weak moves the centre-line speed by about 0.3 %
    if (measured / predicted - 1.0).abs() > 1e-3 {
        return Err("the centre-line speed is not Brinkman's".into());
    }
    Ok(())
}
