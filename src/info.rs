//! `tetcast info`: what a mesh holds, what loading did to it, and what it will cost on a
//! GPU — as text for people and JSON for scripts. Never opens a GPU device.

use crate::mesh::{CellTypeCount, FieldKind, FieldSource, MeshReport, TetMesh};
use crate::topology::Topology;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Bytes the GPU renderer keeps per point: position as f32 × 3 relative to a mesh-local
/// origin and the field in w, one `vec4<f32>` (src/gpu/mesh_buffers.rs).
pub const GPU_BYTES_PER_POINT: u64 = 16;
/// Bytes per tet: 4 × u32 vertex ids and 4 × u32 neighbour ids (src/gpu/mesh_buffers.rs;
/// no face planes: the passes derive them from the vertices).
pub const GPU_BYTES_PER_TET: u64 = 16 + 16;
/// Bytes per unique face of empty-space skipping's face slots (one [`ExteriorFace`]
/// record each, the most a TF can make exterior; src/gpu/skip.rs): the largest array.
///
/// [`ExteriorFace`]: crate::topology::ExteriorFace
pub const GPU_BYTES_PER_SKIP_FACE: u64 = 16;
/// Bytes per exterior face: `tet * 4 + local face` and the 3 vertex ids as u32
/// (src/gpu/mesh_buffers.rs).
pub const GPU_BYTES_PER_EXTERIOR_FACE: u64 = 16;

#[derive(Debug, Clone, Serialize)]
pub struct FieldInfo {
    pub name: String,
    pub source: FieldSource,
    pub kind: FieldKind,
    pub array: String,
    pub min: f64,
    pub max: f64,
    /// NaN or infinite values (the range is of the finite ones; rendering refuses them).
    pub non_finite: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct TopologyInfo {
    pub faces: usize,
    pub interior_faces: usize,
    pub exterior_faces: usize,
    pub non_manifold_faces: usize,
    /// V − E + F of the boundary surface: 2 per sphere-like component, 0 per torus.
    pub boundary_euler_characteristic: i64,
    /// Connected pieces of the boundary surface (an enclosed cavity adds one).
    pub boundary_components: usize,
    /// Total genus of the boundary when it is a closed 2-manifold (a tunnel adds one).
    pub boundary_genus: Option<i64>,
    /// Boundary edges with more than two exterior faces (blocks touching along an edge).
    pub boundary_non_manifold_edges: usize,
    /// Interior faces whose two tets lie on the same side (folded or overlapping tets).
    pub folded_face_pairs: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct GpuMemoryEstimate {
    pub bytes_per_point: u64,
    pub bytes_per_tet: u64,
    pub bytes_per_exterior_face: u64,
    pub total_bytes: u64,
    /// The largest single array (skipping's face slots, one per unique face), which must
    /// fit one storage binding (128 MiB on lavapipe).
    pub largest_array_bytes: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Seconds {
    pub read_and_build: f64,
    pub topology: f64,
}

/// Everything `info` reports about one mesh.
#[derive(Debug, Clone, Serialize)]
pub struct MeshInfo {
    pub file: String,
    pub points: usize,
    pub tets: usize,
    pub bounds: [[f64; 3]; 2],
    pub total_volume: f64,
    pub min_tet_volume: f64,
    pub default_field: Option<String>,
    pub fields: Vec<FieldInfo>,
    pub cell_types: BTreeMap<String, CellTypeCount>,
    pub report: MeshReport,
    pub topology: TopologyInfo,
    pub gpu_memory_estimate: GpuMemoryEstimate,
    pub seconds: Seconds,
}

impl MeshInfo {
    pub fn gather(file: &str, mesh: &TetMesh, topology: &Topology, seconds: Seconds) -> Self {
        let (lo, hi) = mesh.bounds();
        let volumes: Vec<f64> = (0..mesh.tets.len()).map(|t| mesh.tet_volume(t)).collect();
        let fields = mesh
            .fields
            .iter()
            .map(|f| {
                let (min, max) = mesh.field_range(f);
                FieldInfo {
                    name: f.name.clone(),
                    source: f.source,
                    kind: f.kind.clone(),
                    array: f.array.clone(),
                    min,
                    max,
                    non_finite: f.values.iter().filter(|v| !v.is_finite()).count(),
                }
            })
            .collect();
        let n_exterior = topology.exterior_faces.len() as u64;
        // Skipping's face slots, one per unique face (src/gpu/twin/skip.rs face_capacity).
        let skip_faces = topology.face_count() as u64 * GPU_BYTES_PER_SKIP_FACE;
        MeshInfo {
            file: file.to_string(),
            points: mesh.points.len(),
            tets: mesh.tets.len(),
            bounds: [lo.to_array(), hi.to_array()],
            total_volume: volumes.iter().sum(),
            min_tet_volume: volumes.iter().copied().fold(f64::INFINITY, f64::min),
            default_field: mesh.default_field().map(|f| f.name.clone()),
            fields,
            cell_types: mesh.report.cell_types.clone(),
            report: mesh.report.clone(),
            topology: TopologyInfo {
                faces: topology.face_count(),
                interior_faces: topology.interior_face_count(),
                exterior_faces: topology.exterior_faces.len(),
                non_manifold_faces: topology.non_manifold_faces.len(),
                boundary_euler_characteristic: topology.boundary_euler_characteristic(),
                boundary_components: topology.boundary.components,
                boundary_genus: topology.boundary.genus(),
                boundary_non_manifold_edges: topology.boundary.non_manifold_edges,
                folded_face_pairs: topology.same_side_pairs,
            },
            gpu_memory_estimate: GpuMemoryEstimate {
                bytes_per_point: GPU_BYTES_PER_POINT,
                bytes_per_tet: GPU_BYTES_PER_TET,
                bytes_per_exterior_face: GPU_BYTES_PER_EXTERIOR_FACE,
                total_bytes: mesh.points.len() as u64 * GPU_BYTES_PER_POINT
                    + mesh.tets.len() as u64 * GPU_BYTES_PER_TET
                    + n_exterior * GPU_BYTES_PER_EXTERIOR_FACE,
                largest_array_bytes: skip_faces
                    .max(mesh.tets.len() as u64 * 16)
                    .max(mesh.points.len() as u64 * GPU_BYTES_PER_POINT),
            },
            seconds,
        }
    }

    /// The human-readable report.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let r = &self.report;
        let _ = writeln!(s, "{}", self.file);
        for note in &r.notes {
            let _ = writeln!(s, "  note: {note}");
        }
        let _ = writeln!(s, "points      {}", self.points);
        let _ = writeln!(s, "tets        {}", self.tets);
        let [lo, hi] = self.bounds;
        let _ = writeln!(
            s,
            "bounds      x [{}, {}]  y [{}, {}]  z [{}, {}]",
            lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]
        );
        let _ = writeln!(
            s,
            "volume      {} (smallest tet {})",
            number(self.total_volume),
            number(self.min_tet_volume)
        );
        let _ = writeln!(s, "cell types");
        for (name, c) in &self.cell_types {
            let _ = writeln!(
                s,
                "  {:<34} {:>10} cells  {:<20} -> {} tets",
                name, c.cells, c.action, c.tets
            );
        }
        let _ = writeln!(s, "fields");
        if self.fields.is_empty() {
            let _ = writeln!(s, "  (none)");
        }
        for f in &self.fields {
            let default = if Some(&f.name) == self.default_field.as_ref() {
                "  (default)"
            } else {
                ""
            };
            let origin = match (f.source, &f.kind) {
                (FieldSource::Point, FieldKind::Scalar) => "point data".to_string(),
                (FieldSource::CellAveraged, FieldKind::Scalar) => {
                    "cell data averaged to points".to_string()
                }
                (src, FieldKind::Magnitude { components }) => {
                    format!("magnitude of {components}-component {}", source_word(src))
                }
                (src, FieldKind::Component { index }) => {
                    format!("component {index} of {}", source_word(src))
                }
            };
            let non_finite = if f.non_finite > 0 {
                format!("  {} non-finite values", f.non_finite)
            } else {
                String::new()
            };
            let _ = writeln!(
                s,
                "  {:<24} [{}, {}]  {origin}{default}{non_finite}",
                f.name,
                number(f.min),
                number(f.max)
            );
        }
        let t = &self.topology;
        let _ = writeln!(s, "topology");
        let _ = writeln!(
            s,
            "  faces {} (interior {}, exterior {})",
            t.faces, t.interior_faces, t.exterior_faces
        );
        let genus = t
            .boundary_genus
            .map_or("not a closed manifold".to_string(), |g| {
                format!("genus {g}")
            });
        let _ = writeln!(
            s,
            "  boundary: {} component(s), Euler characteristic {}, {genus}",
            t.boundary_components, t.boundary_euler_characteristic
        );
        let _ = writeln!(s, "checks");
        let _ = writeln!(s, "  inverted tets re-oriented   {}", r.inverted_reoriented);
        let _ = writeln!(
            s,
            "  zero-volume tets (kept)     {}{}",
            r.zero_volume_tets,
            examples(&r.zero_volume_examples)
        );
        let _ = writeln!(s, "  non-manifold faces          {}", t.non_manifold_faces);
        let _ = writeln!(
            s,
            "  non-manifold boundary edges {}",
            t.boundary_non_manifold_edges
        );
        let _ = writeln!(s, "  folded interior faces       {}", t.folded_face_pairs);
        let _ = writeln!(s, "  duplicate points            {}", r.duplicate_points);
        let _ = writeln!(s, "  unused points               {}", r.unused_points);
        let _ = writeln!(
            s,
            "  lower-dimensional skipped   {}",
            r.skipped_lower_dimensional
        );
        let _ = writeln!(s, "  higher-order linearised     {}", r.linearised_cells);
        let _ = writeln!(s, "  collapsed tets dropped      {}", r.collapsed_dropped);
        let _ = writeln!(s, "  ghost cells dropped         {}", r.ghost_cells_dropped);
        let _ = writeln!(s, "  points welded (pvtu)        {}", r.welded_points);
        let g = &self.gpu_memory_estimate;
        let _ = writeln!(
            s,
            "GPU memory  ~{} ({} B/point, {} B/tet, {} B/exterior face; largest array {})",
            mib(g.total_bytes),
            g.bytes_per_point,
            g.bytes_per_tet,
            g.bytes_per_exterior_face,
            mib(g.largest_array_bytes)
        );
        let _ = writeln!(
            s,
            "time        read+build {:.3} s, topology {:.3} s",
            self.seconds.read_and_build, self.seconds.topology
        );
        s
    }
}

/// Six significant digits, in scientific notation only where plain would mislead.
fn number(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else if (1e-3..1e6).contains(&x.abs()) {
        let digits = (5 - x.abs().log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.5e}")
    }
}

fn source_word(src: FieldSource) -> &'static str {
    match src {
        FieldSource::Point => "point data",
        FieldSource::CellAveraged => "cell data averaged to points",
    }
}

fn examples(ids: &[u32]) -> String {
    if ids.is_empty() {
        return String::new();
    }
    let list: Vec<String> = ids.iter().map(|i| i.to_string()).collect();
    format!(" (e.g. tets {})", list.join(", "))
}

fn mib(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / (1024.0 * 1024.0))
}
