//! Depth for the pgt DCRE rendered from a scene's mesh (`eval --depth render`), where the
//! pseudo-ground-truth study renders its own with a CUDA rasteriser: `R_D` of the mesh at every
//! ground-truth pose, written as 16-bit millimetre PNGs (0 where no surface is hit, outside the
//! study's depth range like 7-Scenes' 65535), so that [`pgt_dcre`](super::pgt_dcre) reads them as
//! it reads a dataset's depth files.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::camera::Intrinsics;
use crate::error::{escaped, Error, Result};
use crate::formats::{frame_key, PoseFile};
use crate::gpu::Gpu;
use crate::model::Model;
use crate::progress::Progress;
use crate::render::{Renderer, Targets};

use super::depth_file_of;

/// The camera the depth is rendered with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthCamera {
    /// Depth image width, pixels (7-Scenes and 12-Scenes: 640).
    pub width: u32,
    /// Depth image height, pixels (480).
    pub height: u32,
    /// The RGB image width the focal lengths refer to (the pgt option `rgb_width`).
    pub rgb_width: f64,
    /// The RGB focal length for frames whose ground truth gives none (`--focal`).
    pub focal: Option<f64>,
}

impl DepthCamera {
    /// The intrinsics the study's DCRE assumes for a frame with RGB focal length `rgb_focal`:
    /// `f_d = rgb_focal · width / rgb_width` on both axes, the principal point at the image centre
    /// (`(width/2, height/2)`: pixel centres at integers, as the DCRE's eye points are).
    pub fn intrinsics(&self, rgb_focal: f64) -> Intrinsics {
        let f = rgb_focal * self.width as f64 / self.rgb_width;
        Intrinsics {
            fx: f,
            fy: f,
            cx: self.width as f64 / 2.0,
            cy: self.height as f64 / 2.0,
            width: self.width,
            height: self.height,
        }
    }
}

/// Frames rendered per submission.
const BATCH: usize = 16;

/// Renders `model`'s depth at every pose of `ground_truth` with [`DepthCamera::intrinsics`] and
/// writes it under `dir` as [`depth_file_of`] the entry's name (e.g.
/// `dir/seq-01/frame-000000.depth.png`); returns the files by [`frame_key`], for
/// [`ProtocolFrame::depth`](super::ProtocolFrame::depth).
///
/// Errors: an entry without a pose or without a focal length (none in the file, no
/// [`DepthCamera::focal`]), a render's error, a file that cannot be written.
pub fn render_pgt_depth(
    gpu: &Gpu,
    model: &Model,
    ground_truth: &PoseFile,
    camera: &DepthCamera,
    dir: &Path,
    progress: &dyn Progress,
) -> Result<HashMap<String, PathBuf>> {
    let mut jobs: Vec<(Intrinsics, Vec<(String, crate::camera::Pose)>)> = Vec::new();
    for e in &ground_truth.entries {
        let at = || format!("{}:{}", ground_truth.path.display(), e.line);
        let pose = e
            .pose
            .ok_or_else(|| Error::invalid(at(), format!("`{}` has no pose to render", escaped(&e.name))))?;
        let focal = e.focal.or(camera.focal).ok_or_else(|| {
            Error::invalid(
                at(),
                format!("`{}`: no focal length to render depth with (pass --focal)", escaped(&e.name)),
            )
        })?;
        let k = camera.intrinsics(focal);
        match jobs.last_mut() {
            Some((last, frames)) if *last == k => frames.push((e.name.clone(), pose)),
            _ => jobs.push((k, vec![(e.name.clone(), pose)])),
        }
    }
    let renderer = Renderer::new(gpu, Default::default());
    let gm = renderer.upload(model)?;
    progress.start("rendering depth", ground_truth.entries.len() as u64);
    let mut out = HashMap::with_capacity(ground_truth.entries.len());
    for (k, frames) in &jobs {
        for chunk in frames.chunks(BATCH) {
            let poses: Vec<_> = chunk.iter().map(|f| f.1).collect();
            let images = renderer.render_read_batch(&gm, &poses, k, Targets::DEPTH)?;
            let written: Vec<Result<(String, PathBuf)>> = {
                use rayon::prelude::*;
                chunk
                    .par_iter()
                    .zip(images)
                    .map(|((name, _), img)| {
                        let path = dir.join(depth_file_of(name));
                        if let Some(parent) = path.parent() {
                            std::fs::create_dir_all(parent).map_err(|e| Error::output(parent, e))?;
                        }
                        let depth =
                            img.depth.ok_or_else(|| Error::invalid(name.clone(), "no depth rendered"))?;
                        depth.save_png_mm(&path)?;
                        Ok((frame_key(name), path))
                    })
                    .collect()
            };
            for w in written {
                let (key, path) = w?;
                out.insert(key, path);
            }
            progress.advance(chunk.len() as u64);
        }
    }
    progress.finish();
    Ok(out)
}
