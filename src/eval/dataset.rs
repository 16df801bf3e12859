//! Building an [`Evaluation`] from a [`Dataset`] and a selection.

use std::collections::BTreeMap;

use super::{DatasetProblems, EvalFrame, EvalOptions, Evaluation};
use crate::dataset::{Dataset, Sequence, Split};
use crate::error::{Error, Result};

/// Which frames to evaluate.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Selection {
    /// Every sequence of a split.
    Split(Split),
    /// Named sequences (`seq01_02`, …).
    Sequences(Vec<String>),
}

impl Selection {
    /// The selected sequences of `data`, each once (a name given twice counts once, at its first
    /// place); an unknown sequence name is an error.
    pub fn sequences<'d>(&self, data: &'d Dataset) -> Result<Vec<&'d Sequence>> {
        match self {
            Selection::Split(s) => Ok(data.split(*s)),
            Selection::Sequences(names) => {
                let mut seen = std::collections::HashSet::new();
                names
                    .iter()
                    .filter(|n| seen.insert(n.as_str()))
                    .map(|n| {
                        data.sequence(n).ok_or_else(|| {
                            let known: Vec<&str> = data.sequences().iter().map(|s| s.name.as_str()).collect();
                            Error::invalid(
                                format!("sequence {n}"),
                                format!("not in the dataset (known: {})", known.join(", ")),
                            )
                        })
                    })
                    .collect()
            }
        }
    }
}

impl<'a> Evaluation<'a> {
    /// Prepares the evaluation of `selection` in `data`: its ground-truth frames (frames without
    /// ground truth are listed in `Evaluation::dataset_problems`), their depth PNGs and instance
    /// PNGs where present, the sequences' object motions (for `Obj.`) and model loaders.
    pub fn new(data: &'a Dataset, selection: &Selection, options: EvalOptions) -> Result<Self> {
        let seqs = selection.sequences(data)?;
        let gt = data.ground_truth(&seqs)?;
        let mut problems = DatasetProblems::default();
        for id in &gt.missing {
            problems.no_ground_truth.push(|| id.clone());
        }
        let mut frames = Vec::with_capacity(gt.poses.len());
        for (id, pose) in &gt.poses {
            let (sequence, entry) = match data.frame(id) {
                Some((seq, f)) => (seq, Some(f)),
                None => {
                    let name = id.split_once('/').map_or(id.as_str(), |(s, _)| s);
                    match seqs.iter().find(|s| s.name == name) {
                        Some(seq) => (*seq, None),
                        None => continue,
                    }
                }
            };
            frames.push(EvalFrame {
                id: id.clone(),
                sequence: sequence.name.clone(),
                intrinsics: sequence.intrinsics,
                ground_truth: *pose,
                depth: entry.and_then(|f| f.depth.clone()).filter(|p| p.is_file()),
                instances: entry.and_then(|f| f.instances.clone()).filter(|p| p.is_file()),
            });
        }
        let mut motions = BTreeMap::new();
        for seq in &seqs {
            let m = data.object_motions(&seq.name)?;
            if !m.is_empty() {
                motions.insert(
                    seq.name.clone(),
                    m.iter().map(|o| (o.instance, o.reference_to_rescan)).collect(),
                );
            }
        }
        let loader = move |name: &str| -> Result<crate::model::Model> {
            let seq = data
                .sequence(name)
                .ok_or_else(|| Error::invalid(format!("sequence {name}"), "not in the dataset"))?;
            seq.load_model()
        };
        let mut eval = Evaluation::from_frames(frames, motions, Box::new(loader), options)?;
        eval.dataset_problems = problems;
        Ok(eval)
    }
}
