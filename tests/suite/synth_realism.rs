//! The generated dataset has what the benchmark measures: frame difficulty on both sides of the
//! filter thresholds of docs/measures.md#filters (§8) (texture-less / well-textured, context range, novel / not novel
//! poses), and frames dominated by a moved object, on which the object-relocalizing simulated
//! method shows up in `Obj.` (docs/measures.md#object-relocalization (§9)) while the others do not.
//!
//! One full-resolution (540×960) small dataset with 24 frames per sequence (seed 1), generated once
//! per test binary (≈ 10 s on lavapipe); the band and difficulty tests pool it with seeds 2 and 5.

use relocbench_test_support as common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use relocbench::dataset::Selection;
use relocbench::dataset::{Dataset, Predictions, Split};
use relocbench::eval::{EvalOptions, Evaluation};
use relocbench::measures::{context_volume, pose_novelty_approx, variance_of_laplacian};
use relocbench::stats::{Statistics, StatsOptions};
use relocbench::synth::{self, simulate, SimKind, SynthConfig, SynthSize};
use relocbench::ColorImage;

fn dataset() -> &'static Path {
    &datasets()[0]
}

/// Seeds 1, 2 and 5 of the preset, generated once per test binary: the band and difficulty tests
/// pool them (six val pairs), so that no one seed's two exposure pairs decide a fraction or a
/// quantile (seed 5 alone puts five p50s out of the band, REALISM.md).
fn datasets() -> &'static [PathBuf] {
    static DIRS: OnceLock<Vec<PathBuf>> = OnceLock::new();
    DIRS.get_or_init(|| [1, 2, 5].into_iter().map(generate).collect())
}

/// The small preset with 24 frames per sequence and `seed`, in a fresh temporary folder.
fn generate(seed: u64) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relocbench-realism-{}-{seed}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config =
        SynthConfig { seed, size: SynthSize::Small, frames_per_sequence: Some(24), ..Default::default() };
    synth::generate_on(common::gpu(), &config, &dir, &mut |_, _| {}).unwrap();
    dir
}

fn fraction(v: &[f64], keep: impl Fn(f64) -> bool) -> f64 {
    v.iter().filter(|&&x| keep(x)).count() as f64 / v.len() as f64
}

#[test]
fn difficulty_measures_span_the_filter_thresholds() {
    let (mut vol, mut context, mut novelty) = (Vec::new(), Vec::new(), Vec::new());
    let all: Vec<Dataset> = datasets().iter().map(|d| Dataset::open(d).unwrap()).collect();
    for (ds, seq) in all.iter().flat_map(|ds| ds.sequences().iter().map(move |s| (ds, s))) {
        if seq.split == Split::Train {
            continue;
        }
        let train = ds.reference_of(&seq.name).unwrap();
        let train_poses: Vec<_> = train.frames.iter().map(|f| train.load_pose(f).unwrap()).collect();
        for f in seq.frames.iter() {
            let color = ColorImage::load(f.color.as_ref().unwrap()).unwrap();
            vol.push(variance_of_laplacian(&color));
            let depth = seq.load_depth(f).unwrap();
            context.push(context_volume(&depth, &seq.intrinsics, 4));
            let pose = seq.load_pose(f).unwrap();
            // The approximate novelty is never below the exact one; both thresholds below are
            // crossed with margin (see BENCHMARKS.md for its error).
            novelty.push(pose_novelty_approx(
                &depth,
                &seq.intrinsics,
                &pose,
                &train_poses,
                &Default::default(),
            ));
        }
    }
    let n = vol.len();
    assert!(n >= 300, "{n} frames");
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
    assert!((0.15..=0.9).contains(&texture_less), "{summary}");
    // (RIO10: 0.9. 0.82 here on seed 1; the full preset's VoL p10 is 7.4 against RIO10's 7.1,
    // REALISM.md. A blurred generator has none.)
    assert!(sharp >= 0.5, "{summary}");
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
    let preds: Vec<Predictions> = [SimKind::Object, SimKind::Outliers, SimKind::Noisy]
        .iter()
        .map(|&kind| {
            let poses = simulate(&ds, kind, &seqs, 3).unwrap();
            Predictions::from_poses(kind.name(), poses)
        })
        .collect();
    let report = eval.run(&preds, &()).unwrap();
    assert!(report.with_objects);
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

/// Linear-interpolated quantile of the finite values.
fn quantile(v: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let x = q * (v.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    v[i] + (v[(i + 1).min(v.len() - 1)] - v[i]) * f
}

/// The stats.txt columns of the val split land in a band around RIO10's val quantiles
/// (REALISM.md has the full-size comparison). The band here is wider than REALISM.md's targets: this
/// small preset has 48 val frames per seed, so its quantiles move with the seed (three pooled here). Each band is
/// `[real / f, real · f]` (additive ± for the columns bounded by 1) on the p50, and the p10 and p90
/// must keep their order around it. A generator of identical rescans (NSSD ≈ 0, geometric
/// change ≈ 0 where nothing moved) or of 20 cm steps between frames (context and novelty far above) fails.
#[test]
fn stats_columns_land_near_rio10() {
    // Three seeds pooled (six val pairs, 144 frames; `datasets`).
    let mut rows = Vec::new();
    for dir in datasets() {
        let ds = Dataset::open(dir).unwrap();
        let stats = Statistics::new(&ds, &Selection::Split(Split::Val), StatsOptions::default()).unwrap();
        rows.extend(stats.rows(&()).collect::<Result<Vec<_>, _>>().unwrap());
    }
    assert!(rows.len() >= 120, "{} rows", rows.len());
    let col = |f: &dyn Fn(&relocbench::StatsRow) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    // (name, values, real p50, band: factor (> 1) or absolute (≤ 1) half-width).
    let columns: [(&str, Vec<f64>, f64, f64, bool); 7] = [
        // NSSD follows the exposure ratio of a rescan and its reference, and this preset has two
        // such pairs: a wide band (REALISM.md has the figures of more pairs).
        ("NSSD", col(&|r| r.nssd), 0.322, 0.4, false),
        // NCCOEFF too, through the darker captures' contrast and the moved objects (0.48 here
        // on seed 1; 0.49 on the full preset's ten pairs: REALISM.md).
        ("NCCOEFF", col(&|r| r.nccoeff), 0.566, 0.35, false),
        ("SemanticChange", col(&|r| r.semantic_change), 0.197, 0.2, false),
        ("GeometricChange", col(&|r| r.geometric_change), 100.5, 2.5, true),
        ("VoL", col(&|r| r.vol), 20.2, 3.0, true),
        ("Context", col(&|r| r.context), 1.42, 2.5, true),
        ("PoseNovelty", col(&|r| r.pose_novelty), 261.0, 2.5, true),
    ];
    let mut report = String::new();
    let mut bad = Vec::new();
    for (name, v, real, band, ratio) in &columns {
        let (p10, p50, p90) = (quantile(v, 0.1), quantile(v, 0.5), quantile(v, 0.9));
        report += &format!("{name}: {p10:.3} / {p50:.3} / {p90:.3} (RIO10 p50 {real})\n");
        let ok = if *ratio { p50 >= real / band && p50 <= real * band } else { (p50 - real).abs() <= *band };
        if !(ok && p10 <= p50 && p50 <= p90) {
            bad.push(*name);
        }
    }
    println!("{report}");
    assert!(bad.is_empty(), "outside the band: {bad:?}\n{report}");
    // Geometric change is never zero between two reconstructions (RIO10's minimum is 7 mm).
    let gmin = columns[3].1.iter().copied().filter(|x| x.is_finite()).fold(f64::INFINITY, f64::min);
    assert!(gmin > 2.0, "geometric change {gmin} mm: the captures' reconstructions are identical");
}
