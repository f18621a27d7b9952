//! `tetcast stress`: lists the stress catalogue, runs a subset of it on the chosen
//! backends and prints a table of worst errors (non-zero exit if a case fails), or
//! renders one case and writes its difference image.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use tetcast::film::{compare, write_png, PngOptions};
use tetcast::gpu::device::{ensure_runtime_dir, GpuContext};
use tetcast::stress::sweep::{sweep_views, SizeOutcome, Sweep, SweepSettings, SweepView};
use tetcast::stress::{
    catalogue, diff_image, find_case, render_case, run_case, Backend, CaseResult, Session,
};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Subset {
    Ci,
    All,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    Gpu,
    Cpu,
    Twin,
    /// The GPU in 2 parts (one process, segments composited by depth).
    GpuP2,
    /// The GPU in 4 parts.
    GpuP4,
    All,
}

impl BackendArg {
    fn backends(self) -> Vec<Backend> {
        match self {
            BackendArg::Gpu => vec![Backend::Gpu],
            BackendArg::Cpu => vec![Backend::Cpu],
            BackendArg::Twin => vec![Backend::Twin],
            BackendArg::GpuP2 => vec![Backend::GpuParts2],
            BackendArg::GpuP4 => vec![Backend::GpuParts4],
            BackendArg::All => Backend::ALL.to_vec(),
        }
    }
}

#[derive(Debug, Args)]
pub struct StressArgs {
    /// Print the catalogue (name, size, mesh, camera, transfer function, properties).
    #[arg(long)]
    list: bool,
    /// Which cases to run.
    #[arg(long, value_enum, default_value = "ci")]
    subset: Subset,
    /// Which renderers to run them on.
    #[arg(long, value_enum, default_value = "all")]
    backend: BackendArg,
    /// Run only this case and write its difference image (against the reference).
    #[arg(long)]
    case: Option<String>,
    /// The difference image of --case (default NAME-BACKEND-diff.png).
    #[arg(long)]
    diff: Option<PathBuf>,
    /// Write the results as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Sweep these views (comma-separated: fb-x, fb-nx, fb-y, fb-z, or `all`) over every
    /// square size of --sizes instead of running the catalogue: the march's entry
    /// decisions against the GPU's and the twin's rasters and an f64 count at every size,
    /// the GPU's constant-τ chords every --march-every sizes (scripts/stress_sweep.sh).
    #[arg(long, value_name = "VIEWS")]
    sweep: Option<String>,
    /// The sweep's sizes, `FIRST..LAST` (both included) or one size.
    #[arg(long, default_value = "64..1024", value_parser = parse_sizes)]
    sizes: (u32, u32),
    /// March (chord check) every this many sizes, and the last; 1 marches all.
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..))]
    march_every: u32,
}

fn parse_sizes(s: &str) -> Result<(u32, u32), String> {
    let size = |v: &str| match v.trim().parse::<u32>() {
        Ok(n) if (1..=4096).contains(&n) => Ok(n),
        _ => Err(format!("\"{v}\" is not an image size in 1..=4096")),
    };
    let (a, b) = match s.split_once("..") {
        Some((a, b)) => (size(a)?, size(b.trim_start_matches('='))?),
        None => (size(s)?, size(s)?),
    };
    if a > b {
        return Err(format!("{a}..{b}: the first size is larger than the last"));
    }
    Ok((a, b))
}

/// `--sweep`: every view at every size, a row each; fails if any size fails.
fn sweep(args: &StressArgs, names: &str) -> Result<()> {
    let all = sweep_views();
    let views: Vec<SweepView> = if names == "all" {
        all
    } else {
        names
            .split(',')
            .map(|n| {
                all.iter()
                    .find(|v| v.name == n.trim())
                    .cloned()
                    .with_context(|| {
                        let known: Vec<_> = all.iter().map(|v| v.name).collect();
                        format!("--sweep: no view \"{n}\" (views: {})", known.join(", "))
                    })
            })
            .collect::<Result<_>>()?
    };
    ensure_runtime_dir();
    let ctx = GpuContext::new(None)?;
    let settings = SweepSettings {
        sizes: args.sizes,
        march_every: args.march_every,
        ..SweepSettings::default()
    };
    let mut sweep = Sweep::new(ctx, settings).map_err(anyhow::Error::msg)?;
    for v in &views {
        println!("{}: {}", v.name, v.about);
    }
    println!("{}", SizeOutcome::header());
    let mut outcomes = Vec::new();
    for view in &views {
        for n in args.sizes.0..=args.sizes.1 {
            let outcome = sweep
                .run(view, n)
                .map_err(anyhow::Error::msg)
                .with_context(|| format!("sweeping {} at {n}²", view.name))?;
            println!("{}", outcome.row());
            outcomes.push(outcome);
            if let Some(path) = &args.json {
                // Written as it goes: a long sweep stopped early keeps what it found.
                std::fs::write(path, serde_json::to_string_pretty(&outcomes)?)
                    .with_context(|| format!("writing {}", path.display()))?;
            }
        }
    }
    let failed: Vec<String> = outcomes
        .iter()
        .filter(|o| !o.passed())
        .map(|o| format!("{} {}²", o.view, o.size))
        .collect();
    let marched = outcomes.iter().filter(|o| o.chord_rel.is_some()).count();
    let worst = outcomes
        .iter()
        .filter_map(|o| o.chord_rel)
        .fold(0.0, f64::max);
    println!(
        "{} sizes swept ({marched} marched, worst chord {worst:.2e}): {} failed",
        outcomes.len(),
        failed.len()
    );
    if !failed.is_empty() {
        bail!("sweep failed at: {}", failed.join(", "));
    }
    Ok(())
}

pub fn run(args: &StressArgs) -> Result<()> {
    if let Some(views) = &args.sweep {
        return sweep(args, views);
    }
    let cases = catalogue();
    if args.list {
        println!(
            "{} cases ({} in ci)",
            cases.len(),
            cases.iter().filter(|c| c.ci).count()
        );
        for case in &cases {
            println!("{}", case.describe());
        }
        return Ok(());
    }
    let selected: Vec<_> = match &args.case {
        Some(name) => vec![find_case(name)?],
        None => cases
            .into_iter()
            .filter(|c| args.subset == Subset::All || c.ci)
            .collect(),
    };
    let mut session = Session::new();
    let mut results: Vec<CaseResult> = Vec::new();
    println!("{}", CaseResult::header());
    for case in &selected {
        for backend in args.backend.backends() {
            let result = run_case(case, backend, &mut session)
                .with_context(|| format!("running {} on {}", case.name, backend.name()))?;
            println!("{}", result.row());
            results.push(result);
        }
    }
    if let Some(name) = &args.case {
        let case = &selected[0];
        for backend in args.backend.backends() {
            if backend == Backend::Cpu && args.backend == BackendArg::All {
                continue;
            }
            let (image, reference) = render_case(case, backend, &mut session)?;
            let path = match (&args.diff, args.backend) {
                (Some(p), BackendArg::All) => with_suffix(p, backend.name()),
                (Some(p), _) => p.clone(),
                (None, _) => PathBuf::from(format!("{name}-{}-diff.png", backend.name())),
            };
            write_png(
                &path,
                &diff_image(&image, &reference),
                &PngOptions::default(),
                &[],
            )?;
            println!(
                "{}: {} against the reference; wrote {}",
                backend.name(),
                compare(&image, &reference)?,
                path.display()
            );
        }
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&results)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    // What each failed check measured, so that a FAIL names its integrator and numbers.
    for r in results.iter().filter(|r| !r.status.ok()) {
        for c in r.checks.iter().filter(|c| !c.passed) {
            println!(
                "  {} on {}: {} failed: {}",
                r.case,
                r.backend.name(),
                c.property.name(),
                c.measured
            );
        }
    }
    let failed: Vec<String> = results
        .iter()
        .filter(|r| !r.status.ok())
        .map(|r| format!("{} on {}", r.case, r.backend.name()))
        .collect();
    let known = results
        .iter()
        .filter(|r| r.status == tetcast::stress::Status::Known)
        .count();
    println!(
        "{} results: {} failed, {known} known failures",
        results.len(),
        failed.len()
    );
    if !failed.is_empty() {
        bail!("failed: {}", failed.join(", "));
    }
    Ok(())
}

/// `out.png` with `gpu` → `out-gpu.png`.
fn with_suffix(path: &std::path::Path, suffix: &str) -> PathBuf {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("diff");
    let ext = path.extension().and_then(|s| s.to_str()).unwrap_or("png");
    path.with_file_name(format!("{stem}-{suffix}.{ext}"))
}
