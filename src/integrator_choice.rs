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
//! the pixels for all of them). The choice is the fastest candidate whose pilot PSNR is
//! at least the target plus [`MARGIN_DB`]; `exact` (123–131 dB on the shared views) is
//! the fallback when none is.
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
    let (integrator, predicted_db) = pick(&pilots, target_db + MARGIN_DB);
    Ok(Choice {
        integrator,
        predicted_db,
        pilots,
    })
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
