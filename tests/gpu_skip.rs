//! Empty-space skipping (src/gpu/skip.rs, twin src/gpu/twin/skip.rs): the device's
//! active set is its twin's — active flags, masked neighbours, the active sub-mesh's
//! exterior faces in slot order — for the forebody's TF, for a TF that hides 90 % of the
//! tets and again after `set_transfer_function` (recomputed on the device); images with
//! skipping equal those without on the demo view, an axis view and an eye inside the
//! mesh (rays leave the active tets and re-enter, around the cavity too) under both
//! integrators, with fewer tet steps; a TF that is zero everywhere renders nothing.
//! Culling: a partitioned frame that skips the parts outside the view or wholly
//! transparent is the frame that casts them all, bit for bit, and every part it skipped
//! had no entry and no step there.

mod support;

use glam::DVec3;
use tetcast::camera::Camera;
use tetcast::film::{assert_images_close, compare};
use tetcast::gpu::partitioned::PartitionedRenderer;
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use tetcast::gpu::twin::integrate::TfTable;
use tetcast::gpu::twin::skip::{active_arrays, active_tets, tf_hiding, ZeroIntervals};
use tetcast::gpu::twin::Integrator;
use tetcast::partition::{partition, Partitioner};
use tetcast::topology::{locally_exterior_faces, ExteriorFace};
use tetcast::transfer::TransferFunction;

use support::{axis_camera, context, forebody_eye_inside, load_shared, Shared};

/// The forebody's TF with τ cut to zero below the field value that 90 % of the tets stay
/// under: about 90 % of the tets become inactive.
fn hide_90_percent(s: &Shared) -> TransferFunction {
    tf_hiding(&s.mesh.tets, &s.field, &s.tf, 0.9)
}

fn inactive_share(flags: &[bool]) -> f64 {
    flags.iter().filter(|a| !**a).count() as f64 / flags.len() as f64
}

#[test]
fn the_device_active_set_is_its_twin_and_follows_the_tf() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let hide = hide_90_percent(&s);
    let mut renderer =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    assert!(renderer.skipping(), "skipping is on by default");
    for (name, tf, least_inactive) in [("tf_fb", &s.tf, 0.4), ("hide 90 %", &hide, 0.85)] {
        renderer.set_transfer_function(tf);
        let zero = ZeroIntervals::of(&TfTable::new(tf));
        let twin = active_arrays(renderer.arrays(), &zero);
        let flags = active_tets(renderer.arrays(), &zero);
        let got = renderer
            .active_set()
            .expect("skipping")
            .read(renderer.context())
            .expect("readback");
        let share = inactive_share(&flags);
        eprintln!(
            "{name}: {:.1} % of {} tets inactive, {} active exterior faces (mesh: {})",
            100.0 * share,
            flags.len(),
            twin.exterior_faces.len(),
            renderer.arrays().exterior_faces.len()
        );
        assert!(share >= least_inactive, "{name}: {share}");
        assert_eq!(got.active, flags, "{name}: active flags");
        assert_eq!(got.neighbors, twin.neighbors, "{name}: masked neighbours");
        assert_eq!(got.faces, twin.exterior_faces, "{name}: active faces");
        assert_eq!(renderer.march_arrays(), twin, "{name}");
        let active = flags.iter().filter(|a| **a).count();
        assert_eq!(renderer.active_tet_count(), Some(active), "{name}");
    }
}

#[test]
fn skipping_keeps_the_image_and_saves_steps() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let hide = hide_90_percent(&s);
    let axis = {
        let mut c = axis_camera(DVec3::X, DVec3::Z);
        c.position = DVec3::new(-6.0, 0.0, 0.0);
        c.focal_point = DVec3::ZERO;
        c.parallel_scale = 1.2;
        c
    };
    let views = [
        ("demo", s.camera.clone()),
        ("axis +x", axis),
        ("eye inside", forebody_eye_inside()),
    ];
    let mut renderer =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    for (tf_name, tf) in [("tf_fb", &s.tf), ("hide 90 %", &hide)] {
        renderer.set_transfer_function(tf);
        for (view, camera) in &views {
            for integrator in [Integrator::Exact, Integrator::Fixed { dt_scale: 1.0 }] {
                let options = GpuRenderOptions {
                    integrator,
                    termination: 1.0,
                };
                let name = format!("skip-{tf_name}-{view}-{integrator:?}");
                renderer.set_skipping(false).expect("off");
                let (all, all_stats) = renderer.render(camera, 64, 64, &options).expect("frame");
                renderer.set_skipping(true).expect("on");
                let (skipped, stats) = renderer.render(camera, 64, 64, &options).expect("frame");
                eprintln!(
                    "{name}: {} vs every tet; tet steps {} → {}",
                    compare(&skipped, &all).unwrap(),
                    all_stats.tet_steps,
                    stats.tet_steps
                );
                // Measured: 157–185 dB, max |Δ| ≤ 1.1e-6 (only rounding differs: a
                // skipped stretch restarts at the entry face's own t and s).
                assert_images_close(&name, &skipped, &all, 140.0, 5e-6);
                assert!(stats.tet_steps < all_stats.tet_steps, "{name}: {stats:?}");
                assert_eq!(stats.step_cap_hits, 0, "{name}");
            }
        }
    }
}

#[test]
fn a_tf_that_is_zero_everywhere_steps_no_tet() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let (lo, hi) = (s.field.iter().copied().fold(f64::MAX, f64::min), 1e9);
    let nothing = TransferFunction {
        color: s.tf.color.clone(),
        tau: vec![(lo, 0.0), (hi, 0.0)],
    };
    let mut renderer =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &nothing).expect("renderer");
    let (image, stats) = renderer
        .render(&s.camera, 32, 32, &GpuRenderOptions::default())
        .expect("frame");
    assert_eq!((stats.tet_steps, stats.entries), (0, 0), "{stats:?}");
    assert!(image.rgba.iter().all(|p| *p == [0.0; 4]));
}

#[test]
fn every_tet_inside_gives_the_mesh_exterior_faces() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let key = |f: &ExteriorFace| (f.tet, f.face, f.vertices);
    let mut all = locally_exterior_faces(&s.mesh.tets, &s.topology.neighbors, |_| true);
    let mut mesh = s.topology.exterior_faces.clone();
    all.sort_by_key(key);
    mesh.sort_by_key(key);
    assert_eq!(all, mesh);
}

#[test]
fn culled_parts_are_parts_without_work() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let parts = partition(&s.mesh, &s.topology, 16, Partitioner::Metis, None).expect("parts");
    let mut renderer =
        PartitionedRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf, &parts)
            .expect("renderer");
    let options = GpuRenderOptions {
        integrator: Integrator::Exact,
        termination: 1.0,
    };
    let zoom = Camera {
        view_angle: 6.0,
        ..s.camera.clone()
    };
    let mut culled_somewhere = 0;
    for (view, camera) in [("demo", &s.camera), ("zoom", &zoom)] {
        renderer.set_culling(false);
        let (all, all_stats) = renderer.render(camera, 48, 48, &options).expect("frame");
        renderer.set_culling(true);
        let (culled, stats) = renderer.render(camera, 48, 48, &options).expect("frame");
        assert_eq!(culled.rgba, all.rgba, "{view}");
        assert_eq!(culled.depth, all.depth, "{view}");
        let skipped: Vec<usize> = (0..stats.parts.len())
            .filter(|&k| stats.parts[k].culled)
            .collect();
        eprintln!("{view}: parts culled {skipped:?}");
        for &k in &skipped {
            let cast = &all_stats.parts[k];
            assert!(!cast.culled);
            assert_eq!(
                (cast.entries, cast.tet_steps),
                (0, 0),
                "{view}: part {k} had work"
            );
        }
        culled_somewhere += skipped.len();
    }
    assert!(culled_somewhere > 0, "no part was culled");
}

#[test]
fn the_view_frustum_sees_boxes_in_front_only() {
    let camera = Camera::new(DVec3::ZERO, DVec3::new(0.0, 0.0, -1.0), DVec3::Y);
    let unit = |c: DVec3| (c - DVec3::splat(0.5), c + DVec3::splat(0.5));
    let (lo, hi) = unit(DVec3::new(0.0, 0.0, -5.0));
    assert!(camera.sees_box(lo, hi, 64, 64, 0.0), "ahead");
    let (lo, hi) = unit(DVec3::new(0.0, 0.0, 5.0));
    assert!(!camera.sees_box(lo, hi, 64, 64, 0.0), "behind");
    // 30° vertical: at distance 5 the view reaches 5 tan 15° = 1.34 up and down.
    let (lo, hi) = unit(DVec3::new(0.0, 2.3, -5.0));
    assert!(!camera.sees_box(lo, hi, 64, 64, 0.0), "above the view");
    let (lo, hi) = unit(DVec3::new(0.0, 1.7, -5.0));
    assert!(
        camera.sees_box(lo, hi, 64, 64, 0.0),
        "reaching into the view"
    );
    // A wide image sees further to the side than a square one.
    let (lo, hi) = unit(DVec3::new(2.3, 0.0, -5.0));
    assert!(!camera.sees_box(lo, hi, 64, 64, 0.0));
    assert!(camera.sees_box(lo, hi, 128, 64, 0.0));
    // Orthographic: parallel scale 1 and the far plane.
    let ortho = Camera {
        parallel: true,
        parallel_scale: 1.0,
        clipping_range: (0.0, 10.0),
        ..camera.clone()
    };
    let (lo, hi) = unit(DVec3::new(0.0, 1.4, -5.0));
    assert!(ortho.sees_box(lo, hi, 64, 64, 0.0));
    let (lo, hi) = unit(DVec3::new(0.0, 1.6, -5.0));
    assert!(!ortho.sees_box(lo, hi, 64, 64, 0.0));
    let (lo, hi) = unit(DVec3::new(0.0, 0.0, -11.0));
    assert!(!ortho.sees_box(lo, hi, 64, 64, 0.0), "past far");
}
