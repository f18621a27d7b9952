//! Reader of parallel VTK XML unstructured grids (`.pvtu`): reads each `<Piece Source>`
//! (a `.vtu` relative to the `.pvtu`'s folder), drops every piece's ghost cells (and the
//! points only they used), then merges the pieces, welding the points of a later piece
//! that are bit-identical to a point of an earlier piece; or reads one piece alone
//! ([`read_piece`], for the rank that renders it). Also home of [`merge`], which the
//! `.vtu` reader uses (without welding) for files of several pieces.

use super::vtu;
use crate::mesh::build::{GHOST_ARRAY, GHOST_DUPLICATE_CELL, GHOST_HIDDEN_CELL};
use crate::mesh::error::ErrAt;
use crate::mesh::{LoadError, RawArray, RawCells, RawMesh};
use quick_xml::events::Event;
use std::collections::HashMap;
use std::path::Path;

/// Reads a `.pvtu` and the pieces it names.
pub fn read(path: &Path, bytes: &[u8]) -> Result<RawMesh, LoadError> {
    read_with_pieces(path, bytes).map(|(raw, _)| raw)
}

/// [`read`], also giving the number of cells each piece kept, in piece order: the merged
/// mesh's cells are piece 0's, then piece 1's, and so on.
pub fn read_with_pieces(path: &Path, bytes: &[u8]) -> Result<(RawMesh, Vec<usize>), LoadError> {
    let err = ErrAt(path);
    let (sources, ghost_level) = parse(err, bytes)?;
    let mut pieces = Vec::with_capacity(sources.len());
    let (mut ghost_cells, mut ghost_points) = (0, 0);
    for source in &sources {
        let (piece, c, p) = read_source(path, source)?;
        ghost_cells += c;
        ghost_points += p;
        pieces.push(piece);
    }
    let cells = pieces.iter().map(|p| p.cells.len()).collect();
    let mut raw = merge(err, pieces, true)?;
    raw.ghost_cells_dropped = ghost_cells;
    let mut notes = vec![format!(
        "PVTU: {} pieces (GhostLevel {ghost_level}); {ghost_cells} ghost cells and \
         {ghost_points} points only they used dropped per piece; {} points welded where \
         pieces meet",
        sources.len(),
        raw.welded_points
    )];
    notes.append(&mut raw.notes);
    raw.notes = notes;
    Ok((raw, cells))
}

/// The number of pieces a `.pvtu` names (its pieces are not read).
pub fn piece_count(path: &Path, bytes: &[u8]) -> Result<usize, LoadError> {
    Ok(parse(ErrAt(path), bytes)?.0.len())
}

/// Piece `k` of a `.pvtu` alone, its ghost cells (and the points only they used)
/// dropped; no other piece is read.
pub fn read_piece(path: &Path, bytes: &[u8], k: usize) -> Result<RawMesh, LoadError> {
    let err = ErrAt(path);
    let (sources, _) = parse(err, bytes)?;
    let Some(source) = sources.get(k) else {
        return Err(err.at(
            "PUnstructuredGrid",
            format!("no piece {k}: the file names {} pieces", sources.len()),
        ));
    };
    let (mut raw, cells, points) = read_source(path, source)?;
    raw.ghost_cells_dropped = cells;
    raw.notes.insert(
        0,
        format!(
            "PVTU: piece {k} of {} (\"{source}\"); {cells} ghost cells and {points} points \
             only they used dropped",
            sources.len()
        ),
    );
    Ok(raw)
}

/// The piece `source` (relative to the `.pvtu` at `path`), ghosts dropped, with the
/// ghost cells and points dropped.
fn read_source(path: &Path, source: &str) -> Result<(RawMesh, usize, usize), LoadError> {
    let dir = path.parent().unwrap_or(Path::new(""));
    let piece_path = dir.join(source);
    let piece_bytes = std::fs::read(&piece_path).map_err(|e| {
        ErrAt(path).at(
            format!("Piece Source=\"{source}\""),
            format!("cannot read {}: {e}", piece_path.display()),
        )
    })?;
    let mut piece = vtu::read(&piece_path, &piece_bytes)?;
    let (c, p) = drop_ghosts(ErrAt(&piece_path), &mut piece)?;
    Ok((piece, c, p))
}

/// The `Source` of every `<Piece>` and the `GhostLevel`.
fn parse(err: ErrAt<'_>, bytes: &[u8]) -> Result<(Vec<String>, String), LoadError> {
    let mut reader = quick_xml::Reader::from_reader(bytes);
    let mut sources = Vec::new();
    let mut ghost_level = "0".to_string();
    let mut seen_root = false;
    let line_of = |pos: u64| {
        let pos = (pos as usize).min(bytes.len());
        bytes[..pos].iter().filter(|&&b| b == b'\n').count() + 1
    };
    loop {
        let event = reader.read_event().map_err(|e| {
            err.at(
                format!("line {}", line_of(reader.error_position())),
                format!("malformed XML: {e}"),
            )
        })?;
        let e = match event {
            Event::Start(e) | Event::Empty(e) => e,
            Event::Eof => break,
            _ => continue,
        };
        let line = line_of(reader.buffer_position());
        let attr = |key: &str| -> Result<Option<String>, LoadError> {
            e.try_get_attribute(key)
                .and_then(|a| {
                    a.map(|a| a.unescape_value().map(|v| v.into_owned()))
                        .transpose()
                })
                .map_err(|x| err.at(format!("line {line}"), format!("malformed XML: {x}")))
        };
        match e.name().as_ref() {
            b"VTKFile" => {
                let ty = attr("type")?.unwrap_or_default();
                if ty != "PUnstructuredGrid" {
                    return Err(err.at(
                        "VTKFile element",
                        format!("type=\"{ty}\": a .pvtu must be a PUnstructuredGrid"),
                    ));
                }
                seen_root = true;
            }
            b"PUnstructuredGrid" => {
                if let Some(g) = attr("GhostLevel")? {
                    ghost_level = g;
                }
            }
            b"Piece" => match attr("Source")? {
                Some(s) if !s.is_empty() => sources.push(s),
                _ => return Err(err.at(format!("line {line}"), "<Piece> without Source")),
            },
            _ => {}
        }
    }
    if !seen_root {
        return Err(err.at(
            "line 1",
            "not a VTK XML file: no <VTKFile type=\"PUnstructuredGrid\"> element",
        ));
    }
    if sources.is_empty() {
        return Err(err.at("PUnstructuredGrid", "the file names no <Piece Source=...>"));
    }
    Ok((sources, ghost_level))
}

/// Drops the cells that `vtkGhostType` marks duplicate or hidden, and the points that only
/// those cells used; removes the ghost arrays. Returns (cells, points) dropped.
fn drop_ghosts(err: ErrAt<'_>, raw: &mut RawMesh) -> Result<(usize, usize), LoadError> {
    raw.point_arrays.retain(|a| a.name != GHOST_ARRAY);
    let Some(at) = raw.cell_arrays.iter().position(|a| a.name == GHOST_ARRAY) else {
        return Ok((0, 0));
    };
    let flags = raw.cell_arrays.remove(at);
    let n_cells = raw.cells.len();
    if flags.values.len() != n_cells {
        return Err(err.at(
            format!("cell data \"{GHOST_ARRAY}\""),
            format!("has {} values for {n_cells} cells", flags.values.len()),
        ));
    }
    let ghost = GHOST_DUPLICATE_CELL | GHOST_HIDDEN_CELL;
    let keep: Vec<bool> = flags
        .values
        .iter()
        .map(|&v| (v as u8) & ghost == 0)
        .collect();
    let dropped = keep.iter().filter(|&&k| !k).count();
    if dropped == 0 {
        return Ok((0, 0));
    }
    let n_points = raw.points.len();
    // 0: unused, 1: used by ghost cells only, 2: used by a kept cell.
    let mut use_of = vec![0u8; n_points];
    for (i, &k) in keep.iter().enumerate() {
        for &v in raw.cells.cell(i) {
            let Some(u) = use_of.get_mut(v as usize) else {
                return Err(err.at(
                    format!("cell {i}"),
                    format!("point index {v} is out of range (the piece has {n_points} points)"),
                ));
            };
            *u = (*u).max(if k { 2 } else { 1 });
        }
    }
    let mut new_index = vec![u64::MAX; n_points];
    let mut next = 0u64;
    for (p, &u) in use_of.iter().enumerate() {
        if u != 1 {
            new_index[p] = next;
            next += 1;
        }
    }
    let mut cells = RawCells::default();
    let mut nodes = Vec::new();
    for (i, &k) in keep.iter().enumerate() {
        if k {
            nodes.clear();
            nodes.extend(raw.cells.cell(i).iter().map(|&v| new_index[v as usize]));
            cells.push(raw.cells.types[i], &nodes);
        }
    }
    raw.cells = cells;
    let kept_point = |p: usize| use_of[p] != 1;
    let ghost_points = n_points - next as usize;
    raw.points = filter(&raw.points, 1, &kept_point);
    for a in &mut raw.point_arrays {
        a.values = filter(&a.values, a.components, &kept_point);
    }
    for a in &mut raw.cell_arrays {
        a.values = filter(&a.values, a.components, &|c| keep[c]);
    }
    Ok((dropped, ghost_points))
}

/// The tuples `i` of `values` (`comps` values each) for which `keep(i)`.
fn filter<T: Copy>(values: &[T], comps: usize, keep: &dyn Fn(usize) -> bool) -> Vec<T> {
    values
        .chunks(comps)
        .enumerate()
        .filter(|(i, _)| keep(*i))
        .flat_map(|(_, c)| c.iter().copied())
        .collect()
}

/// Welding key: the coordinates' bits, −0 taken as +0.
fn key(p: &[f64; 3]) -> [u64; 3] {
    p.map(|x| if x == 0.0 { 0 } else { x.to_bits() })
}

/// Concatenates pieces, offsetting their point indices. With `weld`, a point of a later
/// piece at the same coordinates as a point of an earlier piece becomes that point (points
/// repeated within one piece stay apart). Arrays missing from some piece, or with other
/// component counts there, are dropped (a note says so). Notes of the pieces are kept,
/// each once.
pub(crate) fn merge(
    err: ErrAt<'_>,
    mut pieces: Vec<RawMesh>,
    weld: bool,
) -> Result<RawMesh, LoadError> {
    if pieces.len() == 1 && !weld {
        return Ok(pieces.remove(0));
    }
    let mut out = RawMesh::default();
    let mut notes: Vec<String> = Vec::new();
    let Some(first) = pieces.first() else {
        return Ok(out);
    };
    let common = |arrays: fn(&RawMesh) -> &Vec<RawArray>, notes: &mut Vec<String>| {
        let mut names = Vec::new();
        for a in arrays(first) {
            let everywhere = pieces.iter().all(|p| {
                arrays(p)
                    .iter()
                    .any(|b| b.name == a.name && b.components == a.components)
            });
            if everywhere {
                names.push((a.name.clone(), a.components));
            } else {
                notes.push(format!(
                    "array \"{}\" is not in every piece (or differs): dropped",
                    a.name
                ));
            }
        }
        names
    };
    let point_names = common(|m| &m.point_arrays, &mut notes);
    let cell_names = common(|m| &m.cell_arrays, &mut notes);
    out.point_arrays = point_names
        .iter()
        .map(|(n, c)| RawArray::new(n.clone(), *c, Vec::new()))
        .collect();
    out.cell_arrays = cell_names
        .iter()
        .map(|(n, c)| RawArray::new(n.clone(), *c, Vec::new()))
        .collect();
    let mut seen: HashMap<[u64; 3], u64> = HashMap::new();
    let mut nodes = Vec::new();
    for (k, piece) in pieces.into_iter().enumerate() {
        for n in piece.notes {
            if !notes.contains(&n) {
                notes.push(n);
            }
        }
        let find = |arrays: &[RawArray], name: &str| -> Vec<f64> {
            arrays
                .iter()
                .find(|a| a.name == name)
                .map(|a| a.values.clone())
                .unwrap_or_default()
        };
        let point_values: Vec<Vec<f64>> = point_names
            .iter()
            .map(|(n, _)| find(&piece.point_arrays, n))
            .collect();
        let mut remap = Vec::with_capacity(piece.points.len());
        for (i, p) in piece.points.iter().enumerate() {
            let finite = p.iter().all(|x| x.is_finite());
            if let Some(&g) = seen.get(&key(p)).filter(|_| weld && finite) {
                remap.push(g);
                out.welded_points += 1;
                continue;
            }
            remap.push(out.points.len() as u64);
            out.points.push(*p);
            for (a, values) in out.point_arrays.iter_mut().zip(&point_values) {
                let c = a.components;
                a.values
                    .extend_from_slice(values.get(i * c..(i + 1) * c).unwrap_or(&[]));
            }
        }
        if weld {
            for (p, &g) in piece.points.iter().zip(&remap) {
                if p.iter().all(|x| x.is_finite()) {
                    seen.entry(key(p)).or_insert(g);
                }
            }
        }
        for i in 0..piece.cells.len() {
            nodes.clear();
            for &v in piece.cells.cell(i) {
                let g = remap.get(v as usize).ok_or_else(|| {
                    err.at(
                        format!("piece {k}, cell {i}"),
                        format!(
                            "point index {v} is out of range (the piece has {} points)",
                            piece.points.len()
                        ),
                    )
                })?;
                nodes.push(*g);
            }
            out.cells.push(piece.cells.types[i], &nodes);
        }
        for (a, (name, _)) in out.cell_arrays.iter_mut().zip(&cell_names) {
            a.values.extend(find(&piece.cell_arrays, name));
        }
    }
    out.notes = notes;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::raw::vtk_cell::TETRA;

    fn piece(points: Vec<[f64; 3]>, tets: &[[u64; 4]], ghost: &[f64]) -> RawMesh {
        let mut cells = RawCells::default();
        for t in tets {
            cells.push(TETRA, t);
        }
        let values = points.iter().map(|p| p[0]).collect();
        RawMesh {
            points,
            cells,
            point_arrays: vec![RawArray::new("x", 1, values)],
            cell_arrays: vec![RawArray::new(GHOST_ARRAY, 1, ghost.to_vec())],
            ..RawMesh::default()
        }
    }

    #[test]
    fn ghosts_are_dropped_and_shared_points_welded() {
        let err = ErrAt(Path::new("t.pvtu"));
        let p = |x: f64, y: f64, z: f64| [x, y, z];
        let a = vec![
            p(0., 0., 0.),
            p(1., 0., 0.),
            p(0., 1., 0.),
            p(0., 0., 1.),
            p(1., 1., 1.),
        ];
        // Piece 0: one tet and a ghost tet using the ghost-only point 4.
        let mut m0 = piece(a, &[[0, 1, 2, 3], [1, 2, 3, 4]], &[0., 1.]);
        assert_eq!(drop_ghosts(err, &mut m0).unwrap(), (1, 1));
        assert_eq!(m0.points.len(), 4);
        // Piece 1: the tet across the shared face, with a point repeated in the piece.
        let b = vec![
            p(1., 0., 0.),
            p(0., 1., 0.),
            p(0., 0., 1.),
            p(1., 1., 1.),
            p(1., 1., 1.),
        ];
        let mut m1 = piece(b, &[[0, 1, 2, 3]], &[0.]);
        drop_ghosts(err, &mut m1).unwrap();
        let m = merge(err, vec![m0, m1], true).unwrap();
        assert_eq!(m.welded_points, 3);
        assert_eq!(m.points.len(), 6);
        assert_eq!(m.cells.cell(1), [1, 2, 3, 4]);
        assert_eq!(m.point_arrays[0].values, [0., 1., 0., 0., 1., 1.]);
        assert!(m.cell_arrays.is_empty());
    }
}
