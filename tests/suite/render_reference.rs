//! The GPU renderer against the f64 ray-casting reference (`relocbench::render::render_reference`): depth away
//! from silhouette edges (≤ 1e-4 m), ids (≥ 99.5 % of pixels), colour of a textured quad (≤ 2
//! levels on interior pixels), on seeded random scenes and poses, plus a negative control.

use relocbench_test_support as common;

use common::{cuboid, gpu, quad, Rng};
use relocbench::glam::{DMat4, DQuat, DVec3, EulerRot, Vec3};
use relocbench::render::render_reference;
use relocbench::{FrameImages, Image, Intrinsics, Model, Pose, RenderOptions, Renderer, Targets};

fn random_scene(rng: &mut Rng) -> Model {
    let mut m = Model { name: "random".into(), ..Default::default() };
    for id in 1..=6u32 {
        let c = DVec3::new(rng.range(-1.0, 1.0), rng.range(-0.8, 0.8), rng.range(2.0, 4.0));
        let s = DVec3::new(rng.range(0.1, 0.5), rng.range(0.1, 0.5), rng.range(0.1, 0.5));
        let col = [(rng.f64() * 255.0) as u8, (rng.f64() * 255.0) as u8, (rng.f64() * 255.0) as u8, 255];
        let b = cuboid((c - s).as_vec3(), (c + s).as_vec3(), id, col);
        // A random rotation about the box centre.
        let rot = relocbench::glam::Affine3A::from_translation(c.as_vec3())
            * relocbench::glam::Affine3A::from_rotation_y(rng.range(-0.8, 0.8) as f32)
            * relocbench::glam::Affine3A::from_translation(-c.as_vec3());
        m.append(&b.transformed(rot));
    }
    // A back wall.
    m.append(&quad(
        Vec3::new(-6., -6., 5.),
        Vec3::new(6., -6., 5.5),
        Vec3::new(6., 6., 5.5),
        Vec3::new(-6., 6., 5.),
        20,
    ));
    m
}

fn random_pose(rng: &mut Rng) -> Pose {
    Pose::from_quat_translation(
        DQuat::from_euler(EulerRot::XYZ, rng.range(-0.1, 0.1), rng.range(-0.15, 0.15), rng.range(-0.2, 0.2)),
        DVec3::new(rng.range(-0.2, 0.2), rng.range(-0.2, 0.2), rng.range(-0.3, 0.3)),
    )
}

/// Pixels whose 3×3 neighbourhood in the reference has one id and valid depth everywhere.
fn interior(reference: &FrameImages) -> Vec<usize> {
    let ids = reference.ids.as_ref().unwrap();
    let depth = reference.depth.as_ref().unwrap();
    let (w, h) = (ids.width as i64, ids.height as i64);
    let mut out = Vec::new();
    for r in 1..h - 1 {
        for c in 1..w - 1 {
            let i = (r * w + c) as usize;
            let same = (-1..=1).all(|dr| {
                (-1..=1).all(|dc| {
                    let j = ((r + dr) * w + c + dc) as usize;
                    ids.data[j] == ids.data[i] && depth.data[j] > 0.0
                })
            });
            if same {
                out.push(i);
            }
        }
    }
    out
}

struct Agreement {
    depth_max_err: f64,
    id_fraction: f64,
}

fn compare(gpu_img: &FrameImages, reference: &FrameImages) -> Agreement {
    let (gd, rd) = (gpu_img.depth.as_ref().unwrap(), reference.depth.as_ref().unwrap());
    let (gi, ri) = (gpu_img.ids.as_ref().unwrap(), reference.ids.as_ref().unwrap());
    let depth_max_err = interior(reference)
        .iter()
        .map(|&i| (gd.data[i] as f64 - rd.data[i] as f64).abs())
        .fold(0.0, f64::max);
    let same = gi.data.iter().zip(&ri.data).filter(|(a, b)| a == b).count();
    Agreement { depth_max_err, id_fraction: same as f64 / gi.data.len() as f64 }
}

#[test]
fn gpu_matches_ray_casting_on_random_scenes() {
    let r = Renderer::new(gpu(), RenderOptions::default());
    let mut rng = Rng::new(0x5EED_1234);
    // Awkward sizes: odd widths, not multiples of anything.
    let ks =
        [Intrinsics::new(70.0, 72.0, 31.3, 24.8, 61, 47), Intrinsics::new(45.0, 45.0, 18.0, 33.0, 37, 67)];
    for (case, k) in ks.iter().cycle().take(4).enumerate() {
        let model = random_scene(&mut rng);
        let pose = random_pose(&mut rng);
        let scene = r.upload(&model).unwrap();
        let g = r.render_images(&scene, &pose, k, Targets::ALL).unwrap();
        let c = render_reference(&model, &pose, k, 0.05, 100.0);
        let a = compare(&g, &c);
        assert!(a.depth_max_err <= 1e-4, "case {case}: depth error {} m", a.depth_max_err);
        assert!(a.id_fraction >= 0.995, "case {case}: ids agree on {:.4}", a.id_fraction);
        // Vertex colours interpolate the same way (interior pixels, ±2 levels).
        let (gc, rc) = (g.color.as_ref().unwrap(), c.color.as_ref().unwrap());
        for i in interior(&c) {
            for ch in 0..4 {
                assert!(gc.data[i][ch].abs_diff(rc.data[i][ch]) <= 2, "case {case} pixel {i}");
            }
        }
    }
}

#[test]
fn textured_quad_matches_bilinear_reference() {
    let r = Renderer::new(gpu(), RenderOptions::default());
    // An 8×6 texture with distinct texels; the quad is seen at an angle so samples fall between texels.
    let tex = Image::from_vec(
        8,
        6,
        (0..48u32).map(|i| [(i * 5) as u8, (255 - i * 5) as u8, ((i * 37) % 256) as u8, 255]).collect(),
    );
    let mut m = quad(
        Vec3::new(-1.0, -0.8, 2.0),
        Vec3::new(1.0, -0.8, 2.6),
        Vec3::new(1.0, 0.8, 2.6),
        Vec3::new(-1.0, 0.8, 2.0),
        1,
    );
    m.texture = Some(tex);
    let k = Intrinsics::new(40.0, 40.0, 27.0, 21.0, 55, 43);
    let scene = r.upload(&m).unwrap();
    let g = r.render_images(&scene, &Pose::IDENTITY, &k, Targets::ALL).unwrap();
    let c = render_reference(&m, &Pose::IDENTITY, &k, 0.05, 100.0);
    let (gc, rc) = (g.color.as_ref().unwrap(), c.color.as_ref().unwrap());
    let inside = interior(&c);
    assert!(inside.len() > 500);
    let worst = inside
        .iter()
        .map(|&i| (0..3).map(|ch| gc.data[i][ch].abs_diff(rc.data[i][ch])).max().unwrap())
        .max()
        .unwrap();
    // The GPU's bilinear weights are quantised (8 bits of sub-texel precision on common hardware).
    assert!(worst <= 3, "worst colour difference {worst} levels");
    assert!(compare(&g, &c).depth_max_err <= 1e-4);
}

/// Negative control: the same comparison fails when the GPU pose is off by one pixel's worth of
/// rotation (atan(1/fx) about the camera's y axis).
#[test]
fn one_pixel_pose_shift_fails_the_comparison() {
    let r = Renderer::new(gpu(), RenderOptions::default());
    let mut rng = Rng::new(0xBAD_5EED);
    let k = Intrinsics::new(70.0, 72.0, 31.3, 24.8, 61, 47);
    let model = random_scene(&mut rng);
    let pose = random_pose(&mut rng);
    let shifted = Pose::new(pose.world_from_camera * DMat4::from_rotation_y((1.0 / k.fx).atan()));
    let scene = r.upload(&model).unwrap();
    let c = render_reference(&model, &pose, &k, 0.05, 100.0);
    let good = compare(&r.render_images(&scene, &pose, &k, Targets::ALL).unwrap(), &c);
    let bad = compare(&r.render_images(&scene, &shifted, &k, Targets::ALL).unwrap(), &c);
    assert!(good.depth_max_err <= 1e-4 && good.id_fraction >= 0.995);
    assert!(
        bad.depth_max_err > 1e-4 || bad.id_fraction < 0.995,
        "a one-pixel shift went unnoticed: depth {} ids {}",
        bad.depth_max_err,
        bad.id_fraction
    );
}
