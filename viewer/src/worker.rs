//! The render worker: a thread that owns the renderer, takes the newest request, renders
//! it on the shared device and hands back a texture. Everything that waits on the GPU
//! (the entry total's readback, submit-and-wait) runs here, never on the UI thread, and
//! so does the partitions panel's partitioning (METIS) and rendering in parts.

use crate::partitions::{Parts, PartsRef};
use crate::scene::{Scene, SceneError};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::Arc;
use std::time::Instant;
use tetcast::camera::Camera;
use tetcast::gpu::display::{upload_image, DisplayPass};
use tetcast::gpu::partitioned::{parts_needed, PartitionedRenderer};
use tetcast::gpu::renderer::GpuRenderError;
use tetcast::gpu::renderer::{GpuFrameStats, GpuRenderOptions, GpuRenderer};
use tetcast::gpu::GpuContext;
use tetcast::partition::Partitioner;
use tetcast::transfer::TransferFunction;

/// What the UI asks of the worker.
pub enum Request {
    /// Load a mesh (field `field`, or the default) and build its renderer.
    Open {
        path: PathBuf,
        field: Option<String>,
    },
    /// Switch to another field of the open mesh (the renderer is built again).
    Field(String),
    /// One frame. Only the newest waiting frame request is rendered.
    Frame(FrameRequest),
    /// Render `request` again with its image read back and write it to `path` (.png
    /// over black, or .exr), with the CLI's metadata.
    Save {
        path: PathBuf,
        request: FrameRequest,
    },
    /// Partition the open mesh into `parts` by `method` and build each part's faces
    /// (the partitions panel). Only the newest waiting one is done.
    Partition { parts: usize, method: Partitioner },
}

/// One frame to render.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRequest {
    pub camera: Camera,
    pub tf: TransferFunction,
    pub width: u32,
    pub height: u32,
    pub options: GpuRenderOptions,
    /// Reduced resolution while the user drags: shown as a preview.
    pub preview: bool,
    /// Wait after each stage to time it (slower).
    pub instrument: bool,
    /// Render in the parts of this partition (one the worker built), as `tetcast render
    /// --partitions P` does, for each part's tet steps; `None`: the whole mesh.
    pub in_parts: Option<PartsRef>,
    /// Counts up with each request, so the UI knows which one a frame answers.
    pub serial: u64,
}

/// What the worker tells the UI.
pub enum Reply {
    Opened(Box<Scene>),
    Failed(SceneError),
    Frame(Box<Frame>),
    Saved(PathBuf),
    /// The answer to [`Request::Partition`].
    Partitioned(Result<Arc<Parts>, String>),
    /// The render thread panicked and has ended: the panic's text.
    Stopped(String),
}

/// A finished frame: its texture on the shared device, already written.
pub struct Frame {
    pub texture: wgpu::Texture,
    pub request: FrameRequest,
    pub stats: GpuFrameStats,
    /// Request handed over to frame done, including the display pass.
    pub seconds: f64,
    /// Rendered in parts ([`FrameRequest::in_parts`]): each part's tet steps.
    pub part_steps: Option<Vec<u64>>,
}

/// The UI's end of the worker. Dropping it ends the thread and waits for it, so that
/// its GPU objects are gone before the process exits (a thread still tearing down its
/// device at exit crashed lavapipe under load: SIGSEGV after a passing test).
pub struct Worker {
    sender: Option<Sender<Request>>,
    /// The serial of the newest frame request sent (a frame being rendered for an
    /// older one is given up at its next slice).
    newest: Arc<AtomicU64>,
    receiver: Receiver<Reply>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Drop for Worker {
    fn drop(&mut self) {
        // The thread ends once its requests' sender is gone.
        self.sender = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl Worker {
    /// Starts the thread; `wake` is called after each reply (the UI's repaint request).
    pub fn spawn(ctx: GpuContext, wake: impl Fn() + Send + 'static) -> Self {
        let (sender, requests) = mpsc::channel();
        let (replies, receiver) = mpsc::channel();
        let newest = Arc::new(AtomicU64::new(0));
        let newest_sent = newest.clone();
        let thread = std::thread::Builder::new()
            .name("tetcast render".into())
            .spawn(move || {
                // A panic (a wgpu-core 30 race between two threads polling one device,
                // gfx-rs/wgpu#9958, is one) must not end rendering in silence: the UI is
                // told, with the panic's text.
                let told = replies.clone();
                let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    run(ctx, requests, replies, newest_sent, &wake)
                }));
                if let Err(payload) = ran {
                    let text = payload
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_else(|| "no message".into());
                    let _ = told.send(Reply::Stopped(text));
                    wake();
                }
            })
            .expect("spawning the render thread");
        Self {
            sender: Some(sender),
            newest,
            receiver,
            thread: Some(thread),
        }
    }

    pub fn send(&self, request: Request) {
        if let Request::Frame(frame) = &request {
            self.newest.fetch_max(frame.serial, Ordering::SeqCst);
        }
        // The thread ends only when this sender is dropped.
        if let Some(sender) = &self.sender {
            let _ = sender.send(request);
        }
    }

    /// The replies waiting, without blocking.
    pub fn replies(&self) -> Vec<Reply> {
        self.receiver.try_iter().collect()
    }
}

/// A full-quality frame's march is cut into this many slices of its pixels, each waited
/// for before the next (the lists are filled once; previews are one slice), so that a
/// frame given up for a newer request (the user moves again) stops at the next slice.
/// Before, a frame came in 4 windows whose lists were each filled again: on the
/// forebody at 1280×800 (2 cores) full quality came 1.37–1.46 s after the last input,
/// with slices 1.03–1.09 s. The UI still draws only about 4 frames a second while a
/// full frame renders, with 1, 8 or 16 slices alike: its hold is elsewhere.
pub const MARCH_SLICES: u32 = 4;

struct State {
    ctx: GpuContext,
    /// The newest frame request's serial ([`Worker::send`]) and the one being rendered
    /// (u64::MAX while saving: a save is never given up).
    newest: Arc<AtomicU64>,
    rendering: Arc<AtomicU64>,
    display: Option<DisplayPass>,
    /// The open scene and its whole-mesh renderer (none when the mesh does not fit one
    /// storage binding: it renders in parts, [`Scene::parts_needed`]).
    scene: Option<(Scene, Option<GpuRenderer>)>,
    /// The TF the renderer holds, so an unchanged TF is not uploaded again.
    tf: Option<TransferFunction>,
    /// The open scene's renderer in parts, once a frame asked for it.
    in_parts: Option<InParts>,
}

/// The open scene rendered in parts.
struct InParts {
    parts: PartsRef,
    renderer: PartitionedRenderer,
    /// The TF the renderer holds.
    tf: TransferFunction,
}

fn run(
    ctx: GpuContext,
    requests: Receiver<Request>,
    replies: Sender<Reply>,
    newest: Arc<AtomicU64>,
    wake: impl Fn(),
) {
    let mut state = State {
        newest,
        rendering: Arc::new(AtomicU64::new(u64::MAX)),
        ctx,
        display: None,
        scene: None,
        tf: None,
        in_parts: None,
    };
    while let Ok(first) = requests.recv() {
        // Coalesce: keep every open / field request in order, but only the last frame
        // and the last partition.
        let mut pending = vec![first];
        pending.extend(requests.try_iter());
        let last_frame = pending.iter().rposition(|r| matches!(r, Request::Frame(_)));
        let last_partition = pending
            .iter()
            .rposition(|r| matches!(r, Request::Partition { .. }));
        for (k, request) in pending.into_iter().enumerate() {
            let reply = match request {
                Request::Open { path, field } => Some(state.open(path, field)),
                Request::Field(name) => state.switch_field(&name),
                Request::Frame(frame) if Some(k) == last_frame => state.frame(frame),
                Request::Frame(_) => None,
                Request::Save { path, request } => state.save(path, request),
                Request::Partition { parts, method } if Some(k) == last_partition => {
                    Some(state.partition(parts, method))
                }
                Request::Partition { .. } => None,
            };
            if let Some(reply) = reply {
                if replies.send(reply).is_err() {
                    return;
                }
                wake();
            }
        }
    }
}

impl State {
    /// Opens `path`; on an error the open scene, if any, stays.
    fn open(&mut self, path: PathBuf, field: Option<String>) -> Reply {
        match Scene::open(&path, field.as_deref()) {
            Ok(scene) => self.build(scene),
            Err(e) => Reply::Failed(e),
        }
    }

    fn switch_field(&mut self, name: &str) -> Option<Reply> {
        let (scene, _) = self.scene.as_ref()?;
        Some(match scene.clone().with_field(name) {
            Ok(scene) => self.build(scene),
            Err(e) => Reply::Failed(e),
        })
    }

    /// The renderer of `scene`, replacing the open one only once it is built. A mesh
    /// beyond one storage binding gets none: its frames render in the parts the UI asks
    /// for, at least [`Scene::parts_needed`], as `tetcast render` splits it.
    fn build(&mut self, mut scene: Scene) -> Reply {
        scene.parts_needed = parts_needed(scene.mesh.tets.len(), &self.ctx.limits);
        if scene.parts_needed > 1 {
            self.in_parts = None;
            // No whole-mesh renderer holds a TF (the parts' renderer keeps its own).
            self.tf = None;
            self.scene = Some((scene.clone(), None));
            return Reply::Opened(Box::new(scene));
        }
        let renderer = GpuRenderer::new(
            self.ctx.clone(),
            &scene.mesh,
            &scene.topology,
            &scene.field().values,
            &scene.default_tf,
        );
        match renderer {
            Ok(mut renderer) => {
                renderer.set_wait_between_windows(true);
                // A frame for an older request than the newest is given up at its next
                // slice: once the user moves again, previews need not wait for it.
                let (newest, rendering) = (self.newest.clone(), self.rendering.clone());
                renderer.set_cancel(Some(Arc::new(move || {
                    newest.load(Ordering::SeqCst) > rendering.load(Ordering::SeqCst)
                })));
                // The parts' renderer holds the old field (or mesh).
                self.in_parts = None;
                self.tf = Some(scene.default_tf.clone());
                self.scene = Some((scene.clone(), Some(renderer)));
                Reply::Opened(Box::new(scene))
            }
            Err(e) => Reply::Failed(SceneError::new(&scene.path, e.to_string())),
        }
    }

    /// The open mesh in `parts` parts, through the CLI's partition cache.
    fn partition(&self, parts: usize, method: Partitioner) -> Reply {
        let Some((scene, _)) = &self.scene else {
            return Reply::Partitioned(Err("no mesh open".into()));
        };
        let cache = tetcast::cache::Cache::default_dir().map(tetcast::cache::Cache::new);
        let built = Parts::build(
            scene.path.clone(),
            &scene.mesh,
            &scene.topology,
            parts,
            method,
            cache.as_ref(),
        );
        Reply::Partitioned(built.map(Arc::new))
    }

    fn save(&mut self, path: PathBuf, request: FrameRequest) -> Option<Reply> {
        self.rendering.store(u64::MAX, Ordering::SeqCst);
        let image = match request.in_parts.clone() {
            Some(parts) => self
                .parts_renderer(&request, parts)
                .and_then(|r| {
                    r.render(
                        &request.camera,
                        request.width,
                        request.height,
                        &request.options,
                    )
                    .map_err(|e| e.to_string())
                })
                .map(|(image, _)| image),
            None => {
                let (scene, renderer) = with_tf(&mut self.scene, &mut self.tf, &request.tf)?;
                match renderer {
                    Some(r) => r
                        .render(
                            &request.camera,
                            request.width,
                            request.height,
                            &request.options,
                        )
                        .map(|(image, _)| image)
                        .map_err(|e| e.to_string()),
                    None => Err(whole_refused(scene)),
                }
            }
        };
        let result = image.and_then(|image| {
            crate::save::write_image(&path, &image, &request).map_err(|e| e.to_string())
        });
        Some(match result {
            Ok(()) => Reply::Saved(path),
            Err(e) => Reply::Failed(SceneError::new(&path, e)),
        })
    }

    fn frame(&mut self, request: FrameRequest) -> Option<Reply> {
        let start = Instant::now();
        if let Some(parts) = request.in_parts.clone() {
            return self.frame_in_parts(request, parts, start);
        }
        // Rendering whole again: the parts' copy of the mesh leaves the device.
        self.in_parts = None;
        let (scene, renderer) = with_tf(&mut self.scene, &mut self.tf, &request.tf)?;
        let failed = |e: String| Some(Reply::Failed(SceneError::new(&scene.path, e)));
        let Some(renderer) = renderer else {
            return failed(whole_refused(scene));
        };
        self.rendering.store(request.serial, Ordering::SeqCst);
        // Previews are small: slices would only add waits.
        renderer.set_march_slices(if request.preview { 1 } else { MARCH_SLICES });
        let stats = match renderer.render_on_device(
            &request.camera,
            request.width,
            request.height,
            &request.options,
            request.instrument,
        ) {
            Ok(stats) => stats,
            // A newer request waits: it is next, and this one gets no reply.
            Err(GpuRenderError::Cancelled) => return None,
            Err(e) => return failed(format!("rendering: {e}")),
        };
        let display = match &mut self.display {
            Some(d) => d,
            None => match DisplayPass::new(&self.ctx) {
                Ok(d) => self.display.insert(d),
                Err(e) => return failed(format!("display pass: {e}")),
            },
        };
        let (rgba, width, height) = renderer.frame_rgba()?;
        let mut encoder = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("display"),
            });
        let texture = match display.encode(&self.ctx, &mut encoder, rgba, width, height) {
            Ok(t) => t,
            Err(e) => return failed(format!("display pass: {e}")),
        };
        // Waited for here so the frame time is the real one and the UI never draws a
        // texture the device is still writing.
        if let Err(e) = self.ctx.submit_and_wait(encoder) {
            return failed(format!("display pass: {e}"));
        }
        Some(Reply::Frame(Box::new(Frame {
            texture,
            request,
            stats,
            seconds: start.elapsed().as_secs_f64(),
            part_steps: None,
        })))
    }

    /// The renderer in `parts` (built on first use, again when the parts change) with
    /// the request's TF.
    fn parts_renderer(
        &mut self,
        request: &FrameRequest,
        parts: PartsRef,
    ) -> Result<&mut PartitionedRenderer, String> {
        let Some((scene, _)) = self.scene.as_ref() else {
            return Err("no mesh open".into());
        };
        let count = parts.0.count();
        // The library's split asserts that the partition is of this mesh.
        if parts.0.path != scene.path || parts.0.partition.part_of.len() != scene.mesh.tets.len() {
            return Err(format!("the {count} parts are of another mesh"));
        }
        if self.in_parts.as_ref().is_none_or(|p| p.parts != parts) {
            // The old parts' buffers go before the new ones are made.
            self.in_parts = None;
            let renderer = PartitionedRenderer::new(
                self.ctx.clone(),
                &scene.mesh,
                &scene.topology,
                &scene.field().values,
                &request.tf,
                &parts.0.partition,
            )
            .map_err(|e| format!("rendering in {count} parts: {e}"))?;
            self.in_parts = Some(InParts {
                parts,
                renderer,
                tf: request.tf.clone(),
            });
        }
        let in_parts = self.in_parts.as_mut().expect("made above");
        if in_parts.tf != request.tf {
            in_parts.renderer.set_transfer_function(&request.tf);
            in_parts.tf = request.tf.clone();
        }
        Ok(&mut in_parts.renderer)
    }

    /// A frame rendered in `parts` (its renderer built on first use), composited on the
    /// host and uploaded as the display texture: the partitioned renderer reads its
    /// image back anyway, so the display pass has nothing to start from.
    fn frame_in_parts(
        &mut self,
        request: FrameRequest,
        parts: PartsRef,
        start: Instant,
    ) -> Option<Reply> {
        let path = self.scene.as_ref()?.0.path.clone();
        let failed = |e: String| Some(Reply::Failed(SceneError::new(&path, e)));
        let count = parts.0.count();
        let renderer = match self.parts_renderer(&request, parts) {
            Ok(r) => r,
            Err(e) => return failed(e),
        };
        let (image, parted) = match renderer.render(
            &request.camera,
            request.width,
            request.height,
            &request.options,
        ) {
            Ok(frame) => frame,
            Err(e) => return failed(format!("rendering in {count} parts: {e}")),
        };
        let texture = upload_image(&self.ctx, &image);
        let mut stats = GpuFrameStats::sum(parted.parts.iter());
        // Pixels with a ray, not the parts' rays added up.
        stats.rays = parted.rays;
        stats.seconds.frame = parted.frame_seconds;
        Some(Reply::Frame(Box::new(Frame {
            texture,
            request,
            stats,
            seconds: start.elapsed().as_secs_f64(),
            part_steps: Some(parted.parts.iter().map(|p| p.tet_steps).collect()),
        })))
    }
}

/// The open scene and its whole-mesh renderer, if any, with `tf` set (uploaded only
/// when it differs from `held`, the TF it holds).
fn with_tf<'a>(
    scene: &'a mut Option<(Scene, Option<GpuRenderer>)>,
    held: &mut Option<TransferFunction>,
    tf: &TransferFunction,
) -> Option<(&'a Scene, Option<&'a mut GpuRenderer>)> {
    let (scene, renderer) = scene.as_mut()?;
    let mut renderer = renderer.as_mut();
    if let Some(r) = renderer.as_deref_mut() {
        if held.as_ref() != Some(tf) {
            r.set_transfer_function(tf);
            *held = Some(tf.clone());
        }
    }
    Some((scene, renderer))
}

/// Why `scene` cannot render whole.
fn whole_refused(scene: &Scene) -> String {
    format!(
        "{} tets do not fit one storage binding: the mesh renders in at least {} parts",
        scene.mesh.tets.len(),
        scene.parts_needed
    )
}
