//! Turns a reader's [`RawMesh`] into a [`TetMesh`]: drops ghost cells, splits and
//! linearises cells, orients tets, turns arrays into scalar fields and checks the data.
//! Every rejection names the file, the place and the problem.

use super::cell_split::split_cell;
use super::error::ErrAt;
use super::raw::vtk_cell::{self, Class};
use super::{
    signed_volume, Field, FieldKind, FieldSource, LoadError, MeshReport, RawArray, RawMesh, TetMesh,
};
use glam::DVec3;
use std::collections::HashMap;
use std::path::Path;

/// VTK's ghost flags (vtkDataSetAttributes): a duplicate cell belongs to another piece, a
/// hidden one is blanked. Both are dropped before pieces are merged.
pub(crate) const GHOST_ARRAY: &str = "vtkGhostType";
pub(crate) const GHOST_DUPLICATE_CELL: u8 = 1;
pub(crate) const GHOST_HIDDEN_CELL: u8 = 32;

/// A tet is flagged zero-volume when |6V| ≤ this × (longest edge)³.
const ZERO_VOLUME_RELATIVE: f64 = 1e-12;

/// Builds the tet mesh of `raw`, read from `file`.
pub fn build_tet_mesh(file: &Path, raw: RawMesh) -> Result<TetMesh, LoadError> {
    build_tet_mesh_cells(file, raw).map(|(mesh, _)| mesh)
}

/// [`build_tet_mesh`], also giving the raw cell each tet came from.
pub fn build_tet_mesh_cells(
    file: &Path,
    mut raw: RawMesh,
) -> Result<(TetMesh, Vec<u32>), LoadError> {
    let err = ErrAt(file);
    let n_points = raw.points.len();
    let n_cells = raw.cells.len();
    let mut report = MeshReport {
        notes: std::mem::take(&mut raw.notes),
        welded_points: raw.welded_points,
        ghost_cells_dropped: raw.ghost_cells_dropped,
        ..MeshReport::default()
    };

    for (i, p) in raw.points.iter().enumerate() {
        if let Some(c) = p.iter().position(|x| !x.is_finite()) {
            return Err(err.at(
                format!("point {i}"),
                format!("coordinate {} is {}", ["x", "y", "z"][c], p[c]),
            ));
        }
    }
    if raw.cells.offsets.len() != n_cells + 1 && n_cells > 0 {
        return Err(err.at("cells", "cell offsets and cell types disagree in length"));
    }
    for a in &raw.point_arrays {
        check_array_length(err, a, "point", n_points)?;
    }
    for a in &raw.cell_arrays {
        check_array_length(err, a, "cell", n_cells)?;
    }
    raw.point_arrays.retain(|a| a.name != GHOST_ARRAY);
    let ghost = take_ghost_flags(&mut raw.cell_arrays);

    // Split every cell; remember which cell each tet came from (for cell data) and
    // whether the file gave it as a tet (only those count as "inverted").
    let mut tets: Vec<[u32; 4]> = Vec::with_capacity(n_cells);
    let mut tet_cell: Vec<u32> = Vec::with_capacity(n_cells);
    let mut tet_is_file_tet: Vec<bool> = Vec::with_capacity(n_cells);
    let mut corners = Vec::with_capacity(12);
    for i in 0..n_cells {
        let code = raw.cells.types[i];
        if let Some(g) = &ghost {
            if g[i] & (GHOST_DUPLICATE_CELL | GHOST_HIDDEN_CELL) != 0 {
                report.ghost_cells_dropped += 1;
                continue;
            }
        }
        let entry = report
            .cell_types
            .entry(vtk_cell::name(code).to_string())
            .or_default();
        entry.cells += 1;
        let nodes = raw.cells.cell(i);
        let (linear, n_corners, higher_order) = match vtk_cell::classify(code) {
            Class::Volume {
                linear,
                corners,
                higher_order,
            } => (linear, corners, higher_order),
            Class::LowerDimensional => {
                report.skipped_lower_dimensional += 1;
                entry.action = "skipped".into();
                continue;
            }
            Class::Unsupported => {
                return Err(err.at(
                    format!("cell {i}"),
                    format!(
                        "cell type {code} ({}) is not supported: tetrahedralise it first \
                         (ParaView's Tetrahedralize filter)",
                        vtk_cell::name(code)
                    ),
                ))
            }
            Class::Unknown => {
                return Err(err.at(format!("cell {i}"), format!("unknown cell type {code}")))
            }
        };
        if nodes.len() < n_corners {
            return Err(err.at(
                format!("cell {i}"),
                format!(
                    "a {} needs at least {n_corners} points, this one has {}",
                    vtk_cell::name(code),
                    nodes.len()
                ),
            ));
        }
        corners.clear();
        for &v in &nodes[..n_corners] {
            if v >= n_points as u64 {
                return Err(err.at(
                    format!("cell {i}"),
                    format!("point index {v} is out of range (the mesh has {n_points} points)"),
                ));
            }
            corners.push(v as u32);
        }
        let before = tets.len();
        report.collapsed_dropped += split_cell(linear, &corners, &mut tets);
        let made = tets.len() - before;
        tet_cell.extend(std::iter::repeat_n(i as u32, made));
        tet_is_file_tet.extend(std::iter::repeat_n(linear == vtk_cell::TETRA, made));
        entry.tets += made;
        if higher_order {
            report.linearised_cells += 1;
        }
        entry.action = match (higher_order, linear == vtk_cell::TETRA) {
            (false, true) => "kept",
            (false, false) => "split",
            (true, true) => "linearised",
            (true, false) => "linearised and split",
        }
        .into();
    }
    if tets.is_empty() {
        let found: Vec<String> = report
            .cell_types
            .iter()
            .map(|(name, c)| format!("{} {name}", c.cells))
            .collect();
        let found = if found.is_empty() {
            "no cells".to_string()
        } else {
            found.join(", ")
        };
        return Err(err.at(
            "cells",
            format!("the mesh has no volume cells to render ({found}, {n_points} points)"),
        ));
    }

    let points: Vec<DVec3> = raw.points.iter().map(|&p| DVec3::from_array(p)).collect();
    let volumes = orient(&points, &mut tets, &tet_is_file_tet, &mut report);

    let mut used = vec![false; n_points];
    for t in &tets {
        for &v in t {
            used[v as usize] = true;
        }
    }
    report.unused_points = used.iter().filter(|&&u| !u).count();
    report.duplicate_points = count_duplicate_points(&raw.points);

    let mut fields = Vec::new();
    for a in &raw.point_arrays {
        push_fields(&mut fields, a, FieldSource::Point, &a.name, |c| {
            point_component(a, c)
        });
    }
    let point_names: Vec<String> = fields.iter().map(|f| f.name.clone()).collect();
    for a in &raw.cell_arrays {
        let name = if point_names.contains(&a.name) {
            format!("{}_cell", a.name)
        } else {
            a.name.clone()
        };
        let averaged = average_cells_to_points(a, n_points, &tets, &tet_cell, &volumes);
        push_fields(
            &mut fields,
            &averaged,
            FieldSource::CellAveraged,
            &name,
            |c| point_component(&averaged, c),
        );
        report.notes.push(format!(
            "cell field \"{}\" averaged to points (volume-weighted){}",
            a.name,
            if name != a.name {
                format!(", named \"{name}\" beside the point field of the same name")
            } else {
                String::new()
            }
        ));
    }
    let mesh = TetMesh {
        points,
        tets,
        fields,
        report,
    };
    Ok((mesh, tet_cell))
}

fn check_array_length(
    err: ErrAt<'_>,
    a: &RawArray,
    kind: &str,
    expected: usize,
) -> Result<(), LoadError> {
    if a.values.len() != expected * a.components {
        return Err(err.at(
            format!("{kind} data \"{}\"", a.name),
            format!(
                "has {} values, expected {expected} {kind}s × {} components = {}",
                a.values.len(),
                a.components,
                expected * a.components
            ),
        ));
    }
    Ok(())
}

fn take_ghost_flags(cell_arrays: &mut Vec<RawArray>) -> Option<Vec<u8>> {
    let at = cell_arrays.iter().position(|a| a.name == GHOST_ARRAY)?;
    let a = cell_arrays.remove(at);
    Some(a.values.iter().map(|&v| v as u8).collect())
}

/// Re-orients negative tets (swapping two corners), counts the inverted file tets and
/// the zero-volume ones. Returns each tet's |volume|.
fn orient(
    points: &[DVec3],
    tets: &mut [[u32; 4]],
    is_file_tet: &[bool],
    report: &mut MeshReport,
) -> Vec<f64> {
    let mut volumes = Vec::with_capacity(tets.len());
    for (i, t) in tets.iter_mut().enumerate() {
        let p = t.map(|v| points[v as usize]);
        let v = signed_volume(p);
        let longest = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
            .iter()
            .map(|&(a, b)| p[a].distance_squared(p[b]))
            .fold(0.0, f64::max)
            .sqrt();
        if (6.0 * v).abs() <= ZERO_VOLUME_RELATIVE * longest.powi(3) {
            report.zero_volume_tets += 1;
            if report.zero_volume_examples.len() < 8 {
                report.zero_volume_examples.push(i as u32);
            }
        } else if v < 0.0 {
            t.swap(1, 2);
            if is_file_tet[i] {
                report.inverted_reoriented += 1;
            }
        }
        volumes.push(v.abs());
    }
    volumes
}

/// Points whose coordinates equal an earlier point's, bit for bit (−0 taken as +0).
fn count_duplicate_points(points: &[[f64; 3]]) -> usize {
    let key = |p: &[f64; 3]| p.map(|x| if x == 0.0 { 0u64 } else { x.to_bits() });
    let mut seen: HashMap<[u64; 3], ()> = HashMap::with_capacity(points.len());
    points
        .iter()
        .filter(|p| seen.insert(key(p), ()).is_some())
        .count()
}

fn point_component(a: &RawArray, c: usize) -> Vec<f64> {
    a.values
        .iter()
        .skip(c)
        .step_by(a.components)
        .copied()
        .collect()
}

/// One field for a scalar array; for an n-component one its magnitude `NAME` and its
/// components `NAME_X`, `NAME_Y`, `NAME_Z` (`NAME_0`, `NAME_1`, ... beyond three).
fn push_fields(
    fields: &mut Vec<Field>,
    a: &RawArray,
    source: FieldSource,
    name: &str,
    component: impl Fn(usize) -> Vec<f64>,
) {
    if a.components == 1 {
        fields.push(Field {
            name: name.to_string(),
            values: a.values.clone(),
            source,
            kind: FieldKind::Scalar,
            array: a.name.clone(),
        });
        return;
    }
    let magnitude = a
        .values
        .chunks_exact(a.components)
        .map(|c| c.iter().map(|x| x * x).sum::<f64>().sqrt())
        .collect();
    fields.push(Field {
        name: name.to_string(),
        values: magnitude,
        source,
        kind: FieldKind::Magnitude {
            components: a.components,
        },
        array: a.name.clone(),
    });
    for c in 0..a.components {
        let suffix = if a.components <= 3 {
            ["X", "Y", "Z"][c].to_string()
        } else {
            c.to_string()
        };
        fields.push(Field {
            name: format!("{name}_{suffix}"),
            values: component(c),
            source,
            kind: FieldKind::Component { index: c },
            array: a.name.clone(),
        });
    }
}

/// Cell values to points: each point gets the mean of its incident tets' cell values,
/// weighted by tet volume (plain mean where all incident tets are flat). Points no tet
/// uses get 0.
fn average_cells_to_points(
    a: &RawArray,
    n_points: usize,
    tets: &[[u32; 4]],
    tet_cell: &[u32],
    volumes: &[f64],
) -> RawArray {
    let nc = a.components;
    let mut sum = vec![0.0; n_points * nc];
    let mut weight = vec![0.0; n_points];
    let mut plain = vec![0.0; n_points * nc];
    let mut count = vec![0u32; n_points];
    for ((t, &cell), &vol) in tets.iter().zip(tet_cell).zip(volumes) {
        let value = &a.values[cell as usize * nc..(cell as usize + 1) * nc];
        for &p in t {
            let p = p as usize;
            weight[p] += vol;
            count[p] += 1;
            for c in 0..nc {
                sum[p * nc + c] += vol * value[c];
                plain[p * nc + c] += value[c];
            }
        }
    }
    let mut values = vec![0.0; n_points * nc];
    for p in 0..n_points {
        for c in 0..nc {
            values[p * nc + c] = if weight[p] > 0.0 {
                sum[p * nc + c] / weight[p]
            } else if count[p] > 0 {
                plain[p * nc + c] / count[p] as f64
            } else {
                0.0
            };
        }
    }
    RawArray::new(a.name.clone(), nc, values)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::raw::RawCells;

    fn one_tet(order: [u64; 4]) -> RawMesh {
        let mut cells = RawCells::default();
        cells.push(vtk_cell::TETRA, &order);
        RawMesh {
            points: vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]],
            cells,
            ..RawMesh::default()
        }
    }

    #[test]
    fn inverted_tet_is_reoriented_and_counted() {
        let m = build_tet_mesh(Path::new("t"), one_tet([0, 2, 1, 3])).unwrap();
        assert_eq!(m.report.inverted_reoriented, 1);
        assert!(m.tet_volume(0) > 0.0);
        let m = build_tet_mesh(Path::new("t"), one_tet([0, 1, 2, 3])).unwrap();
        assert_eq!(m.report.inverted_reoriented, 0);
    }

    #[test]
    fn vector_point_data_gives_magnitude_and_components_and_cell_data_is_averaged() {
        let mut raw = one_tet([0, 1, 2, 3]);
        raw.point_arrays.push(RawArray::new(
            "v",
            3,
            vec![3., 4., 0., 0., 0., 0., 1., 0., 0., 0., 2., 0.],
        ));
        raw.cell_arrays.push(RawArray::new("v", 1, vec![7.0]));
        let m = build_tet_mesh(Path::new("t"), raw).unwrap();
        let names: Vec<&str> = m.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["v", "v_X", "v_Y", "v_Z", "v_cell"]);
        assert_eq!(m.fields[0].values, [5., 0., 1., 2.]);
        assert!(m.fields[4].values.iter().all(|v| (v - 7.0).abs() < 1e-12));
        assert_eq!(m.default_field().unwrap().name, "v");
    }

    #[test]
    fn ghost_cells_are_dropped() {
        let mut raw = one_tet([0, 1, 2, 3]);
        raw.cells.push(vtk_cell::TETRA, &[0, 2, 1, 3]);
        raw.cell_arrays.push(RawArray::new(
            GHOST_ARRAY,
            1,
            vec![0.0, GHOST_DUPLICATE_CELL as f64],
        ));
        let m = build_tet_mesh(Path::new("t"), raw).unwrap();
        assert_eq!(m.tets.len(), 1);
        assert_eq!(m.report.ghost_cells_dropped, 1);
        assert!(m.fields.is_empty());
    }

    #[test]
    fn bad_cells_and_points_name_the_place() {
        let mut raw = one_tet([0, 1, 2, 9]);
        let e = build_tet_mesh(Path::new("m.vtk"), raw.clone()).unwrap_err();
        assert_eq!(e.place, "cell 0");
        assert!(e.problem.contains("out of range"), "{e}");
        raw.cells = RawCells::default();
        raw.cells.push(77 + 100, &[0, 1, 2, 3]);
        let e = build_tet_mesh(Path::new("m.vtk"), raw.clone()).unwrap_err();
        assert!(e.problem.contains("unknown cell type 177"), "{e}");
        let mut raw = one_tet([0, 1, 2, 3]);
        raw.points[2][1] = f64::NAN;
        let e = build_tet_mesh(Path::new("m.vtk"), raw).unwrap_err();
        assert_eq!(e.place, "point 2");
        let mut raw = one_tet([0, 1, 2, 3]);
        raw.cells = RawCells::default();
        raw.cells.push(5, &[0, 1, 2]);
        let e = build_tet_mesh(Path::new("m.vtk"), raw).unwrap_err();
        assert!(e.problem.contains("no volume cells"), "{e}");
    }
}
