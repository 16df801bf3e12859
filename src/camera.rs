//! Cameras: pinhole [`Intrinsics`] and camera-to-world [`Pose`]s (docs/conventions.md (§1)).
//!
//! Conventions: OpenCV camera frame (x right, y down, z forward), pixel `(c, r)` has its centre at
//! `(c, r)`, poses map camera coordinates to world coordinates (`world_from_camera`), metres.

use glam::{DMat3, DMat4, DQuat, DVec3};

/// The accepted focal lengths, pixels ([`Intrinsics::checked`]).
pub(crate) const FOCAL_RANGE: std::ops::RangeInclusive<f64> = 1e-3..=1e7;

/// The largest accepted image side, pixels: 16384, the 2D texture limit of lavapipe and most GPUs
/// ([`Intrinsics::checked`]; also the bound on the size a PNG header may claim).
pub(crate) const MAX_IMAGE_SIDE: u32 = 16384;

/// Pinhole intrinsics in pixels plus the image size. No distortion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x (column), pixels; pixel centres are at integers.
    pub cx: f64,
    /// Principal point y (row), pixels.
    pub cy: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Intrinsics {
    /// Typical RIO10 intrinsics: portrait 540×960, `fx=756.0 fy=756.8 cx=270.4 cy=492.9`.
    pub const RIO10: Intrinsics =
        Intrinsics { fx: 756.0, fy: 756.8, cx: 270.4, cy: 492.9, width: 540, height: 960 };

    /// Intrinsics from the four pinhole parameters and a size.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64, width: u32, height: u32) -> Self {
        Intrinsics { fx, fy, cx, cy, width, height }
    }

    /// Checks the intrinsics before anything is allocated or rendered with them: the one
    /// validation of every source of intrinsics (`camera.yaml`, `intrinsics.txt`, 3RScan's
    /// `_info.txt`, intrinsics made in memory). The rules:
    ///
    /// * `fx`, `fy` finite and in `1e-3 ..= 1e7` pixels: anything outside is a
    ///   unit mistake or garbage, not a camera;
    /// * `cx`, `cy` finite (a principal point outside the image is allowed: crops move it there);
    /// * `width`, `height` in `1 ..= 16384` (the largest 2D texture lavapipe
    ///   and most GPUs allow, so every accepted size can be rendered).
    ///
    /// Returns the intrinsics, or a message naming the first field that breaks a rule and its
    /// value; a file reader wraps it into an [`crate::Error::Parse`] with the file and line.
    pub fn checked(self) -> Result<Intrinsics, String> {
        let (lo, hi) = (*FOCAL_RANGE.start(), *FOCAL_RANGE.end());
        for (name, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(format!(
                    "focal length {name} = {v} is outside {lo:e}..={hi:e} pixels (or not finite)"
                ));
            }
        }
        for (name, v) in [("cx", self.cx), ("cy", self.cy)] {
            if !v.is_finite() {
                return Err(format!("principal point {name} = {v} is not finite"));
            }
        }
        for (name, v) in [("width", self.width), ("height", self.height)] {
            if !(1..=MAX_IMAGE_SIDE).contains(&v) {
                return Err(format!(
                    "image {name} = {v} (size {}×{}) is outside 1..={MAX_IMAGE_SIDE} pixels, the largest \
                     texture lavapipe and most GPUs render",
                    self.width, self.height
                ));
            }
        }
        Ok(self)
    }

    /// Image diagonal `√(w²+h²)` in pixels, the DCRE normaliser.
    pub fn diagonal(&self) -> f64 {
        (self.width as f64).hypot(self.height as f64)
    }

    /// Back-projects pixel `(c, r)` with z-depth `z` into the camera frame.
    pub fn back_project(&self, c: f64, r: f64, z: f64) -> DVec3 {
        DVec3::new((c - self.cx) / self.fx * z, (r - self.cy) / self.fy * z, z)
    }

    /// Projects a camera-frame point to pixel coordinates (pixel centres at integers).
    pub fn project(&self, p: DVec3) -> (f64, f64) {
        (self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy)
    }

    /// The intrinsics of the sub-window `[x0, x0+width) × [y0, y0+height)` of this image.
    pub(crate) fn crop(&self, x0: u32, y0: u32, width: u32, height: u32) -> Self {
        Intrinsics { cx: self.cx - x0 as f64, cy: self.cy - y0 as f64, width, height, ..*self }
    }

    /// Scales the intrinsics to an image resized by `s` (e.g. 0.5 for half resolution), keeping the
    /// pixel-centre convention: `c' = (c + 0.5)·s − 0.5`.
    pub fn scaled(&self, s: f64) -> Self {
        Intrinsics {
            fx: self.fx * s,
            fy: self.fy * s,
            cx: (self.cx + 0.5) * s - 0.5,
            cy: (self.cy + 0.5) * s - 0.5,
            width: ((self.width as f64) * s).round().max(1.0) as u32,
            height: ((self.height as f64) * s).round().max(1.0) as u32,
        }
    }
}

/// The f32 pixel transfer between two poses of one pinhole camera: the rows of `[A | b]` with
/// `A = K·R·K⁻¹·scale` and `b = K·t` for `to⁻¹·from = [R t; 0 1]`. For pixel `(c, r)` of the camera
/// at `from` with stored depth `z` (metres = `z · scale`), the homogeneous pixel in the camera at
/// `to` is `p = z·A·(c, r, 1) + b`, i.e. `(p.x/p.z, p.y/p.z)` with `p.z` the point's z-depth there.
///
/// One helper owned here for its two users: the DCRE kernels (CPU and `shaders/dcre.wgsl`, which
/// receives these rows) and the synthetic motion blur.
pub(crate) type PixelTransfer = [[f32; 4]; 3];

/// The [`PixelTransfer`] rows from the camera at `from` to the camera at `to` (f64, rounded once to
/// f32), for depth stored in units of `scale` metres.
pub(crate) fn pixel_transfer(k: &Intrinsics, from: &Pose, to: &Pose, scale: f64) -> PixelTransfer {
    let m = to.camera_from_world() * from.world_from_camera;
    let kk =
        DMat3::from_cols(DVec3::new(k.fx, 0.0, 0.0), DVec3::new(0.0, k.fy, 0.0), DVec3::new(k.cx, k.cy, 1.0));
    let r = DMat3::from_mat4(m);
    let t = m.w_axis.truncate();
    let a = kk * r * kk.inverse() * scale;
    let b = kk * t;
    let row = |i: usize| [a.col(0)[i] as f32, a.col(1)[i] as f32, a.col(2)[i] as f32, b[i] as f32];
    [row(0), row(1), row(2)]
}

/// `A·(0, r, 1)`: the part of `A·(c, r, 1)` that is constant along row `rf` (hoisted by the
/// kernels' row loops).
#[inline(always)]
pub(crate) fn transfer_row_base(m: &PixelTransfer, rf: f32) -> [f32; 3] {
    [m[0][1] * rf + m[0][2], m[1][1] * rf + m[1][2], m[2][1] * rf + m[2][2]]
}

/// `p = z·A·(c, r, 1) + b` for column `cf` with the row's `base` from [`transfer_row_base`]: the
/// pixel moved into the other camera, homogeneous (`p.z` = its z-depth there). f32, no FMA.
#[inline(always)]
pub(crate) fn transfer_pixel(m: &PixelTransfer, base: &[f32; 3], cf: f32, z: f32) -> [f32; 3] {
    [
        z * (m[0][0] * cf + base[0]) + m[0][3],
        z * (m[1][0] * cf + base[1]) + m[1][3],
        z * (m[2][0] * cf + base[2]) + m[2][3],
    ]
}

/// A camera pose: the 4×4 camera-to-world transform `world_from_camera`, metres, f64.
///
/// The camera centre is the translation column. Poses read from RIO10 files are rigid; the type does
/// not enforce it (3RScan transforms can carry scale), but [`Pose::quat`] assumes a rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Maps camera coordinates (OpenCV frame) to world coordinates.
    pub world_from_camera: DMat4,
}

impl Default for Pose {
    fn default() -> Self {
        Pose::IDENTITY
    }
}

impl Pose {
    /// The identity pose: camera at the world origin looking along +z.
    pub const IDENTITY: Pose = Pose { world_from_camera: DMat4::IDENTITY };

    /// Wraps a camera-to-world matrix.
    pub fn new(world_from_camera: DMat4) -> Self {
        Pose { world_from_camera }
    }

    /// From a rotation quaternion and a translation (camera centre). The quaternion is normalised.
    pub fn from_quat_translation(q: DQuat, t: DVec3) -> Self {
        Pose { world_from_camera: DMat4::from_rotation_translation(q.normalize(), t) }
    }

    /// From 16 numbers in row-major order (as in `pose.txt`).
    pub(crate) fn from_rows(m: [f64; 16]) -> Self {
        Pose { world_from_camera: DMat4::from_cols_array(&m).transpose() }
    }

    /// The 16 numbers in row-major order.
    #[cfg_attr(not(feature = "synth"), allow(dead_code))]
    pub(crate) fn to_rows(self) -> [f64; 16] {
        self.world_from_camera.transpose().to_cols_array()
    }

    /// A camera at `eye` looking at `target`, with image-up roughly along `up` (world frame).
    /// Returns `None` when the view direction is (nearly) parallel to `up` or zero.
    pub fn look_at(eye: DVec3, target: DVec3, up: DVec3) -> Option<Self> {
        let z = (target - eye).try_normalize()?;
        // OpenCV: y points down in the image, so x = y × z with y ≈ -up.
        let x = (-up).cross(z).try_normalize()?;
        let y = z.cross(x);
        let r = DMat3::from_cols(x, y, z);
        Some(Pose {
            world_from_camera: DMat4::from_cols(
                r.x_axis.extend(0.0),
                r.y_axis.extend(0.0),
                r.z_axis.extend(0.0),
                eye.extend(1.0),
            ),
        })
    }

    /// The camera centre (world frame).
    pub fn center(&self) -> DVec3 {
        self.world_from_camera.w_axis.truncate()
    }

    /// The rotation part (upper-left 3×3).
    pub(crate) fn rotation(&self) -> DMat3 {
        DMat3::from_mat4(self.world_from_camera)
    }

    /// The rotation as a unit quaternion (assumes an orthonormal rotation part).
    pub fn quat(&self) -> DQuat {
        DQuat::from_mat3(&self.rotation()).normalize()
    }

    /// RIO10's `qw qx qy qz tx ty tz`.
    pub(crate) fn to_wxyz_t(self) -> [f64; 7] {
        let q = self.quat();
        let t = self.center();
        [q.w, q.x, q.y, q.z, t.x, t.y, t.z]
    }

    /// `camera_from_world`. For a rigid pose this is the exact rigid inverse.
    pub(crate) fn camera_from_world(&self) -> DMat4 {
        self.world_from_camera.inverse()
    }

    /// True when every entry is finite and the matrix is invertible (|det| > 1e-12).
    pub fn is_valid(&self) -> bool {
        self.world_from_camera.is_finite() && self.world_from_camera.determinant().abs() > 1e-12
    }

    /// The pose moved by the world-frame transform `m`: `m · P`.
    pub fn transformed(&self, m: DMat4) -> Pose {
        Pose { world_from_camera: m * self.world_from_camera }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quat_round_trip_and_rows() {
        let p = Pose::from_quat_translation(DQuat::from_xyzw(0.1, -0.3, 0.2, 0.9), DVec3::new(1.0, 2.0, 3.0));
        let v = p.to_wxyz_t();
        let q = Pose::from_quat_translation(
            DQuat::from_xyzw(v[1], v[2], v[3], v[0]),
            DVec3::new(v[4], v[5], v[6]),
        );
        assert!((p.world_from_camera - q.world_from_camera).abs().to_cols_array().iter().all(|v| *v < 1e-12));
        let r = Pose::from_rows(p.to_rows());
        assert_eq!(r, p);
        assert_eq!(p.center(), DVec3::new(1.0, 2.0, 3.0));
    }

    #[test]
    fn project_back_project() {
        let k = Intrinsics::RIO10;
        let x = k.back_project(10.0, 20.0, 2.5);
        let (c, r) = k.project(x);
        assert!((c - 10.0).abs() < 1e-12 && (r - 20.0).abs() < 1e-12);
        assert!((k.diagonal() - 1101.4535).abs() < 1e-3);
    }

    #[test]
    fn look_at_axes() {
        let p = Pose::look_at(DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0), DVec3::Z).unwrap();
        // forward = +x, image down = -z (world), image right = x × ... = -y.
        let r = p.rotation();
        assert!((r.z_axis - DVec3::X).length() < 1e-12);
        assert!((r.y_axis - DVec3::NEG_Z).length() < 1e-12);
        assert!((r.x_axis - DVec3::NEG_Y).length() < 1e-12);
        assert!(Pose::look_at(DVec3::ZERO, DVec3::Z, DVec3::Z).is_none());
    }
}
