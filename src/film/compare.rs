//! The one tolerance helper for every image comparison in the project (tests and
//! `tetcast compare`): PSNR over premultiplied RGBA, all pixels, peak 1, with RMSE and
//! the largest absolute error; failed test assertions leave images to look at.

use super::{read_image, write_png, FilmError, Image, PngOptions};
use serde_json::{json, Value};
use std::fmt;
use std::path::{Path, PathBuf};

/// How far apart two images are, over all four premultiplied RGBA channels of all pixels.
/// Depth is not compared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageDiff {
    /// 10 · log10(1 / MSE), peak 1; +∞ when the images are identical, −∞ when a value
    /// is NaN or infinite in one image and not the same in the other.
    pub psnr_db: f64,
    /// √MSE.
    pub rmse: f64,
    /// The largest |a − b| over all channels (+∞ for NaN or infinite differences).
    pub max_abs: f64,
    /// The (column, row from the top) of the pixel where `max_abs` occurs (first one).
    pub worst_pixel: (u32, u32),
    /// The number of pixels compared.
    pub pixels: usize,
}

impl ImageDiff {
    /// Whether the difference is within both tolerances: PSNR ≥ `min_psnr_db` and the
    /// largest absolute error ≤ `max_abs`.
    pub fn within(&self, min_psnr_db: f64, max_abs: f64) -> bool {
        self.psnr_db >= min_psnr_db && self.max_abs <= max_abs
    }

    /// The figures as JSON, for `tetcast compare --json`. JSON has no ∞: identical
    /// images give `"psnr_db": null` and `"identical": true`; non-finite differences
    /// give null for `psnr_db`, `rmse` and `max_abs` with `"identical": false`.
    pub fn to_json(&self) -> Value {
        let finite = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
        json!({
            "psnr_db": finite(self.psnr_db),
            "rmse": finite(self.rmse),
            "max_abs": finite(self.max_abs),
            "worst_pixel": [self.worst_pixel.0, self.worst_pixel.1],
            "pixels": self.pixels,
            "identical": self.max_abs == 0.0,
        })
    }
}

impl fmt::Display for ImageDiff {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "PSNR {:.2} dB, RMSE {:.3e}, max |Δ| {:.3e} at pixel ({}, {}), {} pixels",
            self.psnr_db,
            self.rmse,
            self.max_abs,
            self.worst_pixel.0,
            self.worst_pixel.1,
            self.pixels
        )
    }
}

/// |a − b| of one channel in f64: equal values (infinities included) differ by 0, NaN
/// and unequal infinities by +∞, so that they fail every tolerance.
pub fn channel_diff(a: f32, b: f32) -> f64 {
    if a == b {
        0.0
    } else {
        let d = (f64::from(a) - f64::from(b)).abs();
        if d.is_nan() {
            f64::INFINITY
        } else {
            d
        }
    }
}

/// 10 · log10(1 / MSE), peak 1: +∞ for 0, −∞ for a non-finite MSE.
pub fn psnr_of_mse(mse: f64) -> f64 {
    if mse == 0.0 {
        f64::INFINITY
    } else if mse.is_finite() {
        10.0 * (1.0 / mse).log10()
    } else {
        f64::NEG_INFINITY
    }
}

/// Compares the premultiplied RGBA of two images of the same size.
pub fn compare(a: &Image, b: &Image) -> Result<ImageDiff, FilmError> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(FilmError::SizeMismatch {
            a: (a.width, a.height),
            b: (b.width, b.height),
        });
    }
    for image in [a, b] {
        if image.rgba.len() != image.pixel_count() {
            return Err(FilmError::Inconsistent {
                width: image.width,
                height: image.height,
                rgba: image.rgba.len(),
                depth: image.depth.len(),
            });
        }
    }
    let (mut sum_sq, mut max_abs, mut worst) = (0.0f64, 0.0f64, 0usize);
    for (k, (pa, pb)) in a.rgba.iter().zip(&b.rgba).enumerate() {
        for c in 0..4 {
            let d = channel_diff(pa[c], pb[c]);
            sum_sq += d * d;
            if d > max_abs {
                max_abs = d;
                worst = k;
            }
        }
    }
    let pixels = a.pixel_count();
    let mse = if pixels == 0 {
        0.0
    } else {
        sum_sq / (4 * pixels) as f64
    };
    let psnr_db = psnr_of_mse(mse);
    let width = a.width.max(1) as usize;
    Ok(ImageDiff {
        psnr_db,
        rmse: mse.sqrt(),
        max_abs,
        worst_pixel: ((worst % width) as u32, (worst / width) as u32),
        pixels,
    })
}

/// Reads two images (.exr, .npy or .png, see [`read_image`]) and compares them.
pub fn compare_files(a: impl AsRef<Path>, b: impl AsRef<Path>) -> Result<ImageDiff, FilmError> {
    let (image_a, _) = read_image(a)?;
    let (image_b, _) = read_image(b)?;
    compare(&image_a, &image_b)
}

/// Where failed image assertions leave their images: `$TETCAST_TEST_OUTPUT` if set,
/// else `test-output/` at the repository root (ignored by git).
pub fn test_output_dir() -> PathBuf {
    match std::env::var_os("TETCAST_TEST_OUTPUT") {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => Path::new(env!("CARGO_MANIFEST_DIR")).join("test-output"),
    }
}

/// Panics unless `actual` is within `min_psnr_db` (PSNR, dB) and `max_abs` (largest
/// absolute channel error) of `expected`. On failure it first writes NAME-actual.png,
/// NAME-expected.png (both over black) and NAME-diff.png (|difference| scaled so the
/// largest is white) to [`test_output_dir`], and names them in the panic message.
#[track_caller]
pub fn assert_images_close(
    name: &str,
    actual: &Image,
    expected: &Image,
    min_psnr_db: f64,
    max_abs: f64,
) {
    let diff = compare(actual, expected);
    if let Ok(d) = &diff {
        if d.within(min_psnr_db, max_abs) {
            return;
        }
    }
    let written = write_failure_images(name, actual, expected);
    let figures = match &diff {
        Ok(d) => format!("{d} (want PSNR ≥ {min_psnr_db} dB and max |Δ| ≤ {max_abs:e})"),
        Err(e) => e.to_string(),
    };
    let files = match written {
        Ok(paths) => paths
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        Err(e) => format!("(could not write the images: {e})"),
    };
    panic!("images \"{name}\" differ: {figures}; see {files}");
}

/// Writes the actual, expected and (same size only) diff images of a failed assertion.
fn write_failure_images(
    name: &str,
    actual: &Image,
    expected: &Image,
) -> Result<Vec<PathBuf>, FilmError> {
    let dir = test_output_dir();
    std::fs::create_dir_all(&dir).map_err(|e| FilmError::io(&dir, e))?;
    let stem: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let options = PngOptions::default();
    let mut paths = Vec::new();
    for (suffix, image) in [("actual", actual), ("expected", expected)] {
        let path = dir.join(format!("{stem}-{suffix}.png"));
        write_png(&path, image, &options, &[])?;
        paths.push(path);
    }
    if let Some(diff_image) = diff_image(actual, expected) {
        let path = dir.join(format!("{stem}-diff.png"));
        write_png(&path, &diff_image, &options, &[])?;
        paths.push(path);
    }
    Ok(paths)
}

/// |actual − expected| per pixel as an opaque image, scaled so the largest finite
/// difference is 1: RGB show their channel's difference, raised to alpha's where that is
/// larger (so coverage changes show as grey); non-finite differences show as white.
fn diff_image(actual: &Image, expected: &Image) -> Option<Image> {
    if (actual.width, actual.height) != (expected.width, expected.height)
        || actual.rgba.len() != expected.rgba.len()
    {
        return None;
    }
    let diffs: Vec<[f64; 4]> = actual
        .rgba
        .iter()
        .zip(&expected.rgba)
        .map(|(a, e)| std::array::from_fn(|c| channel_diff(a[c], e[c])))
        .collect();
    let peak = diffs
        .iter()
        .flatten()
        .copied()
        .filter(|d| d.is_finite())
        .fold(0.0f64, f64::max);
    let scale = |d: f64| -> f32 {
        if !d.is_finite() {
            1.0
        } else if peak > 0.0 {
            (d / peak) as f32
        } else {
            0.0
        }
    };
    let mut image = Image::new(actual.width, actual.height);
    for (out, d) in image.rgba.iter_mut().zip(&diffs) {
        let a = d[3];
        *out = [
            scale(d[0].max(a)),
            scale(d[1].max(a)),
            scale(d[2].max(a)),
            1.0,
        ];
    }
    Some(image)
}
