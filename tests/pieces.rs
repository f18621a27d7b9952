//! `--partitions pieces` (src/partition/pieces.rs): the pieces of a `.pvtu`, ghost cells
//! dropped, are the parts. Fixtures are written here: a Kuhn grid cut by coordinate into
//! 2 and 4 pieces, each with one layer of ghost cells (`vtkGhostType`) and its own point
//! copies, odd pieces with their points in reverse order (a solver's local numbering, so
//! that the pieces' ids disagree). In one process and under `mpiexec -n 2` / `-n 4` the
//! image is the one-part image of the whole mesh to max abs ≤ 1e-4 (termination off);
//! the ranks' globals, reduced from the pieces, are the merged mesh's bit for bit; a
//! rank's part is the in-process part; the errors name the file and the numbers. The MPI
//! tests need the `mpi` feature (CI enables it) and MPICH's `mpiexec`: its absence is a
//! failure, as in tests/mpi_render.rs.

mod support;

use std::path::{Path, PathBuf};
use tetcast::gpu::renderer::PartGlobals;
use tetcast::mesh::generate::{generate_raw, GridParams, MeshKind};
use tetcast::mesh::pvtu_writer::write_pvtu;
use tetcast::mesh::readers::read_raw;
use tetcast::mesh::vtu_writer::write_vtu;
use tetcast::mesh::{load_mesh, RawCells, RawMesh};
use tetcast::partition::pieces::{load_piece, load_pieces, Extent};
use tetcast::partition::subdomain::split;
use tetcast::topology::Topology;

/// A folder of the test `test` (tests may share a process).
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir()
        .join(format!("tetcast-pieces-{}", std::process::id()))
        .join(test);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// The grid: 10 × 8 × 6 cubes of 6 tets over an off-centre box.
fn grid() -> RawMesh {
    let mut params = GridParams::new(MeshKind::Kuhn, [10, 8, 6]);
    params.bounds = (
        glam::DVec3::new(-1.0, -0.8, -0.5),
        glam::DVec3::new(1.5, 1.0, 0.7),
    );
    generate_raw(&params).expect("grid")
}

/// Piece of each cell of `raw` by its centroid: x < 0.1, and with 4 pieces y < 0.3 too.
fn pieces_by_coordinate(raw: &RawMesh, pieces: u32) -> Vec<u32> {
    (0..raw.cells.len())
        .map(|c| {
            let nodes = raw.cells.cell(c);
            let mean = |k: usize| {
                nodes
                    .iter()
                    .map(|&v| raw.points[v as usize][k])
                    .sum::<f64>()
                    / nodes.len() as f64
            };
            let x = u32::from(mean(0) >= 0.1);
            let y = u32::from(mean(1) >= 0.3);
            if pieces == 2 {
                x
            } else {
                x + 2 * y
            }
        })
        .collect()
}

/// `raw` with its points in reverse order.
fn reversed(raw: RawMesh) -> RawMesh {
    let n = raw.points.len() as u64;
    let mut cells = RawCells::default();
    for c in 0..raw.cells.len() {
        let nodes: Vec<u64> = raw.cells.cell(c).iter().map(|&v| n - 1 - v).collect();
        cells.push(raw.cells.types[c], &nodes);
    }
    let mut out = raw.clone();
    out.points.reverse();
    for a in &mut out.point_arrays {
        let k = a.components;
        a.values = a.values.chunks(k).rev().flatten().copied().collect();
    }
    out.cells = cells;
    out
}

/// Writes the whole grid (`grid.vtu`) once and `grid{pieces}.pvtu`; returns their paths.
fn fixture(test: &str, pieces: u32) -> (PathBuf, PathBuf) {
    let dir = scratch(test);
    let raw = grid();
    let whole = dir.join("grid.vtu");
    write_vtu(&whole, &raw).expect("whole grid");
    let pvtu = dir.join(format!("grid{pieces}.pvtu"));
    let files = write_pvtu(
        &pvtu,
        &raw,
        &pieces_by_coordinate(&raw, pieces),
        pieces as usize,
    )
    .expect("pieces");
    for file in files.iter().skip(1).step_by(2) {
        let piece = read_raw(file).expect("piece");
        write_vtu(file, &reversed(piece)).expect("reversed piece");
    }
    (whole, pvtu)
}

fn camera_file(test: &str, name: &str, json: &str) -> String {
    let path = scratch(test).join(name);
    std::fs::write(&path, json).unwrap();
    path.display().to_string()
}

/// The views: the default orbit, an axis view and an eye inside piece 1 looking across
/// the cuts; with the `linear` field for the last.
fn views(test: &str) -> Vec<(&'static str, Vec<String>)> {
    let axis = camera_file(
        test,
        "axis.json",
        r#"{"position": [0.25, -6, 0.1], "focal_point": [0.25, 0.1, 0.1], "up": [0, 0, 1],
            "parallel": true, "parallel_scale": 1.0}"#,
    );
    let inside = camera_file(
        test,
        "inside.json",
        r#"{"position": [0.6, -0.5, 0.2], "focal_point": [-0.5, 0.5, 0.0], "up": [0, 0, 1],
            "view_angle": 70}"#,
    );
    vec![
        ("orbit", vec![]),
        ("axis", vec!["--camera".into(), axis]),
        (
            "eye inside",
            vec!["--camera".into(), inside, "--field".into(), "linear".into()],
        ),
    ]
}

/// Runs `tetcast render MESH` (under `mpiexec -n ranks` when ranks > 1) with `args`;
/// returns (success, stderr).
fn render(ranks: u32, mesh: &Path, out: &Path, args: &[String]) -> (bool, String) {
    let mut cmd = support::tetcast_on_ranks(ranks);
    cmd.arg("render")
        .arg(mesh)
        .args(["--size", "40x40", "--termination", "1", "-o"])
        .arg(out)
        .args(args)
        .env("LP_NUM_THREADS", "1");
    let o = cmd
        .output()
        .expect("mpiexec must be installed (Debian: mpich)");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn render_ok(ranks: u32, mesh: &Path, out: &Path, args: &[String]) -> String {
    let (ok, err) = render(ranks, mesh, out, args);
    assert!(ok, "{ranks} ranks {} {args:?}: {err}", mesh.display());
    err
}

fn max_abs(a: &Path, b: &Path) -> f32 {
    // The film module's comparison, the one every image check uses.
    tetcast::film::compare_files(a, b)
        .expect("comparable images")
        .max_abs as f32
}

fn globals_line(stderr: &str) -> String {
    stderr
        .lines()
        .find(|l| l.starts_with("globals: "))
        .unwrap_or_else(|| panic!("no globals line: {stderr}"))
        .to_string()
}

fn pieces_args(view: &[String], extra: &[&str]) -> Vec<String> {
    let mut args = view.to_vec();
    args.extend(["--partitions", "pieces", "-v"].map(String::from));
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

/// Renders every view of the whole grid in one part, and of `pvtu` with its pieces on
/// `ranks` ranks (1: in process); checks the images and returns the globals lines.
fn check_pieces(test: &str, pieces: u32, ranks: u32) -> Vec<String> {
    let (whole, pvtu) = fixture(test, pieces);
    let dir = scratch(test);
    let mut lines = Vec::new();
    for (name, view) in views(test) {
        let tag = name.replace(' ', "_");
        let single = dir.join(format!("{tag}-whole.npy"));
        render_ok(1, &whole, &single, &view);
        let out = dir.join(format!("{tag}-{pieces}-on-{ranks}.npy"));
        let stats = dir.join(format!("{tag}-{pieces}-on-{ranks}.json"));
        let err = render_ok(
            ranks,
            &pvtu,
            &out,
            &pieces_args(&view, &["--stats", stats.to_str().unwrap()]),
        );
        let d = max_abs(&out, &single);
        println!("{name}: {pieces} pieces on {ranks} rank(s): max abs {d:.2e} vs one part");
        assert!(d <= 1e-4, "{name}: {pieces} pieces, {ranks} ranks: {d:.2e}");
        assert!(err.contains("the file's"), "{err}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(json["partitioner"], "pieces");
        assert_eq!(json["partitions"].as_u64(), Some(pieces as u64));
        assert_eq!(json["step_cap_hits"].as_u64(), Some(0));
        let tets: u64 = json["parts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["tets"].as_u64().unwrap())
            .sum();
        assert_eq!(tets, 10 * 8 * 6 * 6, "every tet once: the ghosts dropped");
        lines.push(globals_line(&err));
    }
    lines
}

#[test]
fn pieces_in_one_process_give_the_one_part_image() {
    for pieces in [2, 4] {
        check_pieces("one-process", pieces, 1);
    }
}

/// The globals a rank computes from the pieces' reduced extents are the merged mesh's,
/// bit for bit, and each rank's part is the in-process part, point for point; a piece
/// is read without the others.
#[test]
fn a_piece_alone_is_its_part_and_the_pieces_give_the_whole_globals() {
    for pieces in [2, 4] {
        let (_, pvtu) = fixture("globals", pieces);
        let (mesh, partition) = load_pieces(&pvtu).expect("pieces");
        assert_eq!(partition.parts, pieces as usize);
        let whole = PartGlobals::of(&mesh);
        let bits = |g: PartGlobals| {
            (
                g.origin.to_array().map(f64::to_bits),
                g.base_dt.to_bits(),
                g.step_cap,
                g.radius.to_bits(),
            )
        };
        // The plain merged read (file order) has the same globals.
        assert_eq!(
            bits(PartGlobals::of(&load_mesh(&pvtu).unwrap())),
            bits(whole)
        );
        let topology = Topology::build(&mesh);
        let subdomains = split(&mesh, &topology, &partition);
        let mut extent: Option<Extent> = None;
        for (k, sub) in subdomains.iter().enumerate() {
            let (part, n) = load_piece(&pvtu, k).expect("piece");
            assert_eq!(n, pieces as usize);
            assert_eq!(part.points, sub.mesh.points, "piece {k}'s points");
            assert_eq!(part.tets, sub.mesh.tets, "piece {k}'s tets");
            let e = Extent::of(&part);
            extent = Some(extent.map_or(e, |x| x.combine(e)));
        }
        let e = extent.unwrap();
        let reduced = PartGlobals::of_bounds(e.lo, e.hi, e.tets as usize);
        assert_eq!(bits(reduced), bits(whole), "{pieces} pieces");
    }
    // Piece 1 of 2 reads with piece 0's file gone.
    let (_, pvtu) = fixture("globals", 2);
    let dir = scratch("globals").join("alone");
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["grid2.pvtu", "grid2_1.vtu"] {
        std::fs::copy(pvtu.with_file_name(name), dir.join(name)).unwrap();
    }
    let (part, _) = load_piece(&dir.join("grid2.pvtu"), 1).expect("piece 1 alone");
    assert!(!part.tets.is_empty());
    assert!(load_pieces(&dir.join("grid2.pvtu")).is_err());
}

#[test]
fn pieces_need_a_pvtu_and_the_gpu() {
    let (whole, pvtu) = fixture("errors", 2);
    let out = scratch("errors").join("bad.npy");
    let args = |extra: &[&str]| -> Vec<String> {
        let mut a = vec!["--partitions".to_string(), "pieces".into()];
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let (ok, err) = render(1, &whole, &out, &args(&[]));
    assert!(
        !ok && err.contains("grid.vtu") && err.contains("needs a .pvtu"),
        "{err}"
    );
    let (ok, err) = render(1, &pvtu, &out, &args(&["--backend", "cpu"]));
    assert!(!ok && err.contains("renders on the GPU"), "{err}");
    let (ok, err) = render(1, &pvtu, &out, &["--partitions".into(), "many".into()]);
    assert!(!ok && err.contains("a number of parts, or pieces"), "{err}");
    // --partitions P still means P parts, here of the merged pieces.
    let (ok, err) = render(
        1,
        &pvtu,
        &out,
        &["--partitions".into(), "3".into(), "-v".into()],
    );
    assert!(ok && err.contains("3 parts by metis"), "{err}");
}

#[cfg(feature = "mpi")]
mod mpi {
    use super::*;

    #[test]
    fn pieces_on_their_ranks_give_the_one_part_image_and_the_same_globals() {
        for pieces in [2, 4] {
            let in_process = check_pieces("mpi", pieces, 1);
            let ranks = check_pieces("mpi", pieces, pieces);
            assert_eq!(ranks, in_process, "{pieces} pieces");
        }
    }

    #[test]
    fn ranks_must_match_the_pieces() {
        let (_, pvtu) = fixture("mpi-mismatch", 4);
        let out = scratch("mpi-mismatch").join("mismatch.npy");
        let (ok, err) = render(2, &pvtu, &out, &pieces_args(&[], &[]));
        assert!(!ok, "{err}");
        assert!(
            err.contains("grid4.pvtu") && err.contains("4 pieces for 2 ranks"),
            "{err}"
        );
    }
}
