// Per-pixel DCRE map (docs/measures.md#dcre (§4), docs/report.md): the summand e(u) of DCRE for
// every pixel, written to an f32 image, -1.0 where D(u) = 0 (invalid; the host turns it into NaN).
// Keep in sync with src/gpu/types.rs (DcreItemGpu, DCRE_MAP_WORKGROUP; checked by
// src/gpu/shader_tests.rs). `Item` and `pixel_error` come from dcre_pixel.wgsl, prepended by
// src/gpu/shaders.rs: the same f32 arithmetic as dcre.wgsl, so the map's mean over valid pixels is
// the scalar DCRE.

@group(0) @binding(0) var<uniform> item: Item;
@group(0) @binding(1) var<storage, read> depth: array<f32>;
@group(0) @binding(2) var<storage, read_write> error_map: array<f32>;

const INVALID: f32 = -1.0;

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
