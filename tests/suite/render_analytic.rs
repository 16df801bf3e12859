//! Analytic scenes that pin docs/conventions.md (§1)'s conventions on the GPU renderer: depth of known planes, the
//! half-pixel convention, axes, ids, and a camera roll.

use relocbench_test_support as common;

use common::{cuboid, gpu, quad};
use relocbench::glam::{DMat4, DVec3, Vec3};
use relocbench::{Intrinsics, Pose, RenderOptions, Renderer, Targets};

fn renderer() -> Renderer {
    Renderer::new(gpu(), RenderOptions::default())
}

#[test]
fn fronto_parallel_plane_at_two_metres() {
    let r = renderer();
    let z = 2.0;
    let plane = quad(
        Vec3::new(-10., -10., z),
        Vec3::new(10., -10., z),
        Vec3::new(10., 10., z),
        Vec3::new(-10., 10., z),
        3,
    );
    let scene = r.upload(&plane).unwrap();
    let k = Intrinsics::new(60.0, 61.0, 31.7, 22.2, 67, 45);
    let img = r.render_images(&scene, &Pose::IDENTITY, &k, Targets::ALL).unwrap();
    let depth = img.depth.unwrap();
    for (i, d) in depth.data.iter().enumerate() {
        assert!((d - 2.0).abs() <= 1e-5, "pixel {i}: depth {d}");
    }
    assert!(img.ids.unwrap().data.iter().all(|&id| id == 3));
    // No texture, no colours: constant grey.
    assert!(img.color.unwrap().data.iter().all(|p| p[0].abs_diff(128) <= 1 && p[3] == 255));
}

#[test]
fn tilted_plane_back_projects_onto_the_plane() {
    let r = renderer();
    // Plane through (0, 0, 3) with normal n; a big quad on it.
    let n = DVec3::new(0.3, -0.2, 1.0).normalize();
    let p0 = DVec3::new(0.0, 0.0, 3.0);
    let u = n.cross(DVec3::X).normalize();
    let v = n.cross(u);
    let corner = |a: f64, b: f64| (p0 + u * a + v * b).as_vec3();
    let plane = quad(corner(-8., -8.), corner(8., -8.), corner(8., 8.), corner(-8., 8.), 1);
    let scene = r.upload(&plane).unwrap();
    // A non-identity pose: camera moved and turned a little; the plane is given in world coordinates.
    let pose = Pose::new(DMat4::from_rotation_translation(
        relocbench::glam::DQuat::from_euler(relocbench::glam::EulerRot::XYZ, 0.05, -0.08, 0.02),
        DVec3::new(0.1, -0.2, 0.3),
    ));
    let k = Intrinsics::new(100.0, 100.0, 40.0, 30.0, 80, 60);
    let depth = r.render_images(&scene, &pose, &k, Targets::DEPTH).unwrap().depth.unwrap();
    let mut worst: f64 = 0.0;
    for row in 0..k.height {
        for col in 0..k.width {
            let z = *depth.get(col, row) as f64;
            assert!(z > 0.0, "hole at ({col}, {row})");
            let world = pose.world_from_camera.transform_point3(k.back_project(col as f64, row as f64, z));
            worst = worst.max((world - p0).dot(n).abs());
        }
    }
    assert!(worst <= 1e-4, "max distance to plane {worst} m");
}

/// A square whose corners project to `[c0 − ¼, c1 + ¼] × [r0 − ¼, r1 + ¼]` covers exactly the pixels
/// `c0..=c1 × r0..=r1` when pixel centres are at integers; a half-pixel error would drop a column.
#[test]
fn square_corners_land_on_pixel_centres() {
    let r = renderer();
    let k = Intrinsics::new(50.0, 50.0, 20.0, 15.0, 41, 31);
    let z = 2.0;
    let (c0, c1, r0, r1) = (5.0, 12.0, 3.0, 9.0);
    let x = |c: f64| ((c - k.cx) / k.fx * z) as f32;
    let y = |r: f64| ((r - k.cy) / k.fy * z) as f32;
    let (x0, x1, y0, y1, z) = (x(c0 - 0.25), x(c1 + 0.25), y(r0 - 0.25), y(r1 + 0.25), z as f32);
    let mut square =
        quad(Vec3::new(x0, y0, z), Vec3::new(x1, y0, z), Vec3::new(x1, y1, z), Vec3::new(x0, y1, z), 7);
    square.colors = Some(vec![[200, 10, 10, 255]; 4]);
    let scene = r.upload(&square).unwrap();
    let img = r.render_images(&scene, &Pose::IDENTITY, &k, Targets::ALL).unwrap();
    let ids = img.ids.unwrap();
    let depth = img.depth.unwrap();
    for row in 0..k.height {
        for col in 0..k.width {
            let inside = (c0 as u32..=c1 as u32).contains(&col) && (r0 as u32..=r1 as u32).contains(&row);
            assert_eq!(*ids.get(col, row) == 7, inside, "pixel ({col}, {row})");
            if inside {
                assert!((*depth.get(col, row) - 2.0).abs() < 1e-5);
                assert_eq!(img.color.as_ref().unwrap().get(col, row), &[200, 10, 10, 255]);
            } else {
                assert_eq!(*depth.get(col, row), 0.0);
            }
        }
    }
}

#[test]
fn ids_and_axes_left_right_up_down() {
    // Camera at the origin looking along +z; x right, y down. Box 1 at +x (right), box 2 at +y (down).
    let r = renderer();
    let mut m = cuboid(Vec3::new(0.5, -0.1, 2.0), Vec3::new(0.7, 0.1, 2.2), 1, [255, 0, 0, 255]);
    m.append(&cuboid(Vec3::new(-0.1, 0.5, 3.0), Vec3::new(0.1, 0.7, 3.2), 2, [0, 255, 0, 255]));
    let scene = r.upload(&m).unwrap();
    let k = Intrinsics::new(100.0, 100.0, 50.0, 50.0, 101, 101);
    let img = r
        .render_images(&scene, &Pose::IDENTITY, &k, Targets { color: false, depth: true, ids: true })
        .unwrap();
    let ids = img.ids.unwrap();
    // Box 1 centre (0.6, 0, 2) → u = 100·0.3 + 50 = 80, v = 50.
    assert_eq!(*ids.get(80, 50), 1);
    // Box 2 centre (0, 0.6, 3) → u = 50, v = 100·0.2 + 50 = 70.
    assert_eq!(*ids.get(50, 70), 2);
    assert_eq!(*ids.get(50, 50), 0);
    assert!((*img.depth.unwrap().get(50, 70) - 3.0).abs() < 1e-5);
    assert!(img.color.is_none());
}

#[test]
fn camera_roll_of_ninety_degrees_rotates_the_image() {
    let r = renderer();
    let mut m = cuboid(Vec3::new(0.3, -0.2, 2.0), Vec3::new(0.6, 0.1, 2.3), 4, [255, 0, 0, 255]);
    m.append(&cuboid(Vec3::new(-0.5, 0.2, 3.0), Vec3::new(-0.2, 0.6, 3.1), 5, [0, 0, 255, 255]));
    m.append(&quad(
        Vec3::new(-5., -5., 4.),
        Vec3::new(5., -5., 4.),
        Vec3::new(5., 5., 4.),
        Vec3::new(-5., 5., 4.),
        6,
    ));
    let scene = r.upload(&m).unwrap();
    // Square image with the principal point at the centre so the rotation maps pixels to pixels.
    let k = Intrinsics::new(80.0, 80.0, 39.5, 39.5, 80, 80);
    let base = Pose::new(DMat4::from_translation(DVec3::new(0.05, -0.03, 0.0)));
    let rolled = Pose::new(base.world_from_camera * DMat4::from_rotation_z(std::f64::consts::FRAC_PI_2));
    let a = r.render_images(&scene, &base, &k, Targets { color: false, depth: true, ids: true }).unwrap();
    let b = r.render_images(&scene, &rolled, &k, Targets { color: false, depth: true, ids: true }).unwrap();
    let (ia, ib) = (a.ids.unwrap(), b.ids.unwrap());
    let (da, db) = (a.depth.unwrap(), b.depth.unwrap());
    // Camera-2 point (x2, y2) = (y1, −x1): pixel (u2, v2) shows pixel (cx − (v2 − cy), cy + (u2 − cx)).
    let (mut same, mut total) = (0, 0);
    for v2 in 0..80u32 {
        for u2 in 0..80u32 {
            let u1 = (39.5 - (v2 as f64 - 39.5)) as u32;
            let v1 = (39.5 + (u2 as f64 - 39.5)) as u32;
            total += 1;
            if ib.get(u2, v2) == ia.get(u1, v1) && (db.get(u2, v2) - da.get(u1, v1)).abs() < 1e-4 {
                same += 1;
            }
        }
    }
    assert!(same as f64 >= 0.99 * total as f64, "{same}/{total} pixels agree after the roll");
    // Negative control: the roll really moved the boxes (ids 4 and 5 are not where they were).
    let boxes = |i: usize| ia.data[i] == 4 || ia.data[i] == 5;
    let unmoved = (0..80 * 80).filter(|&i| boxes(i) && ia.data[i] == ib.data[i]).count();
    let box_pixels = (0..80 * 80).filter(|&i| boxes(i)).count();
    assert!(box_pixels > 200 && (unmoved as f64) < 0.5 * box_pixels as f64, "{unmoved}/{box_pixels}");
}

#[test]
fn subsets_and_batches_agree_with_single_renders() {
    let r = renderer();
    let m = cuboid(Vec3::new(-0.3, -0.3, 1.5), Vec3::new(0.3, 0.3, 2.0), 9, [10, 20, 30, 255]);
    let scene = r.upload(&m).unwrap();
    let k = Intrinsics::new(40.0, 40.0, 20.0, 15.0, 33, 29);
    let poses: Vec<Pose> =
        (0..5).map(|i| Pose::new(DMat4::from_translation(DVec3::new(0.05 * i as f64, 0.0, 0.0)))).collect();
    let frames = r.render_batch(&scene, &poses, &k, Targets::ALL).unwrap();
    let batch = r.read_batch(&frames).unwrap();
    for (pose, b) in poses.iter().zip(&batch) {
        let single = r.render_images(&scene, pose, &k, Targets::DEPTH).unwrap();
        assert_eq!(single.depth, b.depth);
        assert!(single.color.is_none() && single.ids.is_none());
    }
    assert_ne!(batch[0].depth, batch[4].depth);
}

#[test]
fn large_models_are_split_and_render_the_same() {
    let gpu = gpu();
    let whole = Renderer::new(gpu, RenderOptions::default());
    let split =
        Renderer::new(gpu, RenderOptions { max_buffer_bytes: Some(28 * 3 * 5), ..Default::default() });
    let mut m = cuboid(Vec3::new(-0.3, -0.3, 1.5), Vec3::new(0.3, 0.3, 2.0), 1, [10, 20, 30, 255]);
    m.append(&cuboid(Vec3::new(0.2, 0.1, 1.0), Vec3::new(0.4, 0.5, 1.2), 2, [200, 20, 30, 255]));
    let (a, b) = (whole.upload(&m).unwrap(), split.upload(&m).unwrap());
    assert_eq!(a.chunk_count(), 1);
    assert!(b.chunk_count() > 1);
    let k = Intrinsics::new(40.0, 40.0, 20.0, 15.0, 40, 30);
    let ia = whole.render_images(&a, &Pose::IDENTITY, &k, Targets::ALL).unwrap();
    let ib = split.render_images(&b, &Pose::IDENTITY, &k, Targets::ALL).unwrap();
    assert_eq!(ia.depth, ib.depth);
    assert_eq!(ia.ids, ib.ids);
    assert_eq!(ia.color, ib.color);
}

#[test]
fn images_larger_than_the_texture_limit_are_tiled() {
    let r = renderer();
    let max = gpu().device.limits().max_texture_dimension_2d;
    let plane = quad(
        Vec3::new(-1.1, -1., 2.),
        Vec3::new(1.1, -1., 2.),
        Vec3::new(1.1, 1., 2.),
        Vec3::new(-1.1, 1., 2.),
        2,
    );
    let scene = r.upload(&plane).unwrap();
    // One row wider than the limit: rendered as two tiles, stitched.
    let k = Intrinsics::new(max as f64, 4.0, max as f64 / 2.0, 0.5, max + 1, 2);
    let frame = r.render(&scene, &Pose::IDENTITY, &k, Targets::DEPTH);
    assert!(
        matches!(frame, Err(relocbench::Error::TooLarge { .. })),
        "render() keeps frames on the GPU: refuse"
    );
    let img = r
        .render_images(&scene, &Pose::IDENTITY, &k, Targets { color: false, depth: true, ids: true })
        .unwrap();
    let d = img.depth.unwrap();
    assert_eq!(d.width, max + 1);
    // The plane spans u ∈ [cx − 0.55·fx, cx + 0.55·fx] ⊃ [0, max]: every pixel column is covered.
    assert!(d.data.iter().all(|&z| (z - 2.0).abs() < 1e-5), "tiles stitched with holes");
}

#[test]
fn bad_inputs_are_refused() {
    let r = renderer();
    let mut m = cuboid(Vec3::ZERO, Vec3::ONE, 1, [0; 4]);
    m.positions[3].x = f32::NAN;
    assert!(matches!(r.upload(&m), Err(relocbench::Error::Invalid { .. })));
    let empty = relocbench::Model { name: "empty".into(), ..Default::default() };
    let e = r.upload(&empty).unwrap_err().to_string();
    assert!(e.contains("empty"), "{e}");
    let ok = r.upload(&cuboid(Vec3::ZERO, Vec3::ONE, 1, [0; 4])).unwrap();
    let k = Intrinsics::new(1.0, 1.0, 0.0, 0.0, 0, 10);
    assert!(r.render(&ok, &Pose::IDENTITY, &k, Targets::ALL).is_err());
    let bad_pose = Pose::new(DMat4::ZERO);
    assert!(r.render(&ok, &bad_pose, &Intrinsics::new(1.0, 1.0, 0.0, 0.0, 4, 4), Targets::ALL).is_err());
}
