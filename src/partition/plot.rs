//! A bar chart of a partition's statistics as SVG (plotters' SVG backend, which lays text
//! out with its built-in metrics and so needs no system fonts): elements, volume
//! fraction and cut faces per part, each panel with its mean as a line.

use super::PartitionStats;
use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Width of the chart in SVG pixels; each of the three panels is `PANEL_HEIGHT` high.
pub const WIDTH: u32 = 720;
pub const PANEL_HEIGHT: u32 = 220;

/// Why a plot could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{}: the plot is SVG, so the file name must end in .svg", path.display())]
    NotSvg { path: PathBuf },
    #[error("drawing the chart failed: {0}")]
    Draw(String),
    #[error("{}: writing the plot failed: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

fn draw_error<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// The chart as an SVG document; `title` heads it (e.g. the mesh and the method).
pub fn svg(stats: &PartitionStats, title: &str) -> Result<String, PlotError> {
    let mut out = String::new();
    {
        let root =
            SVGBackend::with_string(&mut out, (WIDTH, 3 * PANEL_HEIGHT + 30)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let root = root.titled(title, ("sans-serif", 18)).map_err(draw_error)?;
        let panels = root.split_evenly((3, 1));
        let elements: Vec<f64> = stats.elements.per_part.iter().map(|&c| c as f64).collect();
        let volume: Vec<f64> = stats.volume.fraction.clone();
        let cut: Vec<f64> = stats.cut_faces.per_part.iter().map(|&c| c as f64).collect();
        let parts = stats.parts.max(1) as f64;
        let series = [
            ("elements per part", elements, stats.elements.mean, BLUE),
            ("volume fraction per part", volume, 1.0 / parts, GREEN),
            (
                "cut (boundary) faces per part",
                cut,
                stats.cut_faces.mean,
                RED,
            ),
        ];
        for (area, (caption, values, mean, colour)) in panels.iter().zip(series) {
            bars(area, stats.parts, caption, &values, mean, colour)?;
        }
        root.present().map_err(draw_error)?;
    }
    Ok(out)
}

/// Writes the chart to `path`, which must end in `.svg`.
pub fn write_svg(path: &Path, stats: &PartitionStats, title: &str) -> Result<(), PlotError> {
    if path.extension().and_then(|e| e.to_str()) != Some("svg") {
        return Err(PlotError::NotSvg {
            path: path.to_path_buf(),
        });
    }
    let document = svg(stats, title)?;
    std::fs::write(path, document).map_err(|source| PlotError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// One panel: a bar per part and a line at `mean`.
fn bars<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    parts: usize,
    caption: &str,
    values: &[f64],
    mean: f64,
    colour: RGBColor,
) -> Result<(), PlotError> {
    let top = values.iter().copied().fold(mean, f64::max);
    let top = if top > 0.0 { top * 1.1 } else { 1.0 };
    let parts = parts as u32;
    // Plotters' integer ranges are inclusive when segmented: 0..P−1 gives P segments.
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(24)
        .y_label_area_size(64)
        .build_cartesian_2d((0..parts.saturating_sub(1)).into_segmented(), 0.0..top)
        .map_err(draw_error)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(TRANSPARENT)
        .y_labels(6)
        .x_labels(parts.min(32) as usize)
        .x_label_formatter(&|v| match v {
            SegmentValue::CenterOf(p) => p.to_string(),
            _ => String::new(),
        })
        .y_label_formatter(&|v| {
            if top <= 2.0 {
                format!("{v:.3}")
            } else {
                format!("{v:.0}")
            }
        })
        .draw()
        .map_err(draw_error)?;
    chart
        .draw_series(values.iter().enumerate().map(|(p, &v)| {
            let p = p as u32;
            // The last bar ends at the axis's end (`Exact(P)` lies outside the range).
            let right = if p + 1 < parts {
                SegmentValue::Exact(p + 1)
            } else {
                SegmentValue::Last
            };
            let mut bar = Rectangle::new(
                [(SegmentValue::Exact(p), 0.0), (right, v)],
                colour.mix(0.7).filled(),
            );
            bar.set_margin(0, 0, 2, 2);
            bar
        }))
        .map_err(draw_error)?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(SegmentValue::Exact(0), mean), (SegmentValue::Last, mean)],
            BLACK.stroke_width(1),
        )))
        .map_err(draw_error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{generate, GridParams, MeshKind};
    use crate::partition::{partition, Partitioner};
    use crate::topology::Topology;

    #[test]
    fn one_bar_per_part_in_each_panel() {
        let mesh = generate(&GridParams::new(MeshKind::Kuhn, [3, 3, 3])).unwrap();
        let topology = Topology::build(&mesh);
        for parts in [1, 3, 8] {
            let p = partition(&mesh, &topology, parts, Partitioner::Rcb, None).unwrap();
            let stats = PartitionStats::gather(&mesh, &topology, &p);
            let document = svg(&stats, "kuhn").unwrap();
            assert!(document.starts_with("<svg") && document.contains("kuhn"));
            // Bars are the only translucent filled rectangles.
            let bars = document.matches("opacity=\"0.7\"").count();
            assert_eq!(bars, 3 * parts, "P={parts}");
        }
    }

    #[test]
    fn only_svg_files_are_written() {
        let mesh = generate(&GridParams::new(MeshKind::Kuhn, [1, 1, 1])).unwrap();
        let topology = Topology::build(&mesh);
        let p = partition(&mesh, &topology, 2, Partitioner::Rcb, None).unwrap();
        let stats = PartitionStats::gather(&mesh, &topology, &p);
        let e = write_svg(Path::new("chart.png"), &stats, "x").unwrap_err();
        assert!(matches!(e, PlotError::NotSvg { .. }), "{e}");
        let e = write_svg(Path::new("/nonexistent-dir/chart.svg"), &stats, "x").unwrap_err();
        assert!(
            e.to_string().starts_with("/nonexistent-dir/chart.svg"),
            "{e}"
        );
    }
}
