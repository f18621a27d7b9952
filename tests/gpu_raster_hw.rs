//! The hardware count pass (src/gpu/raster_hw.rs, the measured alternative) against the
//! compute count pass it would replace, on generated meshes from orbit views: the compute
//! pass proposes candidates with an error-bound margin (the march decides which it
//! enters), so its counts are the hardware's (which snaps vertices to its sub-pixel grid
//! and breaks ties with its own top-left rule) or more, and more only within
//! `CANDIDATE_PX` of a projected edge. Also: the compute count alone is
//! the count of the renderer's raster stage, both hardware draws (indirect and flat)
//! agree exactly, the hardware's tie rule covers exactly placed centres once, a 1 × 1
//! dummy attachment only rasterizes pixel (0, 0), and on faces beyond lavapipe's loop
//! limit the hardware count still matches the CPU twin.

mod support;

use glam::DVec3;
use tetcast::camera::Camera;
use tetcast::gpu::entries::{Entries, EntriesPipelines};
use tetcast::gpu::layout::CameraUniform;
use tetcast::gpu::raster_hw::{ComputeCount, HwAttachment, HwCount, HwCountPipeline, HwDraw};
use tetcast::gpu::twin::entries::{distance_to_projected_edges, rasterize};
use tetcast::gpu::visible_faces::{VisibleFaces, VisibleFacesPipelines};
use tetcast::gpu::{GpuContext, GpuMesh, MeshArrays};
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::topology::Topology;

use support::context;

/// How close (px) to a projected edge a centre may be decided differently: the
/// hardware's vertex snapping (8 sub-pixel bits on lavapipe: ≤ 1/512 px per coordinate,
/// ≈ 0.003 px on an edge) and the f32 clip-space mapping, with margin. Vulkan only
/// guarantees 4 sub-pixel bits (1/32 px); a device with fewer than 6 may fail this.
const EDGE_PX: f64 = 1.0 / 64.0;
/// How far from a projected edge the compute raster's candidate margin reaches at most on
/// these small meshes and images: the farthest extra candidate measured was 4.3e-2 px
/// (tunnel, orbit 200,-50, perspective); about twice that.
const CANDIDATE_PX: f64 = 0.1;

/// The generated meshes' box.
const BOX: (DVec3, DVec3) = (DVec3::splat(-1.0), DVec3::ONE);

struct Scene {
    arrays: MeshArrays,
    gpu_mesh: GpuMesh,
    visible: VisibleFaces,
}

fn scene(
    ctx: &GpuContext,
    pipelines: &VisibleFacesPipelines,
    kind: MeshKind,
    n: usize,
    bounds: (DVec3, DVec3),
) -> Scene {
    let mut params = GridParams::new(kind, [n, n, n]);
    params.bounds = bounds;
    let mesh = generate(&params).expect("valid grid");
    let topology = Topology::build(&mesh);
    let field = mesh.default_field().expect("a field").values.clone();
    let arrays = MeshArrays::new(&mesh, &topology, &field).expect("arrays");
    let gpu_mesh = GpuMesh::from_arrays(ctx, &arrays).expect("fits the device");
    let visible = VisibleFaces::new(ctx, pipelines, &gpu_mesh).expect("selection");
    Scene {
        arrays,
        gpu_mesh,
        visible,
    }
}

/// The compute and the hardware (indirect) counts of one frame of `s`, its selection
/// already run for `cam`.
fn both_counts(
    ctx: &GpuContext,
    hw_pipeline: &HwCountPipeline,
    s: &Scene,
    cam: &CameraUniform,
) -> (Vec<u32>, Vec<u32>) {
    let (width, height) = (cam.width, cam.height);
    let compute = ComputeCount::new(ctx, &s.gpu_mesh, &s.visible, width, height).expect("compute");
    compute.run(ctx, cam).expect("compute count");
    let hw = HwCount::new(
        ctx,
        hw_pipeline,
        &s.gpu_mesh,
        &s.visible,
        width,
        height,
        HwAttachment::Full,
    );
    hw.run(ctx, cam, HwDraw::Indirect).expect("hw count");
    (
        compute.read_counts(ctx).expect("compute counts"),
        hw.read_counts(ctx).expect("hw counts"),
    )
}

fn orbits(kind: MeshKind) -> Vec<(String, Camera)> {
    let (lo, hi) = BOX;
    let mut out = Vec::new();
    for (az, el) in [(30.0, 20.0), (200.0, -50.0)] {
        let camera = Camera::orbit(lo, hi, az, el);
        let mut parallel = camera.clone();
        parallel.parallel = true;
        parallel.parallel_scale = (hi - lo).length() * 0.5;
        out.push((
            format!("{} orbit {az},{el} perspective", kind.name()),
            camera,
        ));
        out.push((
            format!("{} orbit {az},{el} orthographic", kind.name()),
            parallel,
        ));
    }
    out
}

#[test]
fn hardware_counts_match_compute_counts_away_from_edges() {
    let ctx = context();
    let visible_pipelines = VisibleFacesPipelines::new(&ctx).expect("selection pipelines");
    let entries_pipelines = EntriesPipelines::new(&ctx).expect("raster pipelines");
    let hw_pipeline = HwCountPipeline::new(&ctx).expect("hardware count pipeline");
    let (width, height) = (96u32, 80u32);
    let mut compared = 0;
    for (kind, n) in [(MeshKind::Kuhn, 4), (MeshKind::Tunnel, 6)] {
        let s = scene(&ctx, &visible_pipelines, kind, n, BOX);
        let compute =
            ComputeCount::new(&ctx, &s.gpu_mesh, &s.visible, width, height).expect("compute count");
        let hw = HwCount::new(
            &ctx,
            &hw_pipeline,
            &s.gpu_mesh,
            &s.visible,
            width,
            height,
            HwAttachment::Full,
        );
        let mut entries = Entries::new(
            &ctx,
            &entries_pipelines,
            &s.gpu_mesh,
            &s.visible,
            width,
            height,
        )
        .expect("raster buffers");
        for (what, camera) in orbits(kind) {
            let cam = CameraUniform::new(&camera, width, height, s.arrays.origin);
            let visible = s.visible.select_visible(&ctx, &cam).expect("selection");
            entries.run(&ctx, &cam).expect("raster stage");
            let stage = entries.read_lists(&ctx).expect("lists").counts;
            compute.run(&ctx, &cam).expect("compute count");
            let c = compute.read_counts(&ctx).expect("compute counts");
            assert_eq!(c, stage, "{what}: the compute count is the raster stage's");
            hw.run(&ctx, &cam, HwDraw::Indirect).expect("hw count");
            let h = hw.read_counts(&ctx).expect("hw counts");
            hw.run(&ctx, &cam, HwDraw::Flat).expect("hw count, flat");
            let flat = hw.read_counts(&ctx).expect("hw counts, flat");
            assert_eq!(h, flat, "{what}: indirect and flat draws");

            let (mut differ, mut near_edge, mut worst) = (0usize, 0usize, 0.0f64);
            for j in 0..height {
                for i in 0..width {
                    let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
                    let d = distance_to_projected_edges(&cam, &s.arrays, &visible, x, y);
                    let near = d <= EDGE_PX;
                    near_edge += usize::from(near);
                    let p = (j * width + i) as usize;
                    if c[p] != h[p] {
                        differ += 1;
                        worst = worst.max(d);
                        // The compute raster proposes candidates with a margin (the
                        // march decides): a superset of the hardware's coverage, larger
                        // only beside edges.
                        assert!(
                            c[p] > h[p] && d <= CANDIDATE_PX,
                            "{what}: pixel ({i}, {j}) compute {} hw {}, {d:.4} px from the \
                             nearest edge (more than {CANDIDATE_PX})",
                            c[p],
                            h[p]
                        );
                    }
                }
            }
            let (tc, th) = (
                c.iter().map(|&v| v as u64).sum::<u64>(),
                h.iter().map(|&v| v as u64).sum::<u64>(),
            );
            assert!(tc > 0, "{what}: nothing drawn");
            assert!(tc >= th, "{what}: totals {tc} vs {th}");
            println!(
                "{what} {width}x{height}: {} visible faces, total {tc} compute vs {th} hw, \
                 {differ} pixels differ (farthest {worst:.2e} px from an edge), \
                 {near_edge} centres within {EDGE_PX} px of an edge",
                visible.len()
            );
            compared += 1;
        }
    }
    assert_eq!(compared, 8);
}

/// The exact axis view of tests/gpu_entries.rs (a unit Kuhn grid seen end-on, its
/// vertices, edges and diagonals on pixel centres in f32-exact arithmetic): the hardware's
/// own tie rule also covers every centre inside the square exactly once, as the compute
/// count does, though the two may give a centre on an edge to different faces.
#[test]
fn hardware_covers_exactly_placed_centres_once() {
    let ctx = context();
    let visible_pipelines = VisibleFacesPipelines::new(&ctx).expect("selection pipelines");
    let hw_pipeline = HwCountPipeline::new(&ctx).expect("hardware count pipeline");
    let s = scene(
        &ctx,
        &visible_pipelines,
        MeshKind::Kuhn,
        4,
        (DVec3::ZERO, DVec3::ONE),
    );
    let d = 1.0 / 128.0;
    let mut camera = Camera::new(
        DVec3::new(0.5 - d, 0.5 + d, 3.0),
        DVec3::new(0.5 - d, 0.5 + d, 0.5),
        DVec3::Y,
    );
    camera.parallel = true;
    camera.parallel_scale = 0.5;
    let size = 64u32;
    let cam = CameraUniform::new(&camera, size, size, s.arrays.origin);
    s.visible.run(&ctx, &cam).expect("selection");
    let (c, h) = both_counts(&ctx, &hw_pipeline, &s, &cam);
    // The square spans pixel x, y in [0.5, 64.5]: centres 1..=63 strictly inside, row
    // and column 0 on its silhouette (either way).
    let mut silhouette_differ = 0;
    for j in 0..size {
        for i in 0..size {
            let p = (j * size + i) as usize;
            assert!(h[p] <= 1, "pixel ({i}, {j}) covered {} times", h[p]);
            if i >= 1 && j >= 1 {
                assert_eq!(h[p], 1, "pixel ({i}, {j}) not covered");
                assert!(c[p] >= 1, "pixel ({i}, {j}) compute");
            } else {
                silhouette_differ += usize::from(h[p] != c[p]);
            }
        }
    }
    println!("kuhn axis 64x64: inside covered once; {silhouette_differ} silhouette centres differ");
}

/// The finding behind [`HwAttachment::Full`]: with a 1 × 1 attachment and the
/// image-sized viewport, the render area and scissor keep every fragment but (0, 0).
/// The view is zoomed in so that the box covers the whole image: pixel (0, 0) has faces
/// to count, so the tiny target's count there is compared with a non-zero one.
#[test]
fn a_tiny_attachment_only_counts_its_own_pixel() {
    let ctx = context();
    let visible_pipelines = VisibleFacesPipelines::new(&ctx).expect("selection pipelines");
    let hw_pipeline = HwCountPipeline::new(&ctx).expect("hardware count pipeline");
    let s = scene(&ctx, &visible_pipelines, MeshKind::Kuhn, 4, BOX);
    let (width, height) = (64u32, 64u32);
    let mut camera = Camera::orbit(BOX.0, BOX.1, 30.0, 20.0);
    // The orbit frames the bounding sphere; at a quarter of its view angle the rays
    // through the image's corners pass 0.65 from the centre, inside the box's unit ball.
    camera.view_angle /= 4.0;
    let cam = CameraUniform::new(&camera, width, height, s.arrays.origin);
    s.visible.run(&ctx, &cam).expect("selection");
    let counts = |attachment| {
        let hw = HwCount::new(
            &ctx,
            &hw_pipeline,
            &s.gpu_mesh,
            &s.visible,
            width,
            height,
            attachment,
        );
        hw.run(&ctx, &cam, HwDraw::Indirect).expect("hw count");
        hw.read_counts(&ctx).expect("hw counts")
    };
    let full = counts(HwAttachment::Full);
    let tiny = counts(HwAttachment::Tiny);
    assert!(full.iter().filter(|&&c| c > 0).count() > 100, "full: drawn");
    assert!(full[0] > 0, "full: pixel (0, 0) is covered");
    assert!(
        tiny[1..].iter().all(|&c| c == 0),
        "tiny: {} pixels besides (0, 0) counted",
        tiny[1..].iter().filter(|&&c| c > 0).count()
    );
    assert_eq!(
        tiny[0], full[0],
        "tiny: pixel (0, 0) as with the full target"
    );
}

/// Faces much larger than lavapipe's loop limit: llvmpipe ends every loop of a shader
/// invocation after 65,535 iterations in all (Mesa gallivm `LP_MAX_TGSI_LOOP_ITERATIONS`,
/// "shared between every loop"), so the compute count's one-invocation-per-face loop
/// over the face's pixel box stops early there; the hardware count has no loop and
/// matches the CPU twin (`rasterize`) away from edges. The compute count's shortfall is
/// printed, not asserted (it is the device's limit, not this pass's subject).
#[test]
fn hardware_counts_match_the_twin_on_faces_beyond_the_loop_limit() {
    let ctx = context();
    let visible_pipelines = VisibleFacesPipelines::new(&ctx).expect("selection pipelines");
    let hw_pipeline = HwCountPipeline::new(&ctx).expect("hardware count pipeline");
    // Two triangles per side of the box: each visible face's pixel box is about half
    // the image at 384 x 384 (about 70,000 pixels).
    let s = scene(&ctx, &visible_pipelines, MeshKind::Kuhn, 1, BOX);
    let size = 384u32;
    let mut camera = Camera::orbit(BOX.0, BOX.1, 30.0, 20.0);
    camera.view_angle /= 2.0;
    let cam = CameraUniform::new(&camera, size, size, s.arrays.origin);
    let visible = s.visible.select_visible(&ctx, &cam).expect("selection");
    let twin = rasterize(&cam, &s.arrays, &visible).counts;
    let (c, h) = both_counts(&ctx, &hw_pipeline, &s, &cam);
    let mut hw_differ = 0;
    for j in 0..size {
        for i in 0..size {
            let p = (j * size + i) as usize;
            if h[p] != twin[p] {
                hw_differ += 1;
                let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
                let d = distance_to_projected_edges(&cam, &s.arrays, &visible, x, y);
                assert!(
                    h[p] < twin[p] && d <= CANDIDATE_PX,
                    "pixel ({i}, {j}): hw {} twin {}, {d:.4} px from the nearest edge",
                    h[p],
                    twin[p]
                );
            }
        }
    }
    let sum = |v: &[u32]| v.iter().map(|&x| x as u64).sum::<u64>();
    assert!(
        sum(&twin) > (size * size / 4) as u64,
        "the box fills the view"
    );
    println!(
        "kuhn 1^3 zoomed {size}x{size}: {} visible faces; twin {} hw {} compute {} covered \
         centres; hw differs from the twin at {hw_differ} (edge) pixels, compute at {}",
        visible.len(),
        sum(&twin),
        sum(&h),
        sum(&c),
        (0..c.len()).filter(|&p| c[p] != twin[p]).count()
    );
}
