//! A network's shape for the geometry ([`crate::geometry`]): its nodes and segments as a mesh.

use super::{LineNetwork, NodeRef, NODE};

impl LineNetwork {
    /// The network as a mesh: the free nodes (their positions the first three of each node's
    /// six states), then the end points (each coordinate from `end(k, component)`), joined
    /// by the segments. The spare nodes of ends that can part are left out until released.
    pub(crate) fn mesh(
        &self,
        kind: crate::geometry::MeshKind,
        end: &dyn Fn(usize, usize) -> crate::geometry::Local,
    ) -> crate::geometry::ObjectShape {
        use crate::geometry::{Bar, Local, ObjectShape};
        let n_free = self.nodes.len();
        let mut nodes: Vec<[Local; 3]> = (0..n_free).map(|i| [0, 1, 2].map(|c| Local::State(NODE * i + c))).collect();
        nodes.extend((0..self.n_ends()).map(|k| [0, 1, 2].map(|c| end(k, c))));
        let mut bars = Vec::new();
        for (i, node) in self.nodes.iter().enumerate().filter(|(i, _)| self.spare_of[*i].is_none()) {
            for (other, half) in node.others.iter().zip(&node.halves) {
                let b = match *other {
                    NodeRef::Free(j) if j > i && self.spare_of[j].is_none() => j,
                    NodeRef::End(k) => n_free + k,
                    NodeRef::Free(_) => continue,
                };
                bars.push(Bar { a: i as u32, b: b as u32, rest_length: half.l, ea: half.ea_l * half.l });
            }
        }
        ObjectShape::Mesh { kind, nodes, bars }
    }
}
