//! The statistics rows the filters and plots read; the `stats.txt` format itself lives in
//! [`crate::stats`] (re-exported here for the analysis code and its callers).

pub use crate::stats::{read_stats, write_stats, StatsRow};
