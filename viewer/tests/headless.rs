//! The viewer drawn headless on lavapipe (the harness is in support/mod.rs). With the
//! cube loaded, the volume image must appear where the mesh is, hold exactly the bytes
//! of the display texture (no extra sRGB step), and change when a scripted TF edit
//! changes the TF; a bad mesh is reported by name; a saved image, camera and TF are what
//! the CLI renders; flying with W enters the mesh. A missing adapter fails; nothing
//! skips. The partitions panel's tests are in headless_partitions.rs, the file dialogs',
//! ParaView presets' and other-size saves' in headless_files.rs.

mod support;

use std::time::{Duration, Instant};
use support::{data, key, pixels_in, save_png, shipped_cube, wait_saved, Headless, WIDTH};
use tetcast::gpu::display::read_texture;
use tetcast_viewer::tf_editor::TfSource;
use tetcast_viewer::OpenOptions;

#[test]
fn the_volume_appears_and_a_tf_edit_changes_it() {
    let h = Headless::new();
    let open = shipped_cube();
    let mut app = h.viewer(open);
    let before = h.settle(&mut app, "the cube");
    assert_eq!(app.message(), None);
    let rect = app.image_rect().expect("the image was laid out");
    let inside = pixels_in(&before, rect);
    let lit = inside.iter().filter(|p| p[..3] != [0, 0, 0]).count();
    println!(
        "image {}x{} points, {lit} of {} pixels lit",
        rect.width(),
        rect.height(),
        inside.len()
    );
    // The cube fills a good part of its view; the background is black.
    assert!(
        lit * 10 > inside.len(),
        "volume image missing: {lit} lit pixels"
    );
    let centre = pixels_in(
        &before,
        egui::Rect::from_center_size(rect.center(), egui::vec2(2.0, 2.0)),
    );
    assert!(
        centre.iter().all(|p| p[..3] != [0, 0, 0]),
        "centre pixel is background: {centre:?}"
    );

    // The screen shows the display texture's bytes (the CLI's PNG bytes) unchanged.
    let texture = app.shown_texture().expect("a frame on screen").clone();
    let bytes = read_texture(&h.gpu, &texture).expect("display texture");
    let (tw, th) = (texture.width(), texture.height());
    assert_eq!(
        (tw as f32, th as f32),
        (rect.width().round(), rect.height().round()),
        "full quality is rendered 1:1"
    );
    let mut differing = 0;
    for y in 0..th {
        for x in 0..tw {
            let s = (((rect.min.y as u32 + y) * WIDTH + rect.min.x as u32 + x) * 4) as usize;
            let t = ((y * tw + x) * 4) as usize;
            differing += usize::from(before[s..s + 4] != bytes[t..t + 4]);
        }
    }
    assert_eq!(
        differing, 0,
        "screen pixels differing from the display texture"
    );

    // A scripted TF edit: another colour map, three times the opacity.
    let editor = app.tf_editor_mut();
    editor.source = TfSource::Preset("grayscale".into());
    editor.opacity_scale = 3.0;
    app.tf_changed();
    let after = h.settle(&mut app, "the edited TF");
    let changed = pixels_in(&before, rect)
        .iter()
        .zip(pixels_in(&after, rect))
        .filter(|(a, b)| **a != *b)
        .count();
    println!("{changed} pixels changed by the TF edit");
    assert!(
        changed * 10 > lit,
        "the TF edit changed only {changed} pixels"
    );
    save_png(&after, "viewer-after-tf-edit.png");

    // The opacity curve drives τ: a curve of zero opacity leaves only the background.
    app.tf_editor_mut().opacity_curve = Some(vec![[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]);
    app.tf_changed();
    let clear = h.settle(&mut app, "the transparent curve");
    save_png(&clear, "viewer-transparent-curve.png");
    let still_lit = pixels_in(&clear, rect)
        .iter()
        .filter(|p| p[..3] != [0, 0, 0])
        .count();
    assert_eq!(still_lit, 0, "pixels lit under a zero opacity curve");
}

#[test]
fn a_bad_mesh_is_reported_with_its_name() {
    let h = Headless::new();
    let bad = std::env::temp_dir().join("tetcast-viewer-not-a-mesh.vtu");
    std::fs::write(&bad, "not a mesh").expect("temp file");
    let open = OpenOptions {
        mesh: Some(bad.clone()),
        ..Default::default()
    };
    let mut app = h.viewer(open);
    let deadline = Instant::now() + Duration::from_secs(30);
    while app.message().is_none() {
        h.frame(&mut app);
        assert!(Instant::now() < deadline, "no message about the bad mesh");
        std::thread::sleep(Duration::from_millis(20));
    }
    let message = app.message().expect("checked above").to_string();
    println!("{message}");
    assert!(message.contains(&bad.display().to_string()), "{message}");
}

#[test]
fn a_saved_image_camera_and_tf_are_what_the_cli_renders() {
    let h = Headless::new();
    let open = OpenOptions {
        mesh: Some(data("cube.vtu")),
        orbit: Some((40.0, 25.0)),
        preset: Some("inferno".into()),
        ..Default::default()
    };
    let mut app = h.viewer(open);
    h.settle(&mut app, "the cube");
    let request = app.shown_request().expect("a frame").clone();
    let dir = std::env::temp_dir().join(format!("tetcast-viewer-save-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp folder");
    let (camera_path, tf_path, exr) = (
        dir.join("cam.json"),
        dir.join("tf.json"),
        dir.join("view.exr"),
    );
    let camera_json = serde_json::to_string_pretty(&request.camera.to_json()).expect("json");
    std::fs::write(&camera_path, camera_json).expect("camera");
    app.tf_editor_mut().save(&tf_path).expect("tf");
    app.save_image(&exr, 96, 64);
    wait_saved(&h, &mut app);
    assert!(
        app.message().is_some_and(|m| m.starts_with("saved")),
        "{:?}",
        app.message()
    );

    // What `tetcast render cube.vtu --camera cam.json --tf tf.json --size 96x64` does.
    let mesh = tetcast::mesh::load_mesh(&data("cube.vtu")).expect("cube");
    let topology = tetcast::topology::Topology::build(&mesh);
    let field = mesh.default_field().expect("a field");
    let ctx = tetcast::transfer::TfContext {
        field_range: mesh.field_range(field),
        range: None,
        unit_distance: 1.0,
    };
    let tf = tetcast::transfer::load_transfer_function(&tf_path, &ctx)
        .expect("tf")
        .tf;
    let (camera, _) = tetcast::camera::Camera::from_json_file(&camera_path).expect("camera");
    let mut renderer = tetcast::gpu::renderer::GpuRenderer::new(
        h.gpu.clone(),
        &mesh,
        &topology,
        &field.values,
        &tf,
    )
    .expect("renderer");
    let (cli, _) = renderer
        .render(&camera, 96, 64, &Default::default())
        .expect("frame");
    let (saved, _) = tetcast::film::read_exr(&exr).expect("saved exr");
    let diff = tetcast::film::compare(&saved, &cli).expect("same size");
    println!("saved vs CLI: max abs {:e}", diff.max_abs);
    assert!(diff.max_abs <= 1e-6, "max abs {}", diff.max_abs);
    assert!(
        cli.rgba.iter().any(|p| p[3] > 0.0),
        "an empty frame proves nothing"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn flying_with_w_enters_the_mesh() {
    let h = Headless::new();
    let open = shipped_cube();
    let mut app = h.viewer(open);
    h.settle(&mut app, "the cube from outside");
    assert_eq!(app.shown_stats().map(|s| s.eye_inside), Some(false));
    // Hold W: each UI frame flies 1.5 % of the focal distance (5.6) along the view;
    // 60 frames take the eye from (4, 3, 2.5) to about 0.6 from the cube's centre.
    h.frame_with(&mut app, vec![key(egui::Key::W, true)]);
    for _ in 0..59 {
        h.frame(&mut app);
    }
    h.frame_with(&mut app, vec![key(egui::Key::W, false)]);
    let inside = h.settle(&mut app, "the cube from inside");
    let stats = app.shown_stats().expect("a frame");
    let eye = &app.shown_request().expect("a frame").camera.position;
    println!(
        "eye at {eye}, eye inside: {}, rays {}",
        stats.eye_inside, stats.rays
    );
    assert!(
        eye.abs().max_element() < 1.0,
        "the eye did not reach the cube: {eye}"
    );
    assert!(
        stats.eye_inside,
        "the renderer did not take the eye-inside path"
    );
    let rect = app.image_rect().expect("laid out");
    let lit = pixels_in(&inside, rect)
        .iter()
        .filter(|p| p[..3] != [0, 0, 0])
        .count();
    assert!(
        lit * 2 > pixels_in(&inside, rect).len(),
        "inside, most pixels see volume: {lit}"
    );
}
