//! Writes a mesh as a `.pvtu` of pieces, the way a solver's ranks write theirs: one
//! `.vtu` per piece beside the `.pvtu`, each with its own copies of the points it uses
//! and one layer of ghost cells (the other pieces' cells that share a point with the
//! piece), marked in the cell array `vtkGhostType` as duplicates.

use super::build::{GHOST_ARRAY, GHOST_DUPLICATE_CELL};
use super::raw::{RawArray, RawCells, RawMesh};
use super::vtu_writer::{write_vtu, VtuWriteError};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writes `raw` split by `piece_of_cell` (one piece id per cell, in `0..pieces`) as the
/// `.pvtu` at `path` and its pieces `STEM_K.vtu` beside it; returns the pieces' paths.
/// Point and cell arrays go to every piece (Float64).
pub fn write_pvtu(
    path: &Path,
    raw: &RawMesh,
    piece_of_cell: &[u32],
    pieces: usize,
) -> Result<Vec<PathBuf>, VtuWriteError> {
    if path.extension().and_then(|e| e.to_str()) != Some("pvtu") {
        return Err(VtuWriteError::NotPvtu {
            path: path.to_path_buf(),
        });
    }
    if piece_of_cell.len() != raw.cells.len() {
        return Err(VtuWriteError::BadLength {
            path: path.to_path_buf(),
            what: "the piece ids".into(),
            found: piece_of_cell.len(),
            expected: raw.cells.len(),
        });
    }
    let stem = path
        .file_stem()
        .map_or("piece".into(), |s| s.to_string_lossy().into_owned());
    let dir = path.parent().unwrap_or(Path::new(""));
    // The pieces that use each point: a cell is a ghost of every other piece among its
    // points' users.
    let mut users: Vec<Vec<u32>> = vec![Vec::new(); raw.points.len()];
    for (c, &k) in piece_of_cell.iter().enumerate() {
        for &v in raw.cells.cell(c) {
            let u = &mut users[v as usize];
            if !u.contains(&k) {
                u.push(k);
            }
        }
    }
    let mut written = Vec::with_capacity(pieces);
    for k in 0..pieces as u32 {
        // Own cells and ghosts in the mesh's cell order; points in the mesh's order.
        let ghost_of = |c: usize| {
            piece_of_cell[c] != k
                && raw
                    .cells
                    .cell(c)
                    .iter()
                    .any(|&v| users[v as usize].contains(&k))
        };
        let cells: Vec<(usize, bool)> = (0..raw.cells.len())
            .filter_map(|c| {
                if piece_of_cell[c] == k {
                    Some((c, false))
                } else {
                    ghost_of(c).then_some((c, true))
                }
            })
            .collect();
        let mut local = vec![u64::MAX; raw.points.len()];
        for &(c, _) in &cells {
            for &v in raw.cells.cell(c) {
                local[v as usize] = 0;
            }
        }
        let mut points = Vec::new();
        for (p, l) in local.iter_mut().enumerate() {
            if *l == 0 {
                *l = points.len() as u64;
                points.push(p);
            }
        }
        let mut piece_cells = RawCells::default();
        let mut nodes = Vec::new();
        for &(c, _) in &cells {
            nodes.clear();
            nodes.extend(raw.cells.cell(c).iter().map(|&v| local[v as usize]));
            piece_cells.push(raw.cells.types[c], &nodes);
        }
        let pick = |a: &RawArray, ids: &mut dyn Iterator<Item = usize>| {
            let n = a.components;
            let values = ids.flat_map(|i| a.values[i * n..(i + 1) * n].to_vec());
            RawArray::new(a.name.clone(), n, values.collect())
        };
        let mut cell_arrays: Vec<RawArray> = raw
            .cell_arrays
            .iter()
            .map(|a| pick(a, &mut cells.iter().map(|&(c, _)| c)))
            .collect();
        cell_arrays.push(RawArray::new(
            GHOST_ARRAY,
            1,
            cells
                .iter()
                .map(|&(_, g)| if g { GHOST_DUPLICATE_CELL as f64 } else { 0.0 })
                .collect(),
        ));
        let piece = RawMesh {
            points: points.iter().map(|&p| raw.points[p]).collect(),
            cells: piece_cells,
            point_arrays: raw
                .point_arrays
                .iter()
                .map(|a| pick(a, &mut points.iter().copied()))
                .collect(),
            cell_arrays,
            ..RawMesh::default()
        };
        let piece_path = dir.join(format!("{stem}_{k}.vtu"));
        write_vtu(&piece_path, &piece)?;
        written.push(piece_path);
    }
    let mut xml = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" \
         byte_order=\"LittleEndian\">\n  <PUnstructuredGrid GhostLevel=\"1\">\n    \
         <PPoints><PDataArray type=\"Float64\" NumberOfComponents=\"3\"/></PPoints>\n",
    );
    let declare = |xml: &mut String, tag: &str, arrays: &[RawArray], extra: &[&str]| {
        let _ = writeln!(xml, "    <{tag}>");
        for a in arrays {
            let _ = writeln!(
                xml,
                "      <PDataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{}\"/>",
                xml_escape(&a.name),
                a.components
            );
        }
        for name in extra {
            let _ = writeln!(xml, "      <PDataArray type=\"Float64\" Name=\"{name}\"/>");
        }
        let _ = writeln!(xml, "    </{tag}>");
    };
    declare(&mut xml, "PPointData", &raw.point_arrays, &[]);
    declare(&mut xml, "PCellData", &raw.cell_arrays, &[GHOST_ARRAY]);
    for p in &written {
        let name = p.file_name().expect("a file name").to_string_lossy();
        let _ = writeln!(xml, "    <Piece Source=\"{}\"/>", xml_escape(&name));
    }
    xml.push_str("  </PUnstructuredGrid>\n</VTKFile>\n");
    std::fs::write(path, xml).map_err(|e| VtuWriteError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    Ok(written)
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
