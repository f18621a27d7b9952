//! Deep compositing on the GPU, pass 2 of 3, after the entry scan over the per-pixel
//! segment counts: each appended segment moves to its pixel's range (cursors start at
//! the pixel's offset). CPU twin: `sort_segments` in src/composite/mod.rs (by pixel).

//!include common.wgsl
//!include segments_common.wgsl

/// Blocks over the segments appended this frame.
@group(0) @binding(0) var<uniform> params: BlockParams;
@group(0) @binding(1) var<storage, read> frame: array<FrameSegment>;
@group(0) @binding(2) var<storage, read_write> cursors: array<atomic<u32>>;
@group(0) @binding(3) var<storage, read_write> sorted: array<FrameSegment>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let k = block_index(workgroup_id, params.workgroups_x) * WORKGROUP_SIZE + local;
    if k >= params.item_count {
        return;
    }
    let s = frame[k];
    let at = atomicAdd(&cursors[s.pixel], 1u);
    if at < arrayLength(&sorted) {
        sorted[at] = s;
    }
}
