//! Planning a dataset before anything is rendered: every scene with its reference scan and
//! rescans, one job per sequence (with its jittered intrinsics), `metadata.json`'s scene list and
//! `3RScan.json`'s motions. Every random draw here comes from the streams `scene/seqXX` and
//! `intrinsics/<sequence>` of the seed, so a sequence is the same whichever splits are written.

use glam::DMat4;

use crate::camera::Intrinsics;
use crate::dataset::rscan::{RscanDatabase, RscanReference, RscanScan, Transform};
use crate::dataset::{ObjectMotion, SceneInfo, Split};
use crate::error::{Error, Result};
use crate::synth::rng::Rng;
use crate::synth::scene::{self, ScanState, Scene};
use crate::synth::SynthConfig;

/// One sequence to write.
pub(super) struct Job {
    pub(super) scene: usize,
    pub(super) split: Split,
    pub(super) state: ScanState,
    pub(super) intrinsics: Intrinsics,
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
            let state = scene.rescan(&mut rng, &reference, &name, &mut next_id);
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
            jobs.push(Job { scene: s, split, state, intrinsics: k });
        }
        infos.push(info);
        db.references.push(rref);
        scenes.push(scene);
    }
    Ok(Plan { scenes, jobs, infos, db })
}
