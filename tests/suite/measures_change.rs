//! Scene change measures (docs/measures.md#scene-change (§6)) on the GPU against the f64 CPU reference and hand-computed
//! values. Tolerances: ρ_v, ζ_v, ζ_s ≤ 1e-12 absolute (exact integer sums on the GPU); ζ_g ≤ 1e-3 mm.

use relocbench_test_support as common;

use common::{cuboid, gpu, quad};
use relocbench::glam::{Affine3A, DVec3, Vec3};
use relocbench::measures::{change, Change, ChangeMeasures};
use relocbench::{Frame, Intrinsics, Model, Pose, RenderOptions, Renderer, Targets};

fn close(a: &ChangeMeasures, b: &ChangeMeasures) -> Result<(), String> {
    let opt = |x: Option<f64>, y: Option<f64>, tol: f64| match (x, y) {
        (None, None) => true,
        (Some(x), Some(y)) => (x - y).abs() <= tol,
        _ => false,
    };
    if (a.rho_v - b.rho_v).abs() <= 1e-12
        && (a.zeta_v - b.zeta_v).abs() <= 1e-12
        && opt(a.zeta_s, b.zeta_s, 1e-12)
        && opt(a.zeta_g_mm, b.zeta_g_mm, 1e-3)
    {
        Ok(())
    } else {
        Err(format!("{a:?} vs {b:?}"))
    }
}

fn wall(z: f32, id: u32, color: [u8; 4]) -> Model {
    let mut m = quad(
        Vec3::new(-20., -20., z),
        Vec3::new(20., -20., z),
        Vec3::new(20., 20., z),
        Vec3::new(-20., 20., z),
        id,
    );
    m.uvs = None;
    m.colors = Some(vec![color; 4]);
    m
}

struct Setup {
    r: Renderer,
    change: Change,
}

fn setup() -> Setup {
    Setup { r: Renderer::new(gpu(), RenderOptions::default()), change: Change::new(gpu()) }
}

impl Setup {
    fn frame(&self, m: &Model, pose: &Pose, k: &Intrinsics) -> Frame {
        let g = self.r.upload(m).unwrap();
        self.r.render(&g, pose, k, Targets::ALL).unwrap()
    }

    /// GPU measures and the CPU reference on the read-back images; asserts they agree.
    fn both(&self, a: &Frame, b: &Frame) -> ChangeMeasures {
        let g = self.change.from_frames(a, b).unwrap();
        let c = change(&self.r.read(a).unwrap(), &self.r.read(b).unwrap());
        close(&g, &c).unwrap();
        g
    }
}

fn scene(offset: Vec3) -> Model {
    let mut m = wall(4.0, 1, [90, 90, 200, 255]);
    m.append(&cuboid(Vec3::new(-1.0, -0.5, 2.0), Vec3::new(-0.2, 0.6, 2.8), 2, [220, 40, 40, 255]));
    m.append(
        &cuboid(Vec3::new(0.3, -0.2, 1.5), Vec3::new(0.9, 0.5, 2.0), 3, [30, 200, 60, 255])
            .transformed(Affine3A::from_translation(offset)),
    );
    m
}

#[test]
fn identical_renders_give_no_change() {
    let s = setup();
    let k = Intrinsics::new(40.0, 40.0, 18.3, 12.1, 37, 23);
    let model = s.r.upload(&scene(Vec3::ZERO)).unwrap();
    let pose = Pose::IDENTITY;
    let m = s.change.measure(&s.r, &model, &model, &pose, &k).unwrap();
    assert_eq!(m, ChangeMeasures { rho_v: 1.0, zeta_v: 0.0, zeta_s: Some(0.0), zeta_g_mm: Some(0.0) });
    let f = s.r.render(&model, &pose, &k, Targets::ALL).unwrap();
    assert_eq!(s.both(&f, &f), m);
}

/// A wall at 2 m and an object quad in front of it; the object moves 10 cm away from the camera
/// between reference and rescan. Expected values from the pinhole model, pixel by pixel.
#[test]
fn object_moved_ten_centimetres_in_depth() {
    let s = setup();
    let k = Intrinsics::new(50.0, 50.0, 20.0, 15.0, 41, 31);
    let (z_wall, z_ref, z_new) = (2.0f64, 1.0f64, 1.1f64);
    let (x0, x1, y0, y1) = (-0.2053f64, 0.1517f64, -0.1461f64, 0.1249f64);
    let object = |z: f64| {
        let p = |x: f64, y: f64| Vec3::new(x as f32, y as f32, z as f32);
        let mut m = quad(p(x0, y0), p(x1, y0), p(x1, y1), p(x0, y1), 7);
        m.uvs = None;
        m.colors = Some(vec![[250, 250, 0, 255]; 4]);
        m
    };
    let mut reference = wall(z_wall as f32, 1, [10, 10, 100, 255]);
    reference.append(&object(z_ref));
    let mut rescan = wall(z_wall as f32, 1, [10, 10, 100, 255]);
    rescan.append(&object(z_new));
    // By hand: a pixel centre (c, r) sees the object at depth z when its ray crosses the quad.
    let inside = |c: u32, r: u32, z: f64| {
        let (x, y) = ((c as f64 - k.cx) / k.fx * z, (r as f64 - k.cy) / k.fy * z);
        let margin = 0.02 / k.fx * z; // keep the setup unambiguous: no centre within 0.02 px of an edge
        assert!(
            [x - x0, x - x1, y - y0, y - y1].iter().all(|d| d.abs() > margin),
            "pixel ({c}, {r}) is on an edge"
        );
        x > x0 && x < x1 && y > y0 && y < y1
    };
    let (mut sum_mm, mut n, mut diff_ids) = (0.0, 0usize, 0usize);
    for r in 0..k.height {
        for c in 0..k.width {
            let a = if inside(c, r, z_new) { z_new } else { z_wall };
            let b = if inside(c, r, z_ref) { z_ref } else { z_wall };
            sum_mm += (a - b).abs() * 1000.0;
            n += 1;
            diff_ids += (inside(c, r, z_new) != inside(c, r, z_ref)) as usize;
        }
    }
    let a = s.frame(&rescan, &Pose::IDENTITY, &k);
    let b = s.frame(&reference, &Pose::IDENTITY, &k);
    let m = s.both(&a, &b);
    let expected = sum_mm / n as f64;
    assert!((m.zeta_g_mm.unwrap() - expected).abs() < 0.01, "ζ_g {:?} vs {expected}", m.zeta_g_mm);
    assert!((m.zeta_s.unwrap() - diff_ids as f64 / n as f64).abs() < 1e-12);
    assert!(m.rho_v < 1.0 && m.rho_v > 0.0 && m.zeta_v > 0.0);
}

#[test]
fn gpu_matches_cpu_on_random_views_and_awkward_sizes() {
    let s = setup();
    let reference = s.r.upload(&scene(Vec3::ZERO)).unwrap();
    let rescan = s.r.upload(&scene(Vec3::new(0.2, -0.1, 0.15))).unwrap();
    for (i, (w, h)) in [(1u32, 1u32), (37, 23), (65, 2), (3, 70), (64, 48)].into_iter().enumerate() {
        let k = Intrinsics::new(
            0.8 * w.max(h) as f64,
            0.8 * w.max(h) as f64,
            w as f64 / 2.0,
            h as f64 / 2.0,
            w,
            h,
        );
        let eye = DVec3::new(0.1 * i as f64 - 0.2, 0.05 * i as f64, -0.5);
        let pose = Pose::look_at(eye, DVec3::new(0.2, 0.0, 2.0), DVec3::NEG_Y).unwrap();
        let a = s.r.render(&rescan, &pose, &k, Targets::ALL).unwrap();
        let b = s.r.render(&reference, &pose, &k, Targets::ALL).unwrap();
        let m = s.both(&a, &b);
        println!("{w}×{h}: {m:?}");
    }
}

#[test]
fn guards_zero_variance_and_black_images() {
    let s = setup();
    let k = Intrinsics::new(30.0, 30.0, 10.0, 8.0, 21, 17);
    // A uniform wall filling the view: zero colour variance → ρ_v = 0 (docs/measures.md#scene-change (§6)).
    let flat = s.frame(&wall(2.0, 1, [120, 60, 30, 255]), &Pose::IDENTITY, &k);
    let other = s.frame(&scene(Vec3::ZERO), &Pose::IDENTITY, &k);
    let m = s.both(&flat, &other);
    assert_eq!(m.rho_v, 0.0);
    // Nothing in view (the wall is behind the camera): all black, no ids, no depth.
    let black = s.frame(&wall(-2.0, 1, [120, 60, 30, 255]), &Pose::IDENTITY, &k);
    let m = s.both(&black, &other);
    assert_eq!((m.rho_v, m.zeta_v, m.zeta_s, m.zeta_g_mm), (0.0, 1.0, None, None));
    let m = s.both(&black, &black);
    assert_eq!(m.zeta_v, 1.0);
}

#[test]
fn missing_targets_and_size_mismatch_are_errors() {
    let s = setup();
    let g = s.r.upload(&scene(Vec3::ZERO)).unwrap();
    let k = Intrinsics::new(30.0, 30.0, 10.0, 8.0, 21, 17);
    let depth_only = s.r.render(&g, &Pose::IDENTITY, &k, Targets::DEPTH).unwrap();
    let all = s.r.render(&g, &Pose::IDENTITY, &k, Targets::ALL).unwrap();
    assert!(s.change.from_frames(&depth_only, &all).is_err());
    let k2 = Intrinsics::new(30.0, 30.0, 10.0, 8.0, 22, 17);
    let other = s.r.render(&g, &Pose::IDENTITY, &k2, Targets::ALL).unwrap();
    assert!(s.change.from_frames(&all, &other).is_err());
}

/// Negative control: the GPU measures of (a, b) must not pass as the CPU measures of (a, b').
#[test]
fn negative_control_wrong_frame_fails_the_comparison() {
    let s = setup();
    let k = Intrinsics::new(40.0, 40.0, 18.3, 12.1, 37, 23);
    let reference = s.r.upload(&scene(Vec3::ZERO)).unwrap();
    let rescan = s.r.upload(&scene(Vec3::new(0.05, 0.0, 0.0))).unwrap();
    let pose = Pose::IDENTITY;
    let a = s.r.render(&rescan, &pose, &k, Targets::ALL).unwrap();
    let b = s.r.render(&reference, &pose, &k, Targets::ALL).unwrap();
    let g = s.change.from_frames(&a, &b).unwrap();
    let wrong = change(&s.r.read(&a).unwrap(), &s.r.read(&a).unwrap());
    assert!(close(&g, &wrong).is_err(), "{g:?} passed as {wrong:?}");
}
