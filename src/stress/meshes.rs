//! The stress cases' meshes: Kuhn grids and transformed copies of them (jittered,
//! squashed layers), the shipped meshes, and tiny hand-built ones.

use super::{data_dir, MeshSpec};
use crate::mesh::generate::{generate, GridParams, MeshKind};
use crate::mesh::raw::vtk_cell;
use crate::mesh::{build_tet_mesh, load_mesh, RawArray, RawCells, RawMesh, TetMesh};
use glam::DVec3;
use std::path::Path;

/// splitmix64: a tiny deterministic generator for jitter and random cameras.
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [−1, 1).
    pub fn signed(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
}

fn kuhn(cells: [usize; 3], lo: DVec3, hi: DVec3) -> Result<TetMesh, String> {
    let mut params = GridParams::new(MeshKind::Kuhn, cells);
    params.bounds = (lo, hi);
    generate(&params).map_err(|e| e.to_string())
}

/// Builds the mesh of `spec`; its default field is `radial` (or the shipped mesh's).
pub fn build_mesh(spec: &MeshSpec) -> Result<TetMesh, String> {
    match spec {
        MeshSpec::Kuhn { cells, lo, hi } => kuhn(*cells, *lo, *hi),
        MeshSpec::Jittered { n, seed, amplitude } => {
            let mut mesh = kuhn([*n; 3], DVec3::ZERO, DVec3::ONE)?;
            let mut rng = SplitMix64(*seed);
            let h = 1.0 / *n as f64;
            for p in &mut mesh.points {
                for a in 0..3 {
                    // A Kuhn tet's consecutive path differences are the axis steps
                    // moved by at most 2·amplitude per coordinate: diagonally dominant
                    // (no tet inverts) for amplitudes below 1/6 of a cell.
                    let shift = rng.signed() * amplitude * h;
                    if p[a] > 0.0 && p[a] < 1.0 {
                        p[a] += shift;
                    }
                }
            }
            Ok(mesh)
        }
        MeshSpec::Squashed { n, layer, gap } => {
            let mut mesh = kuhn([*n; 3], DVec3::ZERO, DVec3::ONE)?;
            let h = 1.0 / *n as f64;
            let (z0, z1) = (*layer as f64 * h, (*layer + 1) as f64 * h);
            let z1_new = z0 + gap * h;
            for p in &mut mesh.points {
                // Monotone in z: orientations are kept (zero for a zero gap).
                if p.z >= z1 {
                    p.z = if p.z == z1 {
                        z1_new
                    } else {
                        z1_new + (p.z - z1) * (1.0 - z1_new) / (1.0 - z1)
                    };
                }
            }
            Ok(mesh)
        }
        MeshSpec::Shipped(file) => load_mesh(&data_dir().join(file)).map_err(|e| e.to_string()),
        MeshSpec::OneTet => {
            let points = [
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ];
            hand_built(&points, &[[0, 1, 2, 3]], &[0.0, 1.0, 1.0, 1.0])
        }
        MeshSpec::TwoParts { n } => {
            let a = kuhn([*n; 3], DVec3::ZERO, DVec3::ONE)?;
            let shift = DVec3::new(1.5, 0.0, 0.0);
            let b = kuhn([*n; 3], shift, DVec3::ONE + shift)?;
            let mut points: Vec<[f64; 3]> = a.points.iter().map(|p| p.to_array()).collect();
            points.extend(b.points.iter().map(|p| p.to_array()));
            let offset = a.points.len() as u32;
            let mut tets = a.tets.clone();
            tets.extend(b.tets.iter().map(|t| t.map(|v| v + offset)));
            let radial = |m: &TetMesh| m.field("radial").expect("radial").values.clone();
            let mut field = radial(&a);
            field.extend(radial(&b));
            hand_built(&points, &tets, &field)
        }
    }
}

/// A mesh from points, tets and a point field `radial`, through `build_tet_mesh`
/// (which orients the tets).
fn hand_built(points: &[[f64; 3]], tets: &[[u32; 4]], field: &[f64]) -> Result<TetMesh, String> {
    let mut cells = RawCells::default();
    for t in tets {
        cells.push(vtk_cell::TETRA, &t.map(u64::from));
    }
    let raw = RawMesh {
        points: points.to_vec(),
        cells,
        point_arrays: vec![RawArray::new("radial", 1, field.to_vec())],
        ..RawMesh::default()
    };
    build_tet_mesh(Path::new("stress:hand-built"), raw).map_err(|e| e.to_string())
}
