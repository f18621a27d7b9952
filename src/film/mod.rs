//! Images: premultiplied RGBA and depth per pixel, row 0 at the top; their files (PNG,
//! OpenEXR, .npy) and the one tolerance helper every image comparison uses.
//!
//! RGB is premultiplied by alpha (the image composited over black), alpha is opacity
//! A = 1 − T. `depth` is the distance along the pixel's ray from the camera position
//! (orthographic: from the plane through the position) to the first point that counts
//! (at or beyond `near`; on the GPU with empty-space skipping, in the first tet whose τ
//! can be non-zero, src/gpu/skip.rs), +∞ where the ray meets nothing.
//!
//! Files carry metadata as (key, text) pairs — the tetcast version, camera, transfer
//! function and integrator (see [`render_metadata`]) — in PNG text chunks and EXR header
//! attributes, so an image can be reproduced.

mod compare;
mod exr;
mod npy;
mod png;
pub mod refine;
mod resample;

pub use compare::{
    assert_images_close, channel_diff, compare, compare_files, psnr_of_mse, test_output_dir,
    ImageDiff,
};
pub use exr::{read_exr, write_exr};
pub use npy::{read_npy, write_npy};
pub use png::{read_png, write_png, PngOptions};
pub use resample::upsample;

use crate::camera::Camera;
use std::path::Path;

/// Metadata key of the tetcast version that made an image.
pub const META_VERSION: &str = "tetcast.version";
/// Metadata key of the camera, as [`Camera::to_json`] writes it.
pub const META_CAMERA: &str = "tetcast.camera";
/// Metadata key of the transfer function, as JSON.
pub const META_TF: &str = "tetcast.tf";
/// Metadata key of the integrator (its name and settings).
pub const META_INTEGRATOR: &str = "tetcast.integrator";

/// A rendered image.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// Premultiplied RGBA, row-major from the top-left pixel.
    pub rgba: Vec<[f32; 4]>,
    pub depth: Vec<f32>,
}

impl Image {
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            rgba: vec![[0.0; 4]; n],
            depth: vec![f32::INFINITY; n],
        }
    }

    pub fn index(&self, i: u32, j: u32) -> usize {
        j as usize * self.width as usize + i as usize
    }

    /// Width × height.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Checks the buffers match the size (and the size is not empty), as files need.
    pub fn check_consistent(&self) -> Result<(), FilmError> {
        let n = self.pixel_count();
        if n == 0 || self.rgba.len() != n || self.depth.len() != n {
            return Err(FilmError::Inconsistent {
                width: self.width,
                height: self.height,
                rgba: self.rgba.len(),
                depth: self.depth.len(),
            });
        }
        Ok(())
    }
}

/// What went wrong reading, writing or comparing images.
#[derive(Debug, thiserror::Error)]
pub enum FilmError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// The file is not a valid (or supported) PNG, EXR or .npy.
    #[error("{path}: {message}")]
    Format { path: String, message: String },
    #[error("{path}: unknown image type (want .exr, .npy or .png)")]
    UnknownType { path: String },
    #[error("{path}: metadata key \"{key}\": {message}")]
    Metadata {
        path: String,
        key: String,
        message: String,
    },
    #[error("images differ in size: {}×{} and {}×{}", .a.0, .a.1, .b.0, .b.1)]
    SizeMismatch { a: (u32, u32), b: (u32, u32) },
    #[error(
        "image {width}×{height} is empty or has {rgba} colours and {depth} depths \
         (want width × height of each)"
    )]
    Inconsistent {
        width: u32,
        height: u32,
        rgba: usize,
        depth: usize,
    },
}

impl FilmError {
    fn io(path: &Path, source: std::io::Error) -> Self {
        FilmError::Io {
            path: path.display().to_string(),
            source,
        }
    }

    fn format(path: &Path, message: impl Into<String>) -> Self {
        FilmError::Format {
            path: path.display().to_string(),
            message: message.into(),
        }
    }
}

/// The metadata a rendered image carries: tetcast version, camera (JSON), transfer
/// function (JSON text as given) and integrator (free text, e.g. its name and settings).
pub fn render_metadata(camera: &Camera, tf_json: &str, integrator: &str) -> Vec<(String, String)> {
    vec![
        (
            META_VERSION.to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        (META_CAMERA.to_string(), camera.to_json().to_string()),
        (META_TF.to_string(), tf_json.to_string()),
        (META_INTEGRATOR.to_string(), integrator.to_string()),
    ]
}

/// Reads an image by extension: .exr (RGBA premultiplied, Z if present), .npy (float32
/// [H, W, 4] premultiplied) or .png (8/16-bit, its alpha taken as straight and converted
/// to premultiplied). Depth is +∞ where the file has none.
pub fn read_image(path: impl AsRef<Path>) -> Result<(Image, Vec<(String, String)>), FilmError> {
    let path = path.as_ref();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("exr") => read_exr(path),
        Some("npy") => Ok((read_npy(path)?, Vec::new())),
        Some("png") => read_png(path),
        _ => Err(FilmError::UnknownType {
            path: path.display().to_string(),
        }),
    }
}

/// Checks metadata is usable in both formats: keys of 1–79 printable Latin-1 characters
/// without leading, trailing or double spaces (PNG's keyword rule, stricter than EXR's),
/// values without NUL (which ends a PNG text).
fn check_metadata(path: &Path, metadata: &[(String, String)]) -> Result<(), FilmError> {
    for (key, value) in metadata {
        let bad = |message: &str| FilmError::Metadata {
            path: path.display().to_string(),
            key: key.clone(),
            message: message.to_string(),
        };
        let printable = |c: char| (' '..='~').contains(&c) || ('\u{a1}'..='\u{ff}').contains(&c);
        if key.is_empty() || key.chars().count() > 79 {
            return Err(bad("keys must have 1 to 79 characters"));
        }
        if !key.chars().all(printable) {
            return Err(bad("keys must be printable Latin-1"));
        }
        if value.contains('\0') {
            return Err(bad("values must not contain NUL"));
        }
        if key.starts_with(' ') || key.ends_with(' ') || key.contains("  ") {
            return Err(bad(
                "keys must not start or end with a space or have two in a row",
            ));
        }
    }
    Ok(())
}
