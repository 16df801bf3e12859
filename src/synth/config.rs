//! What to generate ([`SynthConfig`], [`SynthSize`] presets) and what was written
//! ([`SynthSummary`]).

use std::path::PathBuf;

use crate::dataset::Split;

/// Preset dataset sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SynthSize {
    /// 2 scenes with 4 and 3 sequences, 64 frames each, 15–18 objects: tests and the demo.
    #[default]
    Small,
    /// 4 scenes × 5 sequences, 200 frames each, 15–30 objects.
    Medium,
    /// 10 scenes with RIO10's 74 sequences (10 train, 10 val, 54 test), 600 frames each by
    /// default, 15–40 objects.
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

    /// Default frames per sequence.
    pub(crate) fn frames_per_sequence(self) -> usize {
        match self {
            SynthSize::Small => 64,
            SynthSize::Medium => 200,
            SynthSize::Full => 600,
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
    /// Overrides the preset's frames per sequence (at least 2).
    pub frames_per_sequence: Option<usize>,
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
