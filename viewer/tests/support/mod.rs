//! The harness the headless viewer tests share: the viewer drawn on lavapipe, its whole
//! UI run through egui and painted by egui-wgpu into an offscreen texture on the
//! renderer's device, as eframe would paint the window; the inputs the tests script
//! (keys, clicks, dropped files) and what they read back (pixels, drawn texts).
//!
//! Each integration-test file is its own binary and declares `mod support;`. Nothing
//! here is process-wide: every test makes its own [`Headless`] (its own GPU context,
//! egui context and renderer), and each viewer joins its render thread when dropped
//! (see `Worker` in viewer/src/worker.rs), so its GPU objects are gone before the
//! test's process exits, in every binary alike.

// Each test binary uses only some of these helpers; the rest would be dead code there.
#![allow(dead_code)]

use egui::mutex::RwLock;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tetcast::gpu::device::ensure_runtime_dir;
use tetcast::gpu::display::read_texture;
use tetcast::gpu::GpuContext;
use tetcast_viewer::{OpenOptions, ViewerApp};

pub const WIDTH: u32 = 820;
pub const HEIGHT: u32 = 420;
/// The painted target's format: non-sRGB, as eframe prefers for the window.
const TARGET: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

pub fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data")
        .join(name)
}

/// The egui side of a window: a context, its input, and egui-wgpu painting offscreen.
pub struct Headless {
    pub gpu: GpuContext,
    egui: egui::Context,
    renderer: Arc<RwLock<egui_wgpu::Renderer>>,
    start: Instant,
}

impl Headless {
    pub fn new() -> Self {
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
    pub fn viewer(&self, open: OpenOptions) -> ViewerApp {
        let device = self.gpu.device.clone();
        ViewerApp::new(
            Ok(self.gpu.clone()),
            self.renderer.clone(),
            TARGET,
            device,
            &self.egui,
            open,
        )
    }

    /// One UI frame of `app`, painted; the target's RGBA bytes, rows from the top.
    pub fn frame(&self, app: &mut ViewerApp) -> Vec<u8> {
        self.frame_with(app, Vec::new())
    }

    /// [`Headless::frame`] with these input events.
    pub fn frame_with(&self, app: &mut ViewerApp, events: Vec<egui::Event>) -> Vec<u8> {
        let output = self.egui.run_ui(self.input(events), |ui| app.ui(ui));
        self.paint(output)
    }

    /// One UI frame's input: `events` on the whole test window, at the time since start.
    fn input(&self, events: Vec<egui::Event>) -> egui::RawInput {
        egui::RawInput {
            events,
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(WIDTH as f32, HEIGHT as f32),
            )),
            time: Some(self.start.elapsed().as_secs_f64()),
            ..Default::default()
        }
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
        // The window's clear colour, as eframe takes it from the app.
        let [r, g, b, a] =
            tetcast_viewer::image_paint::clear_colour(&self.egui.global_style().visuals);
        let clear = wgpu::Color {
            r: r as f64,
            g: g as f64,
            b: b as f64,
            a: a as f64,
        };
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
                            load: wgpu::LoadOp::Clear(clear),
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
    pub fn settle_unpainted(&self, app: &mut ViewerApp, what: &str) -> Vec<u8> {
        self.settle_with(app, what, |h, app| h.frame_unpainted(app))
    }

    /// One UI frame of `app`, not painted (texture updates are applied): see
    /// [`Headless::settle_unpainted`].
    pub fn frame_unpainted(&self, app: &mut ViewerApp) {
        let mut output = self.egui.run_ui(self.input(Vec::new()), |ui| app.ui(ui));
        let mut renderer = self.renderer.write();
        for (id, deltas) in output.textures_delta.set.drain() {
            for delta in &deltas {
                renderer.update_texture(&self.gpu.device, &self.gpu.queue, id, delta);
            }
        }
        for id in output.textures_delta.free.drain() {
            renderer.free_texture(&id);
        }
    }

    /// Runs UI frames until the viewer shows a full-quality frame of its settings.
    pub fn settle(&self, app: &mut ViewerApp, what: &str) -> Vec<u8> {
        self.settle_with(app, what, |h, app| {
            h.frame(app);
        })
    }

    /// Runs `step` until the viewer has settled (120 s at most), then one painted frame
    /// that draws what the last replies brought.
    fn settle_with(
        &self,
        app: &mut ViewerApp,
        what: &str,
        step: impl Fn(&Self, &mut ViewerApp),
    ) -> Vec<u8> {
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            step(self, app);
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
}

/// The shipped cube with its camera and TF.
pub fn shipped_cube() -> OpenOptions {
    OpenOptions {
        mesh: Some(data("cube.vtu")),
        camera: Some(data("cam_cube.json")),
        tf: Some(data("tf_cube.json")),
        ..Default::default()
    }
}

/// The pixels of `rect` (points = pixels here) as rgba, rows from the top.
pub fn pixels_in(image: &[u8], rect: egui::Rect) -> Vec<[u8; 4]> {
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

/// Writes the window's pixels to the test output folder (for looking at).
pub fn save_png(image: &[u8], name: &str) {
    let dir = tetcast::film::test_output_dir();
    std::fs::create_dir_all(&dir).expect("test output folder");
    let file = std::fs::File::create(dir.join(name)).expect("png file");
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), WIDTH, HEIGHT);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().expect("png header");
    writer.write_image_data(image).expect("png data");
}

/// A key event for the viewer's keyboard controls.
pub fn key(key: egui::Key, pressed: bool) -> egui::Event {
    egui::Event::Key {
        key,
        physical_key: None,
        pressed,
        repeat: false,
        modifiers: egui::Modifiers::NONE,
    }
}

/// Pixels of `image` in `rect` within 3 per channel of `colour`.
pub fn pixels_near(image: &[u8], rect: egui::Rect, colour: egui::Color32) -> usize {
    let target = colour.to_array();
    pixels_in(image, rect)
        .iter()
        .filter(|p| (0..3).all(|c| (p[c] as i32 - target[c] as i32).abs() <= 3))
        .count()
}

/// A file dropped on the window, as eframe hands it over.
#[derive(Debug)]
pub struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

/// One UI frame of `app` with `path` dropped on the window.
pub fn drop_file(h: &Headless, app: &mut ViewerApp, path: &Path) {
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
pub fn temp_dir(what: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tetcast-viewer-{what}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp folder");
    dir
}

/// The open scene, as the viewer holds it.
pub fn scene_of(app: &ViewerApp) -> tetcast_viewer::scene::Scene {
    app.scene().expect("a scene").clone()
}

/// The texts drawn in one painted UI frame of `app` with `events`, and where.
pub fn texts_with(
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
    let output = h.egui.run_ui(h.input(events), |ui| app.ui(ui));
    let mut texts = Vec::new();
    for clipped in &output.shapes {
        walk(&clipped.shape, &mut texts);
    }
    h.paint(output);
    texts
}

/// [`texts_with`] without input.
pub fn texts(h: &Headless, app: &mut ViewerApp) -> Vec<(String, egui::Rect)> {
    texts_with(h, app, Vec::new())
}

/// Whether `text` is drawn exactly so.
pub fn shows(texts: &[(String, egui::Rect)], text: &str) -> bool {
    texts.iter().any(|(t, _)| t == text)
}

/// A primary click at `pos`: the pointer moves there, presses, releases (a frame each).
pub fn click(h: &Headless, app: &mut ViewerApp, pos: egui::Pos2) {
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
pub fn mesh_section_texts(h: &Headless, app: &mut ViewerApp) -> Vec<(String, egui::Rect)> {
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
pub fn wait_for_message(h: &Headless, app: &mut ViewerApp, what: &str) -> String {
    let deadline = Instant::now() + Duration::from_secs(30);
    while app.message().is_none() {
        h.frame(app);
        assert!(Instant::now() < deadline, "no message about {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
    app.message().expect("checked above").to_string()
}

/// Draws frames until the save in flight has finished (60 s at most).
pub fn wait_saved(h: &Headless, app: &mut ViewerApp) {
    wait_saved_with(app, |app| {
        h.frame(app);
    });
}

/// [`wait_saved`] with unpainted frames ([`Headless::settle_unpainted`] says why).
pub fn wait_saved_unpainted(h: &Headless, app: &mut ViewerApp) {
    wait_saved_with(app, |app| h.frame_unpainted(app));
}

fn wait_saved_with(app: &mut ViewerApp, mut frame: impl FnMut(&mut ViewerApp)) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while app.saving() {
        frame(app);
        assert!(
            std::time::Instant::now() < deadline,
            "the save did not finish"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// The shipped cube is open, with no message, and its tet count is drawn on the panel;
/// the Mesh section's texts ([`mesh_section_texts`] toggles the sections above it, so
/// call it once a frame state).
pub fn assert_cube_open(h: &Headless, app: &mut ViewerApp) -> Vec<(String, egui::Rect)> {
    assert_eq!(app.message(), None);
    assert_eq!(app.scene().map(|s| s.mesh.tets.len()), Some(148_453));
    let shown = mesh_section_texts(h, app);
    assert!(
        shows(&shown, "148453"),
        "the tet count is not shown: {shown:?}"
    );
    shown
}
