//! `tetcast bench balance`: the balancing issue's study (Ma 1996 §4.4). For each scene,
//! each rank count P and each deal (`none`, the paper's one part per rank; `static:N`,
//! its n·p round-robin scheme; `dynamic`, src/balance/dynamic.rs), the camera sequence
//! (default a 10-frame orbit, then a 10-frame zoom that ends inside the mesh) is rendered
//! in one process by `tetcast render --partitions P --balance … --frames …` with
//! termination off (work counters depend on it). It reports per frame and on average the
//! work-counter imbalance 1 − avg/max, the total work relative to P = 1 (the paper's
//! overhead k_o), and the time; a table, JSON, and two SVG plots like the paper's
//! Figures 8 (imbalance against P) and 9 (imbalance and work at the largest P, by deal);
//! and the fit of the paper's model T(2p) = T(p)/2 · (1 + k_o + k_l) from the counters.
//!
//! With `--mpi-ranks` the same sequence runs under `mpiexec -n R` too (rows marked
//! "(mpirun)": one part per rank, the deal, and the deal with `--mpi-steal`).
//!
//! Time in one process is every rank's casting one after another on one device: the
//! frame time is their sum, and a rank's time (for `imbalance_time`) the sum of its
//! tasks'. The model is fitted to the counters, where the slowest rank's load is
//! W/P / (1 − imbalance), so that the fit does not depend on this machine's noise.

use super::plot::{draw_error, draw_legend, line_with_points, svg_panels};
use super::render::RenderArgs;
use anyhow::{bail, Context, Result};
use clap::{Args, Parser};
use plotters::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use tetcast::balance::Balance;

#[derive(Debug, Args)]
pub struct BalanceArgs {
    /// Scenes as MESH:CAMERA:TF (default: the shipped cube and forebody in data/).
    #[arg(long = "scene", value_name = "MESH:CAMERA:TF")]
    pub scenes: Vec<String>,
    /// Rank counts P (P = 1 is always run too: the work every row is relative to).
    #[arg(long, value_delimiter = ',', default_value = "2,4,8,16,32")]
    pub ranks: Vec<usize>,
    /// Deals, as `render --balance` takes them.
    #[arg(long, value_delimiter = ',', default_value = "none,static:2,static:4,static:8,dynamic",
          value_parser = |s: &str| s.parse::<Balance>())]
    pub balances: Vec<Balance>,
    /// Image size (square).
    #[arg(long, default_value = "256")]
    pub size: u32,
    /// The camera sequence, as `render --frames` takes it.
    #[arg(long, default_value = "orbit:10,zoom:10")]
    pub frames: String,
    /// The same sequence under `mpiexec -n R` (one part per rank; none, dynamic, and
    /// dynamic with --mpi-steal, of the deals asked for): none, auto (the rank counts
    /// from 2 to twice the cores) or a list.
    #[arg(long, default_value = "auto")]
    pub mpi_ranks: String,
    /// Write the rows (with every frame's figures) as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the plots here: PREFIX-imbalance.svg (Figure 8) and PREFIX-deals.svg
    /// (Figure 9).
    #[arg(long, value_name = "PREFIX")]
    pub plot: Option<PathBuf>,
}

/// One scene, P and deal over the sequence.
#[derive(Debug, Clone, Serialize)]
struct BalanceRow {
    mesh: String,
    size: u32,
    ranks: usize,
    balance: String,
    parts: u64,
    /// Means over the frames.
    imbalance_steps: f64,
    imbalance_time: f64,
    tet_steps_total: f64,
    /// tet_steps_total over P = 1's (the same rays cross the same tets: 1 but for
    /// dynamic's pilot).
    work_vs_p1: f64,
    /// Segments (entries marched, eye starts) over P = 1's: leaving and re-entering.
    starts_vs_p1: f64,
    /// Exterior faces tested by the visible-face passes over P = 1's.
    faces_vs_p1: f64,
    /// Every rank's cast seconds added up over P = 1's (1 + the paper's k_o, in time:
    /// one device casts every rank's tasks in turn).
    cast_time_vs_p1: f64,
    cast_seconds_total: f64,
    starts_total: f64,
    faces_tested: f64,
    /// Work units (a tet step, a segment and a face tested each one) over `none`'s at
    /// this P: what a deal adds, duplicated face tests included.
    work_vs_none: f64,
    /// Median frame seconds (every rank's casting in turn, and the composite).
    frame_seconds: f64,
    tasks: f64,
    /// Entry-list builds this process ran (a part's tasks of a frame share one).
    list_builds: f64,
    tasks_stolen: f64,
    parts_moved: f64,
    bytes_moved: f64,
    /// Per frame.
    frame_imbalance_steps: Vec<f64>,
    frame_work: Vec<f64>,
}

/// The paper's model fitted between P and 2P for one deal.
#[derive(Debug, Clone, Serialize)]
struct Fit {
    mesh: String,
    balance: String,
    from_ranks: usize,
    k_o: f64,
    k_l: f64,
}

/// Parses `render` arguments (the bench runs the CLI's own in-process path).
#[derive(Parser)]
struct RenderCommand {
    #[command(flatten)]
    render: RenderArgs,
}

/// Renders the sequence `frames` of scene `[mesh, camera, tf]` in one process at
/// `size`² with `ranks` ranks dealt by `balance` and termination off (`tetcast render
/// … --frames …`, the CLI's own path), and returns its stats; `dir` holds the scratch
/// files. `bench balance` and `bench scale` measure with it.
pub(super) fn render_sequence(
    [mesh, camera, tf]: [&str; 3],
    size: u32,
    ranks: usize,
    balance: Balance,
    frames: &str,
    dir: &std::path::Path,
) -> Result<serde_json::Value> {
    let stats_path = dir.join("stats.json");
    let size = format!("{size}x{size}");
    let (ranks, balance) = (ranks.to_string(), balance.to_string());
    let argv = [
        "render",
        mesh,
        "--camera",
        camera,
        "--tf",
        tf,
        "--size",
        &size,
        "--partitions",
        &ranks,
        "--balance",
        &balance,
        "--frames",
        frames,
        "--termination",
        "1",
    ];
    let mut render = RenderCommand::try_parse_from(argv)
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .render;
    render.stats = Some(stats_path.clone());
    render.output = dir.join("last.exr");
    super::render::run(&render)?;
    let text = std::fs::read_to_string(&stats_path)
        .with_context(|| format!("reading {}", stats_path.display()))?;
    Ok(serde_json::from_str(&text)?)
}

pub fn run(args: &BalanceArgs) -> Result<()> {
    if args.ranks.is_empty() || args.ranks.contains(&0) || args.size == 0 {
        bail!("--ranks and --size must be at least 1");
    }
    let dir = std::env::temp_dir().join(format!("tetcast-bench-balance-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let (mpi_ranks, mpiexec) = super::bench::mpi_plan(&args.mpi_ranks, &args.ranks)?;
    let mut rows = Vec::new();
    for scene in super::bench::scenes_or_default(&args.scenes) {
        let [mesh, camera, tf]: [&str; 3] = scene
            .split(':')
            .collect::<Vec<_>>()
            .try_into()
            .map_err(|_| anyhow::anyhow!("--scene {scene}: expected MESH:CAMERA:TF"))?;
        let name = std::path::Path::new(mesh)
            .file_stem()
            .map_or(mesh.to_string(), |s| s.to_string_lossy().into_owned());
        let mut runs = vec![(1, Balance::None)];
        for &p in &args.ranks {
            for &b in &args.balances {
                if p > 1 || b == Balance::None {
                    runs.push((p, b));
                }
            }
        }
        runs.dedup();
        let mut work_p1 = None;
        for (p, balance) in runs {
            let stats = render_sequence(
                [mesh, camera, tf],
                args.size,
                p,
                balance,
                &args.frames,
                &dir,
            )
            .with_context(|| format!("{name}: P = {p}, --balance {balance}"))?;
            let row = row_of(
                &name,
                args.size,
                p,
                balance.to_string(),
                &stats,
                &mut work_p1,
            );
            rows.push(row);
        }
        // Under mpirun: one part per rank, the deal, and the deal with the steal.
        if let Some(mpiexec) = &mpiexec {
            for &r in &mpi_ranks {
                for (balance, steal) in [("none", false), ("dynamic", false), ("dynamic", true)] {
                    if !args.balances.iter().any(|b| b.to_string() == balance) {
                        continue;
                    }
                    let stats = super::bench_mpi::mpi_sequence(
                        mpiexec,
                        r,
                        [mesh, camera, tf],
                        args.size,
                        (balance, steal),
                        &args.frames,
                        &dir,
                    )?;
                    let label = format!("{balance}{} (mpirun)", if steal { "+steal" } else { "" });
                    rows.push(row_of(&name, args.size, r, label, &stats, &mut work_p1));
                }
            }
        }
    }
    // Work units against one part per rank at the same P.
    let units = |r: &BalanceRow| r.tet_steps_total + r.starts_total + r.faces_tested;
    let nones: Vec<(String, usize, f64)> = rows
        .iter()
        .filter(|r| r.balance == "none")
        .map(|r| (r.mesh.clone(), r.ranks, units(r)))
        .collect();
    for r in &mut rows {
        if let Some((_, _, none)) = nones.iter().find(|(m, p, _)| *m == r.mesh && *p == r.ranks) {
            r.work_vs_none = units(r) / none;
        }
    }
    let fits = fit(&rows);
    print!("{}", table(&rows, &fits));
    if let Some(path) = &args.json {
        let json = serde_json::json!({ "rows": rows, "fits": fits });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(prefix) = &args.plot {
        let path = |suffix: &str| PathBuf::from(format!("{}-{suffix}.svg", prefix.display()));
        for (suffix, svg) in [
            ("imbalance", plot_imbalance(&rows)?),
            ("deals", plot_deals(&rows)?),
        ] {
            let p = path(suffix);
            std::fs::write(&p, svg).with_context(|| format!("writing {}", p.display()))?;
            eprintln!("wrote {}", p.display());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

/// A row from a sequence's `stats`; `p1` is the scene's P = 1 work (steps, starts,
/// faces, cast time), set by its first row.
fn row_of(
    name: &str,
    size: u32,
    p: usize,
    balance: String,
    stats: &serde_json::Value,
    p1: &mut Option<(f64, f64, f64, f64)>,
) -> BalanceRow {
    let summary = &stats["summary"];
    let value = |v: &serde_json::Value, key: &str| v[key].as_f64().unwrap_or(f64::NAN);
    let frames = stats["frames"].as_array().cloned().unwrap_or_default();
    let work = value(summary, "tet_steps_total");
    let starts = value(summary, "starts_total");
    let faces = value(summary, "faces_tested");
    let cast = value(summary, "cast_seconds_total");
    let p1 = *p1.get_or_insert((work, starts, faces, cast));
    let row = BalanceRow {
        mesh: name.to_string(),
        size,
        ranks: p,
        balance,
        parts: stats["partitions"].as_u64().unwrap_or(0),
        imbalance_steps: value(summary, "imbalance_steps"),
        imbalance_time: value(summary, "imbalance_time"),
        tet_steps_total: work,
        work_vs_p1: work / p1.0,
        starts_vs_p1: starts / p1.1,
        faces_vs_p1: faces / p1.2,
        cast_time_vs_p1: cast / p1.3,
        cast_seconds_total: cast,
        starts_total: starts,
        faces_tested: faces,
        work_vs_none: f64::NAN,
        frame_seconds: value(&stats["seconds"], "frame"),
        tasks: value(summary, "tasks"),
        list_builds: value(summary, "list_builds"),
        tasks_stolen: value(summary, "tasks_stolen"),
        parts_moved: value(summary, "parts_moved"),
        bytes_moved: value(summary, "bytes_moved"),
        frame_imbalance_steps: frames.iter().map(|f| value(f, "imbalance_steps")).collect(),
        frame_work: frames.iter().map(|f| value(f, "tet_steps_total")).collect(),
    };
    eprintln!(
        "{name} P={p} {}: imbalance {:.1} %, work ×{:.3}, {:.3} s/frame",
        row.balance,
        100.0 * row.imbalance_steps,
        row.work_vs_p1,
        row.frame_seconds
    );
    row
}

/// The slowest rank's time: the total cast time W over P, over 1 − the imbalance the
/// counters measured (T = W / P / (1 − imbalance)).
fn slowest(row: &BalanceRow) -> f64 {
    row.cast_seconds_total / row.ranks as f64 / (1.0 - row.imbalance_steps)
}

/// k_o and k_l between each P and 2P of one deal: T(2p) / (T(p) / 2) = 1 + k_o + k_l,
/// with k_o the growth of the total cast time (the paper's added ray-casting overhead,
/// measured as it did: one machine, different partitions) and k_l the rest, from the
/// counters' imbalance.
fn fit(rows: &[BalanceRow]) -> Vec<Fit> {
    let mut fits = Vec::new();
    for a in rows {
        let Some(b) = rows
            .iter()
            .find(|b| b.mesh == a.mesh && b.balance == a.balance && b.ranks == 2 * a.ranks)
        else {
            continue;
        };
        let k_o = b.cast_seconds_total / a.cast_seconds_total - 1.0;
        let ratio = slowest(b) / (slowest(a) / 2.0);
        fits.push(Fit {
            mesh: a.mesh.clone(),
            balance: a.balance.clone(),
            from_ranks: a.ranks,
            k_o,
            k_l: ratio - 1.0 - k_o,
        });
    }
    fits
}

fn table(rows: &[BalanceRow], fits: &[Fit]) -> String {
    let mut out = String::from(
        "| mesh | P | balance | parts | imbalance (steps) | imbalance (time) | steps vs P = 1 | segments | faces tested | cast time | work vs none | tasks | list builds | stolen | parts moved | MB moved |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        out += &format!(
            "| {} | {} | {} | {} | {:.1} % | {:.1} % | {:.4} | ×{:.2} | ×{:.2} | ×{:.2} | ×{:.3} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2} |\n",
            r.mesh,
            r.ranks,
            r.balance,
            r.parts,
            100.0 * r.imbalance_steps,
            100.0 * r.imbalance_time,
            r.work_vs_p1,
            r.starts_vs_p1,
            r.faces_vs_p1,
            r.cast_time_vs_p1,
            r.work_vs_none,
            r.tasks,
            r.list_builds,
            r.tasks_stolen,
            r.parts_moved,
            r.bytes_moved / 1e6
        );
    }
    out += "\nThe paper's model T(2p) = T(p)/2 · (1 + k_o + k_l): k_o from the total cast \
            time, k_l from the counters' imbalance:\n\n\
            | mesh | balance | P → 2P | k_o | k_l |\n|---|---|---|---|---|\n";
    for f in fits {
        out += &format!(
            "| {} | {} | {} → {} | {:.3} | {:.3} |\n",
            f.mesh,
            f.balance,
            f.from_ranks,
            2 * f.from_ranks,
            f.k_o,
            f.k_l
        );
    }
    out
}

/// The meshes of `rows`, in order.
fn meshes(rows: &[BalanceRow]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in rows {
        if !out.contains(&r.mesh) {
            out.push(r.mesh.clone());
        }
    }
    out
}

/// Figure 8: the imbalance against P (log₂), a series per deal, a panel per mesh.
fn plot_imbalance(rows: &[BalanceRow]) -> Result<String> {
    svg_panels(&meshes(rows), |area, mesh| {
        let of_mesh: Vec<&BalanceRow> = rows.iter().filter(|r| &r.mesh == mesh).collect();
        let p_max = of_mesh.iter().map(|r| r.ranks).max().unwrap_or(2) as f64;
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{mesh}: load imbalance against P (work counters)"),
                ("sans-serif", 16),
            )
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(50)
            .build_cartesian_2d((1.0..p_max * 1.5).log_scale(), 0.0..100.0)
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .x_desc("ranks P")
            .y_desc("1 − avg/max (%)")
            .draw()
            .map_err(draw_error)?;
        let mut deals: Vec<&str> = Vec::new();
        for r in &of_mesh {
            if r.ranks > 1 && !deals.contains(&r.balance.as_str()) {
                deals.push(&r.balance);
            }
        }
        for (k, deal) in deals.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            let series: Vec<(f64, f64)> = of_mesh
                .iter()
                .filter(|r| r.balance == *deal && r.ranks > 1)
                .map(|r| (r.ranks as f64, 100.0 * r.imbalance_steps))
                .collect();
            line_with_points(&mut chart, &series, colour, deal)?;
        }
        draw_legend(&mut chart)?;
        Ok(())
    })
}

/// Figure 9: at the largest P, each deal's imbalance and its work against one part per
/// rank, per frame of the sequence, a panel per mesh.
fn plot_deals(rows: &[BalanceRow]) -> Result<String> {
    svg_panels(&meshes(rows), |area, mesh| {
        let p = rows
            .iter()
            .filter(|r| &r.mesh == mesh)
            .map(|r| r.ranks)
            .max()
            .unwrap_or(1);
        let at_p: Vec<&BalanceRow> = rows
            .iter()
            .filter(|r| &r.mesh == mesh && r.ranks == p)
            .collect();
        let frames = at_p
            .iter()
            .map(|r| r.frame_imbalance_steps.len())
            .max()
            .unwrap_or(1);
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{mesh}, P = {p}: imbalance per frame (orbit, then zoom)"),
                ("sans-serif", 16),
            )
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..frames as f64, 0.0..100.0)
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .x_desc("frame")
            .y_desc("1 − avg/max (%)")
            .draw()
            .map_err(draw_error)?;
        for (k, r) in at_p.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            let series: Vec<(f64, f64)> = r
                .frame_imbalance_steps
                .iter()
                .enumerate()
                .map(|(f, &v)| (f as f64, 100.0 * v))
                .collect();
            let label = format!(
                "{} (cast time ×{:.2} of P = 1)",
                r.balance, r.cast_time_vs_p1
            );
            line_with_points(&mut chart, &series, colour, &label)?;
        }
        draw_legend(&mut chart)?;
        Ok(())
    })
}
