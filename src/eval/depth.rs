//! Per-frame depth for the evaluation, as decoded or rendered, handed to the DCRE scorer.
//!
//! The hot path of `relocbench eval` is, per frame: decode the depth PNG into a reused buffer
//! ([`crate::image::png16::decode_png16_into`]) and score every method on the decoded
//! big-endian millimetres directly ([`FrameDepth::Mm16Be`] as
//! [`DepthSource::MillimetresBe`]), while the buffer is still in cache. Rendered depth is an
//! image (CPU backends) or stays a texture (the GPU backend). No `f32` image is built unless
//! `Obj.` needs one.

use crate::image::{DepthImage, Image};
use crate::measures::DepthSource;

/// The depth of one frame as the evaluation holds it.
#[derive(Clone, Copy, Debug)]
pub(crate) enum FrameDepth<'a> {
    /// A decoded 16-bit PNG: `w·h` big-endian millimetre samples.
    Mm16Be { width: u32, height: u32, data: &'a [[u8; 2]] },
    /// A rendered depth image in metres.
    Metres(&'a DepthImage),
    /// A rendered `R32Float` depth texture in metres, on the GPU.
    Texture(&'a wgpu::Texture),
}

impl<'a> FrameDepth<'a> {
    /// A decoded PNG buffer of `width × height` samples (from `decode_png16_into`).
    pub(crate) fn from_png_buffer(buf: &'a [u8], width: u32, height: u32) -> Self {
        let data: &[[u8; 2]] = bytemuck::cast_slice(buf);
        debug_assert_eq!(data.len(), width as usize * height as usize);
        FrameDepth::Mm16Be { width, height, data }
    }

    /// The depth as the DCRE scorer takes it.
    pub(crate) fn source(&self) -> DepthSource<'a> {
        match *self {
            FrameDepth::Mm16Be { width, height, data } => {
                DepthSource::MillimetresBe { bytes: bytemuck::cast_slice(data), width, height }
            }
            FrameDepth::Metres(d) => DepthSource::Image(d),
            FrameDepth::Texture(t) => DepthSource::Texture(t),
        }
    }

    /// The frame's size.
    pub(crate) fn size(&self) -> (u32, u32) {
        match *self {
            FrameDepth::Mm16Be { width, height, .. } => (width, height),
            FrameDepth::Metres(d) => (d.width, d.height),
            FrameDepth::Texture(t) => (t.width(), t.height()),
        }
    }

    /// The depth in metres (as [`crate::image::png16::read_depth_png`] reads it); `None` for a
    /// texture (read it back).
    pub(crate) fn to_image(self) -> Option<DepthImage> {
        match self {
            FrameDepth::Mm16Be { width, height, data } => Some(Image::from_vec(
                width,
                height,
                data.iter().map(|&b| u16::from_be_bytes(b) as f32 / 1000.0).collect(),
            )),
            FrameDepth::Metres(d) => Some(d.clone()),
            FrameDepth::Texture(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Intrinsics, Pose};
    use crate::image::png16::read_depth_png as load_depth_png;
    use crate::image::Image;
    use crate::measures::fast::dcre_f32 as dcre;
    use crate::measures::{DcreBackend, DcreOptions, DcreScorer};
    use glam::{DQuat, DVec3};

    /// Plain f64 DCRE straight from docs/measures.md#dcre (§4) (independent of the kernel above).
    fn dcre_f64(depth: &DepthImage, k: &Intrinsics, gt: &Pose, pred: &Pose, strict: bool) -> Option<f64> {
        let m = pred.camera_from_world() * gt.world_from_camera;
        let (mut s, mut n) = (0.0, 0usize);
        for r in 0..depth.height {
            for c in 0..depth.width {
                let z = *depth.get(c, r) as f64;
                if z <= 0.0 {
                    continue;
                }
                let x = m.transform_point3(k.back_project(c as f64, r as f64, z));
                let (u, v) = k.project(x);
                let mut e = ((u - c as f64).hypot(v - r as f64) / k.diagonal()).min(1.0);
                if !e.is_finite() || (strict && x.z <= 0.0) {
                    e = 1.0;
                }
                s += e;
                n += 1;
            }
        }
        (n > 0).then(|| s / n as f64)
    }

    fn random_depth(w: u32, h: u32, seed: u64) -> DepthImage {
        let mut rng = relocbench_rng::Rng::new(seed);
        Image::from_vec(
            w,
            h,
            (0..w * h)
                .map(|_| {
                    let u = rng.f64() as f32;
                    if u < 0.1 {
                        0.0
                    } else {
                        0.3 + 4.0 * u
                    }
                })
                .collect(),
        )
    }

    #[test]
    fn matches_f64_reference() {
        for (w, h) in [(1, 1), (7, 5), (54, 96)] {
            let k = Intrinsics::new(60.0, 61.0, w as f64 / 2.0 - 0.3, h as f64 / 2.0 + 0.2, w, h);
            let d = random_depth(w, h, w as u64 * 31 + h as u64);
            let gt = Pose::from_quat_translation(DQuat::from_rotation_y(0.2), DVec3::new(0.5, 0.1, -0.2));
            for (i, pred) in [
                gt,
                gt.transformed(glam::DMat4::from_translation(DVec3::new(0.03, 0.0, 0.01))),
                gt.transformed(glam::DMat4::from_rotation_z(0.3)),
                gt.transformed(glam::DMat4::from_rotation_y(2.5)),
            ]
            .iter()
            .enumerate()
            {
                for strict in [false, true] {
                    let a = dcre(&d, &k, &gt, pred, strict);
                    let b = dcre_f64(&d, &k, &gt, pred, strict);
                    match (a, b) {
                        (Some(a), Some(b)) => assert!((a - b).abs() < 1e-4, "{w}×{h} case {i}: {a} vs {b}"),
                        (None, None) => {}
                        other => panic!("{other:?}"),
                    }
                }
            }
        }
        // Negative control: a different prediction gives a clearly different value.
        let k = Intrinsics::new(60.0, 61.0, 27.0, 48.0, 54, 96);
        let d = random_depth(54, 96, 3);
        let gt = Pose::IDENTITY;
        let p = gt.transformed(glam::DMat4::from_translation(DVec3::new(0.05, 0.0, 0.0)));
        assert!(dcre(&d, &k, &gt, &p, false).unwrap() > 1e-3);
        assert!(dcre(&d, &k, &gt, &gt, false).unwrap() < 1e-6);
    }

    #[test]
    fn png_buffer_path_matches_image_path() {
        let (w, h) = (54u32, 96u32);
        let k = Intrinsics::new(60.0, 61.0, 27.0, 48.0, w, h);
        let d = random_depth(w, h, 11).quantized_mm();
        let be: Vec<u8> = d.data.iter().flat_map(|&z| crate::image::depth_to_mm(z).to_be_bytes()).collect();
        let fd = FrameDepth::from_png_buffer(&be, w, h);
        assert_eq!(fd.to_image(), Some(d.clone()));
        let fast = DcreScorer::new(None, DcreBackend::Fast, DcreOptions::default()).unwrap();
        let gt = Pose::from_quat_translation(DQuat::from_rotation_x(0.1), DVec3::new(0.1, 0.2, 0.3));
        for pred in [gt, gt.transformed(glam::DMat4::from_rotation_y(0.2))] {
            let a = fast.score(fd.source(), &k, &gt, &[pred]).unwrap()[0].unwrap();
            let b = fast.score(FrameDepth::Metres(&d).source(), &k, &gt, &[pred]).unwrap()[0].unwrap();
            let c = dcre_f64(&d, &k, &gt, &pred, false).unwrap();
            assert!((a - c).abs() < 1e-6 && (b - c).abs() < 1e-6, "{a} {b} {c}");
        }
    }

    #[test]
    fn empty_depth_is_none() {
        let d = Image::filled(4, 3, 0.0f32);
        let k = Intrinsics::new(10.0, 10.0, 2.0, 1.0, 4, 3);
        assert_eq!(dcre(&d, &k, &Pose::IDENTITY, &Pose::IDENTITY, false), None);
    }

    #[test]
    fn png_decode_matches_image_crate() {
        let dir = std::env::temp_dir().join(format!("relocbench-evdepth-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let d = random_depth(37, 21, 9).quantized_mm();
        let path = dir.join("d.png");
        d.save_png_mm(&path).unwrap();
        let a = load_depth_png(&path).unwrap();
        assert_eq!(a, d);
        let mut buf = Vec::new();
        let (w, h) = crate::image::png16::decode_png16_into(&path, &mut buf).unwrap();
        assert_eq!(FrameDepth::from_png_buffer(&buf, w, h).to_image(), Some(d));
        // Not a grayscale PNG: a named parse error.
        let c = Image::filled(3, 3, [1u8, 2, 3, 255]);
        c.save_png(dir.join("c.png")).unwrap();
        let e = load_depth_png(&dir.join("c.png")).unwrap_err().to_string();
        assert!(e.contains("c.png") && e.contains("grayscale"), "{e}");
        assert!(load_depth_png(&dir.join("missing.png")).is_err());
        std::fs::write(dir.join("junk.png"), b"not a png").unwrap();
        assert!(load_depth_png(&dir.join("junk.png")).unwrap_err().to_string().contains("junk.png"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
