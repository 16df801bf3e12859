//! Helpers shared by relocbench's tests and benches: one device per test binary (the CPU
//! adapter when present), small meshes, seeded random cases, the reference measures through the
//! front doors, the tiny hand-written dataset of [`eval_data`], and the runner of the
//! `relocbench` binary.
#![allow(missing_docs)]

pub mod eval_data;

use std::sync::OnceLock;

use relocbench::glam::{DQuat, DVec3, Vec2, Vec3};
use relocbench::measures::{DcreBackend, DcreOptions, DcreScorer, DepthSource, PoseNovelty, ReduceStrategy};
use relocbench::{DepthImage, Gpu, GpuOptions, Image, Intrinsics, Model, Pose};

/// The test device: lavapipe when present (deterministic), else whatever adapter exists.
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| match Gpu::new(&GpuOptions::cpu()) {
        Ok(g) => g,
        Err(e) => panic!("tests need a Vulkan adapter: {e}"),
    })
}

/// The benches' device options: the default (high-performance) adapter, or the one
/// `RELOCBENCH_ADAPTER` names (`cpu` for lavapipe), parsed as the CLI parses it.
pub fn env_gpu_options() -> GpuOptions {
    let preference =
        std::env::var("RELOCBENCH_ADAPTER").ok().and_then(|v| v.parse().ok()).unwrap_or_default();
    GpuOptions { preference, ..Default::default() }
}

/// DCRE of one prediction on the f64 reference backend ([`DcreBackend::Reference`]: the plain f64
/// loop of docs/measures.md#dcre), through the front door, built without a GPU. `None` when no
/// pixel has depth.
pub fn reference_dcre(
    depth: &DepthImage,
    k: &Intrinsics,
    gt: &Pose,
    pred: &Pose,
    strict: bool,
) -> Option<f64> {
    let scorer =
        DcreScorer::new(None, DcreBackend::Reference, DcreOptions { strict, ..Default::default() }).unwrap();
    scorer.score(DepthSource::Image(depth), k, gt, std::slice::from_ref(pred)).unwrap()[0]
}

/// η on the f64 reference backend: the brute force `min_j DCRE(D, P, P'_j) · √(w²+h²)` in f64 over
/// every training pose ([`PoseNovelty`] on [`DcreBackend::Reference`]). `f64::INFINITY` for no
/// training pose or no valid pixel.
pub fn reference_novelty(depth: &DepthImage, k: &Intrinsics, gt: &Pose, train: &[Pose]) -> f64 {
    let nov = PoseNovelty::with_backend(None, DcreBackend::Reference, ReduceStrategy::Auto).unwrap();
    nov.exact(DepthSource::Image(depth), k, gt, train).unwrap()
}

/// η by brute force in the f32 CPU kernel's arithmetic: non-strict DCRE of **every** training pose on
/// [`DcreBackend::Fast`] (one [`DcreScorer::score`] call, no pruning), the minimum times the
/// diagonal. What the pruned searches must equal bit for bit.
pub fn brute_novelty_f32(depth: &DepthImage, k: &Intrinsics, gt: &Pose, train: &[Pose]) -> f64 {
    let scorer = DcreScorer::new(None, DcreBackend::Fast, DcreOptions::default()).unwrap();
    let all = scorer.score(DepthSource::Image(depth), k, gt, train).unwrap();
    all.into_iter().flatten().fold(f64::INFINITY, f64::min) * k.diagonal()
}

/// A quad (two triangles) with corners `a, b, c, d` (in order around the quad), uvs on the unit
/// square (a = (0,0), b = (1,0), c = (1,1), d = (0,1)), instance id `id`.
pub fn quad(a: Vec3, b: Vec3, c: Vec3, d: Vec3, id: u32) -> Model {
    Model {
        name: format!("quad{id}"),
        positions: vec![a, b, c, d],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        uvs: Some(vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)]),
        instance_ids: Some(vec![id; 4]),
        ..Default::default()
    }
}

/// An axis-aligned box `[lo, hi]` with 12 triangles, instance id `id`, vertex colour `color`.
pub fn cuboid(lo: Vec3, hi: Vec3, id: u32, color: [u8; 4]) -> Model {
    let p = |x: bool, y: bool, z: bool| {
        Vec3::new(if x { hi.x } else { lo.x }, if y { hi.y } else { lo.y }, if z { hi.z } else { lo.z })
    };
    let positions = vec![
        p(false, false, false),
        p(true, false, false),
        p(true, true, false),
        p(false, true, false),
        p(false, false, true),
        p(true, false, true),
        p(true, true, true),
        p(false, true, true),
    ];
    let triangles = vec![
        [0, 1, 2],
        [0, 2, 3],
        [4, 6, 5],
        [4, 7, 6],
        [0, 4, 5],
        [0, 5, 1],
        [3, 2, 6],
        [3, 6, 7],
        [0, 3, 7],
        [0, 7, 4],
        [1, 5, 6],
        [1, 6, 2],
    ];
    Model {
        name: format!("cuboid{id}"),
        positions,
        triangles,
        colors: Some(vec![color; 8]),
        instance_ids: Some(vec![id; 8]),
        ..Default::default()
    }
}

/// The workspace's seeded PRNG (`relocbench-rng`) for seeded "random" test cases, with the
/// tests' own helpers (random poses, depth images). Every method of the generator (`f64`,
/// `range`, `normal`, `next_u64`, `below`, …) is reachable through `Deref`.
pub struct Rng {
    inner: relocbench_rng::Rng,
}

impl Rng {
    /// The test PRNG for `seed`.
    pub fn new(seed: u64) -> Rng {
        Rng { inner: relocbench_rng::Rng::new(seed) }
    }

    /// Uniform in [0, 1) (the crate's `Rng::f64`).
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> f64 {
        self.inner.f64()
    }

    /// A vector with components uniform in `[-s, s)`.
    pub fn vec3(&mut self, s: f64) -> DVec3 {
        DVec3::new(self.range(-s, s), self.range(-s, s), self.range(-s, s))
    }

    /// A pose rotated up to `rot` radians about a random axis and moved up to `trans` per axis.
    pub fn pose(&mut self, rot: f64, trans: f64) -> Pose {
        let axis = self.vec3(1.0).try_normalize().unwrap_or(DVec3::X);
        Pose::from_quat_translation(DQuat::from_axis_angle(axis, self.range(-rot, rot)), self.vec3(trans))
    }

    /// A `w × h` depth image, uniform in 0.4–6 m, with a fraction `holes` of pixels 0 (no depth).
    pub fn depth(&mut self, w: u32, h: u32, holes: f64) -> DepthImage {
        let data =
            (0..w * h).map(|_| if self.next() < holes { 0.0 } else { self.range(0.4, 6.0) as f32 }).collect();
        Image::from_vec(w, h, data)
    }
}

/// Intrinsics for a `w × h` image with an off-centre principal point and unequal focal lengths
/// (the DCRE tests' awkward sizes).
pub fn intrinsics(w: u32, h: u32) -> Intrinsics {
    Intrinsics::new(
        0.9 * w.max(h) as f64 + 1.0,
        0.92 * w.max(h) as f64 + 1.0,
        w as f64 * 0.47,
        h as f64 * 0.53,
        w,
        h,
    )
}

impl std::ops::Deref for Rng {
    type Target = relocbench_rng::Rng;
    fn deref(&self) -> &Self::Target {
        &self.inner
    }
}

impl std::ops::DerefMut for Rng {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.inner
    }
}

/// Runs the `relocbench` binary `bin` (a test of the CLI package passes
/// `env!("CARGO_BIN_EXE_relocbench")`) with `--quiet`, `args` and the extra environment `env`;
/// panics with its stderr when it does not succeed.
pub fn run_cli(bin: &str, args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let out = std::process::Command::new(bin)
        .arg("--quiet")
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("binary runs");
    assert!(
        out.status.success(),
        "relocbench {args:?} failed ({:?}):\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
