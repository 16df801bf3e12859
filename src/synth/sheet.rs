//! A contact sheet of a dataset's rescans: for a few frames of every val sequence, the reference
//! scan rendered from the frame's pose above the rescan's own colour frame, so a person sees the
//! changes (moved objects, light, reconstruction) at a glance.

use std::path::Path;

use crate::dataset::{Dataset, Split};
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::image::ColorImage;
use crate::render::{Renderer, Targets};

/// Frames per sequence on the sheet.
const COLUMNS: usize = 4;
/// At most this many sequences (rows of pairs).
const MAX_SEQUENCES: usize = 3;
/// Gap between images, pixels.
const GAP: u32 = 6;

/// Writes a contact sheet PNG of `data`'s val sequences (test sequences when there are none) to
/// `path`: for 4 evenly spaced frames of each of up to three sequences, the reference
/// scan's model rendered at the frame's pose (upper image) and the sequence's colour frame (lower
/// image), both at half resolution, rendered on the caller's `gpu`.
pub fn write_contact_sheet(gpu: &Gpu, data: &Dataset, path: &Path) -> Result<()> {
    let renderer = Renderer::new(gpu, Default::default());
    let mut seqs = data.split(Split::Val);
    if seqs.is_empty() {
        seqs = data.split(Split::Test);
    }
    seqs.truncate(MAX_SEQUENCES);
    let mut rows: Vec<Vec<(ColorImage, ColorImage)>> = Vec::new();
    for seq in seqs {
        let Some(reference) = data.reference_of(&seq.name) else { continue };
        let model = renderer.upload(&reference.load_model()?)?;
        let n = seq.frames.len();
        let mut row = Vec::new();
        for c in 0..COLUMNS.min(n) {
            let f = &seq.frames[c * (n - 1) / (COLUMNS - 1).max(1)];
            let pose = seq.load_pose(f)?;
            let img = renderer.render_images(&model, &pose, &seq.intrinsics, Targets::COLOR)?;
            let rendered = img.color.ok_or_else(|| Error::Gpu("colour target missing".into()))?;
            let color = f.color.as_ref().ok_or_else(|| Error::invalid(f.id.clone(), "no colour frame"))?;
            row.push((half(&rendered), half(&ColorImage::load(color)?)));
        }
        rows.push(row);
    }
    let (w, h) = rows.iter().flatten().next().map(|(a, _)| (a.width, a.height)).ok_or_else(|| {
        Error::invalid(data.root.display().to_string(), "no sequence with frames for a contact sheet")
    })?;
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0) as u32;
    let (sw, sh) = (cols * (w + GAP) + GAP, rows.len() as u32 * (2 * h + 3 * GAP) + GAP);
    let mut sheet = ColorImage::filled(sw, sh, [255, 255, 255, 255]);
    for (r, row) in rows.iter().enumerate() {
        let y0 = GAP + r as u32 * (2 * h + 3 * GAP);
        for (c, (top, bottom)) in row.iter().enumerate() {
            let x0 = GAP + c as u32 * (w + GAP);
            blit(&mut sheet, top, x0, y0);
            blit(&mut sheet, bottom, x0, y0 + h + GAP);
        }
    }
    sheet.save_png(path)
}

/// 2×2 box-filtered half-size copy.
fn half(img: &ColorImage) -> ColorImage {
    let (w, h) = (img.width / 2, img.height / 2);
    let data = (0..w * h)
        .map(|i| {
            let (x, y) = (2 * (i % w), 2 * (i / w));
            let mut out = [0u8, 0, 0, 255];
            for (k, o) in out.iter_mut().enumerate().take(3) {
                let s: u32 = [(x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1)]
                    .iter()
                    .map(|&(a, b)| img.get(a, b)[k] as u32)
                    .sum();
                *o = ((s + 2) / 4) as u8;
            }
            out
        })
        .collect();
    ColorImage::from_vec(w, h, data)
}

fn blit(dst: &mut ColorImage, src: &ColorImage, x0: u32, y0: u32) {
    for y in 0..src.height {
        for x in 0..src.width {
            *dst.get_mut(x0 + x, y0 + y) = *src.get(x, y);
        }
    }
}
