//! Regression cases of the GPU leaks the stress issue reported (issue 9), on both the
//! GPU and its CPU twin, judged by the f64 reference through the one tolerance helper:
//! rays that graze the forebody's cavity in an axis view lost their re-entry (the raster
//! decided entries by its own top-left rule and edge-on faces were never drawn), and far
//! views lost opacity where raster and march decided an edge apart. Now the raster only
//! proposes and the march's Plücker signs decide (src/gpu/twin/entries.rs).

mod support;

use glam::DVec3;
use tetcast::camera::Camera;
use tetcast::film::{assert_images_close, compare, Image};
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use tetcast::gpu::twin::march::line_enters_face;
use tetcast::gpu::twin::{pixel_ray, render_twin, Integrator, TwinOptions, TwinScene};

use support::{constant_tf, context, load_shared, reference, Shared};

const MIN_PSNR_DB: f64 = 60.0;
const MAX_ABS: f64 = 2e-3;
const OFF: TwinOptions = TwinOptions {
    integrator: Integrator::Exact,
    termination: 1.0,
};

/// The reported view: the forebody along +x, orthographic.
fn axis_x() -> Camera {
    Camera {
        parallel: true,
        parallel_scale: 1.2,
        ..Camera::new(DVec3::new(-6.0, 0.0, 0.0), DVec3::ZERO, DVec3::Z)
    }
}

/// The four pixels that lost most of their opacity at 256² (alpha 0.150 against 0.684 at
/// the worst): all on the cylinder's silhouette, 54.3 px from the centre.
const REPORTED: [(u32, u32); 4] = [(74, 118), (74, 137), (176, 152), (152, 176)];

fn check(name: &str, expected: &Image, actual: &Image) {
    println!("{name}: {}", compare(expected, actual).expect("same size"));
    assert_images_close(name, actual, expected, MIN_PSNR_DB, MAX_ABS);
    for (i, j) in REPORTED {
        let p = expected.index(i, j);
        let (a, b) = (expected.rgba[p][3], actual.rgba[p][3]);
        assert!(
            (a - b).abs() <= MAX_ABS as f32,
            "{name}: pixel ({i}, {j}) alpha {b} vs {a}"
        );
    }
}

#[test]
fn forebody_axis_view_keeps_the_cavitys_grazing_rays_on_twin_and_gpu() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let camera = axis_x();
    let size = 256;
    let expected = reference(&s, &camera, size);
    let (twin, stats) = render_twin(
        &s.mesh,
        &s.topology,
        &s.field,
        &s.tf,
        &camera,
        size,
        size,
        &OFF,
    );
    assert_eq!(stats.step_cap_hits, 0);
    check("twin", &expected, &twin);
    let ctx = context();
    let mut renderer =
        GpuRenderer::new(ctx, &s.mesh, &s.topology, &s.field, &s.tf).expect("GPU renderer");
    let options = GpuRenderOptions {
        integrator: Integrator::Exact,
        termination: 1.0,
    };
    let (gpu, gpu_stats) = renderer
        .render(&camera, size, size, &options)
        .expect("GPU frame");
    assert_eq!(gpu_stats.step_cap_hits, 0);
    check("gpu", &expected, &gpu);
}

/// With τ constant, alpha = 1 − exp(−τL) for the exact chord L: the twin's chords agree
/// with the reference's to 1e-5 relative (no crack, no double hit, no lost re-entry),
/// except on rays that graze the cavity's faceted cylinder, where f32 places a crossing
/// only to the side value's error over the sine of the grazing angle: there the bound is
/// 1e-4 relative (measured 4.2e-5), for at most 0.1 % of the pixels.
#[test]
fn forebody_axis_view_chords_match_the_reference() {
    let mut s: Shared = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let tau = 0.2;
    s.tf = constant_tf(tau);
    let camera = axis_x();
    let size = 256;
    let expected = reference(&s, &camera, size);
    let (twin, _) = render_twin(
        &s.mesh,
        &s.topology,
        &s.field,
        &s.tf,
        &camera,
        size,
        size,
        &OFF,
    );
    let (mut worst, mut grazing) = (0.0f64, 0usize);
    for p in 0..expected.rgba.len() {
        let chord = |a: f32| -(-(a as f64)).ln_1p() / tau;
        let (l_ref, l_twin) = (chord(expected.rgba[p][3]), chord(twin.rgba[p][3]));
        let rel = (l_ref - l_twin).abs() / l_ref.max(1.0);
        worst = worst.max(rel);
        grazing += usize::from(rel > 1e-5);
    }
    println!("worst relative chord error {worst:.2e}, {grazing} pixels above 1e-5");
    assert!(worst <= 1e-4, "worst relative chord error {worst:.2e}");
    assert!(
        grazing * 1000 <= expected.rgba.len(),
        "{grazing} pixels above 1e-5"
    );
}

/// For the reported pixels' rays, every exterior face the march's signs enter (brute
/// force over all exterior faces) is among the raster's candidates.
#[test]
fn the_reported_rays_entries_are_among_the_rasters_candidates() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let scene = TwinScene::new(&s.mesh, &s.topology, &s.field, &s.tf);
    let frame = scene.prepare(&axis_x(), 256, 256);
    let arrays = &scene.arrays;
    for (i, j) in REPORTED {
        let line = pixel_ray(&frame.camera, i, j).decision_line();
        let candidates: Vec<u32> = frame.entries.pixel(i, j).iter().map(|e| e.face).collect();
        let entered: Vec<u32> = (0..arrays.exterior_faces.len() as u32)
            .filter(|&f| {
                let face = arrays.exterior_faces[f as usize];
                line_enters_face(arrays, &line, face.tet(), face.local_face() as usize)
            })
            .collect();
        // Through the box, then back in behind the cavity at least once.
        assert!(entered.len() >= 2, "pixel ({i}, {j}) enters {entered:?}");
        for f in &entered {
            assert!(
                candidates.contains(f),
                "pixel ({i}, {j}): the march enters face {f}, candidates {candidates:?}"
            );
        }
    }
}
