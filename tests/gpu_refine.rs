//! Adaptive image-space refinement (src/gpu/refine.rs, twin src/film/refine.rs): a
//! refined frame is its twin's refinement of the same frame marched whole, bit for bit
//! (colour, depth and the counts), on both shared views and an axis view, for exact and
//! fixed; it matches the f64 reference within the tolerance helper's bound on both
//! shared views at 512² with the default bound and termination, interpolating at least
//! 40 % of the cube's pixels and 30 % of the forebody's; frames in windows march every
//! pixel.

mod support;

use glam::DVec3;
use tetcast::film::refine::refine;
use tetcast::film::{compare, Image};
use tetcast::gpu::refine::DEFAULT_REFINE_ERROR;
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use tetcast::gpu::twin::Integrator;

use support::{axis_camera, context, load_shared, reference, Shared};

fn renderer_of(s: &Shared) -> GpuRenderer {
    GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer")
}

fn assert_identical(got: &Image, want: &Image, what: &str) {
    let mismatches = (0..got.rgba.len())
        .filter(|&p| {
            got.rgba[p] != want.rgba[p] || got.depth[p].to_bits() != want.depth[p].to_bits()
        })
        .count();
    assert_eq!(
        mismatches,
        0,
        "{what}: {mismatches} pixels differ ({})",
        compare(got, want).expect("same size")
    );
}

#[test]
fn a_refined_frame_is_its_twin_bit_for_bit() {
    let cube = load_shared("cube.vtu", "cam_cube.json", "tf_cube.json");
    let forebody = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let axis = axis_camera(DVec3::new(0.0, -1.0, 0.0), DVec3::Z);
    let cases = [
        ("cube", &cube, cube.camera.clone(), Integrator::Exact),
        (
            "forebody",
            &forebody,
            forebody.camera.clone(),
            Integrator::Exact,
        ),
        (
            "forebody fixed",
            &forebody,
            forebody.camera.clone(),
            Integrator::Fixed { dt_scale: 1.0 },
        ),
        ("cube along -y", &cube, axis, Integrator::Exact),
    ];
    for (name, s, camera, integrator) in cases {
        let mut r = renderer_of(s);
        let options = GpuRenderOptions {
            integrator,
            ..GpuRenderOptions::default()
        };
        let size = 256;
        let (full, full_stats) = r
            .render(&camera, size, size, &options)
            .expect("whole frame");
        assert!(full_stats.refine.is_none(), "off by default");
        let entries = r.read_entry_counts().expect("entry counts");
        let (want, want_counts) = refine(&full, &entries, DEFAULT_REFINE_ERROR);
        r.set_refinement(Some(DEFAULT_REFINE_ERROR));
        let (got, stats) = r
            .render(&camera, size, size, &options)
            .expect("refined frame");
        let counts = stats.refine.expect("refined");
        eprintln!(
            "{name}: {counts:?}, {} of {} tet steps",
            stats.tet_steps, full_stats.tet_steps
        );
        assert_eq!(counts, want_counts, "{name}");
        assert!(counts.interpolated > 0, "{name}: nothing interpolated");
        assert!(stats.tet_steps <= full_stats.tet_steps, "{name}");
        assert_identical(&got, &want, name);
    }
}

#[test]
fn refinement_matches_the_reference_within_the_tolerance_and_skips_pixels() {
    let cube = load_shared("cube.vtu", "cam_cube.json", "tf_cube.json");
    let forebody = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    // The bound is per pixel, so the larger the image the more passes it: 512².
    for (name, s, least_interpolated) in [("cube", &cube, 0.4), ("forebody", &forebody, 0.3)] {
        let size = 512;
        let want = reference(s, &s.camera, size);
        let mut r = renderer_of(s);
        r.set_refinement(Some(DEFAULT_REFINE_ERROR));
        let (got, stats) = r
            .render(&s.camera, size, size, &GpuRenderOptions::default())
            .expect("refined frame");
        let counts = stats.refine.expect("refined");
        let diff = compare(&got, &want).expect("same size");
        let share = counts.interpolated as f64 / stats.pixels as f64;
        eprintln!(
            "{name}: {diff}; {:.1} % interpolated, {counts:?}",
            100.0 * share
        );
        assert!(diff.within(60.0, 2e-3), "{name}: {diff}");
        assert!(
            share >= least_interpolated,
            "{name}: only {:.1} % interpolated",
            100.0 * share
        );
    }
}

#[test]
fn frames_in_windows_march_every_pixel() {
    let s = load_shared("cube.vtu", "cam_cube.json", "tf_cube.json");
    let mut r = renderer_of(&s);
    let size = 96;
    let (whole, whole_stats) = r
        .render(&s.camera, size, size, &GpuRenderOptions::default())
        .expect("frame");
    r.set_refinement(Some(DEFAULT_REFINE_ERROR));
    // A quarter of the lists' bytes (8 per entry) a window.
    r.set_entry_limit(size, size, whole_stats.entries / 4 * 8)
        .expect("entry limit");
    let (tiled, stats) = r
        .render(&s.camera, size, size, &GpuRenderOptions::default())
        .expect("tiled frame");
    assert!(stats.entry_tiles > 1, "the limit makes windows");
    assert!(stats.refine.is_none());
    assert_identical(&tiled, &whole, "tiled");
}

/// `tetcast render`: refinement is on by default and says so in the stats, `--no-refine`
/// turns it off (stats `refine` null, every pixel marched), and a `--refine-error` that
/// would be ignored or is not a bound is refused with its reason.
#[test]
fn render_refines_by_default_and_refuses_an_ignored_bound() {
    let dir = std::env::temp_dir().join(format!("tetcast-refine-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mesh = support::data_dir().join("cube.vtu");
    let cam = support::data_dir().join("cam_cube.json");
    let (out, stats) = (dir.join("c.exr"), dir.join("s.json"));
    let base = [
        "render",
        mesh.to_str().unwrap(),
        "--camera",
        cam.to_str().unwrap(),
        "--size",
        "128x128",
        "-o",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ];
    let read = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap()
    };
    let (ok, _, err) = support::tetcast(&[&base[..], &["--refine-error", "0.001"]].concat());
    assert!(ok, "{err}");
    let json = read();
    let refine = &json["refine"];
    assert_eq!(refine["error"].as_f64(), Some(0.001), "{json}");
    let (anchors, listed, interpolated) = (
        refine["anchors"].as_u64().unwrap(),
        refine["listed"].as_u64().unwrap(),
        refine["interpolated"].as_u64().unwrap(),
    );
    assert_eq!(anchors, 64 * 64);
    assert_eq!(anchors + listed + interpolated, 128 * 128, "{json}");
    let (ok, _, err) = support::tetcast(&[&base[..], &["--no-refine"]].concat());
    assert!(ok, "{err}");
    assert!(read()["refine"].is_null());
    for (extra, says) in [
        (
            &["--no-refine", "--refine-error", "0.001"][..],
            "cannot be used with",
        ),
        (
            &["--backend", "cpu", "--refine-error", "0.001"][..],
            "applies to --backend gpu",
        ),
        (&["--refine-error=-1"][..], "must be a finite number"),
    ] {
        let (ok, _, err) = support::tetcast(&[&base[..], extra].concat());
        assert!(!ok && err.contains(says), "{extra:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
