//! Vertex and normal maps from a depth image, and the depth pyramid (docs/icp.md#maps).

use glam::DVec3;

use crate::camera::Intrinsics;
use crate::error::{Error, Result};
use crate::image::{DepthImage, Image};

/// A depth image back-projected into its camera frame, with a unit normal per pixel.
///
/// Pixel `i = r·width + c` holds `points[i] = (x, y, z, w)` (metres, OpenCV camera frame) and
/// `normals[i] = (nx, ny, nz, 0)`, facing the camera. `w` is 1 when the pixel is usable (its
/// depth and its four neighbours' depths are valid and within the map's depth-jump gate of it),
/// else 0 and the point and normal are zero.
#[derive(Clone, Debug, PartialEq)]
pub struct PointMap {
    /// The intrinsics of the depth image.
    pub intrinsics: Intrinsics,
    /// Camera-frame points, `w` = 1 when usable.
    pub points: Vec<[f32; 4]>,
    /// Unit normals facing the camera (zero where not usable).
    pub normals: Vec<[f32; 4]>,
}

impl PointMap {
    /// Back-projects `depth` (metres, 0 = none) with `k` and estimates each pixel's normal from
    /// its four neighbours by central differences: `n ∝ (P(c, r+1) − P(c, r−1)) × (P(c+1, r) −
    /// P(c−1, r))`, flipped to face the camera. A pixel is usable when it and its four neighbours
    /// have depth and each neighbour's depth is within `max_jump` metres of its own (so normals
    /// are not taken across occluding edges); border pixels are not usable. Computed in f64,
    /// stored as f32.
    pub fn from_depth(depth: &DepthImage, k: &Intrinsics, max_jump: f64) -> Result<PointMap> {
        check_size(depth, k)?;
        let (w, h) = (depth.width as usize, depth.height as usize);
        let mut points = vec![[0.0f32; 4]; w * h];
        let mut normals = vec![[0.0f32; 4]; w * h];
        let z = |c: usize, r: usize| depth.data[r * w + c] as f64;
        let usable = |z: f64| z.is_finite() && z > 0.0;
        for r in 1..h.saturating_sub(1) {
            for c in 1..w.saturating_sub(1) {
                let z0 = z(c, r);
                if !usable(z0) {
                    continue;
                }
                let near = [(c - 1, r), (c + 1, r), (c, r - 1), (c, r + 1)];
                if near.iter().any(|&(cc, rr)| !usable(z(cc, rr)) || (z(cc, rr) - z0).abs() > max_jump) {
                    continue;
                }
                let p = |cc: usize, rr: usize| k.back_project(cc as f64, rr as f64, z(cc, rr));
                let dx = p(c + 1, r) - p(c - 1, r);
                let dy = p(c, r + 1) - p(c, r - 1);
                let mut n = dy.cross(dx);
                let len = n.length();
                if !(len > 0.0 && len.is_finite()) {
                    continue;
                }
                n /= len;
                let centre = k.back_project(c as f64, r as f64, z0);
                if n.dot(centre) > 0.0 {
                    n = -n;
                }
                points[r * w + c] = [centre.x as f32, centre.y as f32, centre.z as f32, 1.0];
                normals[r * w + c] = [n.x as f32, n.y as f32, n.z as f32, 0.0];
            }
        }
        Ok(PointMap { intrinsics: *k, points, normals })
    }

    /// Number of usable pixels.
    pub fn usable(&self) -> usize {
        self.points.iter().filter(|p| p[3] != 0.0).count()
    }

    /// The usable point and normal of pixel `(c, r)`, in f64.
    pub fn get(&self, c: u32, r: u32) -> Option<(DVec3, DVec3)> {
        let i = r as usize * self.intrinsics.width as usize + c as usize;
        let (p, n) = (self.points.get(i)?, self.normals[i]);
        (p[3] != 0.0).then(|| {
            (
                DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64),
                DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64),
            )
        })
    }
}

fn check_size(depth: &DepthImage, k: &Intrinsics) -> Result<()> {
    if depth.width != k.width || depth.height != k.height {
        return Err(Error::invalid(
            "depth image",
            format!("is {}×{}, its intrinsics {}×{}", depth.width, depth.height, k.width, k.height),
        ));
    }
    Ok(())
}

/// Halves a depth image: output pixel `(c, r)` is the mean of the valid depths of the 2×2 block
/// `[2c, 2c+1] × [2r, 2r+1]` that lie within `max_jump` metres of the block's nearest valid depth
/// (so a block across an occluding edge keeps its near surface instead of a depth between the
/// two); 0 when the block has no valid depth. Odd last rows/columns are dropped. The intrinsics
/// are [`Intrinsics::scaled`]`(0.5)` (the block's centre `2c + 0.5` maps to `c`) with the halved
/// size.
pub fn downsample_depth(
    depth: &DepthImage,
    k: &Intrinsics,
    max_jump: f64,
) -> Result<(DepthImage, Intrinsics)> {
    check_size(depth, k)?;
    let (w, h) = (depth.width / 2, depth.height / 2);
    if w == 0 || h == 0 {
        return Err(Error::invalid(
            "depth image",
            format!("{}×{} is too small to halve", depth.width, depth.height),
        ));
    }
    let mut out = Image::filled(w, h, 0.0f32);
    for r in 0..h {
        for c in 0..w {
            let block = [
                *depth.get(2 * c, 2 * r),
                *depth.get(2 * c + 1, 2 * r),
                *depth.get(2 * c, 2 * r + 1),
                *depth.get(2 * c + 1, 2 * r + 1),
            ];
            let valid = block.iter().map(|&z| z as f64).filter(|z| z.is_finite() && *z > 0.0);
            let nearest = valid.clone().fold(f64::INFINITY, f64::min);
            if !nearest.is_finite() {
                continue;
            }
            let (sum, n) =
                valid.filter(|z| z - nearest <= max_jump).fold((0.0, 0), |(s, n), z| (s + z, n + 1));
            *out.get_mut(c, r) = (sum / n as f64) as f32;
        }
    }
    let mut half = k.scaled(0.5);
    half.width = w;
    half.height = h;
    Ok((out, half))
}

/// `levels` depth images, finest (the input) first, each [`downsample_depth`] of the one before.
pub fn depth_pyramid(
    depth: &DepthImage,
    k: &Intrinsics,
    levels: usize,
    max_jump: f64,
) -> Result<Vec<(DepthImage, Intrinsics)>> {
    check_size(depth, k)?;
    let mut out = vec![(depth.clone(), *k)];
    while out.len() < levels {
        let (d, kk) = out.last().expect("one level");
        let next = downsample_depth(d, kk, max_jump)?;
        out.push(next);
    }
    Ok(out)
}
