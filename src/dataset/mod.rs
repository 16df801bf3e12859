//! RIO10 datasets on disk (docs/formats.md (§11)): listing, intrinsics, ground truth, object motions.
//!
//! [`Dataset::open`] is lazy: it reads the small text files (`metadata.json`, `intrinsics.txt`,
//! per-sequence `camera.yaml` and `instances.txt`), lists the frame files of every sequence and
//! finds each sequence's model, but never opens an image or a mesh. Poses, depth images, instance
//! images and models are read on demand ([`Sequence::load_pose`], [`Sequence::load_depth`],
//! [`Sequence::load_instances`], [`Sequence::load_model`], [`Dataset::ground_truth`]).
//!
//! Layout: RIO10 ships three archives per scene, `seqXX.zip` (frames), `modelsXX.zip` (models) and
//! `semanticsXX.zip` (instance images and lists), each holding `seqXX_YY/` folders at its top
//! level. The repository's `docs/rio10-layout.md` gives the unpacking commands.
//!
//! ```text
//! <root>/metadata.json    [{"train": "seq01_01", "val": "seq01_02", "test": ["seq01_03", …]}, …]
//! <root>/intrinsics.txt   seqXX_YY fx fy cx cy
//! <root>/GT_RIO10.txt     seqXX_YY/frame-NNNNNN qw qx qy qz tx ty tz   (optional)
//! <root>/3RScan.json      rigid object motions (optional, see [`Dataset::object_motions`])
//! <root>/seqXX/seqXX_YY/  frame-NNNNNN.{color.jpg|color.png, pose.txt, rendered.depth.png}, camera.yaml
//!                         (seqXX.zip; the folder the public evaluation reads)
//! models:                 mesh.obj, mesh.refined.mtl, mesh.refined_0.png, labels.ply (modelsXX.zip)
//! semantics:              instances.txt, frame-NNNNNN.instances.png (semanticsXX.zip)
//! ```
//!
//! Each archive's `seqXX_YY/` folder is looked for in these places, in this order; the first that
//! holds the archive's files wins, per sequence:
//!
//! | archive | 1st (merged) | 2nd (beside) | 3rd (unzipped in `<root>` without `-d`) |
//! |---|---|---|---|
//! | frames | `<root>/seqXX/seqXX_YY/` | — | `<root>/seqXX_YY/` |
//! | models | `<root>/seqXX/seqXX_YY/` | `<root>/modelsXX/seqXX_YY/` | `<root>/seqXX_YY/` |
//! | semantics | `<root>/seqXX/seqXX_YY/` | `<root>/semanticsXX/seqXX_YY/` | `<root>/seqXX_YY/` |
//!
//! (`XX` is the scene name without its `seq` prefix.) The frames folder is the first that exists
//! ([`Sequence::dir`]); the models folder the first that holds `mesh.obj` (else
//! `mesh.refined.v2.obj`), with `labels.ply` beside it; the semantics folder the first that holds
//! `instances.txt` or a `frame-NNNNNN.instances.png`.
//!
//! Anything odd that does not prevent listing (a frame without `pose.txt`, a sequence directory
//! that is missing, no model or no instance images for a sequence, an `intrinsics.txt` line for a
//! sequence not in the metadata) is recorded in [`Dataset::problems`], naming every place looked
//! in; anything that makes the dataset unusable (unparsable metadata, a malformed intrinsics line
//! or `instances.txt`, a sequence without intrinsics) is an [`Error`] naming the file and line.

pub(crate) mod poses;
pub(crate) mod rio10;
pub(crate) mod rscan;
mod selection;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use glam::DMat4;

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::image::{png16, DepthImage};
use crate::model::Model;

pub use self::{
    poses::{write_predictions, ParseOptions, Predictions},
    rscan::{landscape_from_portrait_camera, portrait_from_landscape, read_info_txt},
    selection::Selection,
};
pub(crate) use poses::{is_frame_id, read_pose_list, LineIssue, ParseIssues, QUATERNION_NORM_TOLERANCE};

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
    /// `frame-NNNNNN.instances.png` (16-bit `objectId`), from the sequence's semantics folder
    /// (module docs).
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
    /// The frames folder: `<root>/seqXX/seqXX_YY`, else `<root>/seqXX_YY` when only that exists
    /// (the first when neither does).
    pub dir: PathBuf,
    /// From `intrinsics.txt` (`fx fy cx cy`) and the image size from `camera.yaml` when present,
    /// else RIO10's portrait 540×960.
    pub intrinsics: Intrinsics,
    /// The frames in increasing index order.
    pub frames: Vec<FrameEntry>,
    files: SequenceFiles,
}

/// Where a sequence's model and semantics files were looked for and found (module docs).
#[derive(Clone, Debug, Default, PartialEq)]
struct SequenceFiles {
    /// The dataset root: the model's files are read inside it only ([`Model::load_within`]).
    root: PathBuf,
    /// The mesh file, when found.
    model: Option<PathBuf>,
    /// The folders looked in for the model, in order (up to the one that held it).
    model_looked: Vec<PathBuf>,
    /// The semantics folder, when found.
    semantics: Option<PathBuf>,
    /// The folders looked in for semantics files, in order (up to the one that held them).
    semantics_looked: Vec<PathBuf>,
    /// `instances.txt` of the semantics folder, when present.
    instances: Option<BTreeMap<u32, String>>,
}

/// One of RIO10's three per-scene archives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Archive {
    /// `seqXX.zip`: colour, pose and rendered depth per frame.
    Frames,
    /// `modelsXX.zip`: `mesh.obj`, its material and texture, `labels.ply`.
    Models,
    /// `semanticsXX.zip`: `instances.txt` and `frame-NNNNNN.instances.png`.
    Semantics,
}

impl Archive {
    /// The places where this archive's `seq/` folder may lie under `root`, in lookup order (the
    /// table of the module docs).
    fn places(self, root: &Path, scene: &str, seq: &str) -> Vec<PathBuf> {
        let merged = root.join(scene).join(seq);
        let flat = root.join(seq);
        let number = scene.strip_prefix("seq").unwrap_or(scene);
        match self {
            Archive::Frames => vec![merged, flat],
            Archive::Models => vec![merged, root.join(format!("models{number}")).join(seq), flat],
            Archive::Semantics => vec![merged, root.join(format!("semantics{number}")).join(seq), flat],
        }
    }
}

/// The model file names looked for in a models folder, in order.
const MODEL_FILES: [&str; 2] = ["mesh.obj", "mesh.refined.v2.obj"];

/// `"A, B, C"`: the places of a problem or error message.
fn places_text(places: &[PathBuf]) -> String {
    places.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
}

/// Finds a sequence's model among `places` (the first folder holding one of [`MODEL_FILES`]).
/// Returns the mesh and the folders looked in.
fn find_model(places: Vec<PathBuf>) -> (Option<PathBuf>, Vec<PathBuf>) {
    for (i, dir) in places.iter().enumerate() {
        if let Some(mesh) = MODEL_FILES.iter().map(|n| dir.join(n)).find(|p| p.is_file()) {
            let mut looked = places;
            looked.truncate(i + 1);
            return (Some(mesh), looked);
        }
    }
    (None, places)
}

/// Something found by [`Dataset::open`] that did not stop it (a missing file or folder, a
/// disagreement between two sources), with the sequence it concerns, so that a caller can warn
/// about what its selection needs and summarise the rest.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DatasetProblem {
    /// The sequence the problem concerns (`"seq01_02"`), `None` for the dataset as a whole.
    pub sequence: Option<String>,
    /// The whole message, naming the sequence or frame itself, e.g.
    /// `"seq01_02/frame-000007: pose.txt missing"`.
    pub message: String,
}

impl DatasetProblem {
    fn new(sequence: &str, message: String) -> Self {
        DatasetProblem { sequence: Some(sequence.to_string()), message }
    }
}

impl std::fmt::Display for DatasetProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// Ground-truth poses of some sequences.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroundTruth {
    /// Frame id → camera-to-world pose.
    pub poses: BTreeMap<String, Pose>,
    /// Frames listed in the dataset without a ground-truth pose (no `pose.txt` and no
    /// `GT_RIO10.txt` line, or a `GT_RIO10.txt` line of `NaN` tokens), in listing order.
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
    problems: Vec<DatasetProblem>,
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

/// The problems of a listed sequence's model and semantics files: no model, no labels beside it,
/// no instance images for a train/val sequence (test sequences have no public instance images).
fn sequence_problems(name: &str, split: Split, files: &SequenceFiles, problems: &mut Vec<DatasetProblem>) {
    match &files.model {
        None => problems.push(DatasetProblem::new(
            name,
            format!(
                "{name}: no model ({}) in any of {}",
                MODEL_FILES.join(" or "),
                places_text(&files.model_looked)
            ),
        )),
        Some(mesh) => {
            let dir = mesh.parent().unwrap_or(Path::new("."));
            if !crate::model::LABEL_FILES.iter().any(|n| dir.join(n).is_file()) {
                problems.push(DatasetProblem::new(
                    name,
                    format!(
                        "{name}: no instance labels ({}) beside {}; the model loads without objectId",
                        crate::model::LABEL_FILES.join(" or "),
                        mesh.display()
                    ),
                ));
            }
        }
    }
    if split != Split::Test && files.semantics.is_none() {
        problems.push(DatasetProblem::new(
            name,
            format!(
                "{name}: no instance images (frame-NNNNNN.instances.png) or instances.txt in any of {}",
                places_text(&files.semantics_looked)
            ),
        ));
    }
}

impl Dataset {
    /// Opens a dataset: reads `metadata.json`, `intrinsics.txt` (and `camera.yaml` and
    /// `instances.txt` per sequence where present), lists the frame files and finds each
    /// sequence's frames, models and semantics folders (module docs). Never decodes an image or a
    /// mesh. What is missing goes to [`Dataset::problems`], naming every place looked in.
    ///
    /// Errors: a missing or malformed `metadata.json` (file, line and what is wrong), a malformed
    /// `intrinsics.txt` line, a malformed `camera.yaml` or `instances.txt`, a sequence named in the
    /// metadata that has neither an `intrinsics.txt` line nor a `camera.yaml`.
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
                let frame_places = Archive::Frames.places(&root, &scene.name, name);
                let dir = frame_places.iter().find(|d| d.is_dir()).unwrap_or(&frame_places[0]).clone();
                let yaml = dir.join("camera.yaml");
                let from_yaml = if yaml.is_file() { Some(rio10::read_camera_yaml(&yaml)?) } else { None };
                let k = match (intrinsics.get(name), from_yaml) {
                    (Some(&(k, _)), Some(y)) => {
                        if (k.fx - y.fx).abs() > 1e-3
                            || (k.fy - y.fy).abs() > 1e-3
                            || (k.cx - y.cx).abs() > 1e-3
                            || (k.cy - y.cy).abs() > 1e-3
                        {
                            problems.push(DatasetProblem::new(
                                name,
                                format!(
                                    "{name}: intrinsics.txt ({} {} {} {}) and camera.yaml ({} {} {} {}) disagree; using intrinsics.txt",
                                    k.fx, k.fy, k.cx, k.cy, y.fx, y.fy, y.cx, y.cy
                                ),
                            ));
                        }
                        Intrinsics { width: y.width, height: y.height, ..k }
                    }
                    (Some(&(k, _)), None) => k,
                    (None, Some(y)) => y,
                    (None, None) => {
                        return Err(Error::invalid(
                            intr_path.display().to_string(),
                            format!(
                                "no intrinsics for sequence {name} (named in {}) and no {}",
                                root.join("metadata.json").display(),
                                yaml.display()
                            ),
                        ))
                    }
                };
                let semantics_places = Archive::Semantics.places(&root, &scene.name, name);
                let (model, model_looked) = find_model(Archive::Models.places(&root, &scene.name, name));
                let mut files = SequenceFiles {
                    root: root.to_path_buf(),
                    model,
                    model_looked,
                    ..SequenceFiles::default()
                };
                let frames = if dir.is_dir() {
                    let listing = rio10::list_frames(name, split, &dir, &semantics_places, &mut problems)?;
                    files.semantics_looked = match listing.semantics {
                        Some(i) => semantics_places[..=i].to_vec(),
                        None => semantics_places.clone(),
                    };
                    files.semantics = listing.semantics.map(|i| semantics_places[i].clone());
                    let list = files.semantics.as_ref().map(|d| d.join("instances.txt"));
                    if let Some(list) = list.filter(|p| p.is_file()) {
                        files.instances = Some(rio10::read_instances_txt(&list)?);
                    }
                    sequence_problems(name, split, &files, &mut problems);
                    listing.frames
                } else {
                    problems.push(DatasetProblem::new(
                        name,
                        format!(
                            "{name}: sequence directory is missing (looked for {})",
                            places_text(&frame_places)
                        ),
                    ));
                    files.semantics_looked = semantics_places;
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
                    files,
                });
            }
        }
        for (name, (_, line)) in &intrinsics {
            if !by_name.contains_key(name) {
                problems.push(DatasetProblem::new(
                    name,
                    format!(
                        "{}:{line}: sequence {name} is not in metadata.json (ignored)",
                        intr_path.display()
                    ),
                ));
            }
        }
        let ids_path = root.join("scan_ids.txt");
        let scan_ids = if ids_path.is_file() { rscan::read_scan_ids(&ids_path)? } else { BTreeMap::new() };
        Ok(Dataset { root, scenes, sequences, by_name, problems, scan_ids })
    }

    /// Uses the sequence → 3RScan scan id map in `path` (see `rscan::read_scan_ids`) instead of
    /// the dataset's `scan_ids.txt`.
    pub fn with_scan_ids(mut self, path: impl AsRef<Path>) -> Result<Dataset> {
        self.scan_ids = rscan::read_scan_ids(path.as_ref())?;
        Ok(self)
    }

    /// The 3RScan scan id of sequence `seq`: from the scan id map, else the name itself.
    pub(crate) fn scan_id<'s>(&'s self, seq: &'s str) -> &'s str {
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
    pub(crate) fn scene_of(&self, seq: &str) -> Option<&SceneInfo> {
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

    /// Things found while listing that did not stop it, one per problem, each with the sequence it
    /// concerns ([`DatasetProblem`]; its `Display` is the message, e.g.
    /// `"seq01_02/frame-000007: pose.txt missing"`).
    pub fn problems(&self) -> &[DatasetProblem] {
        &self.problems
    }

    /// Ground-truth poses of `seqs`: the `GT_RIO10.txt` entry where present (and the file exists),
    /// else each listed frame's `pose.txt`. Frames with neither, or whose `GT_RIO10.txt` line says
    /// "no pose" (`NaN` tokens), go to [`GroundTruth::missing`]. `GT_RIO10.txt` entries of these
    /// sequences for frames that are not listed are included too.
    ///
    /// Errors: a malformed `GT_RIO10.txt` (read strictly: a malformed line, a frame listed twice,
    /// a non-unit quaternion; the pose-line format of docs/formats.md) or a malformed or
    /// non-rigid `pose.txt` (see [`Sequence::load_pose`]), naming the file and line: ground truth
    /// is never dropped silently.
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
                if f.pose.is_some() {
                    out.poses.insert(f.id.clone(), seq.load_pose(f)?);
                } else {
                    out.missing.push(f.id.clone());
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
    /// `<root>/3RScan.json` (`scans[].rigid[]` of the scan whose `reference` is `seq`; translations
    /// larger than 20 are taken as millimetres, per transform: docs/formats.md#3rscanjson), found under the sequence's
    /// `Dataset::scan_id`. Empty when the file is absent or does not mention `seq` (also for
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

    /// Reads the frame's `rendered.depth.png` (16-bit millimetres) into metres. The PNG header's
    /// size must be the sequence's intrinsics size (checked before anything is allocated; an
    /// [`Error::Parse`] naming the file and both sizes otherwise).
    pub fn load_depth(&self, f: &FrameEntry) -> Result<DepthImage> {
        let path = f.depth.as_ref().ok_or_else(|| Error::invalid(&f.id, "rendered.depth.png missing"))?;
        let mut buf = Vec::new();
        let k = &self.intrinsics;
        let (w, h) = png16::decode_png16_sized(path, &mut buf, Some((k.width, k.height)))?;
        Ok(png16::depth_from_be(&buf, w, h))
    }

    /// Reads the frame's `instances.png` (16-bit ids). Without one, the error names every folder
    /// looked in.
    pub fn load_instances(&self, f: &FrameEntry) -> Result<crate::image::IdImage> {
        let path = f.instances.as_ref().ok_or_else(|| {
            let stem = f.id.rsplit_once('/').map_or(f.id.as_str(), |(_, s)| s);
            Error::invalid(
                &f.id,
                format!(
                    "{stem}.instances.png missing (looked in {})",
                    places_text(&self.files.semantics_looked)
                ),
            )
        })?;
        crate::image::IdImage::load_png16(path)
    }

    /// The sequence's mesh: `mesh.obj` (else `mesh.refined.v2.obj`) in the first models folder
    /// that holds one (merged, `modelsXX/`, then `<root>/seqXX_YY/`; module docs), found by
    /// [`Dataset::open`].
    pub fn model_path(&self) -> Option<PathBuf> {
        self.files.model.clone()
    }

    /// Loads the sequence's model ([`Sequence::model_path`] with its texture and the `labels.ply`
    /// beside it, see [`Model::load`]); the files it names are read inside the dataset root only
    /// ([`Model::load_within`]). Without a model, the error names every folder looked in.
    pub fn load_model(&self) -> Result<Model> {
        let path = self.files.model.as_ref().ok_or_else(|| {
            Error::invalid(
                format!("sequence {}", self.name),
                format!(
                    "no model ({}) in any of {}",
                    MODEL_FILES.join(" or "),
                    places_text(&self.files.model_looked)
                ),
            )
        })?;
        Model::load_within(path, &self.files.root).map(|(m, _)| m)
    }

    /// The sequence's instance list (`instances.txt` in the sequence's semantics folder: instance id
    /// → label, see the module docs); `None` when the file is absent.
    pub fn instances(&self) -> Option<&BTreeMap<u32, String>> {
        self.files.instances.as_ref()
    }
}
