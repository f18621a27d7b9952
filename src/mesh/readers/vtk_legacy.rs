//! Reader of legacy VTK files (`.vtk`): ASCII or BINARY (big-endian), DATASET
//! UNSTRUCTURED_GRID, file versions 2.x to 5.x (5.x: CELLS as OFFSETS + CONNECTIVITY).
//!
//! vtkio parses the values. Before it runs, [`scan`] walks every section header and
//! skips every payload, so that counts are checked against the bytes really there
//! (vtkio would try to allocate for them) and every error names its line or byte. The
//! scan also fills vtkio 0.7.0-rc2's gaps by rewriting a copy of the file where needed:
//! type names it does not know (`vtktypeint64` and kin, as meshio writes them) become
//! names it knows, payloads whose width then differs (`unsigned_short`, 32-bit OFFSETS)
//! are re-encoded, and sections it cannot parse (METADATA, dataset-level FIELD,
//! NULL_ARRAY, GLOBAL_IDS, ...) are left out. Cell types come from the scan, so codes
//! vtkio lacks (0, 15, 16, 37) are read too.

mod payload;
mod scan;

use super::vtk_model::{arrays_from_attributes, cells_from_vertex_numbers, points_from_buffer};
use crate::mesh::error::ErrAt;
use crate::mesh::{LoadError, RawMesh};
use std::borrow::Cow;
use std::path::Path;
use vtkio::model::{Attributes, DataSet, Piece};

/// Reads a legacy `.vtk` file.
pub fn read(path: &Path, bytes: &[u8]) -> Result<RawMesh, LoadError> {
    let err = ErrAt(path);
    let layout = scan::scan(err, bytes)?;
    let fixed = apply(bytes, &layout.edits);
    let vtk = match std::panic::catch_unwind(|| vtkio::Vtk::parse_legacy_be(&fixed[..])) {
        Ok(Ok(vtk)) => vtk,
        Ok(Err(e)) => {
            return Err(err.at(
                "vtkio legacy parser",
                format!("vtkio could not parse the file: {e}"),
            ))
        }
        // Last guard only: the scan is meant to keep vtkio from ever panicking.
        Err(_) => {
            return Err(err.at(
                "vtkio legacy parser",
                "vtkio failed on this file (it panicked); the file passed tetcast's checks, \
                 so please report it",
            ))
        }
    };
    let piece = match vtk.data {
        DataSet::UnstructuredGrid { mut pieces, .. } if pieces.len() == 1 => pieces.remove(0),
        _ => {
            return Err(err.at(
                "vtkio legacy parser",
                "vtkio did not return one unstructured grid piece",
            ))
        }
    };
    let Piece::Inline(piece) = piece else {
        return Err(err.at("vtkio legacy parser", "vtkio returned a non-inline piece"));
    };
    let piece = *piece;
    let Attributes { point, cell } = piece.data;
    for (what, got, want) in [
        ("POINT_DATA", point.len(), layout.point_attributes),
        ("CELL_DATA", cell.len(), layout.cell_attributes),
    ] {
        if got != want {
            return Err(err.at(
                what,
                format!("vtkio read {got} of its {want} attribute sections"),
            ));
        }
    }
    let mut raw = RawMesh {
        points: points_from_buffer(err, "POINTS", piece.points, layout.n_points)?,
        cells: cells_from_vertex_numbers(err, "CELLS", layout.cell_types, piece.cells.cell_verts)?,
        notes: layout.notes,
        ..RawMesh::default()
    };
    raw.point_arrays = arrays_from_attributes(point, layout.n_points, "point", &mut raw.notes);
    raw.cell_arrays = arrays_from_attributes(cell, raw.cells.len(), "cell", &mut raw.notes);
    Ok(raw)
}

/// A change to a copy of the file: bytes `start..end` become `with`. Edits are sorted and
/// never overlap.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Edit {
    pub start: usize,
    pub end: usize,
    pub with: Cow<'static, [u8]>,
}

/// The file with its edits applied (the file itself when there are none).
fn apply<'a>(bytes: &'a [u8], edits: &[Edit]) -> Cow<'a, [u8]> {
    if edits.is_empty() {
        return Cow::Borrowed(bytes);
    }
    let mut out = Vec::with_capacity(bytes.len() + 64);
    let mut at = 0;
    for e in edits {
        out.extend_from_slice(&bytes[at..e.start]);
        out.extend_from_slice(&e.with);
        at = e.end;
    }
    out.extend_from_slice(&bytes[at..]);
    Cow::Owned(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TET: &str = "# vtk DataFile Version 3.0\ntet\nASCII\nDATASET UNSTRUCTURED_GRID\n\
        POINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n";

    fn read_str(s: &str) -> Result<RawMesh, LoadError> {
        read(Path::new("t.vtk"), s.as_bytes())
    }

    #[test]
    fn reads_a_tet_and_its_data() {
        let s = format!(
            "{TET}POINT_DATA 4\nSCALARS s vtktypeuint16 1\nLOOKUP_TABLE default\n\
             1 2 3 65535\nFIELD f 2\nNULL_ARRAY\nid 1 4 vtktypeint64\n4 5 6 7\n\
             CELL_DATA 1\nGLOBAL_IDS g int\n9\n"
        );
        let m = read_str(&s).unwrap();
        assert_eq!(m.cells.cell(0), [0, 1, 2, 3]);
        assert_eq!(m.point_arrays[0].values, [1., 2., 3., 65535.]);
        assert_eq!(m.point_arrays[1].name, "id");
        assert!(m.cell_arrays.is_empty());
    }

    #[test]
    fn binary_32_bit_offsets_and_unsigned_short_are_widened() {
        let mut b = b"# vtk DataFile Version 5.1\nt\nBINARY\nDATASET UNSTRUCTURED_GRID\n\
            POINTS 4 float\n"
            .to_vec();
        for x in [0f32, 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1.] {
            b.extend(x.to_be_bytes());
        }
        b.extend(b"\nCELLS 2 4\nOFFSETS vtktypeint32\n");
        for x in [0i32, 4] {
            b.extend(x.to_be_bytes());
        }
        b.extend(b"\nCONNECTIVITY vtktypeint32\n");
        for x in [0i32, 1, 2, 3] {
            b.extend(x.to_be_bytes());
        }
        b.extend(b"\nCELL_TYPES 1\n");
        b.extend(16i32.to_be_bytes()); // hexagonal prism: vtkio lacks it
        b.extend(b"\nPOINT_DATA 4\nSCALARS s unsigned_short\nLOOKUP_TABLE default\n");
        for x in [1u16, 2, 40000, 65535] {
            b.extend(x.to_be_bytes());
        }
        b.push(b'\n');
        let m = read(Path::new("t.vtk"), &b).unwrap();
        assert_eq!(m.cells.cell(0), [0, 1, 2, 3]);
        assert_eq!(m.cells.types, [16]);
        assert_eq!(m.point_arrays[0].values, [1., 2., 40000., 65535.]);
        let notes = m.notes.join("; ");
        assert!(notes.contains("payloads re-encoded"), "{notes}");
    }

    #[test]
    fn unknown_to_vtkio_cell_types_are_kept() {
        let s = TET.replace("CELL_TYPES 1\n10\n", "CELL_TYPES 1\n15\n");
        assert_eq!(read_str(&s).unwrap().cells.types, [15]);
    }

    #[test]
    fn errors_name_the_line() {
        let e = read_str(&TET.replace("1 0 0 0 1", "1 0 x 0 1")).unwrap_err();
        assert_eq!(e.place, "POINTS data, line 6");
        assert!(e.problem.contains("\"x\""), "{e}");
        let e = read_str(&TET.replace("POINTS 4", "POINTS 5")).unwrap_err();
        assert!(e.problem.contains("before \"CELLS\""), "{e}");
        let e = read_str(&TET.replace("CELL_TYPES 1\n10\n", "")).unwrap_err();
        assert!(e.problem.contains("no CELL_TYPES"), "{e}");
        let e =
            read_str(&TET.replace("DATASET UNSTRUCTURED_GRID", "DATASET POLYDATA")).unwrap_err();
        assert!(e.problem.contains("POLYDATA"), "{e}");
        let e = read_str(&TET.replace("float", "flot")).unwrap_err();
        assert!(e.problem.contains("unknown data type \"flot\""), "{e}");
    }
}
