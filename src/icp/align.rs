//! Coarse-to-fine point-to-plane ICP of many source/target pairs at once (docs/icp.md#alignment).

use std::time::{Duration, Instant};

use glam::DMat4;

use super::gpu::{GpuPointMap, IcpJob, IcpReducer};
use super::sums::{step_transform, IcpGates, IcpSums};
use crate::error::{Error, Result};

/// One level of the coarse-to-fine schedule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcpLevel {
    /// Gauss–Newton iterations at most.
    pub iterations: usize,
    /// The association gates.
    pub gates: IcpGates,
}

/// The schedule: `levels[0]` is the finest pyramid level (the pyramids' index 0), the alignment
/// runs from the last (coarsest) to the first. A level stops early when a step moves less than
/// `min_step_m` metres and `min_step_deg` degrees.
#[derive(Clone, Debug, PartialEq)]
pub struct IcpOptions {
    /// Per pyramid level, finest first.
    pub levels: Vec<IcpLevel>,
    /// Convergence threshold on the translation of a step (metres).
    pub min_step_m: f64,
    /// Convergence threshold on the rotation of a step (degrees).
    pub min_step_deg: f64,
}

impl Default for IcpOptions {
    /// Three levels (finest first): 6 iterations with gates 5 cm / 20°, 8 with 15 cm / 30°, 10
    /// with 40 cm / 45° (wide coarse gates pull in starts up to ≈ 10 cm and 10° off; the fine
    /// gates of KinectFusion reject what does not belong); steps under 0.1 mm and 0.005° stop a
    /// level.
    fn default() -> Self {
        let level = |iterations, max_distance, max_angle_deg| IcpLevel {
            iterations,
            gates: IcpGates { max_distance, max_angle_deg },
        };
        IcpOptions {
            levels: vec![level(6, 0.05, 20.0), level(8, 0.15, 30.0), level(10, 0.40, 45.0)],
            min_step_m: 1e-4,
            min_step_deg: 5e-3,
        }
    }
}

/// One pair to align: source and target pyramids (finest first, at least as many levels as the
/// schedule) and the starting `target_from_source`.
#[derive(Clone, Copy, Debug)]
pub struct IcpPair<'a> {
    /// The query's maps, finest first.
    pub source: &'a [GpuPointMap],
    /// The model's maps, finest first.
    pub target: &'a [GpuPointMap],
    /// The starting estimate (source camera → target camera).
    pub initial: DMat4,
}

/// The result of one pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alignment {
    /// The estimate: source camera → target camera.
    pub target_from_source: DMat4,
    /// The sums at the finest level with the final estimate (finest gates).
    pub sums: IcpSums,
    /// Usable source pixels at the finest level.
    pub usable: usize,
    /// Whether every step could be solved (a singular system stops the pair and clears this).
    pub solved: bool,
}

impl Alignment {
    /// Associated pairs over usable source pixels at the finest level (0 without any).
    pub fn inlier_fraction(&self) -> f64 {
        if self.usable == 0 {
            0.0
        } else {
            self.sums.pairs as f64 / self.usable as f64
        }
    }
}

/// Point-to-plane ICP with projective data association on an [`IcpReducer`].
#[derive(Debug)]
pub struct Icp {
    reducer: IcpReducer,
    options: IcpOptions,
}

impl Icp {
    /// An aligner with `options` on `reducer`.
    pub fn new(reducer: IcpReducer, options: IcpOptions) -> Icp {
        Icp { reducer, options }
    }

    /// The reducer (to upload maps).
    pub fn reducer(&self) -> &IcpReducer {
        &self.reducer
    }

    /// The schedule.
    pub fn options(&self) -> &IcpOptions {
        &self.options
    }

    /// Aligns every pair, all pairs' steps of one iteration in one GPU submission. Returns the
    /// alignments and the wall time spent at each level (finest first).
    pub fn align(&self, pairs: &[IcpPair<'_>]) -> Result<(Vec<Alignment>, Vec<Duration>)> {
        let levels = &self.options.levels;
        if levels.is_empty() {
            return Err(Error::invalid("ICP options", "no levels"));
        }
        for (i, p) in pairs.iter().enumerate() {
            if p.source.len() < levels.len() || p.target.len() < levels.len() {
                return Err(Error::invalid(
                    format!("ICP pair {i}"),
                    format!(
                        "pyramids of {} and {} levels for a {}-level schedule",
                        p.source.len(),
                        p.target.len(),
                        levels.len()
                    ),
                ));
            }
        }
        let mut estimate: Vec<DMat4> = pairs.iter().map(|p| p.initial).collect();
        let mut solved = vec![true; pairs.len()];
        let mut times = vec![Duration::ZERO; levels.len()];
        for (li, level) in levels.iter().enumerate().rev() {
            let start = Instant::now();
            let mut active: Vec<usize> = (0..pairs.len()).filter(|&i| solved[i]).collect();
            for _ in 0..level.iterations {
                if active.is_empty() {
                    break;
                }
                let jobs: Vec<IcpJob<'_>> = active
                    .iter()
                    .map(|&i| IcpJob {
                        source: &pairs[i].source[li],
                        target: &pairs[i].target[li],
                        target_from_source: estimate[i],
                        gates: level.gates,
                    })
                    .collect();
                let sums = self.reducer.sums(&jobs)?;
                let mut still = Vec::with_capacity(active.len());
                for (&i, s) in active.iter().zip(&sums) {
                    let Some(xi) = s.solve() else {
                        solved[i] = false;
                        continue;
                    };
                    estimate[i] = step_transform(&xi) * estimate[i];
                    let moved = xi[3].hypot(xi[4]).hypot(xi[5]);
                    let turned = xi[0].hypot(xi[1]).hypot(xi[2]).to_degrees();
                    if moved >= self.options.min_step_m || turned >= self.options.min_step_deg {
                        still.push(i);
                    }
                }
                active = still;
            }
            times[li] += start.elapsed();
        }
        let start = Instant::now();
        let finest = levels[0].gates;
        let jobs: Vec<IcpJob<'_>> = pairs
            .iter()
            .zip(&estimate)
            .map(|(p, &e)| IcpJob {
                source: &p.source[0],
                target: &p.target[0],
                target_from_source: e,
                gates: finest,
            })
            .collect();
        let sums = self.reducer.sums(&jobs)?;
        times[0] += start.elapsed();
        let out = pairs
            .iter()
            .zip(estimate)
            .zip(sums)
            .zip(solved)
            .map(|(((p, e), s), ok)| Alignment {
                target_from_source: e,
                sums: s,
                usable: p.source[0].usable,
                solved: ok,
            })
            .collect();
        Ok((out, times))
    }
}
