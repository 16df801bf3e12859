//! The renderer and the uploaded model of the sequence a run is at: each sequence's model loaded
//! and uploaded once, its frames rendered in batches of equal intrinsics.

use std::sync::Arc;

use super::run::{FrameProblem, Rendered};
use super::{EvalFrame, Evaluation};
use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::render::{Frame, FrameImages, GpuModel, Renderer, Targets};

/// The renderer and the one uploaded model of the sequence being evaluated.
#[derive(Default)]
pub(super) struct GpuState {
    renderer: Option<Renderer>,
    model: Option<(String, std::result::Result<GpuModel, Arc<Error>>)>,
}

impl GpuState {
    /// The error of the sequence's model that could not be loaded or uploaded (taken from the
    /// cache: the run ends with it).
    pub(super) fn take_model_error(&mut self, seq: &str) -> Error {
        match self.model.take() {
            Some((_, Err(e))) => Arc::try_unwrap(e).unwrap_or_else(|e| {
                Error::invalid(format!("sequence {seq}"), format!("cannot render depth: {e}"))
            }),
            _ => Error::invalid(format!("sequence {seq}"), "cannot render depth"),
        }
    }

    /// Renders `frames` (all of sequence `seq`) at their ground-truth poses and reads them back
    /// ([`Renderer::render_read_batch`]: each frame's copies encoded right after its render pass,
    /// runs of frames submitted one ahead). A model that cannot be loaded or uploaded is a problem
    /// of those frames; a GPU failure is an error for the run.
    pub(super) fn render(
        &mut self,
        eval: &Evaluation<'_>,
        seq: &str,
        frames: &[&EvalFrame],
        targets: Targets,
    ) -> Result<Vec<Rendered<FrameImages>>> {
        let (r, model) = match self.model(eval, seq)? {
            Ok(rm) => rm,
            Err(e) => return Ok(frames.iter().map(|_| Err(FrameProblem::Render(e.clone()))).collect()),
        };
        let mut out = Vec::with_capacity(frames.len());
        for (k, poses) in batches(frames) {
            out.extend(r.render_read_batch(model, &poses, &k, targets)?.into_iter().map(Ok));
        }
        Ok(out)
    }

    /// [`GpuState::render`] without the readback: the frames stay on the GPU, or all of them
    /// share the model's problem.
    pub(super) fn render_frames(
        &mut self,
        eval: &Evaluation<'_>,
        seq: &str,
        frames: &[&EvalFrame],
        targets: Targets,
    ) -> Result<std::result::Result<Vec<Frame>, Arc<Error>>> {
        let (r, model) = match self.model(eval, seq)? {
            Ok(rm) => rm,
            Err(e) => return Ok(Err(e.clone())),
        };
        let mut out = Vec::with_capacity(frames.len());
        for (k, poses) in batches(frames) {
            out.extend(r.render_batch(model, &poses, &k, targets)?);
        }
        Ok(Ok(out))
    }

    /// The renderer and sequence `seq`'s uploaded model (loaded and uploaded when the sequence
    /// changes), or the model's problem.
    fn model(
        &mut self,
        eval: &Evaluation<'_>,
        seq: &str,
    ) -> Result<std::result::Result<(&Renderer, &GpuModel), &Arc<Error>>> {
        if self.model.as_ref().is_none_or(|(s, _)| s != seq) {
            self.model = None; // free the previous sequence's model first
                               // Load the model before creating a GPU, so a missing model needs no adapter.
            let model = match (eval.load_model)(seq) {
                Ok(m) => {
                    if self.renderer.is_none() {
                        self.renderer = Some(Renderer::new(eval.gpu()?, Default::default()));
                    }
                    self.renderer.as_ref().expect("created").upload(&m).map_err(Arc::new)
                }
                Err(e) => Err(Arc::new(e)),
            };
            self.model = Some((seq.to_string(), model));
        }
        let (_, model) = self.model.as_ref().expect("set");
        Ok(match model {
            Ok(m) => Ok((self.renderer.as_ref().expect("created with the model"), m)),
            Err(e) => Err(e),
        })
    }
}

/// `frames` in runs of equal intrinsics (all of them, in RIO10): each run's intrinsics and
/// ground-truth poses, in order.
fn batches(frames: &[&EvalFrame]) -> Vec<(Intrinsics, Vec<Pose>)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < frames.len() {
        let k = frames[i].intrinsics;
        let j = (i..frames.len()).find(|&j| frames[j].intrinsics != k).unwrap_or(frames.len());
        out.push((k, frames[i..j].iter().map(|f| f.ground_truth).collect()));
        i = j;
    }
    out
}
