//! Camera sequences of `render --frames` (the balancing issue's study): `orbit:N`, the
//! paper's orbit ([`super::orbit_frames`]), then `zoom:N`, the eye moved toward a point
//! inside the mesh in N equal steps, the view direction kept, the last frame at that
//! point (so the last frames take the eye-inside path).

use super::{orbit_frames, Camera};
use glam::DVec3;

/// One leg of a sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Leg {
    Orbit(usize),
    Zoom(usize),
}

/// The legs of a sequence, as `--frames` gives them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Legs(pub Vec<Leg>);

impl std::str::FromStr for Legs {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        parse_frames(text).map(Legs)
    }
}

/// Parses "orbit:10,zoom:10" (legs in order, each at least one frame).
pub fn parse_frames(text: &str) -> Result<Vec<Leg>, String> {
    let legs = text
        .split(',')
        .map(|leg| {
            let (kind, count) = leg.trim().split_once(':').ok_or_else(|| {
                format!("--frames wants legs like orbit:10,zoom:10, got \"{leg}\"")
            })?;
            let n = count
                .trim()
                .parse::<usize>()
                .ok()
                .filter(|&n| n >= 1)
                .ok_or_else(|| format!("--frames {leg}: the count must be a whole number ≥ 1"))?;
            match kind.trim() {
                "orbit" => Ok(Leg::Orbit(n)),
                "zoom" => Ok(Leg::Zoom(n)),
                other => Err(format!("--frames: unknown leg \"{other}\" (orbit or zoom)")),
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(legs)
}

/// Smallest share of the near plane's distance a zoom keeps (the last frame's).
const NEAR_FLOOR: f64 = 1e-3;

/// `frames` cameras from `camera` toward `target`: frame k (1 ≤ k ≤ frames) has the eye
/// k/frames of the way there and the focal point moved by the same offset. The near
/// plane comes closer with the eye's remaining way (down to [`NEAR_FLOOR`] of it), so
/// that what lies between the eye and the target is not clipped away.
pub fn zoom_frames(camera: &Camera, target: DVec3, frames: usize) -> Vec<Camera> {
    (1..=frames)
        .map(|k| {
            let done = k as f64 / frames as f64;
            let offset = (target - camera.position) * done;
            let (near, far) = camera.clipping_range;
            Camera {
                position: camera.position + offset,
                focal_point: camera.focal_point + offset,
                clipping_range: (near * (1.0 - done).max(NEAR_FLOOR), far),
                ..camera.clone()
            }
        })
        .collect()
}

/// The cameras of `legs` from `camera`; each leg starts where the last one ended, and a
/// zoom ends at `inside` (a point in the mesh).
pub fn sequence(camera: &Camera, legs: &[Leg], inside: DVec3) -> Vec<Camera> {
    let mut cameras: Vec<Camera> = Vec::new();
    for leg in legs {
        let from = cameras.last().cloned().unwrap_or_else(|| camera.clone());
        match *leg {
            Leg::Orbit(n) => {
                // The first orbit frame is the leg's start itself, unless a leg came before.
                let skip = usize::from(!cameras.is_empty());
                cameras.extend(orbit_frames(&from, n + skip).into_iter().skip(skip));
            }
            Leg::Zoom(n) => cameras.extend(zoom_frames(&from, inside, n)),
        }
    }
    cameras
}

/// A point inside the mesh near `point`: the centroid of the tet whose centroid is
/// nearest (a zoom ends there, inside a tet).
pub fn inside_near(mesh: &crate::mesh::TetMesh, point: DVec3) -> DVec3 {
    mesh.tets
        .iter()
        .map(|t| t.iter().map(|&v| mesh.points[v as usize]).sum::<DVec3>() / 4.0)
        .min_by(|a, b| {
            a.distance_squared(point)
                .total_cmp(&b.distance_squared(point))
        })
        .unwrap_or(point)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_parse_in_order_and_refuse_bad_legs() {
        assert_eq!(
            parse_frames("orbit:10,zoom:3"),
            Ok(vec![Leg::Orbit(10), Leg::Zoom(3)])
        );
        for bad in ["orbit", "orbit:0", "spin:3", "zoom:x"] {
            assert!(parse_frames(bad).unwrap_err().contains("--frames"), "{bad}");
        }
    }

    #[test]
    fn a_zoom_keeps_the_direction_and_ends_at_the_target() {
        let camera = Camera {
            clipping_range: (2.0, 20.0),
            ..Camera::new(DVec3::new(0.0, 0.0, 10.0), DVec3::ZERO, DVec3::Y)
        };
        let target = DVec3::new(0.5, 0.0, 1.0);
        let frames = zoom_frames(&camera, target, 4);
        assert_eq!(frames.len(), 4);
        assert!((frames[3].position - target).length() < 1e-12);
        for c in &frames {
            let d = (c.focal_point - c.position).normalize();
            assert!((d - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
        }
        // The near plane follows the eye in, the far plane stays.
        let (near, far) = camera.clipping_range;
        assert!((frames[1].clipping_range.0 - near * 0.5).abs() < 1e-12);
        assert!((frames[3].clipping_range.0 - near * NEAR_FLOOR).abs() < 1e-15);
        assert_eq!(frames[3].clipping_range.1, far);
        let all = sequence(&camera, &[Leg::Orbit(3), Leg::Zoom(2)], target);
        assert_eq!(all.len(), 5);
        assert_eq!(all[0].position, camera.position);
        assert!((all[4].position - target).length() < 1e-12);
        // The zoom starts from the orbit's last frame.
        assert!(
            (all[3].position - (all[2].position + (target - all[2].position) * 0.5)).length()
                < 1e-12
        );
    }
}
