//! Writes meshes as VTK XML unstructured grids (`.vtu`, base64 binary, via vtkio): any
//! [`RawMesh`] (hexahedra and all), or a [`TetMesh`] with its fields as point data.

use super::raw::{vtk_cell, RawArray, RawCells, RawMesh};
use super::TetMesh;
use std::path::{Path, PathBuf};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataArray, DataSet, UnstructuredGridPiece,
    Version, VertexNumbers,
};

/// Why a mesh could not be written.
#[derive(Debug, thiserror::Error)]
pub enum VtuWriteError {
    #[error("{}: the file name must end in .vtu", path.display())]
    NotVtu { path: PathBuf },
    #[error("{}: the file name must end in .pvtu", path.display())]
    NotPvtu { path: PathBuf },
    #[error("{}: writing failed: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: cell {cell} has VTK cell type {code}, which vtkio cannot write", path.display())]
    UnsupportedCellType {
        path: PathBuf,
        cell: usize,
        code: u8,
    },
    #[error("{}: {what} has {found} values, expected {expected}", path.display())]
    BadLength {
        path: PathBuf,
        what: String,
        found: usize,
        expected: usize,
    },
    #[error("{}: writing failed: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: vtkio::Error,
    },
}

/// Writes `raw` to `path` (which must end in `.vtu`): points as Float64, cells with their
/// VTK types, point and cell arrays as Float64 with their component counts.
pub fn write_vtu(path: &Path, raw: &RawMesh) -> Result<(), VtuWriteError> {
    if path.extension().and_then(|e| e.to_str()) != Some("vtu") {
        return Err(VtuWriteError::NotVtu {
            path: path.to_path_buf(),
        });
    }
    let types = raw
        .cells
        .types
        .iter()
        .enumerate()
        .map(|(cell, &code)| {
            cell_type(code).ok_or_else(|| VtuWriteError::UnsupportedCellType {
                path: path.to_path_buf(),
                cell,
                code,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let n_cells = raw.cells.len();
    let offsets_ok = if n_cells == 0 {
        raw.cells.offsets.len() <= 1
    } else {
        raw.cells.offsets.len() == n_cells + 1
            && raw.cells.offsets.last() == Some(&raw.cells.connectivity.len())
    };
    if !offsets_ok {
        return Err(VtuWriteError::BadLength {
            path: path.to_path_buf(),
            what: "cell offsets".into(),
            found: raw.cells.offsets.len(),
            expected: n_cells + 1,
        });
    }
    let n_points = raw.points.len();
    if let Some(&v) = raw
        .cells
        .connectivity
        .iter()
        .find(|&&v| v >= n_points as u64)
    {
        return Err(VtuWriteError::BadLength {
            path: path.to_path_buf(),
            what: format!("the point list (cells use point {v})"),
            found: n_points,
            expected: v as usize + 1,
        });
    }
    let arrays = |list: &[RawArray], tuples: usize, kind: &str| {
        list.iter()
            .map(|a| {
                if a.values.len() != tuples * a.components {
                    return Err(VtuWriteError::BadLength {
                        path: path.to_path_buf(),
                        what: format!("{kind} array \"{}\"", a.name),
                        found: a.values.len(),
                        expected: tuples * a.components,
                    });
                }
                Ok(Attribute::DataArray(
                    DataArray::scalars(a.name.clone(), a.components as u32)
                        .with_data(a.values.clone()),
                ))
            })
            .collect::<Result<Vec<_>, _>>()
    };
    let data = Attributes {
        point: arrays(&raw.point_arrays, n_points, "point")?,
        cell: arrays(&raw.cell_arrays, n_cells, "cell")?,
    };
    let piece = UnstructuredGridPiece {
        points: raw
            .points
            .iter()
            .flatten()
            .copied()
            .collect::<Vec<f64>>()
            .into(),
        cells: Cells {
            cell_verts: VertexNumbers::XML {
                connectivity: raw.cells.connectivity.clone(),
                // VTK XML lists each cell's end, without the leading 0.
                offsets: raw
                    .cells
                    .offsets
                    .iter()
                    .skip(1)
                    .map(|&o| o as u64)
                    .collect(),
            },
            types,
        },
        data,
    };
    let vtk = vtkio::Vtk {
        version: Version::new_xml(1, 0),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(piece),
    };
    vtk.export(path).map_err(|source| VtuWriteError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes a tet mesh: its tets as VTK_TETRA and every field as a Float64 point array.
pub fn write_tet_mesh_vtu(path: &Path, mesh: &TetMesh) -> Result<(), VtuWriteError> {
    write_vtu(path, &tet_mesh_to_raw(mesh))
}

/// A tet mesh as a raw mesh of tets with its fields as one-component point arrays.
pub fn tet_mesh_to_raw(mesh: &TetMesh) -> RawMesh {
    let mut cells = RawCells {
        types: vec![vtk_cell::TETRA; mesh.tets.len()],
        offsets: (0..=mesh.tets.len()).map(|t| 4 * t).collect(),
        connectivity: Vec::with_capacity(4 * mesh.tets.len()),
    };
    cells
        .connectivity
        .extend(mesh.tets.iter().flatten().map(|&v| v as u64));
    RawMesh {
        points: mesh.points.iter().map(|p| p.to_array()).collect(),
        cells,
        point_arrays: mesh
            .fields
            .iter()
            .map(|f| RawArray::new(f.name.clone(), 1, f.values.clone()))
            .collect(),
        cell_arrays: Vec::new(),
        welded_points: 0,
        ghost_cells_dropped: 0,
        notes: Vec::new(),
    }
}

/// vtkio's cell type for a VTK code, where vtkio has one.
fn cell_type(code: u8) -> Option<CellType> {
    use CellType::*;
    Some(match code {
        1 => Vertex,
        2 => PolyVertex,
        3 => Line,
        4 => PolyLine,
        5 => Triangle,
        6 => TriangleStrip,
        7 => Polygon,
        8 => Pixel,
        9 => Quad,
        10 => Tetra,
        11 => Voxel,
        12 => Hexahedron,
        13 => Wedge,
        14 => Pyramid,
        21 => QuadraticEdge,
        22 => QuadraticTriangle,
        23 => QuadraticQuad,
        24 => QuadraticTetra,
        25 => QuadraticHexahedron,
        26 => QuadraticWedge,
        27 => QuadraticPyramid,
        28 => BiquadraticQuad,
        29 => TriquadraticHexahedron,
        30 => QuadraticLinearQuad,
        31 => QuadraticLinearWedge,
        32 => BiquadraticQuadraticWedge,
        33 => BiquadraticQuadraticHexahedron,
        34 => BiquadraticTriangle,
        35 => CubicLine,
        41 => ConvexPointSet,
        42 => Polyhedron,
        51 => ParametricCurve,
        52 => ParametricSurface,
        53 => ParametricTriSurface,
        54 => ParametricQuadSurface,
        55 => ParametricTetraRegion,
        56 => ParametricHexRegion,
        60 => HigherOrderEdge,
        61 => HigherOrderTriangle,
        62 => HigherOrderQuad,
        63 => HigherOrderPolygon,
        64 => HigherOrderTetrahedron,
        65 => HigherOrderWedge,
        66 => HigherOrderPyramid,
        67 => HigherOrderHexahedron,
        68 => LagrangeCurve,
        69 => LagrangeTriangle,
        70 => LagrangeQuadrilateral,
        71 => LagrangeTetrahedron,
        72 => LagrangeHexahedron,
        73 => LagrangeWedge,
        74 => LagrangePyramid,
        75 => BezierCurve,
        76 => BezierTriangle,
        77 => BezierQuadrilateral,
        78 => BezierTetrahedron,
        79 => BezierHexahedron,
        80 => BezierWedge,
        81 => BezierPyramid,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{generate, generate_raw, GridParams, MeshKind};
    use vtkio::model::IOBuffer;

    fn temp_path(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("tetcast-{}-{name}", std::process::id()))
    }

    /// Reads a file back with vtkio itself (not with tetcast's readers).
    fn read_back(path: &Path) -> UnstructuredGridPiece {
        let vtk = vtkio::Vtk::import(path).unwrap();
        match vtk.data {
            DataSet::UnstructuredGrid { pieces, .. } => pieces
                .into_iter()
                .next()
                .unwrap()
                .into_loaded_piece_data(None)
                .unwrap(),
            other => panic!("not an unstructured grid: {other:?}"),
        }
    }

    #[test]
    fn hexgrid_round_trips_through_vtkio() {
        let raw = generate_raw(&GridParams::new(MeshKind::HexGrid, [2, 1, 1])).unwrap();
        let path = temp_path("hexgrid.vtu");
        write_vtu(&path, &raw).unwrap();
        let piece = read_back(&path);
        std::fs::remove_file(&path).ok();
        assert_eq!(piece.num_points(), 12);
        assert_eq!(piece.cells.types, vec![CellType::Hexahedron; 2]);
        let (connectivity, offsets) = piece.cells.cell_verts.into_xml();
        assert_eq!(connectivity, raw.cells.connectivity);
        assert_eq!(offsets, vec![8, 16]);
        let names: Vec<&str> = piece.data.point.iter().map(|a| a.name()).collect();
        assert_eq!(names, ["radial", "linear"]);
        match &piece.data.point[1] {
            Attribute::DataArray(DataArray {
                data: IOBuffer::F64(v),
                ..
            }) => assert_eq!(v, &raw.point_arrays[1].values),
            other => panic!("linear is not Float64: {other:?}"),
        }
    }

    #[test]
    fn tet_mesh_is_written_as_tetra() {
        let mesh = generate(&GridParams::new(MeshKind::Kuhn, [1, 1, 2])).unwrap();
        let path = temp_path("kuhn.vtu");
        write_tet_mesh_vtu(&path, &mesh).unwrap();
        let piece = read_back(&path);
        std::fs::remove_file(&path).ok();
        assert_eq!(piece.cells.types, vec![CellType::Tetra; 12]);
        match piece.points {
            IOBuffer::F64(p) => assert_eq!(p.len(), 3 * mesh.points.len()),
            other => panic!("points are not Float64: {other:?}"),
        }
    }

    #[test]
    fn wrong_extension_and_unknown_cell_type_are_errors() {
        let raw = generate_raw(&GridParams::new(MeshKind::Kuhn, [1, 1, 1])).unwrap();
        let e = write_vtu(Path::new("mesh.vtk"), &raw).unwrap_err();
        assert!(matches!(e, VtuWriteError::NotVtu { .. }), "{e}");
        let mut bad = raw.clone();
        bad.cells.types[3] = 200;
        let e = write_vtu(&temp_path("bad.vtu"), &bad).unwrap_err();
        assert!(e.to_string().contains("cell 3"), "{e}");
        let e = write_vtu(Path::new("/nonexistent-dir/x.vtu"), &raw).unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent-dir/x.vtu"), "{e}");
    }
}
