fn main() {
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap());
    let frames: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(16);
    let cfg = relocbench::synth::SynthConfig { seed: 1, frames_per_sequence: Some(frames), scenes: Some(1), ..Default::default() };
    let t = std::time::Instant::now();
    let s = relocbench::synth::generate(&cfg, &out, &mut |d, t| eprint!("\r{d}/{t}")).unwrap();
    eprintln!("\n{s:?} {:?}", t.elapsed());
}
