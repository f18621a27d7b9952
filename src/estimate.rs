//! How wrong is an image? An estimate of its MSE (and so its PSNR) against the exact f64
//! reference, from a stratified sample of its pixels traced again by the reference
//! (`render --estimate-error`).
//!
//! Conventions (those of [`crate::film::compare`], so that an estimate and a full
//! comparison speak of the same number): MSE over the four premultiplied RGBA channels,
//! peak 1; the reference's f64 values are rounded to f32 first, as a reference image
//! holds them; the reference traces with no early termination (the truth).
//!
//! The sample: pixels are drawn with probability proportional to 1/2 uniform + 1/2 the
//! image's local contrast (the largest channel difference to a 4-neighbour), because
//! errors gather at silhouettes and at sharp TF features: on the forebody the worst
//! 0.1 % of the pixels hold a fifth (exact) to a half (fixed Δt) of the squared error,
//! and a uniform 1 % sample misses most of them. Draws are systematic along that
//! distribution in pixel order (one per equal share of probability, jittered by a fixed
//! seed), so they are also spread over the image. The estimate is Hansen–Hurwitz: the
//! mean of error / (probability · pixels), unbiased for the image's MSE; the uniform
//! half keeps every pixel's probability at least half the uniform one.
//!
//! The interval: neighbouring draws are paired ("collapsed strata", Cochran 1977
//! §5A.12: one draw per stratum shows no variance of its own) and the pairs' differences
//! give the variance; the interval is ±3 standard errors on the log scale, since the
//! estimate of a heavy-tailed mean is skewed. The nominal 1.96 covered the true MSE in
//! only 87 % of 400 draws on the forebody; 3 covered it in 97–100 % of 400 draws on each
//! shared view's exact and fixed-Δt images (measured when this was written). It
//! estimates MSE, not the worst pixel: rare bad pixels can still escape (the stress
//! suite's job is to have none). A sample with no error at all gives no upper end in dB,
//! and its lower end is the rule of three: at 95 % at most 3/n of the pixels are wrong,
//! each by at most 1 per channel.

use crate::camera::Camera;
use crate::film::{channel_diff, psnr_of_mse, Image};
use crate::reference::Scene;
use rayon::prelude::*;

/// Settings of an estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateOptions {
    /// Share of the pixels traced again.
    pub fraction: f64,
    /// Seed of the draw.
    pub seed: u64,
}

impl Default for EstimateOptions {
    fn default() -> Self {
        Self {
            fraction: 0.01,
            seed: 0x7e7_ca57,
        }
    }
}

/// Standard errors on each side of the estimate, on the log scale (see the module header).
pub const INTERVAL_SE: f64 = 3.0;

/// The estimate of one image's error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorEstimate {
    /// The estimated MSE and its interval.
    pub mse: f64,
    pub mse_low: f64,
    pub mse_high: f64,
    /// PSNR of `mse` (+∞ when the sample shows no error).
    pub psnr_db: f64,
    /// PSNR of `mse_high`: the interval's lower end in dB.
    pub low_db: f64,
    /// PSNR of `mse_low`; `None` when the sample shows no error.
    pub high_db: Option<f64>,
    /// Pixels traced again (draws; a pixel of high contrast may be drawn twice).
    pub pixels: usize,
}

/// One draw: a pixel and the probability it had.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplePixel {
    pub i: u32,
    pub j: u32,
    pub probability: f64,
}

/// splitmix64: a fixed, portable sequence (no platform RNG), so that an estimate repeats.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A uniform number in [0, 1) from `z`.
fn unit(z: u64) -> f64 {
    (mix(z) >> 11) as f64 / (1u64 << 53) as f64
}

/// Each pixel's largest channel difference to its 4-neighbours (0 where all agree).
pub fn local_contrast(image: &Image) -> Vec<f64> {
    let (w, h) = (image.width as usize, image.height as usize);
    let at = |i: usize, j: usize| image.rgba[j * w + i];
    let mut contrast = vec![0.0; w * h];
    for j in 0..h {
        for i in 0..w {
            let p = at(i, j);
            let mut c = 0.0f64;
            let neighbours = [
                (i > 0).then(|| at(i - 1, j)),
                (i + 1 < w).then(|| at(i + 1, j)),
                (j > 0).then(|| at(i, j - 1)),
                (j + 1 < h).then(|| at(i, j + 1)),
            ];
            for q in neighbours.into_iter().flatten() {
                for k in 0..4 {
                    let d = channel_diff(p[k], q[k]);
                    c = c.max(if d.is_finite() { d } else { 1.0 });
                }
            }
            contrast[j * w + i] = c;
        }
    }
    contrast
}

/// The draws for `image` (see the module header): probabilities from its contrast,
/// systematic along them in pixel order.
pub fn sample_pixels(image: &Image, options: &EstimateOptions) -> Vec<SamplePixel> {
    let pixels = image.pixel_count();
    let contrast = local_contrast(image);
    let total: f64 = contrast.iter().sum();
    let probability = |k: usize| {
        if total > 0.0 {
            0.5 / pixels as f64 + 0.5 * contrast[k] / total
        } else {
            1.0 / pixels as f64
        }
    };
    let n = ((options.fraction * pixels as f64).round() as usize).clamp(1, pixels);
    let w = image.width as usize;
    let mut draws = Vec::with_capacity(n);
    let (mut k, mut below) = (0usize, 0.0f64);
    for d in 0..n {
        let u = (d as f64 + unit(options.seed ^ mix(d as u64))) / n as f64;
        // The pixel whose share of the cumulative probability holds u.
        while k + 1 < pixels && below + probability(k) <= u {
            below += probability(k);
            k += 1;
        }
        draws.push(SamplePixel {
            i: (k % w) as u32,
            j: (k / w) as u32,
            probability: probability(k),
        });
    }
    draws
}

/// The mean squared error of one pixel of `image` against the reference's value.
fn pixel_error(image: &Image, i: u32, j: u32, truth: [f32; 4]) -> f64 {
    let p = image.rgba[j as usize * image.width as usize + i as usize];
    (0..4)
        .map(|c| channel_diff(p[c], truth[c]).powi(2))
        .sum::<f64>()
        / 4.0
}

/// Estimates `image`'s error against `scene` seen by `camera` (the image's own camera).
///
/// # Panics
/// If the image has no pixels or its buffers disagree with its size.
pub fn estimate_error(
    scene: &Scene,
    camera: &Camera,
    image: &Image,
    options: &EstimateOptions,
) -> ErrorEstimate {
    assert!(
        image.pixel_count() > 0 && image.rgba.len() == image.pixel_count(),
        "an image with pixels"
    );
    let rays = camera.rays(image.width, image.height);
    let sample = sample_pixels(image, options);
    let errors: Vec<f64> = sample
        .par_iter()
        .map(|p| {
            let s = scene.trace(&rays.ray(p.i, p.j), None);
            let truth = [s.rgb.x, s.rgb.y, s.rgb.z, s.alpha].map(|v| v as f32);
            pixel_error(image, p.i, p.j, truth)
        })
        .collect();
    summarize(&sample, &errors, image.pixel_count())
}

/// The estimate and its interval from the sampled errors of an image of `pixels` pixels
/// (see the module header).
pub fn summarize(sample: &[SamplePixel], errors: &[f64], pixels: usize) -> ErrorEstimate {
    assert_eq!(sample.len(), errors.len(), "one error per draw");
    let n = sample.len();
    let y: Vec<f64> = sample
        .iter()
        .zip(errors)
        .map(|(p, e)| e / (p.probability * pixels as f64))
        .collect();
    let mse = y.iter().sum::<f64>() / n as f64;
    let pairs: f64 = y.chunks_exact(2).map(|p| (p[0] - p[1]).powi(2)).sum();
    let se = pairs.sqrt() / n as f64;
    let (mse_low, mse_high) = if mse == 0.0 {
        // The rule of three: no error seen in n draws.
        (0.0, (3.0 / n as f64).min(1.0))
    } else if mse.is_finite() {
        let spread = (INTERVAL_SE * se / mse).exp();
        (mse / spread, mse * spread)
    } else {
        (mse, mse)
    };
    ErrorEstimate {
        mse,
        mse_low,
        mse_high,
        psnr_db: psnr_of_mse(mse),
        low_db: psnr_of_mse(mse_high),
        high_db: (mse_low > 0.0).then(|| psnr_of_mse(mse_low)),
        pixels: n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image_with(width: u32, height: u32, value: impl Fn(u32, u32) -> f32) -> Image {
        let mut image = Image::new(width, height);
        for j in 0..height {
            for i in 0..width {
                let v = value(i, j);
                image.rgba[(j * width + i) as usize] = [v, v, v, v];
            }
        }
        image
    }

    #[test]
    fn draws_follow_the_contrast_and_repeat() {
        let options = EstimateOptions::default();
        // A disc: contrast only on its rim.
        let disc = image_with(200, 100, |i, j| {
            let (x, y) = (i as f32 - 100.0, j as f32 - 50.0);
            if x * x + y * y < 900.0 {
                0.8
            } else {
                0.0
            }
        });
        let sample = sample_pixels(&disc, &options);
        assert_eq!(sample.len(), 200);
        assert_eq!(sample, sample_pixels(&disc, &options));
        let contrast = local_contrast(&disc);
        let on_rim = sample
            .iter()
            .filter(|p| contrast[(p.j * 200 + p.i) as usize] > 0.0)
            .count();
        // The rim is under 2 % of the pixels and holds half the probability.
        let rim_pixels = contrast.iter().filter(|c| **c > 0.0).count();
        assert!(rim_pixels * 50 < contrast.len(), "{rim_pixels}");
        assert!((90..=110).contains(&on_rim), "{on_rim} draws on the rim");
        let total: f64 = (0..contrast.len())
            .map(|k| 0.5 / contrast.len() as f64 + 0.5 * contrast[k] / contrast.iter().sum::<f64>())
            .sum();
        assert!((total - 1.0).abs() < 1e-9);
        // A flat image is drawn uniformly, in order.
        let flat = sample_pixels(&image_with(100, 100, |_, _| 0.5), &options);
        assert!(flat.iter().all(|p| (p.probability - 1e-4).abs() < 1e-15));
        assert!(flat.windows(2).all(|w| (w[0].j, w[0].i) < (w[1].j, w[1].i)));
    }

    #[test]
    fn a_uniform_error_is_estimated_exactly_and_no_error_gives_the_rule_of_three() {
        // Uniform probabilities (a flat image) and the same error everywhere: the
        // estimate is that error, and the pairs show no spread.
        let flat = image_with(100, 100, |_, _| 0.25);
        let sample = sample_pixels(&flat, &EstimateOptions::default());
        let e = summarize(&sample, &vec![1e-8; sample.len()], 10_000);
        assert!(
            (e.mse - 1e-8).abs() < 1e-20 && (e.psnr_db - 80.0).abs() < 1e-9,
            "{e:?}"
        );
        assert!((e.mse_high / e.mse_low - 1.0).abs() < 1e-12, "{e:?}");
        let zero = summarize(&sample, &vec![0.0; sample.len()], 10_000);
        assert_eq!(zero.psnr_db, f64::INFINITY);
        assert_eq!(zero.high_db, None);
        assert!((zero.low_db - psnr_of_mse(0.03)).abs() < 1e-9, "{zero:?}");
    }

    #[test]
    fn the_interval_covers_a_known_mse_of_rare_errors_at_edges() {
        // Errors on a tenth of the rim of a disc (where the contrast is) and, ten times
        // smaller, on a hundredth of the rest.
        let (w, h) = (300, 300);
        let disc = image_with(w, h, |i, j| {
            let (x, y) = (i as f32 - 150.0, j as f32 - 150.0);
            if x * x + y * y < 8000.0 {
                0.6
            } else {
                0.1
            }
        });
        let contrast = local_contrast(&disc);
        let truth: Vec<f64> = (0..(w * h) as usize)
            .map(|k| {
                let r = mix(k as u64 ^ 0x5eed);
                match (contrast[k] > 0.0, r % 100) {
                    (true, 0..=9) => 1e-6,
                    (false, 0) => 1e-7,
                    _ => 0.0,
                }
            })
            .collect();
        let true_mse = truth.iter().sum::<f64>() / truth.len() as f64;
        let mut covered = 0;
        for seed in 0..100 {
            let options = EstimateOptions {
                seed,
                ..EstimateOptions::default()
            };
            let sample = sample_pixels(&disc, &options);
            let errors: Vec<f64> = sample
                .iter()
                .map(|p| truth[(p.j * w + p.i) as usize])
                .collect();
            let e = summarize(&sample, &errors, (w * h) as usize);
            assert!(e.mse_low <= e.mse && e.mse <= e.mse_high, "{e:?}");
            covered += usize::from(e.mse_low <= true_mse && true_mse <= e.mse_high);
        }
        assert!(covered >= 95, "covered {covered} of 100");
    }
}
