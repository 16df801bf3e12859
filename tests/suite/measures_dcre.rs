//! DCRE (docs/measures.md#dcre (§4)) through its front door [`DcreScorer`] on each [`DcreBackend`] forced in turn
//! (f64 reference, f32 CPU kernel, GPU shader with both reduction strategies), and the GPU's
//! batched GPU backend of [`DcreScorer`] ([`DcreScorer::frames`]): analytic cases, random depths and poses at awkward sizes, every depth source
//! (image, texture, 16-bit PNG samples), strict mode, one depth against many poses, and negative
//! controls.
//!
//! Tolerance: |backend − f64 reference| ≤ 1e-5 absolute (DCRE is in [0, 1]), per frame. The f32
//! backends' error is f32 rounding of `e(u)` and of the per-item matrix; the GPU's is bounded by
//! lavapipe here (observed worst ≈ 1e-7, printed by the tests).

use relocbench_test_support as common;

use common::{cuboid, gpu, intrinsics, quad, Rng};
use relocbench::glam::{DMat4, DQuat, DVec3, Vec3};
use relocbench::measures::{DcreBackend, DcreItem, DcreOptions, DcreScorer, DepthSource, ReduceStrategy};
use relocbench::{DepthImage, Image, Intrinsics, Pose, RenderOptions, Renderer, Targets};

const TOL: f64 = 1e-5;

/// Ok when every pair agrees within `tol` (both `None` counts as agreement).
fn compare(gpu: &[Option<f64>], cpu: &[Option<f64>], tol: f64) -> Result<f64, String> {
    if gpu.len() != cpu.len() {
        return Err(format!("{} vs {} results", gpu.len(), cpu.len()));
    }
    let mut worst: f64 = 0.0;
    for (i, (g, c)) in gpu.iter().zip(cpu).enumerate() {
        match (g, c) {
            (None, None) => {}
            (Some(g), Some(c)) if (g - c).abs() <= tol => worst = worst.max((g - c).abs()),
            _ => return Err(format!("item {i}: GPU {g:?} vs CPU {c:?}")),
        }
    }
    Ok(worst)
}

fn dcre(strategy: ReduceStrategy, strict: bool) -> DcreScorer {
    DcreScorer::new(Some(gpu()), DcreBackend::Gpu, DcreOptions { strict, strategy }).unwrap()
}

/// The f32 CPU kernel through the front door, built without a GPU.
fn fast(depth: &DepthImage, k: &Intrinsics, gt: &Pose, pred: &Pose, strict: bool) -> Option<f64> {
    let scorer =
        DcreScorer::new(None, DcreBackend::Fast, DcreOptions { strict, ..Default::default() }).unwrap();
    scorer.score(DepthSource::Image(depth), k, gt, &[*pred]).unwrap()[0]
}

/// Every backend forced in turn, the GPU one with both reduction strategies.
fn scorers(strict: bool) -> Vec<(String, DcreScorer)> {
    let mut out = Vec::new();
    for backend in [DcreBackend::Reference, DcreBackend::Fast] {
        let s = DcreScorer::new(Some(gpu()), backend, DcreOptions { strict, ..Default::default() }).unwrap();
        out.push((backend.to_string(), s));
    }
    for strategy in [ReduceStrategy::RowLoop, ReduceStrategy::Tree] {
        let s = DcreScorer::new(Some(gpu()), DcreBackend::Gpu, DcreOptions { strict, strategy }).unwrap();
        out.push((format!("gpu/{strategy:?}"), s));
    }
    out
}

/// Big-endian u16 millimetres (as a 16-bit PNG decodes) and the same depth in metres.
fn mm_be(mm: &[u16], w: u32, h: u32) -> (Vec<u8>, DepthImage) {
    let bytes = mm.iter().flat_map(|v| v.to_be_bytes()).collect();
    (bytes, Image::from_vec(w, h, mm.iter().map(|&v| v as f32 / 1000.0).collect()))
}

fn plane_renderer(z: f32) -> (Renderer, relocbench::GpuModel) {
    let r = Renderer::new(gpu(), RenderOptions::default());
    let plane = quad(
        Vec3::new(-50., -50., z),
        Vec3::new(50., -50., z),
        Vec3::new(50., 50., z),
        Vec3::new(-50., 50., z),
        1,
    );
    let m = r.upload(&plane).unwrap();
    (r, m)
}

#[test]
fn identity_pose_is_zero_and_a_camera_shift_of_k_pixels_is_k_over_the_diagonal() {
    let z = 2.0;
    let (r, model) = plane_renderer(z as f32);
    let k = Intrinsics::new(60.0, 61.0, 31.7, 22.2, 67, 45);
    let gt = Pose::new(DMat4::from_translation(DVec3::new(0.2, -0.1, 0.3)));
    let frame = r.render(&model, &gt, &k, Targets::DEPTH).unwrap();
    let depth = r.read(&frame).unwrap().depth.unwrap();
    for strategy in [ReduceStrategy::RowLoop, ReduceStrategy::Tree] {
        let d = dcre(strategy, false);
        // Shift the predicted camera sideways by k pixels' worth at depth z: û = u − fx·dx/z.
        let shift_px = 3.0;
        let z_cam = z - gt.center().z; // the plane's depth in the camera frame
        let dx = shift_px * z_cam / k.fx;
        let pred = Pose::new(gt.world_from_camera * DMat4::from_translation(DVec3::new(dx, 0.0, 0.0)));
        let items = [
            DcreItem {
                depth: DepthSource::Texture(frame.depth_texture().unwrap()),
                intrinsics: k,
                gt,
                pred: gt,
            },
            DcreItem { depth: DepthSource::Image(&depth), intrinsics: k, gt, pred: gt },
            DcreItem { depth: DepthSource::Texture(frame.depth_texture().unwrap()), intrinsics: k, gt, pred },
            DcreItem { depth: DepthSource::Image(&depth), intrinsics: k, gt, pred },
        ];
        let got = d.frames(&items).unwrap();
        let expected = shift_px / k.diagonal();
        for g in &got[..2] {
            assert!(g.unwrap().abs() <= 1e-7, "{strategy:?}: identity gave {g:?}");
        }
        for g in &got[2..] {
            assert!((g.unwrap() - expected).abs() <= TOL, "{strategy:?}: {g:?} vs {expected}");
        }
        assert!(common::reference_dcre(&depth, &k, &gt, &gt, false).unwrap().abs() <= 1e-12);
        assert!((common::reference_dcre(&depth, &k, &gt, &pred, false).unwrap() - expected).abs() <= TOL);
        assert!((fast(&depth, &k, &gt, &pred, false).unwrap() - expected).abs() <= TOL);
    }
}

#[test]
fn gpu_matches_cpu_on_random_depths_and_poses_at_awkward_sizes() {
    let mut rng = Rng::new(3);
    let sizes = [(1, 1), (37, 23), (64, 48), (65, 3), (3, 65), (257, 2)];
    let depths: Vec<(DepthImage, Intrinsics)> =
        sizes.iter().map(|&(w, h)| (rng.depth(w, h, 0.2), intrinsics(w, h))).collect();
    let mut items = Vec::new();
    for (d, k) in &depths {
        for j in 0..6 {
            let gt = rng.pose(3.0, 2.0);
            // Small, medium and large errors; the last ones send points behind the camera.
            let (rot, trans) =
                [(0.01, 0.01), (0.05, 0.05), (0.2, 0.3), (0.5, 1.0), (2.5, 1.0), (3.1, 3.0)][j];
            let pred = Pose::new(gt.world_from_camera * rng.pose(rot, trans).world_from_camera);
            items.push(DcreItem { depth: DepthSource::Image(d), intrinsics: *k, gt, pred });
        }
    }
    for strict in [false, true] {
        let reference: Vec<Option<f64>> = items
            .iter()
            .map(|it| common::reference_dcre(depth_of(&it.depth), &it.intrinsics, &it.gt, &it.pred, strict))
            .collect();
        let fast: Vec<Option<f64>> = items
            .iter()
            .map(|it| fast(depth_of(&it.depth), &it.intrinsics, &it.gt, &it.pred, strict))
            .collect();
        let worst = compare(&fast, &reference, TOL).unwrap();
        println!("strict={strict}: f32 CPU vs f64 worst {worst:.2e}");
        for strategy in [ReduceStrategy::RowLoop, ReduceStrategy::Tree] {
            let got = dcre(strategy, strict).frames(&items).unwrap();
            let worst = compare(&got, &reference, TOL)
                .unwrap_or_else(|e| panic!("{strategy:?} strict={strict}: {e}"));
            println!("strict={strict} {strategy:?}: GPU vs f64 worst {worst:.2e}");
        }
    }
    // Strict mode changes the large-rotation items (points behind the camera count as 1).
    let loose = dcre(ReduceStrategy::RowLoop, false).frames(&items).unwrap();
    let strict = dcre(ReduceStrategy::RowLoop, true).frames(&items).unwrap();
    assert!(loose.iter().zip(&strict).any(|(a, b)| (a.unwrap() - b.unwrap()).abs() > 0.01));
}

fn depth_of<'a>(s: &DepthSource<'a>) -> &'a DepthImage {
    match s {
        DepthSource::Image(d) => d,
        _ => unreachable!("CPU tests use images"),
    }
}

#[test]
fn points_behind_the_camera_count_as_one_only_in_strict_mode() {
    let k = intrinsics(20, 10);
    let depth = Image::filled(20, 10, 2.0f32);
    let gt = Pose::IDENTITY;
    // The predicted camera turned around (180° about y), at the origin: every point lies behind it.
    let pred = Pose::from_quat_translation(DQuat::from_rotation_y(std::f64::consts::PI), DVec3::ZERO);
    assert_eq!(common::reference_dcre(&depth, &k, &gt, &pred, true), Some(1.0));
    let loose = common::reference_dcre(&depth, &k, &gt, &pred, false).unwrap();
    assert!(loose < 0.5, "behind-camera points project through the centre: {loose}");
    let items = [DcreItem { depth: DepthSource::Image(&depth), intrinsics: k, gt, pred }];
    assert_eq!(dcre(ReduceStrategy::RowLoop, true).frames(&items).unwrap(), vec![Some(1.0)]);
    let g = dcre(ReduceStrategy::RowLoop, false).frames(&items).unwrap()[0].unwrap();
    assert!((g - loose).abs() <= TOL);
}

#[test]
fn one_depth_against_many_poses() {
    let mut rng = Rng::new(5);
    let k = intrinsics(64, 48);
    let depth = rng.depth(64, 48, 0.3);
    let gt = rng.pose(1.0, 1.0);
    let poses: Vec<Pose> = (0..300)
        .map(|i| Pose::new(gt.world_from_camera * rng.pose(0.02 * (i % 20) as f64, 0.5).world_from_camera))
        .collect();
    let reference: Vec<Option<f64>> =
        poses.iter().map(|p| common::reference_dcre(&depth, &k, &gt, p, false)).collect();
    for strategy in [ReduceStrategy::RowLoop, ReduceStrategy::Tree] {
        let got = dcre(strategy, false).score(DepthSource::Image(&depth), &k, &gt, &poses).unwrap();
        compare(&got, &reference, TOL).unwrap_or_else(|e| panic!("{strategy:?}: {e}"));
    }
}

#[test]
fn rendered_scene_texture_image_and_png_agree() {
    let r = Renderer::new(gpu(), RenderOptions::default());
    let mut scene = cuboid(Vec3::new(-2., -2., -2.), Vec3::new(2., 2., 2.), 1, [200, 100, 50, 255]);
    scene.append(&cuboid(Vec3::new(-0.3, 0.2, 0.5), Vec3::new(0.4, 0.9, 1.1), 2, [10, 200, 50, 255]));
    let model = r.upload(&scene).unwrap();
    let k = Intrinsics::RIO10;
    let gt = Pose::look_at(DVec3::new(0.3, -1.2, 0.1), DVec3::new(0.0, 0.5, 0.7), DVec3::Z).unwrap();
    let frame = r.render(&model, &gt, &k, Targets::DEPTH).unwrap();
    let depth = r.read(&frame).unwrap().depth.unwrap();
    let png = depth.quantized_mm();
    let mut rng = Rng::new(9);
    let preds: Vec<Pose> =
        (0..3).map(|_| Pose::new(gt.world_from_camera * rng.pose(0.1, 0.2).world_from_camera)).collect();
    let d = dcre(ReduceStrategy::Auto, false);
    let tex = d.score(DepthSource::Texture(frame.depth_texture().unwrap()), &k, &gt, &preds).unwrap();
    let img = d.score(DepthSource::Image(&depth), &k, &gt, &preds).unwrap();
    let reference: Vec<Option<f64>> =
        preds.iter().map(|p| common::reference_dcre(&depth, &k, &gt, p, false)).collect();
    compare(&tex, &reference, TOL).unwrap();
    compare(&img, &reference, TOL).unwrap();
    // The PNG's mm quantisation moves DCRE only slightly (docs/measures.md#dcre (§4)).
    let from_png: Vec<Option<f64>> = preds.iter().map(|p| fast(&png, &k, &gt, p, false)).collect();
    compare(&from_png, &reference, 1e-3).unwrap();
}

#[test]
fn no_valid_pixel_is_none_and_bad_sizes_are_errors() {
    let k = intrinsics(5, 4);
    let empty = Image::filled(5, 4, 0.0f32);
    assert_eq!(common::reference_dcre(&empty, &k, &Pose::IDENTITY, &Pose::IDENTITY, false), None);
    assert_eq!(fast(&empty, &k, &Pose::IDENTITY, &Pose::IDENTITY, false), None);
    let d = dcre(ReduceStrategy::RowLoop, false);
    let it = |depth| DcreItem { depth, intrinsics: k, gt: Pose::IDENTITY, pred: Pose::IDENTITY };
    assert_eq!(d.frames(&[it(DepthSource::Image(&empty))]).unwrap(), vec![None]);
    assert!(d.frames(&[]).unwrap().is_empty());
    let wrong = Image::filled(4, 5, 1.0f32);
    let err = d.frames(&[it(DepthSource::Image(&empty)), it(DepthSource::Image(&wrong))]).unwrap_err();
    assert!(err.to_string().contains("item 1"), "{err}");
}

/// Negative control: the comparison must fail when the GPU gets a deliberately wrong input.
#[test]
fn negative_control_wrong_inputs_fail_the_comparison() {
    let mut rng = Rng::new(3);
    let k = intrinsics(37, 23);
    let depth = rng.depth(37, 23, 0.1);
    let gt = rng.pose(1.0, 1.0);
    let pred = Pose::new(gt.world_from_camera * rng.pose(0.1, 0.1).world_from_camera);
    let reference = vec![common::reference_dcre(&depth, &k, &gt, &pred, false)];
    let d = dcre(ReduceStrategy::RowLoop, false);
    let ok = d.frames(&[DcreItem { depth: DepthSource::Image(&depth), intrinsics: k, gt, pred }]).unwrap();
    compare(&ok, &reference, TOL).unwrap();
    // The depth shifted by one column.
    let mut shifted = depth.clone();
    shifted.data.rotate_right(1);
    let bad = d.frames(&[DcreItem { depth: DepthSource::Image(&shifted), intrinsics: k, gt, pred }]).unwrap();
    assert!(compare(&bad, &reference, TOL).is_err(), "shifted depth passed: {bad:?} vs {reference:?}");
    // The prediction moved by 1 mm.
    let nudged = Pose::new(DMat4::from_translation(DVec3::new(0.001, 0.0, 0.0)) * pred.world_from_camera);
    let bad =
        d.frames(&[DcreItem { depth: DepthSource::Image(&depth), intrinsics: k, gt, pred: nudged }]).unwrap();
    assert!(compare(&bad, &reference, TOL).is_err(), "nudged pose passed: {bad:?} vs {reference:?}");
}

#[test]
fn auto_picks_the_cpu_kernel_on_lavapipe_and_the_gpu_backend_needs_a_gpu() {
    assert!(gpu().is_cpu(), "the tests run on a CPU adapter");
    assert_eq!(DcreBackend::auto(gpu()), DcreBackend::Fast);
    let err = DcreScorer::new(None, DcreBackend::Gpu, DcreOptions::default()).unwrap_err();
    assert!(err.to_string().contains("gpu backend"), "{err}");
    for b in [DcreBackend::Reference, DcreBackend::Fast, DcreBackend::Gpu] {
        DcreScorer::new(Some(gpu()), b, DcreOptions::default()).unwrap();
    }
    assert_eq!(
        [DcreBackend::Reference, DcreBackend::Fast, DcreBackend::Gpu].map(|b| b.to_string()),
        ["reference", "fast", "gpu"]
    );
    // A CPU backend reads a texture back through its Gpu; built without one it says so.
    let (r, model) = plane_renderer(2.0);
    let k = intrinsics(9, 7);
    let frame = r.render(&model, &Pose::IDENTITY, &k, Targets::DEPTH).unwrap();
    let no_gpu = DcreScorer::new(None, DcreBackend::Fast, DcreOptions::default()).unwrap();
    let tex = DepthSource::Texture(frame.depth_texture().unwrap());
    let err = no_gpu.score(tex, &k, &Pose::IDENTITY, &[Pose::IDENTITY]).unwrap_err();
    assert!(err.to_string().contains("Gpu"), "{err}");
    // Sizes are checked on every backend, PNG samples included.
    for (name, s) in scorers(false) {
        let short = DepthSource::MillimetresBe { bytes: &[0u8; 10], width: 9, height: 7 };
        assert!(s.score(short, &k, &Pose::IDENTITY, &[Pose::IDENTITY]).is_err(), "{name}");
        let wrong = Image::filled(7, 9, 1.0f32);
        assert!(
            s.score(DepthSource::Image(&wrong), &k, &Pose::IDENTITY, &[Pose::IDENTITY]).is_err(),
            "{name}"
        );
        assert!(s
            .score(DepthSource::Image(&Image::filled(9, 7, 1.0f32)), &k, &Pose::IDENTITY, &[])
            .unwrap()
            .is_empty());
    }
}

/// Each backend forced in turn agrees with the f64 reference per frame, on an analytic case (a
/// rendered plane and a sideways shift of 3 pixels: DCRE = 3 / diagonal), on random depths and
/// poses, and from every depth source.
#[test]
fn every_backend_agrees_per_frame_from_every_depth_source() {
    // Analytic: a rendered plane, read as a texture, as an image and as PNG samples.
    let z = 2.0;
    let (r, model) = plane_renderer(z as f32);
    let k = Intrinsics::new(60.0, 61.0, 31.7, 22.2, 67, 45);
    let gt = Pose::new(DMat4::from_translation(DVec3::new(0.2, -0.1, 0.3)));
    let frame = r.render(&model, &gt, &k, Targets::DEPTH).unwrap();
    let depth = r.read(&frame).unwrap().depth.unwrap();
    let shift_px = 3.0;
    let dx = shift_px * (z - gt.center().z) / k.fx;
    let pred = Pose::new(gt.world_from_camera * DMat4::from_translation(DVec3::new(dx, 0.0, 0.0)));
    let expected = [Some(0.0), Some(shift_px / k.diagonal())];
    let mm: Vec<u16> = depth.data.iter().map(|&d| (d as f64 * 1000.0).round() as u16).collect();
    let (bytes, _) = mm_be(&mm, k.width, k.height);
    let sources = [
        ("texture", DepthSource::Texture(frame.depth_texture().unwrap())),
        ("image", DepthSource::Image(&depth)),
        ("png", DepthSource::MillimetresBe { bytes: &bytes, width: k.width, height: k.height }),
    ];
    for (name, s) in scorers(false) {
        for (src_name, src) in sources {
            let got = s.score(src, &k, &gt, &[gt, pred]).unwrap();
            let worst = compare(&got, &expected, TOL).unwrap_or_else(|e| panic!("{name} {src_name}: {e}"));
            println!("analytic {name} {src_name}: worst {worst:.2e}");
        }
    }

    // Random: awkward sizes, holes, small to huge errors (points behind the camera), both modes.
    let mut rng = Rng::new(11);
    for (w, h) in [(1, 1), (37, 23), (65, 3), (3, 65), (257, 2), (96, 64)] {
        let k = intrinsics(w, h);
        let mm: Vec<u16> =
            (0..w * h).map(|_| if rng.next() < 0.2 { 0 } else { rng.range(400.0, 6000.0) as u16 }).collect();
        let (bytes, depth) = mm_be(&mm, w, h);
        let gt = rng.pose(3.0, 2.0);
        let preds: Vec<Pose> = [(0.01, 0.01), (0.05, 0.05), (0.2, 0.3), (0.5, 1.0), (2.5, 1.0), (3.1, 3.0)]
            .iter()
            .map(|&(rot, trans)| Pose::new(gt.world_from_camera * rng.pose(rot, trans).world_from_camera))
            .collect();
        for strict in [false, true] {
            let reference: Vec<Option<f64>> =
                preds.iter().map(|p| common::reference_dcre(&depth, &k, &gt, p, strict)).collect();
            for (name, s) in scorers(strict) {
                for (src_name, src) in [
                    ("image", DepthSource::Image(&depth)),
                    ("png", DepthSource::MillimetresBe { bytes: &bytes, width: w, height: h }),
                ] {
                    let got = s.score(src, &k, &gt, &preds).unwrap();
                    let worst = compare(&got, &reference, TOL)
                        .unwrap_or_else(|e| panic!("{w}×{h} strict={strict} {name} {src_name}: {e}"));
                    println!("{w}×{h} strict={strict} {name} {src_name}: worst {worst:.2e}");
                }
            }
        }
    }
}

/// Negative control of the backend comparison: a one-pixel shift of the PNG samples, or a
/// millimetre on the prediction, makes each backend disagree with the reference beyond the
/// tolerance.
#[test]
fn negative_control_every_backend_fails_on_a_wrong_input() {
    let mut rng = Rng::new(21);
    let (w, h) = (37, 23);
    let k = intrinsics(w, h);
    // Holes and a translation in the error, so that the depth (and its shift) matters.
    let mm: Vec<u16> =
        (0..w * h).map(|_| if rng.next() < 0.1 { 0 } else { rng.range(400.0, 6000.0) as u16 }).collect();
    let (bytes, depth) = mm_be(&mm, w, h);
    let gt = rng.pose(1.0, 1.0);
    let pred = Pose::new(gt.world_from_camera * rng.pose(0.05, 0.3).world_from_camera);
    let reference = vec![common::reference_dcre(&depth, &k, &gt, &pred, false)];
    let mut shifted = bytes.clone();
    shifted.rotate_right(2);
    let nudged = Pose::new(DMat4::from_translation(DVec3::new(0.001, 0.0, 0.0)) * pred.world_from_camera);
    for (name, s) in scorers(false) {
        let src = DepthSource::MillimetresBe { bytes: &bytes, width: w, height: h };
        compare(&s.score(src, &k, &gt, &[pred]).unwrap(), &reference, TOL).unwrap();
        let bad_src = DepthSource::MillimetresBe { bytes: &shifted, width: w, height: h };
        let bad = s.score(bad_src, &k, &gt, &[pred]).unwrap();
        assert!(compare(&bad, &reference, TOL).is_err(), "{name}: shifted depth passed: {bad:?}");
        let bad = s.score(src, &k, &gt, &[nudged]).unwrap();
        assert!(compare(&bad, &reference, TOL).is_err(), "{name}: nudged pose passed: {bad:?}");
    }
}
