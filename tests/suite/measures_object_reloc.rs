//! Object re-localization (docs/measures.md#object-relocalization (§9)) on a rendered scene with one large moved object and one small
//! one: a prediction that agrees with the large object's reference placement counts; the ground
//! truth itself, a wrong pose, and the small object (under 10% of the pixels) do not.

use relocbench_test_support as common;

use common::{cuboid, gpu};
use relocbench::glam::{Affine3A, DMat4, DQuat, DVec3, Vec3};
use relocbench::measures::object_relocalization;
use relocbench::{Intrinsics, Pose, RenderOptions, Renderer, Targets};

#[test]
fn prediction_localized_against_a_moved_object() {
    let r = Renderer::new(gpu(), RenderOptions::default());
    // Reference placement of object 5 (big) and 6 (small); the rescan moved both rigidly.
    let big = cuboid(Vec3::new(-0.6, -0.5, 1.8), Vec3::new(0.5, 0.6, 2.4), 5, [200, 0, 0, 255]);
    let small = cuboid(Vec3::new(0.9, 0.7, 2.0), Vec3::new(1.0, 0.8, 2.1), 6, [0, 200, 0, 255]);
    let t_big = DMat4::from_rotation_translation(DQuat::from_rotation_z(0.6), DVec3::new(0.7, -0.3, 0.3));
    let t_small = DMat4::from_translation(DVec3::new(-0.3, 0.0, 0.0));
    let mut rescan = cuboid(Vec3::new(-6., -6., -6.), Vec3::new(6., 6., 6.), 1, [90, 90, 90, 255]);
    rescan.append(&big.transformed(Affine3A::from_mat4(t_big.as_mat4())));
    rescan.append(&small.transformed(Affine3A::from_mat4(t_small.as_mat4())));
    let model = r.upload(&rescan).unwrap();
    let k = Intrinsics::new(80.0, 80.0, 39.5, 29.5, 80, 60);
    let gt = Pose::look_at(DVec3::new(0.2, 0.1, -0.5), DVec3::new(0.3, 0.0, 2.0), DVec3::NEG_Y).unwrap();
    let img = r.render_images(&model, &gt, &k, Targets { color: false, depth: true, ids: true }).unwrap();
    let (depth, ids) = (img.depth.unwrap(), img.ids.unwrap());
    let valid = depth.data.iter().filter(|&&z| z != 0.0).count() as f64;
    let cover =
        |id| depth.data.iter().zip(&ids.data).filter(|(&z, &l)| z != 0.0 && l == id).count() as f64 / valid;
    assert!(cover(5) >= 0.1 && cover(6) > 0.0 && cover(6) < 0.1, "setup: {} {}", cover(5), cover(6));
    let motions = [(5, t_big), (6, t_small)];
    // The pose a method outputs when it localized against object 5's reference placement.
    let p_o = Pose::new(t_big.inverse() * gt.world_from_camera);
    let frame_dcre = common::reference_dcre(&depth, &k, &gt, &p_o, false).unwrap();
    assert!(frame_dcre >= 0.15, "that prediction fails the frame: {frame_dcre}");
    assert_eq!(object_relocalization(&depth, &ids, &k, &gt, &p_o, &motions), Some(5));
    // A little noise on it still counts (object DCRE < 0.05).
    let near = Pose::new(p_o.world_from_camera * DMat4::from_translation(DVec3::new(0.01, 0.0, 0.0)));
    assert_eq!(object_relocalization(&depth, &ids, &k, &gt, &near, &motions), Some(5));
    // The ground truth, an unrelated pose, and the small object's placement do not.
    assert_eq!(object_relocalization(&depth, &ids, &k, &gt, &gt, &motions), None);
    let wrong = Pose::new(gt.world_from_camera * DMat4::from_translation(DVec3::new(0.0, 0.5, 0.0)));
    assert_eq!(object_relocalization(&depth, &ids, &k, &gt, &wrong, &motions), None);
    let p_small = Pose::new(t_small.inverse() * gt.world_from_camera);
    assert_eq!(object_relocalization(&depth, &ids, &k, &gt, &p_small, &motions), None);
    // Without the motion list nothing counts (negative control for the object lookup).
    assert_eq!(object_relocalization(&depth, &ids, &k, &gt, &p_o, &[(6, t_small)]), None);
}
