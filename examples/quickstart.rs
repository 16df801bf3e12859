//! The README's library example: render a textured, instance-labelled room and score a predicted
//! pose with DCRE on the GPU and with the f64 CPU reference.
//!
//! ```text
//! cargo run --release --example quickstart
//! ```
//!
//! The room is generated in memory by the synthetic-dataset module; with a RIO10 scan you would
//! write `Model::load("seq01/seq01_01/mesh.obj")?` instead (it reads `mesh.refined.mtl`, the
//! texture and `labels.ply` beside it).

use relocbench::glam::DVec3;
use relocbench::measures::{DcreBackend, DcreOptions, DcreScorer, DepthSource};
use relocbench::synth::{self, SynthConfig};
use relocbench::{Gpu, GpuOptions, Intrinsics, Pose, Renderer, Targets};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let gpu = Gpu::new(&GpuOptions::default())?; // or Gpu::from_existing(device, queue, info)
    let renderer = Renderer::new(&gpu, Default::default());
    // The first scene's training scan of the small synthetic dataset, built without rendering.
    let (name, model) = synth::scene_models(&SynthConfig { scenes: Some(1), ..Default::default() })?
        .into_iter()
        .next()
        .expect("one scene has sequences");
    let scene = renderer.upload(&model)?; // upload once, render many poses
    let k = Intrinsics::RIO10;
    // Stand inside the room, looking across it; the prediction is 5 cm off to the side.
    let (lo, hi) = model.bounds().expect("a valid model has bounds");
    let (centre, half) = (((lo + hi) * 0.5).as_dvec3(), ((hi - lo) * 0.5).as_dvec3());
    let eye = centre + DVec3::new(-0.6 * half.x, -0.3 * half.y, 0.0);
    let target = centre + DVec3::new(0.5 * half.x, 0.2 * half.y, -0.2 * half.z);
    let gt = Pose::look_at(eye, target, DVec3::Z).expect("eye differs from target");
    let pred = Pose::look_at(eye + DVec3::new(0.0, 0.05, 0.0), target, DVec3::Z).expect("eye differs");

    // R_C, R_D, R_S read back to the CPU …
    let images = renderer.render_images(&scene, &gt, &k, Targets::ALL)?;
    let depth = images.depth.as_ref().expect("depth rendered");
    let path = std::env::temp_dir().join(format!("relocbench-quickstart-{}.depth.png", std::process::id()));
    depth.save_png_mm(&path)?; // 16-bit millimetres, as RIO10 ships it
    std::fs::remove_file(&path).map_err(|e| format!("{}: {e}", path.display()))?;

    // … or kept on the GPU and reduced there: DCRE of a prediction, only a scalar comes back.
    let frame = renderer.render(&scene, &gt, &k, Targets::DEPTH)?;
    let dcre = DcreScorer::new(Some(&gpu), DcreBackend::Gpu, DcreOptions::default())?;
    let depth_texture = frame.depth_texture().expect("depth rendered");
    let gpu_value = dcre.score(DepthSource::Texture(depth_texture), &k, &gt, &[pred])?[0];
    // The f64 CPU reference of the same number: the same front door on another backend.
    let reference = DcreScorer::new(None, DcreBackend::Reference, DcreOptions::default())?;
    let cpu_value = reference.score(DepthSource::Image(depth), &k, &gt, &[pred])?[0];
    println!("{name} on {}: {} triangles", gpu.describe(), model.triangles.len());
    println!("DCRE {gpu_value:?} (GPU) vs {cpu_value:?} (CPU)");
    Ok(())
}
