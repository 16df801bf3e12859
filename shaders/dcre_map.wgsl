// Per-pixel DCRE map (docs/measures.md#dcre (§4), docs/report.md): the summand e(u) of DCRE for
// every pixel, written to an f32 image, -1.0 where D(u) = 0 (invalid; the host turns it into NaN).
// Keep in sync with src/gpu/types.rs (DcreItemGpu, DCRE_MAP_WORKGROUP; checked by
// tests/shader_validation.rs) and shaders/dcre.wgsl (`pixel_error`: the same f32 arithmetic, so
// that the map's mean over valid pixels is the scalar DCRE).

struct Item {
    // Rows of [A | b]: p = z * A * (c, r, 1) + b, predicted pixel (p.x / p.z, p.y / p.z).
    m0: vec4<f32>,
    m1: vec4<f32>,
    m2: vec4<f32>,
    // unused, row pitch of `depth` (f32 elements), width, height
    dims: vec4<u32>,
    // 1 / diagonal, strict (1.0 or 0.0), unused, unused
    extra: vec4<f32>,
}

@group(0) @binding(0) var<uniform> item: Item;
@group(0) @binding(1) var<storage, read> depth: array<f32>;
@group(0) @binding(2) var<storage, read_write> error_map: array<f32>;

const INVALID: f32 = -1.0;

fn pixel_error(it: Item, c: u32, r: u32, z: f32) -> f32 {
    let cf = f32(c);
    let rf = f32(r);
    let px = z * (it.m0.x * cf + (it.m0.y * rf + it.m0.z)) + it.m0.w;
    let py = z * (it.m1.x * cf + (it.m1.y * rf + it.m1.z)) + it.m1.w;
    let pz = z * (it.m2.x * cf + (it.m2.y * rf + it.m2.z)) + it.m2.w;
    let du = px / pz - cf;
    let dv = py / pz - rf;
    let e = sqrt(du * du + dv * dv) * it.extra.x;
    // `e < 1` is false for NaN and +inf: those count as 1, as does X̂z <= 0 in strict mode.
    let behind = it.extra.y > 0.5 && pz <= 0.0;
    return select(1.0, e, e < 1.0 && !behind);
}

// One invocation per pixel: x = column, y = row.
@compute @workgroup_size(64)
fn map_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.x;
    let r = gid.y;
    if (c >= item.dims.z || r >= item.dims.w) {
        return;
    }
    let z = depth[r * item.dims.y + c];
    var e = INVALID;
    if (z != 0.0) {
        e = pixel_error(item, c, r, z);
    }
    error_map[r * item.dims.z + c] = e;
}
