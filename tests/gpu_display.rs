//! The display pass (src/gpu/display.rs): its texture holds the PNG writer's bytes
//! exactly, for crafted values at every rounding tie and for a rendered frame.

mod support;

use support::{context, grid_shared, steep_tf};
use tetcast::camera::Camera;
use tetcast::film::{write_png, PngOptions};
use tetcast::gpu::display::{read_texture, to_u8_twin, upload_image, DisplayPass};
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use tetcast::mesh::generate::MeshKind;

/// Values around every tie k + ½ of x · 255, the ends, NaN, negatives and subnormals.
fn crafted_values() -> Vec<f32> {
    let mut values = vec![
        0.0,
        -0.0,
        -1.0,
        f32::NAN,
        f32::INFINITY,
        f32::MIN_POSITIVE,
        1e-40,
        1.0,
        1.5,
        0.999_999_9,
    ];
    for k in 0..255 {
        // Positive floats: one unit in the last place is one step of the bits.
        let tie = ((k as f32 + 0.5) / 255.0).to_bits();
        values.extend((tie - 3..=tie + 3).map(f32::from_bits));
    }
    values
}

#[test]
fn the_shader_rounds_like_the_png_writer_at_every_tie() {
    let ctx = context();
    let values = crafted_values();
    // Each value in r, g and b of its own pixel; 37 columns make rows unaligned to 256 B.
    let width = 37u32;
    let height = (values.len() as u32).div_ceil(width);
    let mut rgba = vec![[0f32; 4]; (width * height) as usize];
    for (p, &x) in rgba.iter_mut().zip(&values) {
        *p = [x, x, x, 1.0];
    }
    let buffer = ctx.storage_buffer("crafted", bytemuck::cast_slice(&rgba));
    let mut pass = DisplayPass::new(&ctx).expect("display pipeline");
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    let texture = pass
        .encode(&ctx, &mut encoder, &buffer, width, height)
        .expect("encode");
    ctx.submit_and_wait(encoder).expect("submit");
    let bytes = read_texture(&ctx, &texture).expect("read back");
    for (p, &x) in values.iter().enumerate() {
        let want = to_u8_twin(x);
        assert_eq!(
            &bytes[p * 4..p * 4 + 4],
            &[want, want, want, 255],
            "x = {x:e}"
        );
    }
}

#[test]
fn a_rendered_frame_shows_the_cli_png_bytes() {
    let ctx = context();
    let camera = Camera::orbit(glam::DVec3::ZERO, glam::DVec3::ONE, 30.0, 20.0);
    let s = grid_shared(MeshKind::Kuhn, 6, steep_tf(), camera);
    let mut renderer =
        GpuRenderer::new(ctx.clone(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    let (width, height) = (70, 45);
    let options = GpuRenderOptions::default();
    let (image, _) = renderer
        .render(&s.camera, width, height, &options)
        .expect("frame");
    renderer
        .render_on_device(&s.camera, width, height, &options, false)
        .expect("frame on the device");
    let (rgba, w, h) = renderer.frame_rgba().expect("a frame");
    assert_eq!((w, h), (width, height));
    let mut pass = DisplayPass::new(&ctx).expect("display pipeline");
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    let texture = pass
        .encode(&ctx, &mut encoder, rgba, width, height)
        .expect("encode");
    ctx.submit_and_wait(encoder).expect("submit");
    let shown = read_texture(&ctx, &texture).expect("read back");

    let dir = tetcast::film::test_output_dir();
    std::fs::create_dir_all(&dir).expect("test output folder");
    let path = dir.join("display-frame.png");
    write_png(&path, &image, &PngOptions::default(), &[]).expect("png");
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&path).expect("open png"),
    ));
    let mut reader = decoder.read_info().expect("png header");
    let mut png_bytes = vec![0; reader.output_buffer_size().expect("size")];
    reader.next_frame(&mut png_bytes).expect("png data");
    assert_eq!(shown.len(), png_bytes.len());
    let differing = shown.iter().zip(&png_bytes).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "bytes differing from the CLI's PNG");
    // Not a blank frame: the mesh is in view.
    assert!(shown.chunks(4).any(|p| p[..3] != [0, 0, 0]));
    // The host twin (images composited on the host, as the viewer's parts): the same
    // texture bytes.
    let uploaded = read_texture(&ctx, &upload_image(&ctx, &image)).expect("read back");
    assert!(
        uploaded == shown,
        "the host upload differs from the display pass"
    );
}
