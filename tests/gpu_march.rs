//! The GPU march (shaders/march.wgsl, `exact`, termination off) against its CPU twin and
//! the f64 reference, over entry lists built by the twin's raster and uploaded (so this
//! test is independent of the GPU raster): a Kuhn grid seen along an axis (rays along
//! edges and through vertices), the shared cube and the forebody. Counters must equal
//! the twin's, and no ray may hit the step cap. Every march runs twice, reading the mesh
//! from its buffers and from their texture copies (src/gpu/mesh_textures.rs): the two
//! must give the same bits. Prints march times (not asserted).

mod support;

use glam::DVec3;
use tetcast::camera::Camera;
use tetcast::film::{assert_images_close, compare, Image};
use tetcast::gpu::device::GpuContext;
use tetcast::gpu::march::{
    GpuEntryLists, GpuTf, MarchCounters, MarchMesh, MarchPass, MarchSettings,
};
use tetcast::gpu::mesh_textures::{MeshFetch, MeshTextures};
use tetcast::gpu::preintegrate::GpuPreintegratedTable;
use tetcast::gpu::twin::{Integrator, TwinOptions, TwinScene, TwinStats};
use tetcast::gpu::GpuMesh;
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::topology::Topology;

use support::{
    axis_camera, context, forebody_eye_inside, load_shared, reference, steep_tf, Shared,
};

/// The GPU issue's accuracy target for `exact`, termination off, against the reference.
const MIN_PSNR_DB: f64 = 60.0;
const MAX_ABS: f64 = 2e-3;
/// GPU against its twin: the same f32 arithmetic but for exp/log ulps and FMA.
const TWIN_PSNR_DB: f64 = 100.0;
const TWIN_MAX_ABS: f64 = 1e-4;

const OFF: TwinOptions = TwinOptions {
    integrator: Integrator::Exact,
    termination: 1.0,
};

/// One scene on the device and on the host.
struct GpuScene {
    twin: TwinScene,
    mesh: GpuMesh,
    tf: GpuTf,
}

impl GpuScene {
    fn new(ctx: &GpuContext, s: &Shared) -> Self {
        let twin = TwinScene::new(&s.mesh, &s.topology, &s.field, &s.tf);
        let mesh = GpuMesh::from_arrays(ctx, &twin.arrays).expect("fits the device");
        let tf = GpuTf::new(ctx, &twin.tf);
        Self { twin, mesh, tf }
    }
}

struct Marched {
    gpu: Image,
    counters: MarchCounters,
    twin: Image,
    stats: TwinStats,
}

/// The GPU march and the twin's on the twin's entry lists (each GPU march runs twice: a
/// warm-up that compiles the pipeline, then the one read back), by buffer loads and by
/// texel fetches, which must agree bit for bit.
fn march(
    ctx: &GpuContext,
    scene: &GpuScene,
    camera: &Camera,
    size: u32,
    opts: TwinOptions,
) -> Marched {
    let frame = scene.twin.prepare(camera, size, size);
    let lists = GpuEntryLists::upload(ctx, &frame.entries);
    let textures = MeshTextures::new(ctx, &scene.mesh);
    let dt = opts.integrator.step_parameter(scene.twin.base_dt);
    let settings = MarchSettings {
        integrator: opts.integrator,
        dt,
        termination: opts.termination,
        step_cap: scene.twin.step_cap,
    };
    let run = |fetch: MeshFetch| {
        let pass = MarchPass::new(ctx, size, size, fetch).expect("march pass");
        let mesh = MarchMesh {
            buffers: &scene.mesh,
            textures: (fetch == MeshFetch::Texture).then_some(&textures),
        };
        pass.set_frame(ctx, &frame.camera, &scene.tf, frame.eye, &settings)
            .expect("march pipeline");
        // Warm-up (pipeline compile on first dispatch).
        pass.run(ctx, mesh, &scene.tf, &lists).expect("march");
        pass.run(ctx, mesh, &scene.tf, &lists).expect("march");
        let image = pass.read_image(ctx).expect("image");
        (image, pass.read_counters(ctx).expect("counters"))
    };
    let (gpu, counters) = run(MeshFetch::Buffer);
    let (fetched, fetched_counters) = run(MeshFetch::Texture);
    assert!(
        bits(&gpu.rgba) == bits(&fetched.rgba) && bits(&gpu.depth) == bits(&fetched.depth),
        "texel fetches vs buffer loads: {}",
        compare(&fetched, &gpu).unwrap()
    );
    assert_eq!(counters, fetched_counters, "texel fetches vs buffer loads");
    let (twin, stats) = scene.twin.march(&frame, &opts);
    Marched {
        gpu,
        counters,
        twin,
        stats,
    }
}

fn bits<T: bytemuck::Pod>(values: &[T]) -> &[u8] {
    bytemuck::cast_slice(values)
}

/// GPU vs twin (≥ 100 dB), GPU vs reference (the target), counters vs twin.
fn check(name: &str, ctx: &GpuContext, s: &Shared, camera: &Camera, size: u32) {
    let scene = GpuScene::new(ctx, s);
    let m = march(ctx, &scene, camera, size, OFF);
    let reference = reference(s, camera, size);
    eprintln!(
        "{name}: GPU vs twin {}; GPU vs reference {}; twin vs reference {}",
        compare(&m.gpu, &m.twin).unwrap(),
        compare(&m.gpu, &reference).unwrap(),
        compare(&m.twin, &reference).unwrap()
    );
    eprintln!("{name}: GPU {:?}; twin {:?}", m.counters, m.stats);
    assert_images_close(
        &format!("{name}-vs-twin"),
        &m.gpu,
        &m.twin,
        TWIN_PSNR_DB,
        TWIN_MAX_ABS,
    );
    assert_images_close(
        &format!("{name}-vs-reference"),
        &m.gpu,
        &reference,
        MIN_PSNR_DB,
        MAX_ABS,
    );
    let c = m.counters;
    assert_eq!(c.step_cap_hits, 0, "{name}: step cap hit");
    assert_eq!(
        (c.rays, c.starts),
        (m.stats.rays, m.stats.entries),
        "{name}"
    );
    // Decisions at exact ties are the same bits; elsewhere rounding may differ by an ulp.
    let tolerance = m.stats.tet_steps / 10_000 + 2;
    assert!(
        c.tet_steps.abs_diff(m.stats.tet_steps) <= tolerance,
        "{name}: GPU {c:?} vs twin {:?}",
        m.stats
    );
}

#[test]
fn kuhn_grid_seen_along_an_axis_matches_twin_and_reference() {
    let ctx = context();
    let (forward, up) = (DVec3::NEG_Z, DVec3::Y);
    let mesh = generate(&GridParams::new(MeshKind::Kuhn, [8, 8, 8])).expect("grid");
    let topology = Topology::build(&mesh);
    let field = mesh.field("radial").expect("radial").values.clone();
    let s = Shared {
        mesh,
        topology,
        field,
        tf: steep_tf(),
        camera: axis_camera(forward, up),
    };
    check("gpu-march-kuhn-axis", &ctx, &s, &s.camera, 64);
}

#[test]
fn shared_cube_matches_twin_and_reference() {
    let ctx = context();
    let s = load_shared("cube.vtu", "cam_cube.json", "tf_cube.json");
    check("gpu-march-cube", &ctx, &s, &s.camera, 96);
}

#[test]
fn forebody_matches_twin_and_reference() {
    let ctx = context();
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    check("gpu-march-forebody", &ctx, &s, &s.camera, 96);
}

/// GPU vs twin only, for what the views above leave out: the eye inside the mesh (every
/// ray also starts in the eye's tet), `near` cutting the mesh, early termination (at
/// 0.2, which its rays reach) and the `Fixed` integrator; the eye-inside view also
/// against the reference.
#[test]
fn eye_inside_near_cut_termination_and_fixed_match_the_twin() {
    let ctx = context();
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let mut scene = GpuScene::new(&ctx, &s);
    // The preintegrated view's table, built on the device in the twin's layout.
    let layout = scene.twin.preintegrated_table(32).layout;
    scene
        .tf
        .ensure_preintegrated(&ctx, layout)
        .expect("preintegration table");
    let inside = forebody_eye_inside();
    let near = Camera {
        clipping_range: (4.5, f64::INFINITY),
        ..s.camera.clone()
    };
    // The forebody's view never reaches the default 0.999; a low threshold makes rays stop.
    let on = TwinOptions {
        termination: 0.2,
        ..OFF
    };
    let fixed = TwinOptions {
        integrator: Integrator::Fixed { dt_scale: 1.0 },
        ..OFF
    };
    let adaptive = TwinOptions {
        integrator: Integrator::Adaptive { dt_scale: 1.0 },
        ..OFF
    };
    let preintegrated = TwinOptions {
        integrator: Integrator::Preintegrated { size: 32 },
        ..OFF
    };
    let views = [
        ("eye-inside", &inside, OFF),
        ("near-cut", &near, OFF),
        ("termination", &s.camera, on),
        ("fixed", &s.camera, fixed),
        ("adaptive", &s.camera, adaptive),
        ("adaptive-eye-inside", &inside, adaptive),
        ("preintegrated", &s.camera, preintegrated),
    ];
    for (name, camera, opts) in views {
        let name = format!("gpu-march-forebody-{name}");
        let m = march(&ctx, &scene, camera, 64, opts);
        eprintln!(
            "{name}: GPU vs twin {}; GPU {:?}; twin {:?}",
            compare(&m.gpu, &m.twin).unwrap(),
            m.counters,
            m.stats
        );
        assert_images_close(&name, &m.gpu, &m.twin, TWIN_PSNR_DB, TWIN_MAX_ABS);
        assert_eq!(m.counters.step_cap_hits, 0, "{name}");
        assert_eq!(
            (m.counters.rays, m.counters.starts),
            (m.stats.rays, m.stats.entries),
            "{name}"
        );
        let tolerance = m.stats.tet_steps / 10_000 + 2;
        assert!(
            m.counters.tet_steps.abs_diff(m.stats.tet_steps) <= tolerance,
            "{name}"
        );
        if name.ends_with("eye-inside") {
            assert!(m.counters.rays == 64 * 64 && m.counters.starts >= m.counters.rays);
            let reference = reference(&s, camera, 64);
            eprintln!(
                "{name}: GPU vs reference {}",
                compare(&m.gpu, &reference).unwrap()
            );
            assert_images_close(
                &format!("{name}-vs-reference"),
                &m.gpu,
                &reference,
                MIN_PSNR_DB,
                MAX_ABS,
            );
        }
    }
}

#[test]
fn the_preintegration_table_built_on_the_device_equals_its_twin() {
    let ctx = context();
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let scene = GpuScene::new(&ctx, &s);
    let twin = scene.twin.preintegrated_table(32);
    let gpu = GpuPreintegratedTable::compute_values(&ctx, &scene.tf, twin.layout).expect("build");
    assert_eq!(gpu.len(), twin.values.len());
    let mut worst = (0.0f32, 0);
    for (k, (g, t)) in gpu.iter().zip(&twin.values).enumerate() {
        for c in 0..4 {
            let err = (g[c] - t[c]).abs() / t[c].abs().max(1.0);
            if err > worst.0 {
                worst = (err, k);
            }
        }
    }
    let k = worst.1;
    assert!(
        worst.0 < 1e-4,
        "entry {k}: GPU {:?} vs twin {:?}",
        gpu[k],
        twin.values[k]
    );
}
