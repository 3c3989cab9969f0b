use glam::DVec2;

use crate::resources::Domain;

/// Nodal fields of the fluid on the fine grid.
#[derive(Clone, Debug)]
pub struct FluidGrid {
    /// Nodes stored per direction.
    pub nodes: [usize; 2],
    /// u [m/s] at the nodes.
    pub velocity: Vec<DVec2>,
    /// f [N/m³]: the force density spread onto the nodes.
    pub force: Vec<DVec2>,
}

impl FluidGrid {
    /// A fluid at rest on `domain`'s grid.
    pub fn at_rest(domain: &Domain) -> Self {
        let nodes = domain.nodes();
        let n = nodes[0] * nodes[1];
        FluidGrid {
            nodes,
            velocity: vec![DVec2::ZERO; n],
            force: vec![DVec2::ZERO; n],
        }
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

    /// The largest speed on the grid [m/s].
    pub fn max_speed(&self) -> f64 {
        self.velocity.iter().fold(0.0_f64, |m, v| m.max(v.length()))
    }
}
