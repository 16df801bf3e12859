// The point-to-plane ICP normal equations (docs/icp.md#normal-equations). Keep in sync with
// src/gpu/types.rs (IcpParamsGpu, ICP_WORKGROUP, ICP_INVOCATIONS, ICP_FIELDS; checked by
// src/gpu/shader_tests.rs). Its f64 mirror is icp_sums_reference in src/icp/sums.rs.
//
// A point map is an array of vec4 pairs: pixel i's camera-frame point at 2i (w = 1 usable, 0 not)
// and its unit normal at 2i + 1. Each of INVOCATIONS invocations walks the source pixels with a grid
// stride (barrier-free: shared-memory reductions are slow on CPU adapters), associates each usable
// source point projectively with a target pixel, gates the pair and adds its terms to FIELDS f32
// partial sums; the host adds the partials in f64.
//
// p = T·p_s and n = R·n_s in the target camera; pixel (floor(u + 0.5), floor(v + 0.5)) of the
// projection; pair kept when the target point q there is usable, |p − q| ≤ max distance and
// n·m ≥ cos(max angle) with m the target normal. r = m·(p − q), J = (p × m, m).
// Fields: JᵀJ upper triangle row by row (21), Jᵀr (6), r² (1), pair count (1), 3 unused.

const INVOCATIONS: u32 = 256u;
const FIELDS: u32 = 32u;

struct IcpParams {
    // Rows of target_from_source [R | t].
    rows: array<vec4<f32>, 3>,
    // Target intrinsics fx, fy, cx, cy.
    intrinsics: vec4<f32>,
    // Max distance², cos(max angle), unused, unused.
    gates: vec4<f32>,
    // Source pixel count, target width, target height, offset of this job's partials (f32s).
    dims: vec4<u32>,
}

@group(0) @binding(0) var<storage, read> src_map: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read> dst_map: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> partials: array<f32>;
@group(0) @binding(3) var<uniform> params: IcpParams;

@compute @workgroup_size(64)
fn sums_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    var acc: array<f32, 29>;
    let r0 = params.rows[0];
    let r1 = params.rows[1];
    let r2 = params.rows[2];
    let tw = params.dims.y;
    let th = params.dims.z;
    for (var i = gid.x; i < params.dims.x; i += INVOCATIONS) {
        let ps = src_map[2u * i];
        if (ps.w == 0.0) {
            continue;
        }
        let ns = src_map[2u * i + 1u].xyz;
        let p = vec3<f32>(dot(r0.xyz, ps.xyz) + r0.w, dot(r1.xyz, ps.xyz) + r1.w, dot(r2.xyz, ps.xyz) + r2.w);
        if (p.z <= 0.0) {
            continue;
        }
        let u = floor(params.intrinsics.x * p.x / p.z + params.intrinsics.z + 0.5);
        let v = floor(params.intrinsics.y * p.y / p.z + params.intrinsics.w + 0.5);
        if (u < 0.0 || v < 0.0 || u >= f32(tw) || v >= f32(th)) {
            continue;
        }
        let j = u32(v) * tw + u32(u);
        let q = dst_map[2u * j];
        if (q.w == 0.0) {
            continue;
        }
        let m = dst_map[2u * j + 1u].xyz;
        let n = vec3<f32>(dot(r0.xyz, ns), dot(r1.xyz, ns), dot(r2.xyz, ns));
        let d = p - q.xyz;
        if (dot(d, d) > params.gates.x || dot(n, m) < params.gates.y) {
            continue;
        }
        let res = dot(m, d);
        let c = cross(p, m);
        let jac = array<f32, 6>(c.x, c.y, c.z, m.x, m.y, m.z);
        var k = 0u;
        for (var a = 0u; a < 6u; a++) {
            for (var b = a; b < 6u; b++) {
                acc[k] += jac[a] * jac[b];
                k++;
            }
            acc[21u + a] += jac[a] * res;
        }
        acc[27] += res * res;
        acc[28] += 1.0;
    }
    let base = params.dims.w + gid.x * FIELDS;
    for (var k = 0u; k < 29u; k++) {
        partials[base + k] = acc[k];
    }
}
