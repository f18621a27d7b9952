//! The viewer drawn headless on lavapipe: the whole UI is run through egui and painted
//! by egui-wgpu into an offscreen texture on the renderer's device, as eframe would
//! paint the window. With the cube loaded, the volume image must appear where the mesh
//! is, hold exactly the bytes of the display texture (no extra sRGB step), and change
//! when a scripted TF edit changes the TF. Files chosen in the open / save dialogs do
//! what the path fields' buttons do, down to a clicked-through open of the cube. A
//! missing adapter fails; nothing skips.

use egui::mutex::RwLock;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tetcast::gpu::device::ensure_runtime_dir;
use tetcast::gpu::display::read_texture;
use tetcast::gpu::GpuContext;
use tetcast_viewer::tf_editor::TfSource;
use tetcast_viewer::{OpenOptions, ViewerApp};

const WIDTH: u32 = 820;
const HEIGHT: u32 = 420;
/// The painted target's format: non-sRGB, as eframe prefers for the window.
const TARGET: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data")
        .join(name)
}

/// The egui side of a window: a context, its input, and egui-wgpu painting offscreen.
struct Headless {
    gpu: GpuContext,
    egui: egui::Context,
    renderer: Arc<RwLock<egui_wgpu::Renderer>>,
    start: Instant,
}

impl Headless {
    fn new() -> Self {
        ensure_runtime_dir();
        let gpu = GpuContext::new(None).unwrap_or_else(|e| panic!("no GPU context: {e}"));
        println!("adapter: {}", gpu.describe());
        let renderer =
            egui_wgpu::Renderer::new(&gpu.device, TARGET, egui_wgpu::RendererOptions::default());
        Self {
            gpu,
            egui: egui::Context::default(),
            renderer: Arc::new(RwLock::new(renderer)),
            start: Instant::now(),
        }
    }

    /// The viewer on this device, as eframe would make it, opening `open`.
    fn viewer(&self, open: OpenOptions) -> ViewerApp {
        let device = self.gpu.device.clone();
        ViewerApp::new(
            Ok(self.gpu.clone()),
            self.renderer.clone(),
            device,
            &self.egui,
            open,
        )
    }

    /// One UI frame of `app`, painted; the target's RGBA bytes, rows from the top.
    fn frame(&self, app: &mut ViewerApp) -> Vec<u8> {
        self.frame_with(app, Vec::new())
    }

    /// [`Headless::frame`] with these input events.
    fn frame_with(&self, app: &mut ViewerApp, events: Vec<egui::Event>) -> Vec<u8> {
        let input = egui::RawInput {
            events,
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(WIDTH as f32, HEIGHT as f32),
            )),
            time: Some(self.start.elapsed().as_secs_f64()),
            ..Default::default()
        };
        let output = self.egui.run_ui(input, |ui| app.ui(ui));
        self.paint(output)
    }

    fn paint(&self, mut output: egui::FullOutput) -> Vec<u8> {
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        let mut renderer = self.renderer.write();
        let mut textures = std::mem::take(&mut output.textures_delta);
        for (id, deltas) in textures.set.drain() {
            for delta in &deltas {
                renderer.update_texture(device, queue, id, delta);
            }
        }
        let jobs = self.egui.tessellate(output.shapes, output.pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [WIDTH, HEIGHT],
            pixels_per_point: output.pixels_per_point,
        };
        let target = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("window"),
            size: wgpu::Extent3d {
                width: WIDTH,
                height: HEIGHT,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: TARGET,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = target.create_view(&Default::default());
        let mut encoder = device.create_command_encoder(&Default::default());
        let extra = renderer.update_buffers(device, queue, &mut encoder, &jobs, &screen);
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        resolve_target: None,
                        depth_slice: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    ..Default::default()
                })
                .forget_lifetime();
            renderer.render(&mut pass, &jobs, &screen);
        }
        queue.submit(extra.into_iter().chain([encoder.finish()]));
        for id in textures.free.drain() {
            renderer.free_texture(&id);
        }
        drop(renderer);
        read_texture(&self.gpu, &target).expect("reading the window back")
    }

    /// [`Headless::settle`] without painting while it waits (texture updates are still
    /// applied), then one painted frame: this thread then neither submits nor waits on
    /// the device while the worker does. wgpu-core 30 can panic when two threads' polls
    /// race ("If the queue is empty, the current submission index ... should be at least
    /// the wait submission index", fixed upstream by gfx-rs/wgpu#9958), and a frame in
    /// parts polls once per part.
    fn settle_unpainted(&self, app: &mut ViewerApp, what: &str) -> Vec<u8> {
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            let input = egui::RawInput {
                screen_rect: Some(egui::Rect::from_min_size(
                    egui::Pos2::ZERO,
                    egui::vec2(WIDTH as f32, HEIGHT as f32),
                )),
                time: Some(self.start.elapsed().as_secs_f64()),
                ..Default::default()
            };
            let mut output = self.egui.run_ui(input, |ui| app.ui(ui));
            let mut renderer = self.renderer.write();
            for (id, deltas) in output.textures_delta.set.drain() {
                for delta in &deltas {
                    renderer.update_texture(&self.gpu.device, &self.gpu.queue, id, delta);
                }
            }
            for id in output.textures_delta.free.drain() {
                renderer.free_texture(&id);
            }
            drop(renderer);
            if app.settled() {
                return self.frame(app);
            }
            assert!(
                Instant::now() < deadline,
                "{what}: no full-quality frame within 120 s (viewer says: {:?})",
                app.message()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Runs UI frames until the viewer shows a full-quality frame of its settings.
    fn settle(&self, app: &mut ViewerApp, what: &str) -> Vec<u8> {
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            let pixels = self.frame(app);
            if app.settled() {
                // One more frame draws what the last replies brought.
                return self.frame(app);
            }
            assert!(
                Instant::now() < deadline,
                "{what}: no full-quality frame within 120 s (viewer says: {:?})",
                app.message()
            );
            drop(pixels);
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// The pixels of `rect` (points = pixels here) as (x, y, rgba).
/// The shipped cube with its camera and TF.
fn shipped_cube() -> OpenOptions {
    OpenOptions {
        mesh: Some(data("cube.vtu")),
        camera: Some(data("cam_cube.json")),
        tf: Some(data("tf_cube.json")),
        ..Default::default()
    }
}

fn pixels_in(image: &[u8], rect: egui::Rect) -> Vec<[u8; 4]> {
    let (x0, y0) = (rect.min.x.ceil() as u32, rect.min.y.ceil() as u32);
    let (x1, y1) = (
        (rect.max.x.floor() as u32).min(WIDTH),
        (rect.max.y.floor() as u32).min(HEIGHT),
    );
    let mut out = Vec::new();
    for y in y0..y1 {
        for x in x0..x1 {
            let k = ((y * WIDTH + x) * 4) as usize;
            out.push([image[k], image[k + 1], image[k + 2], image[k + 3]]);
        }
    }
    out
}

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

/// Writes the window's pixels to the test output folder (for looking at).
fn save_png(image: &[u8], name: &str) {
    let dir = tetcast::film::test_output_dir();
    std::fs::create_dir_all(&dir).expect("test output folder");
    let file = std::fs::File::create(dir.join(name)).expect("png file");
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), WIDTH, HEIGHT);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().expect("png header");
    writer.write_image_data(image).expect("png data");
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
    let deadline = Instant::now() + Duration::from_secs(60);
    while app.saving() {
        h.frame(&mut app);
        assert!(Instant::now() < deadline, "the save did not finish");
        std::thread::sleep(Duration::from_millis(20));
    }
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

/// A key event for the viewer's keyboard controls.
fn key(key: egui::Key, pressed: bool) -> egui::Event {
    egui::Event::Key {
        key,
        physical_key: None,
        pressed,
        repeat: false,
        modifiers: egui::Modifiers::NONE,
    }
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

/// Pixels of `image` in `rect` within 3 per channel of `colour`.
fn pixels_near(image: &[u8], rect: egui::Rect, colour: egui::Color32) -> usize {
    let target = colour.to_array();
    pixels_in(image, rect)
        .iter()
        .filter(|p| (0..3).all(|c| (p[c] as i32 - target[c] as i32).abs() <= 3))
        .count()
}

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

/// A file dropped on the window, as eframe hands it over.
#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

/// One UI frame of `app` with `path` dropped on the window.
fn drop_file(h: &Headless, app: &mut ViewerApp, path: &Path) {
    let input = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(WIDTH as f32, HEIGHT as f32),
        )),
        time: Some(h.start.elapsed().as_secs_f64()),
        dropped_files: vec![Arc::new(Dropped(path.to_path_buf()))],
        ..Default::default()
    };
    let output = h.egui.run_ui(input, |ui| app.ui(ui));
    h.paint(output);
}

/// A temporary folder of this test process.
fn temp_dir(what: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tetcast-viewer-{what}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp folder");
    dir
}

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

/// The open scene, as the viewer holds it.
fn scene_of(app: &ViewerApp) -> tetcast_viewer::scene::Scene {
    app.scene().expect("a scene").clone()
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
    let deadline = Instant::now() + Duration::from_secs(60);
    while app.saving() {
        h.frame(&mut app);
        assert!(Instant::now() < deadline, "the save did not finish");
        std::thread::sleep(Duration::from_millis(20));
    }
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
    while app.saving() {
        h.frame(&mut app);
        assert!(Instant::now() < deadline, "the save did not finish");
        std::thread::sleep(Duration::from_millis(20));
    }
    let (exr, _) = tetcast::film::read_exr(&exr_path).expect("saved exr");
    assert_eq!((exr.width, exr.height), (40, 100));
    let (tall, _) = renderer
        .render(&shown.camera, 40, 100, &shown.options)
        .expect("frame");
    let diff = tetcast::film::compare(&exr, &tall).expect("same size");
    assert!(diff.max_abs <= 1e-6, "max abs {}", diff.max_abs);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The texts drawn in one painted UI frame of `app` with `events`, and where.
fn texts_with(
    h: &Headless,
    app: &mut ViewerApp,
    events: Vec<egui::Event>,
) -> Vec<(String, egui::Rect)> {
    fn walk(shape: &egui::Shape, out: &mut Vec<(String, egui::Rect)>) {
        match shape {
            egui::Shape::Text(t) => out.push((
                t.galley.text().to_string(),
                t.galley.rect.translate(t.pos.to_vec2()),
            )),
            egui::Shape::Vec(shapes) => shapes.iter().for_each(|s| walk(s, out)),
            _ => {}
        }
    }
    let input = egui::RawInput {
        events,
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(WIDTH as f32, HEIGHT as f32),
        )),
        time: Some(h.start.elapsed().as_secs_f64()),
        ..Default::default()
    };
    let output = h.egui.run_ui(input, |ui| app.ui(ui));
    let mut texts = Vec::new();
    for clipped in &output.shapes {
        walk(&clipped.shape, &mut texts);
    }
    h.paint(output);
    texts
}

/// [`texts_with`] without input.
fn texts(h: &Headless, app: &mut ViewerApp) -> Vec<(String, egui::Rect)> {
    texts_with(h, app, Vec::new())
}

/// Whether `text` is drawn exactly so.
fn shows(texts: &[(String, egui::Rect)], text: &str) -> bool {
    texts.iter().any(|(t, _)| t == text)
}

/// A primary click at `pos`: the pointer moves there, presses, releases (a frame each).
fn click(h: &Headless, app: &mut ViewerApp, pos: egui::Pos2) {
    let button = |pressed| egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers: egui::Modifiers::NONE,
    };
    h.frame_with(app, vec![egui::Event::PointerMoved(pos)]);
    h.frame_with(app, vec![button(true)]);
    h.frame_with(app, vec![button(false)]);
}

/// The texts drawn once the panel's Camera, Transfer function and Save sections are
/// collapsed (clicked closed), so that the Mesh section is in view in this small window.
fn mesh_section_texts(h: &Headless, app: &mut ViewerApp) -> Vec<(String, egui::Rect)> {
    for header in ["Camera", "Transfer function", "Save"] {
        let drawn = texts(h, app);
        let (_, rect) = drawn
            .iter()
            .find(|(t, _)| t == header)
            .unwrap_or_else(|| panic!("no {header} section in {drawn:?}"));
        click(h, app, rect.center());
        // The collapsing animation runs on egui's clock.
        for _ in 0..15 {
            h.frame(app);
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    texts(h, app)
}

/// UI frames until the viewer has a message (a failed open or load).
fn wait_for_message(h: &Headless, app: &mut ViewerApp, what: &str) -> String {
    let deadline = Instant::now() + Duration::from_secs(30);
    while app.message().is_none() {
        h.frame(app);
        assert!(Instant::now() < deadline, "no message about {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
    app.message().expect("checked above").to_string()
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
    assert_eq!(app.message(), None);
    assert_eq!(app.scene().map(|s| s.mesh.tets.len()), Some(148_453));
    let shown = mesh_section_texts(&h, &mut app);
    assert!(
        shows(&shown, "148453"),
        "the tet count is not shown: {shown:?}"
    );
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
    let deadline = Instant::now() + Duration::from_secs(60);
    while app.saving() {
        h.frame(&mut app);
        assert!(Instant::now() < deadline, "the save did not finish");
        std::thread::sleep(Duration::from_millis(20));
    }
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
    assert_eq!(app.message(), None);
    assert_eq!(app.scene().map(|s| s.mesh.tets.len()), Some(148_453));
    let shown = mesh_section_texts(&h, &mut app);
    assert!(
        shows(&shown, "148453"),
        "the tet count is not shown: {shown:?}"
    );
}
