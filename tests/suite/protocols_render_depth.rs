//! The pgt DCRE from depth relocbench renders (`protocols::render_pgt_depth`) against depth written
//! from the analytic scene: a wall `z = 2` m in the world.

use relocbench::formats::{PoseEntry, PoseFile, PoseFormat};
use relocbench::glam::{DQuat, DVec3, Vec3};
use relocbench::progress::Progress;
use relocbench::protocols::{pgt_dcre, read_depth_mm, render_pgt_depth, DepthCamera};
use relocbench::Pose;
use relocbench_test_support::{gpu, quad};

struct Quiet;
impl Progress for Quiet {}

const WALL_Z: f64 = 2.0;

fn wall() -> relocbench::Model {
    let z = WALL_Z as f32;
    quad(
        Vec3::new(-20.0, -20.0, z),
        Vec3::new(20.0, -20.0, z),
        Vec3::new(20.0, 20.0, z),
        Vec3::new(-20.0, 20.0, z),
        1,
    )
}

/// The z-depth (metres) at pixel `(c, r)` of a camera `pose` with intrinsics `k` looking at the
/// wall, in f64 from the ray–plane intersection.
fn analytic_depth(pose: &Pose, k: &relocbench::Intrinsics, c: f64, r: f64) -> f64 {
    let m = pose.world_from_camera;
    let ray = DVec3::new((c - k.cx) / k.fx, (r - k.cy) / k.fy, 1.0); // z = 1 in the camera
    let dir = m.transform_vector3(ray);
    let origin = pose.center();
    (WALL_Z - origin.z) / dir.z // the ray's parameter is the z-depth since ray.z = 1
}

fn poses() -> Vec<Pose> {
    vec![
        Pose::IDENTITY,
        Pose::from_quat_translation(DQuat::from_rotation_y(0.08), DVec3::new(0.1, -0.05, 0.3)),
        Pose::from_quat_translation(
            DQuat::from_euler(relocbench::glam::EulerRot::XYZ, 0.05, -0.1, 0.2),
            DVec3::new(-0.2, 0.1, -0.4),
        ),
    ]
}

fn truth(focal: Option<f64>) -> PoseFile {
    let mut f = PoseFile::parse("", "gt.txt", PoseFormat::Pgt, Default::default()).unwrap();
    for (i, p) in poses().into_iter().enumerate() {
        let mut e = PoseEntry::new(format!("seq-01/frame-{i:06}.color.png"), Some(p));
        e.focal = focal;
        e.line = i + 1;
        f.entries.push(e);
    }
    f
}

/// Rendered depth equals the analytic depth quantised to millimetres (all pixels within 1 mm,
/// ≥ 99% equal: f32 rasterisation against f64), and the DCRE from it equals the DCRE from the
/// analytic depth within 1e-4 relative; a wall moved 5 cm (the negative control) is far off.
#[test]
fn rendered_depth_matches_the_analytic_wall_and_gives_its_dcre() {
    let dir = std::env::temp_dir().join(format!("relocbench-pgt-render-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let camera = DepthCamera { width: 640, height: 480, rgb_width: 1280.0, focal: Some(1050.0) };
    let k = camera.intrinsics(1050.0);
    assert_eq!((k.fx, k.fy, k.cx, k.cy), (525.0, 525.0, 320.0, 240.0));
    let gt = truth(None);
    let files = render_pgt_depth(gpu(), &wall(), &gt, &camera, &dir, &Quiet).unwrap();
    assert_eq!(files.len(), 3);
    assert_eq!(files["seq-01/frame-000001"], dir.join("seq-01/frame-000001.depth.png"));
    let moved = render_pgt_depth(
        gpu(),
        &wall().transformed(relocbench::glam::Affine3A::from_translation(Vec3::new(0.0, 0.0, 0.05))),
        &gt,
        &camera,
        &dir.join("moved"),
        &Quiet,
    )
    .unwrap();
    let estimate = Pose::from_quat_translation(DQuat::from_rotation_x(0.01), DVec3::new(0.03, 0.0, 0.0));
    for (i, p) in poses().iter().enumerate() {
        let key = format!("seq-01/frame-{i:06}");
        let (mm, w, h) = read_depth_mm(&files[&key]).unwrap();
        assert_eq!((w, h), (640, 480));
        let expected: Vec<u16> = (0..h)
            .flat_map(|r| (0..w).map(move |c| (c, r)))
            .map(|(c, r)| (analytic_depth(p, &k, c as f64, r as f64) * 1000.0).round() as u16)
            .collect();
        let equal = mm.iter().zip(&expected).filter(|(a, b)| a == b).count();
        let worst = mm.iter().zip(&expected).map(|(a, b)| (*a as i32 - *b as i32).abs()).max().unwrap();
        assert!(
            worst <= 1 && equal as f64 >= 0.99 * mm.len() as f64,
            "frame {i}: worst {worst} mm, {equal} equal"
        );
        let est = Pose { world_from_camera: p.world_from_camera * estimate.world_from_camera };
        let a = pgt_dcre(&mm, w, h, p, &est, 1050.0, 1280.0).unwrap();
        let b = pgt_dcre(&expected, w, h, p, &est, 1050.0, 1280.0).unwrap();
        assert!(a.max_px > 1.0 && (a.max_px - b.max_px).abs() <= 1e-4 * b.max_px, "{a:?} {b:?}");
        assert!((a.mean_px - b.mean_px).abs() <= 1e-4 * b.mean_px, "{a:?} {b:?}");
        let (far, _, _) = read_depth_mm(&moved[&key]).unwrap();
        let c = pgt_dcre(&far, w, h, p, &est, 1050.0, 1280.0).unwrap();
        assert!((c.mean_px - b.mean_px).abs() > 1e-3 * b.mean_px, "negative control: {c:?} {b:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A frame without a focal length (none in the file, none given) is an error naming the line.
#[test]
fn rendering_without_a_focal_length_names_the_frame() {
    let dir = std::env::temp_dir().join(format!("relocbench-pgt-render-nof-{}", std::process::id()));
    let camera = DepthCamera { width: 64, height: 48, rgb_width: 64.0, focal: None };
    let e = render_pgt_depth(gpu(), &wall(), &truth(None), &camera, &dir, &Quiet).unwrap_err().to_string();
    assert!(e.contains("gt.txt:1") && e.contains("no focal length"), "{e}");
    let files = render_pgt_depth(gpu(), &wall(), &truth(Some(60.0)), &camera, &dir, &Quiet).unwrap();
    assert_eq!(files.len(), 3);
    std::fs::remove_dir_all(&dir).ok();
}
