//! Per-pixel DCRE maps (docs/report.md): [`DcreMapper`] on each backend against the f64 reference
//! (its own formula), and the map's mean over valid pixels against the scalar DCRE of
//! [`DcreScorer`] on the same backend. Analytic cases (identity, a sideways shift of k pixels),
//! random depths with holes and poses at awkward sizes (1×1, widths not a multiple of the
//! workgroup), strict mode, and negative controls.
//!
//! Tolerances: per pixel |f32 backend − f64 reference| ≤ 1e-5 (e(u) ∈ [0, 1]; f32 rounding of the
//! per-frame matrix and of `e(u)`, observed worst on lavapipe ≈ 1e-6, printed); GPU and f32 CPU
//! kernel per pixel ≤ 1e-6 (the same f32 arithmetic; lavapipe observed bit-equal or 1 ulp); the
//! map's mean vs the scalar DCRE ≤ 1e-6.

use relocbench_test_support as common;

use common::{gpu, intrinsics, Rng};
use relocbench::glam::{DMat4, DVec3};
use relocbench::measures::{DcreBackend, DcreMap, DcreMapper, DcreOptions, DcreScorer, DepthSource};
use relocbench::{DepthImage, Image, Intrinsics, Pose};

fn mapper(backend: DcreBackend, strict: bool) -> DcreMapper {
    DcreMapper::new(Some(gpu()), backend, DcreOptions { strict, ..Default::default() }).unwrap()
}

fn scorer(backend: DcreBackend, strict: bool) -> DcreScorer {
    DcreScorer::new(Some(gpu()), backend, DcreOptions { strict, ..Default::default() }).unwrap()
}

/// Largest per-pixel difference; Err when validity differs or a difference exceeds `tol`.
fn compare(a: &DcreMap, b: &DcreMap, tol: f64) -> Result<f64, String> {
    if (a.image.width, a.image.height) != (b.image.width, b.image.height) {
        return Err("sizes differ".into());
    }
    let mut worst: f64 = 0.0;
    for (i, (&x, &y)) in a.image.data.iter().zip(&b.image.data).enumerate() {
        match (x.is_nan(), y.is_nan()) {
            (true, true) => {}
            (false, false) => {
                let d = (x as f64 - y as f64).abs();
                if d > tol {
                    return Err(format!("pixel {i}: {x} vs {y}"));
                }
                worst = worst.max(d);
            }
            _ => return Err(format!("pixel {i}: validity differs ({x} vs {y})")),
        }
    }
    Ok(worst)
}

#[test]
fn identity_is_zero_shift_is_k_over_diagonal_and_holes_are_nan() {
    let k = Intrinsics::new(60.0, 61.0, 31.7, 22.2, 67, 45);
    let z = 2.0f32;
    let mut depth: DepthImage = Image::filled(67, 45, z);
    *depth.get_mut(3, 4) = 0.0;
    *depth.get_mut(66, 44) = 0.0;
    let gt = Pose::new(DMat4::from_translation(DVec3::new(0.2, -0.1, 0.3)));
    // A sideways shift of the predicted camera by `shift` pixels at depth z: û = u − fx·dx/z.
    let shift = 3.0;
    let pred = Pose::new(
        gt.world_from_camera * DMat4::from_translation(DVec3::new(shift * z as f64 / k.fx, 0.0, 0.0)),
    );
    let expected = shift / k.diagonal();
    for backend in [DcreBackend::Reference, DcreBackend::Fast, DcreBackend::Gpu] {
        let m = mapper(backend, false);
        let id = m.map(&depth, &k, &gt, &gt).unwrap();
        assert_eq!(id.image.data.iter().filter(|v| !v.is_nan()).count(), 67 * 45 - 2, "{backend}");
        assert!(id.image.get(3, 4).is_nan() && id.image.get(66, 44).is_nan(), "{backend}: holes not NaN");
        assert!(id.image.data.iter().filter(|v| !v.is_nan()).all(|v| v.abs() <= 1e-6), "{backend}: identity");
        let sh = m.map(&depth, &k, &gt, &pred).unwrap();
        for (i, v) in sh.image.data.iter().enumerate() {
            assert!(
                v.is_nan() || (*v as f64 - expected).abs() <= 1e-5,
                "{backend}: pixel {i} = {v}, expected {expected}"
            );
        }
        // Negative control: twice the shift is not this map.
        assert!((sh.mean().unwrap() - 2.0 * expected).abs() > 1e-3);
    }
}

#[test]
fn random_maps_agree_with_the_f64_reference_and_their_means_with_the_scalar_dcre() {
    let mut rng = Rng::new(14);
    let sizes = [(1, 1), (63, 7), (65, 3), (97, 41), (130, 66)];
    let mut worst_ref: f64 = 0.0;
    let mut worst_gpu_fast: f64 = 0.0;
    let mut worst_mean: f64 = 0.0;
    for strict in [false, true] {
        let (reference, fast, gpu_map) = (
            mapper(DcreBackend::Reference, strict),
            mapper(DcreBackend::Fast, strict),
            mapper(DcreBackend::Gpu, strict),
        );
        for &(w, h) in &sizes {
            for case in 0..4 {
                let k = intrinsics(w, h);
                let depth = rng.depth(w, h, 0.2);
                let gt = rng.pose(3.0, 2.0);
                // Small, medium and large pose errors (the last puts points behind the camera).
                let scale = [0.01, 0.1, 0.5, 2.0][case];
                let pred = Pose::new(gt.world_from_camera * rng.pose(scale, scale).world_from_camera);
                let r = reference.map(&depth, &k, &gt, &pred).unwrap();
                let f = fast.map(&depth, &k, &gt, &pred).unwrap();
                let g = gpu_map.map(&depth, &k, &gt, &pred).unwrap();
                let ctx = format!("{w}×{h} case {case} strict {strict}");
                worst_ref = worst_ref
                    .max(compare(&f, &r, 1e-5).map_err(|e| format!("fast vs ref, {ctx}: {e}")).unwrap());
                worst_ref = worst_ref
                    .max(compare(&g, &r, 1e-5).map_err(|e| format!("gpu vs ref, {ctx}: {e}")).unwrap());
                worst_gpu_fast = worst_gpu_fast
                    .max(compare(&g, &f, 1e-6).map_err(|e| format!("gpu vs fast, {ctx}: {e}")).unwrap());
                for (backend, map) in
                    [(DcreBackend::Reference, &r), (DcreBackend::Fast, &f), (DcreBackend::Gpu, &g)]
                {
                    let s = scorer(backend, strict)
                        .score(DepthSource::Image(&depth), &k, &gt, &[pred])
                        .unwrap()[0];
                    match (map.mean(), s) {
                        (None, None) => {}
                        (Some(a), Some(b)) => {
                            assert!((a - b).abs() <= 1e-6, "{backend} {ctx}: map mean {a} vs DCRE {b}");
                            worst_mean = worst_mean.max((a - b).abs());
                        }
                        other => panic!("{backend} {ctx}: {other:?}"),
                    }
                }
            }
        }
    }
    println!("worst per-pixel vs f64: {worst_ref:e}, GPU vs f32 CPU: {worst_gpu_fast:e}, mean vs DCRE: {worst_mean:e}");
}

#[test]
fn negative_controls_a_wrong_depth_or_pose_is_caught() {
    let mut rng = Rng::new(7);
    let (w, h) = (70, 30);
    let k = intrinsics(w, h);
    let depth = rng.depth(w, h, 0.1);
    let gt = rng.pose(1.0, 1.0);
    let pred = Pose::new(gt.world_from_camera * rng.pose(0.1, 0.1).world_from_camera);
    let reference = mapper(DcreBackend::Reference, false);
    let g = mapper(DcreBackend::Gpu, false);
    let r = reference.map(&depth, &k, &gt, &pred).unwrap();
    // Depth scaled by 1.1: the per-pixel comparison must fail.
    let mut scaled = depth.clone();
    scaled.data.iter_mut().for_each(|z| *z *= 1.1);
    assert!(compare(&g.map(&scaled, &k, &gt, &pred).unwrap(), &r, 1e-5).is_err());
    // A hole moved: validity differs.
    let mut moved = depth.clone();
    let i = moved.data.iter().position(|z| *z == 0.0).unwrap();
    moved.data[i] = 1.0;
    assert!(compare(&g.map(&moved, &k, &gt, &pred).unwrap(), &r, 1e-5).is_err());
    // The prediction and ground truth swapped: a different map (and a different mean).
    let swapped = g.map(&depth, &k, &pred, &gt).unwrap();
    assert!(compare(&swapped, &r, 1e-5).is_err());
    // Size mismatch is an error, not a panic.
    assert!(g.map(&depth, &intrinsics(w + 1, h), &gt, &pred).is_err());
    assert!(DcreMapper::new(None, DcreBackend::Gpu, DcreOptions::default()).is_err());
}
