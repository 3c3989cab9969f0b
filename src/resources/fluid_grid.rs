//! The grid-fluid resource: the fields the fluid solve, the IB transfer and
//! the outputs share.

use glam::DVec2;

use super::Domain;
use crate::fluid::window::{shift_coarse_columns, shift_row};
use crate::fluid::{Boundary, Mesh, XBoundary};

/// The grid-fluid resource: nodal fields on the fine grid T_h, the pressure
/// on the coarse grid T_2h, and the boundary conditions.
#[derive(Clone, Debug)]
pub struct FluidGrid {
    /// Nodes stored per direction.
    pub nodes: [usize; 2],
    /// u [m/s] at the nodes (Dirichlet nodes hold their boundary values).
    pub velocity: Vec<DVec2>,
    /// f [N/m³]: the force density spread onto the nodes.
    pub force: Vec<DVec2>,
    /// p \[Pa\] at the coarse nodes (empty without a fluid solve).
    pub pressure: Vec<f64>,
    /// Coarse nodes stored per direction ([0, 0] without a fluid solve).
    pub pressure_nodes: [usize; 2],
    pub boundary: Boundary,
}

impl FluidGrid {
    /// A fluid at rest on `domain`'s grid, with no pressure (the
    /// free-draining model, which solves no fluid).
    pub fn at_rest(domain: &Domain) -> Self {
        let nodes = domain.nodes();
        let n = nodes[0] * nodes[1];
        FluidGrid {
            nodes,
            velocity: vec![DVec2::ZERO; n],
            force: vec![DVec2::ZERO; n],
            pressure: Vec::new(),
            pressure_nodes: [0, 0],
            boundary: Boundary::at_rest(domain.periodic),
        }
    }

    /// A fluid on `domain`'s grid with the given boundary conditions: the
    /// Dirichlet nodes carry the undisturbed flow, and so does every other
    /// node when `undisturbed` (else they are at rest). Pressure zero.
    pub fn new(domain: &Domain, boundary: Boundary, undisturbed: bool) -> Self {
        let mesh = Mesh::new(domain.h, domain.cells, boundary);
        let mut g = FluidGrid {
            nodes: mesh.nodes,
            velocity: vec![DVec2::ZERO; mesh.len()],
            force: vec![DVec2::ZERO; mesh.len()],
            pressure: vec![0.0; mesh.coarse_len()],
            pressure_nodes: mesh.coarse,
            boundary,
        };
        for j in 0..mesh.nodes[1] {
            for i in 0..mesh.nodes[0] {
                if undisturbed || mesh.is_dirichlet(i, j) {
                    let k = mesh.idx(i, j);
                    g.velocity[k] = boundary.flow.velocity(j as f64 * domain.h, domain.size.y);
                }
            }
        }
        g
    }

    /// The FE mesh of this grid.
    pub fn mesh(&self, domain: &Domain) -> Mesh {
        Mesh::new(domain.h, domain.cells, self.boundary)
    }

    #[inline]
    pub fn idx(&self, i: usize, j: usize) -> usize {
        debug_assert!(i < self.nodes[0] && j < self.nodes[1]);
        j * self.nodes[0] + i
    }

    pub fn len(&self) -> usize {
        self.velocity.len()
    }

    pub fn is_empty(&self) -> bool {
        self.velocity.is_empty()
    }

    /// Moves the window `strides` coarse columns (2·`strides` fine columns)
    /// to the right (docs/method.md §9): every row drops its leftmost values and the
    /// kept ones move left unchanged, bit for bit; the new right columns get
    /// the undisturbed flow (velocity), zero (force) and the pressure
    /// extrapolated linearly along the row (which continues the undisturbed
    /// pressure gradient of a Poiseuille channel). A Dirichlet left end
    /// takes the undisturbed flow again. `domain` is the window before the
    /// shift; the caller moves its origin.
    pub fn shift_columns(&mut self, strides: usize, domain: &Domain) {
        let [nx, ny] = self.nodes;
        let c = 2 * strides;
        assert!(c < nx, "a shift of {c} columns on a grid {nx} wide");
        let dirichlet_left = self.boundary.x == XBoundary::Dirichlet;
        for j in 0..ny {
            let row = j * nx..(j + 1) * nx;
            let u0 = self
                .boundary
                .flow
                .velocity(j as f64 * domain.h, domain.size.y);
            shift_row(&mut self.velocity[row.clone()], c, |_| u0);
            shift_row(&mut self.force[row], c, |_| DVec2::ZERO);
            if dirichlet_left {
                // the new left end is a boundary again: the undisturbed flow
                // (a kept interior value there would break the zero net
                // flux that an all-Dirichlet Stokes problem needs)
                self.velocity[j * nx] = u0;
            }
        }
        shift_coarse_columns(&mut self.pressure, self.pressure_nodes, strides);
    }

    /// The largest speed on the grid [m/s].
    pub fn max_speed(&self) -> f64 {
        crate::fluid::parallel::max_speed(&self.velocity)
    }
}
