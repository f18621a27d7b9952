//! `tetcast render`: load, choose field, transfer function and camera, render (repeated
//! when asked), write the image and the stats.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tetcast::camera::{parse_orbit, Camera, DEFAULT_ORBIT};
use tetcast::film::{render_metadata, write_exr, write_npy, write_png, PngOptions};
use tetcast::reference::{RenderOptions, Scene};
use tetcast::stats::{median, RenderStatsJson, StageSeconds};
use tetcast::topology::Topology;
use tetcast::transfer::{
    default_unit_distance, load_transfer_function, parse_range, preset, TfContext, DEFAULT_PRESET,
};

use super::load_with_progress;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// The exact f64 reference renderer on the CPU (all cores).
    Cpu,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Mesh file: .vtk, .vtu, .pvtu, .msh (Gmsh 4.1) or .off.
    pub mesh: PathBuf,
    /// Field to render (default: the first point field, else the first cell field).
    #[arg(long)]
    pub field: Option<String>,
    /// Transfer function JSON: simple {"color": [[s,r,g,b]...], "opacity": [[s,tau]...]}
    /// in field units, or a ParaView colour-map / opacity preset.
    #[arg(long, conflicts_with = "preset")]
    pub tf: Option<PathBuf>,
    /// Built-in preset (see `tetcast presets`).
    #[arg(long)]
    pub preset: Option<String>,
    /// Stretch the transfer function to LO,HI (presets: default the field's range).
    #[arg(long, value_name = "LO,HI")]
    pub range: Option<String>,
    /// d0 for opacity presets, τ = a / d0 (default: bounding-box diagonal / ∛tets).
    #[arg(long)]
    pub unit_distance: Option<f64>,
    /// VTK-style camera JSON.
    #[arg(long, conflicts_with = "orbit")]
    pub camera: Option<PathBuf>,
    /// Frame the mesh from azimuth AZ and elevation EL in degrees (z up).
    #[arg(long, value_name = "AZ,EL")]
    pub orbit: Option<String>,
    /// Image size WxH.
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Output image: .png (8-bit, over --background), .exr (float RGBA premultiplied + Z)
    /// or .npy (float32 [H, W, 4] premultiplied).
    #[arg(short, long, default_value = "out.png")]
    pub output: PathBuf,
    #[arg(long, value_enum, default_value = "cpu")]
    pub backend: Backend,
    /// Render the frame N times after one warm-up; times are medians.
    #[arg(long)]
    pub repeat: Option<usize>,
    /// Write the stats JSON object here.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// PNG background R,G,B in [0, 1].
    #[arg(long, default_value = "0,0,0", value_parser = parse_rgb)]
    pub background: [f64; 3],
    /// PNG with straight alpha instead of compositing over the background.
    #[arg(long)]
    pub transparent: bool,
    /// Early ray termination at this opacity (1 = off, the reference's default).
    #[arg(long, default_value = "1")]
    pub termination: f64,
}

pub fn run(args: &RenderArgs) -> Result<()> {
    let ext = extension(&args.output);
    if !matches!(ext.as_str(), "png" | "exr" | "npy") {
        bail!(
            "{}: unknown image format \"{ext}\" (tetcast writes .png, .exr and .npy)",
            args.output.display()
        );
    }
    if !(args.termination > 0.0 && args.termination <= 1.0) {
        bail!("--termination {} must be in (0, 1]", args.termination);
    }
    let (width, height) = args.size;
    let (mesh, load_seconds) = load_with_progress(&args.mesh)?;

    let field = match &args.field {
        Some(name) => mesh.field(name).with_context(|| {
            let names: Vec<&str> = mesh.fields.iter().map(|f| f.name.as_str()).collect();
            format!(
                "{}: no field \"{name}\" (fields: {})",
                args.mesh.display(),
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            )
        })?,
        None => mesh.default_field().with_context(|| {
            format!("{}: the mesh has no fields to render", args.mesh.display())
        })?,
    };

    let (lo, hi) = mesh.bounds();
    let ctx = TfContext {
        field_range: mesh.field_range(field),
        range: args.range.as_deref().map(parse_range).transpose()?,
        unit_distance: args
            .unit_distance
            .unwrap_or_else(|| default_unit_distance((hi - lo).length(), mesh.tets.len())),
    };
    let loaded_tf = match (&args.tf, &args.preset) {
        (Some(path), _) => load_transfer_function(path, &ctx)?,
        (None, Some(name)) => preset(name, &ctx)?,
        (None, None) => preset(DEFAULT_PRESET, &ctx)?,
    };
    for w in &loaded_tf.warnings {
        eprintln!("warning: {w}");
    }

    let camera = match (&args.camera, &args.orbit) {
        (Some(path), _) => {
            let (camera, warnings) = Camera::from_json_file(path)?;
            for w in warnings {
                eprintln!("warning: {w}");
            }
            camera
        }
        (None, orbit) => {
            let (az, el) = match orbit {
                Some(text) => parse_orbit(text).map_err(anyhow::Error::msg)?,
                None => DEFAULT_ORBIT,
            };
            Camera::orbit(lo, hi, az, el)
        }
    };

    // View-independent preprocessing, once: topology and the renderer's scene.
    let start = Instant::now();
    let topology = Topology::build(&mesh);
    let scene = Scene::new(&mesh, &topology, &field.values, &loaded_tf.tf);
    let prep_seconds = start.elapsed().as_secs_f64();

    let repeat = args.repeat.unwrap_or(1).max(1);
    let frames = if args.repeat.is_some() { repeat + 1 } else { 1 };
    let options = RenderOptions {
        width,
        height,
        termination: (args.termination < 1.0).then_some(args.termination),
    };
    let rows_done = AtomicU64::new(0);
    let bar = ProgressBar::new(height as u64 * frames as u64).with_style(
        ProgressStyle::with_template("{spinner} rendering [{bar:30}] {percent}% {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(100));
    let mut frame_seconds = Vec::new();
    let mut march_seconds = Vec::new();
    let mut last = None;
    for frame in 0..frames {
        let start = Instant::now();
        let (image, stats) = scene.render(&camera, &options, &|| {
            let done = rows_done.fetch_add(1, Ordering::Relaxed) + 1;
            bar.set_position(done);
        });
        let seconds = start.elapsed().as_secs_f64();
        // With --repeat, the first frame is a warm-up and is not timed.
        if frames == 1 || frame > 0 {
            frame_seconds.push(seconds);
            march_seconds.push(stats.march_seconds);
        }
        last = Some((image, stats));
    }
    bar.finish_and_clear();
    let (image, stats) = last.expect("at least one frame");
    let frame = median(&frame_seconds).unwrap_or(0.0);

    let integrator = "exact (f64 reference: per-tet segments split at TF breakpoints)";
    let metadata = render_metadata(&camera, &loaded_tf.metadata().to_string(), integrator);
    match ext.as_str() {
        "png" => write_png(
            &args.output,
            &image,
            &PngOptions {
                background: args.background,
                transparent: args.transparent,
            },
            &metadata,
        )?,
        "exr" => write_exr(&args.output, &image, &metadata)?,
        _ => write_npy(&args.output, &image)?,
    }
    println!(
        "{}: {width}x{height}, field \"{}\", {}, frame {:.3} s{}",
        args.output.display(),
        field.name,
        loaded_tf.source,
        frame,
        if frames > 1 {
            format!(" (median of {repeat})")
        } else {
            String::new()
        }
    );

    if let Some(path) = &args.stats {
        let json = RenderStatsJson {
            version: env!("CARGO_PKG_VERSION"),
            backend: "cpu",
            adapter: None,
            mesh: args.mesh.display().to_string(),
            field: field.name.clone(),
            size: [width, height],
            integrator: "exact".into(),
            termination: args.termination,
            repeat,
            seconds: StageSeconds {
                load: Some(load_seconds),
                view_indep_prep: Some(prep_seconds),
                march: median(&march_seconds),
                frame: Some(frame),
                ..StageSeconds::default()
            },
            pixels: stats.pixels,
            rays: stats.rays,
            entries: stats.entries,
            tet_steps: stats.tet_steps,
            step_cap_hits: stats.step_cap_hits,
            entry_retries: None,
        };
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default()
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, got \"{s}\""))?;
    let parse = |t: &str| -> Result<u32, String> {
        match t.trim().parse::<u32>() {
            Ok(v) if (1..=16384).contains(&v) => Ok(v),
            _ => Err(format!("\"{t}\" is not a size in 1..=16384")),
        }
    };
    Ok((parse(w)?, parse(h)?))
}

fn parse_rgb(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("\"{p}\": {e}")))
        .collect::<Result<_, _>>()?;
    let rgb: [f64; 3] = parts.try_into().map_err(|_| "expected R,G,B".to_string())?;
    if rgb.iter().all(|c| (0.0..=1.0).contains(c)) {
        Ok(rgb)
    } else {
        Err("each of R,G,B must be in [0, 1]".into())
    }
}
