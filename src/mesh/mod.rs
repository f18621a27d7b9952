//! The tetrahedral mesh model: points, positively oriented tets, named scalar fields, and
//! the report of what loading did to the file's cells.
//!
//! Conventions, fixed here for the whole project:
//! - Coordinates are f64 world units as the file gives them.
//! - A tet `[a, b, c, d]` is *positively oriented* when `det[b − a, c − a, d − a] > 0`
//!   (so, seen from `d`, the face `a, b, c` runs counter-clockwise). Every tet of a
//!   [`TetMesh`] is positively oriented unless it has zero volume.
//! - Local face `i` of a tet is the face opposite its vertex `i` (see `topology`).
//! - Scalar fields live on points and are linear inside each tet (barycentric).

pub mod build;
pub mod cell_split;
pub mod error;
pub mod generate;
pub mod pvtu_writer;
pub mod raw;
pub mod readers;
pub mod refine;
pub mod vtu_writer;

pub use build::{build_tet_mesh, build_tet_mesh_cells};
pub use error::LoadError;
pub use raw::{RawArray, RawCells, RawMesh};
pub use readers::{load_mesh, load_mesh_reporting, LoadStage};

use glam::DVec3;
use std::collections::BTreeMap;

/// Where a field's point values came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldSource {
    /// Point data, used as is.
    Point,
    /// Cell data averaged to the points, weighted by the volume of the incident tets.
    CellAveraged,
}

/// How a field derives from its array.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldKind {
    /// A one-component array.
    Scalar,
    /// The Euclidean norm of an n-component array (ParaView's default for vectors).
    Magnitude { components: usize },
    /// One component of an n-component array.
    Component { index: usize },
}

/// A scalar field: one f64 per mesh point.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub values: Vec<f64>,
    pub source: FieldSource,
    pub kind: FieldKind,
    /// Name of the array in the file it came from.
    pub array: String,
}

/// How many cells of one file cell type were met and what they became.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct CellTypeCount {
    pub cells: usize,
    /// Tets produced from these cells (0 for skipped types).
    pub tets: usize,
    /// `"kept"`, `"split"`, `"linearised"`, `"linearised and split"` or `"skipped"`.
    pub action: String,
}

/// What loading found and did; `tetcast info` prints it.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct MeshReport {
    /// Keyed by the cell type's name.
    pub cell_types: BTreeMap<String, CellTypeCount>,
    /// Lower-dimensional cells (vertices, lines, faces) skipped.
    pub skipped_lower_dimensional: usize,
    /// Higher-order cells reduced to their corner nodes.
    pub linearised_cells: usize,
    /// Tets the file gave with negative orientation, re-oriented.
    pub inverted_reoriented: usize,
    /// Tets from a split collapsed cell that repeated a point, dropped.
    pub collapsed_dropped: usize,
    /// Cells dropped because `vtkGhostType` marks them duplicate or hidden.
    pub ghost_cells_dropped: usize,
    /// Points welded where `.pvtu` pieces meet.
    pub welded_points: usize,
    /// Points no tet uses.
    pub unused_points: usize,
    /// Zero-volume tets (kept: connectivity needs them), and the first few indices.
    pub zero_volume_tets: usize,
    pub zero_volume_examples: Vec<u32>,
    /// Points at the same coordinates as an earlier point (reported, not welded), and the
    /// number of distinct positions that repeat.
    pub duplicate_points: usize,
    /// Facts from the reader and from `build` (format variant, cell data averaged, ...).
    pub notes: Vec<String>,
}

/// A tetrahedral mesh ready for topology and rendering.
#[derive(Debug, Clone, PartialEq)]
pub struct TetMesh {
    pub points: Vec<DVec3>,
    pub tets: Vec<[u32; 4]>,
    pub fields: Vec<Field>,
    pub report: MeshReport,
}

impl TetMesh {
    /// The default field: the first point field, else the first cell-derived one.
    pub fn default_field(&self) -> Option<&Field> {
        self.fields
            .iter()
            .find(|f| f.source == FieldSource::Point)
            .or_else(|| self.fields.first())
    }

    pub fn field(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// Axis-aligned bounds `(min, max)` of the points that tets use.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for t in &self.tets {
            for &v in t {
                let p = self.points[v as usize];
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        (lo, hi)
    }

    /// Signed volume of tet `t` (positive for a positively oriented tet).
    pub fn tet_volume(&self, t: usize) -> f64 {
        signed_volume(self.tet_points(t))
    }

    pub fn tet_points(&self, t: usize) -> [DVec3; 4] {
        self.tets[t].map(|v| self.points[v as usize])
    }

    /// `(min, max)` of a field over the points that tets use, NaN values ignored.
    pub fn field_range(&self, field: &Field) -> (f64, f64) {
        let mut used = vec![false; self.points.len()];
        for t in &self.tets {
            for &v in t {
                used[v as usize] = true;
            }
        }
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for (value, _) in field.values.iter().zip(&used).filter(|(_, &u)| u) {
            if value.is_finite() {
                lo = lo.min(*value);
                hi = hi.max(*value);
            }
        }
        (lo, hi)
    }
}

/// Signed volume of a tet: det[b − a, c − a, d − a] / 6.
pub fn signed_volume([a, b, c, d]: [DVec3; 4]) -> f64 {
    (b - a).dot((c - a).cross(d - a)) / 6.0
}
