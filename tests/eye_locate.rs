//! The perspective eye's point location through the BVH (`EyeLocator`) against the brute
//! force it replaced (`locate_eye`, the oracle): the same `Option<EyeStart>` bit for bit
//! for random points in and around generated meshes and the forebody, for points exactly
//! at vertices, on edges and faces, just outside the boundary (within and beyond the
//! barycentric tolerance) and far away; and the BVH tests only a sliver of the tets.

use glam::Vec3;
use std::sync::OnceLock;
use std::time::Instant;
use tetcast::gpu::mesh_buffers::MeshArrays;
use tetcast::gpu::twin::entries::{locate_eye, EyeLocator};
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::mesh::readers::load_mesh;
use tetcast::mesh::TetMesh;
use tetcast::topology::Topology;

/// Splitmix64: deterministic points without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn in_box(&mut self, lo: Vec3, hi: Vec3) -> Vec3 {
        lo + (hi - lo) * Vec3::new(self.unit(), self.unit(), self.unit())
    }
}

fn arrays_of(mesh: &TetMesh) -> MeshArrays {
    let topology = Topology::build(mesh);
    let field = mesh.default_field().expect("a field").values.clone();
    MeshArrays::new(mesh, &topology, &field).expect("arrays")
}

fn grid(kind: MeshKind, n: usize) -> MeshArrays {
    arrays_of(&generate(&GridParams::new(kind, [n, n, n])).expect("grid"))
}

fn forebody() -> &'static (MeshArrays, EyeLocator) {
    static FOREBODY: OnceLock<(MeshArrays, EyeLocator)> = OnceLock::new();
    FOREBODY.get_or_init(|| {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/forebody.vtu");
        let arrays = arrays_of(&load_mesh(&path).expect("forebody"));
        let locator = EyeLocator::new(&arrays);
        (arrays, locator)
    })
}

fn point(mesh: &MeshArrays, v: u32) -> Vec3 {
    let p = mesh.points[v as usize];
    Vec3::new(p[0], p[1], p[2])
}

/// `(min, max)` of the mesh-local points.
fn bounds(mesh: &MeshArrays) -> (Vec3, Vec3) {
    mesh.points.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| {
            let p = Vec3::new(p[0], p[1], p[2]);
            (lo.min(p), hi.max(p))
        },
    )
}

/// The probe points: `random` uniform in the box grown by a fifth, every vertex (or
/// `sample` of them), points on the edges and faces of `sample` tets (midpoints,
/// centroids and random weights), points just off `sample` exterior faces at offsets
/// from 1e-8 to 1e-3 of the face's size (in and out), and points far outside.
fn probes(mesh: &MeshArrays, random: usize, sample: usize, rng: &mut Rng) -> Vec<Vec3> {
    let (lo, hi) = bounds(mesh);
    let size = hi - lo;
    let mut out = Vec::new();
    for _ in 0..random {
        out.push(rng.in_box(lo - 0.2 * size, hi + 0.2 * size));
    }
    let pick = |rng: &mut Rng, n: usize| -> Vec<usize> {
        if n <= sample {
            (0..n).collect()
        } else {
            (0..sample).map(|_| rng.below(n)).collect()
        }
    };
    let vertices: Vec<usize> = if mesh.points.len() <= 8 * sample {
        (0..mesh.points.len()).collect()
    } else {
        pick(rng, mesh.points.len())
    };
    for v in vertices {
        out.push(point(mesh, v as u32));
    }
    for t in pick(rng, mesh.tets.len()) {
        tet_probes(mesh, t, rng, &mut out);
    }
    for e in pick(rng, mesh.exterior_faces.len()) {
        let f = mesh.exterior_faces[e];
        let [a, b, c] = [f.v0, f.v1, f.v2].map(|v| point(mesh, v));
        let outward = (b - a).cross(c - a).normalize();
        let h = (b - a).length().max((c - a).length());
        for base in [(a + b + c) / 3.0, 0.5 * (a + b), a] {
            for offset in [1e-8, 1e-7, 1e-6, 3e-6, 1e-5, 1e-3] {
                out.push(base + offset * h * outward);
                out.push(base - offset * h * outward);
            }
        }
    }
    for k in 0..64 {
        let dir = Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5);
        out.push((k as f32 + 2.0) * size.max_element() * dir.normalize_or_zero());
    }
    out.push(Vec3::splat(1e30));
    out.push(Vec3::splat(-1e30));
    out.push(Vec3::splat(f32::INFINITY));
    out.push(Vec3::splat(f32::NAN));
    out
}

/// Whether `p` is in the plain (unpadded) box of tet `t`.
fn in_plain_box(mesh: &MeshArrays, t: u32, p: Vec3) -> bool {
    let v = mesh.tets[t as usize].map(|v| point(mesh, v));
    let lo = v[0].min(v[1]).min(v[2]).min(v[3]);
    let hi = v[0].max(v[1]).max(v[2]).max(v[3]);
    p.cmpge(lo).all() && p.cmple(hi).all()
}

/// What [`check`] saw: probes in a tet, those of them outside their tet's plain box (in
/// it only by the tolerance: the pad matters), and the most tets one query tested.
struct Seen {
    inside: usize,
    off_box: usize,
    most: usize,
}

/// Points on tet `t`'s edges and faces (midpoints, centroids, random weights) and just
/// off its faces (from 1e-7 to 1e-3 of the tet's size, in and out).
fn tet_probes(mesh: &MeshArrays, t: usize, rng: &mut Rng, out: &mut Vec<Vec3>) {
    let p = mesh.tets[t].map(|v| point(mesh, v));
    for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
        out.push(0.5 * (p[i] + p[j]));
        out.push(p[i] + rng.unit() * (p[j] - p[i]));
    }
    let size = (0..4).map(|k| (p[k] - p[0]).length()).fold(0.0, f32::max);
    for skip in 0..4 {
        let f: Vec<Vec3> = (0..4).filter(|&k| k != skip).map(|k| p[k]).collect();
        let centroid = (f[0] + f[1] + f[2]) / 3.0;
        out.push(centroid);
        let (a, b) = (rng.unit(), rng.unit());
        let (a, b) = if a + b > 1.0 {
            (1.0 - a, 1.0 - b)
        } else {
            (a, b)
        };
        out.push(f[0] + a * (f[1] - f[0]) + b * (f[2] - f[0]));
        let normal = (f[1] - f[0]).cross(f[2] - f[0]).normalize_or_zero();
        for offset in [1e-7, 1e-5, 1e-3] {
            out.push(centroid + offset * size * normal);
            out.push(centroid - offset * size * normal);
        }
    }
}

/// The `n` flattest tets (smallest 6V / extent³): the locator tests the flattest at
/// every query and boxes the rest with a pad that assumes them not too flat.
fn flattest(mesh: &MeshArrays, n: usize) -> Vec<usize> {
    let mut by_shape: Vec<(f32, usize)> = (0..mesh.tets.len())
        .map(|t| {
            let p = mesh.tets[t].map(|v| point(mesh, v));
            let lo = p[0].min(p[1]).min(p[2]).min(p[3]);
            let hi = p[0].max(p[1]).max(p[2]).max(p[3]);
            let volume = (p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0]));
            (volume / (hi - lo).max_element().powi(3), t)
        })
        .collect();
    by_shape.sort_by(|a, b| a.0.total_cmp(&b.0));
    by_shape.iter().take(n).map(|&(_, t)| t).collect()
}

/// Asserts `locate == locate_eye`, tet and field bits, at every probe.
fn check(name: &str, mesh: &MeshArrays, locator: &EyeLocator, points: &[Vec3]) -> Seen {
    let mut seen = Seen {
        inside: 0,
        off_box: 0,
        most: 0,
    };
    let mut mismatches = Vec::new();
    for &p in points {
        let expected = locate_eye(mesh, p);
        let (actual, tested) = locator.locate_counting(mesh, p);
        // Bit for bit: compare the field's bits, not just its value.
        let same = match (expected, actual) {
            (None, None) => true,
            (Some(e), Some(a)) => e.tet == a.tet && e.s.to_bits() == a.s.to_bits(),
            _ => false,
        };
        if !same {
            mismatches.push((p, expected, actual));
        }
        if let Some(e) = expected {
            seen.inside += 1;
            seen.off_box += usize::from(!in_plain_box(mesh, e.tet, p));
        }
        seen.most = seen.most.max(tested);
    }
    eprintln!(
        "{name}: {} tets, {} probes, {} inside ({} off their tet's plain box), at most {} \
         tets tested",
        mesh.tets.len(),
        points.len(),
        seen.inside,
        seen.off_box,
        seen.most
    );
    assert!(
        mismatches.is_empty(),
        "{name}: {} of {} probes differ, e.g. {:?}",
        mismatches.len(),
        points.len(),
        &mismatches[..mismatches.len().min(5)]
    );
    seen
}

#[test]
fn generated_grids_agree_with_the_brute_force_everywhere() {
    let mut rng = Rng(1);
    let mut off_box = 0;
    for (kind, n) in [
        (MeshKind::Kuhn, 8),
        (MeshKind::Kuhn, 5),
        (MeshKind::Cavity, 9),
        (MeshKind::Tunnel, 6),
        (MeshKind::HexGrid, 5),
    ] {
        let mesh = grid(kind, n);
        let locator = EyeLocator::new(&mesh);
        let points = probes(&mesh, 1000, 150, &mut rng);
        let seen = check(kind.name(), &mesh, &locator, &points);
        assert!(seen.inside > points.len() / 4, "{}", kind.name());
        off_box += seen.off_box;
    }
    assert!(off_box > 0, "no probe needed the pad");
}

#[test]
fn the_forebody_agrees_with_the_brute_force() {
    let (mesh, locator) = forebody();
    let mut rng = Rng(2);
    // The brute force takes milliseconds here: a sample, and the slivers (61 tets have
    // 6V < 1e-3 extent³, 99 < 1e-2), which the sample would miss.
    let mut points = probes(mesh, 200, 10, &mut rng);
    for t in flattest(mesh, 100).into_iter().step_by(8) {
        tet_probes(mesh, t, &mut rng, &mut points);
    }
    let seen = check("forebody", mesh, locator, &points);
    assert!(seen.inside > 200 && seen.off_box > 0);
}

/// Regression: eye-relative volumes lost the eye's weights to rounding far away (an eye
/// 16 or more forebody sizes off found tets whose exact weights were ~−10⁴).
#[test]
fn a_far_eye_is_in_no_tet() {
    let (mesh, locator) = forebody();
    let (lo, hi) = bounds(mesh);
    let size = (hi - lo).max_element();
    let mut rng = Rng(4);
    for k in 0..64 {
        let dir = Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5);
        let eye = (2.0 + k as f32) * size * dir.normalize_or_zero();
        assert_eq!(locate_eye(mesh, eye), None, "{eye}");
        assert_eq!(locator.locate(mesh, eye), None, "{eye}");
    }
}

#[test]
fn an_empty_mesh_has_no_eye_tet() {
    let mesh = grid(MeshKind::Kuhn, 2);
    let empty = MeshArrays {
        tets: Vec::new(),
        ..mesh
    };
    let locator = EyeLocator::new(&empty);
    assert_eq!(locator.locate_counting(&empty, Vec3::ZERO), (None, 0));
    assert_eq!(locate_eye(&empty, Vec3::ZERO), None);
}

#[test]
fn the_forebody_query_tests_under_one_percent_of_the_tets() {
    let (mesh, locator) = forebody();
    let mut rng = Rng(3);
    let (lo, hi) = bounds(mesh);
    let n = mesh.tets.len();
    let mut total = 0;
    let mut most = 0;
    let mut found = 0;
    let queries = 400;
    for _ in 0..queries {
        let (start, tested) = locator.locate_counting(mesh, rng.in_box(lo, hi));
        found += usize::from(start.is_some());
        total += tested;
        most = most.max(tested);
    }
    // One-off timings of a query inside the mesh (printed, never asserted).
    let eye = Vec3::from_array(
        mesh.points[mesh.tets[n / 2][0] as usize][..3]
            .try_into()
            .unwrap(),
    ) * 0.999;
    let time = |f: &dyn Fn() -> Option<_>, reps: u32| {
        let t = Instant::now();
        for _ in 0..reps {
            std::hint::black_box(f());
        }
        t.elapsed().as_secs_f64() / reps as f64
    };
    let t = Instant::now();
    std::hint::black_box(EyeLocator::new(mesh));
    let build = t.elapsed().as_secs_f64();
    let bvh = time(&|| locator.locate(mesh, std::hint::black_box(eye)), 2000);
    let brute = time(&|| locate_eye(mesh, std::hint::black_box(eye)), 20);
    // An eye outside every box tests only the flat tets, which every query tests.
    let flat = locator.locate_counting(mesh, Vec3::splat(1e30)).1;
    eprintln!(
        "forebody: {n} tets ({flat} flat); {queries} random queries ({found} inside) tested \
         {:.1} tets on average, {most} at most; built in {:.0} ms, one locate {:.2} µs, the \
         brute force {:.2} ms",
        total as f64 / queries as f64,
        build * 1e3,
        bvh * 1e6,
        brute * 1e3
    );
    assert!(found > queries / 4, "{found} inside");
    assert!(most * 100 < n, "{most} of {n} tets tested");
}
