//! RIO10 datasets on disk (SPEC §11): listing, intrinsics, ground truth, object motions.
//!
//! [`Dataset::open`] is lazy: it reads the small text files (`metadata.json`, `intrinsics.txt`,
//! per-sequence `camera.yaml`) and lists the frame files of every sequence, but never opens an
//! image. Poses, depth images and models are read on demand ([`Sequence::load_pose`],
//! [`Sequence::load_depth`], [`Sequence::load_model`], [`Dataset::ground_truth`]).
//!
//! Layout (as RIO10's per-scene archives extract):
//!
//! ```text
//! <root>/metadata.json    [{"train": "seq01_01", "val": "seq01_02", "test": ["seq01_03", …]}, …]
//! <root>/intrinsics.txt   seqXX_YY fx fy cx cy
//! <root>/GT_RIO10.txt     seqXX_YY/frame-NNNNNN qw qx qy qz tx ty tz   (optional)
//! <root>/3RScan.json      rigid object motions (optional, see [`rscan`])
//! <root>/seqXX/seqXX_YY/frame-NNNNNN.{color.jpg|color.png, pose.txt, rendered.depth.png, instances.png}
//! <root>/seqXX/seqXX_YY/{mesh.obj, mesh.refined.mtl, mesh.refined_0.png, labels.ply, camera.yaml}
//! ```
//!
//! Anything odd that does not prevent listing (a frame without `pose.txt`, a sequence directory
//! that is missing, an `intrinsics.txt` line for a sequence not in the metadata) is recorded in
//! [`Dataset::problems`]; anything that makes the dataset unusable (unparsable metadata, a malformed
//! intrinsics line, a sequence without intrinsics) is an [`Error`] naming the file and line.

pub mod png16;
mod poses;
pub mod rio10;
pub mod rscan;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use glam::DMat4;

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::image::DepthImage;
use crate::model::Model;

pub use poses::{
    is_frame_id, read_pose_list, write_predictions, LineIssue, ParseIssues, ParseOptions, Predictions,
    QUATERNION_NORM_TOLERANCE,
};

/// Which part of the benchmark a sequence belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Split {
    /// The scene's reference scan `seqXX_01` (training data, also the reference model `M'`).
    Train,
    /// The validation rescan `seqXX_02` (ground truth public).
    Val,
    /// The test rescans `seqXX_03…` (ground truth hidden in real RIO10).
    Test,
}

impl Split {
    /// `"train"`, `"val"` or `"test"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
}

/// One scene of `metadata.json`: its reference, validation and test sequences.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneInfo {
    /// The scene name, e.g. `"seq01"` (the part of the sequence names before `_`).
    pub name: String,
    /// The training (reference) sequence, e.g. `"seq01_01"`.
    pub train: String,
    /// The validation sequence, e.g. `"seq01_02"`.
    pub val: Option<String>,
    /// The test sequences.
    pub test: Vec<String>,
}

/// One listed frame: its id and which of its files exist.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameEntry {
    /// `"seqXX_YY/frame-NNNNNN"`, the id used in prediction and ground-truth files.
    pub id: String,
    /// The frame number `NNNNNN`.
    pub index: u32,
    /// `frame-NNNNNN.color.jpg` or `.color.png`.
    pub color: Option<PathBuf>,
    /// `frame-NNNNNN.pose.txt` (camera-to-world, 4×4 row-major).
    pub pose: Option<PathBuf>,
    /// `frame-NNNNNN.rendered.depth.png` (16-bit millimetres).
    pub depth: Option<PathBuf>,
    /// `frame-NNNNNN.instances.png` (16-bit `objectId`).
    pub instances: Option<PathBuf>,
}

/// One sequence (scan) of the dataset with its listed frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    /// `"seqXX_YY"`.
    pub name: String,
    /// `"seqXX"`.
    pub scene: String,
    /// Train, val or test.
    pub split: Split,
    /// `<root>/seqXX/seqXX_YY`.
    pub dir: PathBuf,
    /// From `intrinsics.txt` (`fx fy cx cy`) and the image size from `camera.yaml` when present,
    /// else RIO10's portrait 540×960.
    pub intrinsics: Intrinsics,
    /// The frames in increasing index order.
    pub frames: Vec<FrameEntry>,
}

/// Ground-truth poses of some sequences.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroundTruth {
    /// Frame id → camera-to-world pose.
    pub poses: BTreeMap<String, Pose>,
    /// Frames listed in the dataset without a readable, valid pose (missing or malformed
    /// `pose.txt`, non-finite or singular matrix), in listing order.
    pub missing: Vec<String>,
}

/// A rigid object motion between a scene's reference scan and one rescan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectMotion {
    /// The object's instance id (`objectId`, consistent across the scans of a scene).
    pub instance: u32,
    /// `T_o`: maps the object's reference placement onto its rescan placement, world frame, metres.
    pub reference_to_rescan: DMat4,
}

/// A RIO10 dataset directory.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// The directory holding `metadata.json`.
    pub root: PathBuf,
    /// The scenes in `metadata.json` order.
    pub scenes: Vec<SceneInfo>,
    sequences: Vec<Sequence>,
    by_name: HashMap<String, usize>,
    problems: Vec<String>,
    /// Sequence → 3RScan scan id (`scan_ids.txt`), where it differs from the sequence name.
    scan_ids: BTreeMap<String, String>,
}

/// Splits `"seq01_02"` into its scene `"seq01"`; `None` for names that are not `<scene>_<n>`.
pub(crate) fn scene_name(seq: &str) -> Option<&str> {
    let (scene, rest) = seq.rsplit_once('_')?;
    let ok = !scene.is_empty()
        && !rest.is_empty()
        && seq.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    ok.then_some(scene)
}

impl Dataset {
    /// Opens a dataset: reads `metadata.json`, `intrinsics.txt` (and `camera.yaml` per sequence
    /// where present) and lists the frame files. Never decodes an image.
    ///
    /// Errors: a missing or malformed `metadata.json` (file, line and what is wrong), a malformed
    /// `intrinsics.txt` line, a malformed `camera.yaml`, a sequence named in the metadata that has
    /// neither an `intrinsics.txt` line nor a `camera.yaml`.
    pub fn open(root: impl AsRef<Path>) -> Result<Dataset> {
        let root = root.as_ref().to_path_buf();
        let mut problems = Vec::new();
        let scenes = rio10::read_metadata(&root.join("metadata.json"))?;
        let intr_path = root.join("intrinsics.txt");
        let intrinsics =
            if intr_path.exists() { rio10::read_intrinsics(&intr_path)? } else { BTreeMap::new() };
        let mut sequences = Vec::new();
        let mut by_name = HashMap::new();
        for scene in &scenes {
            let named = std::iter::once((scene.train.as_str(), Split::Train))
                .chain(scene.val.iter().map(|v| (v.as_str(), Split::Val)))
                .chain(scene.test.iter().map(|t| (t.as_str(), Split::Test)));
            for (name, split) in named {
                let mut dir = root.join(&scene.name).join(name);
                if !dir.is_dir() && root.join(name).is_dir() {
                    dir = root.join(name);
                }
                let yaml = dir.join("camera.yaml");
                let from_yaml = if yaml.is_file() { Some(rio10::read_camera_yaml(&yaml)?) } else { None };
                let k = match (intrinsics.get(name), from_yaml) {
                    (Some(&(k, _)), Some(y)) => {
                        if (k.fx - y.fx).abs() > 1e-3
                            || (k.fy - y.fy).abs() > 1e-3
                            || (k.cx - y.cx).abs() > 1e-3
                            || (k.cy - y.cy).abs() > 1e-3
                        {
                            problems.push(format!(
                                "{name}: intrinsics.txt ({} {} {} {}) and camera.yaml ({} {} {} {}) disagree; using intrinsics.txt",
                                k.fx, k.fy, k.cx, k.cy, y.fx, y.fy, y.cx, y.cy
                            ));
                        }
                        Intrinsics { width: y.width, height: y.height, ..k }
                    }
                    (Some(&(k, _)), None) => k,
                    (None, Some(y)) => y,
                    (None, None) => {
                        return Err(Error::parse(
                            &intr_path,
                            None,
                            format!(
                                "no intrinsics for sequence {name} (named in {}) and no {}",
                                root.join("metadata.json").display(),
                                yaml.display()
                            ),
                        ))
                    }
                };
                let frames = if dir.is_dir() {
                    rio10::list_frames(name, split, &dir, &mut problems)?
                } else {
                    problems.push(format!("{name}: sequence directory {} is missing", dir.display()));
                    Vec::new()
                };
                by_name.insert(name.to_string(), sequences.len());
                sequences.push(Sequence {
                    name: name.to_string(),
                    scene: scene.name.clone(),
                    split,
                    dir,
                    intrinsics: k,
                    frames,
                });
            }
        }
        for (name, (_, line)) in &intrinsics {
            if !by_name.contains_key(name) {
                problems.push(format!(
                    "{}:{line}: sequence {name} is not in metadata.json (ignored)",
                    intr_path.display()
                ));
            }
        }
        let ids_path = root.join("scan_ids.txt");
        let scan_ids = if ids_path.is_file() { rscan::read_scan_ids(&ids_path)? } else { BTreeMap::new() };
        Ok(Dataset { root, scenes, sequences, by_name, problems, scan_ids })
    }

    /// Uses the sequence → 3RScan scan id map in `path` (see [`rscan::read_scan_ids`]) instead of
    /// the dataset's `scan_ids.txt`.
    pub fn with_scan_ids(mut self, path: impl AsRef<Path>) -> Result<Dataset> {
        self.scan_ids = rscan::read_scan_ids(path.as_ref())?;
        Ok(self)
    }

    /// The 3RScan scan id of sequence `seq`: from the scan id map, else the name itself.
    pub fn scan_id<'s>(&'s self, seq: &'s str) -> &'s str {
        self.scan_ids.get(seq).map_or(seq, String::as_str)
    }

    /// Every sequence, scene by scene (train, val, test in metadata order).
    pub fn sequences(&self) -> &[Sequence] {
        &self.sequences
    }

    /// The sequence called `name` (`"seq01_02"`).
    pub fn sequence(&self, name: &str) -> Option<&Sequence> {
        self.by_name.get(name).map(|&i| &self.sequences[i])
    }

    /// The sequences of one split, in dataset order.
    pub fn split(&self, split: Split) -> Vec<&Sequence> {
        self.sequences.iter().filter(|s| s.split == split).collect()
    }

    /// The scene a sequence belongs to.
    pub fn scene_of(&self, seq: &str) -> Option<&SceneInfo> {
        let s = self.sequence(seq)?;
        self.scenes.iter().find(|sc| sc.name == s.scene)
    }

    /// The reference (training) sequence of `seq`'s scene.
    pub fn reference_of(&self, seq: &str) -> Option<&Sequence> {
        self.sequence(&self.scene_of(seq)?.train)
    }

    /// The frame with id `"seqXX_YY/frame-NNNNNN"`.
    pub fn frame(&self, id: &str) -> Option<(&Sequence, &FrameEntry)> {
        let (seq, _) = id.split_once('/')?;
        let s = self.sequence(seq)?;
        s.frames.iter().find(|f| f.id == id).map(|f| (s, f))
    }

    /// Things found while listing that did not stop it, one line each, e.g.
    /// `"seq01_02/frame-000007: pose.txt missing"`.
    pub fn problems(&self) -> &[String] {
        &self.problems
    }

    /// Ground-truth poses of `seqs`: the `GT_RIO10.txt` entry where present (and the file exists),
    /// else each listed frame's `pose.txt`. Frames with neither, or whose pose is unreadable or not
    /// a valid matrix, go to [`GroundTruth::missing`]. `GT_RIO10.txt` entries of these sequences
    /// for frames that are not listed are included too. A malformed `GT_RIO10.txt` is an error.
    pub fn ground_truth(&self, seqs: &[&Sequence]) -> Result<GroundTruth> {
        let gt_path = self.root.join("GT_RIO10.txt");
        let gt = if gt_path.is_file() { read_pose_list(&gt_path)? } else { BTreeMap::new() };
        let mut out = GroundTruth::default();
        for seq in seqs {
            for f in &seq.frames {
                if let Some(p) = gt.get(&f.id) {
                    if p.is_valid() {
                        out.poses.insert(f.id.clone(), *p);
                    } else {
                        out.missing.push(f.id.clone());
                    }
                    continue;
                }
                match seq.load_pose(f) {
                    Ok(p) if p.is_valid() => {
                        out.poses.insert(f.id.clone(), p);
                    }
                    _ => out.missing.push(f.id.clone()),
                }
            }
            let prefix = format!("{}/", seq.name);
            for (id, p) in gt.range(prefix.clone()..).take_while(|(id, _)| id.starts_with(&prefix)) {
                if !out.poses.contains_key(id) && !out.missing.contains(id) {
                    if p.is_valid() {
                        out.poses.insert(id.clone(), *p);
                    } else {
                        out.missing.push(id.clone());
                    }
                }
            }
        }
        Ok(out)
    }

    /// The rigid object motions of rescan `seq` relative to its scene's reference scan, from
    /// `<root>/3RScan.json` (`scans[].rigid[]` of the scan whose `reference` is `seq`; see
    /// [`rscan::read_rscan_json`] for the units rule), found under the sequence's
    /// [`Dataset::scan_id`]. Empty when the file is absent or does not mention `seq` (also for
    /// reference scans); an error when `seq` is mapped to an id the file does not list.
    pub fn object_motions(&self, seq: &str) -> Result<Vec<ObjectMotion>> {
        let path = self.root.join("3RScan.json");
        if !path.is_file() {
            return Ok(Vec::new());
        }
        let db = rscan::read_rscan_json(&path)?;
        let id = self.scan_id(seq);
        match db.scan(id) {
            Some(s) => Ok(s.rigid.clone()),
            None if db.references.iter().any(|r| r.id == id) => Ok(Vec::new()),
            None if self.scan_ids.contains_key(seq) => Err(Error::invalid(
                path.display().to_string(),
                format!("sequence {seq} maps to 3RScan scan {id}, which this file does not list"),
            )),
            None => Ok(Vec::new()),
        }
    }
}

impl Sequence {
    /// The frame with index `index`.
    pub fn frame(&self, index: u32) -> Option<&FrameEntry> {
        self.frames.binary_search_by_key(&index, |f| f.index).ok().map(|i| &self.frames[i])
    }

    /// Reads the frame's `pose.txt` (4 rows × 4 numbers, camera-to-world). Errors name the file
    /// and line; a missing file is an error naming the frame.
    pub fn load_pose(&self, f: &FrameEntry) -> Result<Pose> {
        let path = f.pose.as_ref().ok_or_else(|| Error::invalid(&f.id, "pose.txt missing"))?;
        rio10::read_pose_txt(path)
    }

    /// Reads the frame's `rendered.depth.png` (16-bit millimetres) into metres.
    pub fn load_depth(&self, f: &FrameEntry) -> Result<DepthImage> {
        let path = f.depth.as_ref().ok_or_else(|| Error::invalid(&f.id, "rendered.depth.png missing"))?;
        DepthImage::load_png_mm(path)
    }

    /// Reads the frame's `instances.png` (16-bit ids).
    pub fn load_instances(&self, f: &FrameEntry) -> Result<crate::image::IdImage> {
        let path = f.instances.as_ref().ok_or_else(|| Error::invalid(&f.id, "instances.png missing"))?;
        crate::image::IdImage::load_png16(path)
    }

    /// `<dir>/mesh.obj` (else `mesh.refined.v2.obj`) when it exists.
    pub fn model_path(&self) -> Option<PathBuf> {
        ["mesh.obj", "mesh.refined.v2.obj"].iter().map(|n| self.dir.join(n)).find(|p| p.is_file())
    }

    /// Loads the sequence's model (`mesh.obj` with its texture and `labels.ply`, see [`Model::load`]).
    pub fn load_model(&self) -> Result<Model> {
        let path = self.model_path().ok_or_else(|| {
            Error::invalid(self.dir.display().to_string(), format!("{}: no mesh.obj", self.name))
        })?;
        Model::load(path)
    }
}
