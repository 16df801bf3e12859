//! Point-to-plane ICP (docs/icp.md): normals and the depth pyramid against analytic surfaces, the
//! GPU normal equations against their f64 reference, and the coarse-to-fine alignment from random
//! starts on an unchanged scan, each with a negative control.

use relocbench_test_support as common;

use common::{gpu, Rng};
use relocbench::glam::{DMat4, DQuat, DVec3};
use relocbench::icp::{
    depth_pyramid, downsample_depth, icp_sums_reference, GpuPointMap, Icp, IcpGates, IcpJob, IcpOptions,
    IcpPair, IcpReducer, IcpSums, PointMap,
};
use relocbench::synth::{room_model, trajectories, SynthConfig};
use relocbench::{DepthImage, Image, Intrinsics, Pose, Renderer, Targets};

/// The ICP tests' resolution: RIO10's portrait camera at a quarter (135×240).
fn small_k() -> Intrinsics {
    let mut k = Intrinsics::RIO10.scaled(0.25);
    k.width = 135;
    k.height = 240;
    k
}

/// The depth of the plane `{X : n·X = d}` (camera frame) seen by `k`, 0 where it is behind.
fn plane_depth(k: &Intrinsics, n: DVec3, d: f64) -> DepthImage {
    let mut img = Image::filled(k.width, k.height, 0.0f32);
    for r in 0..k.height {
        for c in 0..k.width {
            let ray = DVec3::new((c as f64 - k.cx) / k.fx, (r as f64 - k.cy) / k.fy, 1.0);
            let z = d / n.dot(ray);
            if z > 0.0 {
                *img.get_mut(c, r) = z as f32;
            }
        }
    }
    img
}

/// Every usable normal of a tilted plane's map is the plane's normal facing the camera (to f32
/// rounding of the depths: 2e-3 rad), every interior pixel is usable, and the points lie on the
/// plane; negative control: another plane's normal is far from them.
#[test]
fn normals_of_a_plane_are_its_normal() {
    let k = small_k();
    let n = DVec3::new(0.3, -0.2, -1.0).normalize();
    let map = PointMap::from_depth(&plane_depth(&k, n, -2.0), &k, 0.1).unwrap();
    assert_eq!(map.usable(), ((k.width - 2) * (k.height - 2)) as usize);
    let other = DVec3::new(-0.3, -0.2, -1.0).normalize();
    let mut worst = 0.0f64;
    let mut closest_other = f64::INFINITY;
    for r in 0..k.height {
        for c in 0..k.width {
            if let Some((p, m)) = map.get(c, r) {
                worst = worst.max(m.angle_between(n));
                closest_other = closest_other.min(m.angle_between(other));
                assert!((n.dot(p) + 2.0).abs() < 1e-5, "point off the plane at ({c}, {r})");
            }
        }
    }
    assert!(worst < 2e-3, "normal off by {worst} rad");
    assert!(closest_other > 0.3, "negative control: another plane's normal within {closest_other} rad");
}

/// A depth step (occluding edge) makes the pixels beside it unusable, not normals across it.
#[test]
fn normals_are_not_taken_across_an_occluding_edge() {
    let k = small_k();
    let mut depth = plane_depth(&k, DVec3::new(0.0, 0.0, -1.0), -3.0);
    for r in 0..k.height {
        for c in 0..k.width / 2 {
            *depth.get_mut(c, r) = 1.5;
        }
    }
    let map = PointMap::from_depth(&depth, &k, 0.1).unwrap();
    let mid = k.width / 2;
    assert!(map.get(mid - 1, 100).is_none() && map.get(mid, 100).is_none());
    let (_, m) = map.get(mid - 2, 100).unwrap();
    assert!(m.angle_between(DVec3::new(0.0, 0.0, -1.0)) < 1e-6);
    // Negative control: a gate wider than the step takes the normal across it.
    let wide = PointMap::from_depth(&depth, &k, 2.0).unwrap();
    let (_, m) = wide.get(mid, 100).unwrap();
    assert!(m.angle_between(DVec3::new(0.0, 0.0, -1.0)) > 0.1);
}

/// Halving a fronto-parallel plane keeps its depth exactly, and the halved intrinsics put each
/// block's mean point where the block's four points average (to 1e-6 m: the plane is flat in z);
/// negative control: the naive `cx / 2` misplaces it by centimetres.
#[test]
fn halving_keeps_the_geometry() {
    let k = small_k();
    let depth = plane_depth(&k, DVec3::new(0.0, 0.0, -1.0), -2.5);
    let (half, hk) = downsample_depth(&depth, &k, 0.05).unwrap();
    assert_eq!((half.width, half.height), (67, 120));
    let naive = Intrinsics { cx: k.cx / 2.0, cy: k.cy / 2.0, ..hk };
    let mut worst = 0.0f64;
    let mut naive_best = f64::INFINITY;
    for r in 0..hk.height {
        for c in 0..hk.width {
            let z = *half.get(c, r) as f64;
            assert!((z - 2.5).abs() < 1e-6);
            let mean = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .iter()
                .map(|&(dc, dr)| k.back_project((2 * c + dc) as f64, (2 * r + dr) as f64, 2.5))
                .sum::<DVec3>()
                / 4.0;
            worst = worst.max((hk.back_project(c as f64, r as f64, z) - mean).length());
            naive_best = naive_best.min((naive.back_project(c as f64, r as f64, z) - mean).length());
        }
    }
    assert!(worst < 1e-6, "halved point off by {worst} m");
    assert!(naive_best > 1e-3, "negative control: naive intrinsics within {naive_best} m");
    let pyramid = depth_pyramid(&depth, &k, 3, 0.05).unwrap();
    assert_eq!(
        pyramid.iter().map(|(d, _)| (d.width, d.height)).collect::<Vec<_>>(),
        [(135, 240), (67, 120), (33, 60)]
    );
}

/// A block across an occluding edge takes its near surface, not a depth between the two;
/// negative control: a gate wider than the step mixes them.
#[test]
fn halving_keeps_the_near_side_of_an_edge() {
    let k = Intrinsics::new(10.0, 10.0, 1.5, 0.5, 4, 2);
    let depth = Image::from_vec(4, 2, vec![1.0f32, 3.0, 3.0, 0.0, 1.0, 3.0, 0.0, 0.0]);
    let (half, _) = downsample_depth(&depth, &k, 0.05).unwrap();
    assert_eq!(half.data, [1.0, 3.0]);
    let (mixed, _) = downsample_depth(&depth, &k, 5.0).unwrap();
    assert!((mixed.data[0] - 2.0).abs() < 1e-6);
}

/// The small room and a pose of its reference sequence.
fn room() -> (relocbench::Model, Vec<Pose>) {
    let seed = 7;
    let config = SynthConfig { seed, scenes: Some(1), ..Default::default() };
    let poses = trajectories(&config).unwrap().into_iter().find(|(name, ..)| name == "seq01_01").unwrap().2;
    (room_model(seed), poses)
}

/// A random rigid motion: rotation by up to `deg` degrees about a uniform axis, translation of up
/// to `m` metres in a uniform direction.
fn perturbation(rng: &mut Rng, deg: f64, m: f64) -> DMat4 {
    let unit = |rng: &mut Rng| loop {
        let v = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        if v.length() > 0.1 && v.length() <= 1.0 {
            return v.normalize();
        }
    };
    let rot = DQuat::from_axis_angle(unit(rng), rng.range(0.0, deg).to_radians());
    DMat4::from_rotation_translation(rot, unit(rng) * rng.range(0.0, m))
}

fn render_depths(
    renderer: &Renderer,
    model: &relocbench::GpuModel,
    poses: &[Pose],
    k: &Intrinsics,
) -> Vec<DepthImage> {
    let frames = renderer.render_batch(model, poses, k, Targets::DEPTH).unwrap();
    renderer.read_batch(&frames).unwrap().into_iter().map(|f| f.depth.unwrap()).collect()
}

fn pyramid_maps(reducer: &IcpReducer, depth: &DepthImage, k: &Intrinsics, levels: usize) -> Vec<GpuPointMap> {
    depth_pyramid(depth, k, levels, 0.05)
        .unwrap()
        .iter()
        .map(|(d, kk)| reducer.upload(&PointMap::from_depth(d, kk, 0.05).unwrap()))
        .collect()
}

/// Largest deviation of `gpu` from `reference` as a fraction of each group's scale (JᵀJ: its
/// largest diagonal; Jᵀr: √(diag·Σr²); Σr²; pairs).
fn deviation(gpu: &IcpSums, reference: &IcpSums) -> f64 {
    let diag = reference.jtj_matrix().iter().enumerate().map(|(i, row)| row[i]).fold(0.0, f64::max);
    let jtr_scale = (diag * reference.residual_sq).sqrt();
    let jtj = gpu.jtj.iter().zip(&reference.jtj).map(|(a, b)| (a - b).abs() / diag).fold(0.0, f64::max);
    let jtr = gpu.jtr.iter().zip(&reference.jtr).map(|(a, b)| (a - b).abs() / jtr_scale).fold(0.0, f64::max);
    let sq = (gpu.residual_sq - reference.residual_sq).abs() / reference.residual_sq;
    let pairs = (gpu.pairs as f64 - reference.pairs as f64).abs() / reference.pairs as f64;
    jtj.max(jtr).max(sq).max(pairs)
}

/// The GPU sums equal the f64 reference on rendered maps of the room, for 12 random relative
/// poses (up to 10° and 10 cm) and two gate settings, within 2e-4 of each group's scale (f32
/// partial sums of ≤ 130 terms, f32 projection: a pixel at a rounding boundary may associate
/// differently); negative control: the reference 2 mm away deviates by more than 100 times that.
#[test]
fn gpu_sums_equal_the_f64_reference() {
    let gpu = gpu();
    let (model, poses) = room();
    let renderer = Renderer::new(gpu, Default::default());
    let scene = renderer.upload(&model).unwrap();
    let k = small_k();
    let reducer = IcpReducer::new(gpu);
    let mut rng = Rng::new(11);
    let truth = poses[20];
    let starts: Vec<DMat4> = (0..12).map(|_| perturbation(&mut rng, 10.0, 0.1)).collect();
    let targets: Vec<Pose> = starts.iter().map(|s| Pose::new(truth.world_from_camera * *s)).collect();
    let mut all = vec![truth];
    all.extend(&targets);
    let depths = render_depths(&renderer, &scene, &all, &k);
    let source = PointMap::from_depth(&depths[0], &k, 0.05).unwrap();
    let source_gpu = reducer.upload(&source);
    let mut worst: f64 = 0.0;
    for (i, (target_pose, depth)) in targets.iter().zip(&depths[1..]).enumerate() {
        let target = PointMap::from_depth(depth, &k, 0.05).unwrap();
        let target_gpu = reducer.upload(&target);
        let t = target_pose.world_from_camera.inverse() * truth.world_from_camera;
        let t = if i % 2 == 0 { t } else { DMat4::IDENTITY };
        for gates in [
            IcpGates { max_distance: 0.05, max_angle_deg: 20.0 },
            IcpGates { max_distance: 0.4, max_angle_deg: 45.0 },
        ] {
            let reference = icp_sums_reference(&source, &target, t, &gates);
            assert!(reference.pairs > 1000, "{} pairs", reference.pairs);
            let got = reducer
                .sums(&[IcpJob { source: &source_gpu, target: &target_gpu, target_from_source: t, gates }])
                .unwrap();
            worst = worst.max(deviation(&got[0], &reference));
            if i == 0 && gates.max_distance == 0.05 {
                let moved = DMat4::from_translation(DVec3::new(0.002, 0.0, 0.0)) * t;
                let off = icp_sums_reference(&source, &target, moved, &gates);
                assert!(
                    deviation(&off, &reference) > 2e-2,
                    "negative control: {}",
                    deviation(&off, &reference)
                );
            }
        }
    }
    println!("GPU sums deviate from the f64 reference by at most {worst:.2e} of their scale");
    assert!(worst < 2e-4, "GPU deviates from the reference by {worst}");
}

/// One Gauss–Newton step from a 1 cm, 0.5° offset on rendered maps of the room removes most of
/// it (the step solves the reference's normal equations), and the step of the exact pose is tiny.
#[test]
fn a_step_of_the_reference_sums_reduces_the_error() {
    let gpu = gpu();
    let (model, poses) = room();
    let renderer = Renderer::new(gpu, Default::default());
    let scene = renderer.upload(&model).unwrap();
    let k = small_k();
    let truth = poses[30];
    let depth = render_depths(&renderer, &scene, &[truth], &k).pop().unwrap();
    let map = PointMap::from_depth(&depth, &k, 0.05).unwrap();
    let gates = IcpGates { max_distance: 0.1, max_angle_deg: 30.0 };
    let off = DMat4::from_rotation_translation(
        DQuat::from_rotation_y(0.5f64.to_radians()),
        DVec3::new(0.01, 0.0, 0.0),
    );
    let xi = icp_sums_reference(&map, &map, off, &gates).solve().unwrap();
    let after = relocbench::icp::step_transform(&xi) * off;
    let err = |m: DMat4| m.w_axis.truncate().length();
    assert!(err(after) < 0.3 * err(off), "{} → {}", err(off), err(after));
    let xi0 = icp_sums_reference(&map, &map, DMat4::IDENTITY, &gates).solve().unwrap();
    assert!(xi0.iter().all(|v| v.abs() < 1e-6), "{xi0:?}");
}

fn rotation_deg(m: DMat4) -> f64 {
    let (_, q, _) = m.to_scale_rotation_translation();
    q.angle_between(DQuat::IDENTITY).to_degrees()
}

/// ICP of the room's depth at a pose against the room rendered at that pose moved by up to 10 cm
/// and 10° (100 seeded random starts): the estimate lands within 2 mm and 0.1° of the truth in at
/// least 95 of them (the rate measured is printed). Negative control: the same starts without ICP
/// are within those bounds in none.
#[test]
fn icp_converges_from_random_starts() {
    let gpu = gpu();
    let (model, poses) = room();
    let renderer = Renderer::new(gpu, Default::default());
    let scene = renderer.upload(&model).unwrap();
    let k = small_k();
    let options = IcpOptions::default();
    let levels = options.levels.len();
    let icp = Icp::new(IcpReducer::new(gpu), options);
    let mut rng = Rng::new(2015);
    let mut converged = 0;
    let mut start_ok = 0;
    let mut worst = (0.0f64, 0.0f64);
    for round in 0..4 {
        let truth = poses[8 + 14 * round];
        let query = render_depths(&renderer, &scene, &[truth], &k).pop().unwrap();
        let source = pyramid_maps(icp.reducer(), &query, &k, levels);
        let starts: Vec<DMat4> = (0..25).map(|_| perturbation(&mut rng, 10.0, 0.1)).collect();
        let candidates: Vec<Pose> = starts.iter().map(|s| Pose::new(truth.world_from_camera * *s)).collect();
        let targets: Vec<Vec<GpuPointMap>> = render_depths(&renderer, &scene, &candidates, &k)
            .iter()
            .map(|d| pyramid_maps(icp.reducer(), d, &k, levels))
            .collect();
        let pairs: Vec<IcpPair<'_>> = targets
            .iter()
            .map(|t| IcpPair { source: &source, target: t, initial: DMat4::IDENTITY })
            .collect();
        let (alignments, _) = icp.align(&pairs).unwrap();
        for ((a, cand), start) in alignments.iter().zip(&candidates).zip(&starts) {
            let estimate = Pose::new(cand.world_from_camera * a.target_from_source);
            let err = truth.world_from_camera.inverse() * estimate.world_from_camera;
            let (t, deg) = (err.w_axis.truncate().length(), rotation_deg(err));
            if t <= 0.002 && deg <= 0.1 {
                converged += 1;
            } else {
                worst = (worst.0.max(t), worst.1.max(deg));
            }
            if start.w_axis.truncate().length() <= 0.002 && rotation_deg(*start) <= 0.1 {
                start_ok += 1;
            }
        }
    }
    println!(
        "ICP converged in {converged} of 100 random starts (worst miss {:.4} m, {:.3}°)",
        worst.0, worst.1
    );
    assert!(
        converged >= 95,
        "converged in {converged} of 100 (worst miss {:.4} m, {:.3}°)",
        worst.0,
        worst.1
    );
    assert_eq!(start_ok, 0, "negative control: starts already within the bounds");
}
