//! Compaction, step 2 of 3: one workgroup turns the per-block counts into exclusive
//! offsets (in place) and writes the grand total. Deterministic: a plain prefix sum, no
//! atomics. CPU twin: src/gpu/visible_faces.rs `cpu_compact`.

//!include common.wgsl
//!include workgroup_scan.wgsl

@group(0) @binding(0) var<uniform> params: BlockParams;
/// In: the count of each block. Out: the sum of the counts of the blocks before it.
@group(0) @binding(1) var<storage, read_write> block_sums: array<u32>;
/// Out: [0] the total count (later passes read it as an indirect argument).
@group(0) @binding(2) var<storage, read_write> total: array<u32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(local_invocation_index) local: u32) {
    var carry = 0u;
    for (var base = 0u; base < params.block_count; base += WORKGROUP_SIZE) {
        let block = base + local;
        var count = 0u;
        if block < params.block_count {
            count = block_sums[block];
        }
        let inclusive = workgroup_inclusive_scan(local, count);
        if block < params.block_count {
            block_sums[block] = carry + inclusive - count;
        }
        carry += workgroup_scan_total();
    }
    if local == 0u {
        total[0] = carry;
    }
}
