//! Fast 16-bit grayscale PNG writing and reading for depth (mm) and instance images.
//!
//! The evaluation decodes tens of thousands of depth PNGs, so the generator writes them with the
//! `png` crate's `Compression::Fast` (fdeflate, which `png`'s decoder also reads on a fast path)
//! and a fixed row filter ([`DEPTH_FILTER`]); `benches/synth.rs` measures decode times of the
//! settings. Files are ordinary PNGs any decoder reads.

use std::io::BufWriter;
use std::path::Path;

use crate::error::{Error, Result};
use crate::image::{depth_to_mm, DepthImage, IdImage, Image};

/// The row filter used for depth and instance PNGs.
pub const DEPTH_FILTER: png::Filter = png::Filter::Up;

/// Writes `data` (`w × h` values, row-major) as a 16-bit grayscale PNG with `compression` and
/// `filter`.
pub fn write_png16_with(
    path: &Path,
    w: u32,
    h: u32,
    data: &[u16],
    compression: png::Compression,
    filter: png::Filter,
) -> Result<()> {
    assert_eq!(data.len(), w as usize * h as usize, "png16 data length must be w × h");
    let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut enc = png::Encoder::new(BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    enc.set_compression(compression);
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

/// Writes a depth image as the 16-bit millimetre PNG of SPEC §1 with the fast settings.
pub fn write_depth_png(path: &Path, depth: &DepthImage) -> Result<()> {
    let mm: Vec<u16> = depth.data.iter().map(|&z| depth_to_mm(z)).collect();
    write_png16_with(path, depth.width, depth.height, &mm, png::Compression::Fast, DEPTH_FILTER)
}

/// Writes an instance image as a 16-bit PNG with the fast settings; ids above 65535 are an error.
pub fn write_ids_png(path: &Path, ids: &IdImage) -> Result<()> {
    let mut v = Vec::with_capacity(ids.len());
    for &id in &ids.data {
        v.push(u16::try_from(id).map_err(|_| {
            Error::invalid(path.display().to_string(), format!("instance id {id} does not fit 16 bits"))
        })?);
    }
    write_png16_with(path, ids.width, ids.height, &v, png::Compression::Fast, DEPTH_FILTER)
}

/// Reads a 16-bit grayscale PNG with the `png` crate directly (no conversion layer).
pub fn read_png16(path: &Path) -> Result<Image<u16>> {
    let bad = |m: String| Error::parse(path, None, m);
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let decoder = png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = decoder.read_info().map_err(|e| bad(e.to_string()))?;
    let info = reader.info();
    if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Sixteen {
        return Err(bad(format!(
            "expected a 16-bit grayscale PNG, found {:?} {:?}",
            info.color_type, info.bit_depth
        )));
    }
    let (w, h) = (info.width, info.height);
    let mut buf = vec![0u8; reader.output_buffer_size().ok_or_else(|| bad("image too large".into()))?];
    reader.next_frame(&mut buf).map_err(|e| bad(e.to_string()))?;
    let data =
        buf.chunks_exact(2).take(w as usize * h as usize).map(|b| u16::from_be_bytes([b[0], b[1]])).collect();
    Ok(Image::from_vec(w, h, data))
}
