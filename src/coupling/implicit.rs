//! The implicit step (the module docs of `crate::coupling`): GMRES on
//! the membrane nodes, every product one spread, one exact fluid solve and
//! one interpolation, preconditioned by the cells' dense blocks
//! ([`super::cell_blocks`]).

use glam::DVec2;
use hecs::World;

use super::ImplicitSettings;
use super::cell_blocks::CellBlocks;
use crate::components::Membrane;
use crate::error::SimError;
use crate::fluid::SolverSettings;
use crate::fluid::dlm::RigidBody;
use crate::fluid_solve::FluidSolve;
use crate::ib::{Lattice, interpolate, spread};
use crate::krylov::{Outcome, Product, Stop, gmres};
use crate::pipeline::{Linearised, MembraneJacobian};
use crate::query::cells_mut;
use crate::resources::Resources;
use crate::state::State;

/// The implicit coupling of one fluid system: its settings and what it
/// carries from step to step (the last displacement, GMRES's start).
#[derive(Clone, Debug, Default)]
pub struct ImplicitCoupling {
    pub settings: ImplicitSettings,
    /// The last step's ΔX, flat (empty before the first step).
    last: Vec<f64>,
    /// The ΔX of the step before the last (empty before the second step
    /// or once the node count changed).
    before: Vec<f64>,
    /// The preconditioner.
    blocks: CellBlocks,
    /// The products' buffers.
    mobility: Mobility,
    /// Whether this step's explicit solve took the start's force S K ΔX₀
    /// ([`ImplicitCoupling::start_force`]).
    folded: bool,
}

impl ImplicitCoupling {
    pub fn new(settings: ImplicitSettings) -> Self {
        ImplicitCoupling {
            settings,
            last: Vec::new(),
            before: Vec::new(),
            blocks: CellBlocks::default(),
            mobility: Mobility::default(),
            folded: false,
        }
    }

    /// The force density S K ΔX₀ of GMRES's start ΔX₀
    /// ([`ImplicitCoupling::start`]) for the fluid system to add to its explicit solve, or None
    /// (a first step, the node count changed, no Jacobian). By linearity
    /// the solve then gives ũ = u* + L⁻¹ S K ΔX₀, from which the step
    /// solves for the correction δ = ΔX − ΔX₀ from zero: the start's
    /// product is had in the explicit solve rather than in one exact solve
    /// more. Not to be called with rigid particles, whose solve the
    /// products' (particle-free) L⁻¹ does not describe (`step` then starts
    /// from ΔX₀ by a product).
    pub fn start_force(
        &mut self,
        world: &mut World,
        res: &Resources,
        forces: &Linearised<'_>,
    ) -> Option<&[DVec2]> {
        let cells: Vec<&Membrane> = cells_mut(world).into_iter().map(|(_, m)| &*m).collect();
        let nodes: usize = cells.iter().map(|m| m.len()).sum();
        self.folded = nodes > 0
            && !forces.jacobians.is_empty()
            && self.last.len() == 2 * nodes
            && self.last.iter().any(|v| *v != 0.0);
        if !self.folded {
            return None;
        }
        let start = pairs(&self.start());
        let mobility = &mut self.mobility;
        mobility.fit(res.fluid.velocity.len(), res.fluid.pressure.len());
        mobility.spread_jvp(&cells, &forces.jacobians, &res.domain.lattice(), &start);
        Some(&mobility.grid_force)
    }

    /// Turns the fluid system's explicit solve, in `res.fluid`, into the
    /// implicit step: solves for ΔX (GMRES from the last steps' ΔX
    /// extrapolated, [`ImplicitCoupling::start`], while
    /// the node count is the same, else from the explicit displacement;
    /// the correction from zero where the solve took
    /// [`ImplicitCoupling::start_force`]) and adds L⁻¹ S K ΔX (less the
    /// start's part the solve took) to the velocity and pressure (without bodies),
    /// or solves again with the force Fⁿ + K ΔX (with `bodies`, by
    /// `settings`). Records `<system>.coupling_iterations` and
    /// `<system>.coupling_residual`; fails, naming the step, when GMRES
    /// does not converge.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        system: &str,
        world: &mut World,
        res: &mut Resources,
        solve: &mut FluidSolve,
        forces: &Linearised<'_>,
        bodies: &mut [RigidBody],
        settings: &SolverSettings,
    ) -> Result<(), SimError> {
        let cells: Vec<&Membrane> = cells_mut(world).into_iter().map(|(_, m)| &*m).collect();
        let lattice = res.domain.lattice();
        let dt = res.clock.dt;
        let nodes: usize = cells.iter().map(|m| m.len()).sum();
        let folded = std::mem::take(&mut self.folded);
        if nodes == 0 || forces.jacobians.is_empty() {
            self.last.clear();
            self.before.clear();
            return Ok(());
        }
        // b = Δt Sᵀ u* (folded: Δt Sᵀ ũ)
        let mut b = vec![DVec2::ZERO; nodes];
        for (m, out) in cells.iter().zip(per_cell(&cells, &mut b)) {
            interpolate(&lattice, &res.fluid.velocity, &m.positions, out);
        }
        b.iter_mut().for_each(|v| *v *= dt);
        let guess = self.start();
        let rebuilt = self.blocks.update(
            res.clock.step,
            self.settings.refresh,
            &cells,
            &forces.jacobians,
            &lattice,
            dt,
            solve,
        );
        let mobility = &mut self.mobility;
        mobility.fit(res.fluid.velocity.len(), res.fluid.pressure.len());
        let apply = |v: &[f64], out: &mut [f64], what: Product| {
            let dx = pairs(v);
            mobility.apply(&cells, &forces.jacobians, &lattice, solve, &dx);
            mobility.keep(match what {
                Product::Start => 0,
                Product::Basis(k) => k + 1,
            });
            for (k, (d, w)) in dx.iter().zip(&mobility.at_nodes).enumerate() {
                out[2 * k] = d.x - dt * w.x;
                out[2 * k + 1] = d.y - dt * w.y;
            }
        };
        // folded: A δ = Δt Sᵀ ũ − ΔX₀ = b − A ΔX₀ from δ = 0, judged
        // against the size of Δt Sᵀ ũ (the displacement ΔX₀ predicts)
        let mut rhs = flat(&b);
        let (start, scale, mut x) = if folded {
            let scale = rhs.iter().map(|v| v * v).sum::<f64>().sqrt();
            rhs.iter_mut().zip(&guess).for_each(|(r, s)| *r -= s);
            (Some(guess), Some(scale), vec![0.0; rhs.len()])
        } else if self.last.len() == rhs.len() {
            (None, None, guess)
        } else {
            (None, None, rhs.clone())
        };
        let implicit = &self.settings;
        let blocks = &self.blocks;
        let o = gmres(
            apply,
            |r, z| blocks.apply(&cells, r, z),
            &rhs,
            &mut x,
            Stop {
                tolerance: implicit.tolerance,
                scale,
                restart: implicit.restart,
                max_iterations: implicit.max_iterations,
            },
        );
        if let Some(start) = start {
            x.iter_mut().zip(&start).for_each(|(x, s)| *x += s);
        }
        res.counters.record(
            &format!("{system}.coupling_iterations"),
            o.iterations as f64,
        );
        res.counters
            .record(&format!("{system}.coupling_residual"), o.residual);
        res.counters.record(
            &format!("{system}.coupling_rebuilt"),
            f64::from(u8::from(rebuilt)),
        );
        if !o.converged {
            return Err(SimError::Step {
                system: system.to_string(),
                step: res.clock.step,
                message: format!(
                    "the implicit coupling did not converge: GMRES residual {:.2e} after {} products \
                     (coupling_tolerance {:.0e}, coupling_max_iterations {}); a smaller Δt, or more \
                     iterations",
                    o.residual, o.iterations, implicit.tolerance, implicit.max_iterations
                ),
            });
        }
        // the fluid takes the force Fⁿ + K ΔX: L⁻¹ S K ΔX is the kept
        // products' fields combined as ΔX is (no solve more); with bodies,
        // one DLM solve with that force
        if bodies.is_empty() {
            let grid = &mut res.fluid;
            mobility.add_combined(&o, &mut grid.velocity, &mut grid.pressure);
            self.before = std::mem::replace(&mut self.last, x);
            Ok(())
        } else {
            mobility.spread_jvp(&cells, &forces.jacobians, &lattice, &pairs(&x));
            self.before = std::mem::replace(&mut self.last, x);
            solve
                .solve_with_extra(system, res, bodies, settings, Some(&mobility.grid_force))
                .map(|_| ())
        }
    }

    /// GMRES's start ΔX₀: the two last steps' ΔX extrapolated linearly,
    /// 2 ΔXⁿ⁻¹ − ΔXⁿ⁻² (the last alone after a first step). The
    /// displacement varies smoothly from step to step, so the line's
    /// error is second order in Δt where the last ΔX's is first: the
    /// start's residual is smaller and GMRES has less to solve (12-cell
    /// capillary at 100 × the seed's Δt, 200 steps: 8.32 → 5.42 products
    /// a step; tank-treading at 200 ×, 1000 steps: 1.67 → 1.08; a
    /// quadratic one through three steps gave 5.32, not worth a third
    /// field). The answer is GMRES's to its tolerance whatever the start.
    fn start(&self) -> Vec<f64> {
        if self.before.len() == self.last.len() {
            self.last
                .iter()
                .zip(&self.before)
                .map(|(a, b)| 2.0 * a - b)
                .collect()
        } else {
            self.last.clone()
        }
    }

    /// What the coupling carries (the two last ΔX), for the system's
    /// `save_state`.
    pub fn save_state(&self) -> State {
        let mut s = State::new();
        s.put("last_displacement", self.last.clone());
        s.put("before_displacement", self.before.clone());
        s.nest("blocks", self.blocks.save_state());
        s
    }

    /// Restores [`ImplicitCoupling::save_state`] (absent: a fresh start).
    pub fn load_state(&mut self, s: &State) {
        self.last = s
            .get("last_displacement")
            .map(<[f64]>::to_vec)
            .unwrap_or_default();
        self.before = s
            .get("before_displacement")
            .map(<[f64]>::to_vec)
            .unwrap_or_default();
        self.blocks.load_state(&s.sub("blocks"));
    }
}

/// The product's buffers: K v spread, and the exact solve's fields; and
/// the fields of GMRES's current cycle (slot 0 its start's, slot k + 1 its
/// k-th basis product's), allocations kept from step to step.
#[derive(Clone, Debug, Default)]
struct Mobility {
    force: Vec<DVec2>,
    grid_force: Vec<DVec2>,
    u: Vec<DVec2>,
    p: Vec<f64>,
    at_nodes: Vec<DVec2>,
    kept: Vec<(Vec<DVec2>, Vec<f64>)>,
}

impl Mobility {
    /// Sizes the grid buffers (kept from step to step: no allocation on
    /// the step's path once they fit).
    fn fit(&mut self, grid: usize, pressure: usize) {
        self.grid_force.resize(grid, DVec2::ZERO);
        self.u.resize(grid, DVec2::ZERO);
        self.p.resize(pressure, 0.0);
    }

    /// `grid_force` = S K v.
    fn spread_jvp(
        &mut self,
        cells: &[&Membrane],
        jacobians: &[&dyn MembraneJacobian],
        lattice: &Lattice,
        v: &[DVec2],
    ) {
        self.force.clear();
        self.force.resize(v.len(), DVec2::ZERO);
        let mut at = 0;
        for m in cells {
            let (dv, df) = (&v[at..at + m.len()], &mut self.force[at..at + m.len()]);
            for j in jacobians {
                j.add_jvp(m, dv, df);
            }
            at += m.len();
        }
        self.grid_force.iter_mut().for_each(|f| *f = DVec2::ZERO);
        let mut at = 0;
        for m in cells {
            spread(
                lattice,
                &m.positions,
                &self.force[at..at + m.len()],
                &mut self.grid_force,
            );
            at += m.len();
        }
    }

    /// Keeps the last product's fields in `slot`.
    fn keep(&mut self, slot: usize) {
        if self.kept.len() <= slot {
            self.kept.resize_with(slot + 1, Default::default);
        }
        let (u, p) = &mut self.kept[slot];
        u.clear();
        u.extend_from_slice(&self.u);
        p.clear();
        p.extend_from_slice(&self.p);
    }

    /// Adds L⁻¹ S K ΔX to `u`, `p`: ΔX = x_start + Σ_k y_k z_k over the
    /// last cycle (`crate::krylov`), so its fields are the start's plus
    /// Σ_k y_k times the k-th basis product's, summed in that order.
    fn add_combined(&self, o: &Outcome, u: &mut [DVec2], p: &mut [f64]) {
        let start = o.started_from_product.then(|| &self.kept[0]);
        let terms = start.map(|f| (1.0, f)).into_iter().chain(
            o.coefficients
                .iter()
                .zip(self.kept.get(1..).unwrap_or_default())
                .map(|(y, f)| (*y, f)),
        );
        for (y, (fu, fp)) in terms {
            u.iter_mut().zip(fu).for_each(|(a, b)| *a += *b * y);
            p.iter_mut().zip(fp).for_each(|(a, b)| *a += *b * y);
        }
    }

    /// `u`, `p` = L⁻¹ `grid_force`: the exact linear solve.
    fn solve(&mut self, solve: &mut FluidSolve) {
        let done = solve.solve_linear(&self.grid_force, &mut self.u, &mut self.p);
        debug_assert!(done, "the implicit coupling's setup factorises the solve");
    }

    /// Sᵀ L⁻¹ S K v at the nodes, into `at_nodes`.
    fn apply(
        &mut self,
        cells: &[&Membrane],
        jacobians: &[&dyn MembraneJacobian],
        lattice: &Lattice,
        solve: &mut FluidSolve,
        v: &[DVec2],
    ) {
        self.spread_jvp(cells, jacobians, lattice, v);
        self.solve(solve);
        self.at_nodes.clear();
        self.at_nodes.resize(v.len(), DVec2::ZERO);
        let mut at = 0;
        for m in cells {
            interpolate(
                lattice,
                &self.u,
                &m.positions,
                &mut self.at_nodes[at..at + m.len()],
            );
            at += m.len();
        }
    }
}

/// `v` cut into each cell's nodes.
fn per_cell<'v>(cells: &[&Membrane], mut v: &'v mut [DVec2]) -> Vec<&'v mut [DVec2]> {
    let mut out = Vec::with_capacity(cells.len());
    for m in cells {
        let (head, tail) = v.split_at_mut(m.len());
        out.push(head);
        v = tail;
    }
    out
}

fn flat(v: &[DVec2]) -> Vec<f64> {
    v.iter().flat_map(|d| [d.x, d.y]).collect()
}

fn pairs(v: &[f64]) -> Vec<DVec2> {
    v.chunks_exact(2).map(|c| DVec2::new(c[0], c[1])).collect()
}
