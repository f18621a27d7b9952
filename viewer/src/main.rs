//! `tetcast-viewer [MESH]`: opens a window, a mesh (the demo forebody when none is
//! given) and renders it interactively on eframe's wgpu device.

use anyhow::{bail, Result};
use clap::Parser;
use std::path::PathBuf;
use std::time::Duration;
use tetcast::camera::parse_orbit;
use tetcast::gpu::device::ensure_runtime_dir;
use tetcast::transfer::parse_range;
use tetcast_viewer::scene::find_demo;
use tetcast_viewer::screenshot::Screenshot;
use tetcast_viewer::{gpu_setup, OpenOptions, ViewerApp};

#[derive(Parser)]
#[command(
    name = "tetcast-viewer",
    version,
    about = "Interactive viewer of tetcast's volume renderer"
)]
struct Args {
    /// Mesh file (.vtk, .vtu, .pvtu, .msh, .off); default: the demo forebody in data/.
    mesh: Option<PathBuf>,
    /// Field to render (default: the first point field).
    #[arg(long)]
    field: Option<String>,
    /// Camera JSON, as `tetcast render --camera` reads it.
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Transfer function JSON (simple or ParaView), as `tetcast render --tf` reads it.
    #[arg(long)]
    tf: Option<PathBuf>,
    /// A built-in preset (`tetcast presets`).
    #[arg(long)]
    preset: Option<String>,
    /// Scalar range LO,HI the TF is stretched to.
    #[arg(long)]
    range: Option<String>,
    /// d0, the distance over which opacity a gives extinction τ = a / d0 (ParaView's
    /// unit distance); default about one cell.
    #[arg(long)]
    unit_distance: Option<f64>,
    /// Initial view AZ,EL in degrees (as `tetcast render --orbit`).
    #[arg(long)]
    orbit: Option<String>,
    /// Vulkan adapter whose name contains this.
    #[arg(long)]
    adapter: Option<String>,
    /// Window size WxH in points.
    #[arg(long, default_value = "1280x800")]
    size: String,
    /// Save a screenshot of the window once the first full-quality frame is shown, then
    /// exit 0 (non-zero past --screenshot-timeout).
    #[arg(long)]
    screenshot: Option<PathBuf>,
    /// Seconds --screenshot waits for the full-quality frame.
    #[arg(long, default_value_t = 60.0)]
    screenshot_timeout: f64,
    /// Print a line per UI frame and per volume frame to stderr (for timing).
    #[arg(long, hide = true)]
    log_frames: bool,
}

fn main() -> Result<()> {
    ensure_runtime_dir();
    let args = Args::parse();
    let Some((w, h)) = args
        .size
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<f32>().ok()?, h.parse::<f32>().ok()?)))
    else {
        bail!("--size {}: expected WxH, e.g. 1280x800", args.size);
    };
    let mut open = OpenOptions {
        mesh: args.mesh,
        field: args.field,
        camera: args.camera,
        tf: args.tf,
        preset: args.preset,
        range: args.range.as_deref().map(parse_range).transpose()?,
        unit_distance: args.unit_distance,
        orbit: args
            .orbit
            .as_deref()
            .map(parse_orbit)
            .transpose()
            .map_err(anyhow::Error::msg)?,
    };
    if open.mesh.is_none() {
        // No mesh given: the demo scene, with its camera and TF unless others are given.
        if let Some(demo) = find_demo() {
            open.mesh = Some(demo.mesh);
            if open.camera.is_none() && open.orbit.is_none() {
                open.camera = Some(demo.camera);
            }
            if open.tf.is_none() && open.preset.is_none() {
                open.tf = Some(demo.tf);
            }
        }
    }
    let log_frames = args.log_frames;
    let screenshot = args
        .screenshot
        .map(|path| Screenshot::new(path, Duration::from_secs_f64(args.screenshot_timeout)));
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([w, h])
            .with_title("tetcast viewer")
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        wgpu_options: gpu_setup::wgpu_configuration(args.adapter),
        ..Default::default()
    };
    eframe::run_native(
        "tetcast viewer",
        options,
        Box::new(move |cc| {
            let Some(state) = cc.wgpu_render_state.as_ref() else {
                return Err("eframe started without its wgpu renderer".into());
            };
            let mut app = ViewerApp::new(
                gpu_setup::context_of(state),
                state.renderer.clone(),
                state.target_format,
                state.device.clone(),
                &cc.egui_ctx,
                open,
            );
            if log_frames {
                app.log_frames();
            }
            Ok(Box::new(Window { app, screenshot }))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window: {e}"))
}

/// eframe's side of the viewer.
struct Window {
    app: ViewerApp,
    screenshot: Option<Screenshot>,
}

impl eframe::App for Window {
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        tetcast_viewer::image_paint::clear_colour(visuals)
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.app.ui(ui);
        if let Some(s) = &mut self.screenshot {
            s.poll(ui.ctx(), self.app.settled());
        }
    }
}
