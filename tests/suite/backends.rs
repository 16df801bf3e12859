//! The evaluation on each DCRE backend: on lavapipe, a tiny generated dataset
//! (`relocbench::synth`, one scene, 3 val frames of 90×160) is evaluated with each backend forced
//! (`Reference`, `Fast`, `Gpu`), from the depth PNGs and from rendered depth, and the per-frame
//! results must agree.
//!
//! Tolerances, per frame (DCRE is a fraction of the diagonal, in [0, 1]):
//! - `Fast` vs `Reference`: 1e-6 — the only difference is f32 vs f64 arithmetic of `e(u)` (sums
//!   in f64 on both); observed ≈ 1e-8.
//! - `Gpu` vs `Reference`: 1e-5 — f32 in the shader and its f32 partial sums, bounded by lavapipe
//!   (the bound of `tests/suite/measures_dcre.rs`).
//! - `Δt`, `Δθ` do not depend on the backend: equal bits.
//!
//! Negative control: a perturbed prediction scores clearly differently (> 1e-3) from the exact one
//! on every backend, and the same comparison between two different methods fails the tolerance.

use relocbench_test_support as common;

use std::path::PathBuf;

use relocbench::dataset::Selection;
use relocbench::dataset::{Dataset, Predictions, Split};
use relocbench::eval::{DepthMode, EvalOptions, Evaluation, Report};
use relocbench::glam::{DMat4, DVec3};
use relocbench::measures::DcreBackend;
use relocbench::synth::{generate_on, SynthConfig};

const BACKENDS: [DcreBackend; 3] = [DcreBackend::Reference, DcreBackend::Fast, DcreBackend::Gpu];

fn dataset(name: &str) -> (PathBuf, Dataset) {
    dataset_of(name, 5, 3)
}

/// A one-scene 90×160 dataset (train and val) of `frames` frames per sequence.
fn dataset_of(name: &str, seed: u64, frames: usize) -> (PathBuf, Dataset) {
    let dir = std::env::temp_dir().join(format!("relocbench-backends-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = SynthConfig {
        seed,
        frames_per_sequence: Some(frames),
        scenes: Some(1),
        image_size: Some((90, 160)),
        splits: Some(vec![Split::Train, Split::Val]),
        ..Default::default()
    };
    generate_on(common::gpu(), &config, &dir, &mut |_, _| {}).unwrap();
    let data = Dataset::open(&dir).unwrap();
    (dir, data)
}

/// Three methods: the ground truth, a small perturbation, a large one (failures: `Obj.` runs).
fn methods(data: &Dataset) -> Vec<Predictions> {
    let seqs: Vec<_> = data.split(Split::Val);
    let gt = data.ground_truth(&seqs).unwrap();
    let with = |name: &str, m: DMat4| {
        Predictions::from_poses(name, gt.poses.iter().map(|(id, p)| (id.clone(), Some(p.transformed(m)))))
    };
    vec![
        with("exact", DMat4::IDENTITY),
        with("near", DMat4::from_translation(DVec3::new(0.04, -0.02, 0.03))),
        with("far", DMat4::from_rotation_y(0.6) * DMat4::from_translation(DVec3::new(0.5, 0.0, 0.2))),
    ]
}

fn run(data: &Dataset, preds: &[Predictions], depth: DepthMode, backend: Option<DcreBackend>) -> Report {
    let options =
        EvalOptions { depth, gpu: Some(common::gpu().clone()), dcre_backend: backend, ..Default::default() };
    let eval = Evaluation::new(data, &Selection::Split(Split::Val), options).unwrap();
    eval.run(preds, &()).unwrap()
}

/// Largest per-frame DCRE difference of method `m` between two reports (every frame scored).
fn worst(a: &Report, b: &Report, m: usize) -> f64 {
    let (ea, eb) = (&a.methods[m].errors, &b.methods[m].errors);
    assert_eq!(ea.len(), eb.len());
    ea.iter()
        .zip(eb)
        .map(|(x, y)| {
            assert_eq!(x.frame, y.frame);
            assert_eq!(x.translation_m.to_bits(), y.translation_m.to_bits(), "{}: Δt", x.frame);
            assert_eq!(x.rotation_deg.to_bits(), y.rotation_deg.to_bits(), "{}: Δθ", x.frame);
            (x.dcre.expect("scored") - y.dcre.expect("scored")).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn backends_agree_per_frame_for_png_and_rendered_depth() {
    let (dir, data) = dataset("agree");
    let preds = methods(&data);
    for depth in [DepthMode::Png, DepthMode::Render] {
        let reports: Vec<Report> = BACKENDS.iter().map(|&b| run(&data, &preds, depth, Some(b))).collect();
        for (r, b) in reports.iter().zip(BACKENDS) {
            assert_eq!(r.dcre_backend, b, "the report says which backend scored");
            assert_eq!(r.depth_source, if depth == DepthMode::Png { "png" } else { "render" });
            for m in &r.methods {
                assert_eq!(m.errors.len(), 3, "{b} {depth:?} {}", m.summary.method);
                assert_eq!(m.problems.missing_depth.count, 0, "{b} {depth:?}: every frame has depth");
            }
            // Negative control: the perturbed predictions score clearly above the exact one.
            for (e, n) in r.methods[0].errors.iter().zip(&r.methods[1].errors) {
                let (e, n) = (e.dcre.unwrap(), n.dcre.unwrap());
                assert!(e < 1e-5 && n > 1e-3, "{b} {depth:?}: exact {e}, perturbed {n}");
            }
        }
        let [reference, fast, gpu] = &reports[..] else { unreachable!() };
        for (m, method) in preds.iter().enumerate() {
            let f = worst(reference, fast, m);
            let g = worst(reference, gpu, m);
            eprintln!(
                "{depth:?} {}: |fast − reference| ≤ {f:.2e}, |gpu − reference| ≤ {g:.2e}",
                method.method
            );
            assert!(f <= 1e-6, "{depth:?} {}: fast vs reference {f}", method.method);
            assert!(g <= 1e-5, "{depth:?} {}: gpu vs reference {g}", method.method);
            // The same failures, hence the same Obj. decisions.
            let objs =
                |r: &Report| r.methods[m].errors.iter().map(|e| e.object_relocalized).collect::<Vec<_>>();
            assert_eq!(objs(reference), objs(gpu), "{depth:?}: Obj. per frame");
            assert_eq!(objs(reference), objs(fast), "{depth:?}: Obj. per frame");
        }
        // The comparison can fail: two different methods differ by far more than the tolerance.
        let cross: f64 = reference.methods[0]
            .errors
            .iter()
            .zip(&gpu.methods[1].errors)
            .map(|(a, b)| (a.dcre.unwrap() - b.dcre.unwrap()).abs())
            .fold(0.0, f64::max);
        assert!(cross > 1e-3, "{depth:?}: exact vs perturbed differ by {cross}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn auto_picks_the_cpu_kernel_on_a_cpu_adapter() {
    let (dir, data) = dataset("auto");
    let preds = methods(&data);
    let auto = run(&data, &preds, DepthMode::Png, None);
    let want = DcreBackend::auto(common::gpu());
    assert_eq!(auto.dcre_backend, want);
    if common::gpu().is_cpu() {
        assert_eq!(want, DcreBackend::Fast);
    }
    let forced = run(&data, &preds, DepthMode::Png, Some(want));
    assert_eq!(auto, forced);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `eval --depth render` reads the depth back in batches (`Renderer::render_read_batch` inside
/// the evaluation: runs of 8 frames, copies encoded after each pass). On a 20-frame sequence
/// (three runs, the last one short) every method's per-frame DCRE on the CPU backends has the
/// same bits as the DCRE of the same frame rendered alone (`Renderer::render_images`) and scored
/// by the same kernel; Δt, Δθ are equal too. Negative control: against the neighbouring frame's
/// single render the values differ (a shift of the batch order would be seen).
#[test]
fn rendered_depth_in_batches_scores_as_single_renders() {
    use relocbench::measures::{DcreOptions, DcreScorer, DepthSource};
    use relocbench::{Renderer, Targets};
    let (dir, data) = dataset_of("batched", 7, 20);
    let preds = methods(&data);
    let seq = data.split(Split::Val)[0];
    let gt = data.ground_truth(&[seq]).unwrap();
    assert_eq!(gt.poses.len(), 20);
    // The depth of each frame rendered alone, one submission each.
    let renderer = Renderer::new(common::gpu(), Default::default());
    let model = renderer.upload(&seq.load_model().unwrap()).unwrap();
    let k = seq.intrinsics;
    let single: Vec<_> = gt
        .poses
        .values()
        .map(|pose| renderer.render_images(&model, pose, &k, Targets::DEPTH).unwrap().depth.unwrap())
        .collect();
    for backend in [DcreBackend::Fast, DcreBackend::Reference] {
        let report = run(&data, &preds, DepthMode::Render, Some(backend));
        let scorer = DcreScorer::new(None, backend, DcreOptions::default()).unwrap();
        let mut shifted_differs = 0;
        for (i, (id, gt_pose)) in gt.poses.iter().enumerate() {
            let poses: Vec<_> = preds.iter().map(|p| p.poses[id].unwrap()).collect();
            let alone = scorer.score(DepthSource::Image(&single[i]), &k, gt_pose, &poses).unwrap();
            let neighbour = single[(i + 1) % single.len()].clone();
            let shifted = scorer.score(DepthSource::Image(&neighbour), &k, gt_pose, &poses).unwrap();
            for (m, method) in report.methods.iter().enumerate() {
                let e = &method.errors[i];
                assert_eq!(&e.frame, id);
                let batched = e.dcre.expect("scored");
                assert_eq!(
                    batched.to_bits(),
                    alone[m].unwrap().to_bits(),
                    "{backend} {id} {}: batched {batched} vs alone {:?}",
                    method.summary.method,
                    alone[m]
                );
                shifted_differs += (shifted[m] != Some(batched)) as usize;
            }
        }
        assert!(
            shifted_differs >= 20 * preds.len() - 2,
            "{backend}: only {shifted_differs} shifted values differ"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
