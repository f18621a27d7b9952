//! Deep compositing on the GPU, pass 1 of 3, once per part and entry window after the
//! part's march: each pixel of the window appends its live segment slots (the eye slot,
//! then one per entry, march.wgsl `write_segment`) to the frame's segment buffer and
//! counts them per pixel, so no segment leaves the device. The append order depends on
//! the atomics; segments_composite.wgsl sorts each pixel's segments by a total order.
//! CPU twin: the readback loop of src/gpu/renderer.rs `render_segments`.

//!include common.wgsl
//!include segments_common.wgsl

/// Blocks over the image's pixels.
@group(0) @binding(0) var<uniform> params: BlockParams;
@group(0) @binding(1) var<uniform> gather: SegmentGather;
/// The part's entry window and list offsets (src/gpu/entries.rs).
@group(0) @binding(2) var<uniform> window: EntryWindow;
@group(0) @binding(3) var<storage, read> offsets: array<u32>;
/// The part's segment slots: (r, g, b, alpha), (t_in, t_out, optical depth, live).
@group(0) @binding(4) var<storage, read> slots: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> frame: array<FrameSegment>;
/// [0]: segments appended so far this frame; [1]: appends that found no room (the host
/// sizes `frame` so that none do).
@group(0) @binding(6) var<storage, read_write> cursor: array<atomic<u32>, 2>;
@group(0) @binding(7) var<storage, read_write> counts: array<atomic<u32>>;

fn take(pixel: u32, slot: u32, place: u32) {
    let colour = slots[2u * slot];
    let span = slots[2u * slot + 1u];
    if span.w == 0.0 {
        return;
    }
    let at = atomicAdd(&cursor[0], 1u);
    if at >= arrayLength(&frame) {
        atomicAdd(&cursor[1], 1u);
        return;
    }
    frame[at] = FrameSegment(colour, span.x, span.y, pixel, (gather.part << SEGMENT_SLOT_BITS) | place);
    atomicAdd(&counts[pixel], 1u);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    // The dispatch covers the window only: its blocks count from its first pixel.
    let pixel = window.pixel_begin + block_index(workgroup_id, params.workgroups_x) * WORKGROUP_SIZE + local;
    if pixel >= params.item_count || pixel < window.pixel_begin || pixel >= window.pixel_end {
        return;
    }
    var place = 0u;
    if gather.has_eye != 0u {
        take(pixel, gather.eye_base + pixel - window.pixel_begin, place);
        place++;
    }
    let end = offsets[pixel + 1u];
    for (var e = offsets[pixel]; e < end; e++) {
        take(pixel, e - window.entry_base, place);
        place++;
    }
}
