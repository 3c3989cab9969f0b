//! `BendingForce`: the bending resistance at each membrane node.
//!
//! E_b = k_b/2 · Σ_i tan²(θ_i/2), θ_i the turning angle between
//! a = r_i − r_{i−1} and b = r_{i+1} − r_i, with
//! tan(θ/2) = (a×b)/(|a||b| + a·b) (SPEC §3, eq. 3.2.7).
//!
//! The total energy of all cells is recorded in the counter `energy.bending` \[N\].
//!
//! Reads: Membrane.positions, material. Writes: Membrane.forces (+=).

use crate::prelude::*;

#[inline]
fn cross(a: DVec2, b: DVec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Adds −∂E_b/∂r to `forces` and returns E_b \[N\].
pub fn bending_force(positions: &[DVec2], stiffness: f64, forces: &mut [DVec2]) -> f64 {
    let n = positions.len();
    let mut energy = 0.0;
    for i in 0..n {
        let h = if i == 0 { n - 1 } else { i - 1 };
        let j = if i + 1 == n { 0 } else { i + 1 };
        let a = positions[i] - positions[h];
        let b = positions[j] - positions[i];
        let (la, lb) = (a.length(), b.length());
        let c = cross(a, b);
        let d = la * lb + a.dot(b);
        let t = c / d;
        energy += t * t;
        // ∂t/∂a and ∂t/∂b by the quotient rule
        let dc_da = DVec2::new(b.y, -b.x);
        let dc_db = DVec2::new(-a.y, a.x);
        let dd_da = a * (lb / la) + b;
        let dd_db = b * (la / lb) + a;
        let s = stiffness * t / (d * d);
        let ga = (dc_da * d - dd_da * c) * s; // ∂E/∂a
        let gb = (dc_db * d - dd_db * c) * s; // ∂E/∂b
        // a = r_i − r_h, b = r_j − r_i
        forces[h] += ga;
        forces[i] -= ga - gb;
        forces[j] -= gb;
    }
    0.5 * stiffness * energy
}

/// Bending at every membrane node, stiffness from its material.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BendingForce {}

impl System for BendingForce {
    fn name(&self) -> &'static str {
        "BendingForce"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let (n, energy) = super::par_membranes(ctx.world, |m| {
            bending_force(&m.positions, m.material.bending_stiffness, &mut m.forces)
        });
        ctx.res.counters.record("energy.bending", energy);
        ctx.processed(n);
        Ok(())
    }

    fn writes(&self) -> Writes {
        Writes::MEMBRANES
    }
}

impl Configurable for BendingForce {
    const DOC: &'static str =
        "bending, E_b = kb/2 sum tan^2(theta/2) (eq. 3.2.7); kb from the material";
}
