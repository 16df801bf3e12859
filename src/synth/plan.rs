//! Planning a dataset before anything is rendered: every scene with its reference scan and
//! rescans, one job per sequence (with its jittered intrinsics), `metadata.json`'s scene list and
//! `3RScan.json`'s motions. Every random draw here comes from the streams `scene/seqXX` and
//! `intrinsics/<sequence>` of the seed, so a sequence is the same whichever splits are written.

use glam::DMat4;

use crate::camera::Intrinsics;
use crate::dataset::rscan::{RscanDatabase, RscanReference, RscanScan, Transform};
use crate::dataset::{ObjectMotion, SceneInfo, Split};
use crate::error::{Error, Result};
use crate::synth::scene::{self, ScanState, Scene};
use crate::synth::SynthConfig;
use relocbench_rng::Rng;

/// One sequence to write.
pub(super) struct Job {
    pub(super) scene: usize,
    pub(super) split: Split,
    pub(super) state: ScanState,
    pub(super) intrinsics: Intrinsics,
    /// Frames written (every `stride`-th frame of a 30 Hz trajectory of `frames30` frames).
    pub(super) frames: usize,
    /// Length of the sequence's 30 Hz trajectory.
    pub(super) frames30: usize,
}

/// The planned dataset.
pub(super) struct Plan {
    /// The scenes, `seq01…`.
    pub(super) scenes: Vec<Scene>,
    /// Every sequence of every scene, reference scan first.
    pub(super) jobs: Vec<Job>,
    /// The scene list of `metadata.json`.
    pub(super) infos: Vec<SceneInfo>,
    /// The rescans' changes, as `3RScan.json` states them.
    pub(super) db: RscanDatabase,
    /// Written frames are every `stride`-th frame of the 30 Hz trajectories.
    pub(super) stride: usize,
}

/// Median length of a full-size sequence, 30 Hz frames, and the log-normal spread of the lengths
/// (RIO10 val: 936 / 2,182 / 7,251 frames at p10 / p50 / p90, 34,414 in all).
pub(crate) const LENGTH_MEDIAN: f64 = 2430.0;
pub(crate) const LENGTH_SIGMA: f64 = 0.9;

/// The standard normal quantile `Φ⁻¹(p)`, `0 < p < 1` (Acklam's rational approximation, relative
/// error < 1.2·10⁻⁹).
pub(crate) fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// Plans the dataset: scenes, their scan states and the sequences to write.
pub(super) fn plan(config: &SynthConfig) -> Result<Plan> {
    let mut tests = config.size.tests_per_scene();
    if let Some(n) = config.scenes {
        if n == 0 {
            return Err(Error::invalid("SynthConfig::scenes", "0 scenes"));
        }
        tests.resize(n, *tests.last().expect("presets have scenes"));
    }
    let base_k = match config.image_size {
        Some((w, h)) => Intrinsics { width: w, height: h, ..Intrinsics::RIO10.scaled(w as f64 / 540.0) },
        None => Intrinsics::RIO10,
    };
    let stride = config.frame_stride.unwrap_or(config.size.stride());
    if stride == 0 {
        return Err(Error::invalid("SynthConfig::frame_stride", "stride 0"));
    }
    let fixed = config.frames_per_sequence.or(config.size.frames_per_sequence());
    // Full size: the val sequences take the length quantiles (p = (i + 0.5) / n, in a seeded
    // order of the scenes), so the val split's total is stable; the others draw theirs.
    let mut order: Vec<usize> = (0..tests.len()).collect();
    let mut orng = Rng::stream(config.seed, "lengths");
    for i in (1..order.len()).rev() {
        order.swap(i, orng.below(i + 1));
    }
    let length = |name: &str, split: Split, scene: usize| -> (usize, usize) {
        if let Some(n) = fixed {
            return (n, (n - 1) * stride + 1);
        }
        let z = if split == Split::Val {
            normal_quantile((order[scene] as f64 + 0.5) / order.len() as f64)
        } else {
            Rng::stream(config.seed, &format!("length/{name}")).normal().clamp(-2.0, 2.0)
        };
        let n30 = (LENGTH_MEDIAN * (LENGTH_SIGMA * z).exp()).round() as usize;
        (n30.div_ceil(stride).max(2), n30.max(2))
    };
    // The rescans' exposure relative to their reference (`exposure_log_ratio`'s quantile u): the
    // r-th rescans of the scenes, in a seeded order, split [0, 1] into intervals as long as their
    // share of the 30 Hz frames, and each takes its interval's midpoint. So the frames (not only
    // the few pairs) of a split spread over the law, whichever sequence is long.
    // The rescans with `u` below `scene::SAME_LIGHT` are captured in nearly the reference's light.
    let exposure = |scene: usize, r: usize| -> (f64, bool) {
        let name = |s: usize| format!("seq{:02}_{:02}", s + 1, r + 2);
        let split = if r == 0 { Split::Val } else { Split::Test };
        let mut erng = Rng::stream(config.seed, &format!("exposure/{r}"));
        let mut order: Vec<usize> = (0..tests.len()).filter(|&s| r == 0 || tests[s] >= r).collect();
        for i in (1..order.len()).rev() {
            order.swap(i, erng.below(i + 1));
        }
        let brighter: Vec<bool> = (0..tests.len()).map(|_| erng.chance(0.3)).collect();
        let weight: Vec<f64> = order.iter().map(|&s| length(&name(s), split, s).1 as f64).collect();
        let total: f64 = weight.iter().sum();
        let at = order.iter().position(|&s| s == scene).expect("the scene has this rescan");
        let u = (weight[..at].iter().sum::<f64>() + 0.5 * weight[at]) / total;
        (scene::exposure_log_ratio(u, brighter[scene]), u < scene::SAME_LIGHT)
    };
    let (lo, hi) = config.size.objects();
    let mut scenes: Vec<Scene> = Vec::new();
    let mut jobs: Vec<Job> = Vec::new();
    let mut infos: Vec<SceneInfo> = Vec::new();
    let mut db = RscanDatabase::default();
    for (s, &n_tests) in tests.iter().enumerate() {
        let sname = format!("seq{:02}", s + 1);
        let mut rng = Rng::stream(config.seed, &format!("scene/{sname}"));
        let n_obj = lo + rng.below(hi - lo + 1);
        let (mut scene, reference) = Scene::generate(&mut rng, n_obj, &format!("{sname}_01"));
        let mut next_id = scene.objects.iter().map(|o| o.id).max().unwrap_or(scene::FIRST_OBJECT_ID) + 1;
        let mut info =
            SceneInfo { name: sname.clone(), train: reference.name.clone(), val: None, test: Vec::new() };
        let mut rref = RscanReference { id: reference.name.clone(), kind: "train".into(), scans: Vec::new() };
        let mut states = vec![(Split::Train, reference.clone())];
        for r in 0..1 + n_tests {
            let name = format!("{sname}_{:02}", r + 2);
            let (log_exposure, same_light) = exposure(s, r);
            let state = scene.rescan(&mut rng, &reference, &name, &mut next_id, log_exposure, same_light);
            if r == 0 {
                info.val = Some(name.clone());
            } else {
                info.test.push(name.clone());
            }
            rref.scans.push(RscanScan {
                id: name.clone(),
                transform: Transform { matrix: DMat4::IDENTITY, millimetres: false },
                rigid: state
                    .moved
                    .iter()
                    .map(|&(instance, t)| ObjectMotion { instance, reference_to_rescan: t })
                    .collect(),
                removed: state.removed.clone(),
                nonrigid: state.nonrigid.clone(),
            });
            states.push((if r == 0 { Split::Val } else { Split::Test }, state));
        }
        for (split, state) in states {
            let mut krng = Rng::stream(config.seed, &format!("intrinsics/{}", state.name));
            let k = Intrinsics {
                fx: base_k.fx * (1.0 + krng.range(-0.006, 0.006)),
                fy: base_k.fy * (1.0 + krng.range(-0.006, 0.006)),
                cx: base_k.cx + krng.range(-2.0, 2.0) * base_k.width as f64 / 540.0,
                cy: base_k.cy + krng.range(-2.0, 2.0) * base_k.width as f64 / 540.0,
                ..base_k
            };
            // Round to 0.01 px like a calibration file.
            let r2 = |v: f64| (v * 100.0).round() / 100.0;
            let k = Intrinsics { fx: r2(k.fx), fy: r2(k.fy), cx: r2(k.cx), cy: r2(k.cy), ..k };
            let (frames, frames30) = length(&state.name, split, s);
            let frames30 = frames30.max((frames - 1) * stride + 1);
            jobs.push(Job { scene: s, split, state, intrinsics: k, frames, frames30 });
        }
        infos.push(info);
        db.references.push(rref);
        scenes.push(scene);
    }
    Ok(Plan { scenes, jobs, infos, db, stride })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The val rescans take the exposure law at the midpoints of their frame shares: sorted by
    /// quantile, sequence i sits at (frames before it + half its own) / all frames, relative to its
    /// own reference capture (a negative control: two independent captures per pair would not land
    /// on these quantiles).
    #[test]
    fn val_exposure_pairs_span_the_law_by_frames() {
        let n = 5;
        let config = SynthConfig {
            seed: 3,
            size: crate::synth::SynthSize::Full,
            scenes: Some(n),
            ..Default::default()
        };
        let plan = plan(&config).unwrap();
        // (quantile recovered from the gain ratio, the sequence's 30 Hz frames)
        let mut got: Vec<(f64, f64)> = plan
            .jobs
            .iter()
            .filter(|j| j.split == Split::Val)
            .map(|j| {
                let reference =
                    plan.jobs.iter().find(|r| r.scene == j.scene && r.split == Split::Train).unwrap();
                let l = (j.state.lighting.gain as f64 / reference.state.lighting.gain as f64).ln();
                let m = if l > 0.0 { l / 1.35 } else { -l };
                let (mut lo, mut hi) = (0.0, 1.0);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if -scene::exposure_log_ratio(mid, false) < m {
                        lo = mid
                    } else {
                        hi = mid
                    }
                }
                (lo, j.frames30 as f64)
            })
            .collect();
        got.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert_eq!(got.len(), n);
        let total: f64 = got.iter().map(|g| g.1).sum();
        assert!(got.iter().any(|g| (g.1 - got[0].1).abs() > 100.0), "lengths differ: {got:?}");
        let mut before = 0.0;
        for (i, &(u, w)) in got.iter().enumerate() {
            let want = (before + 0.5 * w) / total;
            assert!((u - want).abs() < 2e-5, "sequence {i}: quantile {u}, want {want} ({got:?})");
            before += w;
        }
    }
}
