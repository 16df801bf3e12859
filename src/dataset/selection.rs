//! Which sequences of a dataset a run covers.

use super::{Dataset, Sequence, Split};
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
