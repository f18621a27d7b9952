//! Mouse and key control of the library's VTK-style camera: trackball orbit about the
//! focal point, pan, zoom (dolly, or the parallel scale), flying along the view, reset
//! and the axis presets. The camera stays a `tetcast::camera::Camera`, so what the viewer
//! saves is what `tetcast render --camera` reads.

use glam::{DQuat, DVec3};
use tetcast::camera::{Camera, DEFAULT_ORBIT, ORBIT_MARGIN};

/// Degrees of orbit per pixel dragged.
const ORBIT_DEG_PER_PIXEL: f64 = 0.4;
/// Zoom factor per scroll pixel (a notch is about 50 pixels).
const ZOOM_PER_PIXEL: f64 = 1.002;
/// Fraction of the focal distance a fly key moves per press.
const FLY_STEP: f64 = 0.05;

/// The axis-aligned views: (label, azimuth, elevation) as `--orbit` takes them.
pub const AXIS_PRESETS: [(&str, f64, f64); 6] = [
    ("+X", 0.0, 0.0),
    ("−X", 180.0, 0.0),
    ("+Y", 90.0, 0.0),
    ("−Y", 270.0, 0.0),
    ("+Z", 0.0, 90.0),
    ("−Z", 0.0, -90.0),
];

/// The camera framing the box `lo`..`hi` from (`azimuth`, `elevation`), as `--orbit`
/// does; orthographic when `parallel`, its scale fitting the same bounding sphere.
pub fn framed(lo: DVec3, hi: DVec3, azimuth: f64, elevation: f64, parallel: bool) -> Camera {
    let mut camera = Camera::orbit(lo, hi, azimuth, elevation);
    camera.parallel = parallel;
    camera.parallel_scale = ORBIT_MARGIN * radius_of(lo, hi);
    camera
}

/// The default view of a box (the CLI's `--orbit 30,20`).
pub fn reset(lo: DVec3, hi: DVec3, parallel: bool) -> Camera {
    framed(lo, hi, DEFAULT_ORBIT.0, DEFAULT_ORBIT.1, parallel)
}

fn radius_of(lo: DVec3, hi: DVec3) -> f64 {
    let r = 0.5 * (hi - lo).length();
    if r.is_finite() && r > 0.0 {
        r
    } else {
        1.0
    }
}

/// Trackball: a drag of (`dx`, `dy`) pixels turns the eye about the focal point, around
/// the view's up for `dx` and its right for `dy`; up turns with it.
pub fn orbit(camera: &mut Camera, dx: f64, dy: f64) {
    let b = camera.basis();
    let turn = DQuat::from_axis_angle(b.up, (-dx * ORBIT_DEG_PER_PIXEL).to_radians())
        * DQuat::from_axis_angle(b.right, (-dy * ORBIT_DEG_PER_PIXEL).to_radians());
    camera.position = camera.focal_point + turn * (camera.position - camera.focal_point);
    camera.up = (turn * b.up).normalize();
}

/// World units per pixel at the focal point for an image `height` pixels tall.
fn world_per_pixel(camera: &Camera, height: f64) -> f64 {
    let half = if camera.parallel {
        camera.parallel_scale
    } else {
        (camera.focal_point - camera.position).length()
            * (camera.view_angle.to_radians() * 0.5).tan()
    };
    2.0 * half / height.max(1.0)
}

/// Pan: the point under the mouse follows it (at the focal distance).
pub fn pan(camera: &mut Camera, dx: f64, dy: f64, height: f64) {
    let b = camera.basis();
    let shift = (b.right * -dx + b.up * dy) * world_per_pixel(camera, height);
    camera.position += shift;
    camera.focal_point += shift;
}

/// Zoom by `factor` (> 1 closer): perspective dollies towards the focal point,
/// orthographic shrinks the parallel scale.
pub fn zoom(camera: &mut Camera, factor: f64) {
    if !(factor.is_finite() && factor > 0.0) {
        return;
    }
    if camera.parallel {
        camera.parallel_scale /= factor;
    } else {
        let offset = camera.position - camera.focal_point;
        camera.position = camera.focal_point + offset / factor;
    }
}

/// The zoom factor of a scroll of `pixels` (positive: up, closer).
pub fn zoom_of_scroll(pixels: f64) -> f64 {
    ZOOM_PER_PIXEL.powf(pixels)
}

/// Flies `steps` steps along the view (negative: back), eye and focal point together,
/// so the eye can enter the mesh.
pub fn fly(camera: &mut Camera, steps: f64) {
    let offset = camera.focal_point - camera.position;
    let shift = offset * (FLY_STEP * steps);
    camera.position += shift;
    camera.focal_point += shift;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: DVec3, b: DVec3) -> bool {
        (a - b).length() < 1e-9
    }

    #[test]
    fn orbit_keeps_the_distance_and_a_full_turn_comes_back() {
        let mut c = reset(DVec3::ZERO, DVec3::ONE, false);
        let start = c.clone();
        let d0 = (c.position - c.focal_point).length();
        orbit(&mut c, 360.0 / ORBIT_DEG_PER_PIXEL, 0.0);
        assert!(((c.position - c.focal_point).length() - d0).abs() < 1e-9);
        assert!(close(c.position, start.position));
    }

    #[test]
    fn pan_moves_eye_and_focus_together_and_zoom_toward_the_focus() {
        let mut c = reset(DVec3::ZERO, DVec3::ONE, false);
        let view = c.focal_point - c.position;
        pan(&mut c, 10.0, -5.0, 400.0);
        assert!(close(c.focal_point - c.position, view));
        let d = view.length();
        zoom(&mut c, 2.0);
        assert!(((c.focal_point - c.position).length() - d / 2.0).abs() < 1e-9);
        let mut o = reset(DVec3::ZERO, DVec3::ONE, true);
        let s = o.parallel_scale;
        zoom(&mut o, 2.0);
        assert!((o.parallel_scale - s / 2.0).abs() < 1e-12);
    }

    #[test]
    fn axis_presets_look_along_the_axes() {
        for (label, az, el) in AXIS_PRESETS {
            let c = framed(DVec3::ZERO, DVec3::ONE, az, el, false);
            let f = c.basis().forward;
            let axis_aligned = [f.x, f.y, f.z]
                .iter()
                .filter(|v| v.abs() > 1.0 - 1e-9)
                .count();
            assert_eq!(axis_aligned, 1, "{label}: {f}");
        }
    }
}
