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
    // The 29 sums in named registers (a dynamically indexed array would live in memory): with
    // J = (c, m), c = p × m, JᵀJ's rows are (c.x·c, c.x·m), (c.y·c.yz, c.y·m), (c.z·c.z, c.z·m),
    // m.x·m, m.y·m.yz, m.z·m.z.
    var cx_c = vec3<f32>(0.0);
    var cx_m = vec3<f32>(0.0);
    var cy_c = vec2<f32>(0.0);
    var cy_m = vec3<f32>(0.0);
    var cz_c = 0.0;
    var cz_m = vec3<f32>(0.0);
    var mx_m = vec3<f32>(0.0);
    var my_m = vec2<f32>(0.0);
    var mz_m = 0.0;
    var c_r = vec3<f32>(0.0);
    var m_r = vec3<f32>(0.0);
    var rr = 0.0;
    var pairs = 0.0;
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
        cx_c += c.x * c;
        cx_m += c.x * m;
        cy_c += c.y * c.yz;
        cy_m += c.y * m;
        cz_c += c.z * c.z;
        cz_m += c.z * m;
        mx_m += m.x * m;
        my_m += m.y * m.yz;
        mz_m += m.z * m.z;
        c_r += c * res;
        m_r += m * res;
        rr += res * res;
        pairs += 1.0;
    }
    let b = params.dims.w + gid.x * FIELDS;
    partials[b + 0u] = cx_c.x;
    partials[b + 1u] = cx_c.y;
    partials[b + 2u] = cx_c.z;
    partials[b + 3u] = cx_m.x;
    partials[b + 4u] = cx_m.y;
    partials[b + 5u] = cx_m.z;
    partials[b + 6u] = cy_c.x;
    partials[b + 7u] = cy_c.y;
    partials[b + 8u] = cy_m.x;
    partials[b + 9u] = cy_m.y;
    partials[b + 10u] = cy_m.z;
    partials[b + 11u] = cz_c;
    partials[b + 12u] = cz_m.x;
    partials[b + 13u] = cz_m.y;
    partials[b + 14u] = cz_m.z;
    partials[b + 15u] = mx_m.x;
    partials[b + 16u] = mx_m.y;
    partials[b + 17u] = mx_m.z;
    partials[b + 18u] = my_m.x;
    partials[b + 19u] = my_m.y;
    partials[b + 20u] = mz_m;
    partials[b + 21u] = c_r.x;
    partials[b + 22u] = c_r.y;
    partials[b + 23u] = c_r.z;
    partials[b + 24u] = m_r.x;
    partials[b + 25u] = m_r.y;
    partials[b + 26u] = m_r.z;
    partials[b + 27u] = rr;
    partials[b + 28u] = pairs;
}
