// The per-pixel DCRE summand e(u) (docs/measures.md#dcre (§4)) and its per-item parameters, shared
// by dcre.wgsl (the reductions) and dcre_map.wgsl (the per-pixel map): src/gpu/shaders.rs
// prepends this file to both, so the map's mean over valid pixels is the scalar DCRE by
// construction. Keep in sync with src/gpu/types.rs (DcreItemGpu) and src/measures/fast.rs
// (pixel_error_f32: the same arithmetic on the rows of crate::camera::pixel_transfer).

struct Item {
    // Rows of [A | b]: p = z * A * (c, r, 1) + b, predicted pixel (p.x / p.z, p.y / p.z).
    m0: vec4<f32>,
    m1: vec4<f32>,
    m2: vec4<f32>,
    // depth offset (f32 elements; dcre.wgsl only), row pitch (f32 elements), width, height
    dims: vec4<u32>,
    // 1 / diagonal, strict (1.0 or 0.0), unused, unused
    extra: vec4<f32>,
}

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
