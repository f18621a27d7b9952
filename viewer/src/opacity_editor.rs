//! The opacity curve, drawn over a histogram of the field with the colour map beneath:
//! control points (x across the TF's range, 0–1; opacity a, 0–1) dragged, added with a
//! double click and removed with a right click. The curve becomes τ = a / d0 (as
//! ParaView's opacity does, src/transfer/mod.rs) in `TfEditor::rebuild`.

use egui::{Color32, Pos2, Rect, Sense, Shape, Stroke, Ui};
use tetcast::transfer::TransferFunction;

/// Radius of a control point's handle, points.
const HANDLE: f32 = 5.0;
/// The smallest gap in x between two control points (the TF's s must increase).
const MIN_GAP: f64 = 1e-4;

/// Counts of the field's values in equal bins over a range.
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    pub range: (f64, f64),
    pub counts: Vec<u32>,
}

impl Histogram {
    pub fn of(values: &[f64], range: (f64, f64), bins: usize) -> Self {
        let bins = bins.max(1);
        let mut counts = vec![0u32; bins];
        let (lo, hi) = range;
        let width = (hi - lo).max(f64::MIN_POSITIVE);
        for &v in values {
            if (lo..=hi).contains(&v) {
                let k = (((v - lo) / width) * bins as f64) as usize;
                counts[k.min(bins - 1)] += 1;
            }
        }
        Self { range, counts }
    }
}

/// The curve's points from the TF's τ on `range`: a = τ · d0 at its τ points, clamped to
/// 0–1 (what the editor starts from when the user turns it on).
pub fn curve_of(tf: &TransferFunction, range: (f64, f64), unit_distance: f64) -> Vec<[f64; 2]> {
    let (lo, hi) = range;
    let span = (hi - lo).max(f64::MIN_POSITIVE);
    let mut points: Vec<[f64; 2]> = tf
        .tau
        .iter()
        .map(|&(s, tau)| [(s - lo) / span, (tau * unit_distance).clamp(0.0, 1.0)])
        .filter(|[x, _]| (0.0..=1.0).contains(x))
        .collect();
    for x in [0.0, 1.0] {
        if !points.iter().any(|p| p[0] == x) {
            let a = (tf.tau_at(lo + x * span) * unit_distance).clamp(0.0, 1.0);
            points.push([x, a]);
        }
    }
    points.sort_by(|a, b| a[0].total_cmp(&b[0]));
    points.dedup_by(|a, b| a[0] - b[0] < MIN_GAP);
    points
}

/// Draws the editor; returns whether the curve changed.
pub fn show(
    ui: &mut Ui,
    curve: &mut Vec<[f64; 2]>,
    histogram: &Histogram,
    tf: Option<&TransferFunction>,
) -> bool {
    let size = egui::vec2(ui.available_width().min(280.0), 130.0);
    let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
    let full = response.rect;
    let strip = Rect::from_min_max(Pos2::new(full.min.x, full.max.y - 12.0), full.max);
    let plot = Rect::from_min_max(full.min, Pos2::new(full.max.x, strip.min.y - 2.0));
    painter.rect_filled(plot, 0.0, Color32::from_gray(24));
    // Histogram, log counts so that a few huge bins do not flatten the rest.
    let most = histogram.counts.iter().copied().max().unwrap_or(0).max(1) as f32;
    let n = histogram.counts.len() as f32;
    for (k, &c) in histogram.counts.iter().enumerate() {
        if c == 0 {
            continue;
        }
        let h = (1.0 + c as f32).ln() / (1.0 + most).ln() * plot.height();
        let x0 = plot.min.x + plot.width() * k as f32 / n;
        let x1 = plot.min.x + plot.width() * (k + 1) as f32 / n;
        let bar = Rect::from_min_max(Pos2::new(x0, plot.max.y - h), Pos2::new(x1, plot.max.y));
        painter.rect_filled(bar, 0.0, Color32::from_gray(70));
    }
    // The colour map beneath, across the same range.
    if let Some(tf) = tf {
        let (lo, hi) = histogram.range;
        let steps = 64;
        for k in 0..steps {
            let s = lo + (hi - lo) * (k as f64 + 0.5) / steps as f64;
            let [r, g, b] = tf
                .color_at(s)
                .map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
            let x0 = strip.min.x + strip.width() * k as f32 / steps as f32;
            let x1 = strip.min.x + strip.width() * (k + 1) as f32 / steps as f32;
            let cell = Rect::from_min_max(Pos2::new(x0, strip.min.y), Pos2::new(x1, strip.max.y));
            painter.rect_filled(cell, 0.0, Color32::from_rgb(r, g, b));
        }
    }
    let to_screen = |p: [f64; 2]| {
        Pos2::new(
            plot.min.x + p[0] as f32 * plot.width(),
            plot.max.y - p[1] as f32 * plot.height(),
        )
    };
    let from_screen = |q: Pos2| {
        [
            ((q.x - plot.min.x) / plot.width()).clamp(0.0, 1.0) as f64,
            ((plot.max.y - q.y) / plot.height()).clamp(0.0, 1.0) as f64,
        ]
    };
    let mut changed = false;
    let nearest = |q: Pos2, curve: &[[f64; 2]]| {
        curve
            .iter()
            .enumerate()
            .map(|(i, p)| (i, to_screen(*p).distance(q)))
            .filter(|(_, d)| *d <= 2.0 * HANDLE)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    };
    let drag_id = response.id.with("dragged point");
    if response.drag_started() {
        // Where the button went down: the drag starts only once the pointer has moved.
        let origin = ui.input(|i| i.pointer.press_origin());
        let picked = origin.and_then(|q| nearest(q, curve));
        ui.data_mut(|d| d.insert_temp(drag_id, picked));
    }
    if response.dragged() {
        let picked: Option<usize> = ui.data(|d| d.get_temp(drag_id)).flatten();
        if let (Some(i), Some(q)) = (picked, response.interact_pointer_pos()) {
            let mut p = from_screen(q);
            // The ends stay at the ends; inner points between their neighbours.
            let last = curve.len() - 1;
            p[0] = match i {
                0 => 0.0,
                i if i == last => 1.0,
                i => {
                    let (lo, hi) = (curve[i - 1][0] + MIN_GAP, curve[i + 1][0] - MIN_GAP);
                    // Neighbours closer than two gaps: the point keeps its x.
                    if lo <= hi {
                        p[0].clamp(lo, hi)
                    } else {
                        curve[i][0]
                    }
                }
            };
            curve[i] = p;
            changed = true;
        }
    }
    if response.double_clicked() {
        if let Some(q) = response.interact_pointer_pos() {
            let p = from_screen(q);
            let at = curve.partition_point(|c| c[0] < p[0]);
            let clear = |i: usize| curve.get(i).is_none_or(|c| (c[0] - p[0]).abs() > MIN_GAP);
            if at > 0 && clear(at) && clear(at - 1) {
                curve.insert(at, p);
                changed = true;
            }
        }
    }
    if response.secondary_clicked() {
        let picked = response
            .interact_pointer_pos()
            .and_then(|q| nearest(q, curve));
        if let Some(i) = picked.filter(|&i| i > 0 && i + 1 < curve.len()) {
            curve.remove(i);
            changed = true;
        }
    }
    let line: Vec<Pos2> = curve.iter().map(|p| to_screen(*p)).collect();
    painter.add(Shape::line(line.clone(), Stroke::new(1.5, Color32::WHITE)));
    for q in line {
        painter.circle(
            q,
            HANDLE,
            Color32::from_gray(200),
            Stroke::new(1.0, Color32::BLACK),
        );
    }
    response.on_hover_text(
        "drag a point to move it · double-click to add one · right-click to remove one",
    );
    changed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_counts_every_value_in_range_once() {
        let values: Vec<f64> = (0..=100).map(|i| i as f64 / 100.0).collect();
        let h = Histogram::of(&values, (0.0, 1.0), 10);
        assert_eq!(h.counts.iter().sum::<u32>(), 101);
        assert_eq!(h.counts[9], 11, "the top value falls in the last bin");
    }

    #[test]
    fn the_curve_of_a_tf_spans_its_range_and_gives_back_its_tau() {
        let tf = TransferFunction {
            color: vec![(0.0, [0.0; 3]), (2.0, [1.0; 3])],
            tau: vec![(0.0, 0.0), (1.0, 0.5), (2.0, 0.25)],
        };
        let curve = curve_of(&tf, (0.0, 2.0), 2.0);
        assert_eq!(curve, vec![[0.0, 0.0], [0.5, 1.0], [1.0, 0.5]]);
    }
}
