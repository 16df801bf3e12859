//! The benchmark's measures (SPEC §4–§7, §9): DCRE, pose errors, scene change, frame difficulty,
//! object re-localization. Each GPU measure has an f64 CPU reference.

pub mod pose_error;

pub use pose_error::{pose_error, PoseError};
