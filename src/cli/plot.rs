//! What the benches' SVG plots share (plotters): stacked panels, a series drawn as a
//! line with its points and a legend entry, the legend box, and drawing errors as
//! messages.

use anyhow::Result;
use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;

/// An SVG of one 720 × 360 panel per key, stacked, each drawn by `draw`.
pub(super) fn svg_panels<K>(
    keys: &[K],
    mut draw: impl FnMut(&DrawingArea<SVGBackend, Shift>, &K) -> Result<()>,
) -> Result<String> {
    let mut out = String::new();
    {
        let height = 360 * keys.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut out, (720, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        for (area, key) in root.split_evenly((keys.len().max(1), 1)).iter().zip(keys) {
            draw(area, key)?;
        }
        root.present().map_err(draw_error)?;
    }
    Ok(out)
}

pub(super) fn draw_error<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing the plot failed: {e}")
}

/// `series` as a line of `colour` with a dot at each point, labelled `label`.
pub(super) fn line_with_points<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    series: &[(f64, f64)],
    colour: RGBAColor,
    label: &str,
) -> Result<()>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    chart
        .draw_series(LineSeries::new(
            series.iter().copied(),
            colour.stroke_width(2),
        ))
        .map_err(draw_error)?
        .label(label)
        .legend(move |(x, y)| Circle::new((x, y), 4, colour.filled()));
    chart
        .draw_series(series.iter().map(|&p| Circle::new(p, 4, colour.filled())))
        .map_err(draw_error)?;
    Ok(())
}

/// The legend box of `chart`'s labelled series.
pub(super) fn draw_legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>) -> Result<()>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(draw_error)
}
