//! The device opens in CI (lavapipe there, a hardware adapter where one exists): never
//! skipped, the adapter printed, the requested limits in force, and a compute round
//! trip through the helpers every pass uses.

use tetcast::gpu::device::{ensure_runtime_dir, GpuContext, GpuError, STORAGE_BUFFERS_PER_STAGE};
use tetcast::gpu::shaders;

fn context() -> GpuContext {
    ensure_runtime_dir();
    match GpuContext::new(None) {
        Ok(ctx) => ctx,
        // A missing adapter is a failure, never a skip.
        Err(e) => panic!("no GPU context: {e}"),
    }
}

#[test]
fn context_opens_with_the_adapters_storage_limits() {
    let ctx = context();
    println!("adapter: {}", ctx.describe());
    println!("{:#?}", ctx.info);
    let adapter = ctx.adapter.limits();
    println!(
        "max_storage_buffer_binding_size {} B, max_buffer_size {} B, \
         max_storage_buffers_per_shader_stage {}",
        ctx.limits.max_storage_buffer_binding_size,
        ctx.limits.max_buffer_size,
        ctx.limits.max_storage_buffers_per_shader_stage
    );
    assert_eq!(ctx.info.backend, wgpu::Backend::Vulkan);
    assert_eq!(
        ctx.limits.max_storage_buffer_binding_size,
        adapter.max_storage_buffer_binding_size
    );
    assert_eq!(
        ctx.device.limits().max_storage_buffer_binding_size,
        adapter.max_storage_buffer_binding_size
    );
    assert_eq!(ctx.limits.max_buffer_size, adapter.max_buffer_size);
    assert!(ctx.limits.max_storage_buffers_per_shader_stage >= STORAGE_BUFFERS_PER_STAGE);
    if ctx.info.device_type == wgpu::DeviceType::Cpu {
        assert!(
            ctx.info.name.to_lowercase().contains("llvmpipe"),
            "CPU adapter {}",
            ctx.info.name
        );
    }
}

#[test]
fn an_unknown_adapter_name_lists_the_available_ones() {
    ensure_runtime_dir();
    let err = GpuContext::new(Some("no-such-adapter-anywhere"))
        .err()
        .expect("no adapter has that name");
    let GpuError::NoMatchingAdapter { available, .. } = &err else {
        panic!("{err}")
    };
    assert!(!available.is_empty(), "{err}");
    println!("{err}");
}

#[test]
fn adapter_name_selects_by_substring() {
    let ctx = context();
    let part = ctx.info.name[..ctx.info.name.len().min(4)].to_uppercase();
    let again = GpuContext::new(Some(&part)).expect("the same adapter again");
    assert!(again.info.name.to_uppercase().contains(&part));
}

const DOUBLE: &str = "//! Test kernel: doubles every value.
//!include common.wgsl
@group(0) @binding(0) var<storage, read_write> values: array<u32>;
@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < arrayLength(&values) {
        values[id.x] = 2u * values[id.x];
    }
}
";

#[test]
fn compute_round_trip_doubles_an_array() {
    let ctx = context();
    let source = shaders::resolve_source(DOUBLE).expect("resolves");
    let pipeline = ctx
        .compute_pipeline_from_source("double", &source)
        .expect("pipeline");
    let input: Vec<u32> = (0..1000u32).map(|i| i * 7 + 3).collect();
    let buffer = ctx.storage_buffer("values", bytemuck::cast_slice(&input));
    let group = ctx.bind_group("double", &pipeline, &[&buffer]);
    let [x, y] = ctx.dispatch_grid("double", 4).expect("fits");
    let mut encoder = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
    {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.dispatch_workgroups(x, y, 1);
    }
    ctx.submit_and_wait(encoder).expect("submitted");
    let output = ctx
        .read_u32s("values", &buffer, input.len())
        .expect("read back");
    let expected: Vec<u32> = input.iter().map(|v| 2 * v).collect();
    assert_eq!(output, expected);
}

#[test]
fn an_invalid_pipeline_is_an_error_not_a_panic() {
    let ctx = context();
    let err = ctx
        .compute_pipeline_from_source(
            "broken",
            "@compute @workgroup_size(1) fn main() { let x: u32 = 1.5; }",
        )
        .expect_err("invalid WGSL");
    assert!(matches!(err, GpuError::Pipeline { .. }), "{err}");
    println!("{err}");
}
