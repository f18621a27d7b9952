//! The integrator flags of `tetcast render` (`--integrator`, its knobs `--dt-scale` and
//! `--table-size`, `--target-psnr`) and what `--target-psnr` does around a frame: the
//! choice from pilot frames before it (`tetcast::integrator_choice`) and the check with
//! the error estimate after it, refined once when the estimate falls short.

use anyhow::{bail, Result};
use clap::ValueEnum;
use serde::Serialize;
use tetcast::gpu::twin::Integrator;
use tetcast::integrator_choice::{BenchFigure, Choice};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IntegratorArg {
    /// Per-tet segments, TF pieces split at breakpoints, exact optical depth.
    Exact,
    /// The paper's fixed Δt lattice (GPU only), scaled by --dt-scale.
    Fixed,
    /// The paper's adaptive per-tet rate (GPU only): trapezoid steps in each tet from the
    /// TF's variation over its scalar range; --dt-scale scales the error bound per step.
    Adaptive,
    /// One lookup per tet segment in a table of the exact integral over (front s, back s,
    /// length), built on the device from the TF (GPU only); --table-size sets its size.
    Preintegrated,
}

/// The integrator `--integrator`, `--dt-scale` and `--table-size` name; a knob the
/// integrator does not use is refused.
pub fn integrator_of(
    arg: IntegratorArg,
    dt_scale: Option<f64>,
    table_size: Option<u32>,
) -> Result<Integrator> {
    use tetcast::gpu::twin::preintegrate::{DEFAULT_TABLE_SIZE, TABLE_SIZES};
    let name = match arg {
        IntegratorArg::Exact => "exact",
        IntegratorArg::Fixed => "fixed",
        IntegratorArg::Adaptive => "adaptive",
        IntegratorArg::Preintegrated => "preintegrated",
    };
    if dt_scale.is_some() && !matches!(arg, IntegratorArg::Fixed | IntegratorArg::Adaptive) {
        bail!("--dt-scale applies to --integrator fixed and adaptive, not {name}");
    }
    if table_size.is_some() && arg != IntegratorArg::Preintegrated {
        bail!("--table-size applies to --integrator preintegrated, not {name}");
    }
    let k = dt_scale.unwrap_or(1.0);
    if !(k > 0.0 && k.is_finite()) {
        bail!("--dt-scale {k} must be positive");
    }
    let dt_scale = k as f32;
    Ok(match arg {
        IntegratorArg::Exact => Integrator::Exact,
        IntegratorArg::Fixed => Integrator::Fixed { dt_scale },
        IntegratorArg::Adaptive => Integrator::Adaptive { dt_scale },
        IntegratorArg::Preintegrated => {
            let size = table_size.unwrap_or(DEFAULT_TABLE_SIZE);
            if !TABLE_SIZES.contains(&size) || size % 16 != 0 {
                bail!(
                    "--table-size {size} must be a multiple of 16 from {} to {}",
                    TABLE_SIZES.start(),
                    TABLE_SIZES.end()
                );
            }
            Integrator::Preintegrated { size }
        }
    })
}

/// `"integrator_choice"` of the stats: what `--target-psnr` picked (`knob` `null` for
/// `exact`), the pilots' prediction, and whether the estimate made it refine.
#[derive(Debug, Clone, Serialize)]
pub struct IntegratorChoiceStats {
    pub integrator: &'static str,
    pub knob: Option<f64>,
    pub predicted_db: f64,
    pub target_db: f64,
    pub refined: bool,
    pub pilots: usize,
}

impl IntegratorChoiceStats {
    pub fn of(choice: &Choice, chosen: Integrator, predicted_db: f64, target_db: f64) -> Self {
        Self {
            integrator: chosen.name(),
            knob: chosen.knob().map(f64::from),
            predicted_db,
            target_db,
            refined: chosen != choice.integrator,
            pilots: choice.pilots.len(),
        }
    }
}

/// Refuses `--target-psnr` where it cannot work, before anything is loaded.
pub fn check_target(args: &super::render::RenderArgs, db: f64, under_mpi: bool) -> Result<()> {
    if !(db.is_finite() && db > 0.0) {
        bail!("--target-psnr {db} must be a positive number of dB");
    }
    if args.backend == super::render::Backend::Cpu {
        bail!("--target-psnr applies to --backend gpu (the f64 reference is what it aims at)");
    }
    if args.integrator.is_some() || args.dt_scale.is_some() || args.table_size.is_some() {
        bail!(
            "--target-psnr picks the integrator and its knob itself: drop --integrator, \
             --dt-scale and --table-size"
        );
    }
    if under_mpi || args.partitions.is_some() || args.frames.is_some() {
        bail!(
            "--target-psnr renders one frame of the whole mesh in one process: drop \
             --partitions and --frames (and mpirun)"
        );
    }
    Ok(())
}

/// `--target-psnr`'s pilot frames and choice, on a renderer of its own.
#[allow(clippy::too_many_arguments)]
pub fn choose_integrator(
    adapter: Option<&str>,
    mesh: &tetcast::mesh::TetMesh,
    topology: &tetcast::topology::Topology,
    field: &[f64],
    tf: &tetcast::transfer::TransferFunction,
    camera: &tetcast::camera::Camera,
    size: (u32, u32),
    target_db: f64,
    termination: f32,
    figures: &[BenchFigure],
) -> Result<Choice> {
    use anyhow::Context;
    tetcast::gpu::device::ensure_runtime_dir();
    let ctx = tetcast::gpu::device::GpuContext::new(adapter)
        .context("--target-psnr: no usable Vulkan adapter for the pilot frames")?;
    let mut renderer = tetcast::gpu::renderer::GpuRenderer::new(ctx, mesh, topology, field, tf)
        .context("--target-psnr: the pilot frames need the whole mesh on one device")?;
    let scene = tetcast::reference::Scene::new(mesh, topology, field, tf);
    Ok(tetcast::integrator_choice::choose(
        &mut renderer,
        &scene,
        camera,
        size,
        target_db,
        termination,
        figures,
    )?)
}

/// `--accuracy-figures F`: the rows of `tetcast bench accuracy --json` for the mesh named
/// like `mesh` (its file name), as figures per integrator and knob.
pub fn load_figures(path: &std::path::Path, mesh: &std::path::Path) -> Result<Vec<BenchFigure>> {
    use anyhow::Context;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("--accuracy-figures {}: cannot read it", path.display()))?;
    let rows: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("--accuracy-figures {}: not JSON", path.display()))?;
    let Some(rows) = rows.as_array() else {
        bail!(
            "--accuracy-figures {}: not the list `tetcast bench accuracy --json` writes",
            path.display()
        );
    };
    let name = mesh.file_name();
    let mut figures = Vec::new();
    for (k, row) in rows.iter().enumerate() {
        let (Some(method), Some(row_mesh)) = (row["method"].as_str(), row["mesh"].as_str()) else {
            bail!(
                "--accuracy-figures {}: row {k} lacks \"method\" or \"mesh\"",
                path.display()
            );
        };
        if std::path::Path::new(row_mesh).file_name() != name {
            continue;
        }
        let knob = row["knob"].as_f64().map(|k| k as f32);
        let integrator = match (method, knob) {
            ("tetcast exact", None) => Integrator::Exact,
            ("tetcast fixed", Some(dt_scale)) => Integrator::Fixed { dt_scale },
            ("tetcast adaptive", Some(dt_scale)) => Integrator::Adaptive { dt_scale },
            ("tetcast preintegrated", Some(n)) => Integrator::Preintegrated { size: n as u32 },
            // VTK's rows and other settings are not candidates.
            _ => continue,
        };
        // A row without error (PSNR +∞ is written as null) is no reason to prune.
        let psnr_db = row["psnr_db"].as_f64().unwrap_or(f64::INFINITY);
        figures.push(BenchFigure {
            integrator,
            psnr_db,
        });
    }
    Ok(figures)
}
