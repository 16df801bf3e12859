//! The stream of [`Statistics::rows`]: pipelined runs of chunks, the GPU stage of one chunk on a
//! scoped thread while this thread runs the CPU stage of the one before.

use std::collections::VecDeque;

use super::{Staged, Statistics, StatsRow};
use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::render::GpuModel;

impl<'d> Statistics<'d> {
    /// The rows as a stream, one per ground-truth frame, computed a chunk at a time.
    /// `progress` sees one stage `"stats"` with one step per ground-truth frame. After an error
    /// the stream ends.
    pub fn rows<'s>(&'s self, progress: &'s dyn Progress) -> impl Iterator<Item = Result<StatsRow>> + 's {
        self.rows_in_runs(progress, PIPELINE_FRAMES)
    }

    /// [`Statistics::rows`] with pipelined runs of `run_frames` frames (whole chunks, at least one).
    pub(super) fn rows_in_runs<'s>(
        &'s self,
        progress: &'s dyn Progress,
        run_frames: usize,
    ) -> StatsRows<'s, 'd> {
        StatsRows {
            stats: self,
            run_frames,
            progress,
            seq: 0,
            pos: 0,
            models: None,
            hint: None,
            ready: VecDeque::new(),
            error: None,
            started: false,
            done: false,
        }
    }
}

/// The stream of [`Statistics::rows`]: `Result<StatsRow>` items, one per ground-truth frame.
pub(super) struct StatsRows<'s, 'd> {
    stats: &'s Statistics<'d>,
    progress: &'s dyn Progress,
    /// Frames per pipelined run ([`PIPELINE_FRAMES`]).
    run_frames: usize,
    /// Index in the plan of the sequence of the last chunk done.
    seq: usize,
    /// The end of the last chunk done in that sequence.
    pos: usize,
    /// The uploaded models of the sequence the last run ended in.
    models: Option<Models>,
    /// The previous frame's η winner in the current sequence's training poses.
    hint: Option<usize>,
    ready: VecDeque<StatsRow>,
    /// An error of the last run, returned after the rows that came before it.
    error: Option<Error>,
    started: bool,
    done: bool,
}

impl std::fmt::Debug for StatsRows<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StatsRows")
            .field("sequence", &self.stats.plan.get(self.seq).map(|p| &p.seq.name))
            .field("next_frame", &self.pos)
            .field("ready", &self.ready.len())
            .field("done", &self.done)
            .finish()
    }
}

/// Frames one pipelined run of [`StatsRows::fill`] carries at most (whole chunks, at least one);
/// the run's rows come out when it ends.
const PIPELINE_FRAMES: usize = 256;

/// Chunks the GPU stage may stage ahead of the CPU stage. Each staged frame holds its depth image,
/// so at most `(STAGED_AHEAD + 2) · chunk` frames are in memory: one in the CPU stage, this many
/// in the channel, one in the GPU stage.
const STAGED_AHEAD: usize = 1;

/// A sequence's uploaded rescan and reference models.
#[derive(Debug)]
struct Models {
    seq: usize,
    m: GpuModel,
    m_ref: GpuModel,
}

/// What the GPU stage hands the CPU stage: the sequence, the chunk's frame range, its frames.
type StagedChunk<'a> = (usize, usize, usize, Result<Vec<Staged<'a, 'a>>>);

impl StatsRows<'_, '_> {
    /// Computes the next run of chunks (up to `run_frames` frames, across sequences) into
    /// `ready`; `false` when every frame is done. The run is a two-stage pipeline: a scoped thread
    /// runs the GPU stage of chunk after chunk (uploading each sequence's models when it starts),
    /// a bounded channel of [`STAGED_AHEAD`] chunks hands them to this thread, which runs the CPU
    /// stage of chunk `i` on the current rayon pool while the GPU stage renders chunk `i + 1`.
    /// Rows come out in the same order as without the pipeline.
    fn fill(&mut self) -> Result<bool> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let stats = self.stats;
        let plan = &stats.plan;
        let chunk = stats.options.chunk;
        let mut jobs = Vec::new();
        let (mut seq, mut pos, mut frames) = (self.seq, self.pos, 0);
        while seq < plan.len() && (jobs.is_empty() || frames < self.run_frames) {
            if pos >= plan[seq].frames.len() {
                seq += 1;
                pos = 0;
                continue;
            }
            let end = (pos + chunk).min(plan[seq].frames.len());
            jobs.push((seq, pos, end));
            frames += end - pos;
            pos = end;
        }
        if jobs.is_empty() {
            return Ok(false);
        }
        let models = self.models.take();
        let (ready, hint, progress) = (&mut self.ready, &mut self.hint, self.progress);
        let (done_seq, done_pos) = (&mut self.seq, &mut self.pos);
        let (models, result) = std::thread::scope(|scope| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<StagedChunk>(STAGED_AHEAD);
            let gpu_stage = scope.spawn(move || -> Option<Models> {
                let mut models = models;
                for (seq, start, end) in jobs {
                    let p = &plan[seq];
                    if models.as_ref().is_none_or(|m| m.seq != seq) {
                        drop(models.take()); // free the previous sequence's models first
                        let upload = || -> Result<Models> {
                            let m = stats.renderer.upload(&p.seq.load_model()?)?;
                            let m_ref = stats.renderer.upload(&p.reference.load_model()?)?;
                            Ok(Models { seq, m, m_ref })
                        };
                        match upload() {
                            Ok(m) => models = Some(m),
                            Err(e) => {
                                let _ = tx.send((seq, start, end, Err(e)));
                                return None;
                            }
                        }
                    }
                    let ms = models.as_ref().expect("uploaded above");
                    let staged = stats.gpu_stage(p, &ms.m, &ms.m_ref, &p.frames[start..end]);
                    let failed = staged.is_err();
                    // A closed channel: the CPU stage stopped on an error.
                    if tx.send((seq, start, end, staged)).is_err() || failed {
                        break;
                    }
                }
                models
            });
            // The CPU stage owns the receiver: when it stops (done or on an error) the GPU stage's
            // next send fails and it ends too.
            let cpu_stage = move || -> Result<()> {
                for (seq, start, end, staged) in rx {
                    let staged = staged?;
                    if seq != *done_seq {
                        *hint = None; // the hint indexes the previous sequence's training poses
                    }
                    ready.extend(stats.cpu_stage(&plan[seq], staged, hint)?);
                    progress.advance((end - start) as u64);
                    (*done_seq, *done_pos) = (seq, end);
                }
                Ok(())
            };
            let result = cpu_stage();
            let models = gpu_stage.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic));
            (models, result)
        });
        self.models = models;
        if let Err(e) = result {
            // The rows of the chunks before the error come out first.
            if self.ready.is_empty() {
                return Err(e);
            }
            self.error = Some(e);
        }
        Ok(true)
    }
}

impl Iterator for StatsRows<'_, '_> {
    type Item = Result<StatsRow>;

    fn next(&mut self) -> Option<Result<StatsRow>> {
        loop {
            if let Some(row) = self.ready.pop_front() {
                return Some(Ok(row));
            }
            if self.done {
                return None;
            }
            if !self.started {
                self.progress.start("stats", self.stats.frame_count() as u64);
                self.started = true;
            }
            match self.fill() {
                Ok(true) => {}
                Ok(false) => {
                    self.done = true;
                    self.progress.finish();
                    return None;
                }
                Err(e) => {
                    self.done = true;
                    self.progress.finish();
                    return Some(Err(e));
                }
            }
        }
    }
}
