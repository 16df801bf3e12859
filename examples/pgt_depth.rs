//! The pgt DCRE from depth relocbench renders (`eval --depth render`) against the DCRE from a
//! dataset's depth files: the generated dataset is exported in the 7-Scenes layout (depth files
//! and the rescan's `mesh.obj`), each test frame's ground truth is perturbed by a seeded pose
//! error, and both DCREs (max and mean, pixels) are computed for it.
//!
//! ```text
//! cargo run --release --example pgt_depth [-- --frames N --scenes N]
//! ```
//!
//! The depth files are the generator's renders with each sequence's own intrinsics; `--depth
//! render` renders with the intrinsics the study's DCRE assumes (the principal point at the image
//! centre), so the two differ by the principal point's offset (about 13 px vertically on the
//! generated 540 × 960 frames) as well as by rasterisation.

use relocbench::glam::{DQuat, DVec3};
use relocbench::layouts::{open_layout, Layout, LayoutSplit};
use relocbench::protocols::{pgt_dcre, read_depth_mm, render_pgt_depth, DepthCamera};
use relocbench::synth::{self, ExportLayout, SynthConfig};
use relocbench::{Gpu, GpuOptions, Model, Pose};

struct Quiet;
impl relocbench::progress::Progress for Quiet {}

fn arg(name: &str) -> Option<usize> {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).and_then(|v| v.parse().ok())
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::temp_dir().join(format!("relocbench-pgt-depth-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = SynthConfig {
        seed: 2020,
        scenes: arg("--scenes"),
        frames_per_sequence: arg("--frames"),
        splits: Some(vec![relocbench::dataset::Split::Train, relocbench::dataset::Split::Val]),
        ..Default::default()
    };
    let gpu = Gpu::new(&GpuOptions::default())?;
    synth::generate_on(&gpu, &config, &dir.join("data"), &mut |_, _| {})?;
    let data = relocbench::dataset::Dataset::open(dir.join("data"))?;
    synth::export_layout(&data, ExportLayout::SevenScenes, &dir.join("7scenes"))?;
    let (mut dmax, mut dmean, mut frames) = (Vec::new(), Vec::new(), 0usize);
    let mut rng = relocbench_rng::Rng::new(7);
    for scene in open_layout(Layout::SevenScenes, dir.join("7scenes"), LayoutSplit::Test)? {
        let k = data.sequence(&format!("{}_02", scene.name)).expect("the val rescan").intrinsics;
        // The generator's focal length, as a pgt file's ninth field would give it.
        let focal = (k.fx + k.fy) / 2.0;
        let camera =
            DepthCamera { width: k.width, height: k.height, rgb_width: k.width as f64, focal: Some(focal) };
        let model = Model::load(scene.dir.join("mesh.obj"))?;
        let rendered =
            render_pgt_depth(&gpu, &model, &scene.ground_truth, &camera, &dir.join("render"), &Quiet)?;
        for e in &scene.ground_truth.entries {
            let key = relocbench::formats::frame_key(&e.name);
            let gt = e.pose.expect("ground truth");
            // A pose error of up to 10 cm and 5°, seeded.
            let axis = DVec3::new(rng.f64() - 0.5, rng.f64() - 0.5, rng.f64() - 0.5).normalize();
            let step = DVec3::new(rng.f64() - 0.5, rng.f64() - 0.5, rng.f64() - 0.5) * 0.2;
            let delta = Pose::from_quat_translation(
                DQuat::from_axis_angle(axis, rng.f64() * 5f64.to_radians()),
                step,
            );
            let est = Pose { world_from_camera: gt.world_from_camera * delta.world_from_camera };
            let (a, w, h) = read_depth_mm(&scene.depth[&key])?;
            let (b, _, _) = read_depth_mm(&rendered[&key])?;
            let (Some(fa), Some(fb)) = (
                pgt_dcre(&a, w, h, &gt, &est, focal, k.width as f64),
                pgt_dcre(&b, w, h, &gt, &est, focal, k.width as f64),
            ) else {
                continue;
            };
            dmax.push((fb.max_px - fa.max_px).abs() / fa.max_px);
            dmean.push((fb.mean_px - fa.mean_px).abs() / fa.mean_px);
            frames += 1;
        }
    }
    println!("frames: {frames}");
    println!(
        "dcre_max relative difference: median {:.4}, p95 {:.4}",
        percentile(&mut dmax, 0.5),
        percentile(&mut dmax, 0.95)
    );
    println!(
        "dcre_mean relative difference: median {:.4}, p95 {:.4}",
        percentile(&mut dmean, 0.5),
        percentile(&mut dmean, 0.95)
    );
    std::fs::remove_dir_all(&dir).ok();
    Ok(())
}
