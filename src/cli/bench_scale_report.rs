//! `tetcast bench scale`'s report: the validation and prediction tables and the plots
//! against P.

use super::bench_scale::{InProcessCheck, MpiCheck, Prediction};
use super::plot::{draw_error, draw_legend, line_with_points, svg_panels};
use anyhow::Result;
use plotters::prelude::*;

pub(super) fn in_process_table(checks: &[InProcessCheck]) -> String {
    let mut out = String::from(
        "\nin-process validation (imbalance on every frame; cast time on the held-out odd frames)\n\
         P   deal       imbalance measured  simulated  Δ points   steps sim/measured   cast s measured  predicted  Δ %\n",
    );
    for c in checks {
        out += &format!(
            "{:<3} {:<10} {:>17.1} % {:>8.1} % {:>9.2} {:>20.4} {:>16.3} {:>10.3} {:>5.1}\n",
            c.ranks,
            c.deal,
            100.0 * c.measured_imbalance,
            100.0 * c.simulated_imbalance,
            100.0 * (c.simulated_imbalance - c.measured_imbalance),
            c.simulated_steps / c.measured_steps,
            c.measured_cast_seconds,
            c.predicted_cast_seconds,
            100.0 * (c.predicted_cast_seconds / c.measured_cast_seconds - 1.0),
        );
    }
    out
}

pub(super) fn mpi_table(checks: &[MpiCheck]) -> String {
    let mut out = String::from(
        "\nmpirun validation (one part per rank; shared node: the slowest rank casts on its share of the cores)\n\
         R   frame  imbalance measured  simulated  Δ points   frame s measured  predicted  Δ %\n",
    );
    for c in checks {
        out += &format!(
            "{:<3} {:<6} {:>17.1} % {:>8.1} % {:>9.2} {:>18.3} {:>10.3} {:>5.1}\n",
            c.ranks,
            c.frame,
            100.0 * c.measured_imbalance,
            100.0 * c.simulated_imbalance,
            100.0 * (c.simulated_imbalance - c.measured_imbalance),
            c.measured_seconds,
            c.predicted_seconds,
            100.0 * (c.predicted_seconds / c.measured_seconds - 1.0),
        );
    }
    out
}

pub(super) fn prediction_table(predictions: &[Prediction]) -> String {
    let mut out = String::from(
        "\npredicted on a cluster (each rank this machine's device; phases in ms per frame, means over the frames)\n\
         mesh            network              deal           P      parts  imbalance  cast      exchange  composite  fetch+pilot  frame     speed-up  MB sent  MB fetched\n",
    );
    for p in predictions {
        out += &format!(
            "{:<15} {:<20} {:<14} {:<6} {:<6} {:>8.1} % {:>9.2} {:>9.3} {:>10.3} {:>12.3} {:>9.2} {:>9.1} {:>8.2} {:>10.2}\n",
            p.mesh,
            p.network.chars().take(20).collect::<String>(),
            p.deal,
            p.ranks,
            p.parts,
            100.0 * p.imbalance_steps,
            1e3 * p.time.cast,
            1e3 * p.time.exchange,
            1e3 * p.time.composite,
            1e3 * (p.time.fetch + p.time.pilot),
            1e3 * p.time.total,
            p.speedup,
            p.exchange_bytes / 1e6,
            p.bytes_fetched / 1e6,
        );
    }
    out
}

#[derive(Clone, Copy, PartialEq)]
pub(super) enum Plotted {
    Speedup,
    Imbalance,
}

/// Speed-up or imbalance against P, log-log, a panel per mesh, a line per deal.
pub(super) fn plot(predictions: &[Prediction], network: &str, what: Plotted) -> Result<String> {
    let mut meshes: Vec<String> = predictions.iter().map(|p| p.mesh.clone()).collect();
    meshes.dedup();
    let mut deals: Vec<String> = predictions.iter().map(|p| p.deal.clone()).collect();
    deals.sort();
    deals.dedup();
    let max_p = predictions.iter().map(|p| p.ranks).max().unwrap_or(1) as f64;
    let x_range = (0.8f64..max_p * 1.5).log_scale();
    svg_panels(&meshes, |area, mesh| {
        let rows: Vec<&Prediction> = predictions
            .iter()
            .filter(|p| &p.mesh == mesh && p.network == network)
            .collect();
        let series = |value: &dyn Fn(&Prediction) -> f64| -> Vec<(String, Vec<(f64, f64)>)> {
            deals
                .iter()
                .map(|deal| {
                    let points = rows
                        .iter()
                        .filter(|p| &p.deal == deal)
                        .map(|p| (p.ranks as f64, value(p)))
                        .collect();
                    (deal.clone(), points)
                })
                .collect()
        };
        // Both log scales: speed-ups span 1 to thousands, and dynamic's imbalance sits
        // at about 1 % beside one part per rank's 90 %.
        let (caption, y_desc, lines, floor) = match what {
            Plotted::Speedup => (
                format!("{mesh}: predicted speed-up ({network})"),
                "T(1) / T(P)",
                series(&|p| p.speedup.max(0.1)),
                0.5,
            ),
            Plotted::Imbalance => (
                format!("{mesh}: imbalance 1 − avg/max of tet steps"),
                "imbalance, %",
                series(&|p| (100.0 * p.imbalance_steps).max(0.1f64)),
                0.1,
            ),
        };
        let top = lines
            .iter()
            .flat_map(|(_, v)| v.iter().map(|q| q.1))
            .fold(1.0, f64::max);
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x_range.clone(), (floor..top * 2.0).log_scale())
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .x_desc("ranks P")
            .y_desc(y_desc)
            .draw()
            .map_err(draw_error)?;
        for (i, (deal, points)) in lines.iter().enumerate() {
            line_with_points(&mut chart, points, Palette99::pick(i).to_rgba(), deal)?;
        }
        draw_legend(&mut chart)
    })
}
