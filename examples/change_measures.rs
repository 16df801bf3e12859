//! The scene-change measures ρ_v, ζ_v, ζ_s and ζ_g (docs/measures.md#scene-change (§6)) between a reference scan and a
//! rescan of the same room at one camera pose: on the GPU (only the sums come back) and with the
//! f64 CPU reference on read-back renders.
//!
//! ```text
//! cargo run --release --example change_measures
//! ```
//!
//! Both scans are generated in memory by the synthetic-dataset module: the first scene's training
//! scan and its rescan, in which objects were moved, removed or added.

use relocbench::glam::DVec3;
use relocbench::measures::{change, Change};
use relocbench::synth::{self, SynthConfig};
use relocbench::{Gpu, GpuOptions, Intrinsics, Pose, Renderer, Targets};

fn main() -> relocbench::Result<()> {
    let models = synth::scene_models(&SynthConfig { scenes: Some(1), ..Default::default() })?;
    let [(ref_name, reference), (rescan_name, rescan)] = [models[0].clone(), models[1].clone()];
    let gpu = Gpu::new(&GpuOptions::default())?;
    let renderer = Renderer::new(&gpu, Default::default());
    let (m, m_ref) = (renderer.upload(&rescan)?, renderer.upload(&reference)?);

    // One pose inside the room, looking across it.
    let (lo, hi) = reference.bounds().expect("a valid model has bounds");
    let (centre, half) = (((lo + hi) * 0.5).as_dvec3(), ((hi - lo) * 0.5).as_dvec3());
    let eye = centre + DVec3::new(-0.6 * half.x, -0.3 * half.y, 0.0);
    let pose = Pose::look_at(eye, centre + DVec3::new(0.5 * half.x, 0.2 * half.y, -0.3 * half.z), DVec3::Z)
        .expect("eye differs from target");
    let k = Intrinsics::RIO10;

    // GPU: render M and M' and reduce the two frames there.
    let gpu_values = Change::new(&gpu).measure(&renderer, &m, &m_ref, &pose, &k)?;
    // CPU reference: the same renders read back, reduced in f64.
    let a = renderer.render_images(&m, &pose, &k, Targets::ALL)?;
    let b = renderer.render_images(&m_ref, &pose, &k, Targets::ALL)?;
    let cpu_values = change(&a, &b);

    println!("rescan {rescan_name} vs reference {ref_name} on {}", gpu.describe());
    println!("{:>8} {:>12} {:>12}", "measure", "GPU", "CPU (f64)");
    let opt = |v: Option<f64>| v.map_or("undefined".to_string(), |v| format!("{v:.6}"));
    println!("{:>8} {:>12.6} {:>12.6}", "rho_v", gpu_values.rho_v, cpu_values.rho_v);
    println!("{:>8} {:>12.6} {:>12.6}", "zeta_v", gpu_values.zeta_v, cpu_values.zeta_v);
    println!("{:>8} {:>12} {:>12}", "zeta_s", opt(gpu_values.zeta_s), opt(cpu_values.zeta_s));
    println!("{:>8} {:>12} {:>12}  (mm)", "zeta_g", opt(gpu_values.zeta_g_mm), opt(cpu_values.zeta_g_mm));
    Ok(())
}
