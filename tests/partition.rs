//! Partitioning the tet dual graph (METIS k-way, recursive coordinate bisection) on
//! generated meshes and on the meshes in `data/`: validity, balance, determinism, the
//! statistics against counts made independently, and `tetcast partition` end to end.
//!
//! Balance bounds: RCB gives every part ⌊n/P⌋ or ⌈n/P⌉ tets; METIS runs with a 3 %
//! imbalance tolerance, and the test allows its largest part up to 3 % over the mean
//! (plus one tet for rounding) and its smallest down to 5 % under (METIS bounds only
//! the heaviest part; measured here: 0.971–1.017 × the mean on the 9³ grids at P ≤ 16,
//! within 0.01 % on the shipped meshes at P = 4 and 8).

mod support;

use serde_json::Value;
use std::path::{Path, PathBuf};
use support::tetcast;
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::mesh::TetMesh;
use tetcast::partition::{
    partition, DualGraph, Partition, PartitionError, PartitionStats, Partitioner,
};
use tetcast::topology::Topology;

const METIS_MAX_OVER_MEAN: f64 = 1.03;
const METIS_MIN_OVER_MEAN: f64 = 0.95;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("partition");
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir.join(name)
}

fn grid(kind: MeshKind, n: usize) -> (TetMesh, Topology) {
    let mesh = generate(&GridParams::new(kind, [n, n, n])).expect("grid");
    let topology = Topology::build(&mesh);
    (mesh, topology)
}

/// Interior faces whose two tets lie in different parts, counted from the unique faces
/// (`tet_faces`), not from the neighbour lists the statistics use.
fn cut_interior_faces(topology: &Topology, part_of: &[u32]) -> usize {
    let mut sharers: Vec<Vec<u32>> = vec![Vec::new(); topology.face_count()];
    for (t, faces) in topology.tet_faces.iter().enumerate() {
        for &f in faces {
            sharers[f as usize].push(t as u32);
        }
    }
    sharers
        .iter()
        .filter(|s| s.len() == 2 && part_of[s[0] as usize] != part_of[s[1] as usize])
        .count()
}

/// Every check that holds for any valid partition, with `label` in the messages.
fn check_partition(label: &str, mesh: &TetMesh, topology: &Topology, p: &Partition) {
    let n = mesh.tets.len();
    assert_eq!(p.part_of.len(), n, "{label}");
    assert!(
        p.part_of.iter().all(|&x| (x as usize) < p.parts),
        "{label}: a part id out of range"
    );
    let counts = p.counts();
    assert!(
        counts.iter().all(|&c| c > 0),
        "{label}: empty part {counts:?}"
    );

    let stats = PartitionStats::gather(mesh, topology, p);
    assert_eq!(stats.parts, p.parts, "{label}");
    assert_eq!(stats.elements.per_part, counts, "{label}");
    assert_eq!(stats.elements.total, n, "{label}");
    let fraction_sum: f64 = stats.volume.fraction.iter().sum();
    assert!(
        (fraction_sum - 1.0).abs() < 1e-12,
        "{label}: volume fractions sum to {fraction_sum}"
    );
    let volume: f64 = (0..n).map(|t| mesh.tet_volume(t).abs()).sum();
    assert!(
        (stats.volume.total - volume).abs() <= 1e-12 * volume,
        "{label}: volume {} vs {volume}",
        stats.volume.total
    );
    let cut = cut_interior_faces(topology, &p.part_of);
    assert_eq!(stats.cut_faces.total % 2, 0, "{label}");
    assert_eq!(stats.cut_faces.total, 2 * cut, "{label}");
    assert_eq!(stats.total_cut_faces, cut, "{label}");
    assert_eq!(
        stats.exterior_faces.total,
        topology.exterior_faces.len(),
        "{label}"
    );
    if p.parts == 1 {
        assert_eq!(cut, 0, "{label}");
    } else {
        assert!(cut > 0, "{label}: parts of a connected mesh must touch");
    }
}

fn check_balance(label: &str, method: Partitioner, p: &Partition) {
    let counts = p.counts();
    let n: usize = counts.iter().sum();
    let (min, max) = (*counts.iter().min().unwrap(), *counts.iter().max().unwrap());
    match method {
        Partitioner::Rcb => assert!(
            min >= n / p.parts && max <= n.div_ceil(p.parts),
            "{label}: RCB counts {counts:?}"
        ),
        Partitioner::Metis => {
            let mean = n as f64 / p.parts as f64;
            assert!(
                max as f64 <= METIS_MAX_OVER_MEAN * mean + 1.0
                    && min as f64 >= METIS_MIN_OVER_MEAN * mean,
                "{label}: METIS counts {counts:?}, mean {mean}"
            );
        }
    }
}

#[test]
fn generated_meshes_partition_validly_balanced_and_reproducibly() {
    for kind in MeshKind::ALL {
        let (mesh, topology) = grid(kind, 9);
        for method in Partitioner::ALL {
            for parts in [1, 2, 3, 4, 5, 7, 8, 16] {
                let label = format!("{} {method} P={parts}", kind.name());
                let p = partition(&mesh, &topology, parts, method, None).expect(&label);
                check_partition(&label, &mesh, &topology, &p);
                check_balance(&label, method, &p);
                let again = partition(&mesh, &topology, parts, method, None).unwrap();
                assert_eq!(p, again, "{label}: not reproducible");
            }
        }
    }
}

#[test]
fn one_part_holds_every_tet() {
    let (mesh, topology) = grid(MeshKind::Kuhn, 3);
    for method in Partitioner::ALL {
        let p = partition(&mesh, &topology, 1, method, None).unwrap();
        assert!(p.part_of.iter().all(|&x| x == 0));
        let stats = PartitionStats::gather(&mesh, &topology, &p);
        assert_eq!((stats.total_cut_faces, stats.volume.fraction[0]), (0, 1.0));
    }
}

#[test]
fn as_many_parts_as_tets_gives_one_tet_each() {
    let (mesh, topology) = grid(MeshKind::Kuhn, 2);
    let n = mesh.tets.len();
    for method in Partitioner::ALL {
        let p = partition(&mesh, &topology, n, method, None).unwrap();
        assert_eq!(p.counts(), vec![1; n], "{method}");
        check_partition(&format!("{method} P=n"), &mesh, &topology, &p);
    }
}

#[test]
fn zero_parts_and_more_parts_than_tets_are_errors() {
    let (mesh, topology) = grid(MeshKind::Kuhn, 2);
    let n = mesh.tets.len();
    for method in Partitioner::ALL {
        let e = partition(&mesh, &topology, 0, method, None).unwrap_err();
        assert_eq!(e, PartitionError::ZeroParts);
        let e = partition(&mesh, &topology, n + 1, method, None).unwrap_err();
        assert_eq!(
            e,
            PartitionError::TooManyParts {
                parts: n + 1,
                tets: n
            }
        );
        let message = e.to_string();
        assert!(
            message.contains(&format!("{}", n + 1)) && message.contains(&format!("{n} tets")),
            "{message}"
        );
    }
    let (_, other_topology) = grid(MeshKind::Kuhn, 3);
    assert!(matches!(
        partition(&mesh, &other_topology, 2, Partitioner::Metis, None),
        Err(PartitionError::TopologyMismatch { .. })
    ));
}

#[test]
fn weights_balance_the_weight_not_the_count() {
    let (mesh, topology) = grid(MeshKind::Kuhn, 8);
    // Tets in the low-x half weigh 3, the others 1 (x is the axis RCB cuts first).
    let weights: Vec<i32> = (0..mesh.tets.len())
        .map(|t| {
            let x = mesh.tet_points(t).iter().map(|q| q.x).sum::<f64>() / 4.0;
            if x < 0.5 {
                3
            } else {
                1
            }
        })
        .collect();
    let total: i32 = weights.iter().sum();
    for method in Partitioner::ALL {
        let p = partition(&mesh, &topology, 4, method, Some(&weights)).unwrap();
        check_partition(&format!("weighted {method}"), &mesh, &topology, &p);
        let mut per_part = [0i32; 4];
        for (t, &x) in p.part_of.iter().enumerate() {
            per_part[x as usize] += weights[t];
        }
        let mean = f64::from(total) / 4.0;
        for w in per_part {
            // RCB: within one heaviest tet of the mean; METIS: its 3 % tolerance.
            let slack = match method {
                Partitioner::Rcb => 3.0,
                Partitioner::Metis => 0.03 * mean + 3.0,
            };
            assert!(
                (f64::from(w) - mean).abs() <= slack,
                "{method}: weights {per_part:?}, mean {mean}"
            );
        }
        let counts = p.counts();
        assert!(
            counts.iter().max() > counts.iter().min(),
            "{method}: heavy tets should make the counts unequal, {counts:?}"
        );
    }
    let short = vec![1; 10];
    assert!(matches!(
        partition(&mesh, &topology, 2, Partitioner::Rcb, Some(&short)),
        Err(PartitionError::WeightCount { found: 10, .. })
    ));
}

#[test]
fn dual_graph_edges_are_the_interior_faces() {
    let (_, topology) = grid(MeshKind::Tunnel, 6);
    let graph = DualGraph::build(&topology);
    assert_eq!(graph.edges(), topology.interior_face_count());
}

#[test]
fn shipped_meshes_partition_validly_balanced_and_reproducibly() {
    for file in ["cube.vtu", "forebody.vtu"] {
        let mesh = tetcast::mesh::load_mesh(&data(file)).expect("shipped mesh");
        let topology = Topology::build(&mesh);
        for method in Partitioner::ALL {
            for parts in [4, 8] {
                let label = format!("{file} {method} P={parts}");
                let p = partition(&mesh, &topology, parts, method, None).expect(&label);
                check_partition(&label, &mesh, &topology, &p);
                check_balance(&label, method, &p);
                let again = partition(&mesh, &topology, parts, method, None).unwrap();
                assert_eq!(p, again, "{label}: not reproducible");
            }
        }
    }
}

fn generated(kind: &str, cells: &str, name: &str) -> PathBuf {
    let path = scratch(name);
    let (ok, _, err) = tetcast(&[
        "generate",
        kind,
        "--cells",
        cells,
        "-o",
        path.to_str().unwrap(),
    ]);
    assert!(ok, "generate {kind}: {err}");
    path
}

#[test]
fn cli_writes_parts_as_a_cell_field_a_plot_and_json() {
    let mesh_path = generated("cavity", "6", "cavity.vtu");
    let out = scratch("cavity-parts.vtu");
    let plot = scratch("cavity-parts.svg");
    for method in ["metis", "rcb"] {
        let (ok, stdout, err) = tetcast(&[
            "partition",
            mesh_path.to_str().unwrap(),
            "-p",
            "5",
            "--method",
            method,
            "-o",
            out.to_str().unwrap(),
            "--plot",
            plot.to_str().unwrap(),
            "--json",
        ]);
        assert!(ok, "{method}: {err}");
        let report: Value = serde_json::from_str(&stdout).expect("--json prints JSON only");
        assert_eq!(report["method"], method);
        assert_eq!(report["parts"], 5);
        let per_part: Vec<u64> = report["stats"]["elements"]["per_part"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(per_part.len(), 5);

        // The raw reader gives the cell array exactly; it matches the JSON counts.
        let raw = tetcast::mesh::readers::read_raw(&out).expect("written .vtu reads back");
        let part = raw
            .cell_arrays
            .iter()
            .find(|a| a.name == "part")
            .expect("a \"part\" cell array");
        assert_eq!(part.tuples(), raw.cells.len());
        let mut counts = vec![0u64; 5];
        for &v in &part.values {
            assert!(v.fract() == 0.0 && (0.0..5.0).contains(&v), "part id {v}");
            counts[v as usize] += 1;
        }
        assert_eq!(counts, per_part, "{method}");
        // The point fields survive, so the file still renders.
        let names: Vec<&str> = raw.point_arrays.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["radial", "linear"]);

        let svg = std::fs::read_to_string(&plot).expect("plot written");
        assert!(svg.starts_with("<svg") && svg.contains("elements per part"));
        assert!(svg.contains("cut (boundary) faces per part"));
    }
    // `tetcast info` loads it back and lists the cell field.
    let (ok, info, err) = tetcast(&["info", "--json", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    let info: Value = serde_json::from_str(&info).unwrap();
    assert!(
        info["fields"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f["name"] == "part" && f["source"] == "cell_averaged"),
        "{info}"
    );
}

#[test]
fn cli_text_report_has_a_row_per_part() {
    let mesh_path = generated("kuhn", "4", "kuhn.vtu");
    let (ok, stdout, err) = tetcast(&["partition", mesh_path.to_str().unwrap(), "-p", "3"]);
    assert!(ok, "{err}");
    for needle in [
        "384 tets in 3 parts by metis",
        "elements",
        "volume %",
        "total cut",
        "192 on the mesh boundary",
    ] {
        assert!(stdout.contains(needle), "missing {needle:?} in:\n{stdout}");
    }
    let rows = stdout
        .lines()
        .filter(|l| l.split_whitespace().count() == 5 && l.trim().starts_with(char::is_numeric))
        .count();
    assert_eq!(rows, 3, "{stdout}");
}

#[test]
fn cli_errors_name_the_file_and_the_problem() {
    let mesh_path = generated("kuhn", "1", "kuhn1.vtu");
    let mesh = mesh_path.to_str().unwrap();
    let (ok, _, err) = tetcast(&["partition", mesh, "-p", "0"]);
    assert!(!ok);
    assert!(
        err.contains("kuhn1.vtu") && err.contains("at least 1") && !err.contains("panicked"),
        "{err}"
    );
    let (ok, _, err) = tetcast(&["partition", mesh, "-p", "7"]);
    assert!(!ok);
    assert!(
        err.contains("kuhn1.vtu") && err.contains("only 6 tets") && !err.contains("panicked"),
        "{err}"
    );
    let (ok, _, err) = tetcast(&["partition", mesh, "-p", "2", "--method", "scotch"]);
    assert!(!ok);
    assert!(err.contains("scotch"), "{err}");
    let (ok, _, err) = tetcast(&["partition", mesh, "-p", "2", "-o", "parts.vtk"]);
    assert!(!ok);
    assert!(err.contains("parts.vtk") && err.contains(".vtu"), "{err}");
    let (ok, _, err) = tetcast(&["partition", mesh, "-p", "2", "--plot", "parts.png"]);
    assert!(!ok);
    assert!(err.contains("parts.png") && err.contains(".svg"), "{err}");
    let missing = scratch("missing.vtu");
    let (ok, _, err) = tetcast(&["partition", missing.to_str().unwrap(), "-p", "2"]);
    assert!(!ok);
    assert!(err.contains("missing.vtu"), "{err}");
}
