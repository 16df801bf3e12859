//! The images of `report.html`: `data:` URIs (base64 of PNG or JPEG), downscaling and
//! resampling, the render overlays and the moved-objects instance maps.

use std::collections::BTreeSet;

use crate::error::{Error, Result};
use crate::image::{ColorImage, IdImage, Image};

/// Standard base64 (RFC 4648, with padding).
pub(super) fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for i in 0..4 {
            if i <= c.len() {
                s.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A `data:image/png` URI of an RGBA image.
pub(super) fn png_uri(img: &ColorImage) -> Result<String> {
    use image::ImageEncoder as _;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(bytemuck::cast_slice(&img.data), img.width, img.height, image::ExtendedColorType::Rgba8)
        .map_err(|e| Error::invalid("report image", e.to_string()))?;
    Ok(format!("data:image/png;base64,{}", base64(&bytes)))
}

/// A `data:image/jpeg` URI (quality 85) of an RGBA image, alpha dropped: photos and renders.
pub(super) fn jpeg_uri(img: &ColorImage) -> Result<String> {
    use image::ImageEncoder as _;
    let rgb: Vec<u8> = img.data.iter().flat_map(|p| [p[0], p[1], p[2]]).collect();
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 85)
        .write_image(&rgb, img.width, img.height, image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::invalid("report image", e.to_string()))?;
    Ok(format!("data:image/jpeg;base64,{}", base64(&bytes)))
}

/// Box-filter downscale of a colour image by an integer factor.
pub(crate) fn downscale_color(img: &ColorImage, f: u32) -> ColorImage {
    let f = f.max(1);
    let (w, h) = (img.width.div_ceil(f), img.height.div_ceil(f));
    let mut out = Vec::with_capacity((w * h) as usize);
    for br in 0..h {
        for bc in 0..w {
            let mut s = [0u32; 4];
            let mut n = 0;
            for r in br * f..((br + 1) * f).min(img.height) {
                for c in bc * f..((bc + 1) * f).min(img.width) {
                    let p = img.get(c, r);
                    for i in 0..4 {
                        s[i] += p[i] as u32;
                    }
                    n += 1;
                }
            }
            out.push([(s[0] / n) as u8, (s[1] / n) as u8, (s[2] / n) as u8, 255]);
        }
    }
    Image::from_vec(w, h, out)
}

/// Nearest-neighbour resample of any image to `w × h` (ids must not be blended).
pub(super) fn resample<T: Copy>(img: &Image<T>, w: u32, h: u32) -> Image<T> {
    let mut out = Vec::with_capacity((w * h) as usize);
    for r in 0..h {
        let sr = ((r as u64 * img.height as u64 + img.height as u64 / (2 * h as u64)) / h as u64) as u32;
        for c in 0..w {
            let sc = ((c as u64 * img.width as u64 + img.width as u64 / (2 * w as u64)) / w as u64) as u32;
            out.push(*img.get(sc.min(img.width - 1), sr.min(img.height - 1)));
        }
    }
    Image::from_vec(w, h, out)
}

/// Pixels on an instance boundary: the id differs from the right or lower neighbour's.
fn id_edges(ids: &IdImage) -> Vec<bool> {
    let (w, h) = (ids.width, ids.height);
    let mut e = vec![false; (w * h) as usize];
    for r in 0..h {
        for c in 0..w {
            let v = *ids.get(c, r);
            let right = c + 1 < w && *ids.get(c + 1, r) != v;
            let down = r + 1 < h && *ids.get(c, r + 1) != v;
            e[(r * w + c) as usize] = right || down;
        }
    }
    e
}

/// The overlay of the ground-truth and predicted renders: their 50/50 blend, dimmed, with the
/// instance boundaries of the ground truth in green and of the prediction in magenta (white where
/// both agree). All four images must have one size (a programmer error otherwise: panics).
pub(crate) fn overlay(
    gt: &ColorImage,
    pred: &ColorImage,
    gt_ids: &IdImage,
    pred_ids: &IdImage,
) -> ColorImage {
    assert!(
        gt.width == pred.width
            && gt.height == pred.height
            && gt_ids.data.len() == gt.data.len()
            && pred_ids.data.len() == gt.data.len(),
        "overlay needs images of one size"
    );
    let (eg, ep) = (id_edges(gt_ids), id_edges(pred_ids));
    let data = gt
        .data
        .iter()
        .zip(&pred.data)
        .enumerate()
        .map(|(i, (a, b))| match (eg[i], ep[i]) {
            (true, true) => [255, 255, 255, 255],
            (true, false) => [40, 230, 40, 255],
            (false, true) => [240, 40, 240, 255],
            _ => {
                let m = |k: usize| ((a[k] as u32 + b[k] as u32) * 3 / 10) as u8;
                [m(0), m(1), m(2), 255]
            }
        })
        .collect();
    Image::from_vec(gt.width, gt.height, data)
}

/// The instance map of a frame with the objects that moved between the reference scan and this
/// rescan (the rigid motions of `3RScan.json`, which `Obj.` tests against): moved objects in
/// orange with dark outlines, static objects in greys, background (id 0) black.
pub(crate) fn moved_objects_map(ids: &IdImage, moved: &BTreeSet<u32>) -> ColorImage {
    let edges = id_edges(ids);
    let data = ids
        .data
        .iter()
        .zip(&edges)
        .map(|(&id, &edge)| {
            if id == 0 {
                [0, 0, 0, 255]
            } else if moved.contains(&id) {
                if edge {
                    [120, 40, 0, 255]
                } else {
                    [255, 140, 0, 255]
                }
            } else {
                let g = 80 + (id.wrapping_mul(0x9E37_79B1) >> 26) as u8; // 80..143
                [g, g, g, 255]
            }
        })
        .collect();
    Image::from_vec(ids.width, ids.height, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (input, expected) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(input.as_bytes()), expected);
        }
        assert_ne!(base64(b"foo"), "Zm9w");
    }

    #[test]
    fn overlay_marks_each_edge_set() {
        let gt_ids: IdImage = Image::from_vec(4, 1, vec![1, 1, 2, 2]);
        let pred_ids: IdImage = Image::from_vec(4, 1, vec![1, 2, 2, 2]);
        let c: ColorImage = Image::filled(4, 1, [100, 100, 100, 255]);
        let o = overlay(&c, &c, &gt_ids, &pred_ids);
        assert_eq!(o.data[0], [240, 40, 240, 255]); // predicted edge only
        assert_eq!(o.data[1], [40, 230, 40, 255]); // ground-truth edge only
        assert_eq!(o.data[3], [60, 60, 60, 255]); // dimmed blend
    }

    #[test]
    fn moved_objects_are_orange_and_static_grey() {
        let ids: IdImage = Image::from_vec(3, 1, vec![0, 5, 7]);
        let m = moved_objects_map(&ids, &BTreeSet::from([7]));
        assert_eq!(m.data[0], [0, 0, 0, 255]);
        assert_eq!(m.data[2], [255, 140, 0, 255]);
        assert_eq!(m.data[1][0], m.data[1][1]);
        let none = moved_objects_map(&ids, &BTreeSet::new());
        assert_ne!(none.data[2], [255, 140, 0, 255]);
    }
}
