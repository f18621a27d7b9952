//! Files in the viewer drawn headless on lavapipe (the harness is in support/mod.rs):
//! ParaView preset files (added or dropped) join the colour-map list, bad ones named;
//! an image saved at another size is the library's render at that size, refused sizes
//! named; files chosen in the open / save dialogs do what the path fields' buttons do,
//! down to a clicked-through open of the cube. A missing adapter fails; nothing skips.

mod support;

use std::path::Path;
use support::{
    assert_cube_open, click, data, drop_file, pixels_in, save_png, scene_of, shipped_cube, shows,
    temp_dir, texts, wait_for_message, wait_saved, Headless,
};
use tetcast_viewer::tf_editor::TfSource;
use tetcast_viewer::OpenOptions;

#[test]
fn paraview_preset_files_join_the_colour_map_list() {
    use tetcast_viewer::colour_maps::ColourMap;
    let h = Headless::new();
    let mut app = h.viewer(shipped_cube());
    let before = h.settle(&mut app, "the cube");
    let rect = app.image_rect().expect("laid out");
    let builtins = tetcast::transfer::preset_names().len();
    assert_eq!(app.colour_maps().len(), builtins);
    let dir = temp_dir("paraview-maps");

    // A bad file: a message naming it and the problem, nothing added, nothing panics.
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"[{"Name": "Broken", "RGBPoints": [0, 1, 0]}]"#).expect("file");
    app.add_colour_map_file(&bad);
    let message = app.message().unwrap_or_default().to_string();
    println!("{message}");
    assert!(message.starts_with(&bad.display().to_string()), "{message}");
    assert!(message.contains("RGBPoints"), "{message}");
    assert_eq!(app.colour_maps().len(), builtins);
    let not_json = dir.join("not.json");
    std::fs::write(&not_json, "[{\"Name\": ").expect("file");
    drop_file(&h, &mut app, &not_json);
    let message = app.message().unwrap_or_default().to_string();
    assert!(
        message.starts_with(&not_json.display().to_string()),
        "{message}"
    );
    assert!(message.contains("not valid JSON"), "{message}");
    assert_eq!(app.colour_maps().len(), builtins);

    // Two maps, dropped on the window: both in the list by their names.
    let good = dir.join("two-maps.json");
    std::fs::write(
        &good,
        r#"[
          {"Name": "Red to blue", "ColorSpace": "RGB", "RGBPoints": [0, 1, 0, 0, 1, 0, 0, 1]},
          {"Name": "Green to yellow", "ColorSpace": "HSV",
           "RGBPoints": [-5, 0, 1, 0, 5, 1, 1, 0], "Points": [-5, 1, 0.5, 0, 5, 1, 0.5, 0]}
        ]"#,
    )
    .expect("file");
    drop_file(&h, &mut app, &good);
    let message = app.message().unwrap_or_default().to_string();
    assert!(message.contains("added 2 colour maps"), "{message}");
    let list = app.colour_maps();
    let names: Vec<&str> = list.iter().map(|m| m.name()).collect();
    assert_eq!(names.len(), builtins + 2, "{names:?}");
    assert_eq!(names[builtins..], ["Red to blue", "Green to yellow"]);
    assert!(list[..builtins]
        .iter()
        .all(|m| matches!(m, ColourMap::Builtin { .. })));

    // Choosing one: its colours over the range, the opacity kept, the image changed.
    let old = app.shown_request().expect("a frame").tf.clone();
    let scene = scene_of(&app);
    let (lo, hi) = app.tf_editor_mut().shown_range(&scene);
    let red_blue = list[builtins].clone();
    app.choose_colour_map(&red_blue);
    assert_eq!(app.message(), None);
    let red = h.settle(&mut app, "Red to blue");
    save_png(&red, "viewer-paraview-red-to-blue.png");
    let tf = app.shown_request().expect("a frame").tf.clone();
    assert_eq!(tf.color_at(lo), [1.0, 0.0, 0.0]);
    assert_eq!(tf.color_at(hi), [0.0, 0.0, 1.0]);
    for k in 0..=10 {
        let s = lo + (hi - lo) * k as f64 / 10.0;
        let (a, b) = (old.tau_at(s), tf.tau_at(s));
        assert!((a - b).abs() <= 1e-9 * a.max(1.0), "τ({s}): {a} then {b}");
    }
    let (a, b) = (pixels_in(&before, rect), pixels_in(&red, rect));
    let lit = a.iter().filter(|p| p[..3] != [0, 0, 0]).count();
    let changed = a.iter().zip(&b).filter(|(p, q)| p != q).count();
    println!("{changed} of {lit} lit pixels changed by the ParaView map");
    assert!(changed * 2 > lit, "the map changed only {changed} pixels");
    // Red to blue has no green anywhere; the shipped TF had.
    assert!(a.iter().any(|p| p[1] > 20));
    assert!(b.iter().all(|p| p[1] == 0), "green in a red-to-blue image");
    assert!(b.iter().filter(|p| p[..3] != [0, 0, 0]).count() * 2 > lit);

    // The other map (HSV, green to yellow): no blue, and another image.
    app.choose_colour_map(&list[builtins + 1]);
    let green = h.settle(&mut app, "Green to yellow");
    let c = pixels_in(&green, rect);
    assert!(
        c.iter().all(|p| p[2] <= 1),
        "blue in a green-to-yellow image"
    );
    assert!(c.iter().filter(|p| p[1] > 20).count() * 2 > lit);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_image_saved_at_another_size_is_the_library_render_at_that_size() {
    let h = Headless::new();
    let mut app = h.viewer(shipped_cube());
    h.settle(&mut app, "the cube");
    let shown = app.shown_request().expect("a frame").clone();
    assert_ne!(
        (shown.width, shown.height),
        (64, 48),
        "the screen's size differs"
    );
    let dir = temp_dir("save-size");

    // Refused sizes: a message naming the file and the size, nothing written.
    for (w, h_) in [(0, 48), (64, 0), (16385, 48), (64, 100_000)] {
        let path = dir.join(format!("refused-{w}x{h_}.png"));
        app.save_image(&path, w, h_);
        let message = app.message().unwrap_or_default().to_string();
        assert!(!app.saving(), "{w} × {h_} was sent to be saved");
        assert!(
            message.starts_with(&path.display().to_string()),
            "{message}"
        );
        assert!(message.contains(&format!("{w} × {h_}")), "{message}");
        h.frame(&mut app);
        assert!(!path.exists(), "{w} × {h_} was written");
    }

    // 64 × 48: that size exactly, the library's image of the same camera and TF.
    let png_path = dir.join("small.png");
    app.save_image(&png_path, 64, 48);
    wait_saved(&h, &mut app);
    assert!(
        app.message().is_some_and(|m| m.starts_with("saved")),
        "{:?}",
        app.message()
    );
    let decoded = |path: &Path| {
        let file = std::fs::File::open(path).expect("png");
        let mut reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .expect("png header");
        let mut pixels = vec![0; reader.output_buffer_size().expect("size")];
        let info = reader.next_frame(&mut pixels).expect("png data");
        pixels.truncate(info.buffer_size());
        ((info.width, info.height), pixels)
    };
    let (size, saved) = decoded(&png_path);
    assert_eq!(size, (64, 48));

    let mesh = tetcast::mesh::load_mesh(&data("cube.vtu")).expect("cube");
    let topology = tetcast::topology::Topology::build(&mesh);
    let field = mesh.default_field().expect("a field");
    let mut renderer = tetcast::gpu::renderer::GpuRenderer::new(
        h.gpu.clone(),
        &mesh,
        &topology,
        &field.values,
        &shown.tf,
    )
    .expect("renderer");
    let (image, _) = renderer
        .render(&shown.camera, 64, 48, &shown.options)
        .expect("frame");
    assert!(
        image.rgba.iter().filter(|p| p[3] > 0.0).count() > 64 * 48 / 10,
        "an empty frame proves nothing"
    );
    let cli_path = dir.join("library.png");
    tetcast::film::write_png(&cli_path, &image, &Default::default(), &[]).expect("png");
    let (cli_size, cli) = decoded(&cli_path);
    assert_eq!(cli_size, (64, 48));
    assert!(
        saved == cli,
        "the saved 64 × 48 image differs from the library's"
    );

    // An EXR at 40 × 100 (another aspect): that size, the library's values.
    let exr_path = dir.join("tall.exr");
    app.save_image(&exr_path, 40, 100);
    wait_saved(&h, &mut app);
    let (exr, _) = tetcast::film::read_exr(&exr_path).expect("saved exr");
    assert_eq!((exr.width, exr.height), (40, 100));
    let (tall, _) = renderer
        .render(&shown.camera, 40, 100, &shown.options)
        .expect("frame");
    let diff = tetcast::film::compare(&exr, &tall).expect("same size");
    assert!(diff.max_abs <= 1e-6, "max abs {}", diff.max_abs);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_mesh_chosen_in_the_open_dialog_opens_and_a_bad_one_is_named() {
    use tetcast_viewer::file_dialogs::{choose, Purpose};
    let h = Headless::new();
    let mut app = h.viewer(OpenOptions::default());
    h.frame(&mut app);
    assert!(app.scene().is_none());

    // What the dialog does with the cube it was given: open it as the Open button would.
    let cube = data("cube.vtu");
    choose(&mut app, Purpose::Mesh, &cube);
    h.settle(&mut app, "the cube chosen in the dialog");
    let shown = assert_cube_open(&h, &mut app);
    assert!(shows(&shown, &cube.display().to_string()), "the path field");

    // A file that is no mesh: a message naming it, shown on the panel.
    let bad = temp_dir("dialog-bad-mesh").join("not-a-mesh.msh");
    std::fs::write(&bad, "not a mesh").expect("temp file");
    choose(&mut app, Purpose::Mesh, &bad);
    let message = wait_for_message(&h, &mut app, "the bad mesh");
    println!("{message}");
    assert!(message.contains(&bad.display().to_string()), "{message}");
    assert!(
        shows(&texts(&h, &mut app), &message),
        "the message is not shown"
    );
    let _ = std::fs::remove_dir_all(bad.parent().expect("its folder"));
}

#[test]
fn json_and_image_files_chosen_in_dialogs_load_and_save() {
    use tetcast_viewer::file_dialogs::{choose, Purpose};
    let h = Headless::new();
    let mut app = h.viewer(shipped_cube());
    h.settle(&mut app, "the cube");
    let dir = temp_dir("dialog-files");

    // The camera saved through the save dialog is the one on screen; a bad camera file
    // loaded through the open dialog is named and leaves the view as it was.
    let camera = app.shown_request().expect("a frame").camera.clone();
    let cam_path = dir.join("cam.json");
    choose(&mut app, Purpose::SaveCamera, &cam_path);
    assert_eq!(app.message(), None);
    let (saved, _) = tetcast::camera::Camera::from_json_file(&cam_path).expect("saved camera");
    assert_eq!(saved.position, camera.position);
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{").expect("file");
    choose(&mut app, Purpose::LoadCamera, &bad);
    let message = app.message().unwrap_or_default().to_string();
    assert!(message.contains(&bad.display().to_string()), "{message}");
    choose(&mut app, Purpose::LoadTf, &bad);
    let message = app.message().unwrap_or_default().to_string();
    assert!(message.contains(&bad.display().to_string()), "{message}");

    // A TF saved then loaded through the dialogs: the same TF, no message.
    let tf_path = dir.join("tf.json");
    choose(&mut app, Purpose::SaveTf, &tf_path);
    assert_eq!(app.message(), None);
    choose(&mut app, Purpose::LoadTf, &tf_path);
    assert_eq!(app.message(), None);
    assert!(matches!(&app.tf_editor_mut().source, TfSource::File(p) if *p == tf_path));

    // The image saved through the save dialog: at the size on screen.
    let png_path = dir.join("view.png");
    let size = app.save_size_now().expect("a frame on screen");
    choose(&mut app, Purpose::SaveImage, &png_path);
    assert!(app.saving(), "no save was sent");
    wait_saved(&h, &mut app);
    let message = app.message().unwrap_or_default().to_string();
    assert_eq!(message, format!("saved {}", png_path.display()));
    let file = std::fs::File::open(&png_path).expect("png");
    let info = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("png header")
        .info()
        .clone();
    assert_eq!((info.width, info.height), size);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn clicking_through_the_open_dialog_opens_the_cube() {
    use tetcast_viewer::file_dialogs::{shown, Purpose};
    let h = Headless::new();
    // A missing file in data/ puts that folder in the path field; the dialog starts there.
    let missing = data("no-such-mesh.vtu");
    let mut app = h.viewer(OpenOptions {
        mesh: Some(missing.clone()),
        ..Default::default()
    });
    let message = wait_for_message(&h, &mut app, "the missing mesh");
    assert!(
        message.contains(&missing.display().to_string()),
        "{message}"
    );
    let at = |texts: &[(String, egui::Rect)], text: &str| {
        // The last drawn: a window's text over the panel's.
        texts
            .iter()
            .rev()
            .find(|(t, _)| t == text)
            .map(|(_, r)| r.center())
            .unwrap_or_else(|| panic!("{text:?} not drawn in {texts:?}"))
    };

    let panel = texts(&h, &mut app);
    click(&h, &mut app, at(&panel, "Open…"));
    assert_eq!(shown(&app), Some(Purpose::Mesh));
    let listed = texts(&h, &mut app);
    let folder = data("").canonicalize().expect("data folder");
    let folder = folder.display().to_string();
    assert!(
        shows(&listed, &folder),
        "the dialog does not start in {folder}"
    );
    // Meshes only: the .json files beside them are not listed.
    assert!(shows(&listed, "🗋 cube.vtu") && shows(&listed, "🗋 forebody.vtu"));
    assert!(
        !listed.iter().any(|(t, _)| t.ends_with(".json")),
        "{listed:?}"
    );

    click(&h, &mut app, at(&listed, "🗋 cube.vtu"));
    let selected = texts(&h, &mut app);
    click(&h, &mut app, at(&selected, "Open"));
    assert_eq!(shown(&app), None, "the dialog stayed open");
    h.settle(&mut app, "the cube opened through the dialog");
    assert_cube_open(&h, &mut app);
}
