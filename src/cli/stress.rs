//! `tetcast stress`: lists the stress catalogue, runs a subset of it on the chosen
//! backends and prints a table of worst errors (non-zero exit if a case fails), or
//! renders one case and writes its difference image.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use tetcast::film::{compare, write_png, PngOptions};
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
}

pub fn run(args: &StressArgs) -> Result<()> {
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
