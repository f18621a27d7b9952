//! Integration tests of the VTK readers (legacy `.vtk`, `.vtu`, `.pvtu`): every variant of
//! the fixture mesh in tests/data/vtk (see make_fixtures.py there) must give the same tet
//! mesh; bad input must give a `LoadError` naming the file, the place and the problem,
//! and never a panic; the shipped demo meshes must match their recorded facts and their
//! legacy binary twins.

#[allow(dead_code)]
#[path = "data/twins.rs"]
mod twins;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tetcast::mesh::{load_mesh, LoadError, TetMesh};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/vtk")
        .join(name)
}

/// Every file of the fixture mesh, whole (23 points, 11 cells, 18 tets).
const VARIANTS: &[&str] = &[
    "legacy_2.0_ascii.vtk",
    "legacy_3.0_ascii_crlf.vtk",
    "legacy_4.2_ascii.vtk",
    "legacy_4.2_binary.vtk",
    "legacy_5.1_ascii.vtk",
    "legacy_5.1_binary.vtk",
    "legacy_5.1_vtk_binary.vtk",
    "vtu_ascii.vtu",
    "vtu_binary.vtu",
    "vtu_binary_zlib.vtu",
    "vtu_appended_base64.vtu",
    "vtu_appended_raw.vtu",
    "vtu_raw_zlib.vtu",
    "vtu_raw_zlib_blocks.vtu",
    "vtu_raw_lz4.vtu",
    "vtu_raw_lzma.vtu",
    "vtu_uint64_zlib.vtu",
    "vtu_meshio.vtu",
    "vtu_be_raw_uint64_zlib.vtu",
    "vtu_be_base64.vtu",
    "mesh.pvtu",
];

fn load(name: &str) -> TetMesh {
    load_mesh(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A point's position, quantised to 1e-6 so that float32 and float64 files agree.
type Key = [i64; 3];

fn key(p: glam::DVec3) -> Key {
    [p.x, p.y, p.z].map(|x| (x * 1e6).round() as i64)
}

/// The tets as sorted lists of corner positions, sorted: independent of point numbering.
fn tet_set(m: &TetMesh) -> Vec<[Key; 4]> {
    let mut tets: Vec<[Key; 4]> = m
        .tets
        .iter()
        .map(|t| {
            let mut c = t.map(|v| key(m.points[v as usize]));
            c.sort();
            c
        })
        .collect();
    tets.sort();
    tets
}

/// A field's values by point position (for points that tets use).
fn field_at(m: &TetMesh, name: &str) -> BTreeMap<Key, f64> {
    let f = m
        .field(name)
        .unwrap_or_else(|| panic!("no field {name}: {:?}", names(m)));
    let mut out = BTreeMap::new();
    for t in &m.tets {
        for &v in t {
            out.insert(key(m.points[v as usize]), f.values[v as usize]);
        }
    }
    out
}

fn names(m: &TetMesh) -> Vec<&str> {
    m.fields.iter().map(|f| f.name.as_str()).collect()
}

fn assert_close(a: &BTreeMap<Key, f64>, b: &BTreeMap<Key, f64>, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for ((ka, va), (kb, vb)) in a.iter().zip(b) {
        assert_eq!(ka, kb, "{what}");
        assert!(
            (va - vb).abs() <= 1e-5 * (1.0 + vb.abs()),
            "{what} at {ka:?}: {va} vs {vb}"
        );
    }
}

#[test]
fn every_variant_gives_the_same_mesh() {
    let reference = load("vtu_binary.vtu");
    assert_eq!(reference.tets.len(), 18);
    assert_eq!(reference.points.len(), 23);
    assert_eq!(reference.report.skipped_lower_dimensional, 1);
    assert_eq!(reference.report.linearised_cells, 1);
    let tets = tet_set(&reference);
    for name in VARIANTS {
        let m = load(name);
        assert_eq!(m.tets.len(), 18, "{name}");
        assert_eq!(m.points.len(), 23, "{name}");
        assert_eq!(tet_set(&m), tets, "{name}");
        for (i, p) in m.points.iter().enumerate() {
            let q = reference.points[i];
            assert!(
                (*p - q).abs().max_element() <= 1e-6,
                "{name}: point {i} {p} vs {q}"
            );
        }
        for field in [
            "temperature",
            "velocity",
            "velocity_X",
            "velocity_Y",
            "velocity_Z",
            "material",
        ] {
            assert_close(
                &field_at(&m, field),
                &field_at(&reference, field),
                &format!("{name}: field {field}"),
            );
        }
        assert_eq!(m.report.skipped_lower_dimensional, 1, "{name}");
        assert_eq!(
            m.report.unused_points, 6,
            "{name}: the tet10's midside nodes"
        );
    }
}

#[test]
fn fields_hold_the_written_values() {
    let m = load("legacy_5.1_binary.vtk");
    let t = m.field("temperature").unwrap();
    let v = m.field("velocity").unwrap();
    for (i, p) in m.points.iter().enumerate() {
        assert!((t.values[i] - (p.x + 2.0 * p.y + 3.0 * p.z)).abs() < 1e-9);
        let want = (p.y * p.y + p.x * p.x + 0.25 * p.z * p.z).sqrt();
        assert!((v.values[i] - want).abs() < 1e-5, "velocity at {p}");
    }
    // Cell "material" averaged: points only the cube's tets use get 1.
    let mat = field_at(&m, "material");
    assert_eq!(mat[&[0, 0, 0]], 1.0);
}

#[test]
fn extra_legacy_sections_are_read() {
    let m = load("legacy_3.0_ascii_crlf.vtk");
    let n = m.field("normals").expect("NORMALS are read");
    assert!(n.values.iter().all(|&x| (x - 1.0).abs() < 1e-12));
    let notes = m.report.notes.join("; ");
    assert!(notes.contains("VTK legacy 3.0 ASCII"), "{notes}");
    assert!(
        notes.contains("dataset-level FIELD data dropped"),
        "{notes}"
    );
    assert!(notes.contains("METADATA"), "{notes}");
}

#[test]
fn notes_name_the_variant() {
    for (name, want) in [
        ("legacy_2.0_ascii.vtk", "VTK legacy 2.0 ASCII"),
        ("legacy_4.2_binary.vtk", "VTK legacy 4.2 binary"),
        ("legacy_5.1_binary.vtk", "VTK legacy 5.1 binary"),
        ("legacy_5.1_ascii.vtk", "type names vtkio lacks"),
        ("vtu_ascii.vtu", "VTU ascii"),
        (
            "vtu_binary.vtu",
            "VTU inline base64, uncompressed, UInt32 headers",
        ),
        (
            "vtu_appended_base64.vtu",
            "VTU appended base64, uncompressed",
        ),
        (
            "vtu_appended_raw.vtu",
            "VTU appended raw, uncompressed, UInt32 headers",
        ),
        ("vtu_raw_zlib.vtu", "VTU appended raw, zlib, UInt32 headers"),
        ("vtu_raw_lz4.vtu", "VTU appended raw, lz4"),
        ("vtu_raw_lzma.vtu", "VTU appended raw, lzma"),
        (
            "vtu_uint64_zlib.vtu",
            "VTU appended base64, zlib, UInt64 headers",
        ),
        (
            "vtu_be_raw_uint64_zlib.vtu",
            "VTU appended raw, zlib, UInt64 headers, big-endian",
        ),
        ("mesh.pvtu", "PVTU: 2 pieces"),
    ] {
        let notes = load(name).report.notes.join("; ");
        assert!(notes.contains(want), "{name}: {notes}");
    }
}

#[test]
fn pvtu_drops_ghosts_and_welds_pieces() {
    let m = load("mesh.pvtu");
    assert_eq!(m.report.welded_points, 4, "the 4 points of the plane x = 1");
    assert_eq!(m.report.ghost_cells_dropped, 2);
    assert_eq!(m.report.duplicate_points, 0);
    let notes = m.report.notes.join("; ");
    assert!(notes.contains("2 ghost cells"), "{notes}");
    assert!(m.field("vtkGhostType").is_none());
    // The pieces keep the whole mesh's point order, so even the split is the same.
    assert_eq!(m.tets, load("vtu_binary.vtu").tets);
}

#[test]
fn pieces_of_one_vtu_are_concatenated() {
    let m = load("vtu_two_pieces.vtu");
    assert_eq!(m.points.len(), 8 + 19);
    assert_eq!(m.report.welded_points, 0);
    assert_eq!(m.report.duplicate_points, 4);
    assert_eq!(tet_set(&m), tet_set(&load("vtu_binary.vtu")));
}

// ---------------------------------------------------------------- bad input

/// Writes `bytes` as `name` in a scratch folder and loads it: it must fail.
fn load_bad(name: &str, bytes: &[u8]) -> (PathBuf, LoadError) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("read_vtk");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    match load_mesh(&path) {
        Ok(_) => panic!("{name} loaded"),
        Err(e) => {
            assert_eq!(e.file, path, "{e}");
            (path, e)
        }
    }
}

fn bytes_of(name: &str) -> Vec<u8> {
    std::fs::read(fixture(name)).unwrap()
}

/// The fixture with the first `from` replaced by `to` (bytes: binary files too).
fn replaced(name: &str, from: &str, to: &str) -> Vec<u8> {
    let b = bytes_of(name);
    let at = find(&b, from.as_bytes());
    [&b[..at], to.as_bytes(), &b[at + from.len()..]].concat()
}

fn find(hay: &[u8], needle: &[u8]) -> usize {
    hay.windows(needle.len())
        .position(|w| w == needle)
        .unwrap_or_else(|| panic!("no {needle:?}"))
}

#[test]
fn truncated_legacy_files_are_refused() {
    let b = bytes_of("legacy_4.2_ascii.vtk");
    let (_, e) = load_bad("trunc_ascii.vtk", &b[..find(&b, b"1.5 0.5")]);
    assert_eq!(e.place, "POINTS header, line 5");
    assert!(e.problem.contains("69 cannot fit"), "{e}");
    assert!(e.problem.contains("truncated"), "{e}");
    // Cut inside the last values: enough bytes remain for the count, the values do not.
    let b = bytes_of("legacy_5.1_ascii.vtk");
    let (_, e) = load_bad(
        "trunc_ascii2.vtk",
        &b[..find(&b, b"1.0499999523162842 -3.0499")],
    );
    assert!(
        e.place.starts_with("FIELD array \"velocity\" data, line"),
        "{e}"
    );
    assert!(e.problem.contains("ends after 63 of the 69 values"), "{e}");

    let b = bytes_of("legacy_4.2_binary.vtk");
    let (_, e) = load_bad("trunc_binary.vtk", &b[..find(&b, b"CELLS") + 40]);
    assert!(e.place.starts_with("CELLS header, byte"), "{e}");
    assert!(e.problem.contains("cannot fit"), "{e}");
}

#[test]
fn wrong_and_huge_counts_are_refused() {
    let (_, e) = load_bad(
        "wrong_count.vtk",
        &replaced("legacy_4.2_ascii.vtk", "POINTS 23", "POINTS 24"),
    );
    assert!(
        e.problem
            .contains("72 values declared, but only 69 come before \"CELLS\""),
        "{e}"
    );

    for name in ["legacy_4.2_ascii.vtk", "legacy_4.2_binary.vtk"] {
        let (_, e) = load_bad(
            &format!("huge_{name}"),
            &replaced(name, "POINTS 23 float", "POINTS 999999999999 float"),
        );
        let place = if name.contains("binary") {
            "POINTS header, byte 71"
        } else {
            "POINTS header, line 5"
        };
        assert_eq!(e.place, place, "{e}");
        assert!(e.problem.contains("cannot fit"), "{e}");
    }
    let (_, e) = load_bad(
        "huge_cells.vtk",
        &replaced(
            "legacy_5.1_binary.vtk",
            "CELLS 12 56",
            "CELLS 4000000000 56",
        ),
    );
    assert!(e.problem.contains("cannot fit"), "{e}");

    let (_, e) = load_bad(
        "huge.vtu",
        &replaced(
            "vtu_raw_zlib.vtu",
            "NumberOfPoints=\"23\"",
            "NumberOfPoints=\"99999999999999\"",
        ),
    );
    assert!(e.place.starts_with("DataArray \"Points\""), "{e}");
    let (_, e) = load_bad(
        "huge_raw.vtu",
        &replaced(
            "vtu_appended_raw.vtu",
            "NumberOfCells=\"11\"",
            "NumberOfCells=\"999999999\"",
        ),
    );
    assert!(e.place.starts_with("DataArray \"offsets\""), "{e}");
    assert!(e.problem.contains("expected 7999999992"), "{e}");
    // Counts at the very top of the range must not overflow anything.
    let max = u64::MAX.to_string();
    for (name, from, to) in [
        (
            "vtu_raw_zlib.vtu",
            "NumberOfCells=\"11\"",
            format!("NumberOfCells=\"{max}\""),
        ),
        (
            "vtu_raw_lz4.vtu",
            "NumberOfPoints=\"23\"",
            format!("NumberOfPoints=\"{max}\""),
        ),
        (
            "legacy_5.1_binary.vtk",
            "CELLS 12 56",
            format!("CELLS {max} {max}"),
        ),
        (
            "legacy_4.2_ascii.vtk",
            "CELL_DATA 11",
            format!("CELL_DATA {max}"),
        ),
    ] {
        let (_, e) = load_bad(&format!("max_{name}"), &replaced(name, from, &to));
        assert!(!e.problem.is_empty(), "{e}");
    }
}

#[test]
fn unknown_data_types_are_refused() {
    let (_, e) = load_bad(
        "type.vtk",
        &replaced(
            "legacy_4.2_ascii.vtk",
            "SCALARS temperature double",
            "SCALARS temperature quad",
        ),
    );
    assert_eq!(e.place, "SCALARS header, line 46");
    assert!(e.problem.contains("unknown data type \"quad\""), "{e}");
    let (_, e) = load_bad(
        "type.vtu",
        &replaced("vtu_ascii.vtu", "type=\"Float64\"", "type=\"Float65\""),
    );
    assert!(
        e.place.starts_with("DataArray \"temperature\", line 6"),
        "{e}"
    );
    assert!(e.problem.contains("unknown data type \"Float65\""), "{e}");
}

#[test]
fn bad_encodings_are_refused() {
    let b = replaced("vtu_binary.vtu", "uAAAAAAAAAAA", "u!#AAAAAAAAA");
    let (_, e) = load_bad("base64.vtu", &b);
    assert!(e.problem.contains("invalid base64"), "{e}");

    let mut b = bytes_of("vtu_raw_zlib.vtu");
    let at = find(&b, b"<AppendedData");
    let at = at + find(&b[at..], b"_") + 1 + 16; // past the first array's 4 header words
    b[at..at + 8].fill(0x5A);
    let (_, e) = load_bad("zlib.vtu", &b);
    assert!(e.place.starts_with("DataArray \"temperature\""), "{e}");
    assert!(e.problem.contains("compressed block 0: zlib"), "{e}");
    assert!(e.problem.contains("(byte "), "{e}");

    let b = bytes_of("vtu_appended_raw.vtu");
    let (_, e) = load_bad("trunc_raw.vtu", &b[..b.len() - 200]);
    assert!(e.problem.contains("truncated"), "{e}");
}

#[test]
fn malformed_xml_is_refused() {
    let (_, e) = load_bad(
        "xml.vtu",
        &replaced("vtu_ascii.vtu", "</Points>", "</Pointz>"),
    );
    assert_eq!(e.place, "line 64", "{e}");
    assert!(e.problem.contains("malformed XML"), "{e}");
    let (_, e) = load_bad(
        "xml_quote.vtu",
        &replaced("vtu_ascii.vtu", "Name=\"material\"", "Name=\"material"),
    );
    assert_eq!(e.place, "line 36", "{e}");
    let b = bytes_of("vtu_ascii.vtu");
    let (_, e) = load_bad("xml_trunc.vtu", &b[..b.len() / 2]);
    assert!(
        e.problem.contains("malformed XML") || e.problem.contains("truncated"),
        "{e}"
    );
    let (_, e) = load_bad(
        "xml.pvtu",
        b"<VTKFile type=\"PUnstructuredGrid\"><Piece Source=\"x.vtu\">",
    );
    assert_eq!(e.place, "Piece Source=\"x.vtu\"");
    assert!(e.problem.contains("cannot read"), "{e}");
    let (_, e) = load_bad(
        "xml2.pvtu",
        b"<VTKFile type=\"PUnstructuredGrid\"><Piece Source=\"x.vtu\"/></VTKFil>",
    );
    assert!(e.problem.contains("malformed XML"), "{e}");
}

#[test]
fn lzma_is_read() {
    let m = load("vtu_raw_lzma.vtu");
    assert_eq!(tet_set(&m), tet_set(&load("vtu_binary.vtu")));
    let mut b = bytes_of("vtu_raw_lzma.vtu");
    let at = find(&b, b"vtkLZMA");
    b[at..at + 7].copy_from_slice(b"vtkZSTD");
    let (_, e) = load_bad("compressor.vtu", &b);
    assert!(
        e.problem.contains("not supported") && e.problem.contains("zlib"),
        "{e}"
    );
}

/// Truncations and byte changes at many places in every fixture: each load must return
/// (Ok or a `LoadError`), never panic; vtkio's panic guard must never fire.
#[test]
fn damaged_files_never_panic() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("read_vtk_damage");
    std::fs::create_dir_all(&dir).unwrap();
    for name in VARIANTS.iter().filter(|n| !n.ends_with(".pvtu")) {
        let good = bytes_of(name);
        let path = dir.join(name);
        let check = |bytes: &[u8]| {
            std::fs::write(&path, bytes).unwrap();
            if let Err(e) = load_mesh(&path) {
                assert!(!e.problem.contains("panicked"), "{e}");
                assert_eq!(e.file, path);
            }
        };
        for cut in (0..good.len()).step_by(7) {
            check(&good[..cut]);
        }
        for at in (0..good.len()).step_by(5) {
            for v in [0u8, b'9', 0xFF] {
                let mut b = good.clone();
                b[at] = v;
                check(&b);
            }
        }
    }
}

// ---------------------------------------------------------------- the shipped meshes

/// The shipped demo meshes (data/*.vtu) report the counts, bounds and scalar range their
/// generator recorded in data/*.json, and their legacy binary twins (float32, written
/// by tests/data/twins.rs) read back as the very same mesh.
#[test]
fn shipped_meshes_match_their_recorded_facts_and_binary_twins() {
    let dir = twins::scratch_dir("read_vtk");
    for name in ["cube", "forebody"] {
        let (vtu, facts) = twins::shipped(name);
        let scalar = twins::scalar_name(&facts);
        twins::assert_recorded(&vtu, &facts, scalar, &format!("{name}.vtu"));
        let path = dir.join(format!("{name}.bin.vtk"));
        twins::write_vtk_binary(&path, &vtu, name);
        let t = Instant::now();
        let twin = load_mesh(&path).unwrap_or_else(|e| panic!("{e}"));
        eprintln!(
            "{name}.bin.vtk: loaded in {:.3} s",
            t.elapsed().as_secs_f64()
        );
        twins::assert_recorded(&twin, &facts, scalar, &format!("{name}.bin.vtk"));
        twins::assert_same_geometry(&twin, &vtu, &format!("{name}.bin.vtk"));
        assert_eq!(names(&twin), names(&vtu), "{name}");
        for (f, g) in vtu.fields.iter().zip(&twin.fields) {
            twins::assert_same_values(&g.values, &f.values, &format!("{name}: {}", f.name));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
