//! The partitions panel, drawn headless on lavapipe (the harness is in support/mod.rs):
//! the cube split in 4 METIS parts holds every tet once, each part's drawn triangles
//! are its exterior faces, the parts show in their colours and the plain image comes
//! back when turned off, and rendering in the 4 parts gives each part's tet steps and
//! the whole mesh's image. A mesh beyond one storage binding opens in the parts it
//! needs, as `tetcast render` splits it. A missing adapter fails; nothing skips.

mod support;

use std::time::{Duration, Instant};
use support::{
    data, pixels_in, pixels_near, save_png, shipped_cube, temp_dir, wait_saved,
    wait_saved_unpainted, Headless,
};

#[test]
fn four_parts_share_the_tets_and_show_in_their_colours() {
    use tetcast_viewer::partitions::part_colour;
    let h = Headless::new();
    let mut app = h.viewer(shipped_cube());
    let plain = h.settle(&mut app, "the cube");
    let rect = app.image_rect().expect("laid out");
    app.partitions_mut().wanted = 4;
    let deadline = Instant::now() + Duration::from_secs(120);
    while app.partitions().current().is_none() {
        h.frame(&mut app);
        assert_eq!(app.partitions().error, None);
        assert!(Instant::now() < deadline, "no partition within 120 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    let coloured = h.frame(&mut app);
    save_png(&coloured, "viewer-partitions-4.png");
    assert_eq!(app.image_rect(), Some(rect), "the panel kept its width");
    let parts = app.partitions().current().expect("checked above");
    let s = &parts.stats;
    println!(
        "{} parts by {} (cache {}): tets {:?}, exterior faces {:?}",
        parts.count(),
        parts.method,
        parts.cache.name(),
        s.elements.per_part,
        parts.exterior_faces()
    );

    // The CLI's partition: 4 non-empty METIS parts holding every tet once, within
    // METIS's 3 % imbalance.
    let tets = tetcast::mesh::load_mesh(&data("cube.vtu"))
        .expect("cube")
        .tets
        .len();
    assert_eq!(parts.count(), 4);
    assert_eq!(parts.partition.part_of.len(), tets);
    assert_eq!(s.elements.per_part.iter().sum::<usize>(), tets);
    assert!(s.elements.per_part.iter().all(|&n| n > 0));
    assert!(
        s.elements.max_over_mean <= 1.031,
        "{}",
        s.elements.max_over_mean
    );
    // Each part's drawn triangles are its exterior faces: boundary plus cut faces.
    let faces = parts.exterior_faces();
    assert_eq!(parts.surface.triangles_per_part(4), faces);
    assert_eq!(
        faces.iter().sum::<usize>(),
        s.exterior_faces.total + 2 * s.total_cut_faces
    );
    assert!(s.total_cut_faces > 0, "4 parts of a cube share faces");

    // The colour view covers the volume with the parts' colours: at least 4 of them.
    let changed = pixels_in(&plain, rect)
        .iter()
        .zip(pixels_in(&coloured, rect))
        .filter(|(a, b)| **a != *b)
        .count();
    let seen: Vec<usize> = (0..4)
        .map(|p| pixels_near(&coloured, rect, part_colour(p)))
        .collect();
    println!("{changed} pixels changed; pixels per part colour {seen:?}");
    assert!(
        changed * 10 > pixels_in(&plain, rect).len(),
        "the parts view changed only {changed} pixels"
    );
    assert!(
        seen.iter().all(|&n| n > 200),
        "not every part shows in its colour: {seen:?}"
    );

    // Turned off, the plain volume image is back, unchanged.
    app.partitions_mut().show = false;
    let off = h.frame(&mut app);
    assert_eq!(app.image_rect(), Some(rect), "the panel kept its width");
    assert!(pixels_in(&off, rect) == pixels_in(&plain, rect));

    // Rendered in the 4 parts (as `tetcast render --partitions 4`): each part's tet
    // steps, adding up to the frame's, and the image of the whole mesh.
    let whole_steps = app.shown_stats().expect("a frame").tet_steps;
    app.partitions_mut().render_in_parts = true;
    let in_parts = h.settle_unpainted(&mut app, "the cube in 4 parts");
    save_png(&in_parts, "viewer-rendered-in-4-parts.png");
    assert_eq!(
        app.shown_request()
            .and_then(|r| r.in_parts.as_ref())
            .map(|p| p.0.count()),
        Some(4)
    );
    let steps = app.shown_part_steps().expect("steps per part").to_vec();
    let total = app.shown_stats().expect("a frame").tet_steps;
    println!("tet steps per part {steps:?} (sum {total}; whole mesh {whole_steps})");
    assert_eq!(steps.len(), 4);
    assert_eq!(steps.iter().sum::<u64>(), total);
    assert!(
        steps.iter().all(|&n| n > 0),
        "every part is in view: {steps:?}"
    );
    let (a, b) = (pixels_in(&plain, rect), pixels_in(&in_parts, rect));
    let max_diff = a
        .iter()
        .zip(&b)
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] as i32 - q[c] as i32).abs()))
        .max()
        .unwrap_or(0);
    let differing = a.iter().zip(&b).filter(|(p, q)| p != q).count();
    println!("in parts vs whole: {differing} pixels differ, by at most {max_diff}");
    assert!(
        max_diff <= 4,
        "in parts the image differs by up to {max_diff}"
    );
    assert!(
        differing * 100 < a.len(),
        "in parts {differing} pixels differ"
    );
}

/// The binding limit the test plans with (tetcast::gpu::partitioned::BINDING_LIMIT_VAR):
/// the cube's 148,453 tets need 9.5 MB of planes, so 8 MB needs 2 parts (with 10 % for
/// METIS's imbalance); the segment buffer of the test's image (about 510 × 420 pixels
/// at 32 bytes) still fits it.
const SMALL_BINDING: u64 = 8_000_000;

/// The largest channel difference and the pixels that differ between two images.
fn compare(a: &[[u8; 4]], b: &[[u8; 4]]) -> (i32, usize) {
    let max_diff = a
        .iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] as i32 - q[c] as i32).abs()))
        .max()
        .unwrap_or(0);
    (max_diff, a.iter().zip(b).filter(|(p, q)| p != q).count())
}

#[test]
fn a_mesh_beyond_one_binding_opens_in_the_parts_it_needs() {
    let dir = temp_dir("beyond-binding");
    let h = Headless::new();
    // The whole mesh first, with the device's own limit.
    let mut whole = h.viewer(shipped_cube());
    let plain = h.settle(&mut whole, "the cube whole");
    let rect = whole.image_rect().expect("laid out");
    assert_eq!(whole.scene().expect("open").parts_needed, 1);
    let whole_png = dir.join("whole.png");
    whole.save_image(&whole_png, 64, 48);
    wait_saved(&h, &mut whole);
    drop(whole);

    // The same mesh on a device whose binding holds less than its planes (the variable is read
    // when the viewer starts; nextest runs each test in its own process).
    std::env::set_var(
        tetcast::gpu::partitioned::BINDING_LIMIT_VAR,
        SMALL_BINDING.to_string(),
    );
    let mut app = h.viewer(shipped_cube());
    let split = h.settle_unpainted(&mut app, "the cube in the parts it needs");
    save_png(&split, "viewer-beyond-one-binding.png");
    assert_eq!(app.message(), None);
    assert_eq!(app.scene().expect("open").parts_needed, 2);
    assert_eq!(app.partitions().required, 2);
    assert!(!app.partitions().show, "the volume, not the parts' colours");
    assert_eq!(
        app.shown_request()
            .and_then(|r| r.in_parts.as_ref())
            .map(|p| p.0.count()),
        Some(2),
        "rendered in 2 METIS parts"
    );
    let steps = app.shown_part_steps().expect("steps per part").to_vec();
    println!("tet steps per part {steps:?}");
    assert!(
        steps.iter().all(|&n| n > 0),
        "every part is in view: {steps:?}"
    );
    assert_eq!(app.image_rect(), Some(rect));
    let (max_diff, differing) = compare(&pixels_in(&plain, rect), &pixels_in(&split, rect));
    println!("in 2 parts vs whole: {differing} pixels differ, by at most {max_diff}");
    assert!(
        max_diff <= 4,
        "in parts the image differs by up to {max_diff}"
    );
    assert!(differing * 100 < pixels_in(&plain, rect).len());

    // P cannot go below what the mesh needs, and the render stays in the parts.
    app.partitions_mut().render_in_parts = false;
    assert!(app.partitions().render_in().is_some());

    // Saving renders again in the parts: the whole mesh's saved image within 4 levels.
    let split_png = dir.join("split.png");
    app.save_image(&split_png, 64, 48);
    wait_saved_unpainted(&h, &mut app);
    assert_eq!(
        app.message(),
        Some(format!("saved {}", split_png.display()).as_str())
    );
    let read = |path: &std::path::Path| {
        let (image, _) = tetcast::film::read_png(path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((image.width, image.height), (64, 48));
        image.rgba
    };
    let (a, b) = (read(&whole_png), read(&split_png));
    let to_u8 = |p: &[f32; 4]| p.map(|c| (c * 255.0).round() as u8);
    let (a, b): (Vec<[u8; 4]>, Vec<[u8; 4]>) =
        (a.iter().map(to_u8).collect(), b.iter().map(to_u8).collect());
    let (max_diff, differing) = compare(&a, &b);
    println!("saved 64×48 in parts vs whole: {differing} pixels differ, by at most {max_diff}");
    assert!(max_diff <= 4 && differing * 20 < a.len());
    assert!(
        a.iter().any(|p| p[..3] != [0, 0, 0]),
        "the saved image is lit"
    );
}
