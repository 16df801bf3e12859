//! Running the method over a split of a RIO10-layout dataset and writing its prediction files.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rayon::prelude::*;
use relocbench::dataset::{write_predictions, Dataset, FrameEntry, Sequence, Split};
use relocbench::{ColorImage, DepthImage, Error, Gpu, Pose, Result};

use crate::relocalizer::{FernsOptions, Relocalizer, StageTimes};

/// The two methods' names, as their prediction files are named (`ferns.txt`, `ferns_icp.txt`).
pub const METHODS: [&str; 2] = ["ferns", "ferns_icp"];

/// Frames loaded and decoded at once (in parallel) before they are queried one by one.
const LOAD_CHUNK: usize = 16;

/// What [`run_split`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SplitRun {
    /// The prediction files written (`OUT/ferns.txt`, `OUT/ferns_icp.txt`).
    pub files: Vec<PathBuf>,
    /// Query frames listed in the split.
    pub frames: usize,
    /// Query frames without colour or depth (no prediction from either method).
    pub missing_queries: usize,
    /// Keyframes added over all scenes.
    pub keyframes: usize,
    /// Training frames without colour, depth or pose (not added).
    pub missing_keyframes: usize,
    /// Frames each method predicted, in [`METHODS`] order.
    pub predicted: [usize; 2],
    /// Stage times summed over the queried frames.
    pub times: StageTimes,
    /// Building the keyframe databases (loading and encoding the training frames, uploading scans).
    pub build: Duration,
    /// Loading and decoding the query frames.
    pub load: Duration,
}

impl SplitRun {
    /// Milliseconds per queried frame of each stage and in all, and the frames per second of
    /// the whole run (database build and frame loading included), as lines for stderr.
    pub fn report(&self) -> String {
        let queried = (self.frames - self.missing_queries).max(1) as f64;
        let ms = |d: Duration| d.as_secs_f64() * 1e3 / queried;
        let mut s = format!(
            "ferns: {} keyframes ({} training frames unreadable), {} query frames ({} unreadable); \
             predicted: ferns {}, ferns_icp {}\n",
            self.keyframes,
            self.missing_keyframes,
            self.frames,
            self.missing_queries,
            self.predicted[0],
            self.predicted[1]
        );
        s += &format!(
            "ms per query: retrieval {:.1}, render {:.1}, maps {:.1}",
            ms(self.times.retrieval),
            ms(self.times.render),
            ms(self.times.maps)
        );
        for (i, t) in self.times.icp.iter().enumerate().rev() {
            if !t.is_zero() {
                s += &format!(", ICP level {i} {:.1}", ms(*t));
            }
        }
        s += &format!(", refine {:.1}; total {:.1}\n", ms(self.times.refine), ms(self.times.total()));
        let all = self.build + self.load + self.times.total();
        s += &format!(
            "database build {:.2} s, frame loading {:.1} ms per query; {:.1} frames/s overall\n",
            self.build.as_secs_f64(),
            ms(self.load),
            self.frames as f64 / all.as_secs_f64().max(1e-9)
        );
        s
    }
}

fn load_frame(seq: &Sequence, f: &FrameEntry) -> Option<(ColorImage, DepthImage)> {
    let color = ColorImage::load(f.color.as_ref()?).ok()?;
    let depth = seq.load_depth(f).ok()?;
    Some((color, depth))
}

/// Runs `ferns` and `ferns_icp` on every sequence of `split`: per scene, a keyframe database of
/// its training sequence (every frame with colour, depth and pose) over the training scan `M_0`,
/// then each query frame's colour and `rendered.depth.png`. Writes `out/ferns.txt` and
/// `out/ferns_icp.txt` (RIO10 pose lines, `NaN` where a method gives no prediction), each
/// complete or absent. `progress(done, total)` is called after each query frame.
///
/// Errors: a scene without a training sequence or scan, an unreadable training model, GPU
/// failures, an unwritable `out`. Unreadable frames are counted, not errors.
pub fn run_split(
    gpu: &Gpu,
    data: &Dataset,
    split: Split,
    out: &Path,
    options: &FernsOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SplitRun> {
    let seqs = data.split(split);
    let total: usize = seqs.iter().map(|s| s.frames.len()).sum();
    let mut run = SplitRun { frames: total, ..Default::default() };
    let mut lines: [Vec<(String, Option<Pose>)>; 2] = [Vec::new(), Vec::new()];
    let mut done = 0;
    let mut by_train: Vec<(&Sequence, Vec<&Sequence>)> = Vec::new();
    for seq in &seqs {
        let train = data.reference_of(&seq.name).ok_or_else(|| Error::Invalid {
            what: format!("sequence {}", seq.name),
            message: "its scene has no training sequence".into(),
        })?;
        match by_train.iter_mut().find(|(t, _)| t.name == train.name) {
            Some((_, list)) => list.push(seq),
            None => by_train.push((train, vec![seq])),
        }
    }
    for (train, queries) in by_train {
        let t = Instant::now();
        let model = train.load_model()?;
        let k = &train.intrinsics;
        let mut reloc = Relocalizer::new(gpu, &model, (k.width, k.height), options.clone())?;
        let loaded: Vec<Option<(String, Pose, ColorImage, DepthImage)>> = train
            .frames
            .par_iter()
            .map(|f| {
                let pose = train.load_pose(f).ok().filter(Pose::is_valid)?;
                let (c, d) = load_frame(train, f)?;
                Some((f.id.clone(), pose, c, d))
            })
            .collect();
        for frame in loaded {
            match frame {
                Some((id, pose, c, d)) => {
                    reloc.add_keyframe(id, pose, &c, &d);
                    run.keyframes += 1;
                }
                None => run.missing_keyframes += 1,
            }
        }
        run.build += t.elapsed();
        for seq in queries {
            for chunk in seq.frames.chunks(LOAD_CHUNK) {
                let t = Instant::now();
                let frames: Vec<Option<(ColorImage, DepthImage)>> =
                    chunk.par_iter().map(|f| load_frame(seq, f)).collect();
                run.load += t.elapsed();
                for (f, frame) in chunk.iter().zip(frames) {
                    let (ferns, icp) = match frame {
                        Some((c, d)) => {
                            let r = reloc.query(&c, &d, &seq.intrinsics)?;
                            run.times.add(&r.times);
                            (r.ferns, r.ferns_icp)
                        }
                        None => {
                            run.missing_queries += 1;
                            (None, None)
                        }
                    };
                    run.predicted[0] += ferns.is_some() as usize;
                    run.predicted[1] += icp.is_some() as usize;
                    lines[0].push((f.id.clone(), ferns));
                    lines[1].push((f.id.clone(), icp));
                    done += 1;
                    progress(done, total);
                }
            }
        }
    }
    std::fs::create_dir_all(out).map_err(|e| Error::Output { path: out.to_path_buf(), source: e })?;
    for (name, l) in METHODS.iter().zip(&lines) {
        let path = out.join(format!("{name}.txt"));
        write_predictions(&path, l)?;
        run.files.push(path);
    }
    Ok(run)
}
