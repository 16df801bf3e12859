//! # relocbench-ferns
//!
//! An RGB-D camera re-localizer for the RIO10 benchmark, built on relocbench's public API as any
//! other tool would be: random-ferns keyframe retrieval (Glocker et al., "Real-time RGB-D camera
//! relocalization via randomized ferns", TVCG 2015) and point-to-plane ICP of the query's depth
//! against the training scan `M_0` rendered at each retrieved keyframe ([`relocbench::icp`]).
//! Two methods come out of it: `ferns`, the nearest keyframe's pose (retrieval only), and
//! `ferns_icp`, the refined pose of the best candidate, or no prediction when too few of the
//! query's depth pixels fit the scan. The method, its parameters and its results are in the
//! repository's `docs/baseline.md`.
//!
//! ```no_run
//! use relocbench::dataset::{Dataset, Split};
//! use relocbench::{Gpu, GpuOptions};
//! use relocbench_ferns::{run_split, FernsOptions};
//! # fn main() -> relocbench::Result<()> {
//! let gpu = Gpu::new(&GpuOptions::default())?;
//! let data = Dataset::open("data")?;
//! let run = run_split(&gpu, &data, Split::Val, "predictions".as_ref(), &FernsOptions::default(), &mut |_, _| {})?;
//! println!("{} frames, ferns_icp predicted {}", run.frames, run.predicted[1]);
//! # Ok(()) }
//! ```
#![warn(missing_docs)]
#![warn(unreachable_pub)]

mod ferns;
mod relocalizer;
mod rng;
mod split;

pub use self::{
    ferns::{block_hamming, Fern, FernCode, FernEncoder, Keyframe, KeyframeDb},
    relocalizer::{halved, FernsOptions, QueryResult, Relocalizer, StageTimes},
    split::{run_split, SplitRun, METHODS},
};
