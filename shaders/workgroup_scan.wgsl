//! Inclusive prefix sum over one workgroup (Hillis–Steele in workgroup memory), shared by
//! the passes that count and compact. Call it from uniform control flow only.

var<workgroup> scan_scratch: array<u32, WORKGROUP_SIZE>;

/// The sum of `value` over the threads 0..=local of the workgroup.
fn workgroup_inclusive_scan(local: u32, value: u32) -> u32 {
    scan_scratch[local] = value;
    workgroupBarrier();
    var sum = value;
    for (var offset = 1u; offset < WORKGROUP_SIZE; offset = offset << 1u) {
        if local >= offset {
            sum += scan_scratch[local - offset];
        }
        workgroupBarrier();
        scan_scratch[local] = sum;
        workgroupBarrier();
    }
    return sum;
}

/// The workgroup's total after `workgroup_inclusive_scan` (the last thread's sum); ends
/// with a barrier so the scratch can be reused.
fn workgroup_scan_total() -> u32 {
    let total = scan_scratch[WORKGROUP_SIZE - 1u];
    workgroupBarrier();
    return total;
}
