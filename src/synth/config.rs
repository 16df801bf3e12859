//! What to generate ([`SynthConfig`], [`SynthSize`] presets) and what was written
//! ([`SynthSummary`]).

use std::path::PathBuf;

use crate::dataset::Split;

/// Preset dataset sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SynthSize {
    /// 2 scenes with 4 and 3 sequences, 64 frames each, 15–18 objects: tests and the demo.
    /// Every 10th frame of a 30 Hz hand-held trajectory (3 frames per second, 21 s per sequence).
    #[default]
    Small,
    /// 4 scenes × 5 sequences, 200 frames each, 15–30 objects: every 5th frame of a 30 Hz
    /// trajectory (6 frames per second, 33 s per sequence).
    Medium,
    /// 10 scenes with RIO10's 74 sequences (10 train, 10 val, 54 test), 15–40 objects, every
    /// frame of a 30 Hz trajectory. Sequence lengths vary like RIO10's (log-normal, median 2,430
    /// frames; the 10 val sequences take its quantiles, about 34,000 frames in all).
    Full,
}

impl SynthSize {
    /// Test sequences per scene.
    pub(crate) fn tests_per_scene(self) -> Vec<usize> {
        match self {
            SynthSize::Small => vec![2, 1],
            SynthSize::Medium => vec![3; 4],
            // RIO10 has 54 test sequences over 10 scenes; this per-scene split is ours.
            SynthSize::Full => vec![8, 5, 4, 6, 5, 5, 5, 6, 5, 5],
        }
    }

    /// Default frames per sequence (`None`: drawn per sequence, [`SynthSize::Full`]).
    pub(crate) fn frames_per_sequence(self) -> Option<usize> {
        match self {
            SynthSize::Small => Some(64),
            SynthSize::Medium => Some(200),
            SynthSize::Full => None,
        }
    }

    /// Written frames are every `stride`-th frame of the 30 Hz trajectory.
    pub(crate) fn stride(self) -> usize {
        match self {
            SynthSize::Small => 10,
            SynthSize::Medium => 5,
            SynthSize::Full => 1,
        }
    }

    /// Object count range per scene.
    pub(crate) fn objects(self) -> (usize, usize) {
        match self {
            SynthSize::Small => (15, 18),
            SynthSize::Medium => (15, 30),
            SynthSize::Full => (15, 40),
        }
    }
}

/// What to generate.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct SynthConfig {
    /// The seed: same seed, same files.
    pub seed: u64,
    /// Preset size.
    pub size: SynthSize,
    /// Overrides the preset's frames per sequence (at least 2; every sequence gets this many).
    pub frames_per_sequence: Option<usize>,
    /// Overrides the preset's frame spacing: write every `n`-th frame of the 30 Hz trajectories
    /// (at least 1). With [`SynthSize::Full`]'s drawn lengths a sequence then has
    /// `ceil(length / n)` frames, a systematic subsample of the full sequence.
    pub frame_stride: Option<usize>,
    /// Overrides the number of scenes (the first `n` of the preset; at least 1).
    pub scenes: Option<usize>,
    /// Image size override `(width, height)` (intrinsics scaled from RIO10's 540×960); `None` =
    /// 540×960.
    pub image_size: Option<(u32, u32)>,
    /// Write only the sequences of these splits (`None` = all). The root files still describe
    /// the whole dataset, so the result reads like a partial RIO10 download: the sequences not
    /// written are reported missing by [`crate::dataset::Dataset::problems`]. Every sequence is
    /// planned as in the whole dataset, so a written sequence is byte-identical to the same
    /// sequence of the whole dataset.
    pub splits: Option<Vec<Split>>,
}

impl SynthConfig {
    /// The frame spacing: the written frames are every `stride()`-th frame of the 30 Hz
    /// trajectories ([`SynthConfig::frame_stride`], else the preset's: 10 small, 5 medium, 1 full).
    pub fn stride(&self) -> usize {
        self.frame_stride.unwrap_or(self.size.stride())
    }
}

/// What [`generate`](super::generate) wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SynthSummary {
    /// The dataset root.
    pub root: PathBuf,
    /// Scenes.
    pub scenes: usize,
    /// Sequences.
    pub sequences: usize,
    /// Frames over all sequences.
    pub frames: usize,
    /// Rigid object motions over all rescans.
    pub rigid_motions: usize,
    /// Removed objects over all rescans.
    pub removed: usize,
}

/// One line: `wrote ROOT: S scenes, Q sequences, F frames, M moved objects, R removed`.
impl std::fmt::Display for SynthSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "wrote {}: {} scenes, {} sequences, {} frames, {} moved objects, {} removed",
            self.root.display(),
            self.scenes,
            self.sequences,
            self.frames,
            self.rigid_motions,
            self.removed
        )
    }
}
