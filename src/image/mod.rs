//! Images: a plain `width × height` row-major buffer, and the PNG formats of docs/conventions.md (§1).
//!
//! * colour: RGBA8 ([`ColorImage`]),
//! * depth: `f32` metres, 0 = no surface ([`DepthImage`]); on disk 16-bit PNG in millimetres,
//! * instance id: `u32`, 0 = none ([`IdImage`]); on disk 16-bit PNG.

pub(crate) mod png16;

use std::path::Path;

use crate::error::{Error, Result};

/// A row-major image: pixel `(c, r)` is `data[r * width + c]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Image<T> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height` pixels, row by row.
    pub data: Vec<T>,
}

/// RGBA8 colour image.
pub type ColorImage = Image<[u8; 4]>;
/// Linear z-depth in metres, 0 = no surface.
pub type DepthImage = Image<f32>;
/// Instance ids, 0 = none.
pub type IdImage = Image<u32>;

impl<T: Clone> Image<T> {
    /// An image filled with `value`.
    pub fn filled(width: u32, height: u32, value: T) -> Self {
        Image { width, height, data: vec![value; width as usize * height as usize] }
    }
}

impl<T> Image<T> {
    /// Wraps `data`; panics when its length is not `width × height` (a programmer error).
    pub fn from_vec(width: u32, height: u32, data: Vec<T>) -> Self {
        assert_eq!(data.len(), width as usize * height as usize, "image data length must be width × height");
        Image { width, height, data }
    }

    /// The pixel at column `c`, row `r`.
    pub fn get(&self, c: u32, r: u32) -> &T {
        &self.data[r as usize * self.width as usize + c as usize]
    }

    /// The pixel at column `c`, row `r`, mutably.
    pub fn get_mut(&mut self, c: u32, r: u32) -> &mut T {
        &mut self.data[r as usize * self.width as usize + c as usize]
    }
}

/// Metres → the 16-bit millimetre value of docs/conventions.md (§1) (round to nearest, half away
/// from zero; 0 for invalid or ≥ 65.535 m).
///
/// Without a libm `round` call, so conversion loops vectorise: `z·1000` is exact in f64 (at most
/// 34 significant bits), so adding ½ and truncating rounds exactly; NaN, ≤ 0, ∞ and
/// ≥ 65534.5 mm fail the range test and give 0 (`png16`'s tests compare it with `f64::round`).
#[inline(always)]
pub(crate) fn depth_to_mm(z: f32) -> u16 {
    let x = z as f64 * 1000.0;
    if x > 0.0 && x < 65534.5 {
        (x + 0.5) as u16
    } else {
        0
    }
}

/// The most bytes a decoded colour image may take (RGBA8): 1 GiB, a 16384×16384 image.
pub(crate) const MAX_DECODE_BYTES: u64 = 1 << 30;

/// Encodes `bytes` (`w × h` pixels of `color`) in the format of `path`'s extension in memory and
/// writes the file atomically ([`crate::atomic_write::write_atomic_bytes`]: on failure nothing is left).
fn save_encoded(path: &Path, bytes: &[u8], w: u32, h: u32, color: image::ExtendedColorType) -> Result<()> {
    let format = image::ImageFormat::from_path(path).map_err(|e| save_err(path, e))?;
    let mut encoded = std::io::Cursor::new(Vec::new());
    image::write_buffer_with_format(&mut encoded, bytes, w, h, color, format)
        .map_err(|e| save_err(path, e))?;
    crate::atomic_write::write_atomic_bytes(path, encoded.get_ref())
}

fn save_err(path: &Path, e: image::ImageError) -> Error {
    match e {
        image::ImageError::IoError(io) => Error::output(path, io),
        other => Error::invalid(path.display().to_string(), other.to_string()),
    }
}

fn load_err(path: &Path, e: image::ImageError) -> Error {
    match e {
        image::ImageError::IoError(io) => Error::io(path, io),
        other => Error::parse(path, None, other.to_string()),
    }
}

impl ColorImage {
    /// Writes an RGBA8 PNG.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        save_encoded(
            path,
            bytemuck::cast_slice(&self.data),
            self.width,
            self.height,
            image::ExtendedColorType::Rgba8,
        )
    }

    /// Reads any colour image `image` can decode (PNG, JPEG) as RGBA8: colour frames and model
    /// textures. The header's size is bounded before anything is allocated: at most 16384 pixels
    /// per side (the bound of [`crate::camera::Intrinsics::checked`]) and 1 GiB of decoded
    /// pixels (the `image` crate's `Limits`); a larger claim is an [`Error::Parse`] naming
    /// the file and the claimed size.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        use image::ImageDecoder as _;
        let reader = image::ImageReader::open(path)
            .map_err(|e| Error::io(path, e))?
            .with_guessed_format()
            .map_err(|e| Error::io(path, e))?;
        let mut decoder = reader.into_decoder().map_err(|e| load_err(path, e))?;
        let (w, h) = decoder.dimensions();
        let max = crate::camera::MAX_IMAGE_SIDE;
        let bytes = w as u64 * h as u64 * 4;
        if w > max || h > max || bytes > MAX_DECODE_BYTES {
            return Err(Error::parse(
                path,
                None,
                format!(
                    "the image header claims {w}×{h} pixels, beyond the limit of {max} per side and \
                     {MAX_DECODE_BYTES} bytes of RGBA; refused before decoding"
                ),
            ));
        }
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(max);
        limits.max_image_height = Some(max);
        limits.max_alloc = Some(MAX_DECODE_BYTES);
        decoder.set_limits(limits).map_err(|e| load_err(path, e))?;
        let img = image::DynamicImage::from_decoder(decoder).map_err(|e| load_err(path, e))?.into_rgba8();
        let (w, h) = img.dimensions();
        Ok(Image::from_vec(w, h, bytemuck::cast_slice(img.as_raw()).to_vec()))
    }
}

impl DepthImage {
    /// Writes the 16-bit millimetre PNG of docs/conventions.md (§1), through the crate's one 16-bit
    /// PNG writer (zlib-rs level 4, Up filter: the files `relocbench synth` writes).
    pub fn save_png_mm(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::image::png16::write_depth_png(path.as_ref(), self)
    }

    /// Reads a 16-bit millimetre depth PNG into metres (0 stays 0), through the crate's one 16-bit
    /// PNG reader (the one `eval`, `stats` and the dataset reader use): an 8-bit file is refused with an
    /// [`Error::Parse`] naming it.
    pub fn load_png_mm(path: impl AsRef<Path>) -> Result<Self> {
        crate::image::png16::read_depth_png(path.as_ref())
    }

    /// The depth quantised to millimetres, as it would read back from [`DepthImage::save_png_mm`].
    pub fn quantized_mm(&self) -> Self {
        Image::from_vec(
            self.width,
            self.height,
            self.data.iter().map(|&z| depth_to_mm(z) as f32 / 1000.0).collect(),
        )
    }
}

impl IdImage {
    /// Writes a 16-bit PNG of the ids, through the crate's one 16-bit PNG writer. Fails when an id
    /// exceeds 65535.
    pub fn save_png16(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::image::png16::write_ids_png(path.as_ref(), self)
    }

    /// Reads a 16-bit instance PNG through the crate's one 16-bit PNG reader (8-bit files
    /// are refused, as for depth).
    pub(crate) fn load_png16(path: impl AsRef<Path>) -> Result<Self> {
        crate::image::png16::read_ids_png(path.as_ref())
    }
}

/// Colour maps for looking at depth and ids (previews, not data; written by
/// [`crate::FrameImages::save_rio10`]).
pub(crate) mod preview {
    use super::*;

    fn turbo(t: f64) -> [u8; 4] {
        // Polynomial fit of Google's Turbo colour map.
        let t = t.clamp(0.0, 1.0);
        let r = 0.13572138
            + t * (4.6153926
                + t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
        let g = 0.09140261
            + t * (2.19418839 + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
        let b = 0.1066733
            + t * (12.64194608
                + t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
        let q = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        [q(r), q(g), q(b), 255]
    }

    /// Depth as a Turbo colour map between the image's valid min and max; invalid pixels black.
    pub(crate) fn depth(d: &DepthImage) -> ColorImage {
        let valid = d.data.iter().copied().filter(|z| *z > 0.0 && z.is_finite());
        let (lo, hi) = valid.fold((f32::INFINITY, 0.0f32), |(lo, hi), z| (lo.min(z), hi.max(z)));
        let span = (hi - lo).max(1e-6) as f64;
        Image::from_vec(
            d.width,
            d.height,
            d.data
                .iter()
                .map(
                    |&z| {
                        if z > 0.0 && z.is_finite() {
                            turbo((z - lo) as f64 / span)
                        } else {
                            [0, 0, 0, 255]
                        }
                    },
                )
                .collect(),
        )
    }

    /// Instance ids as distinct hashed colours; id 0 black.
    pub(crate) fn ids(l: &IdImage) -> ColorImage {
        Image::from_vec(
            l.width,
            l.height,
            l.data
                .iter()
                .map(|&id| {
                    if id == 0 {
                        return [0, 0, 0, 255];
                    }
                    let h = id.wrapping_mul(0x9E37_79B1).rotate_left(13).wrapping_mul(0x85EB_CA6B);
                    [(h >> 24) as u8 | 0x30, (h >> 16) as u8 | 0x30, (h >> 8) as u8 | 0x30, 255]
                })
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mm_rounding() {
        assert_eq!(depth_to_mm(0.0), 0);
        assert_eq!(depth_to_mm(f32::NAN), 0);
        assert_eq!(depth_to_mm(-1.0), 0);
        assert_eq!(depth_to_mm(1.2344), 1234);
        assert_eq!(depth_to_mm(1.2346), 1235);
        assert_eq!(depth_to_mm(65.534), 65534);
        assert_eq!(depth_to_mm(65.535), 0);
        assert_eq!(depth_to_mm(100.0), 0);
    }

    #[test]
    fn png_round_trips() {
        let dir = std::env::temp_dir().join(format!("relocbench-img-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let d = Image::from_vec(3, 2, vec![0.0, 1.0, 2.0006, 0.0014, 70.0, 3.2]);
        d.save_png_mm(dir.join("d.png")).unwrap();
        let back = DepthImage::load_png_mm(dir.join("d.png")).unwrap();
        assert_eq!(back.data, vec![0.0, 1.0, 2.001, 0.001, 0.0, 3.2]);
        let l = Image::from_vec(2, 2, vec![0, 1, 65535, 7]);
        l.save_png16(dir.join("l.png")).unwrap();
        assert_eq!(IdImage::load_png16(dir.join("l.png")).unwrap(), l);
        assert!(Image::from_vec(1, 1, vec![70000u32]).save_png16(dir.join("x.png")).is_err());
        let c = Image::from_vec(2, 1, vec![[1, 2, 3, 255], [250, 128, 0, 255]]);
        c.save_png(dir.join("c.png")).unwrap();
        assert_eq!(ColorImage::load(dir.join("c.png")).unwrap(), c);
        std::fs::remove_dir_all(&dir).ok();
    }
}
