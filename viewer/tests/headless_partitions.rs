//! The partitions panel, drawn headless on lavapipe (the harness is in support/mod.rs):
//! the cube split in 4 METIS parts holds every tet once, each part's drawn triangles
//! are its exterior faces, the parts show in their colours and the plain image comes
//! back when turned off, and rendering in the 4 parts gives each part's tet steps and
//! the whole mesh's image. A missing adapter fails; nothing skips.

mod support;

use std::time::{Duration, Instant};
use support::{data, pixels_in, pixels_near, save_png, shipped_cube, Headless};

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
