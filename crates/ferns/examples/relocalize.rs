//! `relocalize --data DIR --split val --out DIR`: the baseline on a RIO10-layout dataset, writing
//! `OUT/ferns.txt` and `OUT/ferns_icp.txt`, with progress and the ms per frame of each stage on
//! stderr (what the `relocbench relocalize` command does).

use std::path::PathBuf;
use std::time::Instant;

use relocbench::dataset::{Dataset, Split};
use relocbench::{Gpu, GpuOptions};
use relocbench_ferns::{run_split, FernsOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (mut data, mut out, mut split) = (None, None, Split::Val);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--data" => data = Some(PathBuf::from(value()?)),
            "--out" => out = Some(PathBuf::from(value()?)),
            "--split" => {
                split = match value()?.as_str() {
                    "train" => Split::Train,
                    "val" => Split::Val,
                    "test" => Split::Test,
                    other => return Err(format!("unknown split {other}").into()),
                }
            }
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let (data, out) = (data.ok_or("--data DIR is required")?, out.ok_or("--out DIR is required")?);
    let start = Instant::now();
    let gpu = Gpu::new(&GpuOptions::default())?;
    let data = Dataset::open(&data)?;
    let mut last = 0;
    let run = run_split(&gpu, &data, split, &out, &FernsOptions::default(), &mut |done, total| {
        if done * 10 / total.max(1) != last || done == total {
            last = done * 10 / total.max(1);
            eprintln!("relocalize: {done}/{total} frames");
        }
    })?;
    eprint!("{}", run.report());
    eprintln!("wall time {:.1} s on {}", start.elapsed().as_secs_f64(), gpu.describe());
    for f in &run.files {
        println!("{}", f.display());
    }
    Ok(())
}
