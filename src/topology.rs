//! View-independent preprocessing (Ma 1996, §3.2): the face set of a tet mesh, each tet's
//! neighbour across each face, the exterior faces in outward order, outward face planes
//! for cell-to-cell ray marching, and checks of the boundary surface.
//!
//! Faces are matched without hashing: every tet face is filed under its smallest vertex
//! id (a counting sort over the points), each point's short list is sorted by the other
//! two ids in parallel, and equal neighbours in that order are the same face. The work is
//! linear in the number of tets apart from the tiny per-point sorts.
//!
//! Memory per tet, beside the mesh: `neighbors` 16 B, `neighbor_faces` 4 B, `tet_faces`
//! 16 B, `planes` 128 B (4 × (normal, offset) in f64), plus 12 B per unique face (about
//! two per tet): roughly 200 B per tet in all, about 190 MiB for a million tets. While
//! building, 12 B per tet face (48 B per tet) more is held for the sort.

use crate::mesh::TetMesh;
use glam::DVec3;
use rayon::prelude::*;

/// `neighbors` entry of a face with no tet on its other side (an exterior face).
pub const NO_NEIGHBOR: u32 = u32::MAX;

/// `neighbor_faces` entry of a face with no tet on its other side.
pub const NO_FACE: u8 = u8::MAX;

/// Local vertex indices of local face `i` (opposite vertex `i`) of a positively oriented
/// tet, in the order that runs counter-clockwise seen from outside the tet, so that
/// `(p1 − p0) × (p2 − p0)` points out. For `[a, b, c, d]` with `det[b−a, c−a, d−a] > 0`
/// the face opposite `d` is `(a, c, b)`: `(b−a) × (c−a)` points towards `d`, inwards.
pub const FACE_VERTICES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// The most tets a topology takes: a tet face is packed as `(tet · 4 + face) · 2 + side`
/// in 32 bits.
pub const MAX_TETS: usize = 1 << 29;

/// Global vertex ids of local face `face` of `tet`, outward (counter-clockwise from
/// outside) when the tet is positively oriented.
pub fn outward_face_vertices(tet: [u32; 4], face: usize) -> [u32; 3] {
    FACE_VERTICES[face].map(|i| tet[i])
}

/// A plane `normal · x = offset` with a unit `normal` pointing out of its tet: points
/// inside the tet have a negative [`Plane::signed_distance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    pub normal: DVec3,
    pub offset: f64,
}

impl Plane {
    /// Distance of `p` in front of (outside, positive) or behind (inside, negative) the
    /// plane. A degenerate face (zero area) has a zero normal: every point is on it.
    pub fn signed_distance(&self, p: DVec3) -> f64 {
        self.normal.dot(p) - self.offset
    }

    /// The outward plane through a triangle given counter-clockwise from outside.
    pub fn through([p0, p1, p2]: [DVec3; 3]) -> Self {
        let cross = (p1 - p0).cross(p2 - p0);
        let length = cross.length();
        let normal = if length > 0.0 && length.is_finite() {
            cross / length
        } else {
            DVec3::ZERO
        };
        // The centroid spreads the rounding error evenly over the three corners.
        let centroid = (p0 + p1 + p2) / 3.0;
        Self {
            normal,
            offset: normal.dot(centroid),
        }
    }
}

/// A face of one tet that no other tet shares (or that a non-manifold face left over).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExteriorFace {
    pub tet: u32,
    /// Local face index (0..4), opposite vertex `face` of the tet.
    pub face: u8,
    /// Counter-clockwise seen from outside the mesh (see [`FACE_VERTICES`]).
    pub vertices: [u32; 3],
}

/// The faces where a set of tets (`inside`) meets the rest: every face of a tet in the set
/// with no tet, or a tet outside the set, across it (`neighbors` as
/// [`Topology::neighbors`]), in slot order (tet, then local face), outward. With every
/// tet inside these are the mesh's exterior faces; with a part's tets, its exterior and
/// cut faces (src/partition/subdomain.rs builds them into the part's own topology); with
/// the tets a transfer function can make visible, the faces where rays enter and leave
/// the visible volume (empty-space skipping: src/gpu/twin/skip.rs, and on the device
/// shaders/skip_count.wgsl, the same rule).
pub fn locally_exterior_faces(
    tets: &[[u32; 4]],
    neighbors: &[[u32; 4]],
    inside: impl Fn(u32) -> bool,
) -> Vec<ExteriorFace> {
    let mut faces = Vec::new();
    for (t, (tet, across)) in tets.iter().zip(neighbors).enumerate() {
        if !inside(t as u32) {
            continue;
        }
        for (face, &n) in across.iter().enumerate() {
            if n == NO_NEIGHBOR || !inside(n) {
                faces.push(ExteriorFace {
                    tet: t as u32,
                    face: face as u8,
                    vertices: outward_face_vertices(*tet, face),
                });
            }
        }
    }
    faces
}

/// A face shared by more than two tets: a broken mesh (overlapping or duplicated tets).
///
/// Choice: the first sharer (lowest tet) is paired with the first later sharer that lies
/// on the other side of the face (by vertex order), or with the second sharer if none
/// does; every other sharer keeps the face as an exterior face. Rays so stay continuous
/// through the likeliest real pair and still enter the extra tets from their exterior
/// faces.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NonManifoldFace {
    /// Unique face id (index into [`Topology::faces`]).
    pub face: u32,
    /// Every sharer as `(tet, local face)`, lowest tet first.
    pub tets: Vec<(u32, u8)>,
}

/// Counts on the surface formed by the exterior faces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct BoundarySurface {
    pub vertices: usize,
    pub edges: usize,
    pub faces: usize,
    /// V − E + F: 2 for each sphere-like component, 0 for a torus.
    pub euler_characteristic: i64,
    /// Connected pieces of the surface (joined through shared vertices).
    pub components: usize,
    /// Edges with only one exterior face: the surface has a hole (never for a
    /// consistent tet mesh).
    pub open_edges: usize,
    /// Edges with more than two exterior faces (e.g. two blocks touching along an edge).
    pub non_manifold_edges: usize,
}

impl BoundarySurface {
    /// Total genus when the surface is a closed 2-manifold (every edge on exactly two
    /// faces): Σ (2 − χᵢ) / 2 over the components.
    pub fn genus(&self) -> Option<i64> {
        let closed = self.open_edges == 0 && self.non_manifold_edges == 0;
        let twice = 2 * self.components as i64 - self.euler_characteristic;
        (closed && twice >= 0 && twice % 2 == 0).then_some(twice / 2)
    }
}

/// Why a topology could not be built from raw points and tets.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TopologyError {
    #[error("tet {tet} uses point {vertex}, but there are only {points} points")]
    VertexOutOfRange {
        tet: usize,
        vertex: u32,
        points: usize,
    },
    #[error("{tets} tets are more than the {MAX_TETS} a topology can index")]
    TooManyTets { tets: usize },
}

/// The view-independent connectivity of a tet mesh: the face–node, element–face and
/// element–element relations of Ma's three-layer structure, plus face planes.
#[derive(Debug, Clone, PartialEq)]
pub struct Topology {
    /// Unique faces as ascending vertex ids, in ascending order.
    pub faces: Vec<[u32; 3]>,
    /// For each tet, the unique face id of each local face.
    pub tet_faces: Vec<[u32; 4]>,
    /// For each tet, the tet across each local face, or [`NO_NEIGHBOR`].
    pub neighbors: Vec<[u32; 4]>,
    /// For each tet, the local face index of the shared face in that neighbour, or
    /// [`NO_FACE`]: a ray entering the neighbour knows which face it came through.
    pub neighbor_faces: Vec<[u8; 4]>,
    /// Exterior faces, ordered by (tet, local face).
    pub exterior_faces: Vec<ExteriorFace>,
    /// For each tet, the outward plane of each local face.
    pub planes: Vec<[Plane; 4]>,
    /// Faces with more than two sharers, in face order (see [`NonManifoldFace`]).
    pub non_manifold_faces: Vec<NonManifoldFace>,
    /// Interior faces whose two tets are on the same side of it by their vertex order:
    /// overlapping tets or zero-volume ones; 0 for a sound mesh.
    pub same_side_pairs: usize,
    pub boundary: BoundarySurface,
}

/// One tet face filed under its smallest vertex: the other two ids and the packed
/// `(tet · 4 + face) · 2 + side`, where `side` is the parity of the outward order
/// against the ascending one (the two tets of a sound interior face differ in it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct FaceRecord {
    mid: u32,
    high: u32,
    packed: u32,
}

impl FaceRecord {
    fn tet(&self) -> u32 {
        self.packed >> 3
    }
    fn face(&self) -> u8 {
        ((self.packed >> 1) & 3) as u8
    }
    fn side(&self) -> u32 {
        self.packed & 1
    }
}

impl Topology {
    /// Builds the topology of a mesh.
    ///
    /// # Panics
    /// If the mesh breaks the [`TetMesh`] invariant (a vertex id out of range) or has
    /// more than [`MAX_TETS`] tets; [`Topology::from_parts`] returns these as errors.
    pub fn build(mesh: &TetMesh) -> Self {
        match Self::from_parts(&mesh.points, &mesh.tets) {
            Ok(topology) => topology,
            Err(e) => panic!("Topology::build: {e}"),
        }
    }

    /// Builds the topology of `tets` over `points`, checking every vertex id.
    pub fn from_parts(points: &[DVec3], tets: &[[u32; 4]]) -> Result<Self, TopologyError> {
        if tets.len() > MAX_TETS {
            return Err(TopologyError::TooManyTets { tets: tets.len() });
        }
        if let Some((tet, &vertex)) = tets
            .par_iter()
            .enumerate()
            .flat_map_iter(|(t, tet)| tet.iter().map(move |v| (t, v)))
            .find_first(|(_, &v)| v as usize >= points.len())
        {
            return Err(TopologyError::VertexOutOfRange {
                tet,
                vertex,
                points: points.len(),
            });
        }
        let (records, starts) = file_faces_by_smallest_vertex(points.len(), tets);
        let mut topology = pair_faces(tets, &records, &starts);
        topology.planes = face_planes(points, tets);
        topology.boundary = boundary_surface(points.len(), &topology.exterior_faces);
        Ok(topology)
    }

    /// Number of unique faces.
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// Unique faces with two (or, non-manifold, more) sharers.
    pub fn interior_face_count(&self) -> usize {
        let singles = self.exterior_faces.len()
            - self
                .non_manifold_faces
                .iter()
                .map(|f| f.tets.len() - 2)
                .sum::<usize>();
        self.faces.len() - singles
    }

    /// V − E + F of the surface of exterior faces.
    pub fn boundary_euler_characteristic(&self) -> i64 {
        self.boundary.euler_characteristic
    }

    /// The tet across local face `face` of `tet` and the shared face's local index there.
    pub fn neighbor(&self, tet: usize, face: usize) -> Option<(u32, u8)> {
        let n = self.neighbors[tet][face];
        (n != NO_NEIGHBOR).then(|| (n, self.neighbor_faces[tet][face]))
    }

    /// Bytes held by this topology's arrays.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.faces.len() * size_of::<[u32; 3]>()
            + self.tet_faces.len() * size_of::<[u32; 4]>()
            + self.neighbors.len() * size_of::<[u32; 4]>()
            + self.neighbor_faces.len() * size_of::<[u8; 4]>()
            + self.exterior_faces.len() * size_of::<ExteriorFace>()
            + self.planes.len() * size_of::<[Plane; 4]>()
            + self
                .non_manifold_faces
                .iter()
                .map(|f| size_of::<NonManifoldFace>() + f.tets.len() * size_of::<(u32, u8)>())
                .sum::<usize>()
    }
}

/// Parity of the permutation taking ascending order to `ids` (1 = odd).
fn order_parity([a, b, c]: [u32; 3]) -> u32 {
    (a > b) as u32 ^ (a > c) as u32 ^ (b > c) as u32
}

/// Counting sort of all 4n tet faces by smallest vertex id. Returns the records and
/// `starts` (points + 1 entries): the faces under point `v` are
/// `records[starts[v]..starts[v + 1]]`, each list sorted.
fn file_faces_by_smallest_vertex(
    n_points: usize,
    tets: &[[u32; 4]],
) -> (Vec<FaceRecord>, Vec<u32>) {
    let mut starts = vec![0u32; n_points + 1];
    for tet in tets {
        for face in 0..4 {
            let [a, b, c] = outward_face_vertices(*tet, face);
            starts[a.min(b).min(c) as usize + 1] += 1;
        }
    }
    for v in 0..n_points {
        starts[v + 1] += starts[v];
    }
    let mut cursor = starts.clone();
    let mut records = vec![
        FaceRecord {
            mid: 0,
            high: 0,
            packed: 0
        };
        tets.len() * 4
    ];
    for (t, tet) in tets.iter().enumerate() {
        for face in 0..4 {
            let ids = outward_face_vertices(*tet, face);
            let [low, mid, high] = sorted3(ids);
            let at = &mut cursor[low as usize];
            records[*at as usize] = FaceRecord {
                mid,
                high,
                packed: ((t as u32 * 4 + face as u32) << 1) | order_parity(ids),
            };
            *at += 1;
        }
    }
    sort_buckets(&mut records, &starts);
    (records, starts)
}

fn sorted3([a, b, c]: [u32; 3]) -> [u32; 3] {
    let (a, b) = (a.min(b), a.max(b));
    let (b, c) = (b.min(c), b.max(c));
    let (a, b) = (a.min(b), a.max(b));
    [a, b, c]
}

/// Sorts each point's list, in parallel over runs of points of about equal size.
fn sort_buckets(records: &mut [FaceRecord], starts: &[u32]) {
    const RUN_RECORDS: usize = 1 << 14;
    let n_points = starts.len() - 1;
    let mut runs: Vec<(&mut [FaceRecord], usize, usize)> = Vec::new();
    let mut rest = records;
    let mut first = 0;
    while first < n_points {
        let begin = starts[first] as usize;
        let mut last = first + 1;
        while last < n_points && (starts[last] as usize) - begin < RUN_RECORDS {
            last += 1;
        }
        let len = starts[last] as usize - begin;
        let (run, tail) = rest.split_at_mut(len);
        runs.push((run, first, last));
        rest = tail;
        first = last;
    }
    runs.into_par_iter().for_each(|(run, first, last)| {
        let base = starts[first] as usize;
        for v in first..last {
            let bucket = &mut run[starts[v] as usize - base..starts[v + 1] as usize - base];
            if bucket.len() > 1 {
                bucket.sort_unstable();
            }
        }
    });
}

/// Scans the sorted records: numbers the unique faces, pairs neighbours, lists the
/// exterior and non-manifold faces.
fn pair_faces(tets: &[[u32; 4]], records: &[FaceRecord], starts: &[u32]) -> Topology {
    let n = tets.len();
    let mut faces = Vec::with_capacity(2 * n + 16);
    let mut tet_faces = vec![[0u32; 4]; n];
    let mut neighbors = vec![[NO_NEIGHBOR; 4]; n];
    let mut neighbor_faces = vec![[NO_FACE; 4]; n];
    let mut exterior_faces = Vec::new();
    let mut non_manifold_faces = Vec::new();
    let mut same_side_pairs = 0;

    let mut link = |a: &FaceRecord, b: &FaceRecord| {
        let (ta, fa, tb, fb) = (a.tet(), a.face(), b.tet(), b.face());
        neighbors[ta as usize][fa as usize] = tb;
        neighbor_faces[ta as usize][fa as usize] = fb;
        neighbors[tb as usize][fb as usize] = ta;
        neighbor_faces[tb as usize][fb as usize] = fa;
    };
    let exterior = |r: &FaceRecord| ExteriorFace {
        tet: r.tet(),
        face: r.face(),
        vertices: outward_face_vertices(tets[r.tet() as usize], r.face() as usize),
    };

    for low in 0..starts.len() - 1 {
        let bucket = &records[starts[low] as usize..starts[low + 1] as usize];
        for group in bucket.chunk_by(|x, y| (x.mid, x.high) == (y.mid, y.high)) {
            let face_id = faces.len() as u32;
            faces.push([low as u32, group[0].mid, group[0].high]);
            for r in group {
                tet_faces[r.tet() as usize][r.face() as usize] = face_id;
            }
            match group {
                [single] => exterior_faces.push(exterior(single)),
                [a, b] => {
                    same_side_pairs += (a.side() == b.side()) as usize;
                    link(a, b);
                }
                [first, rest @ ..] => {
                    let partner = rest
                        .iter()
                        .position(|r| r.side() != first.side())
                        .unwrap_or(0);
                    link(first, &rest[partner]);
                    for (k, r) in rest.iter().enumerate() {
                        if k != partner {
                            exterior_faces.push(exterior(r));
                        }
                    }
                    non_manifold_faces.push(NonManifoldFace {
                        face: face_id,
                        tets: group.iter().map(|r| (r.tet(), r.face())).collect(),
                    });
                }
                [] => {}
            }
        }
    }
    exterior_faces.par_sort_unstable_by_key(|f| (f.tet, f.face));
    Topology {
        faces,
        tet_faces,
        neighbors,
        neighbor_faces,
        exterior_faces,
        planes: Vec::new(),
        non_manifold_faces,
        same_side_pairs,
        boundary: BoundarySurface::default(),
    }
}

fn face_planes(points: &[DVec3], tets: &[[u32; 4]]) -> Vec<[Plane; 4]> {
    tets.par_iter()
        .map(|tet| {
            std::array::from_fn(|face| {
                Plane::through(outward_face_vertices(*tet, face).map(|v| points[v as usize]))
            })
        })
        .collect()
}

/// Euler characteristic, components and edge checks of the exterior surface.
fn boundary_surface(n_points: usize, exterior: &[ExteriorFace]) -> BoundarySurface {
    let mut edges: Vec<u64> = exterior
        .iter()
        .flat_map(|f| {
            let [a, b, c] = f.vertices;
            [(a, b), (b, c), (c, a)]
        })
        .map(|(a, b)| ((a.min(b) as u64) << 32) | a.max(b) as u64)
        .collect();
    edges.par_sort_unstable();
    let (mut unique_edges, mut open_edges, mut non_manifold_edges) = (0, 0, 0);
    for run in edges.chunk_by(|a, b| a == b) {
        unique_edges += 1;
        match run.len() {
            1 => open_edges += 1,
            2 => {}
            _ => non_manifold_edges += 1,
        }
    }

    // Union–find over the points that boundary faces use.
    let mut parent: Vec<u32> = vec![NO_NEIGHBOR; n_points];
    fn root(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            let up = parent[parent[v as usize] as usize];
            parent[v as usize] = up;
            v = up;
        }
        v
    }
    let mut vertices = 0;
    for f in exterior {
        for &v in &f.vertices {
            if parent[v as usize] == NO_NEIGHBOR {
                parent[v as usize] = v;
                vertices += 1;
            }
        }
    }
    let mut components = vertices;
    for f in exterior {
        let [a, b, c] = f.vertices;
        for (x, y) in [(a, b), (a, c)] {
            let (rx, ry) = (root(&mut parent, x), root(&mut parent, y));
            if rx != ry {
                parent[rx.max(ry) as usize] = rx.min(ry);
                components -= 1;
            }
        }
    }
    BoundarySurface {
        vertices,
        edges: unique_edges,
        faces: exterior.len(),
        euler_characteristic: vertices as i64 - unique_edges as i64 + exterior.len() as i64,
        components,
        open_edges,
        non_manifold_edges,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::signed_volume;

    fn unit_tet() -> (Vec<DVec3>, Vec<[u32; 4]>) {
        let points = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        (points, vec![[0, 1, 2, 3]])
    }

    #[test]
    fn face_vertices_run_counter_clockwise_from_outside() {
        let (points, tets) = unit_tet();
        let p = tets[0].map(|v| points[v as usize]);
        assert!(signed_volume(p) > 0.0);
        for (face, opposite) in (0..4).zip(p) {
            let [a, b, c] = FACE_VERTICES[face].map(|i| p[i]);
            assert!(!FACE_VERTICES[face].contains(&face));
            let normal = (b - a).cross(c - a);
            assert!(normal.dot(opposite - a) < 0.0, "face {face} points inwards");
        }
    }

    #[test]
    fn single_tet_has_four_exterior_faces_and_a_sphere_boundary() {
        let (points, tets) = unit_tet();
        let topo = Topology::from_parts(&points, &tets).unwrap();
        assert_eq!(topo.face_count(), 4);
        assert_eq!(topo.interior_face_count(), 0);
        assert_eq!(topo.exterior_faces.len(), 4);
        assert_eq!(topo.neighbors[0], [NO_NEIGHBOR; 4]);
        assert_eq!(topo.boundary_euler_characteristic(), 2);
        assert_eq!(topo.boundary.components, 1);
        assert_eq!(topo.boundary.genus(), Some(0));
        for (face, plane) in topo.planes[0].iter().enumerate() {
            assert!(plane.signed_distance(points[face]) < -0.1);
        }
        // The slanted face x + y + z = 1, normal (1, 1, 1)/√3.
        let slanted = topo.planes[0][0];
        assert!((slanted.normal - DVec3::ONE / 3f64.sqrt()).length() < 1e-12);
        assert!((slanted.offset - 1.0 / 3f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn two_tets_sharing_a_face_are_neighbours_on_opposite_sides() {
        let points = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z, DVec3::NEG_Z];
        // Second tet: apex below the z = 0 plane, still positively oriented.
        let tets = vec![[0, 1, 2, 3], [0, 2, 1, 4]];
        let topo = Topology::from_parts(&points, &tets).unwrap();
        assert_eq!(topo.face_count(), 7);
        assert_eq!(topo.interior_face_count(), 1);
        assert_eq!(topo.neighbor(0, 3), Some((1, 3)));
        assert_eq!(topo.neighbor(1, 3), Some((0, 3)));
        assert_eq!(topo.tet_faces[0][3], topo.tet_faces[1][3]);
        assert_eq!(topo.same_side_pairs, 0);
        assert_eq!(topo.exterior_faces.len(), 6);
        assert_eq!(topo.boundary_euler_characteristic(), 2);
    }

    #[test]
    fn three_tets_on_one_face_pair_across_it_and_leave_the_third_exterior() {
        let points = vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            DVec3::new(0.2, 0.2, 2.0),
            DVec3::NEG_Z,
        ];
        // Tets 0 and 1 overlap above z = 0; tet 2 is below.
        let tets = vec![[0, 1, 2, 3], [0, 1, 2, 4], [0, 2, 1, 5]];
        let topo = Topology::from_parts(&points, &tets).unwrap();
        assert_eq!(topo.non_manifold_faces.len(), 1);
        let nm = &topo.non_manifold_faces[0];
        assert_eq!(topo.faces[nm.face as usize], [0, 1, 2]);
        assert_eq!(nm.tets, vec![(0, 3), (1, 3), (2, 3)]);
        assert_eq!(topo.neighbor(0, 3), Some((2, 3)));
        assert_eq!(topo.neighbor(1, 3), None);
        assert!(topo
            .exterior_faces
            .iter()
            .any(|f| f.tet == 1 && f.face == 3));
        assert_eq!(topo.interior_face_count(), 1);
        assert_eq!(topo.face_count(), 1 + 3 * 3);
    }

    #[test]
    fn empty_mesh_has_an_empty_topology() {
        let topo = Topology::from_parts(&[], &[]).unwrap();
        assert_eq!(topo.face_count(), 0);
        assert_eq!(topo.boundary, BoundarySurface::default());
        assert_eq!(topo.memory_bytes(), 0);
    }

    #[test]
    fn out_of_range_vertex_is_an_error() {
        let (points, _) = unit_tet();
        let e = Topology::from_parts(&points, &[[0, 1, 2, 3], [0, 1, 2, 7]]).unwrap_err();
        assert_eq!(
            e,
            TopologyError::VertexOutOfRange {
                tet: 1,
                vertex: 7,
                points: 4
            }
        );
    }

    #[test]
    fn parity_and_sorting_helpers() {
        assert_eq!(sorted3([5, 1, 3]), [1, 3, 5]);
        assert_eq!(sorted3([3, 2, 1]), [1, 2, 3]);
        assert_eq!(order_parity([1, 2, 3]), 0);
        assert_eq!(order_parity([2, 3, 1]), 0);
        assert_eq!(order_parity([1, 3, 2]), 1);
        assert_eq!(order_parity([3, 2, 1]), 1);
    }

    #[test]
    fn two_tets_touching_at_an_edge_have_a_non_manifold_boundary_edge() {
        let points = vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            DVec3::new(0.0, -1.0, 0.0),
            DVec3::new(0.0, 0.0, -1.0),
        ];
        // Share only the edge 0–1.
        let mut tets = vec![[0, 1, 2, 3], [0, 1, 4, 5]];
        if signed_volume(tets[1].map(|v| points[v as usize])) < 0.0 {
            tets[1].swap(2, 3);
        }
        let topo = Topology::from_parts(&points, &tets).unwrap();
        assert_eq!(topo.boundary.non_manifold_edges, 1);
        assert_eq!(topo.boundary.components, 1);
        assert_eq!(topo.boundary.genus(), None);
    }
}
