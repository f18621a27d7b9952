//! Dynamic balancing (src/balance/dynamic.rs) on lavapipe: a part cast as several runs
//! of rows gives the same segments, bit for bit, and the same steps as the part cast
//! whole; the march's per-band steps add up to its total and predict each run exactly;
//! and `render --balance dynamic` over a sequence keeps the image of `--balance none`
//! bit for bit while its work-counter imbalance is lower.

mod support;

use tetcast::balance::dynamic::Task;
use tetcast::gpu::march::STEP_BANDS;
use tetcast::gpu::partitioned::{PartRows, PartitionedRenderer};
use tetcast::gpu::renderer::GpuRenderOptions;
use tetcast::gpu::twin::Integrator;
use tetcast::partition::{partition, Partitioner};

use support::{context, forebody_eye_inside, load_shared};

const OFF: GpuRenderOptions = GpuRenderOptions {
    integrator: Integrator::Exact,
    termination: 1.0,
};

#[test]
fn runs_of_rows_cast_the_part_frame_exactly() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let parts = partition(&s.mesh, &s.topology, 4, Partitioner::Metis, None).expect("partition");
    let mut renderer =
        PartitionedRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf, &parts)
            .expect("partitioned renderer");
    // 40 rows: fewer than the bands, so some bands hold no row.
    let (width, height) = (48, 40);
    let cuts = [0, 17, 70, 71, STEP_BANDS];
    for (view, camera) in [
        ("demo", s.camera.clone()),
        ("eye inside", forebody_eye_inside()),
    ] {
        let (whole, whole_stats) = renderer
            .render(&camera, width, height, &OFF)
            .expect("frame");
        let mut tasks = Vec::new();
        let mut runs = Vec::new();
        for part in 0..4 {
            for w in cuts.windows(2) {
                let t = Task {
                    rank: 0,
                    part,
                    bands: w[0]..w[1],
                };
                tasks.push(t.part_rows(height));
                runs.push(t);
            }
        }
        // Parts interleaved: part 3's rows before part 0's.
        tasks.reverse();
        runs.reverse();
        let (split, stats) = renderer
            .render_tasks(&camera, width, height, &OFF, &tasks)
            .expect("frame in runs");
        let bits = |i: &tetcast::film::Image| -> Vec<u32> {
            let rgba = i.rgba.iter().flatten().map(|v| v.to_bits());
            rgba.chain(i.depth.iter().map(|d| d.to_bits())).collect()
        };
        assert!(bits(&split) == bits(&whole), "{view}: images differ");
        assert!(whole.rgba.iter().any(|p| p[3] > 0.0), "{view}: empty image");
        for (k, (a, b)) in whole_stats.parts.iter().zip(&stats.parts).enumerate() {
            assert_eq!(a.tet_steps, b.tet_steps, "{view} part {k}");
            assert_eq!(a.band_steps, b.band_steps, "{view} part {k}");
            let bands: u64 = a.band_steps.0.iter().map(|&v| v as u64).sum();
            assert_eq!(bands, a.tet_steps, "{view} part {k}: bands add up");
        }
        // One list build per part cast: its later tasks march the first one's lists.
        for (k, p) in stats.parts.iter().enumerate() {
            assert_eq!(p.list_builds, u64::from(!p.culled), "{view} part {k}");
        }
        for (t, st) in runs.iter().zip(&stats.tasks) {
            let predicted: u64 = whole_stats.parts[t.part].band_steps.0[t.bands.clone()]
                .iter()
                .map(|&v| v as u64)
                .sum();
            assert_eq!(st.tet_steps, predicted, "{view} {t:?}");
        }
        println!(
            "{view}: {} tasks, {} steps, bit-identical",
            tasks.len(),
            whole_stats.tet_steps()
        );
    }
    // Lists in tiles (an entry buffer too small for one window) are built per task and
    // still give the same bits.
    let camera = s.camera.clone();
    let (whole, _) = renderer
        .render(&camera, width, height, &OFF)
        .expect("frame");
    renderer
        .set_entry_limit(width, height, 4096)
        .expect("entry limit");
    let tasks: Vec<PartRows> = (0..4)
        .flat_map(|part| {
            cuts.windows(2).map(move |w| {
                Task {
                    rank: 0,
                    part,
                    bands: w[0]..w[1],
                }
                .part_rows(height)
            })
        })
        .collect();
    let (tiled, stats) = renderer
        .render_tasks(&camera, width, height, &OFF, &tasks)
        .expect("tiled frame in runs");
    assert!(
        stats.parts.iter().any(|p| p.entry_tiles > p.list_builds),
        "no part needed tiles: {:?}",
        stats
            .parts
            .iter()
            .map(|p| p.entry_tiles)
            .collect::<Vec<_>>()
    );
    let bits = |i: &tetcast::film::Image| -> Vec<u32> {
        let rgba = i.rgba.iter().flatten().map(|v| v.to_bits());
        rgba.chain(i.depth.iter().map(|d| d.to_bits())).collect()
    };
    assert!(bits(&tiled) == bits(&whole), "tiled runs: images differ");
    renderer
        .set_entry_limit(width, height, u64::MAX)
        .expect("entry limit");
    // A run of rows in no band's rows casts nothing.
    let empty = PartRows {
        part: 0,
        rows: Some((5, 5)),
    };
    let (image, stats) = renderer
        .render_tasks(&s.camera, width, height, &OFF, &[empty])
        .expect("empty run");
    assert_eq!(stats.tet_steps(), 0);
    assert!(image.rgba.iter().all(|p| p[3] == 0.0));
}

#[test]
fn dynamic_balancing_keeps_the_image_and_lowers_the_imbalance() {
    let dir = std::env::temp_dir().join(format!("tetcast-dynamic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |balance: &str| -> (serde_json::Value, tetcast::film::Image) {
        let (stats, out) = (
            dir.join(format!("{balance}.json")),
            dir.join(format!("{balance}.exr")),
        );
        support::stdout_of_success(
            support::render_forebody()
                .args(["--size", "64x64", "--partitions", "4", "--balance", balance])
                .args(["--frames", "orbit:3,zoom:3", "--termination", "1"])
                .args(["--no-cache", "--stats"])
                .arg(&stats)
                .arg("-o")
                .arg(&out),
        );
        let s = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        (s, tetcast::film::read_image(&out).unwrap().0)
    };
    let (none, none_image) = run("none");
    let (dynamic, image) = run("dynamic");
    assert_eq!(dynamic["balance"], "dynamic");
    assert_eq!(dynamic["ranks"].as_array().unwrap().len(), 4);
    let bits = |i: &tetcast::film::Image| -> Vec<u32> {
        let rgba = i.rgba.iter().flatten().map(|v| v.to_bits());
        rgba.chain(i.depth.iter().map(|d| d.to_bits())).collect()
    };
    assert!(bits(&image) == bits(&none_image), "the last frame differs");
    let frames = |s: &serde_json::Value| s["frames"].as_array().unwrap().clone();
    let value = |f: &serde_json::Value, key: &str| f[key].as_f64().unwrap();
    for (k, (a, b)) in frames(&none).iter().zip(&frames(&dynamic)).enumerate() {
        // The same rays through the same parts: the same steps, the pilot's apart.
        let cast = value(b, "tet_steps_total") - value(b, "pilot_tet_steps");
        assert_eq!(value(a, "tet_steps_total"), cast, "frame {k}");
        assert_eq!(value(b, "pilot_tet_steps") > 0.0, k == 0, "frame {k}: {b}");
        assert!(value(b, "tasks") >= 4.0, "frame {k}: {b}");
    }
    let (i_none, i_dynamic) = (
        value(&none["summary"], "imbalance_steps"),
        value(&dynamic["summary"], "imbalance_steps"),
    );
    println!("imbalance (steps): none {i_none:.3}, dynamic {i_dynamic:.3}");
    assert!(
        i_dynamic < 0.5 * i_none,
        "none {i_none}, dynamic {i_dynamic}"
    );
    assert_eq!(
        dynamic["imbalance_steps"],
        dynamic["summary"]["imbalance_steps"]
    );
}
