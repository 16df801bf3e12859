//! How close the synthetic dataset is to RIO10 in its numbers: the table of REALISM.md.
//!
//! ```text
//! # per-frame motion of the 30 Hz trajectories (no rendering; seconds):
//! cargo run --release --example synth_realism -- trajectories --size full --splits val
//! # the same figures for seeds 1 to 10, with their mean and spread over the seeds (two minutes):
//! cargo run --release --example synth_realism -- trajectories --size full --splits val --seeds 1-10
//! # generate a dataset (optionally every n-th frame of the 30 Hz trajectories):
//! cargo run --release --example synth_realism -- generate OUT --size full --splits train,val --stride 30 --dense-train
//! # a rendering-free stand-in for pose novelty (val vs dense train, room-box depth; seconds):
//! cargo run --release --example synth_realism -- novelty --size full --stride 60
//! # the variance of the Laplacian of a generated dataset's val and test frames:
//! cargo run --release --example synth_realism -- vol OUT
//! # the quantiles of a stats.txt (relocbench stats --data OUT --split val --out stats.txt):
//! cargo run --release --example synth_realism -- stats stats.txt
//! # a contact sheet (reference vs rescan colour, same poses), as the demo writes it:
//! cargo run --release --example synth_realism -- sheet OUT sheet.png
//! ```
//!
//! Each table puts RIO10's public val figures (data/GT_RIO10.txt and data/stats.txt of the RIO10
//! repository, 34,414 frames in 10 sequences; the figures only, not the files) next to the
//! generated ones. Options: `--seed N` (default 1), `--size small|medium|full` (default full),
//! `--splits train,val,test` (default val), `--stride N`, `--frames N`; `generate --dense-train` adds
//! every 30 Hz train pose to `GT_RIO10.txt` (the training poses pose novelty is measured against).

use relocbench::dataset::Split;
use relocbench::stats::read_stats;
use relocbench::synth::{self, SynthConfig, SynthSize};

/// RIO10 val, per frame at 30 Hz: (name, unit, p10, p50, p90).
const REAL_MOTION: [(&str, &str, f64, f64, f64); 4] = [
    ("step between frames", "mm", 2.0, 9.0, 20.0),
    ("rotation between frames", "°", 0.27, 0.84, 1.95),
    ("camera pitch (z up)", "°", -54.0, -31.0, 5.0),
    ("camera height range per sequence", "m", 0.57, 1.25, 1.57),
];
/// RIO10 val frames per sequence p10 / p50 / p90, and in all.
const REAL_LENGTHS: (f64, f64, f64, usize) = (936.0, 2182.0, 7251.0, 34_414);
/// RIO10 val stats.txt columns: (name, p10, p50, p90).
const REAL_STATS: [(&str, f64, f64, f64); 7] = [
    ("NSSD", 0.072, 0.322, 1.000),
    ("NCCOEFF", 0.113, 0.566, 0.833),
    ("SemanticChange", 0.061, 0.197, 0.449),
    ("GeometricChange [mm]", 37.2, 100.5, 291.1),
    ("VoL", 7.1, 20.2, 241.1),
    ("Context [m³]", 0.27, 1.42, 4.74),
    ("PoseNovelty [px]", 113.0, 261.0, 530.0),
];
/// RIO10 val fractions of frames with VoL ≤ 33, context in [0.2, 8], η ≤ 150.
const REAL_FILTERS: [f64; 3] = [0.64, 0.90, 0.20];

/// Linear-interpolated quantile of finite values (NaN when there are none).
fn quantile(v: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let x = q * (v.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    v[i] + (v[(i + 1).min(v.len() - 1)] - v[i]) * f
}

fn q3(v: &[f64]) -> [f64; 3] {
    [quantile(v, 0.1), quantile(v, 0.5), quantile(v, 0.9)]
}

/// A figure with three decimals below 10, one below 100, none above.
fn fmt1(x: f64) -> String {
    if x.abs() >= 100.0 {
        format!("{x:.0}")
    } else if x.abs() >= 10.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.3}")
    }
}

fn fmt3(q: [f64; 3]) -> String {
    format!("{} / {} / {}", fmt1(q[0]), fmt1(q[1]), fmt1(q[2]))
}

fn config(args: &[String]) -> SynthConfig {
    let mut c =
        SynthConfig { seed: 1, size: SynthSize::Full, splits: Some(vec![Split::Val]), ..Default::default() };
    let mut i = 0;
    while i < args.len() {
        let v = args.get(i + 1).cloned().unwrap_or_default();
        match args[i].as_str() {
            "--seed" => c.seed = v.parse().expect("--seed N"),
            "--stride" => c.frame_stride = Some(v.parse().expect("--stride N")),
            "--frames" => c.frames_per_sequence = Some(v.parse().expect("--frames N")),
            "--size" => {
                c.size = match v.as_str() {
                    "small" => SynthSize::Small,
                    "medium" => SynthSize::Medium,
                    "full" => SynthSize::Full,
                    other => panic!("--size {other}: small, medium or full"),
                }
            }
            "--splits" => {
                c.splits = Some(
                    v.split(',')
                        .map(|s| match s {
                            "train" => Split::Train,
                            "val" => Split::Val,
                            "test" => Split::Test,
                            other => panic!("--splits: unknown split {other}"),
                        })
                        .collect(),
                )
            }
            "--dense-train" | "--per-sequence" => {
                i += 1;
                continue;
            }
            other => panic!("unknown option {other}"),
        }
        i += 2;
    }
    c
}

/// The trajectory table's figures of one configuration: p10 / p50 / p90 of step [mm], rotation
/// [°], pitch [°] and height range [m], in `REAL_MOTION`'s order, and the sequence lengths.
fn motion_figures(c: &SynthConfig, per_sequence: bool) -> relocbench::Result<([[f64; 3]; 4], Vec<f64>)> {
    let seqs = synth::trajectories(c)?;
    let (mut step, mut rot, mut pitch, mut range, mut lengths) = (vec![], vec![], vec![], vec![], vec![]);
    for (name, _, poses) in &seqs {
        let (s0, r0, p0) = (step.len(), rot.len(), pitch.len());
        for w in poses.windows(2) {
            step.push((w[1].center() - w[0].center()).length() * 1000.0);
            let rel = w[0].world_from_camera.inverse() * w[1].world_from_camera;
            let r = glam::DQuat::from_mat4(&rel);
            rot.push(r.angle_between(glam::DQuat::IDENTITY).to_degrees());
        }
        for p in poses {
            let fwd = p.world_from_camera.transform_vector3(glam::DVec3::Z);
            pitch.push(fwd.z.clamp(-1.0, 1.0).asin().to_degrees());
        }
        let z: Vec<f64> = poses.iter().map(|p| p.center().z).collect();
        range.push(z.iter().copied().fold(f64::MIN, f64::max) - z.iter().copied().fold(f64::MAX, f64::min));
        lengths.push(poses.len() as f64);
        if per_sequence {
            println!(
                "{name}: {} frames, step {} mm, rotation {} °, pitch {} °, height range {:.3} m",
                poses.len(),
                fmt3(q3(&step[s0..])),
                fmt3(q3(&rot[r0..])),
                fmt3(q3(&pitch[p0..])),
                range.last().unwrap()
            );
        }
    }
    Ok(([q3(&step), q3(&rot), q3(&pitch), q3(&range)], lengths))
}

/// The band for a trajectory figure (REALISM.md): p50 within 25% of RIO10's, p10 and p90 within 40%.
fn motion_band(real: f64, quantile: usize) -> (f64, f64) {
    let w = if quantile == 1 { 0.25 } else { 0.4 };
    let (a, b) = (real * (1.0 - w), real * (1.0 + w));
    (a.min(b), a.max(b))
}

fn trajectories(c: &SynthConfig, per_sequence: bool) -> relocbench::Result<()> {
    let (figures, lengths) = motion_figures(c, per_sequence)?;
    println!(
        "Trajectories at 30 Hz, seed {}, size {:?}, splits {:?}: {} sequences, {} frames (written: every {}-th)\n",
        c.seed,
        c.size,
        c.splits,
        lengths.len(),
        lengths.iter().sum::<f64>(),
        c.stride()
    );
    println!("| | RIO10 val, p10 / p50 / p90 | generated, p10 / p50 / p90 |\n|---|---|---|");
    for ((name, unit, a, b, cc), q) in REAL_MOTION.iter().zip(figures) {
        println!("| {name} [{unit}] | {} | {} |", fmt3([*a, *b, *cc]), fmt3(q));
    }
    let (a, b, cc, total) = REAL_LENGTHS;
    println!(
        "| frames per sequence (in all) | {} ({total}) | {} ({}) |",
        fmt3([a, b, cc]),
        fmt3(q3(&lengths)),
        lengths.iter().sum::<f64>()
    );
    Ok(())
}

/// The trajectory figures of seeds `first..=last`: a row per seed (a figure outside its
/// band marked `*`), then each figure's mean and standard deviation over the seeds and how many
/// seeds put it outside the band. Ten sequences per seed make these quantiles move from seed to
/// seed; the mean says where the generator puts them, the standard deviation how far one
/// dataset strays.
fn trajectory_seeds(c: &SynthConfig, first: u64, last: u64) -> relocbench::Result<()> {
    let mut all = Vec::new();
    println!("| seed | step [mm] | rotation [°] | pitch [°] | height range [m] |\n|---|---|---|---|---|");
    for seed in first..=last {
        let (figures, _) = motion_figures(&SynthConfig { seed, ..c.clone() }, false)?;
        let cells: Vec<String> = REAL_MOTION
            .iter()
            .zip(figures)
            .map(|(real, q)| {
                let reals = [real.2, real.3, real.4];
                (0..3)
                    .map(|i| {
                        let (lo, hi) = motion_band(reals[i], i);
                        let mark = if (lo..=hi).contains(&q[i]) { "" } else { "*" };
                        format!("{}{mark}", fmt1(q[i]))
                    })
                    .collect::<Vec<_>>()
                    .join(" / ")
            })
            .collect();
        println!("| {seed} | {} |", cells.join(" | "));
        all.push(figures);
    }
    let n = all.len() as f64;
    println!("\n| figure | RIO10 | band | mean ± SD over seeds {first}–{last} | seeds outside |\n|---|---|---|---|---|");
    for (k, real) in REAL_MOTION.iter().enumerate() {
        for (i, r) in [real.2, real.3, real.4].into_iter().enumerate() {
            let v: Vec<f64> = all.iter().map(|f| f[k][i]).collect();
            let mean = v.iter().sum::<f64>() / n;
            let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
            let (lo, hi) = motion_band(r, i);
            let out = v.iter().filter(|x| !(lo..=hi).contains(*x)).count();
            println!(
                "| {} p{} [{}] | {r} | {lo:.3}–{hi:.3} | {mean:.3} ± {sd:.3} | {out} |",
                real.0,
                [10, 50, 90][i],
                real.1
            );
        }
    }
    Ok(())
}

fn stats(path: &str) -> relocbench::Result<()> {
    let rows = read_stats(path)?;
    let cols: [Vec<f64>; 7] = [
        rows.iter().map(|r| r.nssd).collect(),
        rows.iter().map(|r| r.nccoeff).collect(),
        rows.iter().map(|r| r.semantic_change).collect(),
        rows.iter().map(|r| r.geometric_change).collect(),
        rows.iter().map(|r| r.vol).collect(),
        rows.iter().map(|r| r.context).collect(),
        rows.iter().map(|r| r.pose_novelty).collect(),
    ];
    println!("{path}: {} frames\n", rows.len());
    println!("| column | RIO10 val p10 / p50 / p90 | generated p10 / p50 / p90 |\n|---|---|---|");
    for ((name, a, b, c), v) in REAL_STATS.iter().zip(&cols) {
        println!("| {name} | {} | {} |", fmt3([*a, *b, *c]), fmt3(q3(v)));
    }
    let n = rows.len().max(1) as f64;
    let frac = |f: &dyn Fn(&relocbench::StatsRow) -> bool| rows.iter().filter(|r| f(r)).count() as f64 / n;
    let got = [
        frac(&|r| r.vol <= 33.0),
        frac(&|r| (0.2..=8.0).contains(&r.context)),
        frac(&|r| r.pose_novelty <= 150.0),
    ];
    println!(
        "| frames with VoL ≤ 33 / context in [0.2, 8] / η ≤ 150 | {:.2} / {:.2} / {:.2} | {:.2} / {:.2} / {:.2} |",
        REAL_FILTERS[0], REAL_FILTERS[1], REAL_FILTERS[2], got[0], got[1], got[2]
    );
    Ok(())
}

/// A rendering-free stand-in for pose novelty, to tune the trajectories in seconds: for every
/// `stride`-th val pose, the minimum over the scene's 30 Hz train poses of the mean displacement
/// (pixels, each point's capped at the diagonal) of an 8×6 grid of pixels whose depth is the
/// distance from the eye to the room's box (walls, floor, ceiling: no furniture, so the points lie
/// further than the real depth and the figures are not the stats.txt column's; compare runs).
fn novelty(c: &SynthConfig) -> relocbench::Result<()> {
    let stride = c.frame_stride.unwrap_or(60);
    let full = SynthConfig { splits: Some(vec![Split::Train, Split::Val]), frame_stride: None, ..c.clone() };
    let seqs = synth::trajectories(&full)?;
    let k = relocbench::Intrinsics::RIO10;
    let diag = k.diagonal();
    let mut eta = Vec::new();
    for (name, split, poses) in &seqs {
        if *split != Split::Val {
            continue;
        }
        let scene = &name[..5];
        let train =
            &seqs.iter().find(|s| s.1 == Split::Train && s.0.starts_with(scene)).expect("a train sequence").2;
        // The room's box: the bounding box of every camera centre of the scene, grown by 0.25 m
        // (the trajectories keep 0.25 m from the walls) up to a 2.7 m ceiling.
        let (mut lo, mut hi) = (glam::DVec3::splat(f64::MAX), glam::DVec3::splat(f64::MIN));
        for p in train.iter().chain(poses) {
            lo = lo.min(p.center());
            hi = hi.max(p.center());
        }
        let (lo, hi) = (
            glam::DVec3::new(lo.x - 0.25, lo.y - 0.25, 0.0),
            glam::DVec3::new(hi.x + 0.25, hi.y + 0.25, 2.7),
        );
        for p in poses.iter().step_by(stride) {
            let mut pts = Vec::new();
            for i in 0..8 {
                for j in 0..6 {
                    let (u, v) =
                        ((j as f64 + 0.5) / 6.0 * k.width as f64, (i as f64 + 0.5) / 8.0 * k.height as f64);
                    let ray = k.back_project(u, v, 1.0);
                    let o = p.center();
                    let d = p.world_from_camera.transform_vector3(ray);
                    let mut t = f64::MAX;
                    for a in 0..3 {
                        if d[a].abs() > 1e-9 {
                            let ta = ((if d[a] > 0.0 { hi[a] } else { lo[a] }) - o[a]) / d[a];
                            t = t.min(ta.max(0.05));
                        }
                    }
                    pts.push(((u, v), p.world_from_camera.transform_point3(ray * t)));
                }
            }
            let best = train
                .iter()
                .map(|q| {
                    let inv = q.world_from_camera.inverse();
                    let mut s = 0.0;
                    for &((u, v), x) in &pts {
                        let xc = inv.transform_point3(x);
                        let (pu, pv) = k.project(xc);
                        let e = ((pu - u).hypot(pv - v)).min(diag);
                        s += if e.is_finite() { e } else { diag };
                    }
                    s / pts.len() as f64
                })
                .fold(f64::INFINITY, f64::min);
            eta.push(best);
        }
    }
    let low = eta.iter().filter(|&&e| e <= 150.0).count() as f64 / eta.len().max(1) as f64;
    println!("pose novelty stand-in (room-box depth), every {stride}-th val frame, {} frames: {} px, η ≤ 150: {low:.2}", eta.len(), fmt3(q3(&eta)));
    Ok(())
}

/// Adds every 30 Hz pose of the train trajectories to `GT_RIO10.txt` (ids `frame-1NNNNN`, which
/// no written frame has), so that `relocbench stats` measures pose novelty against the dense
/// training trajectory, as on RIO10, even when the frames are a subsample (`--stride`).
fn dense_train(c: &SynthConfig, out: &std::path::Path) -> relocbench::Result<()> {
    let gt_path = out.join("GT_RIO10.txt");
    let mut gt = relocbench::dataset::Predictions::read(&gt_path, Default::default())?.poses;
    let train = SynthConfig { splits: Some(vec![Split::Train]), ..c.clone() };
    let mut added = 0;
    for (name, _, poses) in synth::trajectories(&train)? {
        assert!(poses.len() < 900_000, "{name}: {} poses", poses.len());
        for (i, p) in poses.iter().enumerate() {
            gt.insert(format!("{name}/frame-{:06}", 100_000 + i), Some(*p));
            added += 1;
        }
    }
    let list: Vec<(String, Option<relocbench::Pose>)> = gt.into_iter().collect();
    relocbench::dataset::write_predictions(&gt_path, &list)?;
    eprintln!("GT_RIO10.txt: {added} dense train poses added");
    Ok(())
}

fn main() -> relocbench::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("trajectories") | None => {
            let rest = args.get(1..).unwrap_or(&[]);
            match rest.iter().position(|a| a == "--seeds") {
                Some(k) => {
                    let range = rest.get(k + 1).expect("--seeds FIRST-LAST");
                    let (a, b) = range.split_once('-').expect("--seeds FIRST-LAST");
                    let mut others = rest.to_vec();
                    others.drain(k..k + 2);
                    trajectory_seeds(
                        &config(&others),
                        a.parse().expect("--seeds FIRST-LAST"),
                        b.parse().expect("--seeds FIRST-LAST"),
                    )
                }
                None => trajectories(&config(rest), rest.iter().any(|a| a == "--per-sequence")),
            }
        }
        Some("novelty") => novelty(&config(args.get(1..).unwrap_or(&[]))),
        Some("vol") => {
            // Variance of the Laplacian of every non-train colour frame (a quick look at VoL
            // without `relocbench stats`).
            let data = relocbench::dataset::Dataset::open(args.get(1).expect("vol DATA"))?;
            let mut v = Vec::new();
            for seq in data.sequences().iter().filter(|s| s.split != Split::Train) {
                for f in &seq.frames {
                    let c = relocbench::ColorImage::load(f.color.as_ref().expect("colour frames"))?;
                    v.push(relocbench::measures::variance_of_laplacian(&c));
                }
            }
            let low = v.iter().filter(|&&x| x <= 33.0).count() as f64 / v.len().max(1) as f64;
            println!("VoL of {} frames: {}, VoL ≤ 33: {low:.2}", v.len(), fmt3(q3(&v)));
            Ok(())
        }
        Some("stats") => stats(args.get(1).expect("stats FILE")),
        Some("generate") => {
            let out = args.get(1).expect("generate OUT");
            let c = config(&args[2..]);
            let t = std::time::Instant::now();
            let s = synth::generate(&c, out.as_ref(), &mut |d, n| {
                if d % 256 == 0 || d == n {
                    eprintln!("{d}/{n} frames, {:.0} s", t.elapsed().as_secs_f64())
                }
            })?;
            println!("{} sequences, {} frames in {:.0} s", s.sequences, s.frames, t.elapsed().as_secs_f64());
            if args.iter().any(|a| a == "--dense-train") {
                dense_train(&c, out.as_ref())?;
            }
            Ok(())
        }
        Some("sheet") => {
            let data = relocbench::dataset::Dataset::open(args.get(1).expect("sheet DATA OUT.png"))?;
            let preference =
                std::env::var("RELOCBENCH_ADAPTER").ok().and_then(|v| v.parse().ok()).unwrap_or_default();
            let gpu = relocbench::Gpu::new(&relocbench::GpuOptions { preference, ..Default::default() })?;
            synth::write_contact_sheet(&gpu, &data, args.get(2).expect("sheet DATA OUT.png").as_ref())
        }
        Some(other) => {
            panic!("unknown command {other}: trajectories, novelty, generate, vol, stats or sheet")
        }
    }
}
