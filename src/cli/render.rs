//! `tetcast render`: load, choose field, transfer function and camera, render (repeated
//! when asked) on the CPU reference or the GPU, write the image and the stats.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use glam::DVec3;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tetcast::balance::Balance;
use tetcast::camera::sequence::Legs;
use tetcast::camera::{parse_orbit, Camera, DEFAULT_ORBIT};
use tetcast::composite::ownership::Ownership;
use tetcast::estimate::{estimate_error, ErrorEstimate, EstimateOptions, INTERVAL_SE};
use tetcast::film::{render_metadata, write_exr, write_npy, write_png, Image, PngOptions};
use tetcast::gpu::mesh_textures::MeshFetch;
use tetcast::gpu::renderer::GpuRenderOptions;
use tetcast::gpu::twin::{Integrator, DEFAULT_TERMINATION};
use tetcast::partition::Partitioner;
use tetcast::reference::Scene;
use tetcast::stats::{
    AdapterStats, DistributedStats, ErrorEstimateStats, RenderStatsJson, StageSeconds,
};
use tetcast::topology::Topology;
use tetcast::transfer::{
    default_unit_distance, load_transfer_function, parse_range, preset, LoadedTf, TfContext,
    TransferFunction, DEFAULT_PRESET,
};

use super::integrator_flags::{
    check_target, choose_integrator, integrator_of, load_figures, IntegratorArg,
    IntegratorChoiceStats,
};
use super::load_with_progress;
use super::render_backends::{render_cpu, render_gpu};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// The exact f64 reference renderer on the CPU (all cores).
    Cpu,
    /// WGSL compute on wgpu (Vulkan): a hardware adapter when there is one, else lavapipe.
    Gpu,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MeshFetchArg {
    /// Texel fetches on a CPU adapter (lavapipe), where they measured faster; buffer
    /// loads elsewhere.
    Auto,
    /// Storage-buffer loads.
    Buffer,
    /// Texel fetches from texture copies of the mesh's buffers.
    Texture,
}

impl MeshFetchArg {
    /// The fetch to force, or `None` for the renderer's own choice.
    pub fn forced(self) -> Option<MeshFetch> {
        match self {
            MeshFetchArg::Auto => None,
            MeshFetchArg::Buffer => Some(MeshFetch::Buffer),
            MeshFetchArg::Texture => Some(MeshFetch::Texture),
        }
    }
}

#[derive(Debug, Clone, Args)]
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
    /// Renderer: gpu (the default; lavapipe where there is no hardware adapter) or the
    /// exact f64 reference on the CPU.
    #[arg(long, value_enum, default_value = "gpu")]
    pub backend: Backend,
    /// GPU: the adapter whose name contains NAME (else $WGPU_ADAPTER_NAME, else the best).
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Print the GPU adapter in use and the frame's counts.
    #[arg(short, long)]
    pub verbose: bool,
    /// Ray integration: exact (both backends; the default: on lavapipe it is both the
    /// fastest and the most accurate), fixed, adaptive or preintegrated (GPU only).
    /// Default exact; --target-psnr picks one itself.
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// The accuracy knob of fixed and adaptive, K > 0 (default 1; smaller is finer).
    /// fixed: Δt = K × the paper's 0.5·min(l)/∛n_e. adaptive: each trapezoid step's
    /// length times the TF's variation over it is at most K × 0.01 (at most 16 steps
    /// per tet).
    #[arg(long, value_name = "K")]
    pub dt_scale: Option<f64>,
    /// The accuracy knob of preintegrated: N samples per scalar axis of its table
    /// (N² × max(N/4, 8) entries, 16 B each), a multiple of 16 from 16 to 256
    /// (default 128).
    #[arg(long, value_name = "N")]
    pub table_size: Option<u32>,
    /// GPU: pick the fastest integrator and knob that meets DB dB of PSNR against the f64
    /// reference on this mesh and view, from pilot frames (96 px on the longer side) of
    /// each integrator over its knob; the frame is then checked by the error estimate
    /// (as --estimate-error) and rendered once more, more accurately, if it fell short.
    /// The stats name the choice in "integrator_choice".
    #[arg(long, value_name = "DB")]
    pub target_psnr: Option<f64>,
    /// With --target-psnr: the JSON of `tetcast bench accuracy --json` run on this mesh;
    /// integrators and knobs it measured more than 10 dB short of the target (at every
    /// size) get no pilot frame.
    #[arg(long, value_name = "F.json")]
    pub accuracy_figures: Option<PathBuf>,
    /// Cast one ray per K × K block of pixels and interpolate bilinearly between them
    /// (VTK's ImageSampleDistance; 1 = a ray per pixel). The size must be divisible by K;
    /// the frame's time includes the interpolation.
    #[arg(long, value_name = "K", default_value = "1")]
    pub image_sample_distance: u32,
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
    /// Early ray termination at this opacity; 1 = off. Default: 0.999 on the GPU, 1 (off)
    /// on the CPU reference.
    #[arg(long, value_name = "A")]
    pub termination: Option<f64>,
    /// GPU: march every tet, also those whose τ is zero over their whole field range
    /// (empty-space skipping, on by default, starts rays at the faces of the tets the TF
    /// can make visible and ends them where those end).
    #[arg(long)]
    pub no_skip: bool,
    /// GPU, in parts: cast every part, also those whose box is outside the view or whose
    /// tets the TF makes wholly transparent (culling them is on by default).
    #[arg(long)]
    pub no_cull: bool,
    /// GPU, whole mesh: march every pixel. By default (adaptive refinement) a quarter of
    /// the pixels are marched first and each other pixel is interpolated from its two or
    /// four neighbours among them where its ray crosses as many entry faces as theirs,
    /// they agree on whether anything was hit, and the interpolation's estimated error
    /// is at most --refine-error per channel; the rest are marched (src/gpu/refine.rs).
    /// Parts, MPI and frames whose entry lists need several windows march every pixel.
    #[arg(long)]
    pub no_refine: bool,
    /// The refinement's largest estimated interpolation error per premultiplied RGBA
    /// channel (default 1e-4).
    #[arg(long, value_name = "E", conflicts_with = "no_refine")]
    pub refine_error: Option<f32>,
    /// GPU: estimate the image's error against the exact f64 reference from 1 % of its
    /// pixels (drawn where the image has contrast and spread over it, fixed seed) traced
    /// again: PSNR and an interval of ±3 standard errors (it held the truth in ≥ 97 % of
    /// draws on the shared views), in -v
    /// and the stats' "error_estimate" (its time in seconds.error_estimate, outside the
    /// frame). It estimates the mean error; rare bad pixels can escape a 1 % sample.
    /// Under mpirun rank 0 keeps the whole mesh for it (not with --partitions pieces).
    #[arg(long)]
    pub estimate_error: bool,
    /// GPU: how the march's tet steps read the mesh (images are identical either way).
    #[arg(long, value_enum, default_value_t = MeshFetchArg::Auto)]
    pub mesh_fetch: MeshFetchArg,
    /// Where partitions are cached, keyed by the mesh's content (default: the user's
    /// cache folder, $XDG_CACHE_HOME/tetcast or ~/.cache/tetcast; 1 GiB at most).
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Neither read nor write the cache.
    #[arg(long, conflicts_with = "cache")]
    pub no_cache: bool,
    /// GPU: render in P parts, the paper's algorithm in one process (each part ray-cast
    /// into segments, all composited by depth). Default: 1, or the fewest parts that fit
    /// the device's bindings when the whole mesh does not (-v says so). `pieces` (a .pvtu
    /// only): the file's pieces, ghost cells dropped, are the parts; under mpirun rank r
    /// reads piece r alone (as many ranks as pieces) and nothing is partitioned or
    /// scattered.
    #[arg(long, value_name = "P|pieces", value_parser = parse_partitions)]
    pub partitions: Option<Partitions>,
    /// With --partitions P in one process: how parts are dealt to the P ranks — none (one
    /// part each), static:N (N·P parts dealt round-robin, the paper's static scheme) or
    /// dynamic (one part each; every frame the parts' bands of rows are dealt by the last
    /// frame's measured steps, the first frame's by a pilot at 1/8 of the size, and a
    /// rank that runs out steals from the rank expected to finish last; src/balance).
    /// --stats then gives each rank's load per frame. Under mpirun, dynamic deals the
    /// same way from all-reduced steps; the steal only with --mpi-steal.
    #[arg(long, default_value = "none", value_parser = |s: &str| s.parse::<Balance>())]
    pub balance: Balance,
    /// Under mpirun with --balance dynamic: ranks take their tasks from rank 0's pool
    /// and steal when they run out (src/dist/steal.rs). Off by default: on one node
    /// whose ranks share its cores it made frames 1.3–1.7× slower (README).
    #[arg(long)]
    pub mpi_steal: bool,
    /// With --partitions P in one process, or under mpirun: render a camera sequence
    /// from --camera — orbit:N (the paper's orbit, 36° apart) and zoom:N (the eye in N
    /// steps to a point inside the mesh near the focal point), e.g. orbit:10,zoom:10;
    /// --stats gets "frames" (per frame: imbalance_steps, imbalance_time,
    /// tet_steps_total, parts_moved, bytes_moved, tasks, list_builds, tasks_stolen,
    /// pilot_tet_steps) and their "summary"; -o writes the last frame.
    #[arg(long, value_name = "LEGS", value_parser = |s: &str| s.parse::<Legs>())]
    pub frames: Option<Legs>,
    /// How to partition: metis (dual graph, fewest cut faces) or rcb (coordinate
    /// bisection).
    #[arg(long, default_value = "metis", value_parser = parse_partitioner)]
    pub partitioner: Partitioner,
    /// Under mpirun: which rank composites which pixels — strips (bands of rows),
    /// interleaved (row r on rank r mod P) or tiles (16 × 16 tiles dealt round-robin).
    #[arg(long, value_enum, default_value = "interleaved")]
    pub ownership: Ownership,
    /// Under mpirun: send each rank's segments in N chunks (equal bands of pixels, in
    /// order) while its casting goes on, the paper's overlap of casting and compositing;
    /// 1 sends them all at once after casting.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub send_chunks: u32,
}

/// The cache `--cache` / `--no-cache` ask for (`None`: off, or no home folder to hold it).
pub(crate) fn cache_of(args: &RenderArgs) -> Option<tetcast::cache::Cache> {
    if args.no_cache {
        return None;
    }
    args.cache
        .clone()
        .or_else(tetcast::cache::Cache::default_dir)
        .map(tetcast::cache::Cache::new)
}

fn parse_partitioner(s: &str) -> Result<Partitioner, String> {
    s.parse()
}

/// What `--partitions` asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Partitions {
    /// P parts, by --partitioner.
    Count(usize),
    /// The pieces of a .pvtu, as the file has them.
    Pieces,
}

fn parse_partitions(s: &str) -> Result<Partitions, String> {
    if s.trim().eq_ignore_ascii_case("pieces") {
        return Ok(Partitions::Pieces);
    }
    s.trim()
        .parse()
        .map(Partitions::Count)
        .map_err(|e| format!("\"{s}\": {e} (expected a number of parts, or pieces)"))
}

/// --partitions pieces is for a .pvtu on the GPU: refused otherwise, naming the file.
pub(crate) fn check_pieces(args: &RenderArgs) -> Result<()> {
    if !tetcast::partition::pieces::is_pvtu(&args.mesh) {
        bail!(
            "{}: --partitions pieces needs a .pvtu (its pieces are the parts); give \
             --partitions P to partition this mesh into P parts",
            args.mesh.display()
        );
    }
    if args.backend != Backend::Gpu {
        bail!("--partitions pieces renders on the GPU (--backend cpu renders the whole mesh)");
    }
    Ok(())
}

/// The refinement's error bound: `--refine-error`, else the default.
pub(crate) fn refine_error(args: &RenderArgs) -> f32 {
    args.refine_error
        .unwrap_or(tetcast::gpu::refine::DEFAULT_REFINE_ERROR)
}

/// What the stats report of a frame, from either backend.
pub(crate) struct FrameCounts {
    pub pixels: u64,
    pub rays: u64,
    pub entries: u64,
    pub tet_steps: u64,
    pub step_cap_hits: u64,
    /// GPU only.
    pub entry_tiles: Option<u64>,
    /// GPU only: how the march read the mesh.
    pub mesh_fetch: Option<&'static str>,
    /// GPU, refined frames: how the pixels were cast (src/gpu/refine.rs).
    pub refine: Option<tetcast::gpu::refine::RefineCounts>,
}

/// What the arguments alone decide, checked before anything is loaded.
pub(crate) struct Settings {
    pub ext: String,
    pub termination: f64,
    pub integrator: Integrator,
    /// Frames rendered (a warm-up first when --repeat is given) and the repeats timed.
    pub frames: usize,
    pub repeat: usize,
}

pub(crate) fn settings(args: &RenderArgs) -> Result<Settings> {
    let ext = extension(&args.output);
    if !matches!(ext.as_str(), "png" | "exr" | "npy") {
        bail!(
            "{}: unknown image format \"{ext}\" (tetcast writes .png, .exr and .npy)",
            args.output.display()
        );
    }
    let termination = args.termination.unwrap_or(match args.backend {
        Backend::Gpu => DEFAULT_TERMINATION as f64,
        Backend::Cpu => 1.0,
    });
    if !(termination > 0.0 && termination <= 1.0) {
        bail!("--termination {termination} must be in (0, 1]");
    }
    if args.backend == Backend::Cpu && (args.no_skip || args.no_cull || args.no_refine) {
        bail!(
            "--no-skip, --no-cull and --no-refine apply to --backend gpu (the reference \
             marches every tet of every pixel)"
        );
    }
    if let Some(e) = args.refine_error {
        if args.backend == Backend::Cpu {
            bail!("--refine-error applies to --backend gpu (the reference marches every pixel)");
        }
        if !(e >= 0.0 && e.is_finite()) {
            bail!("--refine-error {e} must be a finite number ≥ 0");
        }
    }
    if args.backend == Backend::Cpu && args.mesh_fetch != MeshFetchArg::Auto {
        bail!("--mesh-fetch applies to --backend gpu");
    }
    let sequence = args.frames.is_some() || args.balance != Balance::None;
    // Under mpirun the ranks are the parts (render_mpi.rs checks its own).
    let under_mpi = super::render_mpi::launcher_ranks() > 1;
    if args.mpi_steal && (!under_mpi || args.balance != Balance::Dynamic) {
        bail!(
            "--mpi-steal applies under mpirun with --balance dynamic (in one process the \
             ranks of --balance dynamic always steal)"
        );
    }
    if sequence && !under_mpi && !matches!(args.partitions, Some(Partitions::Count(_))) {
        bail!("--frames and --balance apply to --partitions P in one process, or under mpirun");
    }
    if args.frames.is_some() && args.repeat.is_some() {
        bail!("--frames renders each camera of the sequence once: drop --repeat");
    }
    if args.backend == Backend::Cpu && args.estimate_error {
        bail!("--estimate-error applies to --backend gpu (the reference is what it estimates against)");
    }
    let chosen_integrator = args.integrator.unwrap_or(IntegratorArg::Exact);
    if args.backend == Backend::Cpu && chosen_integrator != IntegratorArg::Exact {
        bail!("--backend cpu supports only --integrator exact");
    }
    if let Some(db) = args.target_psnr {
        check_target(args, db, under_mpi)?;
    }
    if args.accuracy_figures.is_some() && args.target_psnr.is_none() {
        bail!("--accuracy-figures applies to --target-psnr");
    }
    let k = args.image_sample_distance;
    if !(1..=16).contains(&k) {
        bail!("--image-sample-distance {k} must be from 1 to 16");
    }
    if k > 1 && (args.size.0 % k != 0 || args.size.1 % k != 0) {
        bail!(
            "--image-sample-distance {k} needs a --size divisible by {k} (not {}x{})",
            args.size.0,
            args.size.1
        );
    }
    if k > 1 && (under_mpi || args.backend == Backend::Cpu || args.target_psnr.is_some()) {
        bail!(
            "--image-sample-distance applies to GPU frames in one process without \
             --target-psnr"
        );
    }
    let integrator = integrator_of(chosen_integrator, args.dt_scale, args.table_size)?;
    let repeat = args.repeat.unwrap_or(1).max(1);
    let frames = if args.repeat.is_some() { repeat + 1 } else { 1 };
    Ok(Settings {
        ext,
        termination,
        integrator,
        frames,
        repeat,
    })
}

/// The field to render: --field, else the default; refused if not finite.
pub(crate) fn select_field<'m>(
    args: &RenderArgs,
    mesh: &'m tetcast::mesh::TetMesh,
) -> Result<&'m tetcast::mesh::Field> {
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
    // Both renderers integrate finite fields only: a NaN or infinity would give each its
    // own silent answer.
    let bad: Vec<usize> = (0..field.values.len())
        .filter(|&i| !field.values[i].is_finite())
        .collect();
    if let Some(&first) = bad.first() {
        bail!(
            "{}: field \"{}\" has {} non-finite value(s) (the first at point {first}: {}); \
             tetcast renders finite fields only: pick another --field or fix the data",
            args.mesh.display(),
            field.name,
            bad.len(),
            field.values[first]
        );
    }
    Ok(field)
}

/// What the transfer function and the default camera need of the mesh: the whole
/// mesh's box, the field's name and range, and the tet count (sent to every MPI rank).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SceneSummary {
    pub lo: DVec3,
    pub hi: DVec3,
    pub field_name: String,
    pub field_range: (f64, f64),
    pub tets: usize,
}

impl SceneSummary {
    pub fn of(mesh: &tetcast::mesh::TetMesh, field: &tetcast::mesh::Field) -> Self {
        let (lo, hi) = mesh.bounds();
        Self {
            lo,
            hi,
            field_name: field.name.clone(),
            field_range: mesh.field_range(field),
            tets: mesh.tets.len(),
        }
    }
}

/// The transfer function and the camera from the arguments and the scene's summary.
pub(crate) fn tf_and_camera(
    args: &RenderArgs,
    summary: &SceneSummary,
) -> Result<(LoadedTf, Camera)> {
    let (lo, hi) = (summary.lo, summary.hi);
    let ctx = TfContext {
        field_range: summary.field_range,
        range: args.range.as_deref().map(parse_range).transpose()?,
        unit_distance: args
            .unit_distance
            .unwrap_or_else(|| default_unit_distance((hi - lo).length(), summary.tets)),
    };
    let loaded_tf = match (&args.tf, &args.preset) {
        (Some(path), _) => load_transfer_function(path, &ctx)?,
        (None, Some(name)) => preset(name, &ctx)?,
        (None, None) => preset(DEFAULT_PRESET, &ctx)?,
    };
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
    Ok((loaded_tf, camera))
}

pub fn run(args: &RenderArgs) -> Result<()> {
    if let Some(launch) = super::render_mpi::launched()? {
        return super::render_mpi::run(args, launch);
    }
    if args.send_chunks > 1 {
        bail!(
            "--send-chunks {} applies under mpirun, where segments cross ranks; in one \
             process they are composited where they are cast",
            args.send_chunks
        );
    }
    let mut settings = settings(args)?;
    let (mesh, pieces, load_seconds) = if args.partitions == Some(Partitions::Pieces) {
        check_pieces(args)?;
        let start = Instant::now();
        let (mesh, partition) = tetcast::partition::pieces::load_pieces(&args.mesh)?;
        (mesh, Some(partition), start.elapsed().as_secs_f64())
    } else {
        let (mesh, seconds) = load_with_progress(&args.mesh)?;
        (mesh, None, seconds)
    };
    let field = select_field(args, &mesh)?;
    let summary = SceneSummary::of(&mesh, field);
    let (loaded_tf, camera) = tf_and_camera(args, &summary)?;
    for w in &loaded_tf.warnings {
        eprintln!("warning: {w}");
    }
    let topology =
        (args.estimate_error || args.target_psnr.is_some()).then(|| Topology::build(&mesh));
    let mut choice = None;
    if let (Some(target), Some(topology)) = (args.target_psnr, &topology) {
        let start = Instant::now();
        let figures = match &args.accuracy_figures {
            Some(path) => load_figures(path, &args.mesh)?,
            None => Vec::new(),
        };
        let c = choose_integrator(
            args.adapter.as_deref(),
            &mesh,
            topology,
            &field.values,
            &loaded_tf.tf,
            &camera,
            args.size,
            target,
            settings.termination as f32,
            &figures,
        )?;
        if args.verbose {
            for p in &c.pilots {
                eprintln!(
                    "pilot {}: {:.2} dB, {:.1} ms",
                    p.integrator.description(),
                    p.psnr_db,
                    1e3 * p.seconds
                );
            }
        }
        settings.integrator = c.integrator;
        choice = Some((c, start.elapsed().as_secs_f64()));
    }
    // --image-sample-distance: the frame is cast at 1/K the size, then interpolated.
    let k = args.image_sample_distance;
    let cast_args = RenderArgs {
        size: (args.size.0 / k, args.size.1 / k),
        ..args.clone()
    };
    let render = |integrator: Integrator| -> Result<Rendered> {
        let args = &cast_args;
        let mut rendered = match args.backend {
            Backend::Cpu => render_cpu(
                &mesh,
                &field.values,
                &loaded_tf.tf,
                &camera,
                args.size,
                settings.termination,
                settings.frames,
            )?,
            Backend::Gpu => render_gpu(
                args,
                &mesh,
                &field.values,
                &loaded_tf.tf,
                &camera,
                GpuRenderOptions {
                    integrator,
                    termination: settings.termination as f32,
                },
                settings.frames,
                pieces.clone(),
            )?,
        };
        if k > 1 {
            let start = Instant::now();
            rendered.image = tetcast::film::upsample(&rendered.image, k);
            let seconds = start.elapsed().as_secs_f64();
            rendered.seconds.upsample = Some(seconds);
            rendered.seconds.frame = rendered.seconds.frame.map(|f| f + seconds);
            rendered.counts.pixels = rendered.image.rgba.len() as u64;
        }
        if let Some(topology) = &topology {
            estimate_rendered(
                &mut rendered,
                &mesh,
                topology,
                &field.values,
                &loaded_tf.tf,
                &camera,
            );
        }
        Ok(rendered)
    };
    let mut rendered = render(settings.integrator)?;
    if let (Some((c, seconds)), Some(target)) = (&choice, args.target_psnr) {
        let mut predicted = c.predicted_db;
        let estimated = rendered.error_estimate.map_or(f64::INFINITY, |e| e.psnr_db);
        if estimated < target {
            let (refined, db) = tetcast::integrator_choice::refine(c, target, estimated);
            if refined != settings.integrator {
                eprintln!(
                    "--target-psnr {target}: {} estimated {estimated:.1} dB, rendering again with {}",
                    settings.integrator.name(),
                    refined.description()
                );
                settings.integrator = refined;
                predicted = db;
                rendered = render(refined)?;
            }
        }
        rendered.seconds.integrator_choice = Some(*seconds);
        rendered.integrator_choice = Some(IntegratorChoiceStats::of(
            c,
            settings.integrator,
            predicted,
            target,
        ));
    }
    finish(
        args,
        &settings,
        &summary,
        &loaded_tf,
        &camera,
        rendered,
        load_seconds,
    )
}

/// Writes the image (with its metadata), the summary line, -v's counts and --stats.
pub(crate) fn finish(
    args: &RenderArgs,
    settings: &Settings,
    summary: &SceneSummary,
    loaded_tf: &LoadedTf,
    camera: &Camera,
    rendered: Rendered,
    load_seconds: f64,
) -> Result<()> {
    let (width, height) = args.size;
    let (ext, termination, integrator) = (&settings.ext, settings.termination, settings.integrator);
    let (frames, repeat) = (settings.frames, settings.repeat);
    let Rendered {
        image,
        counts: stats,
        mut seconds,
        adapter,
        distributed,
        error_estimate,
        integrator_choice,
    } = rendered;
    seconds.load = Some(load_seconds);
    let frame = seconds.frame.unwrap_or(0.0);

    let integrator_name = match (integrator.knob(), integrator.knob_flag()) {
        (Some(k), Some(flag)) => format!("{} ({flag} {k})", integrator.name()),
        _ => integrator.name().to_string(),
    };
    let integrator_text = match args.backend {
        Backend::Cpu => {
            "exact (f64 reference: per-tet segments split at TF breakpoints)".to_string()
        }
        Backend::Gpu => match stats.refine {
            Some(r) => format!(
                "{}; adaptive refinement (--refine-error {}): {} of {} pixels interpolated",
                integrator.description(),
                refine_error(args),
                r.interpolated,
                stats.pixels
            ),
            None => integrator.description(),
        },
    };
    let metadata = render_metadata(camera, &loaded_tf.metadata().to_string(), &integrator_text);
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
        summary.field_name,
        loaded_tf.source,
        frame,
        if frames > 1 {
            format!(" (median of {repeat})")
        } else {
            String::new()
        }
    );

    if args.verbose {
        let c = &stats;
        eprintln!(
            "frame: {} pixels, {} rays, {} entries{}, {} tet steps, {} step-cap hits",
            c.pixels,
            c.rays,
            c.entries,
            c.entry_tiles
                .filter(|&t| t > 1)
                .map_or(String::new(), |t| format!(" in {t} tiles")),
            c.tet_steps,
            c.step_cap_hits
        );
        if let Some(e) = &error_estimate {
            eprintln!("{}", describe_estimate(e, seconds.error_estimate));
        }
    }

    if let Some(path) = &args.stats {
        let json = RenderStatsJson {
            version: env!("CARGO_PKG_VERSION"),
            backend: match args.backend {
                Backend::Cpu => "cpu",
                Backend::Gpu => "gpu",
            },
            adapter,
            mesh: args.mesh.display().to_string(),
            field: summary.field_name.clone(),
            size: [width, height],
            integrator: integrator_name,
            image_sample_distance: args.image_sample_distance,
            termination,
            repeat,
            seconds,
            pixels: stats.pixels,
            rays: stats.rays,
            entries: stats.entries,
            tet_steps: stats.tet_steps,
            step_cap_hits: stats.step_cap_hits,
            entry_retries: (args.backend == Backend::Gpu).then_some(0),
            entry_tiles: stats.entry_tiles,
            mesh_fetch: stats.mesh_fetch,
            refine: stats.refine.map(|r| {
                serde_json::json!({
                    "anchors": r.anchors,
                    "listed": r.listed,
                    "interpolated": r.interpolated,
                    // Through its decimal text, so that 1e-4 reads 0.0001, not f32's
                    // 9.99999974e-5.
                    "error": refine_error(args).to_string().parse::<f64>().unwrap_or(f64::NAN),
                })
            }),
            error_estimate: error_estimate.as_ref().map(ErrorEstimateStats::of),
            integrator_choice: integrator_choice
                .map(|c| serde_json::to_value(c).expect("plain data")),
            distributed,
        };
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// `--estimate-error`: the rendered image's error against the f64 reference of the whole
/// mesh (src/estimate.rs), timed into `seconds.error_estimate`.
pub(crate) fn estimate_rendered(
    rendered: &mut Rendered,
    mesh: &tetcast::mesh::TetMesh,
    topology: &Topology,
    field: &[f64],
    tf: &TransferFunction,
    camera: &Camera,
) {
    let start = Instant::now();
    let scene = Scene::new(mesh, topology, field, tf);
    let estimate = estimate_error(&scene, camera, &rendered.image, &EstimateOptions::default());
    rendered.seconds.error_estimate = Some(start.elapsed().as_secs_f64());
    rendered.error_estimate = Some(estimate);
}

/// -v's line of an error estimate.
fn describe_estimate(e: &ErrorEstimate, seconds: Option<f64>) -> String {
    let db = |x: f64| {
        if x.is_finite() {
            format!("{x:.1} dB")
        } else {
            "∞".to_string()
        }
    };
    format!(
        "error estimate: PSNR {} (interval {} to {}, ±{} standard errors) against the f64 \
         reference, {} pixels traced again in {:.3} s",
        db(e.psnr_db),
        db(e.low_db),
        e.high_db.map_or("∞ (no error seen)".to_string(), db),
        INTERVAL_SE,
        e.pixels,
        seconds.unwrap_or(0.0)
    )
}

/// One backend's last frame and its medians.
pub(crate) struct Rendered {
    pub image: Image,
    pub counts: FrameCounts,
    /// Everything but `load`.
    pub seconds: StageSeconds,
    pub adapter: Option<AdapterStats>,
    /// Partitioned GPU frames only.
    pub distributed: Option<DistributedStats>,
    /// `--estimate-error`.
    pub error_estimate: Option<ErrorEstimate>,
    /// `--target-psnr`.
    pub integrator_choice: Option<IntegratorChoiceStats>,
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
