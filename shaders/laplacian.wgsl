// σ, variance of the Laplacian (docs/measures.md#frame-difficulty (§7)). Keep in sync with src/gpu/types.rs (ReduceParams,
// LaplacianOut, LAPLACIAN_*_WORKGROUP; checked by src/gpu/shader_tests.rs). Its CPU mirror is
// variance_of_laplacian in src/measures/cpu.rs (the same gray and reflect101).
//
// gray = (299 R + 587 G + 114 B + 500) / 1000 (exact integers); L = 3×3 [0 1 0; 1 −4 1; 0 1 0],
// BORDER_REFLECT_101. Pass 1 (`row_main`, one invocation per row, barrier-free) writes per row
// Σ (L + 1020) and Σ L² as u32 (exact for widths up to 4128); pass 2 (`finish_main`) adds the rows
// as 64-bit integers (two u32 words with carry). The host forms the variance in f64.

struct Params {
    // width, height, unused, unused
    counts: vec4<u32>,
}

@group(0) @binding(0) var color: texture_2d<f32>;
@group(0) @binding(1) var<storage, read_write> partials: array<u32>;
// u64 sums as (lo, hi) u32 words.
struct LaplacianOut {
    sum: vec2<u32>,
    sq: vec2<u32>,
}

@group(0) @binding(2) var<storage, read_write> results: LaplacianOut;
@group(0) @binding(3) var<uniform> params: Params;

fn reflect101(i: i32, n: i32) -> i32 {
    if (n == 1) {
        return 0;
    }
    if (i < 0) {
        return -i;
    }
    if (i >= n) {
        return 2 * n - 2 - i;
    }
    return i;
}

fn gray(c: i32, r: i32) -> i32 {
    let w = i32(params.counts.x);
    let h = i32(params.counts.y);
    let p = vec2<u32>(u32(reflect101(c, w)), u32(reflect101(r, h)));
    let v = vec3<u32>(round(textureLoad(color, p, 0).rgb * 255.0));
    return i32((299u * v.x + 587u * v.y + 114u * v.z + 500u) / 1000u);
}

@compute @workgroup_size(64)
fn row_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = i32(gid.x);
    if (gid.x >= params.counts.y) {
        return;
    }
    var sum = 0u;
    var sq = 0u;
    for (var c = 0; c < i32(params.counts.x); c++) {
        let l = gray(c - 1, r) + gray(c + 1, r) + gray(c, r - 1) + gray(c, r + 1) - 4 * gray(c, r);
        sum += u32(l + 1020);
        sq += u32(l * l);
    }
    partials[2u * gid.x] = sum;
    partials[2u * gid.x + 1u] = sq;
}

@compute @workgroup_size(2)
fn finish_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let f = gid.x;
    if (f >= 2u) {
        return;
    }
    var lo = 0u;
    var hi = 0u;
    for (var r = 0u; r < params.counts.y; r++) {
        let v = partials[2u * r + f];
        let next = lo + v;
        hi += select(0u, 1u, next < lo);
        lo = next;
    }
    if (f == 0u) {
        results.sum = vec2<u32>(lo, hi);
    } else {
        results.sq = vec2<u32>(lo, hi);
    }
}
