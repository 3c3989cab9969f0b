//! How a fluid system couples the membranes to the fluid
//! (`coupling: Explicit | Implicit`; docs/method.md Appendix B.2).
//!
//! **Explicit** (the seed's): the force at Xⁿ is spread, the fluid solved,
//! its velocity interpolated at Xⁿ, and X^{n+1} = Xⁿ + Δt Sᵀu^{n+1}. The
//! membrane's stiffness caps Δt (the springs, in the seed's cases).
//!
//! **Implicit**, the linearly implicit scheme of Newren, Fogelson, Guy &
//! Kirby (JCP 2007): the force is taken at X^{n+1}, linearised about Xⁿ
//! (F ≈ Fⁿ + K ΔX, K = ∂F/∂X from the force systems' exact
//! Jacobian–vector products, [`MembraneJacobian`]), with spreading S and
//! interpolation Sᵀ both at Xⁿ. With u* = L⁻¹(r + S Fⁿ) the fluid system's
//! own (explicit) solve and L⁻¹ the exact linear part of its solution
//! operator (zero boundary values and no u* term: `StokesSolver::solve_linear`),
//! ΔX = X^{n+1} − Xⁿ solves, on the membrane nodes only,
//!
//!   (I − Δt Sᵀ L⁻¹ S K) ΔX = Δt Sᵀ u*,
//!
//! by GMRES ([`crate::krylov`]) from ΔX₀, the two last steps' ΔX
//! extrapolated linearly (the last alone at the second step, the explicit
//! displacement Δt Sᵀu* at the first),
//! every product one spread, one exact fluid solve and one interpolation
//! (Ceniceros, Fisher & Roma, JCP 2009, do the same with an FFT Stokes
//! solver). The start costs no product: the fluid system's own solve
//! takes the force Fⁿ + K ΔX₀ ([`ImplicitCoupling::start_force`]), which
//! gives ũ = u* + L⁻¹ S K ΔX₀ and the start's residual Δt Sᵀũ − ΔX₀, and
//! GMRES solves for the correction ΔX − ΔX₀ from zero, to the tolerance
//! relative to ‖Δt Sᵀũ‖, the displacement the start predicts (about
//! ‖ΔX‖; at a first step the explicit displacement). On tank-treading at
//! 200 × the seed's Δt, 5.7 products a step against 5.1 + 1 with a
//! product for the start relative to ‖Δt Sᵀu*‖, 6 % less time; with rigid
//! particles the start is a product. The fluid then takes the force Fⁿ + K ΔX:
//! u^{n+1} = u* + L⁻¹ S K ΔX (exact, by linearity; the products' fields
//! combined as GMRES combines their vectors into ΔX, so no solve more),
//! so the interpolation stage that follows moves the nodes by ΔX, to the
//! GMRES tolerance relative to the step's displacement. For Stokes this is unconditionally
//! stable in the linearised forces (Newren et al.); it stays first order in
//! Δt, as the seed's Lie splitting is.
//!
//! Forces without a Jacobian (`MorseRepulsion`, a plug-in's that provides
//! none) stay at Xⁿ: they enter Fⁿ only. With rigid particles (`StokesStep`),
//! the products are of the particle-free fluid (each one exact solve rather
//! than a multiplier iteration), and the step's final solve takes the
//! particles with the force Fⁿ + K ΔX, so the particles answer the implicit
//! force exactly while the displacement it was linearised for is that of
//! free fluid. The products need the exact solve, so `Implicit` factorises
//! it whatever the fluid system's `solver` (which still solves u*).

mod cell_blocks;
mod implicit;
mod settings;

pub use cell_blocks::MAX_NODES;
pub use implicit::ImplicitCoupling;
pub use settings::{
    COUPLING_PARAMS, Coupling, ImplicitSettings, coupled_reads, implicit_settings, lifted_limits,
};
