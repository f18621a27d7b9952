//! The pieces of a `.pvtu` as the parts (`--partitions pieces`): a solver writes one
//! piece per rank, so nothing needs partitioning or scattering. In one process the
//! merged mesh gets the [`Partition`] whose part of a tet is its piece
//! ([`load_pieces`]); under MPI a rank reads its own piece and no other
//! ([`load_piece`]), and the whole mesh's globals come from the pieces' [`Extent`]s.
//!
//! **One point order.** Two parts agree on a shared edge's direction, and so on its
//! Plücker sign, only when their local ids keep one global order (src/gpu/partitioned.rs);
//! so do two pieces on the diagonal of a shared quad face (src/mesh/cell_split.rs). A rank
//! knows only its piece's ids, so both paths put the points in the order of their
//! coordinates ([`order_points`]): a point shared by two pieces is bit-identical in both
//! (that is what welds it), so any two shared points compare alike in every piece, and
//! a rank's part is the in-process part, tet for tet and point for point.

use super::Partition;
use crate::mesh::readers::pvtu;
use crate::mesh::{build_tet_mesh_cells, LoadError, RawCells, RawMesh, TetMesh};
use glam::DVec3;
use std::cmp::Ordering;
use std::path::Path;

/// What the whole mesh's globals (`PartGlobals`) need of a piece: the box of the points
/// its tets use and its tet count. Min, max and sum are exact, so the pieces' extents
/// combine to the merged mesh's, bit for bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extent {
    pub lo: DVec3,
    pub hi: DVec3,
    pub tets: u64,
}

impl Extent {
    pub fn of(mesh: &TetMesh) -> Self {
        let (lo, hi) = mesh.bounds();
        Self {
            lo,
            hi,
            tets: mesh.tets.len() as u64,
        }
    }

    pub fn combine(self, other: Self) -> Self {
        Self {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
            tets: self.tets + other.tets,
        }
    }
}

/// Whether `path` names a `.pvtu` (the only input with pieces).
pub fn is_pvtu(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("pvtu"))
}

fn pvtu_bytes(path: &Path) -> Result<Vec<u8>, LoadError> {
    if !is_pvtu(path) {
        return Err(LoadError::new(
            path,
            "file name",
            "only a .pvtu has pieces to render as the parts",
        ));
    }
    std::fs::read(path).map_err(|e| LoadError::io(path, &e))
}

/// The number of pieces the `.pvtu` at `path` names.
pub fn piece_count(path: &Path) -> Result<usize, LoadError> {
    pvtu::piece_count(path, &pvtu_bytes(path)?)
}

/// The merged mesh of the `.pvtu` at `path` (ghosts dropped, points in coordinate order)
/// and the partition by piece.
pub fn load_pieces(path: &Path) -> Result<(TetMesh, Partition), LoadError> {
    let (mut raw, cells) = pvtu::read_with_pieces(path, &pvtu_bytes(path)?)?;
    order_points(&mut raw);
    let piece_of_cell: Vec<u32> = cells
        .iter()
        .enumerate()
        .flat_map(|(k, &n)| std::iter::repeat_n(k as u32, n))
        .collect();
    let (mesh, tet_cell) = build_tet_mesh_cells(path, raw)?;
    let partition = Partition {
        parts: cells.len(),
        part_of: tet_cell
            .iter()
            .map(|&c| piece_of_cell[c as usize])
            .collect(),
    };
    if let Some(k) = partition.counts().iter().position(|&n| n == 0) {
        return Err(LoadError::new(
            path,
            format!("piece {k}"),
            "has no tets once its ghost cells are dropped: every part needs one",
        ));
    }
    Ok((mesh, partition))
}

/// Piece `k` of the `.pvtu` at `path` as its part: ghosts dropped, points in coordinate
/// order, only the points its tets use. Also the number of pieces. Reads no other piece.
pub fn load_piece(path: &Path, k: usize) -> Result<(TetMesh, usize), LoadError> {
    let bytes = pvtu_bytes(path)?;
    let pieces = pvtu::piece_count(path, &bytes)?;
    let mut raw = pvtu::read_piece(path, &bytes, k)?;
    order_points(&mut raw);
    let (mesh, _) = build_tet_mesh_cells(path, raw)?;
    Ok((used_points_only(mesh), pieces))
}

/// The coordinates' order: x, then y, then z, −0 taken as +0 (as welding does).
fn coordinate_order(a: &[f64; 3], b: &[f64; 3]) -> Ordering {
    let key = |x: f64| if x == 0.0 { 0.0 } else { x };
    (0..3)
        .map(|c| key(a[c]).total_cmp(&key(b[c])))
        .find(|o| o.is_ne())
        .unwrap_or(Ordering::Equal)
}

/// Renumbers `raw`'s points in coordinate order (ties keep their order), with their
/// arrays and the cells' point ids.
pub fn order_points(raw: &mut RawMesh) {
    let mut order: Vec<usize> = (0..raw.points.len()).collect();
    order.sort_by(|&a, &b| coordinate_order(&raw.points[a], &raw.points[b]));
    let mut new_id = vec![0u64; order.len()];
    for (new, &old) in order.iter().enumerate() {
        new_id[old] = new as u64;
    }
    raw.points = order.iter().map(|&p| raw.points[p]).collect();
    for a in &mut raw.point_arrays {
        let n = a.components;
        a.values = order
            .iter()
            .flat_map(|&p| a.values.get(p * n..(p + 1) * n).unwrap_or(&[]).to_vec())
            .collect();
    }
    let mut cells = RawCells::default();
    let mut nodes = Vec::new();
    for i in 0..raw.cells.len() {
        nodes.clear();
        // An out-of-range id stays out of range, for the build to report.
        nodes.extend(
            raw.cells
                .cell(i)
                .iter()
                .map(|&v| new_id.get(v as usize).copied().unwrap_or(v)),
        );
        cells.push(raw.cells.types[i], &nodes);
    }
    raw.cells = cells;
}

/// `mesh` over the points its tets use, in their order: what a part of the merged mesh
/// holds (src/partition/subdomain.rs).
fn used_points_only(mut mesh: TetMesh) -> TetMesh {
    let mut new_id = vec![u32::MAX; mesh.points.len()];
    for t in &mesh.tets {
        for &v in t {
            new_id[v as usize] = 0;
        }
    }
    let mut kept = Vec::new();
    for (p, id) in new_id.iter_mut().enumerate() {
        if *id == 0 {
            *id = kept.len() as u32;
            kept.push(p);
        }
    }
    if kept.len() == mesh.points.len() {
        return mesh;
    }
    mesh.points = kept.iter().map(|&p| mesh.points[p]).collect();
    for t in &mut mesh.tets {
        *t = t.map(|v| new_id[v as usize]);
    }
    for f in &mut mesh.fields {
        f.values = kept.iter().map(|&p| f.values[p]).collect();
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::raw::vtk_cell::TETRA;
    use crate::mesh::RawArray;

    #[test]
    fn points_are_renumbered_in_coordinate_order() {
        let mut cells = RawCells::default();
        cells.push(TETRA, &[0, 1, 2, 3]);
        let mut raw = RawMesh {
            points: vec![[1., 0., 0.], [0., 0., 1.], [-0.0, 0., 0.], [0., 1., 0.]],
            cells,
            point_arrays: vec![RawArray::new("id", 1, vec![0., 1., 2., 3.])],
            ..RawMesh::default()
        };
        order_points(&mut raw);
        assert_eq!(raw.point_arrays[0].values, [2., 1., 3., 0.]);
        assert_eq!(raw.cells.cell(0), [3, 1, 0, 2]);
        assert_eq!(raw.points[3], [1., 0., 0.]);
    }
}
