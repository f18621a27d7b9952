//! Image file tests: PNG and EXR round trips with metadata, .npy reading, and the
//! tolerance helper's figures and failure images.

use glam::DVec3;
use std::path::PathBuf;
use tetcast::camera::Camera;
use tetcast::film::{
    assert_images_close, compare, compare_files, read_exr, read_image, read_npy, read_png,
    render_metadata, test_output_dir, write_exr, write_npy, write_png, FilmError, Image,
    PngOptions, META_CAMERA, META_INTEGRATOR, META_TF, META_VERSION,
};

/// A fresh scratch directory for one test under target/ (never committed).
fn scratch(test: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("film-tests")
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A small image with opaque, translucent, empty and odd pixels, depth finite and ∞.
fn sample_image(width: u32, height: u32) -> Image {
    let mut image = Image::new(width, height);
    for j in 0..height {
        for i in 0..width {
            let k = image.index(i, j);
            let a = ((i + 2 * j) % 5) as f32 / 4.0;
            let c = |s: u32| ((i * 7 + j * 3 + s) % 11) as f32 / 10.0 * a;
            image.rgba[k] = [c(0), c(4), c(8), a];
            image.depth[k] = if a == 0.0 {
                f32::INFINITY
            } else {
                1.0 + 0.1 * k as f32
            };
        }
    }
    image
}

fn sorted(mut v: Vec<(String, String)>) -> Vec<(String, String)> {
    v.sort();
    v
}

fn metadata() -> Vec<(String, String)> {
    let camera = Camera::orbit(DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0), 30.0, 20.0);
    let mut m = render_metadata(
        &camera,
        r#"{"points": [[0, 0, 0, 0, 0], [1, 1, 0.5, 0, 0.25]]}"#,
        "exact f64 reference, linear segments",
    );
    // Non-ASCII text goes to iTXt in PNG, UTF-8 bytes in EXR.
    m.push(("note".to_string(), "Δρ ≥ 0, 温度".to_string()));
    // Longer than EXR's 31-byte short names.
    m.push((
        "a key longer than thirty-one bytes, up to PNG's 79".into(),
        "x\ny".into(),
    ));
    m
}

/// The 8 bits a 0–1 value becomes, computed independently of the writer.
fn u8_of(x: f64) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Decodes a PNG with the png crate directly: 8-bit RGBA bytes.
fn raw_rgba8(path: &PathBuf) -> (u32, u32, Vec<u8>) {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut reader = png::Decoder::new(file).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn png_round_trip_composites_over_background() {
    let dir = scratch("png_over");
    let path = dir.join("over.png");
    let image = sample_image(5, 4);
    let bg = [0.2, 0.4, 0.6];
    let options = PngOptions {
        background: bg,
        transparent: false,
    };
    write_png(&path, &image, &options, &metadata()).unwrap();

    let (w, h, bytes) = raw_rgba8(&path);
    assert_eq!((w, h), (5, 4));
    for (k, p) in image.rgba.iter().enumerate() {
        let a = p[3] as f64;
        let want: Vec<u8> = (0..3)
            .map(|c| u8_of(p[c] as f64 + (1.0 - a) * bg[c]))
            .chain([255])
            .collect();
        assert_eq!(&bytes[4 * k..4 * k + 4], &want[..], "pixel {k}");
    }

    let (back, meta) = read_png(&path).unwrap();
    assert_eq!((back.width, back.height), (5, 4));
    for (k, p) in back.rgba.iter().enumerate() {
        assert_eq!(p[3], 1.0);
        for c in 0..3 {
            assert_eq!(p[c], bytes[4 * k + c] as f32 / 255.0);
        }
    }
    assert!(back.depth.iter().all(|d| *d == f32::INFINITY));
    assert_eq!(sorted(meta), sorted(metadata()));
}

#[test]
fn png_transparent_writes_straight_alpha() {
    let dir = scratch("png_transparent");
    let path = dir.join("transparent.png");
    let image = sample_image(6, 3);
    let options = PngOptions {
        background: [1.0, 1.0, 1.0],
        transparent: true,
    };
    write_png(&path, &image, &options, &[]).unwrap();
    let (_, _, bytes) = raw_rgba8(&path);
    for (k, p) in image.rgba.iter().enumerate() {
        let a = p[3] as f64;
        let want: [u8; 4] = if a == 0.0 {
            [0; 4]
        } else {
            std::array::from_fn(|c| {
                if c == 3 {
                    u8_of(a)
                } else {
                    u8_of(p[c] as f64 / a)
                }
            })
        };
        assert_eq!(&bytes[4 * k..4 * k + 4], &want[..], "pixel {k}");
    }
    // Reading premultiplies again: close to the original within 8-bit rounding.
    let (back, meta) = read_png(&path).unwrap();
    assert!(meta.is_empty());
    let diff = compare(&back, &image).unwrap();
    assert!(diff.max_abs <= 1.0 / 255.0, "{diff}");
}

#[test]
fn exr_round_trip_is_bit_exact_with_metadata() {
    let dir = scratch("exr");
    let path = dir.join("image.exr");
    let mut image = sample_image(7, 5);
    // Values 8 bits could not hold, a subnormal, an HDR value, an exact zero.
    image.rgba[0] = [0.123_456_7, 1e-40, 3.5, 0.999_999_94];
    image.rgba[1] = [0.0, -0.0, 1.0 / 3.0, 1.0];
    image.depth[2] = 1234.567;
    let meta = metadata();
    write_exr(&path, &image, &meta).unwrap();

    let (back, meta_back) = read_exr(&path).unwrap();
    assert_eq!((back.width, back.height), (image.width, image.height));
    for (a, b) in image.rgba.iter().zip(&back.rgba) {
        assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits));
    }
    for (a, b) in image.depth.iter().zip(&back.depth) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    assert!(back.depth.contains(&f32::INFINITY));
    assert_eq!(meta_back, sorted(meta));

    // The camera in the metadata reproduces the camera.
    let camera_json = &meta_back.iter().find(|(k, _)| k == META_CAMERA).unwrap().1;
    let (camera, _) = Camera::from_json_str(camera_json).unwrap();
    let orbit = Camera::orbit(DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0), 30.0, 20.0);
    assert_eq!(camera, orbit);
    for key in [META_VERSION, META_TF, META_INTEGRATOR] {
        assert!(meta_back.iter().any(|(k, _)| k == key), "{key}");
    }
    // read_image dispatches on the extension.
    let (again, _) = read_image(&path).unwrap();
    assert_eq!(compare(&again, &image).unwrap().max_abs, 0.0);
}

#[test]
fn exr_without_z_or_a_reads_infinite_depth_and_opaque() {
    let dir = scratch("exr_rgb");
    let path = dir.join("rgb.exr");
    exr::prelude::write_rgb_file(&path, 3, 2, |x, y| (x as f32 / 2.0, y as f32, 0.25)).unwrap();
    let (image, meta) = read_exr(&path).unwrap();
    assert!(meta.is_empty(), "{meta:?}");
    assert_eq!(image.rgba[image.index(2, 1)], [1.0, 1.0, 0.25, 1.0]);
    assert!(image.depth.iter().all(|d| *d == f32::INFINITY));
}

/// The bytes NumPy's `np.save` writes for a float32 array, version 1.0 or 2.0.
fn npy_bytes(version: u8, descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    let prefix = if version == 1 { 10 } else { 12 };
    let pad = 64 - (prefix + dict.len() + 1) % 64;
    let header = format!("{dict}{}\n", " ".repeat(pad % 64));
    let mut out = b"\x93NUMPY".to_vec();
    out.extend([version, 0]);
    if version == 1 {
        out.extend((header.len() as u16).to_le_bytes());
    } else {
        out.extend((header.len() as u32).to_le_bytes());
    }
    out.extend(header.as_bytes());
    out.extend(data);
    out
}

#[test]
fn npy_reads_float32_hw4() {
    let dir = scratch("npy");
    let values: Vec<f32> = (0..24).map(|k| k as f32 / 23.0).collect();
    let le: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let be: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
    for (name, bytes) in [
        ("v1.npy", npy_bytes(1, "<f4", "(2, 3, 4)", &le)),
        ("v2.npy", npy_bytes(2, "<f4", "(2, 3, 4)", &le)),
        ("be.npy", npy_bytes(1, ">f4", "(2, 3, 4)", &be)),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let image = read_npy(&path).unwrap();
        assert_eq!((image.width, image.height), (3, 2), "{name}");
        // C order: row 1, column 2, channel 3 is element 1·12 + 2·4 + 3.
        assert_eq!(image.rgba[image.index(2, 1)][3], values[23], "{name}");
        assert_eq!(image.rgba[image.index(1, 0)][0], values[4], "{name}");
        assert!(image.depth.iter().all(|d| *d == f32::INFINITY));
    }
    // Our writer reads back the same, and read_image knows the extension.
    let image = sample_image(4, 3);
    let path = dir.join("written.npy");
    write_npy(&path, &image).unwrap();
    let (back, _) = read_image(&path).unwrap();
    assert_eq!(back.rgba, image.rgba);
    let header_end =
        10 + u16::from_le_bytes(std::fs::read(&path).unwrap()[8..10].try_into().unwrap());
    assert_eq!(header_end % 64, 0, "data must start 64-byte aligned");
}

#[test]
fn npy_rejects_what_it_cannot_read() {
    let dir = scratch("npy_bad");
    let four = [0u8; 2 * 3 * 4 * 4];
    let cases = [
        ("int.npy", npy_bytes(1, "<i4", "(2, 3, 4)", &four), "dtype"),
        (
            "rgb.npy",
            npy_bytes(1, "<f4", "(2, 3, 3)", &[0; 72]),
            "shape",
        ),
        (
            "short.npy",
            npy_bytes(1, "<f4", "(2, 3, 4)", &four[..90]),
            "data bytes",
        ),
        ("magic.npy", b"NUMPY not really".to_vec(), "magic"),
    ];
    for (name, bytes, words) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let err = read_npy(&path).unwrap_err();
        let message = err.to_string();
        assert!(
            message.contains(name) && message.contains(words),
            "{message}"
        );
    }
}

#[test]
fn compare_figures_on_known_cases() {
    let a = Image::new(10, 10);
    let same = compare(&a, &a.clone()).unwrap();
    assert_eq!(same.psnr_db, f64::INFINITY);
    assert_eq!((same.rmse, same.max_abs, same.pixels), (0.0, 0.0, 100));
    assert_eq!(same.to_json()["identical"], true);

    // One channel of one pixel off by 0.1: MSE = 0.01 / 400, PSNR = 10·log10(40000).
    let mut b = a.clone();
    let k = b.index(3, 7);
    b.rgba[k][1] = 0.1;
    let d = compare(&a, &b).unwrap();
    let delta = 0.1f32 as f64;
    assert!((d.psnr_db - 10.0 * 40000f64.log10()).abs() < 1e-5, "{d}");
    assert!((d.psnr_db - 46.0206).abs() < 1e-4, "{d}");
    assert!((d.rmse - (delta * delta / 400.0).sqrt()).abs() < 1e-15);
    assert_eq!(d.max_abs, delta);
    assert_eq!(d.worst_pixel, (3, 7));
    assert!(d.within(46.0, 0.11) && !d.within(46.1, 0.11) && !d.within(46.0, 0.09));
    assert!((d.to_json()["psnr_db"].as_f64().unwrap() - d.psnr_db).abs() < 1e-12);

    // NaN fails every tolerance; equal infinities (depth-like) do not count.
    let mut n = a.clone();
    n.rgba[5][0] = f32::NAN;
    let dn = compare(&a, &n).unwrap();
    assert_eq!((dn.psnr_db, dn.max_abs), (f64::NEG_INFINITY, f64::INFINITY));
    assert!(dn.to_json()["psnr_db"].is_null());

    let err = compare(&a, &Image::new(10, 9)).unwrap_err();
    assert!(matches!(err, FilmError::SizeMismatch { .. }), "{err}");
}

#[test]
fn compare_files_reads_exr_npy_and_png() {
    let dir = scratch("compare_files");
    let image = sample_image(4, 4);
    let (exr_path, npy_path) = (dir.join("a.exr"), dir.join("a.npy"));
    write_exr(&exr_path, &image, &[]).unwrap();
    write_npy(&npy_path, &image).unwrap();
    assert_eq!(compare_files(&exr_path, &npy_path).unwrap().max_abs, 0.0);
    let err = compare_files(&exr_path, dir.join("a.tiff")).unwrap_err();
    assert!(matches!(err, FilmError::UnknownType { .. }), "{err}");
}

#[test]
fn writers_refuse_bad_input() {
    let dir = scratch("bad_input");
    let image = sample_image(2, 2);
    let bad_key = [("".to_string(), "x".to_string())];
    let err = write_png(dir.join("k.png"), &image, &PngOptions::default(), &bad_key);
    assert!(matches!(err, Err(FilmError::Metadata { .. })));
    let err = write_exr(dir.join("k.exr"), &image, &bad_key);
    assert!(matches!(err, Err(FilmError::Metadata { .. })));
    let nul = [("key".to_string(), "a\0b".to_string())];
    let err = write_exr(dir.join("n.exr"), &image, &nul);
    assert!(matches!(err, Err(FilmError::Metadata { .. })));
    let mut broken = image.clone();
    broken.depth.pop();
    let err = write_exr(dir.join("b.exr"), &broken, &[]);
    assert!(matches!(err, Err(FilmError::Inconsistent { .. })));
    let err = write_png(
        dir.join("e.png"),
        &Image::new(0, 0),
        &PngOptions::default(),
        &[],
    );
    assert!(matches!(err, Err(FilmError::Inconsistent { .. })));
}

#[test]
fn assert_images_close_passes_and_fails_with_images() {
    let expected = sample_image(8, 6);
    let mut actual = expected.clone();
    assert_images_close("film-test-identical", &actual, &expected, 60.0, 0.0);
    actual.rgba[10][0] += 0.001;
    assert_images_close("film-test-small", &actual, &expected, 60.0, 0.002);

    let name = "film-test-failure-path";
    let dir = test_output_dir();
    let files: Vec<PathBuf> = ["actual", "expected", "diff"]
        .iter()
        .map(|s| dir.join(format!("{name}-{s}.png")))
        .collect();
    for f in &files {
        let _ = std::fs::remove_file(f);
    }
    // Only red of one pixel changes, so the diff image has it at full scale.
    actual.rgba[20][0] = 1.0;
    let result = std::panic::catch_unwind(|| {
        assert_images_close(name, &actual, &expected, 60.0, 0.002);
    });
    let message = match result {
        Ok(()) => panic!("the assertion must fail"),
        Err(payload) => payload
            .downcast_ref::<String>()
            .cloned()
            .unwrap_or_default(),
    };
    assert!(
        message.contains("PSNR") && message.contains(name),
        "{message}"
    );
    for f in &files {
        assert!(f.is_file(), "{} missing", f.display());
    }
    // The diff image shows the worst pixel at full scale.
    let (diff, _) = read_png(&files[2]).unwrap();
    assert_eq!(diff.rgba[20][0], 1.0);
    assert_eq!(diff.rgba[0], [0.0, 0.0, 0.0, 1.0]);
    for f in &files {
        let _ = std::fs::remove_file(f);
    }
}
