//! What a fluid system's coupling is set by: `coupling`, its GMRES
//! settings and the parameters' docs.

use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::pipeline::Access;
use crate::registry::ParamDoc;
use crate::units::Dim;

/// The membrane–fluid coupling of a fluid system.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Coupling {
    /// The force at Xⁿ (the seed's; Δt capped by the membrane's stiffness).
    #[default]
    Explicit,
    /// The force at X^{n+1}, linearised, by GMRES on the membrane nodes.
    Implicit,
}

/// The implicit coupling's GMRES settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImplicitSettings {
    /// ‖b − A ΔX‖ ≤ tolerance ‖Δt Sᵀũ‖, b = Δt Sᵀu* the explicit
    /// displacement and ũ the fluid's velocity with the start's force (at
    /// a first step ũ = u*; `crate::coupling`).
    pub tolerance: f64,
    /// The step fails beyond this many products.
    pub max_iterations: usize,
    /// GMRES restarts after this many.
    pub restart: usize,
    /// The preconditioner's blocks are rebuilt every this many steps (1:
    /// every step; more saves their cost where the shapes change slowly),
    /// sooner once a cell has changed shape by 0.1 h.
    pub refresh: u64,
}

impl Default for ImplicitSettings {
    fn default() -> Self {
        ImplicitSettings {
            tolerance: 1e-6,
            max_iterations: 200,
            restart: 50,
            refresh: 3,
        }
    }
}

/// What a fluid system that reads `reads` reads with `coupling`: the
/// implicit step reads the membrane positions too (the products' S, Sᵀ
/// and K are taken there).
pub fn coupled_reads(coupling: Coupling, reads: Access) -> Access {
    match coupling {
        Coupling::Explicit => reads,
        Coupling::Implicit => reads | Access::MEMBRANE_POSITIONS,
    }
}

/// The stability estimates a fluid system with `coupling` lifts: the
/// explicit immersed-boundary limit, with `Implicit`.
pub fn lifted_limits(coupling: Coupling) -> &'static [&'static str] {
    match coupling {
        Coupling::Explicit => &[],
        Coupling::Implicit => &[crate::setup::IB_ESTIMATE],
    }
}

/// The settings of `coupling_tolerance`, `coupling_max_iterations` and
/// `coupling_refresh`, checked (an error naming `system` and the parameter).
pub fn implicit_settings(
    system: &str,
    tolerance: f64,
    max_iterations: usize,
    refresh: u64,
) -> Result<ImplicitSettings, SimError> {
    let bad = |message: String| SimError::Setup {
        system: system.to_string(),
        message,
    };
    if !(tolerance > 0.0 && tolerance < 1.0) {
        return Err(bad(format!(
            "needs 0 < coupling_tolerance < 1, got {tolerance}"
        )));
    }
    if max_iterations == 0 {
        return Err(bad("needs coupling_max_iterations >= 1, got 0".into()));
    }
    if refresh == 0 {
        return Err(bad("needs coupling_refresh >= 1 (steps), got 0".into()));
    }
    Ok(ImplicitSettings {
        tolerance,
        max_iterations,
        refresh,
        ..ImplicitSettings::default()
    })
}

/// The parameters a fluid system takes for its coupling.
pub const COUPLING_PARAMS: [ParamDoc; 4] = [
    ParamDoc {
        name: "coupling",
        dim: Dim::None,
        doc: "Explicit (default: the force at X^n, the seed's) or Implicit (the force at X^(n+1), linearised, solved by GMRES on the membrane nodes; docs/method.md B.2)",
    },
    ParamDoc {
        name: "coupling_tolerance",
        dim: Dim::None,
        doc: "Implicit: GMRES stops at this residual relative to the displacement its start predicts, about the step's (default 1e-6)",
    },
    ParamDoc {
        name: "coupling_max_iterations",
        dim: Dim::None,
        doc: "Implicit: the step fails beyond this many GMRES products (default 200)",
    },
    ParamDoc {
        name: "coupling_refresh",
        dim: Dim::None,
        doc: "Implicit: rebuild the preconditioner (each cell's dense block) every this many steps, sooner once a cell has changed shape by h/10 (default 3)",
    },
];
