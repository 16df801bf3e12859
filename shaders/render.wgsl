// R_C, R_D, R_S in one pass (docs/rendering.md#renderers (§2)): colour (RGBA8), linear z-depth (R32Float, metres) and
// instance id (R32Uint), plus a Depth32Float buffer for the "less" test.
// Keep in sync with src/gpu/types.rs (RenderUniforms) and src/render.rs (vertex layout).

struct Uniforms {
    // camera_from_world (OpenCV camera frame), column-major.
    camera_from_world: mat4x4<f32>,
    // clip_from_camera: pinhole K → wgpu NDC with the half-pixel shift, depth 0..1 between near/far.
    clip_from_camera: mat4x4<f32>,
    // x: 1 when the model is textured, y: 1 when it has vertex colours.
    flags: vec4<u32>,
};

// False for pipelines without a colour target: skips the texture lookup (depth-only is cheap).
override WRITE_COLOR: bool = true;
// Where the colour comes from, fixed per pipeline (the model's kind): 1 = the texture, 2 = the
// vertex colours, 3 = flat grey; 0 = as `u.flags` says.
override COLOR_SOURCE: u32 = 0u;

@group(0) @binding(0) var<uniform> u: Uniforms;
@group(1) @binding(0) var tex: texture_2d<f32>;
@group(1) @binding(1) var samp: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) color: vec4<f32>,
    @location(3) id: u32,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) color: vec4<f32>,
    @location(2) z: f32,
    // Flat interpolation takes the first (provoking) vertex: the triangle's first vertex.
    @location(3) @interpolate(flat) id: u32,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let cam = u.camera_from_world * vec4<f32>(v.position, 1.0);
    out.clip = u.clip_from_camera * cam;
    out.uv = v.uv;
    out.color = v.color;
    out.z = cam.z;
    out.id = v.id;
    return out;
}

struct FragmentOut {
    @location(0) color: vec4<f32>,
    @location(1) depth: f32,
    @location(2) id: u32,
};

@fragment
fn fs_main(in: VertexOut) -> FragmentOut {
    var out: FragmentOut;
    if !WRITE_COLOR {
        out.color = vec4<f32>(0.0);
    } else if COLOR_SOURCE == 1u || (COLOR_SOURCE == 0u && u.flags.x != 0u) {
        out.color = textureSampleLevel(tex, samp, in.uv, 0.0);
    } else if COLOR_SOURCE == 2u || (COLOR_SOURCE == 0u && u.flags.y != 0u) {
        out.color = in.color;
    } else {
        out.color = vec4<f32>(0.5, 0.5, 0.5, 1.0);
    }
    out.depth = in.z;
    out.id = in.id;
    return out;
}
