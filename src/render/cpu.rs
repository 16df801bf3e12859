//! The f64 reference of `R_C`, `R_D`, `R_S`: ray casting every pixel centre against every triangle.
//!
//! Slow (O(pixels × triangles)) and plain on purpose: it exists to prove the GPU renderer's
//! conventions (pixel centres, axes, depth, flat ids, bilinear texture lookups).

use glam::{DVec2, DVec3};

use crate::camera::{Intrinsics, Pose};
use crate::image::{ColorImage, Image};
use crate::model::Model;
use crate::render::FrameImages;

/// Bilinear lookup with repeat addressing, as the GPU sampler does: texel `(i, j)` has its centre at
/// `((i + 0.5)/w, (j + 0.5)/h)` in UV space (top-left origin).
pub(crate) fn sample_bilinear(tex: &ColorImage, uv: DVec2) -> [f64; 4] {
    let (w, h) = (tex.width as i64, tex.height as i64);
    let x = uv.x * w as f64 - 0.5;
    let y = uv.y * h as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let texel = |i: i64, j: i64| {
        let p = tex.get(i.rem_euclid(w) as u32, j.rem_euclid(h) as u32);
        [p[0] as f64, p[1] as f64, p[2] as f64, p[3] as f64]
    };
    let (x0, y0) = (x0 as i64, y0 as i64);
    let (a, b, c, d) = (texel(x0, y0), texel(x0 + 1, y0), texel(x0, y0 + 1), texel(x0 + 1, y0 + 1));
    std::array::from_fn(|k| {
        (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy
    })
}

/// Renders colour, depth and ids of `model` at `pose` by ray casting, in f64. Depth is the z of the
/// nearest hit with `near ≤ z ≤ far`; the id is the hit triangle's first vertex's id.
pub fn render(model: &Model, pose: &Pose, k: &Intrinsics, near: f64, far: f64) -> FrameImages {
    let cam_from_world = pose.camera_from_world();
    let verts: Vec<DVec3> =
        model.positions.iter().map(|p| cam_from_world.transform_point3(p.as_dvec3())).collect();
    let (w, h) = (k.width, k.height);
    let mut color = Image::filled(w, h, [0u8; 4]);
    let mut depth = Image::filled(w, h, 0.0f32);
    let mut ids = Image::filled(w, h, 0u32);
    for r in 0..h {
        for c in 0..w {
            // Ray through the pixel centre, z component 1: the hit's t is its z-depth.
            let dir = DVec3::new((c as f64 - k.cx) / k.fx, (r as f64 - k.cy) / k.fy, 1.0);
            let mut best: Option<(f64, usize, f64, f64)> = None;
            for (t_idx, tri) in model.triangles.iter().enumerate() {
                let (a, b, cc) = (verts[tri[0] as usize], verts[tri[1] as usize], verts[tri[2] as usize]);
                let e1 = b - a;
                let e2 = cc - a;
                let pv = dir.cross(e2);
                let det = e1.dot(pv);
                if det.abs() < 1e-15 {
                    continue;
                }
                let inv = 1.0 / det;
                let tv = -a;
                let u = tv.dot(pv) * inv;
                if !(0.0..=1.0).contains(&u) {
                    continue;
                }
                let qv = tv.cross(e1);
                let v = dir.dot(qv) * inv;
                if v < 0.0 || u + v > 1.0 {
                    continue;
                }
                let t = e2.dot(qv) * inv;
                if t < near || t > far {
                    continue;
                }
                if best.is_none_or(|(bt, ..)| t < bt) {
                    best = Some((t, t_idx, u, v));
                }
            }
            let Some((t, t_idx, u, v)) = best else { continue };
            let tri = model.triangles[t_idx];
            let bary = [1.0 - u - v, u, v];
            *depth.get_mut(c, r) = t as f32;
            *ids.get_mut(c, r) = model.instance_ids.as_ref().map_or(0, |l| l[tri[0] as usize]);
            let rgba: [f64; 4] = match (&model.texture, &model.uvs, &model.colors) {
                (Some(tex), Some(uvs), _) => {
                    let uv =
                        (0..3).fold(DVec2::ZERO, |acc, i| acc + uvs[tri[i] as usize].as_dvec2() * bary[i]);
                    sample_bilinear(tex, uv)
                }
                (_, _, Some(cols)) => std::array::from_fn(|ch| {
                    (0..3).map(|i| cols[tri[i] as usize][ch] as f64 * bary[i]).sum::<f64>()
                }),
                _ => [127.5, 127.5, 127.5, 255.0],
            };
            *color.get_mut(c, r) = rgba.map(|v| v.round().clamp(0.0, 255.0) as u8);
        }
    }
    FrameImages { color: Some(color), depth: Some(depth), ids: Some(ids) }
}
