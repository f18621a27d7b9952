//! The GPU's entry lists (src/gpu/entries.rs) against the CPU twin's
//! (src/gpu/twin/entries.rs), both drawing the GPU's visible faces, and both against the
//! march's own decisions: every exterior face through which a pixel's decision line
//! enters the mesh (brute force, `line_enters_face`) is among the pixel's candidates on
//! both (watertight); the two lists may differ only by candidates the march rejects (near
//! F = −K) and in the order of nearly equal t; t agrees. Also: exactly placed centres on
//! a Kuhn grid's axis view are entered exactly once, runs are bitwise identical.

mod support;

use glam::DVec3;
use tetcast::camera::Camera;
use tetcast::gpu::device::GpuContext;
use tetcast::gpu::entries::{Entries, EntriesPipelines};
use tetcast::gpu::entries::{EntriesError, MAX_IMAGE_SIZE, MAX_PIXEL_ENTRIES};
use tetcast::gpu::layout::CameraUniform;
use tetcast::gpu::twin::entries::{project, rasterize, EntryLists};
use tetcast::gpu::twin::march::{entered_faces, line_enters_face};
use tetcast::gpu::twin::pixel_ray;
use tetcast::gpu::visible_faces::{VisibleFaces, VisibleFacesPipelines};
use tetcast::gpu::{GpuMesh, MeshArrays};
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::mesh::{Field, FieldKind, FieldSource, MeshReport, TetMesh};
use tetcast::topology::Topology;

use support::{context, data_dir};

/// Relative tolerance of t (relative to max(|t|, 1% of the mesh's diagonal)).
const T_REL: f32 = 1e-5;

struct Scene {
    mesh: TetMesh,
    arrays: MeshArrays,
    gpu_mesh: GpuMesh,
    visible: VisibleFaces,
}

struct Gpu {
    ctx: GpuContext,
    visible: VisibleFacesPipelines,
    entries: EntriesPipelines,
}

fn gpu() -> Gpu {
    let ctx = context();
    let visible = VisibleFacesPipelines::new(&ctx).expect("selection pipelines");
    let entries = EntriesPipelines::new(&ctx).expect("raster pipelines");
    Gpu {
        ctx,
        visible,
        entries,
    }
}

fn scene(g: &Gpu, mesh: TetMesh) -> Scene {
    let topology = Topology::build(&mesh);
    let field = mesh.default_field().expect("a field").values.clone();
    let arrays = MeshArrays::new(&mesh, &topology, &field).expect("arrays");
    let gpu_mesh = GpuMesh::from_arrays(&g.ctx, &arrays).expect("fits the device");
    let visible = VisibleFaces::new(&g.ctx, &g.visible, &gpu_mesh).expect("selection");
    Scene {
        mesh,
        arrays,
        gpu_mesh,
        visible,
    }
}

fn grid(kind: MeshKind, n: usize, bounds: (DVec3, DVec3)) -> TetMesh {
    let mut params = GridParams::new(kind, [n, n, n]);
    params.bounds = bounds;
    generate(&params).expect("valid grid")
}

fn look(position: [f64; 3], focal: [f64; 3], up: [f64; 3], parallel: bool) -> Camera {
    let mut c = Camera::new(position.into(), focal.into(), up.into());
    c.parallel = parallel;
    c
}

/// What one comparison found.
#[derive(Debug, Default)]
struct Outcome {
    entries: u32,
    /// Pixels whose lists differ (all of them explained by an edge or an edge-on face).
    edge_pixels: usize,
}

/// GPU lists for `camera` at `width` × `height`, read back; and the GPU's visible ids.
fn gpu_lists(
    g: &Gpu,
    s: &Scene,
    entries: &mut Entries,
    cam: &CameraUniform,
) -> (EntryLists, Vec<u32>) {
    let total = entries.build(&g.ctx, &s.visible, cam).expect("GPU raster");
    let visible = s.visible.select_visible(&g.ctx, cam).expect("visible ids");
    let lists = entries.read_lists(&g.ctx).expect("read back");
    assert_eq!(lists.total, total);
    (lists, visible)
}

/// Compares the GPU's lists with the twin's (see the file's header); checks a second run
/// is bitwise identical.
fn check(g: &Gpu, s: &Scene, camera: &Camera, size: (u32, u32), what: &str) -> Outcome {
    let cam = CameraUniform::new(camera, size.0, size.1, s.arrays.origin);
    let mut entries = Entries::new(&g.ctx, &g.entries, &s.gpu_mesh, &s.visible, size.0, size.1)
        .expect("raster buffers");
    let (lists, visible) = gpu_lists(g, s, &mut entries, &cam);
    let (again, _) = gpu_lists(g, s, &mut entries, &cam);
    assert_eq!(lists.counts, again.counts, "{what}: counts run to run");
    assert_eq!(lists.offsets, again.offsets, "{what}: offsets run to run");
    let bits = |l: &EntryLists| -> Vec<(u32, u32)> {
        l.entries.iter().map(|e| (e.face, e.t.to_bits())).collect()
    };
    assert_eq!(bits(&lists), bits(&again), "{what}: entries run to run");

    let twin = rasterize(&cam, &s.arrays, &visible);
    let (lo, hi) = s.mesh.bounds();
    let t_floor = 0.01 * (hi - lo).length() as f32;
    let t_close = |a: f32, b: f32| (a - b).abs() <= T_REL * b.abs().max(t_floor);
    let truth = entered_faces(&cam, &s.arrays);

    let mut out = Outcome {
        entries: lists.total,
        ..Outcome::default()
    };
    assert_eq!(lists.width, size.0);
    for j in 0..size.1 {
        for i in 0..size.0 {
            let (gl, tl) = (lists.pixel(i, j), twin.pixel(i, j));
            let at = format!("{what}: pixel ({i}, {j})");
            let gf: Vec<u32> = gl.iter().map(|e| e.face).collect();
            let tf: Vec<u32> = tl.iter().map(|e| e.face).collect();
            // Watertight: every face the march's signs enter was proposed, on both.
            for f in &truth[(j * size.0 + i) as usize] {
                assert!(
                    gf.contains(f) && tf.contains(f),
                    "{at}: the march enters face {f}, not proposed (GPU {gf:?}, twin {tf:?})"
                );
            }
            if gf != tf {
                // The two may differ only where F ≈ −K, by candidates the march rejects
                // (an entered face is in both, by the check above), or in the order of
                // (nearly) equal t.
                out.edge_pixels += 1;
            }
            for e in gl {
                if let Some(t) = tl.iter().find(|t| t.face == e.face) {
                    assert!(
                        t_close(e.t, t.t),
                        "{at}: face {} t {} vs {}",
                        e.face,
                        e.t,
                        t.t
                    );
                }
            }
        }
    }
    println!(
        "{what} {}x{}: {} visible faces, {} entries, {} edge pixels",
        size.0,
        size.1,
        visible.len(),
        out.entries,
        out.edge_pixels
    );
    out
}

fn orbits(mesh: &TetMesh) -> Vec<(String, Camera)> {
    let (lo, hi) = mesh.bounds();
    let radius = (hi - lo).length() * 0.5;
    let mut out = Vec::new();
    for (az, el) in [(30.0, 20.0), (45.0, 35.264), (200.0, -50.0)] {
        let camera = Camera::orbit(lo, hi, az, el);
        let mut parallel = camera.clone();
        parallel.parallel = true;
        parallel.parallel_scale = radius;
        out.push((format!("orbit {az},{el} perspective"), camera));
        out.push((format!("orbit {az},{el} orthographic"), parallel));
    }
    out
}

const SIZES: [(u32, u32); 2] = [(64, 48), (96, 96)];

/// An orthographic view down a unit Kuhn grid with its vertices, edges and diagonals on
/// pixel centres exactly (f32-exact arithmetic): every centre inside the square is
/// entered exactly once, and GPU and twin lists agree everywhere.
#[test]
fn kuhn_axis_view_enters_exactly_placed_centres_once() {
    let g = gpu();
    let s = scene(&g, grid(MeshKind::Kuhn, 4, (DVec3::ZERO, DVec3::ONE)));
    // Shift half a pixel (1/128 of the unit square at 64 px) so lines hit centres.
    let d = 1.0 / 128.0;
    let mut camera = look(
        [0.5 - d, 0.5 + d, 3.0],
        [0.5 - d, 0.5 + d, 0.5],
        [0.0, 1.0, 0.0],
        true,
    );
    camera.parallel_scale = 0.5;
    let out = check(&g, &s, &camera, (64, 64), "kuhn axis");
    assert_eq!(
        out.edge_pixels, 0,
        "exact arithmetic leaves nothing to rounding"
    );
    let cam = CameraUniform::new(&camera, 64, 64, s.arrays.origin);
    let mut entries =
        Entries::new(&g.ctx, &g.entries, &s.gpu_mesh, &s.visible, 64, 64).expect("buffers");
    let (lists, _) = gpu_lists(&g, &s, &mut entries, &cam);
    // The square spans pixel x, y in [0.5, 64.5]: centres 1..=63 strictly inside. A
    // centre on a projected edge is a candidate of both faces; the march enters one.
    for j in 0..64 {
        for i in 0..64 {
            let line = pixel_ray(&cam, i, j).decision_line();
            let entered = lists
                .pixel(i, j)
                .iter()
                .filter(|e| {
                    let f = s.arrays.exterior_faces[e.face as usize];
                    line_enters_face(&s.arrays, &line, f.tet(), f.local_face() as usize)
                })
                .count();
            assert!(entered <= 1, "pixel ({i}, {j}) entered {entered} times");
            if i >= 1 && j >= 1 {
                assert_eq!(entered, 1, "pixel ({i}, {j}) not entered");
            }
        }
    }
}

#[test]
fn generated_meshes_match_the_twin_from_orbits() {
    let g = gpu();
    let far = (
        DVec3::new(1.0e4, -2.0e4, 3.0e4),
        DVec3::new(1.0e4 + 2.0, -2.0e4 + 1.0, 3.0e4 + 1.5),
    );
    for (kind, n, bounds) in [
        (MeshKind::Kuhn, 4, (DVec3::ZERO, DVec3::ONE)),
        (MeshKind::Tunnel, 6, (DVec3::splat(-1.0), DVec3::ONE)),
        (MeshKind::Cavity, 6, far),
    ] {
        let s = scene(&g, grid(kind, n, bounds));
        for (what, camera) in orbits(&s.mesh) {
            for size in SIZES {
                let out = check(&g, &s, &camera, size, &format!("{} {what}", kind.name()));
                assert!(out.entries > 0);
            }
        }
    }
}

/// Eyes whose visible faces reach behind them (homogeneous edge functions, no clipping):
/// inside the tunnel's hole looking along it, inside the cavity, and just outside a
/// Kuhn grid looking across its top face.
#[test]
fn faces_behind_a_perspective_eye_match_the_twin() {
    let g = gpu();
    let n = 6;
    let tunnel = scene(&g, grid(MeshKind::Tunnel, n, (DVec3::ZERO, DVec3::ONE)));
    let cavity = scene(&g, grid(MeshKind::Cavity, n, (DVec3::ZERO, DVec3::ONE)));
    let kuhn = scene(&g, grid(MeshKind::Kuhn, 4, (DVec3::ZERO, DVec3::ONE)));
    let mut cases = vec![
        (
            &tunnel,
            look([0.45, 0.52, 0.5], [0.5, 0.5, 0.0], [0.0, 1.0, 0.0], false),
            "tunnel, eye in the hole",
        ),
        (
            &cavity,
            look([0.4, 0.55, 0.45], [0.6, 0.5, 0.5], [0.0, 0.0, 1.0], false),
            "cavity, eye in the cavity",
        ),
        (
            &kuhn,
            look([0.3, 0.2, 1.05], [0.6, 1.0, 0.9], [0.0, 0.0, 1.0], false),
            "kuhn, eye above the top",
        ),
    ];
    for (_, camera, _) in &mut cases {
        camera.view_angle = 100.0;
    }
    for (s, camera, what) in cases {
        let cam = CameraUniform::new(&camera, 8, 8, s.arrays.origin);
        let behind = s
            .visible
            .select_visible(&g.ctx, &cam)
            .expect("visible")
            .iter()
            .filter(|&&f| {
                let fc = s.arrays.exterior_faces[f as usize];
                [fc.v0, fc.v1, fc.v2].iter().any(|&v| {
                    let p = s.arrays.points[v as usize];
                    project(&cam, glam::Vec3::new(p[0], p[1], p[2]))[2] <= 0.0
                })
            })
            .count();
        assert!(behind > 0, "{what}: no visible face reaches behind the eye");
        for size in SIZES {
            let out = check(&g, s, &camera, size, what);
            assert!(out.entries > 0, "{what}");
        }
    }
}

fn forebody(g: &Gpu) -> (Scene, Camera) {
    let data = data_dir();
    let mesh = tetcast::mesh::load_mesh(&data.join("forebody.vtu")).expect("forebody");
    let (camera, _) = Camera::from_json_file(data.join("cam_fb.json")).expect("camera");
    (scene(g, mesh), camera)
}

#[test]
fn forebody_matches_the_twin() {
    let g = gpu();
    let (s, camera) = forebody(&g);
    let mut parallel = camera.clone();
    parallel.parallel = true;
    let (lo, hi) = s.mesh.bounds();
    parallel.parallel_scale = (hi - lo).length() * 0.5;
    // Eye inside the mesh's box, looking at the body.
    let mut inside = camera.clone();
    inside.position = lo + (hi - lo) * DVec3::new(0.15, 0.3, 0.6);
    inside.view_angle = 90.0;
    for (what, camera) in [
        ("forebody cam_fb", &camera),
        ("forebody cam_fb orthographic", &parallel),
        ("forebody eye in the box", &inside),
    ] {
        for size in SIZES {
            let out = check(&g, &s, camera, size, what);
            assert!(out.entries > 0, "{what}");
        }
    }
}

/// llvmpipe (lavapipe) ends all loops of one shader invocation after this many iterations
/// in total (Mesa gallivm `LP_MAX_TGSI_LOOP_ITERATIONS`).
const LAVAPIPE_LOOP_LIMIT: u64 = 65_535;

/// shaders/raster_common.wgsl `RASTER_LOOP_BUDGET`.
const RASTER_LOOP_BUDGET: u32 = 32768;

/// The pixel boxes (columns × rows, as raster_common.wgsl's `raster_setup` bounds a
/// face) of the `visible` faces.
fn boxes(cam: &CameraUniform, arrays: &MeshArrays, visible: &[u32]) -> Vec<(u64, u64)> {
    face_boxes(cam, arrays, visible)
        .into_iter()
        .map(|(_, b)| b)
        .filter(|&(c, r)| c > 0 && r > 0)
        .collect()
}

/// The faces raster_grid.wgsl puts on the drawn list, by the twin: every face whose box
/// is taller than `band` rows, and every other one that covers a pixel of the twin's
/// lists.
fn drawn_faces(cam: &CameraUniform, arrays: &MeshArrays, visible: &[u32], band: u32) -> usize {
    let lists = rasterize(cam, arrays, visible);
    let covering: std::collections::HashSet<u32> = lists.entries.iter().map(|e| e.face).collect();
    face_boxes(cam, arrays, visible)
        .into_iter()
        .filter(|&(f, (c, r))| c > 0 && r > 0 && (r > band as u64 || covering.contains(&f)))
        .count()
}

/// [`boxes`] with each visible face's id, empty boxes kept (as 0 × n or n × 0).
fn face_boxes(cam: &CameraUniform, arrays: &MeshArrays, visible: &[u32]) -> Vec<(u32, (u64, u64))> {
    let range = |v: [f32; 3], n: u32| -> u64 {
        let lo = (v[0].min(v[1]).min(v[2]) - 1.5).ceil().max(0.0);
        let hi = (v[0].max(v[1]).max(v[2]) + 0.5).floor().min(n as f32 - 1.0);
        if lo > hi {
            0
        } else {
            (hi - lo) as u64 + 1
        }
    };
    visible
        .iter()
        .map(|&f| {
            let face = arrays.exterior_faces[f as usize];
            let p = [face.v0, face.v1, face.v2].map(|v| {
                let q = arrays.points[v as usize];
                project(cam, glam::Vec3::new(q[0], q[1], q[2]))
            });
            let b = if p.iter().all(|q| q[2] > 0.0) {
                (
                    range(p.map(|q| q[0] / q[2]), cam.width),
                    range(p.map(|q| q[1] / q[2]), cam.height),
                )
            } else {
                (cam.width as u64, cam.height as u64)
            };
            (f, b)
        })
        .collect()
}

/// The largest pixel box among the `visible` faces, in pixels.
fn largest_box(cam: &CameraUniform, arrays: &MeshArrays, visible: &[u32]) -> u64 {
    let all = boxes(cam, arrays, visible);
    all.iter().map(|&(c, r)| c * r).max().unwrap_or(0)
}

/// The most rows of any visible face's pixel box.
fn tallest_box(cam: &CameraUniform, arrays: &MeshArrays, visible: &[u32]) -> u32 {
    let all = boxes(cam, arrays, visible);
    all.iter().map(|&(_, r)| r as u32).max().unwrap_or(0)
}

/// Regression: faces whose pixel box is larger than lavapipe's per-invocation loop limit
/// (one face covering most of a 400 × 400 image; faces behind the eye, whose box is the
/// whole image) are drawn whole, as the twin draws them. One invocation per face lost
/// the rest of such a face silently.
#[test]
fn faces_beyond_the_loop_limit_match_the_twin() {
    let g = gpu();
    let unit = (DVec3::splat(-1.0), DVec3::ONE);
    let kuhn = scene(&g, grid(MeshKind::Kuhn, 1, unit));
    let tunnel = scene(&g, grid(MeshKind::Tunnel, 6, (DVec3::ZERO, DVec3::ONE)));
    // Close in front of the +z side: its two triangles fill the view.
    let close = look([0.2, 0.1, 2.2], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], false);
    let mut zoomed = Camera::orbit(unit.0, unit.1, 30.0, 20.0);
    zoomed.view_angle /= 2.0;
    let mut parallel = look([1.5, 2.0, 3.0], [0.1, 0.0, 0.0], [0.0, 0.0, 1.0], true);
    parallel.parallel_scale = 0.9;
    let mut in_hole = look([0.45, 0.52, 0.5], [0.5, 0.5, 0.0], [0.0, 1.0, 0.0], false);
    in_hole.view_angle = 100.0;
    for (s, camera, size, what) in [
        (&kuhn, &close, (400, 400), "kuhn 1^3 close up"),
        (&kuhn, &zoomed, (400, 400), "kuhn 1^3 zoomed orbit"),
        (&kuhn, &parallel, (400, 400), "kuhn 1^3 orthographic"),
        (&tunnel, &in_hole, (400, 300), "tunnel, eye in the hole"),
    ] {
        let cam = CameraUniform::new(camera, size.0, size.1, s.arrays.origin);
        let visible = s.visible.select_visible(&g.ctx, &cam).expect("visible");
        let largest = largest_box(&cam, &s.arrays, &visible);
        assert!(
            largest > LAVAPIPE_LOOP_LIMIT,
            "{what}: the largest face box has only {largest} pixels"
        );
        let out = check(&g, s, camera, size, what);
        assert!(out.entries as u64 > LAVAPIPE_LOOP_LIMIT, "{what}: {out:?}");
    }
}

/// Regression: the forebody with the demo camera's view angle divided by 4 at 512² has
/// faces beyond the loop limit (one invocation per face gave 367,748 entries instead of
/// the twin's 523,953).
#[test]
fn forebody_zoomed_matches_the_twin() {
    let g = gpu();
    let (s, mut camera) = forebody(&g);
    camera.view_angle /= 4.0;
    let size = (512, 512);
    let cam = CameraUniform::new(&camera, size.0, size.1, s.arrays.origin);
    let visible = s.visible.select_visible(&g.ctx, &cam).expect("visible");
    assert!(largest_box(&cam, &s.arrays, &visible) > LAVAPIPE_LOOP_LIMIT);
    let twin = rasterize(&cam, &s.arrays, &visible);
    let out = check(&g, &s, &camera, size, "forebody zoom 4");
    // The draw grid: the drawn faces' blocks (the faces of one band that cover a pixel
    // centre, and every taller one), and the row bands of the tallest box.
    let mut entries = Entries::new(&g.ctx, &g.entries, &s.gpu_mesh, &s.visible, size.0, size.1)
        .expect("raster buffers");
    entries.build(&g.ctx, &s.visible, &cam).expect("GPU raster");
    let [x, y, z] = entries.read_draw_grid(&g.ctx).expect("grid");
    let band = (RASTER_LOOP_BUDGET / (size.0 + 2)).max(1);
    let bands = tallest_box(&cam, &s.arrays, &visible).div_ceil(band);
    // The twin's coverage differs from the GPU's at edge pixels: a block either way.
    let drawn = drawn_faces(&cam, &s.arrays, &visible, band);
    assert_eq!(z, bands, "band of {band} rows");
    assert!(
        (x * y).abs_diff(drawn.div_ceil(256) as u32) <= 1,
        "{x} × {y} blocks for {drawn} drawn faces of {} visible",
        visible.len()
    );
    assert!(drawn < visible.len(), "every visible face drawn");
    assert!(z > 1, "the tallest box needs {z} bands");
    assert!(
        out.entries.abs_diff(twin.total) as usize <= out.edge_pixels,
        "GPU {} entries, twin {}, {} edge pixels",
        out.entries,
        twin.total,
        out.edge_pixels
    );
}

/// The limits the shaders define are the ones the host checks against.
#[test]
fn shader_limits_match_the_host() {
    let common = tetcast::gpu::shaders::source("raster_common.wgsl").expect("embedded");
    for line in [
        format!("const SORT_MAX_ENTRIES: u32 = {MAX_PIXEL_ENTRIES}u;"),
        format!("const RASTER_LOOP_BUDGET: u32 = {RASTER_LOOP_BUDGET}u;"),
    ] {
        assert!(common.contains(&line), "raster_common.wgsl lacks {line}");
    }
    // One row of the widest image fits a band, and a band fits llvmpipe's limit.
    const {
        assert!(RASTER_LOOP_BUDGET >= MAX_IMAGE_SIZE + 2);
        assert!(2 * RASTER_LOOP_BUDGET as u64 <= LAVAPIPE_LOOP_LIMIT + 1);
    }
}

/// Images wider or higher than `MAX_IMAGE_SIZE` are refused with a clear error.
#[test]
fn images_beyond_the_size_limit_are_refused() {
    let g = gpu();
    let s = scene(&g, grid(MeshKind::Kuhn, 1, (DVec3::ZERO, DVec3::ONE)));
    assert_eq!(MAX_IMAGE_SIZE, 16384);
    for (w, h) in [(MAX_IMAGE_SIZE + 1, 4), (4, MAX_IMAGE_SIZE + 1)] {
        match Entries::new(&g.ctx, &g.entries, &s.gpu_mesh, &s.visible, w, h) {
            Err(e @ EntriesError::ImageTooLarge { .. }) => {
                let message = e.to_string();
                assert!(message.contains("16384"), "{message}");
            }
            Err(e) => panic!("{w}x{h}: {e}"),
            Ok(_) => panic!("{w}x{h} accepted"),
        }
    }
}

/// `layers` congruent tets stacked along z, apart from one another: seen down the z axis,
/// each pixel inside their common outline has `layers` entries.
fn stacked_tets(layers: u32) -> TetMesh {
    let mut points = Vec::new();
    let mut tets = Vec::new();
    for k in 0..layers {
        let z = k as f64;
        points.extend([
            DVec3::new(0.0, 0.0, z),
            DVec3::new(1.0, 0.0, z),
            DVec3::new(0.0, 1.0, z),
            DVec3::new(0.3, 0.3, z + 0.5),
        ]);
        tets.push([0, 1, 2, 3].map(|i| 4 * k + i));
    }
    TetMesh {
        fields: vec![Field {
            name: "zero".into(),
            values: vec![0.0; points.len()],
            source: FieldSource::Point,
            kind: FieldKind::Scalar,
            array: "zero".into(),
        }],
        points,
        tets,
        report: MeshReport::default(),
    }
}

/// The view down the stack of [`stacked_tets`], from above it.
fn stack_camera(layers: u32) -> Camera {
    let mut camera = look(
        [0.3, 0.3, layers as f64 + 5.0],
        [0.3, 0.3, 0.0],
        [0.0, 1.0, 0.0],
        true,
    );
    camera.parallel_scale = 0.5;
    camera
}

/// Long lists (hundreds of entries at a pixel) are sorted exactly as the twin sorts.
#[test]
fn long_pixel_lists_sort_like_the_twin() {
    let g = gpu();
    let layers = 300;
    let s = scene(&g, stacked_tets(layers));
    let out = check(&g, &s, &stack_camera(layers), (12, 12), "300 stacked tets");
    assert!(out.entries >= 10 * layers);
}

/// A pixel with more entries than the per-pixel sort can take is a clear error of the
/// frame, not a silently unsorted list.
#[test]
fn too_many_entries_at_a_pixel_is_an_error() {
    let g = gpu();
    let layers = MAX_PIXEL_ENTRIES + 1;
    let s = scene(&g, stacked_tets(layers));
    let cam = CameraUniform::new(&stack_camera(layers), 8, 8, s.arrays.origin);
    let mut entries =
        Entries::new(&g.ctx, &g.entries, &s.gpu_mesh, &s.visible, 8, 8).expect("buffers");
    match entries.build(&g.ctx, &s.visible, &cam) {
        Err(e @ EntriesError::TooManyPixelEntries { .. }) => {
            let message = e.to_string();
            assert!(
                message.contains(&MAX_PIXEL_ENTRIES.to_string()),
                "{message}"
            );
            println!("{message}");
        }
        Err(e) => panic!("{e}"),
        Ok(total) => panic!("accepted, {total} entries"),
    }
    // Within the limit, the same stage draws the stack (a centre on the projection of
    // a shared edge, as some are here, is a candidate of both faces: two per layer).
    let layers = MAX_PIXEL_ENTRIES / 2;
    let s = scene(&g, stacked_tets(layers));
    let cam = CameraUniform::new(&stack_camera(layers), 8, 8, s.arrays.origin);
    let mut entries =
        Entries::new(&g.ctx, &g.entries, &s.gpu_mesh, &s.visible, 8, 8).expect("buffers");
    entries
        .build(&g.ctx, &s.visible, &cam)
        .expect("at the limit");
    let lists = entries.read_lists(&g.ctx).expect("read back");
    let visible = s.visible.select_visible(&g.ctx, &cam).expect("visible");
    let twin = rasterize(&cam, &s.arrays, &visible);
    assert_eq!(lists.counts, twin.counts);
    assert_eq!(lists.counts.iter().max(), Some(&(2 * layers)));
    for j in 0..8 {
        for i in 0..8 {
            let faces = |l: &EntryLists| l.pixel(i, j).iter().map(|e| e.face).collect::<Vec<_>>();
            assert_eq!(faces(&lists), faces(&twin), "pixel ({i}, {j})");
        }
    }
}
