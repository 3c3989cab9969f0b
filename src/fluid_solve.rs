//! The fluid-solve interface: what a fluid-step system (the built-in
//! `StokesStep` and `NavierStokesStep`, or a user's own) builds on.
//!
//! [`FluidSolve`] owns the (quasi-)Stokes solver of [`crate::fluid`] with its
//! factorisations, built once in `setup` from the grid resource; each step
//! it adds the body force to the spread force density, solves in place on
//! [`crate::resources::FluidGrid`], records `<system>.iterations` and
//! `<system>.residual` in the counters and turns a failed solve into a
//! located [`SimError`]. It carries the pressure history along a moving
//! window and saves and restores it with the system's state.
//! [`SOLVER_PARAMS`] documents the solver settings a fluid system takes.

use glam::DVec2;
use rayon::prelude::*;

use crate::error::SimError;
use crate::fluid::dlm::{self, LambdaGuess};
use crate::fluid::parallel::PAR_ELEMS;
use crate::fluid::window::shift_coarse_columns;
use crate::fluid::{Mesh, SolveReport, Solver, SolverSettings, StokesSolver};
use crate::registry::ParamDoc;
use crate::resources::{Domain, Resources};
use crate::state::State;
use crate::units::Dim;

/// What a fluid-step system keeps between steps: the Uzawa solver (built in
/// `setup`, with its factorisations) and the force buffer. Shared by
/// `StokesStep` and `NavierStokesStep`.
#[derive(Default)]
pub struct FluidSolve {
    solver: Option<StokesSolver>,
    force: Vec<DVec2>,
    /// `Domain::shifts` when the solver's state last matched the window.
    seen_shifts: u64,
}

impl FluidSolve {
    /// Builds the Uzawa solver of α M + µ A on the grid resource's mesh;
    /// fails (naming `system`) without a fluid grid.
    pub fn setup(&mut self, system: &str, res: &mut Resources, alpha: f64) -> Result<(), SimError> {
        self.setup_with(system, res, alpha, Solver::Uzawa)
    }

    /// [`FluidSolve::setup`] for the solver `solver`: with `Direct`, also
    /// factorises the Schur complement, records its size in the counter
    /// `<system>.factor_bytes`, and fails (naming `system`) where it cannot
    /// (x not periodic).
    pub fn setup_with(
        &mut self,
        system: &str,
        res: &mut Resources,
        alpha: f64,
        solver: Solver,
    ) -> Result<(), SimError> {
        self.setup_factorised(system, res, alpha, solver, solver == Solver::Direct)
    }

    /// [`FluidSolve::setup_with`], factorising the exact solve when
    /// `factorise` even for `solver: Uzawa` (the implicit coupling's
    /// products need it; the error then names the coupling).
    pub fn setup_factorised(
        &mut self,
        system: &str,
        res: &mut Resources,
        alpha: f64,
        solver: Solver,
        factorise: bool,
    ) -> Result<(), SimError> {
        let (grid, domain) = (&res.fluid, &res.domain);
        if grid.pressure.is_empty() || domain.cells.iter().any(|c| c % 2 != 0) {
            return Err(SimError::Setup {
                system: system.to_string(),
                message: "needs a Stokes or NavierStokes fluid model (a grid with a pressure field and an even number of cells)".into(),
            });
        }
        let mut stokes = StokesSolver::new(grid.mesh(domain), alpha, res.params.viscosity);
        if factorise {
            stokes.factorise().map_err(|e| SimError::Setup {
                system: system.to_string(),
                message: if solver == Solver::Direct {
                    format!("solver: Direct: {e}; use solver: Uzawa")
                } else {
                    format!("coupling: Implicit needs the exact solve, which cannot be built here: {e}; use coupling: Explicit")
                },
            })?;
            res.counters.record(
                &format!("{system}.factor_bytes"),
                stokes.factor_memory() as f64,
            );
        }
        self.solver = Some(stokes);
        Ok(())
    }

    /// The bytes a `Direct` factorisation of `setup`'s grid will hold
    /// (0 without a fluid solve): the transforms' tables, the Schur
    /// blocks, and for non-periodic ends the embedding's solver and the
    /// capacitance matrix (rank about 5 N_y).
    pub fn factor_estimate(setup: &crate::setup::Setup) -> u64 {
        use crate::fluid::direct::SchurFactor;
        use crate::fluid::fourier::FourierSaddle;
        let Some(boundary) = setup.fluid.boundary() else {
            return 0;
        };
        let [cx, cy] = setup.domain.cells;
        let bytes = match (boundary.periodic(), boundary.periodic_y) {
            ([true, true], _) => {
                FourierSaddle::memory_estimate([cx, cy])
                    + SchurFactor::memory_estimate([cx / 2, cy / 2], [true, true])
            }
            ([true, false], _) => SchurFactor::memory_estimate([cx / 2, cy / 2 + 1], [true, false]),
            (_, false) => {
                let rank = 5 * (cy + 1) + 16;
                let embedding = (cx + 3) * (cy + 1) * EMBEDDING_BYTES_PER_NODE;
                SchurFactor::memory_estimate([cx / 2 + 1, cy / 2 + 1], [true, false])
                    + embedding
                    + rank * rank * 8
            }
            (_, true) => 0,
        };
        bytes as u64
    }

    /// The mesh, once set up.
    pub fn mesh(&self) -> Option<&Mesh> {
        self.solver.as_ref().map(|s| &s.mesh)
    }

    /// What the solve carries between steps (the pressure history).
    pub fn save_state(&self) -> State {
        let mut s = State::new();
        if let Some(solver) = &self.solver {
            s.put("pressure_history", solver.pressure_history().to_vec());
        }
        s.put("seen_shifts", vec![self.seen_shifts as f64]);
        s
    }

    pub fn load_state(&mut self, s: &State) -> Result<(), String> {
        let solver = self.solver.as_mut().ok_or("restored before setup")?;
        solver.set_pressure_history(s.get("pressure_history")?.to_vec());
        // absent from checkpoints written before the moving window existed
        self.seen_shifts = s.get_len("seen_shifts", Some(1)).map_or(0, |v| v[0] as u64);
        Ok(())
    }

    /// Brings what the solver carries between steps (the pressure history)
    /// along with a window that moved since the last call, and returns the
    /// fine columns it moved by (0 when it did not), for the caller's own
    /// grid-indexed state.
    pub fn follow_window(&mut self, domain: &Domain) -> usize {
        let columns = (domain.shifts - self.seen_shifts) as usize;
        self.seen_shifts = domain.shifts;
        if columns > 0
            && let Some(solver) = self.solver.as_mut()
        {
            let coarse = solver.mesh.coarse;
            let mut p = solver.pressure_history().to_vec();
            shift_coarse_columns(&mut p, coarse, columns / 2);
            solver.set_pressure_history(p);
        }
        columns
    }

    /// The exact linear solve u, p = L⁻¹ f (zero boundary values, no u*
    /// term, no bodies: `StokesSolver::solve_linear`); false where the
    /// solve is not factorised.
    pub fn solve_linear(&mut self, f: &[DVec2], u: &mut [DVec2], p: &mut [f64]) -> bool {
        self.solver
            .as_mut()
            .is_some_and(|s| s.solve_linear(f, u, p))
    }

    /// The pressure unknowns (coarse nodes) of the solve, once set up.
    pub fn pressure_len(&self) -> usize {
        self.solver.as_ref().map_or(0, |s| s.mesh.coarse_len())
    }

    /// The solver, once set up.
    pub fn solver(&self) -> Option<&StokesSolver> {
        self.solver.as_ref()
    }

    /// One (quasi-)Stokes solve on the grid resource: adds the body force to
    /// the spread force density, solves, records `<system>.iterations` and
    /// `<system>.residual`, and fails naming the step when the iteration does
    /// not converge. With `bodies`, the one-shot DLM/FD solve.
    pub fn solve(
        &mut self,
        system: &str,
        res: &mut Resources,
        bodies: &mut [dlm::RigidBody],
        settings: &SolverSettings,
    ) -> Result<SolveReport, SimError> {
        self.solve_with_extra(system, res, bodies, settings, None)
    }

    /// [`FluidSolve::solve`] with the force density `extra` [N/m³] added
    /// to the grid's (the implicit coupling's correction, `crate::coupling`).
    pub fn solve_with_extra(
        &mut self,
        system: &str,
        res: &mut Resources,
        bodies: &mut [dlm::RigidBody],
        settings: &SolverSettings,
        extra: Option<&[DVec2]>,
    ) -> Result<SolveReport, SimError> {
        self.follow_window(&res.domain);
        let solver = self.solver.as_mut().ok_or_else(|| SimError::Setup {
            system: system.to_string(),
            message: "run before setup".into(),
        })?;
        let grid = &mut res.fluid;
        let body = grid.boundary.body_force;
        // the grid's force as it is where nothing is added (one pass fewer)
        let force: &[DVec2] = match extra {
            None if body == DVec2::ZERO => &grid.force,
            _ => {
                self.force.clear();
                match extra {
                    Some(extra) => self.force.par_extend(
                        grid.force
                            .par_iter()
                            .zip(extra)
                            .with_min_len(PAR_ELEMS)
                            .map(|(f, e)| *f + body + *e),
                    ),
                    None => self.force.par_extend(
                        grid.force
                            .par_iter()
                            .with_min_len(PAR_ELEMS)
                            .map(|f| *f + body),
                    ),
                }
                &self.force
            }
        };
        let rep = solver.solve_with_bodies(
            &mut grid.velocity,
            &mut grid.pressure,
            force,
            bodies,
            res.clock.dt,
            settings,
        );
        res.counters
            .record(&format!("{system}.iterations"), rep.iterations as f64);
        res.counters
            .record(&format!("{system}.residual"), rep.residual);
        if !bodies.is_empty() {
            res.counters.record(
                &format!("{system}.local_fallbacks"),
                rep.local_fallbacks as f64,
            );
        }
        if rep.converged {
            Ok(rep)
        } else {
            Err(SimError::SolverDiverged {
                system: system.to_string(),
                step: res.clock.step,
                iterations: rep.iterations,
                residual: rep.residual,
            })
        }
    }
}

/// Bytes a grid node of the capacitance solve's periodic embedding costs
/// (its solver's fields and work arrays, the periodic fast solver).
const EMBEDDING_BYTES_PER_NODE: usize = 300;

/// The solver parameters both fluid-step systems take.
pub const SOLVER_PARAMS: [ParamDoc; 4] = [
    ParamDoc {
        name: "solver",
        dim: Dim::None,
        doc: "Uzawa (default: PCG on the pressure) or Direct (the saddle system solved exactly: Fourier transforms where x is periodic, a capacitance correction of a periodic embedding for non-periodic ends between walls)",
    },
    ParamDoc {
        name: "tolerance",
        dim: Dim::None,
        doc: "stop when |M_p^-1 B u| / |grad u| is below this (default 1e-8; Direct: a solve left above it fails)",
    },
    ParamDoc {
        name: "max_iterations",
        dim: Dim::None,
        doc: "fail beyond this many Uzawa iterations (default 200)",
    },
    ParamDoc {
        name: "extrapolate_pressure",
        dim: Dim::None,
        doc: "start from 2p^n - p^(n-1) (default true) or from p^n (the seed's warm start)",
    },
];

/// A body's kept multipliers as a [`State`] (for a system's `save_state`).
pub fn save_lambda(guess: &LambdaGuess) -> State {
    let (by_node, boundary) = guess.parts();
    let mut s = State::new();
    s.put("nodes", by_node.iter().map(|(k, _)| *k as f64).collect());
    s.put_vec2(
        "by_node",
        &by_node.iter().map(|(_, v)| *v).collect::<Vec<_>>(),
    );
    s.put_vec2("boundary", boundary);
    s
}

/// The multipliers [`save_lambda`] saved.
pub fn load_lambda(s: &State) -> Result<LambdaGuess, String> {
    let nodes = s.get("nodes")?;
    let values = s.get_vec2("by_node", Some(nodes.len()))?;
    Ok(LambdaGuess::from_parts(
        nodes.iter().map(|k| *k as usize).zip(values),
        s.get_vec2("boundary", None)?,
    ))
}
