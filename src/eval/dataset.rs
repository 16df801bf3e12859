//! Building an [`Evaluation`] from a [`Dataset`] and a selection.

use std::collections::BTreeMap;

use super::{EvalFrame, EvalOptions, Evaluation};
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
    /// The selected sequences of `data`; an unknown sequence name is an error.
    pub fn sequences<'d>(&self, data: &'d Dataset) -> Result<Vec<&'d Sequence>> {
        match self {
            Selection::Split(s) => Ok(data.split(*s)),
            Selection::Sequences(names) => names
                .iter()
                .map(|n| {
                    data.sequence(n).ok_or_else(|| {
                        let known: Vec<&str> = data.sequences().iter().map(|s| s.name.as_str()).collect();
                        Error::invalid(
                            format!("sequence {n}"),
                            format!("not in the dataset (known: {})", known.join(", ")),
                        )
                    })
                })
                .collect(),
        }
    }
}

impl<'a> Evaluation<'a> {
    /// Prepares the evaluation of `selection` in `data`: its ground-truth frames (frames without
    /// ground truth are listed in [`Evaluation::dataset_problems`]), their depth PNGs and instance
    /// PNGs where present, the sequences' object motions (for `Obj.`) and model loaders.
    pub fn new(data: &'a Dataset, selection: &Selection, options: EvalOptions) -> Result<Self> {
        let seqs = selection.sequences(data)?;
        let gt = data.ground_truth(&seqs)?;
        let mut problems: Vec<String> = Vec::new();
        if !gt.missing.is_empty() {
            problems.push(format!(
                "{} frame(s) have no ground-truth pose and are not evaluated (first: {})",
                gt.missing.len(),
                gt.missing.iter().take(5).cloned().collect::<Vec<_>>().join(", ")
            ));
        }
        let mut frames = Vec::with_capacity(gt.poses.len());
        let mut motions = BTreeMap::new();
        for seq in &seqs {
            for f in &seq.frames {
                let Some(pose) = gt.poses.get(&f.id) else { continue };
                frames.push(EvalFrame {
                    id: f.id.clone(),
                    sequence: seq.name.clone(),
                    intrinsics: seq.intrinsics,
                    ground_truth: *pose,
                    depth: Some(f.depth.clone()).filter(|p| p.is_file()),
                    instances: f.instances.clone().filter(|p| p.is_file()),
                });
            }
            let m = data.object_motions(seq)?;
            if !m.is_empty() {
                motions.insert(seq.name.clone(), m.iter().map(|o| (o.instance, o.reference_to_rescan)).collect());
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
