//! Transfer functions: the shared simple TFs, evaluation and clamping, `--range`
//! stretching, ParaView preset import checked against an independent implementation of
//! VTK's curves (vtkPiecewiseFunction midpoint / sharpness, CIELAB and Moreland's Msh
//! diverging interpolation), the built-in presets, and every kind of bad file.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use tetcast::transfer::{
    load_transfer_function, load_transfer_function_with, parse_transfer_function, preset,
    preset_names, LoadOptions, LoadedTf, TfContext, TfError, TransferFunction, DEFAULT_PRESET,
};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/tf")
        .join(name)
}

fn ctx(field_range: (f64, f64), range: Option<(f64, f64)>, unit_distance: f64) -> TfContext {
    TfContext {
        field_range,
        range,
        unit_distance,
    }
}

fn load(name: &str, c: &TfContext) -> LoadedTf {
    load_transfer_function(&data(name), c).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn load_named(name: &str, preset_name: &str, c: &TfContext, keep: bool) -> LoadedTf {
    let opts = LoadOptions {
        preset_name: Some(preset_name.to_string()),
        use_preset_range: keep,
    };
    load_transfer_function_with(&data(name), c, &opts).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn max_diff(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max)
}

fn strictly_increasing(tf: &TransferFunction) -> bool {
    tf.color.windows(2).all(|w| w[0].0 < w[1].0) && tf.tau.windows(2).all(|w| w[0].0 < w[1].0)
}

// ---- an independent VTK: written from vtkPiecewiseFunction / vtkColorTransferFunction /
// vtkMath, sharing no code with src/transfer.

/// vtkPiecewiseFunction::GetValue for nodes [x, y, midpoint, sharpness].
fn vtk_piecewise(nodes: &[[f64; 4]], x: f64) -> f64 {
    let n = nodes.len();
    let idx = nodes.iter().position(|p| x <= p[0]).unwrap_or(n);
    if idx >= n {
        return nodes[n - 1][1];
    }
    if idx == 0 {
        return nodes[0][1];
    }
    let [x1, y1, mid, sharp] = nodes[idx - 1];
    let [x2, y2, _, _] = nodes[idx];
    let mid = mid.clamp(0.00001, 0.99999);
    let mut s = (x - x1) / (x2 - x1);
    s = if s < mid {
        0.5 * s / mid
    } else {
        0.5 + 0.5 * (s - mid) / (1.0 - mid)
    };
    if sharp > 0.99 {
        return if s < 0.5 { y1 } else { y2 };
    }
    if sharp < 0.01 {
        return (1.0 - s) * y1 + s * y2;
    }
    if s < 0.5 {
        s = 0.5 * (s * 2.0).powf(1.0 + 10.0 * sharp);
    } else if s > 0.5 {
        s = 1.0 - 0.5 * ((1.0 - s) * 2.0).powf(1.0 + 10.0 * sharp);
    }
    let (ss, sss) = (s * s, s * s * s);
    let t = (1.0 - sharp) * (y2 - y1);
    let v = (2.0 * sss - 3.0 * ss + 1.0) * y1
        + (-2.0 * sss + 3.0 * ss) * y2
        + (sss - 2.0 * ss + s) * t
        + (sss - ss) * t;
    v.max(y1.min(y2)).min(y1.max(y2))
}

fn srgb_to_lab(c: [f64; 3]) -> [f64; 3] {
    let lin: Vec<f64> = c
        .iter()
        .map(|&v| {
            if v > 0.04045 {
                ((v + 0.055) / 1.055).powf(2.4)
            } else {
                v / 12.92
            }
        })
        .collect();
    let xyz = [
        lin[0] * 0.4124 + lin[1] * 0.3576 + lin[2] * 0.1805,
        lin[0] * 0.2126 + lin[1] * 0.7152 + lin[2] * 0.0722,
        lin[0] * 0.0193 + lin[1] * 0.1192 + lin[2] * 0.9505,
    ];
    let white = [0.9505, 1.0, 1.089];
    let f: Vec<f64> = (0..3)
        .map(|k| {
            let v = xyz[k] / white[k];
            if v > 0.008856 {
                v.cbrt()
            } else {
                7.787 * v + 16.0 / 116.0
            }
        })
        .collect();
    [
        116.0 * f[1] - 16.0,
        500.0 * (f[0] - f[1]),
        200.0 * (f[1] - f[2]),
    ]
}

fn lab_to_srgb(lab: [f64; 3]) -> [f64; 3] {
    let fy = (lab[0] + 16.0) / 116.0;
    let f = [lab[1] / 500.0 + fy, fy, fy - lab[2] / 200.0];
    let white = [0.9505, 1.0, 1.089];
    let xyz: Vec<f64> = (0..3)
        .map(|k| {
            let c = f[k] * f[k] * f[k];
            white[k]
                * if c > 0.008856 {
                    c
                } else {
                    (f[k] - 16.0 / 116.0) / 7.787
                }
        })
        .collect();
    let lin = [
        xyz[0] * 3.2406 - xyz[1] * 1.5372 - xyz[2] * 0.4986,
        -xyz[0] * 0.9689 + xyz[1] * 1.8758 + xyz[2] * 0.0415,
        xyz[0] * 0.0557 - xyz[1] * 0.2040 + xyz[2] * 1.0570,
    ];
    let mut rgb = lin.map(|v| {
        if v > 0.0031308 {
            1.055 * v.powf(1.0 / 2.4) - 0.055
        } else {
            12.92 * v
        }
    });
    let m = rgb.iter().cloned().fold(f64::MIN, f64::max);
    if m > 1.0 {
        rgb = rgb.map(|v| v / m);
    }
    rgb.map(|v| v.max(0.0))
}

/// Moreland (2009), "Diverging Color Maps for Scientific Visualization", as VTK has it.
fn moreland(s: f64, c1: [f64; 3], c2: [f64; 3]) -> [f64; 3] {
    let msh = |c: [f64; 3]| {
        let l = srgb_to_lab(c);
        let m = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        let sat = if m > 0.001 { (l[0] / m).acos() } else { 0.0 };
        let hue = if sat > 0.001 { l[2].atan2(l[1]) } else { 0.0 };
        [m, sat, hue]
    };
    let (mut a, mut b, mut s) = (msh(c1), msh(c2), s);
    let mut dh = (a[2] - b[2]).abs() % (2.0 * PI);
    if dh > PI {
        dh = 2.0 * PI - dh;
    }
    if a[1] > 0.05 && b[1] > 0.05 && dh > 0.33 * PI {
        let white = a[0].max(b[0]).max(88.0);
        if s < 0.5 {
            b = [white, 0.0, 0.0];
            s *= 2.0;
        } else {
            a = [white, 0.0, 0.0];
            s = 2.0 * s - 1.0;
        }
    }
    let spin = |sat: [f64; 3], m_unsat: f64| {
        if sat[0] >= m_unsat - 0.1 {
            sat[2]
        } else {
            let h = sat[1] * (m_unsat * m_unsat - sat[0] * sat[0]).sqrt() / (sat[0] * sat[1].sin());
            if sat[2] > -0.3 * PI {
                sat[2] + h
            } else {
                sat[2] - h
            }
        }
    };
    if a[1] < 0.05 && b[1] > 0.05 {
        a[2] = spin(b, a[0]);
    } else if b[1] < 0.05 && a[1] > 0.05 {
        b[2] = spin(a, b[0]);
    }
    let m: Vec<f64> = (0..3).map(|k| (1.0 - s) * a[k] + s * b[k]).collect();
    lab_to_srgb([
        m[0] * m[1].cos(),
        m[0] * m[1].sin() * m[2].cos(),
        m[0] * m[1].sin() * m[2].sin(),
    ])
}

/// vtkColorTransferFunction::GetColor for RGBPoints under "RGB", "Lab" or "Diverging".
fn vtk_color(rgb_points: &[f64], space: &str, x: f64) -> [f64; 3] {
    let nodes: Vec<(f64, [f64; 3])> = rgb_points
        .chunks(4)
        .map(|q| (q[0], [q[1], q[2], q[3]]))
        .collect();
    let n = nodes.len();
    let idx = nodes.iter().position(|p| x <= p.0).unwrap_or(n);
    if idx >= n {
        return nodes[n - 1].1;
    }
    if idx == 0 {
        return nodes[0].1;
    }
    let ((x1, c1), (x2, c2)) = (nodes[idx - 1], nodes[idx]);
    let s = (x - x1) / (x2 - x1);
    match space {
        "RGB" => [0, 1, 2].map(|k| (1.0 - s) * c1[k] + s * c2[k]),
        "Lab" => {
            let (a, b) = (srgb_to_lab(c1), srgb_to_lab(c2));
            lab_to_srgb([0, 1, 2].map(|k| (1.0 - s) * a[k] + s * b[k]))
        }
        "Diverging" => moreland(s, c1, c2),
        other => panic!("no reference for {other}"),
    }
}

fn preset_json(name: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(data("paraview_presets.json")).expect("fixture");
    let all: serde_json::Value = serde_json::from_str(&text).expect("fixture JSON");
    all.as_array()
        .and_then(|a| a.iter().find(|p| p["Name"] == name))
        .cloned()
        .expect("preset in fixture")
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

// ---- the simple form

#[test]
fn shared_simple_tfs_load_as_written() {
    let c = ctx((0.0, 1.0), None, 1.0);
    let cube = load("tf_cube.json", &c).tf;
    assert_eq!(
        cube.color,
        vec![
            (0.0, [0.0, 0.0, 1.0]),
            (0.5, [0.0, 1.0, 0.0]),
            (1.0, [1.0, 0.0, 0.0])
        ]
    );
    assert_eq!(
        cube.tau,
        vec![(0.0, 0.0), (0.3, 0.2), (0.6, 1.5), (1.0, 3.0)]
    );
    let fb = load("tf_fb.json", &c);
    assert_eq!(fb.tf.color.len(), 6);
    assert_eq!(fb.tf.tau.len(), 7);
    assert_eq!(fb.tf.max_tau(), 8.0);
    assert!(fb.source.contains("tf_fb.json") && fb.source.contains("absolute"));
    assert!(fb.warnings.is_empty());
}

#[test]
fn evaluation_at_and_between_points_and_clamped_outside() {
    let tf = load("tf_cube.json", &ctx((0.0, 1.0), None, 1.0)).tf;
    assert_eq!(tf.color_at(0.5), [0.0, 1.0, 0.0]);
    assert_eq!(tf.tau_at(0.6), 1.5);
    assert!(max_diff(tf.color_at(0.25), [0.0, 0.5, 0.5]) < 1e-15);
    assert!(max_diff(tf.color_at(0.875), [0.75, 0.25, 0.0]) < 1e-15);
    assert!((tf.tau_at(0.45) - 0.85).abs() < 1e-15);
    assert!((tf.tau_at(0.8) - 2.25).abs() < 1e-15);
    assert_eq!(tf.color_at(-3.0), [0.0, 0.0, 1.0]);
    assert_eq!(tf.color_at(7.0), [1.0, 0.0, 0.0]);
    assert_eq!(tf.tau_at(-1.0), 0.0);
    assert_eq!(tf.tau_at(1e9), 3.0);
    assert_eq!(tf.breakpoints(), vec![0.0, 0.3, 0.5, 0.6, 1.0]);
    assert_eq!(tf.max_tau(), 3.0);
}

#[test]
fn range_stretches_simple_tfs_from_their_own_span() {
    // tf_fb: colour on [0, 1.6], opacity on [0, 3]: the union span [0, 3] goes to [-6, 0].
    let plain = load("tf_fb.json", &ctx((0.0, 1.0), None, 1.0)).tf;
    let loaded = load("tf_fb.json", &ctx((0.0, 1.0), Some((-6.0, 0.0)), 1.0));
    let tf = &loaded.tf;
    assert_eq!(tf.tau[0].0, -6.0);
    assert_eq!(tf.tau[tf.tau.len() - 1].0, 0.0);
    assert!((tf.color[tf.color.len() - 1].0 - (-6.0 + 2.0 * 1.6)).abs() < 1e-12);
    for (a, b) in plain.color.iter().zip(&tf.color) {
        assert_eq!(a.1, b.1);
        assert!((b.0 - (-6.0 + 2.0 * a.0)).abs() < 1e-12);
    }
    for s in [0.0, 0.3, 1.0, 1.17, 2.5, 3.0] {
        assert!((plain.tau_at(s) - tf.tau_at(-6.0 + 2.0 * s)).abs() < 1e-12);
    }
    assert!(
        loaded.source.contains("stretched from [0, 3] to [-6, 0]"),
        "{}",
        loaded.source
    );
}

#[test]
fn to_json_reproduces_the_tf_exactly() {
    let c = ctx((0.0, 1.0), None, 0.0731);
    for loaded in [
        load("paraview_sharp.json", &c),
        load("paraview_presets.json", &c),
        preset("inferno", &c).expect("preset"),
    ] {
        let text = serde_json::to_string(&loaded.tf.to_json()).expect("serialise");
        let back = parse_transfer_function(&text, "meta.json", &c, &LoadOptions::default())
            .expect("reload");
        assert_eq!(back.tf, loaded.tf, "{}", loaded.source);
        assert_eq!(loaded.metadata()["source"], loaded.source.as_str());
    }
}

// ---- ParaView presets

#[test]
fn paraview_linear_preset_maps_exactly_to_a_over_d0() {
    // An exported TF on [-2, 6]; kept at its own range, or stretched onto the same range:
    // RGB with midpoint 0.5 / sharpness 0 everywhere is already piecewise linear.
    let d0 = 0.37;
    let keep = load_named(
        "paraview_linear.json",
        "exported linear",
        &ctx((0.0, 1.0), None, d0),
        true,
    );
    let same = load("paraview_linear.json", &ctx((-2.0, 6.0), None, d0));
    for tf in [&keep.tf, &same.tf] {
        assert_eq!(
            tf.color,
            vec![
                (-2.0, [0.0, 0.0, 1.0]),
                (2.0, [0.0, 1.0, 0.0]),
                (6.0, [1.0, 0.0, 0.0])
            ]
        );
        assert_eq!(
            tf.tau,
            vec![
                (-2.0, 0.0),
                (1.0, 0.25 / d0),
                (3.5, 0.9 / d0),
                (6.0, 0.6 / d0)
            ]
        );
    }
    assert!(keep.source.contains("\"exported linear\"") && keep.source.contains("d0 = 0.37"));
    // By default (ParaView's ApplyPreset) it is stretched to the field range.
    let stretched = load("paraview_linear.json", &ctx((0.0, 80.0), None, d0)).tf;
    assert_eq!(stretched.color[1].0, 40.0);
    assert_eq!(stretched.tau[1].0, 30.0);
    assert_eq!(stretched.tau[3], (80.0, 0.6 / d0));
}

#[test]
fn paraview_midpoint_and_sharpness_resampled_within_1e_4() {
    let d0 = 0.05;
    let loaded = load("paraview_sharp.json", &ctx((0.0, 1.0), None, d0));
    let tf = &loaded.tf;
    assert!(strictly_increasing(tf));
    let pv = serde_json::from_str::<serde_json::Value>(
        &std::fs::read_to_string(data("paraview_sharp.json")).expect("fixture"),
    )
    .expect("fixture JSON");
    let flat = numbers(&pv["Points"]);
    let nodes: Vec<[f64; 4]> = flat.chunks(4).map(|q| [q[0], q[1], q[2], q[3]]).collect();
    let max_tau = tf.max_tau();
    assert!((max_tau - 1.0 / d0).abs() < 1e-12);
    let worst = (0..=10_000)
        .map(|i| {
            let x = -0.1 + 1.2 * i as f64 / 10_000.0;
            (tf.tau_at(x) - vtk_piecewise(&nodes, x) / d0).abs()
        })
        .fold(0.0, f64::max);
    eprintln!(
        "midpoint 0.3 / sharpness 0.6: {} tau points, max error {:.2e} of max tau",
        tf.tau.len(),
        worst / max_tau
    );
    assert!(worst < 1e-4 * max_tau, "worst {worst}");
    // The colour map is linear RGB: two points, untouched.
    assert_eq!(tf.color, vec![(0.0, [0.0; 3]), (1.0, [1.0; 3])]);
}

#[test]
fn paraview_cool_to_warm_diverging_matches_moreland() {
    let cw = preset_json("Cool to Warm");
    let rgb = numbers(&cw["RGBPoints"]);
    // The first preset of the array is taken; stretched from [0, 1] to [10, 30].
    let loaded = load("paraview_presets.json", &ctx((10.0, 30.0), None, 2.0));
    let tf = &loaded.tf;
    assert!(loaded.source.contains("Cool to Warm") && loaded.source.contains("Diverging"));
    assert!(strictly_increasing(tf));
    let worst = (0..=10_000)
        .map(|i| {
            let x = -0.05 + 1.1 * i as f64 / 10_000.0;
            max_diff(
                tf.color_at(10.0 + 20.0 * x),
                vtk_color(&rgb, "Diverging", x),
            )
        })
        .fold(0.0, f64::max);
    eprintln!(
        "Cool to Warm (Diverging): {} colour points, max error {worst:.2e}",
        tf.color.len()
    );
    assert!(worst < 1e-4, "worst {worst}");
    // Moreland's white point: the grey in the middle.
    assert!(max_diff(tf.color_at(20.0), [0.865; 3]) < 1e-4);
    // No "Points": ParaView's default ramp 0 → 1, as τ = a / d0.
    assert_eq!(tf.tau, vec![(10.0, 0.0), (30.0, 0.5)]);
}

#[test]
fn paraview_lab_matches_cielab_interpolation() {
    for name in ["blue2yellow", "Fast (Reds)"] {
        let p = preset_json(name);
        let rgb = numbers(&p["RGBPoints"]);
        let (lo, hi) = (rgb[0], rgb[rgb.len() - 4]);
        let loaded = load_named(
            "paraview_presets.json",
            name,
            &ctx((0.0, 1.0), None, 1.0),
            true,
        );
        let tf = &loaded.tf;
        // VTK's Lab round trip puts a jump of up to 3e-4 at the last node (its own colour
        // beyond it): a ramp 1e-6 of the span wide just past it.
        let last = tf.color[tf.color.len() - 1].0;
        assert!(tf.color[0].0 == lo && last >= hi && last <= hi + 1e-6 * (hi - lo));
        let worst = (0..=10_000)
            .map(|i| {
                let x = lo + (hi - lo) * i as f64 / 10_000.0;
                max_diff(tf.color_at(x), vtk_color(&rgb, "Lab", x))
            })
            .fold(0.0, f64::max);
        eprintln!(
            "{name} (Lab): {} colour points, max error {worst:.2e}",
            tf.color.len()
        );
        assert!(worst < 1e-4, "{name}: worst {worst}");
    }
}

#[test]
fn paraview_hsv_and_step_colour_spaces() {
    let c = ctx((0.0, 1.0), None, 1.0);
    // Blue to Red Rainbow, HSV without wrap: hue 2/3 → 0 through cyan, green, yellow.
    let hsv = load_named("paraview_presets.json", "blue to red rainbow", &c, false).tf;
    for (x, want) in [
        (0.0, [0.0, 0.0, 1.0]),
        (0.25, [0.0, 1.0, 1.0]),
        (0.5, [0.0, 1.0, 0.0]),
        (0.75, [1.0, 1.0, 0.0]),
        (1.0, [1.0, 0.0, 0.0]),
        (0.125, [0.0, 0.25 + 0.25, 1.0]),
    ] {
        assert!(
            max_diff(hsv.color_at(x), want) < 1e-4,
            "{x}: {:?}",
            hsv.color_at(x)
        );
    }
    // Traffic Lights Step: an interval takes its right-hand point's colour.
    let step = load_named("paraview_presets.json", "Traffic Lights Step", &c, false).tf;
    assert_eq!(step.color_at(0.0), [1.0, 0.0, 0.0]);
    assert_eq!(step.color_at(0.5), [1.0, 0.862745, 0.0]);
    assert_eq!(step.color_at(0.9), [0.0, 0.695201, 0.0]);
    assert!(strictly_increasing(&step));
}

#[test]
fn paraview_duplicate_points_are_jumps() {
    let tf = load("paraview_jump.json", &ctx((0.0, 1.0), None, 1.0)).tf;
    assert!(strictly_increasing(&tf));
    assert_eq!(tf.color_at(0.5), [1.0, 0.0, 0.0]);
    // The jump is a ramp 1e-6 wide: 1e-5 past it the colour is on the next segment.
    assert!(max_diff(tf.color_at(0.5 + 1e-5), [2e-5, 2e-5, 1.0]) < 3e-6);
    assert_eq!(tf.tau_at(0.5), 1.0);
    assert!((tf.tau_at(0.75) - 0.3).abs() < 1e-6);
}

#[test]
fn paraview_preset_chosen_by_name() {
    let c = ctx((0.0, 1.0), None, 1.0);
    let bb = load_named("paraview_presets.json", "Black-Body Radiation", &c, false).tf;
    assert_eq!(bb.color.len(), 4);
    assert_eq!(bb.color[1], (0.4, [0.901960784314, 0.0, 0.0]));
    let opts = LoadOptions {
        preset_name: Some("Plasma".into()),
        use_preset_range: false,
    };
    let err = load_transfer_function_with(&data("paraview_presets.json"), &c, &opts)
        .expect_err("no such preset")
        .to_string();
    assert!(
        err.contains("no preset named \"Plasma\"") && err.contains("\"Cool to Warm\""),
        "{err}"
    );
}

// ---- built-in presets

#[test]
fn every_builtin_preset_spans_the_range_with_tau_a_over_d0() {
    let names: Vec<&str> = preset_names().iter().map(|p| p.0).collect();
    for want in [
        "cool-warm",
        "viridis",
        "inferno",
        "grayscale",
        "rainbow",
        "ramp",
    ] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    assert!(names.contains(&DEFAULT_PRESET));
    for (name, description) in preset_names() {
        assert!(!description.is_empty());
        let loaded = preset(name, &ctx((2.0, 5.0), None, 0.1)).expect("preset");
        let tf = &loaded.tf;
        assert!(tf.validate().is_ok() && strictly_increasing(tf), "{name}");
        assert_eq!(tf.color[0].0, 2.0, "{name}");
        let last = tf.color[tf.color.len() - 1].0;
        assert!((5.0..=5.0 + 3e-6).contains(&last), "{name}: {last}");
        assert_eq!(tf.tau_at(2.0), 0.0, "{name}");
        assert!((tf.tau_at(5.0) - 10.0).abs() < 1e-12, "{name}");
        assert!(loaded.source.contains(name) && loaded.source.contains("[2, 5]"));
        // --range wins over the field range.
        let ranged = preset(name, &ctx((2.0, 5.0), Some((-1.0, 1.0)), 0.1)).expect("ranged");
        assert_eq!(ranged.tf.color[0].0, -1.0);
    }
}

#[test]
fn builtin_cool_warm_is_paravew_cool_to_warm() {
    let tf = preset("cool-warm", &ctx((0.0, 1.0), None, 1.0))
        .expect("preset")
        .tf;
    let rgb = numbers(&preset_json("Cool to Warm")["RGBPoints"]);
    let worst = (0..=10_000)
        .map(|i| {
            let x = i as f64 / 10_000.0;
            max_diff(tf.color_at(x), vtk_color(&rgb, "Diverging", x))
        })
        .fold(0.0, f64::max);
    assert!(worst < 1e-4, "worst {worst}");
    assert!(max_diff(tf.color_at(0.5), [0.865; 3]) < 1e-4);
}

#[test]
fn presets_look_alike_in_millimetres_and_metres() {
    // The same mesh in mm: d0 and the field are unchanged in cells, τ·d0 is the same.
    let m = preset("viridis", &ctx((0.0, 1.0), None, 0.02))
        .expect("m")
        .tf;
    let mm = preset("viridis", &ctx((0.0, 1.0), None, 20.0))
        .expect("mm")
        .tf;
    for s in [0.0, 0.1, 0.5, 0.93, 1.0] {
        assert!((m.tau_at(s) * 0.02 - mm.tau_at(s) * 20.0).abs() < 1e-12);
        assert_eq!(m.color_at(s), mm.color_at(s));
    }
}

#[test]
fn degenerate_field_range_is_widened_for_presets() {
    let tf = preset("grayscale", &ctx((3.0, 3.0), None, 1.0))
        .expect("preset")
        .tf;
    assert_eq!(tf.color[0].0, 3.0 - 3e-3);
    assert_eq!(tf.color[1].0, 3.0 + 3e-3);
    let tf = preset("grayscale", &ctx((0.0, 0.0), None, 1.0))
        .expect("preset")
        .tf;
    assert_eq!((tf.color[0].0, tf.color[1].0), (-0.5, 0.5));
}

// ---- errors

#[test]
fn bad_files_give_errors_naming_file_and_problem() {
    let cases = [
        ("not_json.json", "not valid JSON at line 1, column"),
        ("nan.json", "NaN and Infinity are not JSON numbers"),
        ("missing_opacity.json", "opacity: missing"),
        ("missing_color.json", "color: missing"),
        (
            "arity.json",
            "color[1]: expected [s, r, g, b] (4 numbers), got 3 values",
        ),
        (
            "order.json",
            "opacity[3]: s = 0.2 is not greater than the previous 0.5",
        ),
        (
            "duplicate_s.json",
            "color[1]: s = 0 is not greater than the previous 0",
        ),
        ("negative_tau.json", "opacity[1]: tau = -0.5 is negative"),
        ("color_range.json", "color[0]: b = 255 is outside [0, 1]"),
        (
            "empty_color.json",
            "color: needs at least one control point",
        ),
        (
            "wrong_type.json",
            "opacity: expected an array, got a string",
        ),
        (
            "string_number.json",
            "opacity[0][1]: expected a number, got a string",
        ),
        ("neither.json", "neither the simple form"),
        ("top_level.json", "got a number"),
        ("empty_array.json", "an empty array of presets"),
        (
            "paraview_odd.json",
            "RGBPoints: has 7 numbers, not a multiple of 4",
        ),
        (
            "paraview_decreasing.json",
            "RGBPoints point 1: x = 0 is less than the previous 1",
        ),
        (
            "paraview_colorspace.json",
            "\"Lab/CIEDE2000\" is not supported",
        ),
        ("paraview_categorical.json", "categorical presets"),
        (
            "paraview_midpoint.json",
            "Points point 0: midpoint 1.5 is outside [0, 1]",
        ),
        (
            "paraview_negative.json",
            "Points point 0: opacity -0.1 is negative",
        ),
    ];
    let c = ctx((0.0, 1.0), None, 1.0);
    for (name, want) in cases {
        let path = data(&format!("bad/{name}"));
        let err = load_transfer_function(&path, &c)
            .expect_err(name)
            .to_string();
        assert!(err.contains(&path.display().to_string()), "{name}: {err}");
        assert!(err.contains(want), "{name}:\n  got  {err}\n  want {want}");
    }
    let missing = data("bad/no_such_file.json");
    let err = load_transfer_function(&missing, &c)
        .expect_err("missing")
        .to_string();
    assert!(err.contains("no_such_file.json: cannot read"), "{err}");
}

#[test]
fn bad_context_is_an_error() {
    let file = data("tf_cube.json");
    for range in [
        (1.0, 1.0),
        (2.0, 1.0),
        (f64::NAN, 1.0),
        (0.0, f64::INFINITY),
    ] {
        let err = load_transfer_function(&file, &ctx((0.0, 1.0), Some(range), 1.0))
            .expect_err("bad range");
        assert!(matches!(err, TfError::BadRange { .. }), "{err}");
        assert!(preset("viridis", &ctx((0.0, 1.0), Some(range), 1.0)).is_err());
    }
    let err = preset("viridis", &ctx((0.0, 1.0), None, 0.0)).expect_err("d0 = 0");
    assert!(err.to_string().contains("unit distance"), "{err}");
    let err = load_transfer_function(&data("paraview_sharp.json"), &ctx((0.0, 1.0), None, -1.0))
        .expect_err("d0 < 0");
    assert!(matches!(err, TfError::BadUnitDistance(_)));
    let err = preset("magma", &ctx((0.0, 1.0), None, 1.0))
        .expect_err("unknown")
        .to_string();
    assert!(
        err.contains("unknown preset \"magma\"") && err.contains("viridis"),
        "{err}"
    );
}
