//! Camera tests: ray geometry against the conventions in src/camera, orbit framing,
//! camera JSON (errors naming file and key, warnings, round trip) and the shared cameras.

use glam::DVec3;
use std::path::PathBuf;
use tetcast::camera::{parse_orbit, Camera, CameraError, DEFAULT_ORBIT};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

fn assert_vec_close(a: DVec3, b: DVec3, tol: f64) {
    assert!((a - b).length() <= tol, "{a} vs {b}");
}

/// A perspective camera looking from an oblique position, so no axis hides a sign bug.
fn oblique(parallel: bool) -> Camera {
    Camera {
        parallel,
        parallel_scale: 2.5,
        view_angle: 40.0,
        clipping_range: (1.5, 20.0),
        ..Camera::new(
            DVec3::new(4.0, -3.0, 2.0),
            DVec3::new(0.5, 0.25, -0.5),
            DVec3::new(0.1, 0.0, 1.0),
        )
    }
}

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(name)
}

fn fixture(name: &str) -> PathBuf {
    data("tests/data/camera").join(name)
}

#[test]
fn centre_pixel_of_odd_image_looks_forward() {
    for parallel in [false, true] {
        let cam = oblique(parallel);
        let b = cam.basis();
        let ray = cam.ray(3, 2, 7, 5);
        assert_vec_close(ray.dir, b.forward, 1e-12);
        assert_vec_close(ray.origin, cam.position, 1e-12);
    }
}

#[test]
fn basis_is_orthonormal_with_up_reorthogonalised() {
    let cam = oblique(false);
    let b = cam.basis();
    for v in [b.forward, b.right, b.up] {
        assert!(close(v.length(), 1.0, 1e-12));
    }
    assert!(b.forward.dot(b.right).abs() < 1e-12);
    assert!(b.forward.dot(b.up).abs() < 1e-12);
    assert!(b.right.dot(b.up).abs() < 1e-12);
    // The re-orthogonalised up stays on the side of the given one.
    assert!(b.up.dot(cam.up) > 0.0);
    assert_vec_close(
        b.forward,
        (cam.focal_point - cam.position).normalize(),
        1e-12,
    );
}

#[test]
fn perspective_corner_rays_follow_the_field_of_view() {
    let cam = oblique(false);
    let b = cam.basis();
    let (w, h) = (8u32, 6u32);
    let aspect = w as f64 / h as f64;
    let tan_half = (cam.view_angle.to_radians() / 2.0).tan();
    // The centre of pixel (0, 0) is half a pixel in from the top-left corner.
    let x = -1.0 + 1.0 / w as f64;
    let y = 1.0 - 1.0 / h as f64;
    let ray = cam.ray(0, 0, w, h);
    let along = ray.dir.dot(b.forward);
    assert!(close(
        ray.dir.dot(b.right) / along,
        x * tan_half * aspect,
        1e-12
    ));
    assert!(close(ray.dir.dot(b.up) / along, y * tan_half, 1e-12));
    // The opposite corner mirrors it.
    let ray = cam.ray(w - 1, h - 1, w, h);
    let along = ray.dir.dot(b.forward);
    assert!(close(
        ray.dir.dot(b.right) / along,
        -x * tan_half * aspect,
        1e-12
    ));
    assert!(close(ray.dir.dot(b.up) / along, -y * tan_half, 1e-12));
}

#[test]
fn row_zero_is_at_the_top() {
    for parallel in [false, true] {
        let cam = oblique(parallel);
        let b = cam.basis();
        let ray = cam.ray(0, 0, 4, 4);
        let probe = if parallel {
            ray.origin - cam.position
        } else {
            ray.dir
        };
        assert!(probe.dot(b.up) > 0.0, "pixel (0, 0) must be at the top");
        assert!(probe.dot(b.right) < 0.0, "pixel (0, 0) must be at the left");
    }
}

#[test]
fn perspective_clipping_planes_are_perpendicular_to_the_view() {
    let cam = oblique(false);
    let b = cam.basis();
    let (near, far) = cam.clipping_range;
    for (i, j) in [(0, 0), (9, 0), (4, 3), (9, 6)] {
        let ray = cam.ray(i, j, 10, 7);
        let cos = ray.dir.dot(b.forward);
        assert!(close(ray.t_near, near / cos, 1e-12));
        assert!(close(ray.t_far, far / cos, 1e-12));
        // The end points lie on the planes.
        assert!(close(
            (ray.at(ray.t_near) - cam.position).dot(b.forward),
            near,
            1e-12
        ));
        assert!(close(
            (ray.at(ray.t_far) - cam.position).dot(b.forward),
            far,
            1e-12
        ));
    }
    let open = Camera {
        clipping_range: (0.0, f64::INFINITY),
        ..cam
    };
    let ray = open.ray(0, 0, 10, 7);
    assert_eq!((ray.t_near, ray.t_far), (0.0, f64::INFINITY));
}

#[test]
fn orthographic_rays_start_on_the_plane_through_position() {
    let cam = oblique(true);
    let b = cam.basis();
    let (w, h) = (9u32, 4u32);
    let aspect = w as f64 / h as f64;
    for (i, j) in [(0, 0), (8, 3), (4, 1)] {
        let ray = cam.ray(i, j, w, h);
        assert_vec_close(ray.dir, b.forward, 1e-12);
        assert!((ray.origin - cam.position).dot(b.forward).abs() < 1e-12);
        assert_eq!((ray.t_near, ray.t_far), cam.clipping_range);
    }
    // Pixel centres span the view less one pixel: width 2·scale·aspect, height 2·scale.
    let left = cam.ray(0, 0, w, h).origin;
    let right = cam.ray(w - 1, 0, w, h).origin;
    let bottom = cam.ray(0, h - 1, w, h).origin;
    let width = 2.0 * cam.parallel_scale * aspect;
    let height = 2.0 * cam.parallel_scale;
    assert!(close(
        (right - left).dot(b.right),
        width * (w - 1) as f64 / w as f64,
        1e-12
    ));
    assert!(close(
        (left - bottom).dot(b.up),
        height * (h - 1) as f64 / h as f64,
        1e-12
    ));
}

#[test]
fn pixel_rays_match_camera_ray() {
    let cam = oblique(false);
    let rays = cam.rays(5, 3);
    for j in 0..3 {
        for i in 0..5 {
            assert_eq!(rays.ray(i, j), cam.ray(i, j, 5, 3));
        }
    }
}

#[test]
fn orbit_frames_the_bounding_sphere() {
    let (lo, hi) = (DVec3::new(-1.0, 2.0, 0.5), DVec3::new(3.0, 2.5, 4.0));
    let centre = (lo + hi) / 2.0;
    let radius = (hi - lo).length() / 2.0;
    for (az, el) in [(30.0, 20.0), (0.0, 0.0), (-120.0, 60.0), (200.0, -45.0)] {
        let cam = Camera::orbit(lo, hi, az, el);
        cam.validate().unwrap();
        assert_eq!(cam.focal_point, centre);
        assert_eq!(cam.view_angle, 30.0);
        assert!(!cam.parallel);
        let d = cam.position - centre;
        assert!(close(
            d.length(),
            1.05 * radius / 15f64.to_radians().sin(),
            1e-12
        ));
        let (azr, elr) = (f64::to_radians(az), f64::to_radians(el));
        let want = DVec3::new(elr.cos() * azr.cos(), elr.cos() * azr.sin(), elr.sin());
        assert_vec_close(d.normalize(), want, 1e-12);
        assert!(cam.basis().up.z > 0.0, "z must point up in the image");
        for k in 0..8 {
            let corner = DVec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            let p = cam.to_ndc(corner, 1.0);
            assert!(
                p.z > 0.0 && p.x.abs() < 1.0 && p.y.abs() < 1.0,
                "{az},{el}: {p}"
            );
        }
    }
}

#[test]
fn orbit_straight_down_or_up_uses_y_up() {
    let (lo, hi) = (DVec3::ZERO, DVec3::ONE);
    for el in [90.0, -90.0] {
        let cam = Camera::orbit(lo, hi, 30.0, el);
        assert_eq!(cam.up, DVec3::Y);
        cam.validate().unwrap();
    }
    // A degenerate box still gives a valid camera.
    Camera::orbit(DVec3::ONE, DVec3::ONE, 30.0, 20.0)
        .validate()
        .unwrap();
}

#[test]
fn orbit_argument_parses() {
    assert_eq!(parse_orbit("30,20"), Ok((30.0, 20.0)));
    assert_eq!(parse_orbit(" -45.5 , 90 "), Ok((-45.5, 90.0)));
    assert_eq!(DEFAULT_ORBIT, (30.0, 20.0));
    for bad in ["30", "30,20,1", "a,20", "30,91", "nan,0", ""] {
        assert!(parse_orbit(bad).is_err(), "{bad}");
    }
}

#[test]
fn json_defaults_follow_vtk() {
    let (cam, warnings) =
        Camera::from_json_str(r#"{"position": [0,0,5], "focal_point": [0,0,0], "up": [0,1,0]}"#)
            .unwrap();
    assert!(warnings.is_empty());
    assert_eq!(cam.view_angle, 30.0);
    assert!(!cam.parallel);
    assert_eq!(cam.parallel_scale, 1.0);
    assert_eq!(cam.clipping_range, (0.0, f64::INFINITY));
}

#[test]
fn json_reads_every_key() {
    let (cam, warnings) = Camera::from_json_file(fixture("full.json")).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(cam.position, DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(cam.focal_point, DVec3::new(0.0, 0.5, 0.0));
    assert_eq!(cam.up, DVec3::new(0.0, 0.0, 1.0));
    assert_eq!(cam.view_angle, 45.0);
    assert!(cam.parallel);
    assert_eq!(cam.parallel_scale, 2.5);
    assert_eq!(cam.clipping_range, (0.25, 100.0));
}

#[test]
fn json_round_trips_at_full_precision() {
    let mut cam = oblique(false);
    cam.position.x = 0.1 + 0.2; // 0.30000000000000004
    cam.view_angle = std::f64::consts::PI * 10.0;
    for far in [20.0, f64::INFINITY] {
        cam.clipping_range.1 = far;
        let json = cam.to_json();
        let (back, warnings) = Camera::from_json_str(&json.to_string()).unwrap();
        assert!(warnings.is_empty());
        assert_eq!(back, cam);
    }
    assert!(cam.to_json()["clipping_range"][1].is_null());
}

#[test]
fn json_far_may_be_null_or_infinity() {
    let base = r#""position": [0,0,5], "focal_point": [0,0,0], "up": [0,1,0]"#;
    for far in ["null", "Infinity"] {
        let text = format!(r#"{{{base}, "clipping_range": [1, {far}]}}"#);
        let (cam, _) = Camera::from_json_str(&text).unwrap();
        assert_eq!(cam.clipping_range, (1.0, f64::INFINITY));
    }
}

#[test]
fn json_unknown_key_warns() {
    let path = fixture("unknown_key.json");
    let (cam, warnings) = Camera::from_json_file(&path).unwrap();
    assert_eq!(cam.view_angle, 30.0);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("\"view_up\""), "{}", warnings[0]);
    assert!(warnings[0].contains("unknown_key.json"), "{}", warnings[0]);
}

/// Every bad case names the file and the key in its message.
#[test]
fn json_bad_cameras_name_file_and_key() {
    let cases = [
        ("missing_position.json", "position", "missing"),
        ("missing_up.json", "up", "missing"),
        ("nan.json", "view_angle", "NaN"),
        ("nan_in_vector.json", "focal_point", "NaN"),
        ("up_zero.json", "up", "zero length"),
        ("up_parallel.json", "up", "parallel"),
        ("position_is_focal.json", "focal_point", "equals position"),
        ("view_angle_zero.json", "view_angle", "(0, 180)"),
        ("view_angle_180.json", "view_angle", "(0, 180)"),
        ("parallel_scale_zero.json", "parallel_scale", "> 0"),
        ("parallel_scale_negative.json", "parallel_scale", "> 0"),
        ("near_ge_far.json", "clipping_range", "less than far"),
        ("near_negative.json", "clipping_range", "≥ 0"),
        ("wrong_length.json", "position", "3 numbers"),
        ("string_number.json", "view_angle", "a number"),
    ];
    for (file, key, words) in cases {
        let path = fixture(file);
        let err = Camera::from_json_file(&path).expect_err(file);
        let message = err.to_string();
        assert_eq!(err.key(), Some(key), "{file}: {message}");
        assert!(
            message.starts_with(&format!("{}: key \"{key}\": ", path.display())),
            "{file}: {message}"
        );
        assert!(message.contains(words), "{file}: {message}");
    }
}

#[test]
fn json_syntax_and_io_errors_name_the_file() {
    let path = fixture("syntax.json");
    let err = Camera::from_json_file(&path).unwrap_err();
    assert!(matches!(err, CameraError::Syntax { .. }), "{err}");
    assert!(err.to_string().starts_with(&path.display().to_string()));
    let path = fixture("does_not_exist.json");
    let err = Camera::from_json_file(&path).unwrap_err();
    assert!(matches!(err, CameraError::Io { .. }), "{err}");
    assert!(err.to_string().contains("does_not_exist.json"));
    let err = Camera::from_json_str("[1, 2, 3]").unwrap_err();
    assert!(matches!(err, CameraError::NotAnObject { .. }), "{err}");
}

#[test]
fn validate_catches_bad_cameras_built_in_code() {
    let good = oblique(false);
    good.validate().unwrap();
    let cases: [(Camera, &str); 5] = [
        (
            Camera {
                up: DVec3::new(f64::NAN, 0.0, 1.0),
                ..good.clone()
            },
            "up",
        ),
        (
            Camera {
                focal_point: good.position,
                ..good.clone()
            },
            "focal_point",
        ),
        (
            Camera {
                view_angle: f64::NAN,
                ..good.clone()
            },
            "view_angle",
        ),
        (
            Camera {
                clipping_range: (1.0, f64::NAN),
                ..good.clone()
            },
            "clipping_range",
        ),
        (
            Camera {
                parallel_scale: f64::INFINITY,
                ..good.clone()
            },
            "parallel_scale",
        ),
    ];
    for (cam, key) in cases {
        let err = cam.validate().unwrap_err();
        assert_eq!(err.key(), Some(key), "{err}");
    }
}

#[test]
fn shared_cameras_load() {
    for name in ["data/cam_cube.json", "data/cam_fb.json"] {
        let (cam, warnings) = Camera::from_json_file(data(name)).unwrap();
        assert!(warnings.is_empty(), "{name}: {warnings:?}");
        assert_eq!(cam.view_angle, 30.0);
        assert!(!cam.parallel);
        assert_eq!(cam.up, DVec3::Z);
    }
}
