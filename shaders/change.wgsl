// Scene change sums (docs/measures.md#scene-change (§6)) of two renders from one pose: colour a/b (Rgba8Unorm), depth a/b
// (R32Float), ids a/b (R32Uint). Keep in sync with src/gpu/types.rs (ReduceParams, ChangeOut,
// CHANGE_FIELDS, CHANGE_*_WORKGROUP) and src/gpu/shaders.rs; src/gpu/shader_tests.rs checks them.
//
// Pass 1 (`row_main`, one invocation per row, barrier-free) writes FIELDS u32 per row:
//   0..2  Σ a_c        3..5  Σ b_c        6  Σ a²      7  Σ b²      8  Σ a·b     9  Σ (a − b)²
//   (colour channels c = R, G, B as integers 0..255; 6..9 summed over the three channels)
//   10 #pixels with both ids ≠ 0     11 #those with different ids
//   12 #pixels with both depths > 0  13 Σ |D_a − D_b| over those (f32 bits)
// All integer row sums are exact for widths up to 16384 (3·w·255² < 2³²). Pass 2 (`finish_main`, one invocation
// per field) adds the rows exactly as 64-bit integers (two u32 words with carry), field 13 with a
// compensated f32 sum, into the named fields of ChangeOut. (lavapipe's compiler folds the
// compensation away: there field 13 is a plain f32 sum of the rows, which the CPU path of
// src/measures/change.rs, `change_of_images`, reproduces bit for bit.)

const FIELDS: u32 = 14u;

struct Params {
    // width, height, unused, unused
    counts: vec4<u32>,
}

@group(0) @binding(0) var color_a: texture_2d<f32>;
@group(0) @binding(1) var color_b: texture_2d<f32>;
@group(0) @binding(2) var depth_a: texture_2d<f32>;
@group(0) @binding(3) var depth_b: texture_2d<f32>;
@group(0) @binding(4) var ids_a: texture_2d<u32>;
@group(0) @binding(5) var ids_b: texture_2d<u32>;
@group(0) @binding(6) var<storage, read_write> partials: array<u32>;
// Integer sums are u64 as (lo, hi) u32 words.
struct ChangeOut {
    sum_a: array<vec2<u32>, 3>,
    sum_b: array<vec2<u32>, 3>,
    sq_a: vec2<u32>,
    sq_b: vec2<u32>,
    cross: vec2<u32>,
    sqdiff: vec2<u32>,
    both_ids: vec2<u32>,
    diff_ids: vec2<u32>,
    both_depth: vec2<u32>,
    // Σ |D_a − D_b| (metres) as a compensated pair hi, lo.
    depth_sum: vec2<f32>,
}

@group(0) @binding(7) var<storage, read_write> results: ChangeOut;
@group(0) @binding(8) var<uniform> params: Params;

fn rgb(t: texture_2d<f32>, p: vec2<u32>) -> vec3<u32> {
    return vec3<u32>(round(textureLoad(t, p, 0).rgb * 255.0));
}

@compute @workgroup_size(64)
fn row_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = gid.x;
    if (r >= params.counts.y) {
        return;
    }
    var sa = vec3<u32>(0u);
    var sb = vec3<u32>(0u);
    var sqa = 0u;
    var sqb = 0u;
    var cross = 0u;
    var sqd = 0u;
    var both_ids = 0u;
    var diff_ids = 0u;
    var both_depth = 0u;
    var dsum = 0.0;
    for (var c = 0u; c < params.counts.x; c++) {
        let p = vec2<u32>(c, r);
        let a = rgb(color_a, p);
        let b = rgb(color_b, p);
        sa += a;
        sb += b;
        sqa += dot(a, a);
        sqb += dot(b, b);
        cross += dot(a, b);
        let d = vec3<i32>(a) - vec3<i32>(b);
        sqd += u32(dot(d, d));
        let la = textureLoad(ids_a, p, 0).r;
        let lb = textureLoad(ids_b, p, 0).r;
        if (la != 0u && lb != 0u) {
            both_ids += 1u;
            diff_ids += select(0u, 1u, la != lb);
        }
        let za = textureLoad(depth_a, p, 0).r;
        let zb = textureLoad(depth_b, p, 0).r;
        if (za > 0.0 && zb > 0.0) {
            both_depth += 1u;
            dsum += abs(za - zb);
        }
    }
    let at = r * FIELDS;
    partials[at + 0u] = sa.x;
    partials[at + 1u] = sa.y;
    partials[at + 2u] = sa.z;
    partials[at + 3u] = sb.x;
    partials[at + 4u] = sb.y;
    partials[at + 5u] = sb.z;
    partials[at + 6u] = sqa;
    partials[at + 7u] = sqb;
    partials[at + 8u] = cross;
    partials[at + 9u] = sqd;
    partials[at + 10u] = both_ids;
    partials[at + 11u] = diff_ids;
    partials[at + 12u] = both_depth;
    partials[at + 13u] = bitcast<u32>(dsum);
}

// Field `f` of the partials summed over the rows as a 64-bit integer (lo, hi).
fn sum_u64(f: u32) -> vec2<u32> {
    var lo = 0u;
    var hi = 0u;
    for (var r = 0u; r < params.counts.y; r++) {
        let v = partials[r * FIELDS + f];
        let next = lo + v;
        hi += select(0u, 1u, next < lo);
        lo = next;
    }
    return vec2<u32>(lo, hi);
}

@compute @workgroup_size(16)
fn finish_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let f = gid.x;
    switch f {
        case 0u, 1u, 2u: { results.sum_a[f] = sum_u64(f); }
        case 3u, 4u, 5u: { results.sum_b[f - 3u] = sum_u64(f); }
        case 6u: { results.sq_a = sum_u64(f); }
        case 7u: { results.sq_b = sum_u64(f); }
        case 8u: { results.cross = sum_u64(f); }
        case 9u: { results.sqdiff = sum_u64(f); }
        case 10u: { results.both_ids = sum_u64(f); }
        case 11u: { results.diff_ids = sum_u64(f); }
        case 12u: { results.both_depth = sum_u64(f); }
        case 13u: {
            var s = 0.0;
            var comp = 0.0;
            for (var r = 0u; r < params.counts.y; r++) {
                let y = bitcast<f32>(partials[r * FIELDS + f]) - comp;
                let t = s + y;
                comp = (t - s) - y;
                s = t;
            }
            results.depth_sum = vec2<f32>(s, -comp);
        }
        default: {}
    }
}
