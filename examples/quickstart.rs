//! The README's library example (kept compiling by `cargo test`, which builds examples).
//!
//! `cargo run --release --example quickstart` expects `scan/mesh.obj`.

use relocbench::glam::DVec3;
use relocbench::measures::{cpu, Dcre, DcreItem, DcreOptions, DepthSource};
use relocbench::{Gpu, Intrinsics, Model, Pose, Renderer, Targets};

fn main() -> relocbench::Result<()> {
    let gpu = Gpu::headless()?; // or Gpu::from_existing(device, queue, info)
    let renderer = Renderer::new(&gpu, Default::default());
    let model = Model::load("scan/mesh.obj")?; // + mesh.refined.mtl, texture, labels.ply
    let scene = renderer.upload(&model)?; // upload once, render many poses
    let k = Intrinsics::RIO10;
    let gt = Pose::look_at(DVec3::new(0.0, 0.0, 1.5), DVec3::new(2.0, 0.0, 1.0), DVec3::Z).unwrap();
    let pred = Pose::look_at(DVec3::new(0.05, 0.0, 1.5), DVec3::new(2.0, 0.0, 1.0), DVec3::Z).unwrap();

    // R_C, R_D, R_S read back to the CPU …
    let images = renderer.render_images(&scene, &gt, &k, Targets::ALL)?;
    images.depth.as_ref().unwrap().save_png_mm("depth.png")?;

    // … or kept on the GPU and reduced there: DCRE of a prediction, only a scalar comes back.
    let frame = renderer.render(&scene, &gt, &k, Targets::DEPTH)?;
    let dcre = Dcre::new(&gpu, DcreOptions::default());
    let gpu_value = dcre.frames(&[DcreItem {
        depth: DepthSource::Texture(frame.depth_texture().unwrap()),
        intrinsics: k,
        gt,
        pred,
    }])?[0];
    // The f64 CPU reference of the same number.
    let cpu_value = cpu::dcre(images.depth.as_ref().unwrap(), &k, &gt, &pred, false);
    println!("DCRE {gpu_value:?} (GPU) vs {cpu_value:?} (CPU)");
    Ok(())
}
