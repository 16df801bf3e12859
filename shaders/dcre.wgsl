// DCRE (docs/measures.md#dcre (§4)), f32 with the official evaluation's semantics, batched over items.
// Keep in sync with src/gpu/types.rs (DcreItemGpu, ReduceParams, DcreOut, DCRE_*_WORKGROUP; checked
// by src/gpu/shader_tests.rs). `Item` and `pixel_error` come from dcre_pixel.wgsl, prepended by
// src/gpu/shaders.rs (shared with dcre_map.wgsl).
//
// Pass 1 writes one (sum, count) partial per (item, row): `row_main` has one invocation per row
// looping over its columns (barrier-free; fast on lavapipe), `tree_main` one 256-wide workgroup per
// row with a shared-memory tree reduction (the usual GPU shape). Pass 2 (`finish_main`) combines an
// item's row partials with a compensated (Kahan) f32 sum; the host adds hi + lo in f64.
//
// Pass 1 may visit a subset of the rows: rows `offset + i * stride` (`params.counts.z`, `.w`), the
// partial of the i-th at `item * rows + i`. The brute force runs stride 1, offset 0; the pruned
// pose novelty search (src/measures/prune.rs) runs the same pipeline over an interleaved row order,
// so every row partial of a candidate has the brute force's bits.

struct Params {
    // number of items in this dispatch, partial rows per item, row stride, row offset (pass 1)
    counts: vec4<u32>,
}

struct Out {
    sum: f32,
    comp: f32,
    count: u32,
    pad: u32,
}

@group(0) @binding(0) var<storage, read> items: array<Item>;
@group(0) @binding(1) var<storage, read> depths: array<f32>;
@group(0) @binding(2) var<storage, read_write> partial_sum: array<f32>;
@group(0) @binding(3) var<storage, read_write> partial_count: array<u32>;
@group(0) @binding(4) var<storage, read_write> results: array<Out>;
@group(0) @binding(5) var<uniform> params: Params;

@compute @workgroup_size(64)
fn row_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let item = gid.y;
    let r = params.counts.w + gid.x * params.counts.z;
    let it = items[item];
    if (gid.x >= params.counts.y || r >= it.dims.w) {
        return;
    }
    let base = it.dims.x + r * it.dims.y;
    var sum = 0.0;
    var n = 0u;
    for (var c = 0u; c < it.dims.z; c++) {
        let z = depths[base + c];
        if (z != 0.0) {
            sum += pixel_error(it, c, r, z);
            n += 1u;
        }
    }
    let at = item * params.counts.y + gid.x;
    partial_sum[at] = sum;
    partial_count[at] = n;
}

const TREE: u32 = 256u;
var<workgroup> tree_sum: array<f32, 256>;
var<workgroup> tree_count: array<u32, 256>;

@compute @workgroup_size(256)
fn tree_main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let item = wid.y;
    let r = params.counts.w + wid.x * params.counts.z;
    let it = items[item];
    // Rows past this item's height do no work but still take part in the barriers.
    let width = select(0u, it.dims.z, r < it.dims.w);
    let base = it.dims.x + r * it.dims.y;
    var sum = 0.0;
    var n = 0u;
    for (var c = lid; c < width; c += TREE) {
        let z = depths[base + c];
        if (z != 0.0) {
            sum += pixel_error(it, c, r, z);
            n += 1u;
        }
    }
    tree_sum[lid] = sum;
    tree_count[lid] = n;
    workgroupBarrier();
    for (var s = TREE / 2u; s > 0u; s >>= 1u) {
        if (lid < s) {
            tree_sum[lid] += tree_sum[lid + s];
            tree_count[lid] += tree_count[lid + s];
        }
        workgroupBarrier();
    }
    if (lid == 0u && r < it.dims.w) {
        let at = item * params.counts.y + wid.x;
        partial_sum[at] = tree_sum[0];
        partial_count[at] = tree_count[0];
    }
}

@compute @workgroup_size(64)
fn finish_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let item = gid.x;
    if (item >= params.counts.x) {
        return;
    }
    let rows = items[item].dims.w;
    var s = 0.0;
    var comp = 0.0;
    var n = 0u;
    for (var r = 0u; r < rows; r++) {
        let at = item * params.counts.y + r;
        // Kahan: s + comp carries the sum to about f32 precision squared.
        let y = partial_sum[at] - comp;
        let t = s + y;
        comp = (t - s) - y;
        s = t;
        n += partial_count[at];
    }
    results[item] = Out(s, -comp, n, 0u);
}
