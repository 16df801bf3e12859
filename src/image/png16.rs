//! The one 16-bit grayscale PNG path of the crate: depth (millimetres, docs/conventions.md (§1)) and instance ids.
//!
//! Every 16-bit PNG the crate reads goes through `decode_png16_into` (the evaluation's hot
//! loop, into a reused buffer) or the readers built on it (`read_depth_png`,
//! `read_ids_png`, and so [`DepthImage::load_png_mm`] and `IdImage::load_png16`). One rule
//! holds for all of them: the file must be 16-bit grayscale. An 8-bit file is refused with an
//! [`Error::Parse`] naming the file: 8-bit samples cannot be millimetres of a room-sized scene
//! (at most 0.255 m), so such a file is almost certainly a preview or a mask saved by mistake.
//!
//! The evaluation decodes tens of thousands of depth PNGs, and decode time depends mostly on how
//! the file was compressed: long deflate matches decode fast, literal-heavy "fast" streams slowly.
//! The crate therefore writes depth with zlib (level 4 of zlib-rs, `DEPTH_LEVEL`) and the Up
//! filter rather than fdeflate's fast mode: encoding costs more once, decoding costs less on every
//! evaluation. Files are ordinary PNGs any
//! decoder reads; BENCHMARKS.md lists the measured settings. Instance images are decoded only for
//! `Obj.`, so they are written with the cheaper `IDS_LEVEL`.

use std::path::Path;

use crate::error::{Error, Result};
use crate::image::{depth_to_mm, DepthImage, IdImage, Image};

/// The zlib level of depth PNGs (0 = stored … 9 = smallest); the row filter is always Up.
/// Level 4 of zlib-rs (png's `zlib-rs` backend): the files are as small as miniz_oxide's
/// level 3 makes them and decode as fast, in about half of its encode time; smaller levels give
/// larger files that decode slower on every evaluation (BENCHMARKS.md, "16-bit PNG encoder
/// settings").
const DEPTH_LEVEL: u8 = 4;

/// The compression of instance PNGs (decoded only for `Obj.`): fdeflate's fast mode, `None`.
const IDS_LEVEL: Option<u8> = None;

/// Writes `data` (`w × h` values, row-major) as a 16-bit grayscale PNG with zlib level `level`
/// and the Up row filter, atomically (`crate::atomic_write`: on failure nothing is left). Errors: [`Error::Output`]
/// when the file cannot be written. (Tests and benchmarks of the settings; the writers below
/// convert straight into the byte buffer.)
#[cfg(test)]
pub(crate) fn write_png16_with(path: &Path, w: u32, h: u32, data: &[u16], level: u8) -> Result<()> {
    assert_eq!(data.len(), w as usize * h as usize, "png16 data length must be w × h");
    with_buffers(|be, encoded| {
        be.clear();
        be.resize(2 * data.len(), 0);
        for (b, v) in be.chunks_exact_mut(2).zip(data) {
            b.copy_from_slice(&v.to_be_bytes());
        }
        encode_be(path, w, h, be, Some(level), encoded)
    })
}

/// The calling thread's two reused byte buffers (big-endian samples, encoded file): the
/// generator writes a depth and an instance PNG per frame on each worker thread.
fn with_buffers<T>(f: impl FnOnce(&mut Vec<u8>, &mut Vec<u8>) -> T) -> T {
    thread_local! {
        static BUFFERS: std::cell::RefCell<(Vec<u8>, Vec<u8>)> = const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
    }
    BUFFERS.with(|b| {
        let (be, encoded) = &mut *b.borrow_mut();
        f(be, encoded)
    })
}

/// Encodes big-endian 16-bit samples `be` (`2·w·h` bytes) with zlib `level` (`None`: fdeflate's
/// fast mode) and the Up filter into `encoded` (cleared first) and writes it to `path` atomically.
fn encode_be(path: &Path, w: u32, h: u32, be: &[u8], level: Option<u8>, encoded: &mut Vec<u8>) -> Result<()> {
    encoded.clear();
    let mut enc = png::Encoder::new(&mut *encoded, w, h);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    enc.set_deflate_compression(match level {
        None => png::DeflateCompression::FdeflateUltraFast,
        Some(0) => png::DeflateCompression::NoCompression,
        Some(l) => png::DeflateCompression::Level(l.min(9)),
    });
    enc.set_filter(png::Filter::Up);
    let to_err = |e: png::EncodingError| match e {
        png::EncodingError::IoError(io) => Error::output(path, io),
        other => Error::invalid(path.display().to_string(), other.to_string()),
    };
    let mut writer = enc.write_header().map_err(to_err)?;
    writer.write_image_data(be).map_err(to_err)?;
    writer.finish().map_err(to_err)?;
    crate::atomic_write::write_atomic_bytes(path, encoded)
}

/// Writes a depth image as the 16-bit millimetre PNG of docs/conventions.md (§1) with the settings above.
pub(crate) fn write_depth_png(path: &Path, depth: &DepthImage) -> Result<()> {
    with_buffers(|be, encoded| {
        be.clear();
        be.resize(2 * depth.data.len(), 0);
        for (b, &z) in be.chunks_exact_mut(2).zip(&depth.data) {
            b.copy_from_slice(&depth_to_mm(z).to_be_bytes());
        }
        encode_be(path, depth.width, depth.height, be, Some(DEPTH_LEVEL), encoded)
    })
}

/// Writes an instance image as a 16-bit PNG with `IDS_LEVEL`; ids above 65535 are an error.
pub(crate) fn write_ids_png(path: &Path, ids: &IdImage) -> Result<()> {
    if let Some(&id) = ids.data.iter().find(|&&id| id > u16::MAX as u32) {
        return Err(Error::invalid(
            path.display().to_string(),
            format!("instance id {id} does not fit 16 bits"),
        ));
    }
    with_buffers(|be, encoded| {
        be.clear();
        be.resize(2 * ids.data.len(), 0);
        for (b, &id) in be.chunks_exact_mut(2).zip(&ids.data) {
            b.copy_from_slice(&(id as u16).to_be_bytes());
        }
        encode_be(path, ids.width, ids.height, be, IDS_LEVEL, encoded)
    })
}

/// Decodes a 16-bit grayscale PNG into `buf` (resized to `2·w·h` bytes: the samples big-endian,
/// as PNG stores them) and returns `(w, h)`. `buf` is reused across calls, so a loop over frames
/// allocates once.
///
/// Errors: [`Error::Io`] when the file cannot be read; [`Error::Parse`] naming the file when it is
/// not a PNG or not 16-bit grayscale (8-bit files included, see the module docs), or when its
/// header claims a side above 16384 pixels (checked before the buffer is allocated).
pub(crate) fn decode_png16_into(path: &Path, buf: &mut Vec<u8>) -> Result<(u32, u32)> {
    decode_png16_sized(path, buf, None)
}

/// `decode_png16_into`, and with `expect` the header's size must be `expect` (the intrinsics of
/// the image's sequence), checked before the buffer is allocated.
pub(crate) fn decode_png16_sized(
    path: &Path,
    buf: &mut Vec<u8>,
    expect: Option<(u32, u32)>,
) -> Result<(u32, u32)> {
    let bad = |m: String| Error::parse(path, None, m);
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let decoder = png::Decoder::new(std::io::BufReader::with_capacity(1 << 16, file));
    let mut reader = decoder.read_info().map_err(|e| bad(e.to_string()))?;
    let info = reader.info();
    if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Sixteen {
        let bits = info.bit_depth as u8;
        let hint = if info.color_type == png::ColorType::Grayscale {
            " (an 8-bit or smaller grayscale file cannot hold millimetre depth or 16-bit ids; refused)"
        } else {
            ""
        };
        return Err(bad(format!(
            "expected a 16-bit grayscale PNG, found {bits}-bit {:?}{hint}",
            info.color_type
        )));
    }
    let (w, h) = (info.width, info.height);
    check_claimed_size(path, w, h)?;
    if let Some((ew, eh)) = expect.filter(|&e| e != (w, h)) {
        return Err(bad(format!(
            "the PNG is {w}×{h} pixels but its sequence's intrinsics are {ew}×{eh}; refused before decoding"
        )));
    }
    let size = reader.output_buffer_size().ok_or_else(|| bad("image too large".into()))?;
    buf.resize(size, 0);
    reader.next_frame(buf).map_err(|e| bad(e.to_string()))?;
    buf.truncate(2 * w as usize * h as usize);
    Ok((w, h))
}

/// Refuses a PNG whose header claims a side above 16384 pixels (the bound of
/// [`crate::camera::Intrinsics::checked`]) before anything is allocated for it: a few hundred
/// bytes of file can claim gigabytes of pixels.
pub(crate) fn check_claimed_size(path: &Path, w: u32, h: u32) -> Result<()> {
    let max = crate::camera::MAX_IMAGE_SIDE;
    if w == 0 || h == 0 || w > max || h > max {
        return Err(Error::parse(
            path,
            None,
            format!("the PNG header claims {w}×{h} pixels, beyond the limit of 1..={max} per side; refused before decoding"),
        ));
    }
    Ok(())
}

/// Reads a 16-bit millimetre depth PNG (docs/conventions.md (§1)) into metres (0 stays 0).
pub(crate) fn read_depth_png(path: &Path) -> Result<DepthImage> {
    let mut buf = Vec::new();
    let (w, h) = decode_png16_into(path, &mut buf)?;
    Ok(depth_from_be(&buf, w, h))
}

/// Reads a 16-bit instance-id PNG.
pub(crate) fn read_ids_png(path: &Path) -> Result<IdImage> {
    let mut buf = Vec::new();
    let (w, h) = decode_png16_into(path, &mut buf)?;
    Ok(Image::from_vec(w, h, be_samples(&buf).map(u32::from).collect()))
}

/// The samples of a `decode_png16_into` buffer.
fn be_samples(buf: &[u8]) -> impl Iterator<Item = u16> + '_ {
    buf.chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]]))
}

/// A `decode_png16_into` buffer of `w × h` millimetre samples as metres.
pub(crate) fn depth_from_be(buf: &[u8], w: u32, h: u32) -> DepthImage {
    Image::from_vec(w, h, be_samples(buf).map(|mm| mm as f32 / 1000.0).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eight_bit_grayscale_is_refused_with_the_path() {
        let dir = std::env::temp_dir().join(format!("relocbench-png8-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("d8.png");
        image::save_buffer(&path, &[10u8, 20, 30, 40], 2, 2, image::ColorType::L8).unwrap();
        for e in [
            read_depth_png(&path).unwrap_err(),
            read_ids_png(&path).unwrap_err(),
            DepthImage::load_png_mm(&path).unwrap_err(),
            IdImage::load_png16(&path).unwrap_err(),
        ] {
            let msg = e.to_string();
            assert!(matches!(e, Error::Parse { .. }), "{msg}");
            assert!(msg.contains("d8.png") && msg.contains("found 8-bit Grayscale"), "{msg}");
        }
        // The same samples as a 16-bit file read back exactly.
        let ok = dir.join("d16.png");
        write_png16_with(&ok, 2, 2, &[10, 20, 30, 40], 0).unwrap();
        assert_eq!(read_ids_png(&ok).unwrap().data, vec![10, 20, 30, 40]);
        assert_eq!(read_depth_png(&ok).unwrap().data, vec![0.01, 0.02, 0.03, 0.04]);
        std::fs::remove_dir_all(&dir).ok();
    }

    /// `depth_to_mm` (no libm call) equals the contract of docs/conventions.md written with
    /// `f64::round` on edge values, every half-millimetre boundary up to 65.535 m and random bit
    /// patterns; and the written file reads back as those millimetres.
    #[test]
    fn writer_mm_equals_depth_to_mm() {
        let contract = |z: f32| -> u16 {
            if z.is_nan() || z <= 0.0 || !z.is_finite() {
                return 0;
            }
            let mm = (z as f64 * 1000.0).round();
            if mm >= 65535.0 {
                0
            } else {
                mm as u16
            }
        };
        let mut edge =
            vec![0.0f32, -0.0, -1.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MIN_POSITIVE, 1e-30];
        edge.extend([0.0005f32, 0.0004999, 0.0015, 65.5345, 65.5344, 65.535, 65.536, 1e9]);
        for mm in 0..65536u32 {
            let z = (mm as f64 + 0.5) / 1000.0;
            edge.extend([z as f32, (z as f32).next_up(), (z as f32).next_down()]);
        }
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            edge.push(f32::from_bits(x as u32));
            edge.push((x >> 40) as f32 / (1u64 << 24) as f32 * 70.0);
        }
        let mut bad = 0;
        for &z in &edge {
            if depth_to_mm(z) != contract(z) {
                bad += 1;
            }
        }
        assert_eq!(bad, 0, "{bad} values convert differently");
        // Negative control: rounding in f32 would not match everywhere.
        let f32_round = |z: f32| if z > 0.0 && z < 65.5345 { (z * 1000.0 + 0.5) as u16 } else { 0 };
        assert!(edge.iter().any(|&z| f32_round(z) != contract(z)));
        let dir = std::env::temp_dir().join(format!("relocbench-png-mm-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("d.png");
        let depth = DepthImage::from_vec(4, 2, vec![0.0, 1.0005, 2.3454, 65.6, f32::NAN, 0.0004, 3.0, 0.5]);
        write_depth_png(&path, &depth).unwrap();
        let mut buf = Vec::new();
        assert_eq!(decode_png16_into(&path, &mut buf).unwrap(), (4, 2));
        let got: Vec<u16> = be_samples(&buf).collect();
        assert_eq!(got, depth.data.iter().map(|&z| depth_to_mm(z)).collect::<Vec<_>>());
        std::fs::remove_dir_all(&dir).ok();
    }
}
