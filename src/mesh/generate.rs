//! Deterministic test meshes of a box: a Kuhn (Freudenthal) tet grid, the same with an
//! enclosed cavity or with a tunnel, and a hexahedral grid that `build` must split.
//! Each carries the point fields "radial" and "linear".
//!
//! The Kuhn split cuts every cube into the 6 tets along the monotone paths from its corner
//! (0,0,0) to (1,1,1). All cubes use the same main diagonal direction, so two cubes cut
//! their shared square along the same diagonal and the grid is conforming; every grid
//! line is a tet edge, so rays along the axes run exactly along edges and through
//! vertices (the degenerate case a ray caster must survive).

use super::raw::{vtk_cell, RawArray, RawCells, RawMesh};
use super::{build_tet_mesh, LoadError, TetMesh};
use glam::DVec3;
use std::ops::Range;
use std::path::Path;
use std::str::FromStr;

/// Which mesh [`generate`] makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshKind {
    /// The full box, 6 Kuhn tets per cell.
    Kuhn,
    /// The Kuhn box without the cells of the middle third in every axis: an enclosed
    /// box-shaped cavity (boundary: two spheres, Euler characteristic 4).
    Cavity,
    /// The Kuhn box without the cells of the middle third in x and y, through all of z:
    /// a square tunnel (boundary: a torus, Euler characteristic 0).
    Tunnel,
    /// The full box as VTK hexahedra, split into tets by `build_tet_mesh`.
    HexGrid,
}

impl MeshKind {
    pub const ALL: [MeshKind; 4] = [
        MeshKind::Kuhn,
        MeshKind::Cavity,
        MeshKind::Tunnel,
        MeshKind::HexGrid,
    ];

    pub fn name(self) -> &'static str {
        match self {
            MeshKind::Kuhn => "kuhn",
            MeshKind::Cavity => "cavity",
            MeshKind::Tunnel => "tunnel",
            MeshKind::HexGrid => "hexgrid",
        }
    }
}

impl FromStr for MeshKind {
    type Err = GenerateError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        MeshKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| GenerateError::UnknownKind(s.to_string()))
    }
}

/// What to generate: the kind, the number of hex cells along x, y, z, and the box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridParams {
    pub kind: MeshKind,
    pub resolution: [usize; 3],
    /// `(min, max)` corners of the box.
    pub bounds: (DVec3, DVec3),
}

impl GridParams {
    /// A grid over the unit cube.
    pub fn new(kind: MeshKind, resolution: [usize; 3]) -> Self {
        Self {
            kind,
            resolution,
            bounds: (DVec3::ZERO, DVec3::ONE),
        }
    }

    /// The cell ranges removed along x, y, z (cavity and tunnel), or `None`.
    pub fn removed_cells(&self) -> Option<[Range<usize>; 3]> {
        let [nx, ny, nz] = self.resolution;
        match self.kind {
            MeshKind::Kuhn | MeshKind::HexGrid => None,
            MeshKind::Cavity => Some([middle_third(nx), middle_third(ny), middle_third(nz)]),
            MeshKind::Tunnel => Some([middle_third(nx), middle_third(ny), 0..nz]),
        }
    }

    /// Cells kept: all of them, less the removed block.
    pub fn cell_count(&self) -> usize {
        let [nx, ny, nz] = self.resolution;
        let removed = self
            .removed_cells()
            .map_or(0, |r| r.iter().map(|a| a.len()).product());
        nx * ny * nz - removed
    }

    /// Tets the mesh will have (6 per kept cell, whatever the kind).
    pub fn tet_count(&self) -> usize {
        6 * self.cell_count()
    }

    /// Exterior triangles of the mesh: 2 per boundary square of the kept cells.
    pub fn exterior_face_count(&self) -> usize {
        let [nx, ny, nz] = self.resolution;
        let outer = 2 * (nx * ny + ny * nz + nx * nz);
        let squares = match self.removed_cells() {
            None => outer,
            Some([x, y, _]) if self.kind == MeshKind::Tunnel => {
                let (ax, ay) = (x.len(), y.len());
                // Top and bottom lose the tunnel's mouths; its four walls are added.
                outer - 2 * ax * ay + 2 * (ax + ay) * nz
            }
            Some([x, y, z]) => {
                let (ax, ay, az) = (x.len(), y.len(), z.len());
                outer + 2 * (ax * ay + ay * az + ax * az)
            }
        };
        2 * squares
    }

    fn check(&self) -> Result<(), GenerateError> {
        let [nx, ny, nz] = self.resolution;
        if nx == 0 || ny == 0 || nz == 0 {
            return Err(GenerateError::EmptyResolution(self.resolution));
        }
        let needs_three = match self.kind {
            MeshKind::Cavity => [true, true, true],
            MeshKind::Tunnel => [true, true, false],
            _ => [false; 3],
        };
        if needs_three
            .iter()
            .zip(self.resolution)
            .any(|(&n, r)| n && r < 3)
        {
            return Err(GenerateError::TooCoarseForHole {
                kind: self.kind.name(),
                resolution: self.resolution,
            });
        }
        let (lo, hi) = self.bounds;
        if !(lo.is_finite() && hi.is_finite() && lo.cmplt(hi).all()) {
            return Err(GenerateError::BadBounds(lo.to_array(), hi.to_array()));
        }
        let points = (nx + 1)
            .checked_mul(ny + 1)
            .and_then(|p| p.checked_mul(nz + 1));
        let tets = nx
            .checked_mul(ny)
            .and_then(|c| c.checked_mul(nz))
            .and_then(|c| c.checked_mul(6));
        match (points, tets) {
            (Some(p), Some(t)) if p <= u32::MAX as usize && t <= u32::MAX as usize => Ok(()),
            _ => Err(GenerateError::TooLarge(self.resolution)),
        }
    }
}

/// The middle third of `0..n` cells (at least one cell, never touching an end for n ≥ 3).
fn middle_third(n: usize) -> Range<usize> {
    n / 3..n - n / 3
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GenerateError {
    #[error("unknown mesh kind \"{0}\" (kuhn, cavity, tunnel, hexgrid)")]
    UnknownKind(String),
    #[error("resolution {0:?} has an axis with no cells")]
    EmptyResolution([usize; 3]),
    #[error("a {kind} mesh needs at least 3 cells along each holed axis, got {resolution:?}")]
    TooCoarseForHole {
        kind: &'static str,
        resolution: [usize; 3],
    },
    #[error("bounds {0:?} .. {1:?} are not a box with positive extent")]
    BadBounds([f64; 3], [f64; 3]),
    #[error("resolution {0:?} gives more points or tets than u32 ids can number")]
    TooLarge([usize; 3]),
    #[error(transparent)]
    Build(#[from] LoadError),
}

/// The 6 axis orders of the Kuhn paths, with the sign of each permutation.
const KUHN_PATHS: [([usize; 3], bool); 6] = [
    ([0, 1, 2], true),
    ([0, 2, 1], false),
    ([1, 0, 2], false),
    ([1, 2, 0], true),
    ([2, 0, 1], true),
    ([2, 1, 0], false),
];

/// The raw mesh of `params`: tets (positively oriented) or hexahedra in VTK node order,
/// only points that cells use, and the "radial" and "linear" point fields.
pub fn generate_raw(params: &GridParams) -> Result<RawMesh, GenerateError> {
    params.check()?;
    let [nx, ny, nz] = params.resolution;
    let grid_id = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u64;
    let removed = params.removed_cells();
    let kept = |i: usize, j: usize, k: usize| {
        removed
            .as_ref()
            .is_none_or(|[x, y, z]| !(x.contains(&i) && y.contains(&j) && z.contains(&k)))
    };

    let mut cells = RawCells::default();
    let per_cell = if params.kind == MeshKind::HexGrid {
        1
    } else {
        6
    };
    cells.types.reserve(params.cell_count() * per_cell);
    cells.connectivity.reserve(params.cell_count() * 8);
    cells.offsets.reserve(params.cell_count() * per_cell + 1);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                if !kept(i, j, k) {
                    continue;
                }
                let corner = |d: [usize; 3]| grid_id(i + d[0], j + d[1], k + d[2]);
                if params.kind == MeshKind::HexGrid {
                    let hex = [
                        [0, 0, 0],
                        [1, 0, 0],
                        [1, 1, 0],
                        [0, 1, 0],
                        [0, 0, 1],
                        [1, 0, 1],
                        [1, 1, 1],
                        [0, 1, 1],
                    ]
                    .map(corner);
                    cells.push(vtk_cell::HEXAHEDRON, &hex);
                    continue;
                }
                for (axes, positive) in KUHN_PATHS {
                    let mut step = [0; 3];
                    let v0 = corner(step);
                    step[axes[0]] = 1;
                    let v1 = corner(step);
                    step[axes[1]] = 1;
                    let v2 = corner(step);
                    let v3 = corner([1, 1, 1]);
                    // det[e_a0, e_a1, e_a2] is the permutation's sign: swap to make it +.
                    let tet = if positive {
                        [v0, v1, v2, v3]
                    } else {
                        [v0, v2, v1, v3]
                    };
                    cells.push(vtk_cell::TETRA, &tet);
                }
            }
        }
    }

    // Renumber so that points inside the cavity or tunnel are not kept.
    let n_grid = (nx + 1) * (ny + 1) * (nz + 1);
    let mut new_id = vec![u64::MAX; n_grid];
    for &v in &cells.connectivity {
        new_id[v as usize] = 0;
    }
    let (lo, hi) = params.bounds;
    let spacing = (hi - lo) / DVec3::new(nx as f64, ny as f64, nz as f64);
    let mut points = Vec::new();
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                let id = grid_id(i, j, k) as usize;
                if new_id[id] == 0 {
                    new_id[id] = points.len() as u64;
                    let p = lo + spacing * DVec3::new(i as f64, j as f64, k as f64);
                    // The far faces exactly at `hi`, not a rounding off it.
                    let p = DVec3::select(glam::BVec3::new(i == nx, j == ny, k == nz), hi, p);
                    points.push(p);
                }
            }
        }
    }
    for v in &mut cells.connectivity {
        *v = new_id[*v as usize];
    }

    let point_arrays = vec![
        RawArray::new("radial", 1, radial_field(&points, params.bounds)),
        RawArray::new("linear", 1, linear_field(&points, params.bounds)),
    ];
    Ok(RawMesh {
        points: points.iter().map(|p| p.to_array()).collect(),
        cells,
        point_arrays,
        cell_arrays: Vec::new(),
        welded_points: 0,
        ghost_cells_dropped: 0,
        notes: vec![format!(
            "generated {} mesh, {}×{}×{} cells",
            params.kind.name(),
            nx,
            ny,
            nz
        )],
    })
}

/// The tet mesh of `params` (the raw mesh through `build_tet_mesh`).
pub fn generate(params: &GridParams) -> Result<TetMesh, GenerateError> {
    let raw = generate_raw(params)?;
    let name = format!("generated:{}", params.kind.name());
    Ok(build_tet_mesh(Path::new(&name), raw)?)
}

/// 1 at the box centre, 0 at its corners: 1 − |x − c| / R, R the half diagonal.
fn radial_field(points: &[DVec3], (lo, hi): (DVec3, DVec3)) -> Vec<f64> {
    let centre = (lo + hi) / 2.0;
    let radius = (hi - lo).length() / 2.0;
    points
        .iter()
        .map(|p| 1.0 - p.distance(centre) / radius)
        .collect()
}

/// (x̂ + 2ŷ + 3ẑ) / 6 with x̂, ŷ, ẑ the coordinates scaled to [0, 1] over the box.
fn linear_field(points: &[DVec3], (lo, hi): (DVec3, DVec3)) -> Vec<f64> {
    let extent = hi - lo;
    points
        .iter()
        .map(|p| {
            let u = (*p - lo) / extent;
            (u.x + 2.0 * u.y + 3.0 * u.z) / 6.0
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kuhn_grid_counts_volume_and_orientation() {
        let params = GridParams {
            kind: MeshKind::Kuhn,
            resolution: [3, 4, 5],
            bounds: (DVec3::new(-1.0, 0.0, 2.0), DVec3::new(2.0, 2.0, 3.0)),
        };
        let mesh = generate(&params).unwrap();
        assert_eq!(mesh.points.len(), 4 * 5 * 6);
        assert_eq!(mesh.tets.len(), 6 * 3 * 4 * 5);
        assert_eq!(mesh.tets.len(), params.tet_count());
        assert_eq!(mesh.report.inverted_reoriented, 0);
        assert_eq!(mesh.report.zero_volume_tets, 0);
        assert_eq!(mesh.report.unused_points, 0);
        assert_eq!(mesh.report.duplicate_points, 0);
        let cell_volume = 1.0 / 60.0 * 3.0 * 2.0;
        for t in 0..mesh.tets.len() {
            let v = mesh.tet_volume(t);
            assert!((v - cell_volume / 6.0).abs() < 1e-12, "tet {t}: {v}");
        }
        let (lo, hi) = mesh.bounds();
        assert_eq!((lo, hi), params.bounds);
    }

    #[test]
    fn every_kuhn_tet_contains_the_cell_diagonal() {
        let mesh = generate(&GridParams::new(MeshKind::Kuhn, [2, 2, 2])).unwrap();
        for t in 0..mesh.tets.len() {
            let p = mesh.tet_points(t);
            let (lo, hi) = (p[0], p[3]);
            assert!(((hi - lo) - DVec3::splat(0.5)).length() < 1e-12);
        }
    }

    #[test]
    fn fields_are_radial_and_linear() {
        let mesh = generate(&GridParams::new(MeshKind::Kuhn, [2, 2, 2])).unwrap();
        let radial = mesh.field("radial").unwrap();
        let linear = mesh.field("linear").unwrap();
        for (i, p) in mesh.points.iter().enumerate() {
            let r = 1.0 - p.distance(DVec3::splat(0.5)) / (3f64.sqrt() / 2.0);
            assert!((radial.values[i] - r).abs() < 1e-12);
            assert!((linear.values[i] - (p.x + 2.0 * p.y + 3.0 * p.z) / 6.0).abs() < 1e-12);
        }
        let near = |(a, b): (f64, f64), (c, d): (f64, f64)| (a - c).abs() + (b - d).abs() < 1e-12;
        assert!(near(mesh.field_range(radial), (0.0, 1.0)));
        assert!(near(mesh.field_range(linear), (0.0, 1.0)));
    }

    #[test]
    fn cavity_and_tunnel_drop_cells_and_their_inner_points() {
        let cavity = GridParams::new(MeshKind::Cavity, [3, 3, 3]);
        let mesh = generate(&cavity).unwrap();
        assert_eq!(mesh.tets.len(), 6 * 26);
        // The one removed cell has no interior grid point: all 64 points are used.
        assert_eq!(mesh.points.len(), 64);
        let big = generate(&GridParams::new(MeshKind::Cavity, [6, 6, 6])).unwrap();
        assert_eq!(big.tets.len(), 6 * (216 - 8));
        assert_eq!(big.points.len(), 343 - 1);
        assert_eq!(big.report.unused_points, 0);
        let tunnel = generate(&GridParams::new(MeshKind::Tunnel, [3, 3, 4])).unwrap();
        assert_eq!(tunnel.tets.len(), 6 * (36 - 4));
        assert_eq!(tunnel.report.unused_points, 0);
    }

    #[test]
    fn hexgrid_is_split_by_build() {
        let params = GridParams::new(MeshKind::HexGrid, [2, 3, 4]);
        let raw = generate_raw(&params).unwrap();
        assert_eq!(raw.cells.len(), 24);
        assert!(raw.cells.types.iter().all(|&t| t == vtk_cell::HEXAHEDRON));
        let mesh = generate(&params).unwrap();
        assert_eq!(mesh.tets.len(), 24 * 6);
        assert_eq!(mesh.report.cell_types["hexahedron"].action, "split");
        let volume: f64 = (0..mesh.tets.len()).map(|t| mesh.tet_volume(t)).sum();
        assert!((volume - 1.0).abs() < 1e-12);
        assert_eq!(mesh.report.zero_volume_tets, 0);
    }

    #[test]
    fn bad_parameters_are_errors() {
        let e = generate_raw(&GridParams::new(MeshKind::Kuhn, [0, 2, 2])).unwrap_err();
        assert!(matches!(e, GenerateError::EmptyResolution(_)));
        let e = generate_raw(&GridParams::new(MeshKind::Tunnel, [2, 5, 1])).unwrap_err();
        assert!(matches!(e, GenerateError::TooCoarseForHole { .. }), "{e}");
        assert!(generate_raw(&GridParams::new(MeshKind::Tunnel, [3, 3, 1])).is_ok());
        let mut flat = GridParams::new(MeshKind::Kuhn, [1, 1, 1]);
        flat.bounds.1.z = 0.0;
        assert!(matches!(
            generate_raw(&flat).unwrap_err(),
            GenerateError::BadBounds(..)
        ));
        let huge = GridParams::new(MeshKind::Kuhn, [1 << 20, 1 << 20, 1 << 20]);
        assert!(matches!(
            generate_raw(&huge).unwrap_err(),
            GenerateError::TooLarge(_)
        ));
        assert_eq!("tunnel".parse::<MeshKind>(), Ok(MeshKind::Tunnel));
        assert!("torus".parse::<MeshKind>().is_err());
    }
}
