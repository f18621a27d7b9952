//! The demo meshes the project ships (`data/NAME.vtu`, with their generator's recorded
//! facts in `data/NAME.json`) and writers of their twins in the other formats tetcast
//! reads, so that the readers are checked at full size on every clone: Gmsh 4.1 ASCII
//! `.msh`, tetra `.off` and legacy binary `.vtk`. Test code, not a fixture: included by
//! tests/read_vtk.rs, tests/read_gmsh_off.rs and tests/cli.rs with
//! `#[path = "data/twins.rs"] mod twins;`.
//!
//! The shipped `.vtu` files hold float32 points and fields (the generator's float64
//! values rounded, [`to_f32`]). The text twins print every number in Rust's shortest
//! round-trip form and the legacy twin stores float32, as VTK wrote the shared data's
//! `.bin.vtk` files: either way a reader must give back exactly the `.vtu`'s values.

use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use tetcast::mesh::{load_mesh, Field, TetMesh};

/// `data/NAME.vtu` loaded and `data/NAME.json` parsed. Both ship with the project: a
/// missing or unreadable one is a failure, never a skip.
pub fn shipped(name: &str) -> (TetMesh, Value) {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    let mesh_path = data.join(format!("{name}.vtu"));
    let mesh = load_mesh(&mesh_path)
        .unwrap_or_else(|e| panic!("the shipped mesh {} must load: {e}", mesh_path.display()));
    let facts_path = data.join(format!("{name}.json"));
    let text = std::fs::read_to_string(&facts_path).unwrap_or_else(|e| {
        panic!(
            "the shipped facts {} must be readable: {e}",
            facts_path.display()
        )
    });
    let facts: Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} is not JSON: {e}", facts_path.display()));
    // The very file the facts were recorded for (its size; the sha256 is not checked).
    let bytes = std::fs::metadata(&mesh_path).map(|m| m.len()).ok();
    let recorded = facts["files"][format!("{name}.vtu")]["bytes"].as_u64();
    assert!(
        recorded.is_some() && bytes == recorded,
        "{}: {bytes:?} bytes, the facts record {recorded:?}",
        mesh_path.display()
    );
    (mesh, facts)
}

/// The name of the field whose facts are recorded.
pub fn scalar_name(facts: &Value) -> &str {
    facts["scalar_name"]
        .as_str()
        .expect("the recorded facts name the scalar")
}

/// `mesh` has the counts recorded in `facts`; the recorded bounds, and the recorded
/// scalar's range on its field `scalar`, as float32 (the shipped files store float32, so
/// these are exact); and the recorded total volume to 1e-6 (float32 points, and a sum in
/// another order).
pub fn assert_recorded(mesh: &TetMesh, facts: &Value, scalar: &str, what: &str) {
    let count = |key: &str| {
        facts[key]
            .as_u64()
            .unwrap_or_else(|| panic!("the recorded facts lack the count \"{key}\""))
    };
    assert_eq!(mesh.tets.len() as u64, count("tets"), "{what}: tets");
    assert_eq!(mesh.points.len() as u64, count("points"), "{what}: points");
    let (lo, hi) = mesh.bounds();
    for axis in 0..3 {
        let (b0, b1) = (
            fact_at(facts, "bounds", 2 * axis),
            fact_at(facts, "bounds", 2 * axis + 1),
        );
        assert!(
            lo[axis] == to_f32(b0) && hi[axis] == to_f32(b1),
            "{what}: axis {axis} spans {}..{}, recorded {b0}..{b1}",
            lo[axis],
            hi[axis]
        );
    }
    let field = mesh
        .field(scalar)
        .unwrap_or_else(|| panic!("{what}: no field \"{scalar}\""));
    let (min, max) = min_max(&field.values);
    let (r0, r1) = (
        fact_at(facts, "scalar_range", 0),
        fact_at(facts, "scalar_range", 1),
    );
    assert!(
        min == to_f32(r0) && max == to_f32(r1),
        "{what}: {scalar} spans {min}..{max}, recorded {r0}..{r1}"
    );
    let volume: f64 = (0..mesh.tets.len()).map(|t| mesh.tet_volume(t)).sum();
    let recorded = fact(facts, "total_volume");
    assert!(
        (volume - recorded).abs() <= 1e-6 * recorded,
        "{what}: volume {volume}, recorded {recorded}"
    );
}

/// A recorded fact as a number (panics if `facts` lacks it).
pub fn fact(facts: &Value, key: &str) -> f64 {
    facts[key]
        .as_f64()
        .unwrap_or_else(|| panic!("the recorded facts lack the number \"{key}\""))
}

/// The `i`-th entry of a recorded list of numbers (`bounds`, `scalar_range`).
pub fn fact_at(facts: &Value, key: &str, i: usize) -> f64 {
    facts[key][i]
        .as_f64()
        .unwrap_or_else(|| panic!("the recorded facts lack \"{key}\"[{i}]"))
}

/// The value as float32 and back: what the shipped files and the legacy twin store.
pub fn to_f32(x: f64) -> f64 {
    x as f32 as f64
}

/// `(min, max)` of a field's values, computed here rather than by `TetMesh::field_range`.
pub fn min_max(values: &[f64]) -> (f64, f64) {
    values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

/// A scratch folder of this test, emptied first.
pub fn scratch_dir(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("twins-{test}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir)
        .unwrap_or_else(|e| panic!("scratch folder {}: {e}", dir.display()));
    dir
}

fn write(path: &Path, bytes: &[u8]) {
    std::fs::write(path, bytes).unwrap_or_else(|e| panic!("writing {}: {e}", path.display()));
}

/// Gmsh 4.1 ASCII: one volume entity, nodes tagged 1..N in point order, one block of
/// 4-node tets (Gmsh's tet node order is VTK's), every field as a `$NodeData` section.
pub fn write_msh(path: &Path, mesh: &TetMesh) {
    let (lo, hi) = mesh.bounds();
    let (n, t) = (mesh.points.len(), mesh.tets.len());
    let mut s = String::with_capacity(64 * (n + t));
    s.push_str("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
    let _ = writeln!(
        s,
        "$Entities\n0 0 0 1\n1 {} {} {} {} {} {} 0 0\n$EndEntities",
        lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
    );
    let _ = writeln!(s, "$Nodes\n1 {n} 1 {n}\n3 1 0 {n}");
    for tag in 1..=n {
        let _ = writeln!(s, "{tag}");
    }
    for p in &mesh.points {
        let _ = writeln!(s, "{} {} {}", p.x, p.y, p.z);
    }
    let _ = writeln!(s, "$EndNodes\n$Elements\n1 {t} 1 {t}\n3 1 4 {t}");
    for (i, [a, b, c, d]) in mesh.tets.iter().enumerate() {
        let _ = writeln!(s, "{} {} {} {} {}", i + 1, a + 1, b + 1, c + 1, d + 1);
    }
    s.push_str("$EndElements\n");
    for field in &mesh.fields {
        // One string tag (the name), one real tag (the time), three integer tags (the
        // time step, the component count, the number of entries).
        let _ = writeln!(s, "$NodeData\n1\n\"{}\"\n1\n0\n3\n0\n1\n{n}", field.name);
        for (i, v) in field.values.iter().enumerate() {
            let _ = writeln!(s, "{} {v}", i + 1);
        }
        s.push_str("$EndNodeData\n");
    }
    write(path, s.as_bytes());
}

/// Tetra `.off`: `n_points n_tets`, `x y z scalar` per point, four 0-based indices per tet.
pub fn write_off(path: &Path, mesh: &TetMesh, field: &Field) {
    let mut s = String::with_capacity(64 * (mesh.points.len() + mesh.tets.len()));
    let _ = writeln!(s, "{} {}", mesh.points.len(), mesh.tets.len());
    for (p, v) in mesh.points.iter().zip(&field.values) {
        let _ = writeln!(s, "{} {} {} {v}", p.x, p.y, p.z);
    }
    for [a, b, c, d] in &mesh.tets {
        let _ = writeln!(s, "{a} {b} {c} {d}");
    }
    write(path, s.as_bytes());
}

/// Legacy VTK 4.2, BINARY (big-endian): float32 points, CELLS as counts and indices,
/// CELL_TYPES 10 (tetra), every field as float32 point SCALARS.
pub fn write_vtk_binary(path: &Path, mesh: &TetMesh, title: &str) {
    let (n, t) = (mesh.points.len(), mesh.tets.len());
    let mut b = Vec::with_capacity(12 * n + 24 * t + 4 * n * mesh.fields.len() + 512);
    let f32s = |b: &mut Vec<u8>, values: &mut dyn Iterator<Item = f64>| {
        for v in values {
            b.extend_from_slice(&(v as f32).to_be_bytes());
        }
    };
    b.extend_from_slice(
        format!("# vtk DataFile Version 4.2\n{title}\nBINARY\nDATASET UNSTRUCTURED_GRID\n")
            .as_bytes(),
    );
    b.extend_from_slice(format!("POINTS {n} float\n").as_bytes());
    f32s(&mut b, &mut mesh.points.iter().flat_map(|p| p.to_array()));
    b.extend_from_slice(format!("\nCELLS {t} {}\n", 5 * t).as_bytes());
    for tet in &mesh.tets {
        b.extend_from_slice(&4i32.to_be_bytes());
        for &v in tet {
            b.extend_from_slice(&(v as i32).to_be_bytes());
        }
    }
    b.extend_from_slice(format!("\nCELL_TYPES {t}\n").as_bytes());
    for _ in 0..t {
        b.extend_from_slice(&10i32.to_be_bytes());
    }
    b.extend_from_slice(format!("\nPOINT_DATA {n}\n").as_bytes());
    for field in &mesh.fields {
        b.extend_from_slice(
            format!("SCALARS {} float 1\nLOOKUP_TABLE default\n", field.name).as_bytes(),
        );
        f32s(&mut b, &mut field.values.iter().copied());
        b.push(b'\n');
    }
    write(path, &b);
}

/// `a == b` element by element, or a panic naming the first difference (the lists are too
/// long to print).
pub fn assert_same<T: PartialEq + std::fmt::Debug>(a: &[T], b: &[T], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    if let Some(i) = (0..a.len()).find(|&i| a[i] != b[i]) {
        panic!(
            "{what}: the first difference is at {i}: {:?} vs {:?}",
            a[i], b[i]
        );
    }
}

/// The same points (exactly) and tets, in the same order.
pub fn assert_same_geometry(a: &TetMesh, b: &TetMesh, what: &str) {
    assert_same(&a.points, &b.points, &format!("{what}: points"));
    assert_same(&a.tets, &b.tets, &format!("{what}: tets"));
}

/// The same values bit for bit.
pub fn assert_same_values(a: &[f64], b: &[f64], what: &str) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_same(&bits(a), &bits(b), what);
}
