//! `render --target-psnr DB`: the fastest integrator and knob that will meet a PSNR on
//! this mesh and view, chosen from pilot frames.
//!
//! The model, fitted at render time: every candidate (each integrator over a sweep of
//! its knob, [`candidates`]) renders a pilot frame (the view at [`PILOT_SIDE`] pixels
//! on its longer side) on the device, and the f64 reference renders the same pilot
//! once. A candidate's pilot PSNR predicts its PSNR at full size: the integration error
//! is per ray, so the mean squared error hardly depends on how many rays there are (the
//! pilot's silhouette pixels are a larger share, which errs on the safe side for the
//! sampling integrators whose errors gather inside). Its pilot time, relative to the
//! others', predicts which is fastest at full size (the march dominates and scales with
//! the pixels for all of them). Between the pilots of a continuous knob (`fixed`'s and
//! `adaptive`'s `--dt-scale`) the model is fitted: log MSE and log time as lines in log
//! knob by least squares, which give the knob that just meets the target ([`fitted`]).
//! The choice is the fastest candidate, pilot or fitted, whose (predicted) PSNR is at
//! least the target plus [`MARGIN_DB`]; `exact` (123–131 dB on the shared views) is the
//! fallback when none is.
//!
//! The bench's figures help where they exist (`--accuracy-figures`, the JSON of `tetcast
//! bench accuracy` for this mesh): a candidate that the bench measured more than
//! [`HOPELESS_DB`] short of the target on this mesh, at every size it measured, gets no
//! pilot frame. They only prune: the bench's view is not this view, so the pilots decide.
//!
//! The frame is then rendered with the choice and checked with the error estimate
//! (`crate::estimate`); when the estimate falls short of the target, the choice is
//! refined once: the fastest candidate that met the target by the shortfall more, else
//! `exact`.

use crate::camera::Camera;
use crate::film::{compare, Image};
use crate::gpu::renderer::{GpuRenderError, GpuRenderOptions, GpuRenderer};
use crate::gpu::twin::Integrator;
use crate::reference::{RenderOptions, Scene};

/// Pixels on the pilot frames' longer side.
pub const PILOT_SIDE: u32 = 96;

/// How far above the target a candidate's pilot PSNR must be: the pilot's error differs
/// from the full frame's by its pixels (measured within 1.5 dB on the shared views).
pub const MARGIN_DB: f64 = 2.0;

/// How far short of the target a bench figure must be for its candidate to get no pilot.
pub const HOPELESS_DB: f64 = 10.0;

/// A bench figure: the PSNR an integrator and knob reached on this mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchFigure {
    pub integrator: Integrator,
    pub psnr_db: f64,
}

/// Whether the bench's figures show `integrator` more than [`HOPELESS_DB`] short of
/// `target_db` at every size they measured (and measured it at all).
pub fn hopeless(figures: &[BenchFigure], integrator: Integrator, target_db: f64) -> bool {
    let mut seen = false;
    for f in figures.iter().filter(|f| f.integrator == integrator) {
        if f.psnr_db >= target_db - HOPELESS_DB {
            return false;
        }
        seen = true;
    }
    seen
}

/// The integrators and knobs a choice is made among, cheapest settings first within
/// each integrator.
pub fn candidates() -> Vec<Integrator> {
    let mut c = vec![Integrator::Exact];
    c.extend([4.0, 2.0, 1.0, 0.5, 0.25, 0.1].map(|dt_scale| Integrator::Fixed { dt_scale }));
    c.extend([30.0, 10.0, 3.0, 1.0, 0.3, 0.1].map(|dt_scale| Integrator::Adaptive { dt_scale }));
    c.extend([32, 64, 128, 256].map(|size| Integrator::Preintegrated { size }));
    c
}

/// The pilot frames' size for a `width` × `height` image: the same aspect, the longer
/// side [`PILOT_SIDE`] (or the image's own size when smaller).
pub fn pilot_size(width: u32, height: u32) -> (u32, u32) {
    let long = width.max(height).max(1);
    if long <= PILOT_SIDE {
        return (width.max(1), height.max(1));
    }
    let scale = PILOT_SIDE as f64 / long as f64;
    let side = |x: u32| ((x as f64 * scale).round() as u32).max(1);
    (side(width), side(height))
}

/// One candidate's pilot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pilot {
    pub integrator: Integrator,
    /// PSNR against the pilot reference.
    pub psnr_db: f64,
    /// The pilot frame's time (the fastest of two, after the warm-up that builds
    /// pipelines and tables).
    pub seconds: f64,
}

/// What a choice picked and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    pub integrator: Integrator,
    /// Its pilot PSNR: the predicted PSNR of the full frame.
    pub predicted_db: f64,
    pub pilots: Vec<Pilot>,
}

/// The fastest pilot at least `needed_db` accurate; `exact` when none is.
pub fn pick(pilots: &[Pilot], needed_db: f64) -> (Integrator, f64) {
    let best = pilots
        .iter()
        .filter(|p| p.psnr_db >= needed_db)
        .min_by(|a, b| a.seconds.total_cmp(&b.seconds));
    match best {
        Some(p) => (p.integrator, p.psnr_db),
        None => {
            let exact = pilots.iter().find(|p| p.integrator == Integrator::Exact);
            (
                Integrator::Exact,
                exact.map_or(f64::INFINITY, |p| p.psnr_db),
            )
        }
    }
}

/// Renders the pilot frames of every candidate (but those `figures` show hopeless) and
/// picks the fastest that meets `target_db` + [`MARGIN_DB`]. `termination` is the
/// frame's.
#[allow(clippy::too_many_arguments)]
pub fn choose(
    renderer: &mut GpuRenderer,
    scene: &Scene,
    camera: &Camera,
    (width, height): (u32, u32),
    target_db: f64,
    termination: f32,
    figures: &[BenchFigure],
) -> Result<Choice, GpuRenderError> {
    let (pw, ph) = pilot_size(width, height);
    let (reference, _) = scene.render(camera, &RenderOptions::new(pw, ph), &|| {});
    let mut pilots = Vec::new();
    for integrator in candidates() {
        if integrator != Integrator::Exact && hopeless(figures, integrator, target_db) {
            continue;
        }
        let options = GpuRenderOptions {
            integrator,
            termination,
        };
        let mut seconds = f64::INFINITY;
        let mut image = Image::new(pw, ph);
        // A warm-up (pipelines, the table), then the fastest of two.
        for round in 0..3 {
            let (frame, stats) = renderer.render(camera, pw, ph, &options)?;
            if round > 0 {
                seconds = seconds.min(stats.seconds.frame);
            }
            image = frame;
        }
        let psnr_db = compare(&image, &reference).expect("same size").psnr_db;
        pilots.push(Pilot {
            integrator,
            psnr_db,
            seconds,
        });
    }
    let needed = target_db + MARGIN_DB;
    let mut points = pilots.clone();
    points.extend(fitted(&pilots, needed));
    let (integrator, predicted_db) = pick(&points, needed);
    Ok(Choice {
        integrator,
        predicted_db,
        pilots,
    })
}

/// Least squares y = a + b x over `points`, with R².
fn line_fit(points: &[(f64, f64)]) -> Option<(f64, f64, f64)> {
    let n = points.len() as f64;
    if points.len() < 3 {
        return None;
    }
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(sx, sy), &(x, y)| (sx + x / n, sy + y / n));
    let sxx: f64 = points.iter().map(|&(x, _)| (x - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|&(x, y)| (x - mx) * (y - my)).sum();
    let syy: f64 = points.iter().map(|&(_, y)| (y - my).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let b = sxy / sxx;
    let r2 = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    Some((my - b * mx, b, r2))
}

/// The least R² of a knob's fit for its prediction to be used.
pub const MIN_FIT_R2: f64 = 0.8;

/// The fitted part of the model: for each integrator with a continuous knob (`fixed`,
/// `adaptive`), log MSE and log time as lines in log knob, by least squares over its
/// pilots; where the error grows with the knob and the line fits (R² ≥
/// [`MIN_FIT_R2`]), the knob predicted to give `needed_db` exactly (within its pilots'
/// range), as a pilot of predicted PSNR and time. On the forebody's lattice, whose
/// error does not fall with Δt (it aliases the TF), the line does not fit and nothing
/// is predicted.
pub fn fitted(pilots: &[Pilot], needed_db: f64) -> Vec<Pilot> {
    let mut out = Vec::new();
    for make in [
        (|k| Integrator::Fixed { dt_scale: k }) as fn(f32) -> Integrator,
        |k| Integrator::Adaptive { dt_scale: k },
    ] {
        let family = make(1.0).name();
        let points: Vec<(f64, f64, f64)> = pilots
            .iter()
            .filter(|p| p.integrator.name() == family && p.psnr_db.is_finite())
            .filter_map(|p| {
                let k = p.integrator.knob()? as f64;
                Some((k.log10(), -p.psnr_db / 10.0, p.seconds.max(1e-9).log10()))
            })
            .collect();
        let error: Vec<(f64, f64)> = points.iter().map(|&(x, y, _)| (x, y)).collect();
        let time: Vec<(f64, f64)> = points.iter().map(|&(x, _, t)| (x, t)).collect();
        let (Some((a, b, r2)), Some((c, d, _))) = (line_fit(&error), line_fit(&time)) else {
            continue;
        };
        if b <= 0.0 || r2 < MIN_FIT_R2 {
            continue;
        }
        let (lo, hi) = error
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(x, _)| {
                (lo.min(x), hi.max(x))
            });
        let x = ((-needed_db / 10.0 - a) / b).clamp(lo, hi);
        // Three significant digits: a knob a user can read back and type.
        let k = 10f64.powf(x);
        let scale = 10f64.powf(k.log10().floor() - 2.0);
        // (Rounded down, so never coarser than the fit; the 1e-6 keeps 30 from 29.9.)
        let k = ((k / scale + 1e-6).floor() * scale) as f32;
        let x = (k as f64).log10();
        out.push(Pilot {
            integrator: make(k),
            psnr_db: -10.0 * (a + b * x),
            seconds: 10f64.powf(c + d * x),
        });
    }
    out
}

/// The refinement after a frame whose estimated PSNR `estimated_db` fell short of
/// `target_db`: the fastest pilot that met the target by the shortfall more than the
/// choice did, else `exact`.
pub fn refine(choice: &Choice, target_db: f64, estimated_db: f64) -> (Integrator, f64) {
    let shortfall = (target_db - estimated_db).max(0.0);
    let needed = choice.predicted_db.max(target_db + MARGIN_DB) + shortfall + f64::EPSILON;
    let faster_than_exact: Vec<Pilot> = choice
        .pilots
        .iter()
        .copied()
        .filter(|p| p.integrator != choice.integrator)
        .collect();
    pick(&faster_than_exact, needed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pilot(integrator: Integrator, psnr_db: f64, seconds: f64) -> Pilot {
        Pilot {
            integrator,
            psnr_db,
            seconds,
        }
    }

    #[test]
    fn the_fastest_pilot_that_meets_the_target_is_picked() {
        let pilots = [
            pilot(Integrator::Exact, 125.0, 0.05),
            pilot(Integrator::Fixed { dt_scale: 1.0 }, 70.0, 0.02),
            pilot(Integrator::Adaptive { dt_scale: 1.0 }, 80.0, 0.03),
        ];
        assert_eq!(pick(&pilots, 62.0).0, Integrator::Fixed { dt_scale: 1.0 });
        assert_eq!(
            pick(&pilots, 75.0).0,
            Integrator::Adaptive { dt_scale: 1.0 }
        );
        assert_eq!(pick(&pilots, 100.0).0, Integrator::Exact);
        // None meets it: exact, the most accurate.
        assert_eq!(pick(&pilots, 200.0), (Integrator::Exact, 125.0));
        let choice = Choice {
            integrator: Integrator::Fixed { dt_scale: 1.0 },
            predicted_db: 70.0,
            pilots: pilots.to_vec(),
        };
        // Fell 5 dB short of 62: needs ≥ 75 dB, the adaptive pilot.
        assert_eq!(
            refine(&choice, 62.0, 57.0).0,
            Integrator::Adaptive { dt_scale: 1.0 }
        );
    }

    #[test]
    fn the_fit_finds_the_knob_that_just_meets_the_target() {
        // MSE ∝ k²: 20 dB per decade of the knob, 60 dB at k = 1; time ∝ 1/k.
        let pilots: Vec<Pilot> = [0.1f32, 0.3, 1.0, 3.0, 10.0]
            .iter()
            .map(|&k| {
                let x = (k as f64).log10();
                pilot(
                    Integrator::Adaptive { dt_scale: k },
                    60.0 - 20.0 * x,
                    0.1 / k as f64,
                )
            })
            .collect();
        let fit = fitted(&pilots, 50.0);
        assert_eq!(fit.len(), 1, "{fit:?}");
        // 50 dB at k = 10^0.5 = 3.16…, read back as 3.16.
        assert_eq!(fit[0].integrator, Integrator::Adaptive { dt_scale: 3.16 });
        assert!((fit[0].psnr_db - 50.0).abs() < 0.02, "{fit:?}");
        assert!((fit[0].seconds - 0.1 / 3.16).abs() < 1e-3, "{fit:?}");
        // The fitted knob is faster than the 3.0 pilot and meets the need: it is picked.
        let mut all = pilots.clone();
        all.extend(fit);
        assert_eq!(pick(&all, 50.0).0, Integrator::Adaptive { dt_scale: 3.16 });
        // An error that does not follow the knob fits no line: no prediction.
        let noisy: Vec<Pilot> = [(0.5f32, 72.0), (1.0, 71.0), (2.0, 73.0), (4.0, 74.0)]
            .iter()
            .map(|&(k, db)| pilot(Integrator::Fixed { dt_scale: k }, db, 0.05))
            .collect();
        assert!(fitted(&noisy, 60.0).is_empty());
    }

    #[test]
    fn bench_figures_prune_only_candidates_far_short_at_every_size() {
        let fixed = Integrator::Fixed { dt_scale: 1.0 };
        let figures = [
            BenchFigure {
                integrator: fixed,
                psnr_db: 45.0,
            },
            BenchFigure {
                integrator: fixed,
                psnr_db: 48.0,
            },
        ];
        assert!(hopeless(&figures, fixed, 60.0));
        assert!(!hopeless(&figures, fixed, 55.0));
        assert!(
            !hopeless(&figures, Integrator::Exact, 60.0),
            "no figure: a pilot"
        );
    }

    #[test]
    fn pilots_keep_the_aspect_and_small_images_their_size() {
        assert_eq!(pilot_size(512, 512), (96, 96));
        assert_eq!(pilot_size(1024, 512), (96, 48));
        assert_eq!(pilot_size(64, 40), (64, 40));
        assert!(candidates().contains(&Integrator::Exact));
    }
}
