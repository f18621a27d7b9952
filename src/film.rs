//! Images: premultiplied RGBA and depth per pixel, row 0 at the top.
//!
//! RGB is premultiplied by alpha (the image composited over black), alpha is opacity
//! A = 1 − T. `depth` is the distance along the pixel's ray from the camera position
//! (orthographic: from the plane through the position) to the first point that counts
//! (at or beyond `near`), +∞ where the ray meets nothing.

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
}
