//! Tests of the Gmsh `.msh` 4.1 and tetra `.off` readers: the fixtures under
//! tests/data/gmsh and tests/data/off (written by tests/data/gmsh/make_fixtures.py), bad
//! inputs written to a temp dir, and the shipped cube / forebody meshes (data/*.vtu)
//! written as .msh and .off twins.

#[allow(dead_code)]
#[path = "data/twins.rs"]
mod twins;

use glam::DVec3;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tetcast::mesh::readers::read_raw;
use tetcast::mesh::{load_mesh, FieldSource, LoadError, RawMesh, TetMesh};

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

fn raw(rel: &str) -> RawMesh {
    let p = fixture(rel);
    read_raw(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn mesh(rel: &str) -> TetMesh {
    let p = fixture(rel);
    load_mesh(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// A scratch file of this test binary's own temp dir.
fn scratch(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tetcast_read_gmsh_off_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn load_err(name: &str, bytes: &[u8]) -> (PathBuf, LoadError) {
    let p = scratch(name, bytes);
    let e = load_mesh(&p).expect_err("bad input must give an error");
    assert_eq!(e.file, p, "{e}");
    (p, e)
}

fn has_note(notes: &[String], part: &str) -> bool {
    notes.iter().any(|n| n.contains(part))
}

fn total_volume(m: &TetMesh) -> f64 {
    (0..m.tets.len()).map(|t| m.tet_volume(t)).sum()
}

/// Every face is shared by at most two tets, and the faces only one tet has lie in one of
/// the planes of the box `lo..hi` (so no crack opens inside).
fn assert_conforming_in_box(m: &TetMesh, lo: DVec3, hi: DVec3) {
    let mut faces: HashMap<[u32; 3], u32> = HashMap::new();
    for t in &m.tets {
        for skip in 0..4 {
            let mut f = [0u32; 3];
            let mut k = 0;
            for (i, &v) in t.iter().enumerate() {
                if i != skip {
                    f[k] = v;
                    k += 1;
                }
            }
            f.sort_unstable();
            *faces.entry(f).or_default() += 1;
        }
    }
    let on_plane = |f: &[u32; 3], axis: usize, value: f64| {
        f.iter()
            .all(|&v| (m.points[v as usize][axis] - value).abs() < 1e-9)
    };
    for (f, n) in &faces {
        assert!(*n <= 2, "face {f:?} is shared by {n} tets");
        if *n == 1 {
            let outer = (0..3).any(|a| on_plane(f, a, lo[a]) || on_plane(f, a, hi[a]));
            assert!(
                outer,
                "face {f:?} has one tet but is inside the box: a crack ({:?})",
                f.map(|v| m.points[v as usize])
            );
        }
    }
}

// ------------------------------------------------------------------------------------------
// The small gmsh box: ASCII, binary little- and big-endian, fields.

#[test]
fn box_ascii_binary_and_big_endian_give_the_same_mesh_exactly() {
    let ascii = raw("gmsh/box.msh");
    let le = raw("gmsh/box_bin.msh");
    let be = raw("gmsh/box_be.msh");
    assert!(
        has_note(&ascii.notes, "Gmsh MSH 4.1 ASCII"),
        "{:?}",
        ascii.notes
    );
    assert!(
        has_note(&le.notes, "binary, little-endian"),
        "{:?}",
        le.notes
    );
    assert!(has_note(&be.notes, "binary, big-endian"), "{:?}", be.notes);
    // Little- and big-endian binary: bit for bit (NaN cell values included).
    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(le.points, be.points);
    assert_eq!(le.cells, be.cells);
    assert_eq!(le.point_arrays, be.point_arrays);
    assert_eq!(le.cell_arrays.len(), be.cell_arrays.len());
    for (a, b) in le.cell_arrays.iter().zip(&be.cell_arrays) {
        assert_eq!((&a.name, bits(&a.values)), (&b.name, bits(&b.values)));
    }
    assert_eq!(le.notes[1..], be.notes[1..]);
    // ASCII: gmsh writes 16 significant digits (%.16g), one short of a round trip, so
    // numbers agree to 1e-15 relative; cells, array names and shapes exactly.
    let close = |a: &[f64], b: &[f64]| {
        a.len() == b.len()
            && a.iter().zip(b).all(|(x, y)| {
                (x.is_nan() && y.is_nan()) || (x - y).abs() <= 1e-15 * x.abs().max(y.abs())
            })
    };
    assert_eq!(ascii.cells, le.cells);
    assert!(close(ascii.points.as_flattened(), le.points.as_flattened()));
    for (a, b) in [
        (&ascii.point_arrays, &le.point_arrays),
        (&ascii.cell_arrays, &le.cell_arrays),
    ] {
        assert_eq!(a.len(), b.len());
        for (a, b) in a.iter().zip(b) {
            assert_eq!((&a.name, a.components), (&b.name, b.components));
            assert!(close(&a.values, &b.values), "{}", a.name);
        }
    }
    assert_eq!(ascii.notes[1..], le.notes[1..]);
    let (a, b) = (mesh("gmsh/box.msh"), mesh("gmsh/box_bin.msh"));
    assert_eq!(a.tets, b.tets);
    assert_eq!(a.fields.len(), b.fields.len());
}

#[test]
fn box_fields_node_element_and_element_node_data() {
    let m = mesh("gmsh/box.msh");
    assert_eq!(m.tets.len(), 144);
    assert_eq!(m.points.len(), 62);
    // Points, lines and surface triangles are skipped and counted.
    assert_eq!(m.report.skipped_lower_dimensional, 8 + 32 + 116);
    assert!((total_volume(&m) - 2.0).abs() < 1e-12);
    let notes = &m.report.notes;
    assert!(
        has_note(
            notes,
            "$NodeData \"temperature\": 2 time steps, using the last (step 1, time 0.5)"
        ),
        "{notes:?}"
    );
    assert!(
        has_note(
            notes,
            "2 $NodeData fields, 1 $ElementData field, 1 $ElementNodeData field"
        ),
        "{notes:?}"
    );
    let names: Vec<&str> = m.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "temperature",
            "velocity",
            "velocity_X",
            "velocity_Y",
            "velocity_Z",
            "corner_x",
            "pressure"
        ]
    );
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
    let field = |n: &str| m.field(n).unwrap();
    for (i, p) in m.points.iter().enumerate() {
        // The last step: x + 2y + 3z + 10.
        let t = p.x + 2.0 * p.y + 3.0 * p.z + 10.0;
        assert!(close(field("temperature").values[i], t), "point {i}");
        let v = DVec3::new(p.y, -p.x, 0.5 + p.z);
        assert!(close(field("velocity").values[i], v.length()));
        assert!(close(field("velocity_X").values[i], v.x));
        assert!(close(field("velocity_Y").values[i], v.y));
        assert!(close(field("velocity_Z").values[i], v.z));
        // ElementNodeData: every tet gives each of its nodes the node's x.
        assert!(close(field("corner_x").values[i], p.x));
    }
    // ElementData (a tet's value is its element tag / 4) averaged to the points.
    let raw = raw("gmsh/box.msh");
    let cells = &raw.cell_arrays[0];
    assert_eq!(cells.name, "pressure");
    assert_eq!(cells.values.len(), raw.cells.len());
    let tets: Vec<usize> = (0..raw.cells.len())
        .filter(|&i| raw.cells.types[i] == 10)
        .collect();
    assert_eq!(tets.len(), 144);
    // Tets are the last block (tags 157..300): value = tag / 4; the rest have none.
    for (k, &i) in tets.iter().enumerate() {
        assert_eq!(cells.values[i], (157 + k) as f64 * 0.25);
    }
    assert!(cells.values[..tets[0]].iter().all(|v| v.is_nan()));
    let p = field("pressure");
    assert_eq!(p.source, FieldSource::CellAveraged);
    let (lo, hi) = m.field_range(p);
    assert!(lo >= 157.0 * 0.25 && hi <= 300.0 * 0.25, "{lo} {hi}");
}

// ------------------------------------------------------------------------------------------
// Cell types: mixed linear and second-order files.

/// VTK's mid-edge (and mid-face / mid-cell) nodes of the quadratic types, as the corners
/// they sit between.
fn vtk_mid_nodes(vtk: u8) -> Vec<Vec<usize>> {
    let e = |pairs: &[(usize, usize)]| pairs.iter().map(|&(a, b)| vec![a, b]).collect::<Vec<_>>();
    let hex_edges = e(&[
        (0, 1),
        (1, 2),
        (2, 3),
        (3, 0),
        (4, 5),
        (5, 6),
        (6, 7),
        (7, 4),
        (0, 4),
        (1, 5),
        (2, 6),
        (3, 7),
    ]);
    let wedge_edges = e(&[
        (0, 1),
        (1, 2),
        (2, 0),
        (3, 4),
        (4, 5),
        (5, 3),
        (0, 3),
        (1, 4),
        (2, 5),
    ]);
    match vtk {
        24 => e(&[(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]),
        25 => hex_edges,
        29 => {
            let mut m = hex_edges;
            m.extend([
                vec![0, 3, 7, 4],
                vec![1, 2, 6, 5],
                vec![0, 1, 5, 4],
                vec![3, 2, 6, 7],
                vec![0, 1, 2, 3],
                vec![4, 5, 6, 7],
                (0..8).collect(),
            ]);
            m
        }
        26 => wedge_edges,
        32 => {
            let mut m = wedge_edges;
            m.extend([vec![0, 1, 4, 3], vec![1, 2, 5, 4], vec![2, 0, 3, 5]]);
            m
        }
        27 => e(&[
            (0, 1),
            (1, 2),
            (2, 3),
            (3, 0),
            (0, 4),
            (1, 4),
            (2, 4),
            (3, 4),
        ]),
        _ => Vec::new(),
    }
}

/// Checks the reader's node order against VTK's on the geometry: corners oriented as VTK
/// defines each cell, and every higher-order node where VTK puts it (the fixtures are
/// straight-sided, so mid nodes sit at the means of their corners).
fn assert_vtk_node_order(raw: &RawMesh) -> HashMap<u8, usize> {
    let mut seen = HashMap::new();
    for i in 0..raw.cells.len() {
        let vtk = raw.cells.types[i];
        let nodes = raw.cells.cell(i);
        let p = |k: usize| DVec3::from_array(raw.points[nodes[k] as usize]);
        let mean = |ks: &[usize]| ks.iter().map(|&k| p(k)).sum::<DVec3>() / ks.len() as f64;
        let (corners, sign) = match vtk {
            10 | 24 => {
                let det = (p(1) - p(0)).dot((p(2) - p(0)).cross(p(3) - p(0)));
                assert!(det > 0.0, "cell {i} (VTK type {vtk}): tet inverted");
                (4, 0.0)
            }
            12 | 25 | 29 => (8, 1.0),
            13 | 26 | 32 => (6, -1.0),
            14 | 27 => (5, 1.0),
            _ => continue,
        };
        if sign != 0.0 {
            // Bottom face normal against the direction to the top (apex) of the cell.
            let (n, up) = match corners {
                8 => (
                    (p(1) - p(0)).cross(p(3) - p(0)),
                    mean(&[4, 5, 6, 7]) - mean(&[0, 1, 2, 3]),
                ),
                6 => (
                    (p(1) - p(0)).cross(p(2) - p(0)),
                    mean(&[3, 4, 5]) - mean(&[0, 1, 2]),
                ),
                _ => ((p(1) - p(0)).cross(p(3) - p(0)), p(4) - mean(&[0, 1, 2, 3])),
            };
            assert!(
                n.dot(up) * sign > 0.0,
                "cell {i} (VTK type {vtk}): corners not in VTK's orientation"
            );
        }
        let mids = vtk_mid_nodes(vtk);
        assert_eq!(
            nodes.len(),
            corners + mids.len(),
            "cell {i} (VTK type {vtk})"
        );
        for (k, between) in mids.iter().enumerate() {
            let d = p(corners + k).distance(mean(between));
            assert!(
                d < 1e-9,
                "cell {i} (VTK type {vtk}): node {} is off by {d}",
                corners + k
            );
        }
        *seen.entry(vtk).or_default() += 1;
    }
    seen
}

fn cell_type(m: &TetMesh, name: &str) -> (usize, usize, String) {
    let c = m
        .report
        .cell_types
        .get(name)
        .unwrap_or_else(|| panic!("no {name} in {:?}", m.report.cell_types));
    (c.cells, c.tets, c.action.clone())
}

fn unit_boxes() -> (DVec3, DVec3) {
    (DVec3::ZERO, DVec3::new(3.0, 1.0, 1.0))
}

#[test]
fn mixed_hex_prism_pyramid_tet_file_splits_conformingly() {
    let r = raw("gmsh/mixed.msh");
    let seen = assert_vtk_node_order(&r);
    assert_eq!(seen[&12], 8);
    assert_eq!(seen[&13], 28);
    assert_eq!(seen[&14], 4);
    assert_eq!(seen[&10], 106);
    let m = mesh("gmsh/mixed.msh");
    assert_eq!(cell_type(&m, "hexahedron"), (8, 48, "split".into()));
    assert_eq!(cell_type(&m, "wedge"), (28, 84, "split".into()));
    assert_eq!(cell_type(&m, "pyramid"), (4, 8, "split".into()));
    assert_eq!(cell_type(&m, "tetrahedron"), (106, 106, "kept".into()));
    assert_eq!(m.tets.len(), 48 + 84 + 8 + 106);
    assert_eq!(m.report.inverted_reoriented, 0);
    assert_eq!(m.report.zero_volume_tets, 0);
    assert!((total_volume(&m) - 3.0).abs() < 1e-12);
    let (lo, hi) = unit_boxes();
    assert_conforming_in_box(&m, lo, hi);
}

/// The tets of a mesh as sets of corner positions (independent of point numbering).
fn tet_set(m: &TetMesh) -> HashSet<[[u64; 3]; 4]> {
    m.tets
        .iter()
        .map(|t| {
            let mut c = t.map(|v| m.points[v as usize].to_array().map(f64::to_bits));
            c.sort_unstable();
            c
        })
        .collect()
}

#[test]
fn second_order_mixed_files_are_linearised_in_vtk_order() {
    let complete = raw("gmsh/mixed2.msh");
    let seen = assert_vtk_node_order(&complete);
    assert_eq!((seen[&29], seen[&32], seen[&27], seen[&24]), (2, 8, 1, 24));
    let incomplete = raw("gmsh/mixed2i.msh");
    let seen = assert_vtk_node_order(&incomplete);
    assert_eq!((seen[&25], seen[&26], seen[&27], seen[&24]), (2, 8, 1, 24));

    let m = mesh("gmsh/mixed2.msh");
    let action = "linearised and split".to_string();
    assert_eq!(
        cell_type(&m, "triquadratic hexahedron (hex27)"),
        (2, 12, action.clone())
    );
    assert_eq!(
        cell_type(&m, "biquadratic-quadratic wedge (wedge18)"),
        (8, 24, action.clone())
    );
    assert_eq!(
        cell_type(&m, "quadratic pyramid (pyramid13)"),
        (1, 2, action.clone())
    );
    assert_eq!(
        cell_type(&m, "quadratic tetrahedron (tet10)"),
        (24, 24, "linearised".into())
    );
    assert_eq!(m.report.linearised_cells, 2 + 8 + 1 + 24);
    assert!((total_volume(&m) - 3.0).abs() < 1e-12);
    let (lo, hi) = unit_boxes();
    assert_conforming_in_box(&m, lo, hi);

    let mi = mesh("gmsh/mixed2i.msh");
    assert_eq!(
        cell_type(&mi, "quadratic hexahedron (hex20)"),
        (2, 12, action.clone())
    );
    assert_eq!(cell_type(&mi, "quadratic wedge (wedge15)"), (8, 24, action));
    // The same corners, so the same tets.
    assert_eq!(tet_set(&m), tet_set(&mi));
}

#[test]
fn tet10_file_keeps_the_corner_nodes() {
    let r = raw("gmsh/tet10.msh");
    assert_eq!(assert_vtk_node_order(&r)[&24], 43);
    let m = mesh("gmsh/tet10.msh");
    assert_eq!(
        cell_type(&m, "quadratic tetrahedron (tet10)"),
        (43, 43, "linearised".into())
    );
    assert_eq!(m.points.len(), 106);
    assert!(m.report.unused_points > 0);
    assert!((total_volume(&m) - 2.0).abs() < 1e-12);
    assert_conforming_in_box(&m, DVec3::ZERO, DVec3::new(2.0, 1.0, 1.0));
}

#[test]
fn partitioned_file_with_periodic_faces_reads_as_one_mesh() {
    let m = mesh("gmsh/partitioned.msh");
    assert_eq!((m.points.len(), m.tets.len()), (45, 100));
    let notes = &m.report.notes;
    assert!(
        has_note(
            notes,
            "partitioned file: the partitions are read as one mesh"
        ),
        "{notes:?}"
    );
    assert!(has_note(notes, "sections not used: $Periodic"), "{notes:?}");
    assert!((total_volume(&m) - 1.0).abs() < 1e-12);
    assert_conforming_in_box(&m, DVec3::ZERO, DVec3::ONE);
}

// ------------------------------------------------------------------------------------------
// Node and element tags.

#[test]
fn sparse_and_shuffled_tags_map_to_file_order() {
    let sparse = mesh("gmsh/sparse.msh");
    let permuted = mesh("gmsh/permuted.msh");
    assert_eq!(sparse.tets.len(), 91);
    assert_eq!(sparse.points.len(), 44);
    assert_eq!(tet_set(&sparse), tet_set(&permuted));
    assert!((total_volume(&sparse) - 2.0).abs() < 1e-12);
    assert_conforming_in_box(&sparse, DVec3::ZERO, DVec3::new(2.0, 1.0, 1.0));
    assert_conforming_in_box(&permuted, DVec3::ZERO, DVec3::new(2.0, 1.0, 1.0));

    // "f" = x + 10y + 100z on every other node in file order; the rest get 0.
    let f = sparse.field("f").unwrap();
    for (i, p) in sparse.points.iter().enumerate() {
        let want = if i % 2 == 0 {
            p.x + 10.0 * p.y + 100.0 * p.z
        } else {
            0.0
        };
        assert!((f.values[i] - want).abs() < 1e-12, "point {i}");
    }
    assert!(
        has_note(
            &sparse.report.notes,
            "$NodeData \"f\": 22 of 44 nodes have no value, set to 0"
        ),
        "{:?}",
        sparse.report.notes
    );
    // "g": each element's value is its (sparse) tag 50 + 3i.
    let r = raw("gmsh/sparse.msh");
    let g = &r.cell_arrays[0];
    assert!(g
        .values
        .iter()
        .enumerate()
        .all(|(i, &v)| v == (50 + 3 * i) as f64));
}

/// An independent parser as a cross-check of coordinates and connectivity, on the files
/// mshio reads correctly (it drops the tags of contiguous-tag files and misreads prism18,
/// so those are left out; see the reader's header).
#[test]
fn coordinates_and_connectivity_agree_with_mshio() {
    for rel in [
        "gmsh/box.msh",
        "gmsh/box_bin.msh",
        "gmsh/box_be.msh",
        "gmsh/mixed.msh",
    ] {
        let bytes = std::fs::read(fixture(rel)).unwrap();
        let msh = mshio::parse_msh_bytes(&bytes).unwrap_or_else(|e| panic!("{rel}: {e:?}"));
        let ours = raw(rel);
        let nodes = msh.data.nodes.unwrap();
        let coords: Vec<[f64; 3]> = nodes
            .node_blocks
            .iter()
            .flat_map(|b| b.nodes.iter().map(|n| [n.x, n.y, n.z]))
            .collect();
        assert_eq!(coords, ours.points, "{rel}");
        // These files number their nodes 1..N in file order.
        let elements = msh.data.elements.unwrap();
        let mut i = 0;
        for block in &elements.element_blocks {
            for e in &block.elements {
                let mut theirs: Vec<u64> = e.nodes.iter().map(|&t| t - 1).collect();
                let mut mine = ours.cells.cell(i).to_vec();
                theirs.sort_unstable();
                mine.sort_unstable();
                assert_eq!(mine, theirs, "{rel}: element {}", e.element_tag);
                i += 1;
            }
        }
        assert_eq!(i, ours.cells.len(), "{rel}");
    }
}

// ------------------------------------------------------------------------------------------
// Refused and bad Gmsh input.

#[test]
fn msh_2_2_and_4_0_are_refused_with_a_conversion_hint() {
    for (rel, version) in [("gmsh/v22.msh", "2.2"), ("gmsh/v40.msh", "4")] {
        let p = fixture(rel);
        let e = load_mesh(&p).unwrap_err();
        assert_eq!(e.file, p);
        assert!(e.place.contains("$MeshFormat"), "{e}");
        assert!(
            e.problem
                .contains(&format!("version {version} is not supported")),
            "{e}"
        );
        assert!(e.problem.contains("-format msh41"), "{e}");
        assert!(e.to_string().contains(rel), "{e}");
        // No fields, so no hint about writing them (the hint names the file's path, which
        // may hold any word).
        assert!(!e.problem.contains("gmsh.view.write"), "{e}");
    }
    // With fields, the hint says that `gmsh -save` drops them.
    let mut text = std::fs::read(fixture("gmsh/v22.msh")).unwrap();
    text.extend_from_slice(b"$NodeData\n1\n\"s\"\n$EndNodeData\n");
    let (_, e) = load_err("v22_data.msh", &text);
    assert!(e.problem.contains("gmsh.view.write"), "{e}");
}

fn box_text() -> String {
    std::fs::read_to_string(fixture("gmsh/box.msh")).unwrap()
}

#[test]
fn truncated_msh_files_name_the_section() {
    let text = box_text();
    let at = text.find("$EndNodes").unwrap() - 200;
    let (_, e) = load_err("trunc_nodes.msh", &text.as_bytes()[..at]);
    assert!(e.place.starts_with("$Nodes section, line "), "{e}");
    assert!(e.problem.contains("the file ends"), "{e}");
    let at = text.find("$EndElements").unwrap() - 5;
    let (_, e) = load_err("trunc_elements.msh", &text.as_bytes()[..at]);
    assert!(e.place.starts_with("$Elements section, line "), "{e}");
    let at = text.find("$EndElementData").unwrap();
    let (_, e) = load_err("trunc_data.msh", &text.as_bytes()[..at]);
    assert!(e.place.starts_with("$ElementData \"pressure\""), "{e}");
    assert!(e.problem.contains("$EndElementData"), "{e}");

    let bin = std::fs::read(fixture("gmsh/box_bin.msh")).unwrap();
    let at = find(&bin, b"$EndNodes") - 100;
    let (_, e) = load_err("trunc_bin.msh", &bin[..at]);
    assert!(e.place.starts_with("$Nodes section, byte "), "{e}");
    assert!(e.problem.contains("the file ends inside"), "{e}");
}

fn find(hay: &[u8], needle: &[u8]) -> usize {
    hay.windows(needle.len()).position(|w| w == needle).unwrap()
}

#[test]
fn wrong_and_huge_counts_are_errors_before_allocation() {
    let text = box_text();
    // The header declares one node more than the blocks hold.
    let (_, e) = load_err(
        "count.msh",
        text.replacen("$Nodes\n27 62 1 62", "$Nodes\n27 63 1 63", 1)
            .as_bytes(),
    );
    assert!(e.place.starts_with("$Nodes section, line "), "{e}");
    assert!(
        e.problem.contains("hold 62 nodes") && e.problem.contains("declares 63"),
        "{e}"
    );
    // A block claiming more elements than follow it.
    let (_, e) = load_err(
        "block.msh",
        text.replacen("3 1 4 144\n", "3 1 4 145\n", 1).as_bytes(),
    );
    assert!(e.place.starts_with("$Elements section"), "{e}");
    // A count that cannot fit in the file.
    let (_, e) = load_err(
        "huge.msh",
        text.replacen(
            "$Nodes\n27 62 1 62",
            "$Nodes\n27 9000000000000000000 1 62",
            1,
        )
        .as_bytes(),
    );
    assert_eq!(e.place, "$Nodes section", "{e}");
    assert!(
        e.problem
            .contains("node count 9000000000000000000 cannot fit"),
        "{e}"
    );
    let (_, e) = load_err(
        "huge_data.msh",
        text.replacen("0\n1\n62\n0\n", "0\n1\n6200000000000\n0\n", 1)
            .as_bytes(),
    );
    assert!(e.place.starts_with("$NodeData \"temperature\""), "{e}");
    assert!(
        e.problem.contains("entry count 6200000000000 cannot fit"),
        "{e}"
    );

    // The same in binary: numNodes (the second size_t after "$Nodes\n") set huge.
    let mut bin = std::fs::read(fixture("gmsh/box_bin.msh")).unwrap();
    let at = find(&bin, b"$Nodes\n") + 7 + 8;
    bin[at..at + 8].copy_from_slice(&(1u64 << 60).to_le_bytes());
    let (_, e) = load_err("huge_bin.msh", &bin);
    assert_eq!(e.place, "$Nodes section", "{e}");
    assert!(e.problem.contains("cannot fit"), "{e}");
}

const HEAD: &str = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";

#[test]
fn bad_elements_name_the_element() {
    let text = box_text();
    let (_, e) = load_err(
        "unknown_type.msh",
        text.replacen("3 1 4 144\n", "3 1 250 144\n", 1).as_bytes(),
    );
    assert_eq!(e.place, "element 157", "{e}");
    assert!(e.problem.contains("unknown Gmsh element type 250"), "{e}");

    let nodes = "$Nodes\n1 4 1 4\n3 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n$EndNodes\n";
    let (_, e) = load_err(
        "undefined_node.msh",
        format!("{HEAD}{nodes}$Elements\n1 1 42 42\n3 1 4 1\n42 1 2 3 9\n$EndElements\n")
            .as_bytes(),
    );
    assert_eq!(e.place, "element 42", "{e}");
    assert!(e.problem.contains("node tag 9 is not defined"), "{e}");

    let (_, e) = load_err(
        "undefined_data_node.msh",
        format!(
            "{HEAD}{nodes}$Elements\n1 1 1 1\n3 1 4 1\n1 1 2 3 4\n$EndElements\n\
             $NodeData\n1\n\"speed\"\n0\n3\n0\n1\n1\n7 1.5\n$EndNodeData\n"
        )
        .as_bytes(),
    );
    assert_eq!(e.place, "$NodeData \"speed\"", "{e}");
    assert!(e.problem.contains("node tag 7"), "{e}");

    let (_, e) = load_err(
        "polyhedron.msh",
        format!("{HEAD}{nodes}$Elements\n1 1 1 1\n3 1 35 1\n1 1 2 3 4\n$EndElements\n").as_bytes(),
    );
    assert_eq!(e.place, "element 1", "{e}");
    assert!(e.problem.contains("polyhedron"), "{e}");
}

#[test]
fn garbage_and_corrupt_msh_never_panic() {
    let (_, e) = load_err("garbage.msh", format!("{HEAD}hello\n").as_bytes());
    assert_eq!(e.place, "line 4", "{e}");
    assert!(e.problem.contains("expected a section start"), "{e}");
    let (_, e) = load_err(
        "zero_nodes.msh",
        format!("{HEAD}$Nodes\n0 0 1 1\n$EndNodes\n").as_bytes(),
    );
    assert!(e.problem.contains("no $Elements"), "{e}");
    let (_, e) = load_err(
        "size_t.msh",
        b"$MeshFormat\n4.1 1 3\n\x01\x00\x00\x00\n$EndMeshFormat\n",
    );
    assert!(e.problem.contains("size_t size 3"), "{e}");
    let (_, e) = load_err("not_msh.msh", b"\x00\x01\x02garbage");
    assert!(e.problem.contains("not a Gmsh .msh file"), "{e}");

    // Every prefix and many single-byte corruptions: an error or a mesh, never a panic.
    let text = box_text().into_bytes();
    let bin = std::fs::read(fixture("gmsh/box_bin.msh")).unwrap();
    let mut seed = 12345u64;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 33) as usize
    };
    let path = Path::new("fuzz.msh");
    for file in [&text, &bin] {
        // A prefix that ends at a section end after $Elements is a valid file.
        let mesh_end = find(file, b"$EndElements") + 12;
        for cut in (0..file.len()).step_by(13) {
            let r = tetcast::mesh::readers::gmsh::read(path, &file[..cut]);
            assert!(r.is_err() || cut >= mesh_end, "prefix of {cut} bytes");
        }
        for _ in 0..3000 {
            let mut f = file.clone();
            let at = next() % f.len();
            f[at] = next() as u8;
            if let Ok(raw) = tetcast::mesh::readers::gmsh::read(path, &f) {
                let _ = tetcast::mesh::build_tet_mesh(path, raw);
            }
        }
    }
}

// ------------------------------------------------------------------------------------------
// Tetra .off

#[test]
fn off_box_matches_the_msh_box() {
    let off = mesh("off/box.off");
    let msh = mesh("gmsh/box_bin.msh");
    assert_eq!(off.tets.len(), 144);
    // make_fixtures.py wrote the .off from the same nodes, in the same order, with
    // Python's round-trip repr(): it equals the binary .msh exactly.
    assert_eq!(off.points, msh.points);
    assert_eq!(off.tets, msh.tets);
    assert_eq!(off.fields.len(), 1);
    assert_eq!(off.fields[0].name, "scalar");
    assert_eq!(
        off.fields[0].values,
        msh.field("temperature").unwrap().values
    );
    assert!(has_note(&off.report.notes, "tetra .off"));
}

const OFF4: &str =
    "4 1\n0.0 0.0 0.0 1.0\n1.0 0.0 0.0 2.0\n0.0 1.0 0.0 3.0\n0.0 0.0 1.0 4.0\n0 1 2 3\n";

#[test]
fn bad_off_files_name_the_line() {
    let bad = |name: &str, text: &str| load_err(name, text.as_bytes()).1;
    let e = bad(
        "garbage.off",
        &OFF4.replace("0.0 1.0 0.0 3.0", "0.0 one 0.0 3.0"),
    );
    assert_eq!(e.place, "line 4", "{e}");
    assert!(
        e.problem.contains("point 2: \"one\" is not a number"),
        "{e}"
    );
    let e = bad("short.off", &OFF4[..OFF4.find("0.0 0.0 1.0 4.0").unwrap()]);
    assert_eq!(e.place, "line 5", "{e}");
    assert!(e.problem.contains("ends after 3 of 4 points"), "{e}");
    let e = bad("short_tets.off", &OFF4.replace("4 1\n", "4 2\n"));
    assert_eq!(e.place, "line 7", "{e}");
    assert!(e.problem.contains("ends after 1 of 2 tets"), "{e}");
    let e = bad(
        "few_values.off",
        &OFF4.replace("1.0 0.0 0.0 2.0", "1.0 0.0 0.0"),
    );
    assert_eq!(e.place, "line 3", "{e}");
    assert!(
        e.problem
            .contains("point 1: expected 4 values (x y z scalar), found 3"),
        "{e}"
    );
    let e = bad("trailing.off", &format!("{OFF4}\n# more\n1 2 3 0\n"));
    assert_eq!(e.place, "line 9", "{e}");
    assert!(
        e.problem.contains("trailing data after 1 tets at line 9"),
        "{e}"
    );
    let e = bad("range.off", &OFF4.replace("0 1 2 3", "0 1 2 7"));
    assert_eq!(e.place, "line 6", "{e}");
    assert!(
        e.problem.contains("tet 0: point index 7 is out of range"),
        "{e}"
    );
    let e = bad("huge.off", "123456789012345 1\n0 0 0 0\n");
    assert_eq!(e.place, "line 1", "{e}");
    assert!(
        e.problem.contains("point count 123456789012345 cannot fit"),
        "{e}"
    );
    let e = bad("header.off", "4\n");
    assert!(e.problem.contains("expected 2 values"), "{e}");
    // The smallest records, the last without its newline, still fit their counts.
    let p = scratch(
        "tight.off",
        b"4 1\n0 0 0 1\n1 0 0 2\n0 1 0 3\n0 0 1 4\n0 1 2 3",
    );
    assert_eq!(load_mesh(&p).unwrap().tets.len(), 1);
    let text = std::fs::read(fixture("off/box.off")).unwrap();
    // Every prefix that cuts before the last line is an error (a cut inside the last
    // number cannot be told from a shorter number).
    let last_line = text[..text.len() - 1]
        .iter()
        .rposition(|&c| c == b'\n')
        .unwrap();
    for cut in (0..=last_line).step_by(7) {
        let r = tetcast::mesh::readers::off::read(Path::new("x.off"), &text[..cut]);
        assert!(r.is_err(), "prefix of {cut} bytes");
    }
}

// ------------------------------------------------------------------------------------------
// The shipped demo meshes, written as .msh and .off twins (tests/data/twins.rs).

fn timed_load(p: &Path) -> TetMesh {
    let t = Instant::now();
    let r = read_raw(p).unwrap_or_else(|e| panic!("{e}"));
    let read = t.elapsed();
    let m = tetcast::mesh::build_tet_mesh(p, r).unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "{}: read {:.3} s, read + build {:.3} s",
        p.display(),
        read.as_secs_f64(),
        t.elapsed().as_secs_f64()
    );
    m
}

#[test]
fn shipped_cube_msh_and_off_twins_agree_with_the_vtu() {
    let (vtu, facts) = twins::shipped("cube");
    let radial = vtu.field("radial").expect("cube.vtu has \"radial\"");
    let dir = twins::scratch_dir("read_gmsh_off_cube");
    let (msh_path, off_path) = (dir.join("cube.msh"), dir.join("cube.off"));
    twins::write_msh(&msh_path, &vtu);
    twins::write_off(&off_path, &vtu, radial);
    let msh = timed_load(&msh_path);
    let off = timed_load(&off_path);
    assert!(has_note(&msh.report.notes, "Gmsh MSH 4.1 ASCII"));
    assert!(has_note(&off.report.notes, "tetra .off"));
    for (m, field, what) in [(&msh, "radial", "cube.msh"), (&off, "scalar", "cube.off")] {
        twins::assert_recorded(m, &facts, field, what);
        // Round-trip text: the very numbers of the .vtu, in its order.
        twins::assert_same_geometry(m, &vtu, what);
        assert_eq!(m.report.inverted_reoriented, 0, "{what}");
        let values = &m.field(field).expect(field).values;
        twins::assert_same_values(values, &radial.values, &format!("{what}: {field}"));
    }
    assert_eq!(msh.fields.len(), vtu.fields.len());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shipped_forebody_msh_twin_loads_with_the_recorded_speed_range() {
    let (vtu, facts) = twins::shipped("forebody");
    let dir = twins::scratch_dir("read_gmsh_off_forebody");
    let path = dir.join("forebody.msh");
    twins::write_msh(&path, &vtu);
    let m = timed_load(&path);
    twins::assert_recorded(&m, &facts, "speed", "forebody.msh");
    twins::assert_same_geometry(&m, &vtu, "forebody.msh");
    // `assert_recorded` compared the values' own min and max with the recorded
    // `scalar_range`; here the library's range (over the points tets use) meets the
    // extremes the solve recorded, as float32 (the .vtu stores float32).
    let speed = m.field("speed").expect("forebody.msh has \"speed\"");
    let (lo, hi) = m.field_range(speed);
    let recorded = &facts["solve"];
    let solve = |k: &str| {
        recorded[k]
            .as_f64()
            .unwrap_or_else(|| panic!("no solve.{k}"))
    };
    assert_eq!(
        (lo, hi),
        (
            twins::to_f32(solve("speed_min")),
            twins::to_f32(solve("speed_max"))
        )
    );
    // A speed is a norm, and the flow moves everywhere but not uniformly.
    assert!(0.0 < lo && lo < hi, "{lo} {hi}");
    let written = &vtu
        .field("speed")
        .expect("forebody.vtu has \"speed\"")
        .values;
    twins::assert_same_values(&speed.values, written, "forebody.msh: speed");
    let _ = std::fs::remove_dir_all(&dir);
}
