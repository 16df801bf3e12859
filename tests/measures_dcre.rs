//! DCRE (SPEC §4) on the GPU against the f64 CPU reference and the f32 production CPU path:
//! analytic cases, random depths and poses at awkward sizes, both reduction strategies, strict
//! mode, one depth against many poses, and a negative control.
//!
//! Tolerance: |GPU − f64 reference| ≤ 1e-5 and |f32 CPU − f64 reference| ≤ 1e-5 (absolute; DCRE is
//! in [0, 1]).

mod common;

use common::{cuboid, gpu, quad, Rng};
use relocbench::glam::{DMat4, DQuat, DVec3, Vec3};
use relocbench::measures::{cpu, Dcre, DcreItem, DcreOptions, DepthSource, ReduceStrategy};
use relocbench::{DepthImage, Image, Intrinsics, Pose, RenderOptions, Renderer, Targets};

const TOL: f64 = 1e-5;

impl Rng {
    fn vec(&mut self, s: f64) -> DVec3 {
        DVec3::new(self.range(-s, s), self.range(-s, s), self.range(-s, s))
    }
    fn pose(&mut self, rot: f64, trans: f64) -> Pose {
        let axis = self.vec(1.0).try_normalize().unwrap_or(DVec3::X);
        Pose::from_quat_translation(DQuat::from_axis_angle(axis, self.range(-rot, rot)), self.vec(trans))
    }
    fn depth(&mut self, w: u32, h: u32, holes: f64) -> DepthImage {
        let data =
            (0..w * h).map(|_| if self.next() < holes { 0.0 } else { self.range(0.4, 6.0) as f32 }).collect();
        Image::from_vec(w, h, data)
    }
}

fn intrinsics(w: u32, h: u32) -> Intrinsics {
    Intrinsics::new(
        0.9 * w.max(h) as f64 + 1.0,
        0.92 * w.max(h) as f64 + 1.0,
        w as f64 * 0.47,
        h as f64 * 0.53,
        w,
        h,
    )
}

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

fn dcre(strategy: ReduceStrategy, strict: bool) -> Dcre {
    Dcre::new(gpu(), DcreOptions { strict, strategy })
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
        assert!(cpu::dcre(&depth, &k, &gt, &gt, false).unwrap().abs() <= 1e-12);
        assert!((cpu::dcre(&depth, &k, &gt, &pred, false).unwrap() - expected).abs() <= TOL);
        assert!((cpu::dcre_f32(&depth, &k, &gt, &pred, false).unwrap() - expected).abs() <= TOL);
    }
}

#[test]
fn gpu_matches_cpu_on_random_depths_and_poses_at_awkward_sizes() {
    let mut rng = Rng(3);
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
            .map(|it| cpu::dcre(depth_of(&it.depth), &it.intrinsics, &it.gt, &it.pred, strict))
            .collect();
        let fast: Vec<Option<f64>> = items
            .iter()
            .map(|it| cpu::dcre_f32(depth_of(&it.depth), &it.intrinsics, &it.gt, &it.pred, strict))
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
        DepthSource::Texture(_) => unreachable!("CPU tests use images"),
    }
}

#[test]
fn points_behind_the_camera_count_as_one_only_in_strict_mode() {
    let k = intrinsics(20, 10);
    let depth = Image::filled(20, 10, 2.0f32);
    let gt = Pose::IDENTITY;
    // The predicted camera turned around (180° about y), at the origin: every point lies behind it.
    let pred = Pose::from_quat_translation(DQuat::from_rotation_y(std::f64::consts::PI), DVec3::ZERO);
    assert_eq!(cpu::dcre(&depth, &k, &gt, &pred, true), Some(1.0));
    let loose = cpu::dcre(&depth, &k, &gt, &pred, false).unwrap();
    assert!(loose < 0.5, "behind-camera points project through the centre: {loose}");
    let items = [DcreItem { depth: DepthSource::Image(&depth), intrinsics: k, gt, pred }];
    assert_eq!(dcre(ReduceStrategy::RowLoop, true).frames(&items).unwrap(), vec![Some(1.0)]);
    let g = dcre(ReduceStrategy::RowLoop, false).frames(&items).unwrap()[0].unwrap();
    assert!((g - loose).abs() <= TOL);
}

#[test]
fn one_depth_against_many_poses() {
    let mut rng = Rng(5);
    let k = intrinsics(64, 48);
    let depth = rng.depth(64, 48, 0.3);
    let gt = rng.pose(1.0, 1.0);
    let poses: Vec<Pose> = (0..300)
        .map(|i| Pose::new(gt.world_from_camera * rng.pose(0.02 * (i % 20) as f64, 0.5).world_from_camera))
        .collect();
    let reference: Vec<Option<f64>> = poses.iter().map(|p| cpu::dcre(&depth, &k, &gt, p, false)).collect();
    for strategy in [ReduceStrategy::RowLoop, ReduceStrategy::Tree] {
        let got =
            dcre(strategy, false).one_depth_many_poses(DepthSource::Image(&depth), &k, &gt, &poses).unwrap();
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
    let mut rng = Rng(9);
    let preds: Vec<Pose> =
        (0..3).map(|_| Pose::new(gt.world_from_camera * rng.pose(0.1, 0.2).world_from_camera)).collect();
    let d = dcre(ReduceStrategy::Auto, false);
    let tex = d
        .one_depth_many_poses(DepthSource::Texture(frame.depth_texture().unwrap()), &k, &gt, &preds)
        .unwrap();
    let img = d.one_depth_many_poses(DepthSource::Image(&depth), &k, &gt, &preds).unwrap();
    let reference: Vec<Option<f64>> = preds.iter().map(|p| cpu::dcre(&depth, &k, &gt, p, false)).collect();
    compare(&tex, &reference, TOL).unwrap();
    compare(&img, &reference, TOL).unwrap();
    // The PNG's mm quantisation moves DCRE only slightly (SPEC §4).
    let from_png: Vec<Option<f64>> = preds.iter().map(|p| cpu::dcre_f32(&png, &k, &gt, p, false)).collect();
    compare(&from_png, &reference, 1e-3).unwrap();
}

#[test]
fn no_valid_pixel_is_none_and_bad_sizes_are_errors() {
    let k = intrinsics(5, 4);
    let empty = Image::filled(5, 4, 0.0f32);
    assert_eq!(cpu::dcre(&empty, &k, &Pose::IDENTITY, &Pose::IDENTITY, false), None);
    assert_eq!(cpu::dcre_f32(&empty, &k, &Pose::IDENTITY, &Pose::IDENTITY, false), None);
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
    let mut rng = Rng(3);
    let k = intrinsics(37, 23);
    let depth = rng.depth(37, 23, 0.1);
    let gt = rng.pose(1.0, 1.0);
    let pred = Pose::new(gt.world_from_camera * rng.pose(0.1, 0.1).world_from_camera);
    let reference = vec![cpu::dcre(&depth, &k, &gt, &pred, false)];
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
