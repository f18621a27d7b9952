//! The tet dual graph in CSR form (METIS's `xadj` / `adjncy`): one vertex per tet, one
//! edge per interior face, from the neighbours of [`Topology`].

use crate::topology::Topology;

/// Vertex `t`'s neighbours are `adjncy[xadj[t]..xadj[t + 1]]`, ascending, without
/// repeats or self-loops; every edge is listed from both ends.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DualGraph {
    pub xadj: Vec<usize>,
    pub adjncy: Vec<u32>,
}

impl DualGraph {
    /// The dual graph of a topology's tets. The edge set is made symmetric from the
    /// lower-numbered tet of each pair, so even a broken neighbour relation gives a
    /// graph METIS accepts.
    pub fn build(topology: &Topology) -> Self {
        let n = topology.neighbors.len();
        let pairs = || {
            (0..n).flat_map(move |t| {
                (0..4).filter_map(move |f| {
                    topology
                        .neighbor(t, f)
                        .map(|(u, _)| (t, u as usize))
                        .filter(|&(t, u)| t < u)
                })
            })
        };
        let mut degree = vec![0usize; n + 1];
        for (t, u) in pairs() {
            degree[t + 1] += 1;
            degree[u + 1] += 1;
        }
        let mut xadj = degree;
        for t in 0..n {
            xadj[t + 1] += xadj[t];
        }
        let mut fill = xadj.clone();
        let mut adjncy = vec![0u32; xadj[n]];
        for (t, u) in pairs() {
            adjncy[fill[t]] = u as u32;
            fill[t] += 1;
            adjncy[fill[u]] = t as u32;
            fill[u] += 1;
        }
        // Sort each row, drop repeats (two tets sharing two faces: a broken mesh).
        let mut compact = Vec::with_capacity(adjncy.len());
        let mut starts = Vec::with_capacity(n + 1);
        starts.push(0);
        for t in 0..n {
            let row = &mut adjncy[xadj[t]..xadj[t + 1]];
            row.sort_unstable();
            let mut last = None;
            for &u in row.iter() {
                if last != Some(u) {
                    compact.push(u);
                    last = Some(u);
                }
            }
            starts.push(compact.len());
        }
        DualGraph {
            xadj: starts,
            adjncy: compact,
        }
    }

    pub fn vertices(&self) -> usize {
        self.xadj.len() - 1
    }

    /// Undirected edges (interior faces between distinct tets).
    pub fn edges(&self) -> usize {
        self.adjncy.len() / 2
    }

    pub fn neighbours(&self, t: usize) -> &[u32] {
        &self.adjncy[self.xadj[t]..self.xadj[t + 1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{generate, GridParams, MeshKind};

    #[test]
    fn dual_graph_has_one_edge_per_interior_face() {
        let mesh = generate(&GridParams::new(MeshKind::Kuhn, [3, 2, 2])).unwrap();
        let topology = Topology::build(&mesh);
        let graph = DualGraph::build(&topology);
        assert_eq!(graph.vertices(), mesh.tets.len());
        assert_eq!(graph.edges(), topology.interior_face_count());
        for t in 0..graph.vertices() {
            for &u in graph.neighbours(t) {
                assert_ne!(u as usize, t);
                assert!(graph.neighbours(u as usize).contains(&(t as u32)));
            }
            assert!(graph.neighbours(t).windows(2).all(|w| w[0] < w[1]));
        }
    }
}
