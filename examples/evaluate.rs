//! Evaluates a re-localizer's predictions held in memory (another Rust tool's output) on a tiny
//! generated dataset and prints its row of the paper's Table 3.
//!
//! ```text
//! cargo run --release --example evaluate
//! ```
//!
//! The dataset (one scene, its training and validation sequences, 3 frames each, 135×240
//! images) is written to a temporary directory and removed afterwards. The "method" predicts
//! the ground truth moved 3 cm sideways on every other frame, and nothing on the last frame.

use relocbench::dataset::Predictions;
use relocbench::dataset::Selection;
use relocbench::dataset::{Dataset, Split};
use relocbench::eval::{EvalOptions, Evaluation};
use relocbench::glam::{DMat4, DVec3};
use relocbench::synth::{self, SynthConfig};
use relocbench::{Gpu, GpuOptions, Pose};

fn main() -> relocbench::Result<()> {
    let dir = std::env::temp_dir().join(format!("relocbench-example-evaluate-{}", std::process::id()));
    let config = SynthConfig {
        seed: 7,
        frames_per_sequence: Some(3),
        scenes: Some(1),
        image_size: Some((135, 240)),
        splits: Some(vec![Split::Train, Split::Val]),
        ..Default::default()
    };
    let gpu = Gpu::new(&GpuOptions::default())?;
    synth::generate_on(&gpu, &config, &dir, &mut |_, _| {})?;
    let data = Dataset::open(&dir)?;
    let selection = Selection::Split(Split::Val);
    let gt = data.ground_truth(&selection.sequences(&data)?)?;

    // The predictions, made in memory: (frame id, pose), None = no prediction.
    let last = gt.poses.keys().next_back().cloned();
    let poses = gt.poses.iter().enumerate().map(|(i, (id, p))| {
        let shift = if i % 2 == 0 { DVec3::new(0.03, 0.0, 0.0) } else { DVec3::ZERO };
        let pred = Pose::new(DMat4::from_translation(shift) * p.world_from_camera);
        (id.clone(), (Some(id) != last.as_ref()).then_some(pred))
    });
    let predictions = Predictions::from_poses("in_memory", poses);

    let evaluation =
        Evaluation::new(&data, &selection, EvalOptions { gpu: Some(gpu), ..Default::default() })?;
    let report = evaluation.run(&[predictions], &())?;
    print!("{}", report.table_text());
    let s = &report.methods[0].summary;
    println!("{} of {} frames predicted, E_a = {:.6}", s.predicted, s.frames, s.e_a);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
