//! The synthetic dataset generator on a tiny configuration (1 scene, 4 sequences, 4 frames of
//! 180×320): write → read round trip, exact depth files, moved objects where 3RScan.json says,
//! determinism, and the simulated re-localizers.

use relocbench_test_support as common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use relocbench::dataset::{write_predictions, Dataset, ParseOptions, Predictions, Split};
use relocbench::glam::{DMat4, DVec3, Vec3};
use relocbench::synth::{self, simulate, SimKind, SynthConfig, SynthSize};
use relocbench::{ColorImage, DepthImage, IdImage, Model, Pose, Renderer, Targets};

fn config(seed: u64) -> SynthConfig {
    SynthConfig {
        seed,
        size: SynthSize::Small,
        frames_per_sequence: Some(4),
        scenes: Some(1),
        image_size: Some((180, 320)),
        splits: None,
        frame_stride: None,
    }
}

fn generate(seed: u64, tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relocbench-synth-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut calls = 0;
    let s = synth::generate_on(common::gpu(), &config(seed), &dir, &mut |d, t| {
        calls += 1;
        assert!(d <= t);
    })
    .unwrap();
    assert_eq!((s.scenes, s.sequences, s.frames), (1, 4, 16));
    assert!(s.rigid_motions >= 3, "every rescan moves at least one large object: {s:?}");
    assert!(calls >= 2);
    dir
}

/// The dataset of seed 7, generated once per test binary.
fn dataset() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| generate(7, "a"))
}

fn models() -> &'static BTreeMap<String, Model> {
    static M: OnceLock<BTreeMap<String, Model>> = OnceLock::new();
    M.get_or_init(|| synth::scene_models(&config(7)).unwrap().into_iter().collect())
}

/// `room_model(seed)` is the reference scan's model of the dataset of that seed, built without the
/// rest of the dataset: floor, ceiling, four walls and the furniture, textured and labelled.
#[test]
fn room_model_is_the_reference_scan() {
    let room = synth::room_model(7);
    let reference = &models()["seq01_01"];
    assert_eq!(room.positions, reference.positions);
    assert_eq!(room.triangles, reference.triangles);
    assert_eq!(room.uvs, reference.uvs);
    assert_eq!(room.instance_ids, reference.instance_ids);
    assert!(room.texture.is_some() && room.texture == reference.texture);
    let ids: BTreeSet<u32> = room.instance_ids.as_ref().unwrap().iter().copied().collect();
    let objects = ids.iter().filter(|&&id| id >= 10).count();
    assert!((1..=6).all(|id| ids.contains(&id)), "floor 1, ceiling 2, walls 3–6: {ids:?}");
    assert!(objects >= 12, "{objects} objects: {ids:?}");
    assert_ne!(synth::room_model(8).positions, room.positions, "another seed, another room");
}

#[test]
fn write_read_round_trip() {
    let ds = Dataset::open(dataset()).unwrap();
    assert!(ds.problems().is_empty(), "{:?}", ds.problems());
    assert_eq!(ds.scenes.len(), 1);
    let sc = &ds.scenes[0];
    assert_eq!((sc.train.as_str(), sc.val.as_deref()), ("seq01_01", Some("seq01_02")));
    assert_eq!(sc.test, ["seq01_03", "seq01_04"]);
    assert_eq!(ds.split(Split::Test).len(), 2);
    for seq in ds.sequences() {
        assert_eq!(seq.frames.len(), 4);
        assert_eq!(seq.frames[3].id, format!("{}/frame-000003", seq.name));
        let k = seq.intrinsics;
        assert_eq!((k.width, k.height), (180, 320));
        assert!((k.fx / 252.0 - 1.0).abs() < 0.01 && (k.cy - 164.3).abs() < 1.0, "{k:?}");
        let f = &seq.frames[0];
        assert!(f.color.is_some() && f.pose.is_some() && f.depth.is_some());
        assert_eq!(f.instances.is_some(), seq.split != Split::Test, "instances only for train/val");
        assert!(seq.model_path().is_some() && seq.dir.join("labels.ply").is_file());
    }
    // Validation ground truth: GT_RIO10.txt and pose.txt agree to 1e-6.
    let val = ds.sequence("seq01_02").unwrap();
    let gt_file = ds.ground_truth(&[val]).unwrap().poses; // from GT_RIO10.txt, which wins
    assert_eq!(gt_file.len(), 4);
    for f in &val.frames {
        let a = val.load_pose(f).unwrap().world_from_camera;
        let b = gt_file[&f.id].world_from_camera;
        assert!((a - b).abs().to_cols_array().iter().all(|v| *v < 1e-6), "{}", f.id);
        let c = val.load_pose(f).unwrap().center();
        assert!(c.z > 0.4 && c.z < 2.1, "camera height {c}");
    }
    let gt = ds.ground_truth(&ds.split(Split::Test)).unwrap();
    assert_eq!((gt.poses.len(), gt.missing.len()), (8, 0));
}

#[test]
fn depth_and_instance_files_equal_the_render() {
    let ds = Dataset::open(dataset()).unwrap();
    let gpu = common::gpu();
    let renderer = Renderer::new(gpu, Default::default());
    for name in ["seq01_01", "seq01_03"] {
        let seq = ds.sequence(name).unwrap();
        // The generator's in-memory model and the written mesh.obj (+ labels.ply) both.
        let written = seq.load_model().unwrap();
        for (label, model) in [("generator", &models()[name]), ("mesh.obj", &written)] {
            let up = renderer.upload(model).unwrap();
            for f in &seq.frames[..2] {
                let pose = seq.load_pose(f).unwrap();
                let img = renderer
                    .render_images(
                        &up,
                        &pose,
                        &seq.intrinsics,
                        Targets { color: false, depth: true, ids: true },
                    )
                    .unwrap();
                let want = img.depth.unwrap().quantized_mm();
                let got = seq.load_depth(f).unwrap();
                let off = want.data.iter().zip(&got.data).filter(|(a, b)| (*a - *b).abs() > 0.0011).count();
                let exact = want.data.iter().zip(&got.data).filter(|(a, b)| a == b).count();
                // A closed room but for the reconstruction's small holes (depth 0).
                let holes = got.data.iter().filter(|z| **z == 0.0).count();
                assert!(holes <= got.data.len() / 20, "{}: {holes} pixels without depth", f.id);
                if label == "generator" {
                    assert_eq!(exact, want.data.len(), "{}: depth PNG = render rounded to mm", f.id);
                } else {
                    assert!(off <= want.data.len() / 1000, "{} ({label}): {off} pixels off by > 1 mm", f.id);
                }
                if f.instances.is_some() {
                    let ids = seq.load_instances(f).unwrap();
                    let same = ids.data.iter().zip(&img.ids.unwrap().data).filter(|(a, b)| a == b).count();
                    assert!(
                        same >= ids.data.len() * 999 / 1000,
                        "{} ({label}): ids differ on {} px",
                        f.id,
                        ids.data.len() - same
                    );
                }
            }
        }
        // Negative control: a pose moved 5 cm forward does not reproduce the depth file.
        let f = &seq.frames[0];
        let p0 = seq.load_pose(f).unwrap();
        let pose = Pose::new(p0.world_from_camera * DMat4::from_translation(DVec3::new(0.0, 0.0, 0.05)));
        let up = renderer.upload(&models()[name]).unwrap();
        let img = renderer.render_images(&up, &pose, &seq.intrinsics, Targets::DEPTH).unwrap();
        let want = img.depth.unwrap().quantized_mm();
        let got = seq.load_depth(f).unwrap();
        let exact = want.data.iter().zip(&got.data).filter(|(a, b)| a == b).count();
        assert!(exact < want.data.len() / 2, "shifted pose must not match ({exact} equal)");
    }
}

/// Renders `model` at `pose`, returns (depth, ids).
fn render(
    renderer: &Renderer,
    model: &Model,
    pose: &Pose,
    k: &relocbench::Intrinsics,
) -> (DepthImage, IdImage) {
    let up = renderer.upload(model).unwrap();
    let img = renderer.render_images(&up, pose, k, Targets { color: false, depth: true, ids: true }).unwrap();
    (img.depth.unwrap(), img.ids.unwrap())
}

#[test]
fn moved_objects_sit_where_their_transform_says() {
    let ds = Dataset::open(dataset()).unwrap();
    let renderer = Renderer::new(common::gpu(), Default::default());
    let reference = &models()["seq01_01"];
    let k = relocbench::Intrinsics::RIO10.scaled(1.0 / 3.0);
    let mut checked = 0;
    for name in ["seq01_02", "seq01_03", "seq01_04"] {
        let rescan = &models()[name];
        for m in ds.object_motions(name).unwrap() {
            // Look at the moved object from the best of 8 directions.
            let pts: Vec<Vec3> = rescan
                .positions
                .iter()
                .zip(rescan.instance_ids.as_ref().unwrap())
                .filter(|(_, id)| **id == m.instance)
                .map(|(p, _)| *p)
                .collect();
            assert!(!pts.is_empty(), "moved instance {} is in the {name} model", m.instance);
            let c = (pts.iter().copied().sum::<Vec3>() / pts.len() as f32).as_dvec3();

            let mut best: Option<(usize, Pose, IdImage, DepthImage)> = None;
            for a in 0..8 {
                let az = a as f64 * std::f64::consts::FRAC_PI_4;
                let eye = c + DVec3::new(az.cos() * 1.6, az.sin() * 1.6, 0.6);
                let pose = Pose::look_at(eye, c, DVec3::Z).unwrap();
                let (d, ids) = render(&renderer, rescan, &pose, &k);
                let n = ids.data.iter().filter(|&&i| i == m.instance).count();
                if best.as_ref().is_none_or(|b| n > b.0) {
                    best = Some((n, pose, ids, d));
                }
            }
            let (_, pose, ids, depth) = best.unwrap();
            // The object's interior pixels (all 8 neighbours the same instance): the two
            // reconstructions' noise and misalignment move the silhouettes by a pixel or two, which
            // on a small object is a large share of its pixels, and is not what this test is about.
            let (w, h) = (ids.width as usize, ids.height as usize);
            let interior: Vec<usize> = (0..ids.data.len())
                .filter(|&i| {
                    let (x, y) = (i % w, i / w);
                    x > 0 && y > 0 && x + 1 < w && y + 1 < h && {
                        let mut all = true;
                        for dy in 0..3 {
                            for dx in 0..3 {
                                all &= ids.data[(y + dy - 1) * w + x + dx - 1] == m.instance;
                            }
                        }
                        all
                    }
                })
                .collect();
            let n = interior.len();
            if n < 300 {
                continue;
            }
            // Rendering the reference from P_o = T_o⁻¹·P shows the object at the same pixels and depths.
            let p_o = pose.transformed(m.reference_to_rescan.inverse());
            // Only the object's reference triangles: the rest of the reference scene may occlude it
            // from P_o (the camera relative to the object is the same, the room is not).
            let alone = only_instance(reference, m.instance);
            let score = |p: &Pose| {
                let (d2, ids2) = render(&renderer, &alone, p, &k);
                // Within 2 px: the rescan's residual misalignment (15 mm, 0.7° standard
                // deviations) shifts a whole capture by a pixel or two at this resolution.
                let hits = interior
                    .iter()
                    .filter(|&&i| {
                        let (x, y) = ((i % w) as i64, (i / w) as i64);
                        (-2..=2i64).any(|dy| {
                            (-2..=2i64).any(|dx| {
                                let (u, v) = (x + dx, y + dy);
                                let inside = u >= 0 && v >= 0 && (u as usize) < w && (v as usize) < h;
                                let j = (v.max(0) as usize) * w + u.max(0) as usize;
                                // The two captures' reconstructions differ by their noise (σ ≈ 14–28 mm).
                                inside
                                    && ids2.data[j] == m.instance
                                    && (depth.data[i] - d2.data[j]).abs() < 0.1
                            })
                        })
                    })
                    .count();
                hits as f64 / n as f64
            };
            let s = score(&p_o);
            // Not all: the reconstructions' noise moves surfaces by a few centimetres.
            assert!(s > 0.8, "{name} instance {}: only {s:.3} of its pixels match", m.instance);
            // Negative control: the untransformed pose does not.
            let s0 = score(&pose);
            eprintln!("{name} instance {}: {n} px, P_o {s:.3}, P {s0:.3}", m.instance);
            assert!(s0 < 0.75, "{name} instance {}: identity matched {s0:.3}", m.instance);
            checked += 1;
        }
    }
    assert!(checked >= 3, "checked {checked} moved objects");
}

/// The triangles of `model` with instance `id`.
fn only_instance(model: &Model, id: u32) -> Model {
    let ids = model.instance_ids.as_ref().unwrap();
    let mut m = model.clone();
    m.triangles.retain(|t| ids[t[0] as usize] == id);
    assert!(!m.triangles.is_empty(), "instance {id} has triangles in the reference");
    m
}

fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn deterministic_for_a_seed() {
    let a = files(dataset());
    let b_dir = generate(7, "b");
    let b = files(&b_dir);
    assert_eq!(a.len(), b.len());
    assert!(a.len() > 16 * 4);
    for (path, bytes) in &a {
        assert!(b.get(path) == Some(bytes), "{} differs between two runs of seed 7", path.display());
    }
    let c_dir = generate(8, "c");
    let c = files(&c_dir);
    let pose = PathBuf::from("seq01/seq01_02/frame-000001.pose.txt");
    assert_ne!(a[&pose], c[&pose]);
    assert_ne!(a[&PathBuf::from("3RScan.json")], c[&PathBuf::from("3RScan.json")]);
    std::fs::remove_dir_all(b_dir).ok();
    std::fs::remove_dir_all(c_dir).ok();
}

/// `splits`: only the validation sequence is written, byte-identical to the whole dataset's, and
/// the sequences left out are reported missing like a partial download.
#[test]
fn writing_one_split_gives_the_same_sequence() {
    let dir = std::env::temp_dir().join(format!("relocbench-synth-{}-valonly", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = SynthConfig { splits: Some(vec![Split::Val]), ..config(7) };
    let s = synth::generate_on(common::gpu(), &config, &dir, &mut |_, _| {}).unwrap();
    assert_eq!((s.sequences, s.frames), (1, 4));
    let whole = files(dataset());
    let part = files(&dir);
    let val: Vec<_> = part.keys().filter(|p| p.starts_with("seq01/seq01_02")).collect();
    assert!(val.len() > 4 * 3, "{val:?}");
    for p in &val {
        assert!(whole.get(*p) == Some(&part[*p]), "{} differs from the whole dataset's", p.display());
    }
    assert!(part.keys().all(|p| !p.starts_with("seq01/seq01_01") && !p.starts_with("seq01/seq01_03")));
    assert_eq!(whole[&PathBuf::from("GT_RIO10.txt")], part[&PathBuf::from("GT_RIO10.txt")]);
    let ds = Dataset::open(&dir).unwrap();
    assert_eq!(
        ds.problems().iter().filter(|p| p.message.contains("is missing")).count(),
        3,
        "{:?}",
        ds.problems()
    );
    std::fs::remove_dir_all(dir).ok();
}

/// `frame_stride`: the same 31-frame 30 Hz trajectory written at every 5th frame instead of every
/// 10th holds the coarser sequence's frames byte for byte (colour included: the optics and sensor
/// noise are drawn per 30 Hz frame). So a subsampled dataset measures frames of the full-rate one
/// (REALISM.md's every-20th-frame runs of the full preset).
#[test]
fn a_finer_spacing_holds_the_coarser_frames() {
    let dir = std::env::temp_dir().join(format!("relocbench-synth-{}-stride5", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = SynthConfig {
        frames_per_sequence: Some(7),
        frame_stride: Some(5),
        splits: Some(vec![Split::Val]),
        ..config(7)
    };
    let s = synth::generate_on(common::gpu(), &config, &dir, &mut |_, _| {}).unwrap();
    assert_eq!((s.sequences, s.frames), (1, 7));
    let coarse = files(dataset());
    let fine = files(&dir);
    let seq = Path::new("seq01/seq01_02");
    let file = |i: usize, ext: &str| seq.join(format!("frame-{i:06}.{ext}"));
    for k in 0..4 {
        for ext in ["color.jpg", "rendered.depth.png", "instances.png", "pose.txt"] {
            let (a, b) = (file(k, ext), file(2 * k, ext));
            assert!(
                coarse[&a] == fine[&b],
                "{} differs from {} at the finer spacing",
                a.display(),
                b.display()
            );
        }
    }
    // The odd frames of the finer spacing are other 30 Hz frames.
    assert_ne!(fine[&file(1, "pose.txt")], fine[&file(2, "pose.txt")]);
    assert_ne!(fine[&file(1, "color.jpg")], coarse[&file(1, "color.jpg")]);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn listing_never_decodes_images() {
    // A copy of the generated dataset with every image replaced by garbage.
    let dir = std::env::temp_dir().join(format!("relocbench-synth-{}-corrupt", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for (path, bytes) in files(dataset()) {
        std::fs::create_dir_all(dir.join(&path).parent().unwrap()).unwrap();
        std::fs::write(dir.join(&path), bytes).unwrap();
    }
    for e in std::fs::read_dir(dir.join("seq01/seq01_02")).unwrap() {
        let p = e.unwrap().path();
        let n = p.file_name().unwrap().to_str().unwrap().to_string();
        if n.ends_with(".png") || n.ends_with(".jpg") {
            std::fs::write(&p, b"garbage").unwrap();
        }
    }
    let ds = Dataset::open(&dir).unwrap();
    assert!(ds.problems().is_empty());
    let seq = ds.sequence("seq01_02").unwrap();
    assert_eq!(seq.frames.len(), 4);
    assert!(seq.load_depth(&seq.frames[0]).is_err());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn simulated_relocalizers() {
    let ds = Dataset::open(dataset()).unwrap();
    let seqs = ds.split(Split::Test);
    let gt = ds.ground_truth(&seqs).unwrap();
    let err = |p: &Pose, id: &str| {
        let g = gt.poses[id];
        let dt = (p.center() - g.center()).length();
        let dq = p.quat().dot(g.quat()).abs().min(1.0);
        (dt, 2.0 * dq.acos().to_degrees())
    };
    let acc = simulate(&ds, SimKind::Accurate, &seqs, 1).unwrap();
    assert_eq!(acc.len(), 8);
    assert_eq!(acc, simulate(&ds, SimKind::Accurate, &seqs, 1).unwrap(), "deterministic");
    assert_ne!(acc, simulate(&ds, SimKind::Accurate, &seqs, 2).unwrap());
    for (id, p) in &acc {
        let (dt, dr) = err(p.as_ref().unwrap(), id);
        assert!(dt < 0.08 && dr < 2.5, "{id}: {dt} m {dr}°");
    }
    let out = std::env::temp_dir().join(format!("relocbench-sim-{}.txt", std::process::id()));
    for kind in SimKind::ALL {
        let preds = simulate(&ds, kind, &seqs, 3).unwrap();
        assert_eq!(preds.len(), 8, "{kind:?}");
        write_predictions(&out, &preds).unwrap();
        let back = Predictions::read(&out, ParseOptions::default()).unwrap().poses;
        assert_eq!(back.len(), 8);
        for (id, p) in &preds {
            match p {
                Some(p) if p.is_valid() => {
                    let d = (back[id].unwrap().world_from_camera - p.world_from_camera).abs().to_cols_array();
                    assert!(d.iter().all(|v| *v < 1e-9), "{kind:?} {id}");
                }
                _ => assert!(back[id].is_none_or(|p| !p.is_valid())),
            }
        }
    }
    std::fs::remove_file(&out).ok();
    // Drift grows: the last frame of a sequence is further off than the first on average.
    let drift = simulate(&ds, SimKind::Drift, &seqs, 4).unwrap();
    let first: f64 = drift.iter().step_by(4).map(|(id, p)| err(p.as_ref().unwrap(), id).1).sum();
    let last: f64 = drift.iter().skip(3).step_by(4).map(|(id, p)| err(p.as_ref().unwrap(), id).1).sum();
    assert!(last > first, "drift: {first} → {last}");
    // Object: wherever it deviates from the scene pose, it equals T_o⁻¹·P for a moved object.
    let obj = simulate(&ds, SimKind::Object, &seqs, 5).unwrap();
    for (id, p) in &obj {
        let p = p.unwrap();
        if err(&p, id).0 < 0.1 {
            continue;
        }
        let seq = id.split('/').next().unwrap();
        let ok = ds.object_motions(seq).unwrap().iter().any(|m| {
            let po = gt.poses[id.as_str()].transformed(m.reference_to_rescan.inverse());
            (po.center() - p.center()).length() < 0.08
        });
        assert!(ok, "{id}: object prediction is not T_o⁻¹·P for any moved object");
    }
}

/// Ids rendered at `pose` and at `pose` shifted by a fraction of a pixel: pixels whose id differs
/// while all 8 neighbours in both renders carry one id (away from silhouettes).
fn id_flips(renderer: &Renderer, model: &Model, pose: &Pose, k: &relocbench::Intrinsics) -> usize {
    let (_, a) = render(renderer, model, pose, k);
    let shifted = relocbench::Intrinsics { cx: k.cx + 0.37, cy: k.cy - 0.29, ..*k };
    let (_, b) = render(renderer, model, pose, &shifted);
    let (w, h) = (a.width as i64, a.height as i64);
    let mut flips = 0;
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let i = (y * w + x) as usize;
            if a.data[i] == b.data[i] {
                continue;
            }
            let uniform = |img: &IdImage| {
                (-1..=1)
                    .all(|dy| (-1..=1).all(|dx| img.data[((y + dy) * w + x + dx) as usize] == img.data[i]))
            };
            if uniform(&a) && uniform(&b) {
                flips += 1;
            }
        }
    }
    flips
}

/// No coincident surfaces (docs/synthetic.md): rendering the ids twice with a sub-pixel shift of
/// the principal point flips no id away from silhouettes, on every sequence of `--size small
/// --seed 1` (the first frame and the middle one of each). Negative control: two coincident,
/// differently tessellated squares with distinct ids z-fight and flip ids.
#[test]
fn no_coincident_surfaces() {
    let config =
        SynthConfig { seed: 1, size: SynthSize::Small, image_size: Some((270, 480)), ..Default::default() };
    let models: BTreeMap<String, Model> = synth::scene_models(&config).unwrap().into_iter().collect();
    let renderer = Renderer::new(common::gpu(), Default::default());
    let k = relocbench::Intrinsics::RIO10.scaled(0.5);
    let mut checked = 0;
    for (name, _, poses) in synth::trajectories(&config).unwrap() {
        let model = &models[&name];
        for j in [0, poses.len() / 2] {
            let flips = id_flips(&renderer, model, &poses[j], &k);
            assert_eq!(flips, 0, "{name} 30 Hz frame {j}: {flips} id flips away from silhouettes");
            checked += 1;
        }
    }
    assert!(checked >= 14);
    // Negative control: two coincident squares tessellated differently (2 triangles, id 98; a 5×5
    // grid, id 99), 1.2 m in front of the camera, tilted: their depths tie and the ids flip.
    let (name, _, poses) = &synth::trajectories(&config).unwrap()[0];
    let mut flips = 0;
    for pose in poses.iter().step_by(poses.len() / 4) {
        let mut m = models[name].clone();
        let w = pose.world_from_camera;
        let c = w.transform_point3(DVec3::new(0.0, 0.0, 1.2)).as_vec3();
        let u = w.transform_vector3(DVec3::X).as_vec3() * 0.3;
        let v = w.transform_vector3(DVec3::new(0.0, 1.0, 0.6).normalize()).as_vec3() * 0.3;
        for (id, n) in [(98u32, 1u32), (99, 5)] {
            let base = m.positions.len() as u32;
            for j in 0..=n {
                for i in 0..=n {
                    let (a, b) = (2.0 * i as f32 / n as f32 - 1.0, 2.0 * j as f32 / n as f32 - 1.0);
                    m.positions.push(c + u * a + v * b);
                    let uv = m.uvs.as_ref().unwrap()[0];
                    m.uvs.as_mut().unwrap().push(uv);
                    m.instance_ids.as_mut().unwrap().push(id);
                }
            }
            for j in 0..n {
                for i in 0..n {
                    let a = base + j * (n + 1) + i;
                    m.triangles.push([a, a + 1, a + n + 2]);
                    m.triangles.push([a, a + n + 2, a + n + 1]);
                }
            }
        }
        flips += id_flips(&renderer, &m, pose, &k);
    }
    assert!(flips > 20, "coincident squares must z-fight: {flips} flips");
}

/// 2×2 box-filtered half-size copy, rounded to nearest (the contact sheet's tiles).
fn half(img: &ColorImage) -> ColorImage {
    let (w, h) = (img.width / 2, img.height / 2);
    let mut out = ColorImage::filled(w, h, [0, 0, 0, 255]);
    for y in 0..h {
        for x in 0..w {
            for k in 0..3 {
                let s: u32 = [(0, 0), (1, 0), (0, 1), (1, 1)]
                    .iter()
                    .map(|&(dx, dy)| img.get(2 * x + dx, 2 * y + dy)[k] as u32)
                    .sum();
                out.get_mut(x, y)[k] = ((s + 2) / 4) as u8;
            }
        }
    }
    out
}

/// Mean absolute difference per channel between `tile` and the sheet's pixels at `(x0, y0)`.
fn tile_diff(sheet: &ColorImage, tile: &ColorImage, x0: u32, y0: u32) -> f64 {
    let mut sum = 0u64;
    for y in 0..tile.height {
        for x in 0..tile.width {
            let (a, b) = (sheet.get(x0 + x, y0 + y), tile.get(x, y));
            sum += (0..3).map(|k| (a[k] as i32 - b[k] as i32).unsigned_abs() as u64).sum::<u64>();
        }
    }
    sum as f64 / (3 * tile.width * tile.height) as f64
}

/// The contact sheet (REALISM.md): per val sequence a row of 4 pairs of half-size tiles 6 px apart,
/// the upper one the reference scan's model rendered at a rescan frame's pose, the lower one that
/// frame's own colour file. The lower tiles are the files exactly; the upper ones are the render
/// (within 1 level on average, bounded by the adapter); and
/// the two differ (negative control: the rescan's light and objects changed).
#[test]
fn contact_sheet_pairs_reference_renders_with_rescan_frames() {
    let data = Dataset::open(dataset()).unwrap();
    let out = std::env::temp_dir().join(format!("relocbench-sheet-{}.png", std::process::id()));
    synth::write_contact_sheet(common::gpu(), &data, &out).unwrap();
    let sheet = ColorImage::load(&out).unwrap();
    let _ = std::fs::remove_file(&out);
    let val = data.split(Split::Val);
    assert_eq!(val.len(), 1);
    let seq = val[0];
    let reference = data.reference_of(&seq.name).unwrap();
    let (w, h) = (seq.intrinsics.width / 2, seq.intrinsics.height / 2);
    assert_eq!((sheet.width, sheet.height), (4 * (w + 6) + 6, 2 * h + 3 * 6 + 6));
    let renderer = Renderer::new(common::gpu(), Default::default());
    let model = renderer.upload(&reference.load_model().unwrap()).unwrap();
    let n = seq.frames.len();
    for c in 0..4 {
        let f = &seq.frames[c * (n - 1) / 3];
        let x0 = 6 + c as u32 * (w + 6);
        let frame = half(&ColorImage::load(f.color.as_ref().unwrap()).unwrap());
        assert_eq!(tile_diff(&sheet, &frame, x0, 6 + h + 6), 0.0, "lower tile {c} is the colour file");
        let pose = seq.load_pose(f).unwrap();
        let r = renderer
            .render_images(&model, &pose, &seq.intrinsics, Targets { color: true, depth: false, ids: false })
            .unwrap();
        let rendered = half(&r.color.unwrap());
        assert!(tile_diff(&sheet, &rendered, x0, 6) <= 1.0, "upper tile {c} is the reference render");
        assert!(tile_diff(&sheet, &frame, x0, 6) > 2.0, "reference and rescan tiles {c} differ");
    }
}
