//! The generated dataset has what the benchmark measures: frame difficulty on both sides of the
//! filter thresholds of docs/measures.md#filters (§8) (texture-less / well-textured, context range, novel / not novel
//! poses), and frames dominated by a moved object, on which the object-relocalizing simulated
//! method shows up in `Obj.` (docs/measures.md#object-relocalization (§9)) while the others do not.
//!
//! One full-resolution (540×960) small dataset with 24 frames per sequence (seed 5), generated once
//! per test binary (≈ 10 s on lavapipe).

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use relocbench::dataset::{Dataset, Predictions, Split};
use relocbench::eval::{EvalOptions, Evaluation, Selection};
use relocbench::measures::{context_volume, cpu};
use relocbench::synth::{self, simulate, SimKind, SynthConfig, SynthSize};
use relocbench::ColorImage;

fn dataset() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("relocbench-realism-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let config = SynthConfig {
            seed: 5,
            size: SynthSize::Small,
            frames_per_sequence: Some(24),
            ..Default::default()
        };
        synth::generate_on(common::gpu(), &config, &dir, &mut |_, _| {}).unwrap();
        dir
    })
}

fn fraction(v: &[f64], keep: impl Fn(f64) -> bool) -> f64 {
    v.iter().filter(|&&x| keep(x)).count() as f64 / v.len() as f64
}

#[test]
fn difficulty_measures_span_the_filter_thresholds() {
    let ds = Dataset::open(dataset()).unwrap();
    let (mut vol, mut context, mut novelty) = (Vec::new(), Vec::new(), Vec::new());
    for seq in ds.sequences().iter().filter(|s| s.split != Split::Train) {
        let train = ds.reference_of(&seq.name).unwrap();
        let train_poses: Vec<_> = train.frames.iter().map(|f| train.load_pose(f).unwrap()).collect();
        for f in seq.frames.iter().step_by(2) {
            let color = ColorImage::load(f.color.as_ref().unwrap()).unwrap();
            vol.push(cpu::variance_of_laplacian(&color));
            let depth = seq.load_depth(f).unwrap();
            context.push(context_volume(&depth, &seq.intrinsics, 4));
            let pose = seq.load_pose(f).unwrap();
            // The approximate novelty is never below the exact one; both thresholds below are
            // crossed with margin (see BENCHMARKS.md for its error).
            novelty.push(cpu::pose_novelty_approx(
                &depth,
                &seq.intrinsics,
                &pose,
                &train_poses,
                &Default::default(),
            ));
        }
    }
    let n = vol.len();
    assert!(n >= 50, "{n} frames");
    let texture_less = fraction(&vol, |v| v <= 33.0);
    let sharp = fraction(&vol, |v| v > 7.2);
    let in_context = fraction(&context, |c| (0.2..=8.0).contains(&c));
    let not_novel = fraction(&novelty, |e| e <= 150.0);
    let novel = fraction(&novelty, |e| e > 500.0);
    let summary = format!(
        "{n} frames: texture-less {texture_less:.2}, VoL > 7.2 {sharp:.2}, context in [0.2, 8] {in_context:.2}, \
         not novel {not_novel:.2}, novel {novel:.2}"
    );
    println!("{summary}");
    // Both sides of each threshold are populated, and the default filter keeps most frames.
    assert!((0.15..=0.85).contains(&texture_less), "{summary}");
    assert!(sharp >= 0.9, "{summary}");
    assert!(in_context >= 0.7, "{summary}");
    assert!(not_novel >= 0.05 && novel >= 0.05, "{summary}");
    // Low context (close-ups) exists too.
    assert!(fraction(&context, |c| c <= 0.9) >= 0.03, "{summary}");
}

#[test]
fn object_relocalizer_shows_in_obj_and_the_others_do_not() {
    let ds = Dataset::open(dataset()).unwrap();
    let seqs: Vec<_> = ds.sequences().iter().filter(|s| s.split != Split::Train).collect();
    let names: Vec<String> = seqs.iter().map(|s| s.name.clone()).collect();
    let eval = Evaluation::new(&ds, &Selection::Sequences(names), EvalOptions::default()).unwrap();
    assert!(eval.with_objects());
    let preds: Vec<Predictions> = [SimKind::Object, SimKind::Outliers, SimKind::Noisy]
        .iter()
        .map(|&kind| {
            let poses = simulate(&ds, kind, &seqs, 3).unwrap();
            Predictions::from_poses(kind.name(), poses)
        })
        .collect();
    let report = eval.run(&preds, &()).unwrap();
    let obj = |m: usize| {
        let s = &report.methods[m].summary;
        (s.obj.unwrap_or(0.0), s.failed, s.object_relocalized)
    };
    let (object, outliers, noisy) = (obj(0), obj(1), obj(2));
    println!("(Obj., failed, object-relocalized): object {object:?}, outliers {outliers:?}, noisy {noisy:?}");
    // The object method fails on the frames a moved object dominates, and those failures are
    // object re-localizations; the wrong-room-half outliers and plain noise never are.
    assert!(object.1 >= 3 && object.2 >= 3 && object.0 >= 0.5, "object method: {object:?}");
    assert!(outliers.1 >= 3 && outliers.2 == 0, "outliers: {outliers:?}");
    assert_eq!(noisy.2, 0, "noisy: {noisy:?}");
}
