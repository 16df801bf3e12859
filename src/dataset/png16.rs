//! Fast 16-bit grayscale PNG writing and reading for depth (mm) and instance images.
//!
//! The evaluation decodes tens of thousands of depth PNGs, and decode time depends mostly on how
//! the file was compressed: long deflate matches decode fast, `fdeflate`'s literal-heavy
//! "fast" streams slowly. The generator therefore writes depth with zlib level 3 and the Up
//! filter ([`DEPTH_COMPRESSION`], [`DEPTH_FILTER`]): encoding costs more once, decoding costs less
//! on every evaluation. Files are ordinary PNGs any decoder reads; `benches/synth.rs` measures the
//! settings.
//!
//! Measured on the 2-core VM (one 540×960 synthetic depth frame; encode / decode into a reused
//! buffer with the `png` crate, one thread):
//!
//! | settings | size | encode | decode |
//! |---|---|---|---|
//! | fdeflate fast + Up (before) | 409 KB | 4–5 ms | 2.7–3.1 ms |
//! | fdeflate fast + adaptive | 166 KB | 4.3 ms | 4.8–5.5 ms |
//! | zlib 1 + Up | 118 KB | 4.7 ms | 2.8 ms |
//! | zlib 3 + Up (chosen) | 60 KB | 14.6 ms | 1.4 ms |
//! | zlib 6 + Up | 49 KB | 28 ms | 1.1 ms |
//! | zlib 6 + Paeth | 46 KB | 29 ms | 4.3 ms |
//! | no compression | 1038 KB | 1.2 ms | 0.2 ms |
//!
//! Paeth and adaptive filtering cost 3 ms of decode (the Paeth un-filter is serial per byte), so
//! the filter is fixed. Instance images are decoded only for `Obj.`, so they are written with the
//! cheaper [`IDS_COMPRESSION`].

use std::io::BufWriter;
use std::path::Path;

use crate::error::{Error, Result};
use crate::image::{depth_to_mm, DepthImage, IdImage, Image};

/// The row filter used for depth and instance PNGs.
pub const DEPTH_FILTER: png::Filter = png::Filter::Up;

/// The deflate setting of depth PNGs.
pub const DEPTH_COMPRESSION: png::DeflateCompression = png::DeflateCompression::Level(3);

/// The deflate setting of instance PNGs (11 KB, 1.6 ms to encode, 0.5 ms to decode).
pub const IDS_COMPRESSION: png::DeflateCompression = png::DeflateCompression::Level(1);

/// Writes `data` (`w × h` values, row-major) as a 16-bit grayscale PNG with `compression` and
/// `filter`.
pub fn write_png16_with(
    path: &Path,
    w: u32,
    h: u32,
    data: &[u16],
    compression: png::DeflateCompression,
    filter: png::Filter,
) -> Result<()> {
    assert_eq!(data.len(), w as usize * h as usize, "png16 data length must be w × h");
    let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut enc = png::Encoder::new(BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    enc.set_deflate_compression(compression);
    enc.set_filter(filter);
    let to_err = |e: png::EncodingError| match e {
        png::EncodingError::IoError(io) => Error::io(path, io),
        other => Error::invalid(path.display().to_string(), other.to_string()),
    };
    let mut writer = enc.write_header().map_err(to_err)?;
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_be_bytes()).collect();
    writer.write_image_data(&bytes).map_err(to_err)?;
    writer.finish().map_err(to_err)
}

/// Writes a depth image as the 16-bit millimetre PNG of SPEC §1 with the settings above.
pub fn write_depth_png(path: &Path, depth: &DepthImage) -> Result<()> {
    let mm: Vec<u16> = depth.data.iter().map(|&z| depth_to_mm(z)).collect();
    write_png16_with(path, depth.width, depth.height, &mm, DEPTH_COMPRESSION, DEPTH_FILTER)
}

/// Writes an instance image as a 16-bit PNG with [`IDS_COMPRESSION`]; ids above 65535 are an error.
pub fn write_ids_png(path: &Path, ids: &IdImage) -> Result<()> {
    let mut v = Vec::with_capacity(ids.len());
    for &id in &ids.data {
        v.push(u16::try_from(id).map_err(|_| {
            Error::invalid(path.display().to_string(), format!("instance id {id} does not fit 16 bits"))
        })?);
    }
    write_png16_with(path, ids.width, ids.height, &v, IDS_COMPRESSION, DEPTH_FILTER)
}

/// Decodes a 16-bit grayscale PNG into `buf` (resized to `2·w·h` bytes: the samples big-endian,
/// as PNG stores them) and returns `(w, h)`. `buf` is reused across calls, so a loop over frames
/// allocates once.
pub fn decode_png16_into(path: &Path, buf: &mut Vec<u8>) -> Result<(u32, u32)> {
    let bad = |m: String| Error::parse(path, None, m);
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let decoder = png::Decoder::new(std::io::BufReader::with_capacity(1 << 16, file));
    let mut reader = decoder.read_info().map_err(|e| bad(e.to_string()))?;
    let info = reader.info();
    if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Sixteen {
        return Err(bad(format!(
            "expected a 16-bit grayscale PNG, found {:?} {:?}",
            info.color_type, info.bit_depth
        )));
    }
    let (w, h) = (info.width, info.height);
    let size = reader.output_buffer_size().ok_or_else(|| bad("image too large".into()))?;
    buf.resize(size, 0);
    reader.next_frame(buf).map_err(|e| bad(e.to_string()))?;
    buf.truncate(2 * w as usize * h as usize);
    Ok((w, h))
}

/// Reads a 16-bit grayscale PNG with the `png` crate directly (no conversion layer).
pub fn read_png16(path: &Path) -> Result<Image<u16>> {
    let mut buf = Vec::new();
    let (w, h) = decode_png16_into(path, &mut buf)?;
    let data = buf.chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]])).collect();
    Ok(Image::from_vec(w, h, data))
}
