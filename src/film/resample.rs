//! Images cast at fewer rays than pixels (`render --image-sample-distance K`, VTK's
//! `ImageSampleDistance`): one ray per K × K block of pixels, then bilinear
//! interpolation between the rays to every pixel.
//!
//! Convention: the low-resolution image's pixel (m, n) is the ray through the centre of
//! the K × K block it stands for, so in the full image's pixel coordinates (centres at
//! i + ½) it sits at K·m + K/2. Pixel i of the full image therefore reads the
//! low-resolution image at x = (i + ½)/K − ½, clamped to its first and last pixel at the
//! borders. Colour is interpolated premultiplied (interpolating straight colour would
//! bleed the colour of transparent pixels); depth is the nearest ray's, since a depth of
//! "nothing" (f32::MAX) does not mix.

use super::Image;

/// `image` (one ray per K × K pixels) interpolated to `factor` times its size.
pub fn upsample(image: &Image, factor: u32) -> Image {
    let k = factor.max(1);
    let (w, h) = (image.width, image.height);
    let mut out = Image::new(w * k, h * k);
    if w == 0 || h == 0 || k == 1 {
        return image.clone();
    }
    // The low-resolution pixels and weights of full-resolution index i along one axis.
    let axis = |i: u32, n: u32| {
        let x = ((i as f32 + 0.5) / k as f32 - 0.5).clamp(0.0, (n - 1) as f32);
        let x0 = (x.floor() as u32).min(n - 1);
        let x1 = (x0 + 1).min(n - 1);
        (x0 as usize, x1 as usize, x - x0 as f32)
    };
    let columns: Vec<_> = (0..w * k).map(|i| axis(i, w)).collect();
    let stride = w as usize;
    for j in 0..h * k {
        let (y0, y1, wy) = axis(j, h);
        let nearest_row = if wy < 0.5 { y0 } else { y1 };
        for (i, &(x0, x1, wx)) in columns.iter().enumerate() {
            let at = |y: usize, x: usize| image.rgba[y * stride + x];
            let lerp =
                |a: [f32; 4], b: [f32; 4], t: f32| [0, 1, 2, 3].map(|c| a[c] + t * (b[c] - a[c]));
            let top = lerp(at(y0, x0), at(y0, x1), wx);
            let bottom = lerp(at(y1, x0), at(y1, x1), wx);
            let p = j as usize * (w * k) as usize + i;
            out.rgba[p] = lerp(top, bottom, wy);
            let nearest_col = if wx < 0.5 { x0 } else { x1 };
            out.depth[p] = image.depth[nearest_row * stride + nearest_col];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_ramp_is_kept_inside_and_held_at_the_borders() {
        // A horizontal ramp v = m over 4 low-resolution pixels, times 2.
        let mut low = Image::new(4, 1);
        for m in 0..4 {
            low.rgba[m] = [m as f32, 0.0, 0.0, 1.0];
            low.depth[m] = m as f32;
        }
        let up = upsample(&low, 2);
        assert_eq!((up.width, up.height), (8, 2));
        let red: Vec<f32> = up.rgba[..8].iter().map(|p| p[0]).collect();
        // Pixel i reads x = (i + ½)/2 − ½: −¼ (clamped to 0), ¼, ¾, …, 3¼ (clamped to 3).
        assert_eq!(red, [0.0, 0.25, 0.75, 1.25, 1.75, 2.25, 2.75, 3.0]);
        assert_eq!(&up.depth[..8], &[0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0]);
        assert_eq!(up.rgba[8..], up.rgba[..8]);
        assert_eq!(upsample(&low, 1), low);
    }
}
