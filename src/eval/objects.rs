//! Stage 4 of a run, object re-localization (docs/measures.md#object-relocalization (§9)): the
//! failed predictions of frames in sequences with moved objects, against each moved object.

use rayon::prelude::*;

use super::depth::FrameDepth;
use super::run::{Chunk, ChunkDepth, FrameProblem, MethodRun, Rendered, RunState};
use super::{DepthMode, EvalFrame, Evaluation, FrameError};
use crate::error::Result;
use crate::gpu::readback;
use crate::image::{DepthImage, IdImage, Image};
use crate::render::Targets;

impl Evaluation<'_> {
    /// Stage 4, object re-localization (docs/measures.md#object-relocalization (§9)): in sequences with moved objects, each failed
    /// prediction is checked against the camera pose relative to each moved object; the frame's
    /// instance ids come from its PNG or are rendered.
    pub(super) fn relocalize_objects(
        &self,
        chunk: &Chunk<'_>,
        depth: &ChunkDepth<'_>,
        methods: &[MethodRun],
        results: &mut [Vec<Option<FrameError>>],
        state: &mut RunState,
    ) -> Result<()> {
        let Some(motions) = self.motions.get(chunk.sequence).filter(|m| !m.is_empty()) else {
            return Ok(());
        };
        let n = chunk.frames.len();
        let need: Vec<usize> =
            (0..n).filter(|&i| results[i].iter().flatten().any(FrameError::failed)).collect();
        let mut ids: Vec<Option<Rendered<IdImage>>> = (0..n).map(|_| None).collect();
        let mut from_gpu = Vec::new();
        for &i in &need {
            match &chunk.frames[i].instances {
                Some(path) if self.options.depth != DepthMode::Render => {
                    ids[i] = Some(IdImage::load_png16(path).map_err(FrameProblem::Read));
                }
                _ => from_gpu.push(i),
            }
        }
        if !from_gpu.is_empty() {
            let frames: Vec<&EvalFrame> = from_gpu.iter().map(|&i| &chunk.frames[i]).collect();
            let ids_only = Targets { color: false, depth: false, ids: true };
            let rendered = state.gpu.render(self, chunk.sequence, &frames, ids_only)?;
            for (&i, r) in from_gpu.iter().zip(rendered) {
                ids[i] = Some(r.map(|img| img.ids.expect("ids rendered")));
            }
        }
        // Depth still on the GPU is read back for these frames only.
        let on_gpu: Vec<(usize, &wgpu::Texture)> = need
            .iter()
            .filter_map(|&i| match depth.get(i) {
                Some(Ok(FrameDepth::Texture(t))) if matches!(ids[i], Some(Ok(_))) => Some((i, t)),
                _ => None,
            })
            .collect();
        let mut read_back: Vec<Option<DepthImage>> = (0..n).map(|_| None).collect();
        if !on_gpu.is_empty() {
            let textures: Vec<&wgpu::Texture> = on_gpu.iter().map(|&(_, t)| t).collect();
            let data = readback::read_textures(self.gpu()?, &textures)?;
            for (&(i, t), bytes) in on_gpu.iter().zip(data) {
                read_back[i] =
                    Some(Image::from_vec(t.width(), t.height(), bytemuck::pod_collect_to_vec(&bytes)));
            }
        }
        results.par_iter_mut().enumerate().for_each(|(i, per_frame)| {
            let (Some(Ok(d)), Some(Ok(l))) = (depth.get(i), &ids[i]) else { return };
            if d.size() != (l.width, l.height) {
                return;
            }
            let Some(d) = &d.to_image().or_else(|| read_back[i].clone()) else { return };
            let f = &chunk.frames[i];
            for (m, r) in per_frame.iter_mut().enumerate() {
                let Some(e) = r else { continue };
                if e.failed() {
                    let pred = methods[m].poses[chunk.start + i].expect("predicted");
                    e.object_relocalized = crate::measures::object_relocalization(
                        d,
                        l,
                        &f.intrinsics,
                        &f.ground_truth,
                        &pred,
                        motions,
                    )
                    .is_some();
                }
            }
        });
        for &i in &need {
            if let Some(Err(e)) = &ids[i] {
                state
                    .no_instance_ids
                    .push(|| format!("{}: no instance ids for Obj.: {e}", chunk.frames[i].id));
            }
        }
        Ok(())
    }
}
