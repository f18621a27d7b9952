//! The file-format-neutral mesh that every reader produces: points, cells with VTK cell
//! type codes, and named point / cell arrays. `build` turns it into a [`TetMesh`].
//!
//! [`TetMesh`]: super::TetMesh

/// One named data array as read from a file, `components` values per tuple, stored
/// tuple-major (`values[i * components + c]`), converted to f64.
#[derive(Debug, Clone, PartialEq)]
pub struct RawArray {
    pub name: String,
    pub components: usize,
    pub values: Vec<f64>,
}

impl RawArray {
    pub fn new(name: impl Into<String>, components: usize, values: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            components: components.max(1),
            values,
        }
    }

    pub fn tuples(&self) -> usize {
        self.values.len() / self.components
    }
}

/// Cells in the VTK XML layout: cell `i` uses `connectivity[offsets[i]..offsets[i + 1]]`
/// (so `offsets` has one more entry than there are cells and starts with 0), and has the
/// VTK cell type code `types[i]` (see [`vtk_cell`]). Gmsh types are mapped to VTK codes by
/// its reader, with the node order translated to VTK's.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RawCells {
    pub types: Vec<u8>,
    pub offsets: Vec<usize>,
    pub connectivity: Vec<u64>,
}

impl RawCells {
    pub fn len(&self) -> usize {
        self.types.len()
    }

    pub fn is_empty(&self) -> bool {
        self.types.is_empty()
    }

    pub fn cell(&self, i: usize) -> &[u64] {
        &self.connectivity[self.offsets[i]..self.offsets[i + 1]]
    }

    pub fn push(&mut self, vtk_type: u8, nodes: &[u64]) {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        self.types.push(vtk_type);
        self.connectivity.extend_from_slice(nodes);
        self.offsets.push(self.connectivity.len());
    }
}

/// What a reader hands to `build`: points in f64, cells, and data arrays in file order.
/// Ghost cells (`vtkGhostType`) are still present; `build` drops them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RawMesh {
    pub points: Vec<[f64; 3]>,
    pub cells: RawCells,
    pub point_arrays: Vec<RawArray>,
    pub cell_arrays: Vec<RawArray>,
    /// Facts about the file worth showing in `info` (format variant, encoding, ...).
    pub notes: Vec<String>,
    /// Points welded where `.pvtu` pieces meet (copied into the report).
    pub welded_points: usize,
    /// Ghost cells a reader already dropped (`.pvtu` drops them per piece before merging).
    pub ghost_cells_dropped: usize,
}

/// VTK cell type codes (vtkCellType.h) and what tetcast does with each.
pub mod vtk_cell {
    pub const EMPTY: u8 = 0;
    pub const TETRA: u8 = 10;
    pub const VOXEL: u8 = 11;
    pub const HEXAHEDRON: u8 = 12;
    pub const WEDGE: u8 = 13;
    pub const PYRAMID: u8 = 14;
    pub const PENTAGONAL_PRISM: u8 = 15;
    pub const HEXAGONAL_PRISM: u8 = 16;
    pub const QUADRATIC_TETRA: u8 = 24;
    pub const QUADRATIC_HEXAHEDRON: u8 = 25;
    pub const QUADRATIC_WEDGE: u8 = 26;
    pub const QUADRATIC_PYRAMID: u8 = 27;
    pub const TRIQUADRATIC_HEXAHEDRON: u8 = 29;
    pub const QUADRATIC_LINEAR_WEDGE: u8 = 31;
    pub const BIQUADRATIC_QUADRATIC_WEDGE: u8 = 32;
    pub const BIQUADRATIC_QUADRATIC_HEXAHEDRON: u8 = 33;
    pub const TRIQUADRATIC_PYRAMID: u8 = 37;
    pub const LAGRANGE_TETRAHEDRON: u8 = 71;
    pub const LAGRANGE_HEXAHEDRON: u8 = 72;
    pub const LAGRANGE_WEDGE: u8 = 73;
    pub const LAGRANGE_PYRAMID: u8 = 74;
    pub const BEZIER_TETRAHEDRON: u8 = 78;
    pub const BEZIER_HEXAHEDRON: u8 = 79;
    pub const BEZIER_WEDGE: u8 = 80;
    pub const BEZIER_PYRAMID: u8 = 81;

    /// The linear volume cell a cell type reduces to, or why it cannot be used.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Class {
        /// A 3D cell: its first `corners` nodes are the corners of the linear cell `linear`
        /// (VTK orders corner nodes first for every higher-order type). `higher_order`:
        /// the remaining nodes are dropped (the cell is linearised).
        Volume {
            linear: u8,
            corners: usize,
            higher_order: bool,
        },
        /// Vertex, line, triangle, quad and their higher-order kin: skipped and counted.
        LowerDimensional,
        /// A 3D cell tetcast does not split (polyhedron, convex point set).
        Unsupported,
        /// Not a VTK cell type.
        Unknown,
    }

    pub fn classify(code: u8) -> Class {
        let v = |linear, corners, higher_order| Class::Volume {
            linear,
            corners,
            higher_order,
        };
        match code {
            TETRA => v(TETRA, 4, false),
            VOXEL => v(VOXEL, 8, false),
            HEXAHEDRON => v(HEXAHEDRON, 8, false),
            WEDGE => v(WEDGE, 6, false),
            PYRAMID => v(PYRAMID, 5, false),
            PENTAGONAL_PRISM => v(PENTAGONAL_PRISM, 10, false),
            HEXAGONAL_PRISM => v(HEXAGONAL_PRISM, 12, false),
            QUADRATIC_TETRA | LAGRANGE_TETRAHEDRON | BEZIER_TETRAHEDRON => v(TETRA, 4, true),
            QUADRATIC_HEXAHEDRON
            | TRIQUADRATIC_HEXAHEDRON
            | BIQUADRATIC_QUADRATIC_HEXAHEDRON
            | LAGRANGE_HEXAHEDRON
            | BEZIER_HEXAHEDRON => v(HEXAHEDRON, 8, true),
            QUADRATIC_WEDGE
            | QUADRATIC_LINEAR_WEDGE
            | BIQUADRATIC_QUADRATIC_WEDGE
            | LAGRANGE_WEDGE
            | BEZIER_WEDGE => v(WEDGE, 6, true),
            QUADRATIC_PYRAMID | TRIQUADRATIC_PYRAMID | LAGRANGE_PYRAMID | BEZIER_PYRAMID => {
                v(PYRAMID, 5, true)
            }
            EMPTY | 1..=9 | 21 | 22 | 23 | 28 | 30 | 34 | 35 | 36 | 68 | 69 | 70 | 75 | 76 | 77 => {
                Class::LowerDimensional
            }
            41 | 42 | 51 => Class::Unsupported,
            _ => Class::Unknown,
        }
    }

    /// A human name for `info` and error messages.
    pub fn name(code: u8) -> &'static str {
        match code {
            EMPTY => "empty cell",
            1 => "vertex",
            2 => "poly-vertex",
            3 => "line",
            4 => "poly-line",
            5 => "triangle",
            6 => "triangle strip",
            7 => "polygon",
            8 => "pixel",
            9 => "quad",
            TETRA => "tetrahedron",
            VOXEL => "voxel",
            HEXAHEDRON => "hexahedron",
            WEDGE => "wedge",
            PYRAMID => "pyramid",
            PENTAGONAL_PRISM => "pentagonal prism",
            HEXAGONAL_PRISM => "hexagonal prism",
            21 => "quadratic edge",
            22 => "quadratic triangle",
            23 => "quadratic quad",
            QUADRATIC_TETRA => "quadratic tetrahedron (tet10)",
            QUADRATIC_HEXAHEDRON => "quadratic hexahedron (hex20)",
            QUADRATIC_WEDGE => "quadratic wedge (wedge15)",
            QUADRATIC_PYRAMID => "quadratic pyramid (pyramid13)",
            28 => "biquadratic quad",
            TRIQUADRATIC_HEXAHEDRON => "triquadratic hexahedron (hex27)",
            30 => "quadratic-linear quad",
            QUADRATIC_LINEAR_WEDGE => "quadratic-linear wedge (wedge12)",
            BIQUADRATIC_QUADRATIC_WEDGE => "biquadratic-quadratic wedge (wedge18)",
            BIQUADRATIC_QUADRATIC_HEXAHEDRON => "biquadratic-quadratic hexahedron (hex24)",
            34 => "biquadratic triangle",
            35 => "cubic line",
            36 => "quadratic polygon",
            TRIQUADRATIC_PYRAMID => "triquadratic pyramid (pyramid19)",
            41 => "convex point set",
            42 => "polyhedron",
            51 => "parametric cell",
            68 => "Lagrange curve",
            69 => "Lagrange triangle",
            70 => "Lagrange quadrilateral",
            LAGRANGE_TETRAHEDRON => "Lagrange tetrahedron",
            LAGRANGE_HEXAHEDRON => "Lagrange hexahedron",
            LAGRANGE_WEDGE => "Lagrange wedge",
            LAGRANGE_PYRAMID => "Lagrange pyramid",
            75 => "Bezier curve",
            76 => "Bezier triangle",
            77 => "Bezier quadrilateral",
            BEZIER_TETRAHEDRON => "Bezier tetrahedron",
            BEZIER_HEXAHEDRON => "Bezier hexahedron",
            BEZIER_WEDGE => "Bezier wedge",
            BEZIER_PYRAMID => "Bezier pyramid",
            _ => "unknown",
        }
    }
}
