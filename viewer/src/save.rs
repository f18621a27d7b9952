//! Saving what the viewer shows so that `tetcast render` reproduces it: the image (PNG
//! over black, or EXR) with the CLI's metadata, from a frame rendered again with its
//! image read back; the camera and TF JSON are saved from their panels.

use crate::worker::FrameRequest;
use std::path::Path;
use tetcast::film::{render_metadata, write_exr, write_png, FilmError, Image, PngOptions};

/// Writes `image` (rendered for `request`) by `path`'s extension, .png or .exr.
pub fn write_image(path: &Path, image: &Image, request: &FrameRequest) -> Result<(), FilmError> {
    let integrator = request.options.integrator.description();
    let tf = serde_json::json!({
        "source": "tetcast-viewer",
        "transfer_function": request.tf.to_json(),
    });
    let metadata = render_metadata(&request.camera, &tf.to_string(), &integrator);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_lowercase);
    match ext.as_deref() {
        Some("exr") => write_exr(path, image, &metadata),
        _ => write_png(path, image, &PngOptions::default(), &metadata),
    }
}
