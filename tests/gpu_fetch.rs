//! How the march reads the mesh (src/gpu/mesh_textures.rs): whole frames by texel fetches
//! equal those by buffer loads bit for bit, with the same counters — with skipping on
//! (the textures hold the masked neighbours) and after a TF change (they are copied
//! again), with skipping off, with the eye inside the mesh, and in parts (segment mode).
//! The automatic choice is texel fetches on lavapipe, where they measured faster.

mod support;

use tetcast::camera::Camera;
use tetcast::film::{compare, Image};
use tetcast::gpu::mesh_textures::MeshFetch;
use tetcast::gpu::partitioned::PartitionedRenderer;
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use tetcast::gpu::twin::skip::tf_hiding;
use tetcast::partition::{partition, Partitioner};

use support::{context, forebody_eye_inside, load_shared};

const SIZE: u32 = 64;

fn assert_same_bits(name: &str, texture: &Image, buffer: &Image) {
    let bits = |image: &Image| {
        let rgba: &[u8] = bytemuck::cast_slice(&image.rgba);
        let depth: &[u8] = bytemuck::cast_slice(&image.depth);
        [rgba.to_vec(), depth.to_vec()]
    };
    assert!(
        bits(texture) == bits(buffer),
        "{name}: texel fetches vs buffer loads: {}",
        compare(texture, buffer).unwrap()
    );
    assert!(
        texture.rgba.iter().any(|p| p[3] > 0.01),
        "{name}: an empty image proves nothing"
    );
}

/// One frame by each fetch; the renderer is left reading textures.
fn both(renderer: &mut GpuRenderer, camera: &Camera, name: &str) {
    let options = GpuRenderOptions::default();
    renderer.set_mesh_fetch(MeshFetch::Buffer).expect("buffer");
    let (buffer, buffer_stats) = renderer
        .render(camera, SIZE, SIZE, &options)
        .expect("frame");
    renderer
        .set_mesh_fetch(MeshFetch::Texture)
        .expect("texture");
    let (texture, stats) = renderer
        .render(camera, SIZE, SIZE, &options)
        .expect("frame");
    assert_same_bits(name, &texture, &buffer);
    assert_eq!(stats.tet_steps, buffer_stats.tet_steps, "{name}");
    assert_eq!(stats.entries, buffer_stats.entries, "{name}");
}

#[test]
fn texel_fetches_render_the_buffer_loads_bits() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let mut renderer =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    let lavapipe = renderer.context().info.device_type == wgpu::DeviceType::Cpu;
    let auto = if lavapipe {
        MeshFetch::Texture
    } else {
        MeshFetch::Buffer
    };
    assert_eq!(
        renderer.mesh_fetch(),
        auto,
        "auto: textures on lavapipe only"
    );
    both(&mut renderer, &s.camera, "demo view, skipping");
    both(
        &mut renderer,
        &forebody_eye_inside(),
        "eye inside, skipping",
    );
    // A new TF masks other neighbours: the textures must follow.
    let hide = tf_hiding(&s.mesh.tets, &s.field, &s.tf, 0.9);
    renderer.set_transfer_function(&hide);
    both(&mut renderer, &s.camera, "hide 90 %, skipping");
    renderer.set_skipping(false).expect("off");
    both(&mut renderer, &s.camera, "hide 90 %, no skipping");
}

/// A renderer keeps the frame of the size before (the viewer's preview and full size):
/// changing the fetch must not bring back a frame built for the other.
#[test]
fn changing_the_fetch_drops_the_spare_frame_too() {
    let s = load_shared("cube.vtu", "cam_cube.json", "tf_cube.json");
    let mut renderer =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    let options = GpuRenderOptions::default();
    for (first, second) in [
        (MeshFetch::Texture, MeshFetch::Buffer),
        (MeshFetch::Buffer, MeshFetch::Texture),
    ] {
        renderer.set_mesh_fetch(first).expect("first");
        renderer.render(&s.camera, 24, 24, &options).expect("small");
        let (before, _) = renderer.render(&s.camera, 32, 32, &options).expect("large");
        renderer.set_mesh_fetch(second).expect("second");
        // The 24² frame, kept as the spare, was built for `first`.
        renderer
            .render(&s.camera, 24, 24, &options)
            .expect("small again");
        let (after, _) = renderer
            .render(&s.camera, 32, 32, &options)
            .expect("large again");
        assert_same_bits(&format!("{first:?} then {second:?}"), &after, &before);
    }
}

#[test]
fn texel_fetches_render_the_buffer_loads_bits_in_parts() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let parts = partition(&s.mesh, &s.topology, 4, Partitioner::Metis, None).expect("parts");
    let mut renderer =
        PartitionedRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf, &parts)
            .expect("renderer");
    let options = GpuRenderOptions::default();
    for (name, camera) in [
        ("demo view", s.camera.clone()),
        ("eye inside", forebody_eye_inside()),
    ] {
        renderer.set_mesh_fetch(MeshFetch::Buffer).expect("buffer");
        let (buffer, buffer_stats) = renderer
            .render(&camera, SIZE, SIZE, &options)
            .expect("frame");
        renderer
            .set_mesh_fetch(MeshFetch::Texture)
            .expect("texture");
        assert_eq!(renderer.mesh_fetch(), MeshFetch::Texture);
        let (texture, stats) = renderer
            .render(&camera, SIZE, SIZE, &options)
            .expect("frame");
        assert_same_bits(name, &texture, &buffer);
        assert_eq!(stats.tet_steps(), buffer_stats.tet_steps(), "{name}");
    }
}

/// `tetcast bench skip` times both fetches side by side: the same image and steps, and
/// a cost per step in the table.
#[test]
fn bench_skip_reports_the_step_cost_of_both_fetches() {
    let dir = std::env::temp_dir().join(format!("tetcast-bench-skip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("skip.json");
    let scene = support::cube_scene();
    let out = support::stdout_of_success(
        std::process::Command::new(env!("CARGO_BIN_EXE_tetcast"))
            .args([
                "bench", "skip", "--scene", &scene, "--size", "32", "--frames", "1",
            ])
            .args(["--parts", "0", "--json", json.to_str().unwrap()]),
    );
    assert!(out.contains("ns/step"), "{out}");
    let all: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let steps = all["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 4, "{steps:?}");
    for pair in steps.chunks(2) {
        assert_eq!(pair[0]["mesh_fetch"], "buffer");
        assert_eq!(pair[1]["mesh_fetch"], "texture");
        assert_eq!(pair[0]["tet_steps"], pair[1]["tet_steps"], "{pair:?}");
        assert_eq!(pair[1]["max_abs"].as_f64(), Some(0.0), "{pair:?}");
        assert!(pair[1]["ns_per_step"].as_f64().unwrap() > 0.0, "{pair:?}");
    }
    // Skipping steps through fewer tets.
    assert!(steps[0]["tet_steps"].as_u64() <= steps[2]["tet_steps"].as_u64());
    // Three TFs × five configurations; without refinement every pixel is marched.
    let mechanisms = all["mechanisms"].as_array().unwrap();
    assert_eq!(mechanisms.len(), 15);
    for row in mechanisms {
        let marched = row["pixels_marched"].as_u64().unwrap();
        match row["refine"].as_bool().unwrap() {
            false => assert_eq!(marched, 32 * 32, "{row}"),
            true => assert!(marched <= 32 * 32, "{row}"),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
