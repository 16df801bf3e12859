//! Rendered views written to disk under RIO10's file names ([`render_views`],
//! [`FrameImages::save_rio10`]): what `relocbench render` does, as a library call.

use std::path::{Path, PathBuf};

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::image::preview;
use crate::model::Model;
use crate::progress::Progress;

use super::{FrameImages, Renderer, Targets};

impl FrameImages {
    /// Writes the images of frame `index` into `dir` under RIO10's names:
    /// `frame-NNNNNN.color.png`, `.rendered.depth.png` (16-bit millimetres), `.instances.png`
    /// (16-bit ids), plus the colour-mapped `.depth.preview.png` and `.instances.preview.png`.
    /// Returns the paths written, in that order.
    ///
    /// Errors: [`Error::Invalid`] when a target is missing (render with [`Targets::ALL`]);
    /// [`Error::Output`] when a file cannot be written.
    pub fn save_rio10(&self, dir: &Path, index: u32) -> Result<Vec<PathBuf>> {
        let missing = |what: &str| Error::invalid(format!("frame {index}"), format!("no {what} image"));
        let color = self.color.as_ref().ok_or_else(|| missing("colour"))?;
        let depth = self.depth.as_ref().ok_or_else(|| missing("depth"))?;
        let ids = self.ids.as_ref().ok_or_else(|| missing("instance"))?;
        let path = |suffix: &str| dir.join(format!("frame-{index:06}.{suffix}"));
        let paths = [
            "color.png",
            "rendered.depth.png",
            "instances.png",
            "depth.preview.png",
            "instances.preview.png",
        ]
        .map(path);
        color.save_png(&paths[0])?;
        depth.save_png_mm(&paths[1])?;
        ids.save_png16(&paths[2])?;
        preview::depth(depth).save_png(&paths[3])?;
        preview::ids(ids).save_png(&paths[4])?;
        Ok(paths.into())
    }
}

/// Renders `model` with intrinsics `k` at every `(frame index, pose)` of `frames` on `gpu`, and
/// writes each frame's images into `out` (created if needed) with [`FrameImages::save_rio10`].
/// `progress` sees one stage `"rendering"` of one step per frame.
///
/// Errors: the upload's or a render's [`Error`]; [`Error::Output`] for a file that cannot be
/// written.
pub fn render_views(
    gpu: &Gpu,
    model: &Model,
    k: &Intrinsics,
    frames: &[(u32, Pose)],
    out: &Path,
    progress: &dyn Progress,
) -> Result<()> {
    let renderer = Renderer::new(gpu, Default::default());
    let gm = renderer.upload(model)?;
    std::fs::create_dir_all(out).map_err(|e| Error::output(out, e))?;
    progress.start("rendering", frames.len() as u64);
    for (index, pose) in frames {
        let images = renderer.render_images(&gm, pose, k, Targets::ALL)?;
        images.save_rio10(out, *index)?;
        progress.advance(1);
    }
    progress.finish();
    Ok(())
}
