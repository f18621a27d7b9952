//! The viewer's state and its frame loop: which frame to ask the worker for (only when
//! something changed; reduced resolution while the user interacts, full when idle), the
//! finished frames shown (blitted by image_paint.rs), and the mouse and keys on the image. Saving
//! and loading the image, camera and TF are in app/files.rs.

mod files;

pub use files::{check_save_size, MAX_SAVE_SIZE};

use crate::camera_control as cam;
use crate::colour_maps::{ColourMap, ColourMaps, PresetFileError};
use crate::image_paint::ShownImage;
use crate::partitions::PartitionsView;
use crate::scene::{Scene, SceneError};
use crate::tf_editor::{TfEditor, TfSource};
use crate::worker::{Frame, FrameRequest, Reply, Request, Worker};
use egui::{Color32, Key, PointerButton, Rect, Sense};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tetcast::camera::Camera;
use tetcast::gpu::renderer::GpuRenderOptions;
use tetcast::gpu::GpuContext;

/// While interacting, images are rendered at 1 / PREVIEW_DIVISOR of the size each way
/// (8: about 0.15 s a frame for the forebody in a 1280×800 window on lavapipe).
pub const PREVIEW_DIVISOR: u32 = 8;
/// The user counts as interacting this long after the last scroll or key, or until a
/// drag's button is let go.
const IDLE_AFTER: Duration = Duration::from_millis(250);
/// Previews are asked for at most this often: on a CPU adapter the UI draws on the same
/// cores, and back-to-back previews starved it (forebody, 1280×800, lavapipe on 2 cores:
/// 13.3 previews/s left the UI at 25 fps).
const PREVIEW_INTERVAL: Duration = Duration::from_millis(80);

/// What the command line (or a test) asks the viewer to open.
#[derive(Debug, Clone, Default)]
pub struct OpenOptions {
    pub mesh: Option<PathBuf>,
    pub field: Option<String>,
    pub camera: Option<PathBuf>,
    pub tf: Option<PathBuf>,
    pub preset: Option<String>,
    pub range: Option<(f64, f64)>,
    /// d0, ParaView's unit distance (`--unit-distance`); default about one cell.
    pub unit_distance: Option<f64>,
    pub orbit: Option<(f64, f64)>,
}

/// What a cached histogram was made of: the field's name and the range.
pub(crate) type HistogramKey = (String, (f64, f64));

/// The last frame on screen.
pub struct Shown {
    /// The frame's display texture, bound for drawing (None if this device cannot draw).
    pub image: Option<ShownImage>,
    pub frame: Box<Frame>,
}

pub struct ViewerApp {
    worker: Option<Worker>,
    egui_renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    device: wgpu::Device,
    pub(crate) scene: Option<Scene>,
    /// The file being opened, while the worker loads it.
    pub(crate) loading: Option<PathBuf>,
    pub(crate) open: OpenOptions,
    pub(crate) camera: Option<Camera>,
    pub(crate) tf: TfEditor,
    pub(crate) options: GpuRenderOptions,
    pub(crate) time_stages: bool,
    pub(crate) shown: Option<Shown>,
    /// The request in the worker's hands, and the last one sent.
    in_flight: Option<FrameRequest>,
    last_sent: Option<FrameRequest>,
    serial: u64,
    /// When the last preview was asked for.
    last_preview_sent: Option<Instant>,
    last_interaction: Option<Instant>,
    /// The last drag ended with its button let go: full quality at once.
    released: bool,
    /// The last input of an interaction that ended (for the time to full quality).
    idle_since: Option<Instant>,
    pub(crate) time_to_full: Option<f64>,
    pub(crate) message: Option<String>,
    pub(crate) path_text: String,
    pub(crate) camera_text: String,
    pub(crate) tf_text: String,
    pub(crate) image_text: String,
    /// The ParaView preset file field.
    pub(crate) maps_text: String,
    /// The colour-map list's added ParaView preset files.
    pub(crate) colour_maps: ColourMaps,
    /// The size the Save section saves at; `None`: the size on screen.
    pub(crate) save_size: Option<(u32, u32)>,
    /// A save request is with the worker.
    pub(crate) saving: bool,
    ui_times: VecDeque<Instant>,
    image_rect: Option<Rect>,
    /// The field's histogram under the opacity curve, for (field, range).
    pub(crate) histogram: Option<(HistogramKey, crate::opacity_editor::Histogram)>,
    /// The partitions panel: P, the partition shown and its view.
    pub(crate) partitions: PartitionsView,
    /// `--log-frames`: one stderr line per UI frame and per volume frame, for timing.
    log_since: Option<Instant>,
    /// The open / save dialog on screen, if any.
    pub(crate) file_dialog: Option<crate::file_dialogs::Dialog>,
}

impl ViewerApp {
    /// The viewer on `gpu` (the device egui draws with); `egui_renderer` is that
    /// device's egui renderer, drawing into targets of `target_format`, which learns to
    /// draw frames (image_paint.rs).
    pub fn new(
        gpu: Result<GpuContext, String>,
        egui_renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
        target_format: wgpu::TextureFormat,
        device: wgpu::Device,
        egui_ctx: &egui::Context,
        open: OpenOptions,
    ) -> Self {
        let installed =
            crate::image_paint::install(&mut egui_renderer.write(), &device, target_format);
        let (worker, message) = match gpu {
            Ok(mut ctx) => {
                // As `tetcast render`: the variable lowers the binding limit planned with.
                let limited = tetcast::gpu::partitioned::apply_binding_limit_var(&mut ctx.limits);
                let wake = egui_ctx.clone();
                (
                    Some(Worker::spawn(ctx, move || wake.request_repaint())),
                    limited.err(),
                )
            }
            Err(e) => (None, Some(e)),
        };
        let message = message.or(installed.err());
        let mut app = Self {
            worker,
            egui_renderer,
            device,
            scene: None,
            loading: None,
            camera: None,
            tf: TfEditor::default(),
            options: GpuRenderOptions::default(),
            time_stages: false,
            shown: None,
            in_flight: None,
            last_sent: None,
            serial: 0,
            last_preview_sent: None,
            last_interaction: None,
            released: false,
            idle_since: None,
            time_to_full: None,
            message,
            path_text: String::new(),
            camera_text: String::new(),
            tf_text: String::new(),
            image_text: "tetcast-view.png".into(),
            maps_text: String::new(),
            colour_maps: ColourMaps::default(),
            save_size: None,
            saving: false,
            ui_times: VecDeque::new(),
            image_rect: None,
            log_since: None,
            histogram: None,
            partitions: PartitionsView::default(),
            file_dialog: None,
            open: open.clone(),
        };
        if let Some(mesh) = &open.mesh {
            app.open_mesh(mesh, open.field.clone());
        }
        app
    }

    /// Asks the worker to open `path`; the camera and TF of `self.open` apply to it.
    pub fn open_mesh(&mut self, path: &Path, field: Option<String>) {
        self.path_text = path.display().to_string();
        if let Some(worker) = &self.worker {
            self.loading = Some(path.to_path_buf());
            self.in_flight = None;
            worker.send(Request::Open {
                path: path.to_path_buf(),
                field,
            });
        }
    }

    pub(crate) fn switch_field(&mut self, name: &str) {
        if let Some(worker) = &self.worker {
            self.loading = self.scene.as_ref().map(|s| s.path.clone());
            self.in_flight = None;
            worker.send(Request::Field(name.to_string()));
        }
    }

    /// A full-quality frame of the current settings is on screen and nothing is pending.
    pub fn settled(&self) -> bool {
        self.loading.is_none()
            && self.in_flight.is_none()
            && self.scene.is_some()
            && self.shown.as_ref().is_some_and(|s| {
                !s.frame.request.preview
                    && self
                        .desired(s.frame.request.width, s.frame.request.height, false)
                        .as_ref()
                        .is_some_and(|d| same_view(d, &s.frame.request))
            })
    }

    /// Logs each UI frame and each volume frame to stderr (seconds since now).
    pub fn log_frames(&mut self) {
        self.log_since = Some(Instant::now());
    }

    fn log(&self, line: impl FnOnce() -> String) {
        if let Some(t0) = self.log_since {
            eprintln!("{:.4} {}", t0.elapsed().as_secs_f64(), line());
        }
    }

    /// The counts and times of the frame on screen.
    pub fn shown_stats(&self) -> Option<&tetcast::gpu::renderer::GpuFrameStats> {
        self.shown.as_ref().map(|s| &s.frame.stats)
    }

    /// Each part's tet steps in the frame on screen, when it was rendered in parts.
    pub fn shown_part_steps(&self) -> Option<&[u64]> {
        self.shown.as_ref()?.frame.part_steps.as_deref()
    }

    /// The frame on screen, as it was requested (camera, TF, size, options).
    pub fn shown_request(&self) -> Option<&FrameRequest> {
        self.shown.as_ref().map(|s| &s.frame.request)
    }

    /// The open mesh and field, once loaded.
    pub fn scene(&self) -> Option<&Scene> {
        self.scene.as_ref()
    }

    /// The error or problem shown to the user, if any.
    pub fn message(&self) -> Option<&str> {
        self.message.as_deref()
    }

    /// The texture of the frame on screen.
    pub fn shown_texture(&self) -> Option<&wgpu::Texture> {
        self.shown.as_ref().map(|s| &s.frame.texture)
    }

    /// Where the volume image was drawn last, in points.
    pub fn image_rect(&self) -> Option<Rect> {
        self.image_rect
    }

    /// Adds the ParaView colour-map preset file `path` to the colour-map list (read
    /// again if it was added before); what came of it goes to the message line.
    pub fn add_colour_map_file(&mut self, path: &Path) {
        self.maps_text = path.display().to_string();
        self.message = Some(match self.colour_maps.add(path) {
            Ok(report) => report,
            Err(e) => e.error().message.clone(),
        });
    }

    /// The colour-map list: the built-in presets, then the added files' maps.
    pub fn colour_maps(&self) -> Vec<ColourMap> {
        self.colour_maps.list()
    }

    /// Applies `map` of the colour-map list (a ParaView map over the current range with
    /// the current opacity kept, see `TfEditor::choose`); a problem goes to the message
    /// line and the TF stays.
    pub fn choose_colour_map(&mut self, map: &ColourMap) {
        let Some(scene) = &self.scene else { return };
        let source = match map {
            ColourMap::Builtin { name, .. } => TfSource::Preset(name.to_string()),
            ColourMap::ParaView(m) => TfSource::ParaView(m.clone()),
        };
        let result = self.tf.choose(source, scene);
        self.report(result);
        // Edits preview at reduced size like camera moves, then refine when idle.
        self.interacted();
    }

    /// The TF settings, for scripted edits (tests); call [`ViewerApp::tf_changed`] after.
    pub fn tf_editor_mut(&mut self) -> &mut TfEditor {
        &mut self.tf
    }

    /// The partitions panel's state.
    pub fn partitions(&self) -> &PartitionsView {
        &self.partitions
    }

    /// The partitions panel's settings, for scripted edits (tests): P, the view.
    pub fn partitions_mut(&mut self) -> &mut PartitionsView {
        &mut self.partitions
    }

    /// Rebuilds the TF after its settings changed; a problem goes to the message line.
    pub fn tf_changed(&mut self) {
        if let Some(scene) = &self.scene {
            if let Err(e) = self.tf.rebuild(scene) {
                self.message = Some(e.message);
            }
        }
    }

    pub(crate) fn report(&mut self, result: Result<(), SceneError>) {
        match result {
            Ok(()) => self.message = None,
            Err(e) => self.message = Some(e.message),
        }
    }

    /// UI frames per second over the last second.
    pub(crate) fn ui_fps(&self) -> f64 {
        match (self.ui_times.front(), self.ui_times.back()) {
            (Some(a), Some(b)) if self.ui_times.len() > 1 => {
                (self.ui_times.len() - 1) as f64 / (*b - *a).as_secs_f64().max(1e-9)
            }
            _ => 0.0,
        }
    }

    /// One UI frame: replies, panels, the image, then the next request.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let now = Instant::now();
        self.ui_times.push_back(now);
        while self
            .ui_times
            .front()
            .is_some_and(|t| now - *t > Duration::from_secs(1))
        {
            self.ui_times.pop_front();
        }
        self.log(|| format!("ui interacting={}", self.interacting()));
        self.take_replies();
        self.take_dropped_files(ui.ctx());
        // Not filled: the clear colour is the panel colour (image_paint.rs).
        egui::Panel::left("controls")
            .frame(egui::Frame::side_top_panel(ui.style()).fill(Color32::TRANSPARENT))
            .default_size(300.0)
            .resizable(true)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| crate::panels::controls(self, ui));
            });
        egui::CentralPanel::no_frame().show(ui, |ui| self.image_view(ui));
        crate::file_dialogs::show(self, ui.ctx());
        self.schedule(ui.ctx());
    }

    fn take_replies(&mut self) {
        let Some(worker) = &self.worker else { return };
        for reply in worker.replies() {
            match reply {
                Reply::Opened(scene) => self.opened(*scene),
                Reply::Failed(e) => {
                    self.saving = false;
                    self.loading = None;
                    self.in_flight = None;
                    self.message = Some(e.message);
                }
                Reply::Frame(frame) => self.show_frame(frame),
                Reply::Stopped(text) => {
                    self.saving = false;
                    self.loading = None;
                    self.in_flight = None;
                    self.message = Some(format!(
                        "the render thread stopped ({text}); nothing more will render: \
                         restart the viewer"
                    ));
                }
                Reply::Saved(path) => {
                    self.saving = false;
                    self.message = Some(format!("saved {}", path.display()));
                }
                Reply::Partitioned(result) => {
                    // A partition of a mesh since replaced is dropped.
                    let open = self.scene.as_ref().map(|s| &s.path);
                    let result = result.and_then(|p| {
                        if open == Some(&p.path) {
                            Ok(p)
                        } else {
                            Err("the mesh changed while partitioning".into())
                        }
                    });
                    self.partitions.answered(result);
                }
            }
        }
    }

    fn opened(&mut self, mut scene: Scene) {
        let (lo, hi) = scene.bounds();
        let same_mesh = self.scene.as_ref().is_some_and(|s| s.path == scene.path);
        self.loading = None;
        self.message = None;
        if !same_mesh {
            self.partitions.clear();
        }
        self.partitions.require(scene.parts_needed);
        let open = std::mem::take(&mut self.open);
        match open.unit_distance {
            Some(d0) if d0.is_finite() && d0 > 0.0 => scene.unit_distance = d0,
            Some(d0) => self.message = Some(format!("--unit-distance {d0}: must be > 0")),
            None => {}
        }
        // The camera: the one asked for, else the current one (same mesh), else framed.
        let camera = match &open.camera {
            Some(path) => match Camera::from_json_file(path) {
                Ok((c, _)) => Some(c),
                Err(e) => {
                    self.message = Some(e.to_string());
                    None
                }
            },
            None => None,
        };
        self.camera = camera
            .or_else(|| same_mesh.then(|| self.camera.clone()).flatten())
            .or_else(|| {
                open.orbit
                    .map(|(az, el)| cam::framed(lo, hi, az, el, false))
            })
            .or_else(|| Some(cam::reset(lo, hi, false)));
        if let Some(path) = &open.tf {
            self.tf_text = path.display().to_string();
            self.tf.source = crate::tf_editor::TfSource::File(path.clone());
        } else if let Some(name) = &open.preset {
            self.tf.source = crate::tf_editor::TfSource::Preset(name.clone());
        }
        if open.range.is_some() {
            self.tf.range = open.range;
        } else if !same_mesh {
            self.tf.range = None;
        }
        let result = self.tf.rebuild(&scene);
        self.scene = Some(scene);
        if let Err(e) = result {
            self.message = Some(e.message);
            // The file's TF failed: fall back to the default preset so something shows.
            self.tf = TfEditor::default();
            self.tf_changed();
        }
    }

    fn show_frame(&mut self, frame: Box<Frame>) {
        if self.in_flight.as_ref().map(|r| r.serial) == Some(frame.request.serial) {
            self.in_flight = None;
        }
        let image = ShownImage::new(&self.egui_renderer.read(), &self.device, &frame.texture);
        self.log(|| {
            let r = &frame.request;
            format!(
                "frame preview={} {}x{} {:.4}s",
                r.preview, r.width, r.height, frame.seconds
            )
        });
        if !frame.request.preview {
            if let Some(since) = self.idle_since.take() {
                self.time_to_full = Some(since.elapsed().as_secs_f64());
            }
        }
        self.shown = Some(Shown { image, frame });
    }

    fn take_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        let Some(path) = dropped.into_iter().next() else {
            return;
        };
        let json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        if !json {
            self.open_mesh(&path, None);
            return;
        }
        // A .json: ParaView colour-map presets for the list, else a TF in the simple form.
        match self.colour_maps.add(&path) {
            Ok(report) => {
                self.maps_text = path.display().to_string();
                self.message = Some(report);
            }
            Err(PresetFileError::SimpleForm(_)) if self.scene.is_some() => self.load_tf(&path),
            Err(PresetFileError::SimpleForm(e)) => self.message = Some(e.message),
            Err(PresetFileError::Bad(e)) => self.message = Some(e.message),
        }
    }

    /// The volume image, filling the central panel, and the mouse on it.
    fn image_view(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        self.image_rect = Some(rect);
        let response = ui.allocate_rect(rect, Sense::click_and_drag());
        if let Some(shown) = &self.shown {
            // Drawn at the size it was rendered for (1:1 in pixels at full quality).
            let ppp = ui.ctx().pixels_per_point();
            let r = &shown.frame.request;
            let (w, h) = if r.preview {
                (rect.width(), rect.height())
            } else {
                (r.width as f32 / ppp, r.height as f32 / ppp)
            };
            let image_rect = Rect::from_min_size(rect.min, egui::vec2(w, h));
            // Black only where no image is (the panels are not filled: image_paint.rs).
            let painter = ui.painter();
            for strip in [
                Rect::from_min_max(egui::pos2(image_rect.max.x, rect.min.y), rect.max),
                Rect::from_min_max(
                    egui::pos2(rect.min.x, image_rect.max.y),
                    egui::pos2(image_rect.max.x.min(rect.max.x), rect.max.y),
                ),
            ] {
                if strip.is_positive() {
                    painter.rect_filled(strip, 0.0, Color32::BLACK);
                }
            }
            if let Some(image) = &shown.image {
                painter.add(image.shape(image_rect));
            }
            self.draw_parts(ui, rect);
        } else {
            ui.painter().rect_filled(rect, 0.0, Color32::BLACK);
            let text = match (&self.loading, &self.scene) {
                (Some(p), _) => format!("opening {} …", p.display()),
                (None, None) => "open a mesh: a path on the left, or drop a file here".into(),
                (None, Some(s)) if s.parts_needed > 1 && self.partitions.current().is_none() => {
                    format!(
                        "the mesh does not fit one storage binding: partitioning it into {} parts …",
                        self.partitions.wanted
                    )
                }
                (None, Some(_)) => "rendering …".into(),
            };
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                text,
                egui::FontId::proportional(16.0),
                Color32::GRAY,
            );
        }
        self.handle_input(ui, &response, rect);
    }

    /// The partitions panel's coloured parts over the image, with the current camera
    /// (so they follow a drag at once).
    fn draw_parts(&mut self, ui: &egui::Ui, rect: Rect) {
        let Some(camera) = &self.camera else { return };
        let ppp = ui.ctx().pixels_per_point();
        if let Some(mesh) = self.partitions.mesh(camera, rect, ppp) {
            ui.painter()
                .with_clip_rect(rect)
                .add(egui::Shape::Mesh(mesh));
        }
    }

    fn handle_input(&mut self, ui: &egui::Ui, response: &egui::Response, rect: Rect) {
        let Some(camera) = self.camera.as_mut() else {
            return;
        };
        let mut moved = false;
        let delta = response.drag_delta();
        let (dx, dy) = (delta.x as f64, delta.y as f64);
        let shift = ui.input(|i| i.modifiers.shift);
        if response.dragged() && (dx != 0.0 || dy != 0.0) {
            let panning = response.dragged_by(PointerButton::Secondary)
                || response.dragged_by(PointerButton::Middle)
                || (shift && response.dragged_by(PointerButton::Primary));
            if panning {
                cam::pan(camera, dx, dy, rect.height() as f64);
            } else {
                cam::orbit(camera, dx, dy);
            }
            moved = true;
        }
        if response.dragged() {
            moved = true;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y) as f64;
            if scroll != 0.0 {
                cam::zoom(camera, cam::zoom_of_scroll(scroll));
                moved = true;
            }
        }
        if !ui.ctx().egui_wants_keyboard_input() {
            let step = 5.0 / 0.4;
            ui.input(|i| {
                let held = |k| i.key_down(k);
                let (sx, sy) = (
                    (held(Key::ArrowRight) as i32 - held(Key::ArrowLeft) as i32) as f64,
                    (held(Key::ArrowDown) as i32 - held(Key::ArrowUp) as i32) as f64,
                );
                if sx != 0.0 || sy != 0.0 {
                    if i.modifiers.shift {
                        cam::pan(camera, sx * 10.0, sy * 10.0, rect.height() as f64);
                    } else {
                        cam::orbit(camera, sx * step * 0.2, sy * step * 0.2);
                    }
                    moved = true;
                }
                let zoom =
                    held(Key::Plus) as i32 + held(Key::Equals) as i32 - held(Key::Minus) as i32;
                if zoom != 0 {
                    cam::zoom(camera, 1.03f64.powi(zoom));
                    moved = true;
                }
                let fly = held(Key::W) as i32 - held(Key::S) as i32;
                if fly != 0 {
                    cam::fly(camera, fly as f64 * 0.3);
                    moved = true;
                }
            });
            if ui.input(|i| i.key_pressed(Key::R)) {
                if let Some(scene) = &self.scene {
                    let (lo, hi) = scene.bounds();
                    *camera = cam::reset(lo, hi, camera.parallel);
                }
            }
        }
        if moved {
            self.interacted();
        }
        if response.drag_stopped() {
            self.released = true;
        }
    }

    /// Marks the user as interacting now (previews until idle).
    pub(crate) fn interacted(&mut self) {
        self.last_interaction = Some(Instant::now());
        self.released = false;
        self.idle_since = None;
        self.log(|| "input".into());
    }

    fn interacting(&self) -> bool {
        !self.released
            && self
                .last_interaction
                .is_some_and(|t| t.elapsed() < IDLE_AFTER)
    }

    /// The frame the current settings call for at `width` × `height` pixels.
    fn desired(&self, width: u32, height: u32, preview: bool) -> Option<FrameRequest> {
        let (camera, tf) = (self.camera.clone()?, self.tf.tf()?.clone());
        let (width, height) = if preview {
            (
                width.div_ceil(PREVIEW_DIVISOR).max(1),
                height.div_ceil(PREVIEW_DIVISOR).max(1),
            )
        } else {
            (width.max(1), height.max(1))
        };
        Some(FrameRequest {
            camera,
            tf,
            width,
            height,
            options: self.options,
            preview,
            instrument: self.time_stages,
            in_parts: self.partitions.render_in(),
            serial: 0,
        })
    }

    /// Sends the next request when the worker is free and the view changed.
    fn schedule(&mut self, ctx: &egui::Context) {
        let (Some(rect), Some(worker)) = (self.image_rect, &self.worker) else {
            return;
        };
        if self.loading.is_some() || self.scene.is_none() {
            return;
        }
        if let Some((parts, method)) = self.partitions.next_request() {
            self.partitions.pending = Some((parts, method));
            worker.send(Request::Partition { parts, method });
        }
        let ppp = ctx.pixels_per_point();
        let (w, h) = (
            (rect.width() * ppp).round() as u32,
            (rect.height() * ppp).round() as u32,
        );
        let interacting = self.interacting();
        if interacting {
            // Come back when the user may have stopped.
            ctx.request_repaint_after(IDLE_AFTER);
        } else if self.last_interaction.is_some() && self.idle_since.is_none() {
            self.idle_since = self.last_interaction;
            self.last_interaction = None;
        }
        let Some(mut request) = self.desired(w, h, interacting) else {
            return;
        };
        // A mesh beyond one binding waits for its parts (the partitions panel asks).
        if request.in_parts.is_none() && self.partitions.required > 1 {
            return;
        }
        // One frame in flight, except that a preview (the user moves again) may follow a
        // full-quality frame, which the worker then gives up at its next slice.
        if self
            .in_flight
            .as_ref()
            .is_some_and(|f| f.preview || !request.preview)
        {
            return;
        }
        let unchanged = self
            .last_sent
            .as_ref()
            .is_some_and(|r| same_view(r, &request));
        if unchanged {
            return;
        }
        if request.preview {
            let since = self.last_preview_sent.map(|t| t.elapsed());
            if let Some(wait) = since.and_then(|s| PREVIEW_INTERVAL.checked_sub(s)) {
                ctx.request_repaint_after(wait);
                return;
            }
            self.last_preview_sent = Some(Instant::now());
        }
        self.serial += 1;
        request.serial = self.serial;
        self.in_flight = Some(request.clone());
        self.last_sent = Some(request.clone());
        worker.send(Request::Frame(request));
    }
}

/// Two requests that would give the same image.
fn same_view(a: &FrameRequest, b: &FrameRequest) -> bool {
    FrameRequest {
        serial: 0,
        instrument: false,
        ..a.clone()
    } == FrameRequest {
        serial: 0,
        instrument: false,
        ..b.clone()
    }
}
