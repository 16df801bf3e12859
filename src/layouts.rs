//! Ground truth from the field's dataset layouts beyond RIO10 (docs/protocols.md, "Dataset
//! layouts"): 7-Scenes, 12-Scenes, Cambridge Landmarks and map-free, each scene's frames as a
//! [`PoseFile`] of camera-to-world poses in the dataset's order, with the depth files and
//! intrinsics where the layout has them.
//!
//! | layout | scene folder | ground truth | names |
//! |---|---|---|---|
//! | [`Layout::SevenScenes`] | `<scene>/seq-XX/frame-NNNNNN.{color.png,depth.png,pose.txt}`, `TrainSplit.txt`, `TestSplit.txt` | `pose.txt`: 4×4 camera-to-world | `seq-XX/frame-NNNNNN.color.png` |
//! | [`Layout::TwelveScenes`] | `<scene>/data/frame-NNNNNN.{color.jpg,depth.png,pose.txt}`, `split.txt`, `info.txt` | `pose.txt`; a pose with `inf`/`nan` entries is "no ground truth" (skipped, counted) | `frame-NNNNNN.color.jpg` |
//! | [`Layout::Cambridge`] | `<scene>/dataset_{train,test}.txt` | [`PoseFormat::Cambridge`] | as in the file (`seqN/frameNNNNN.png`) |
//! | [`Layout::Mapfree`] | `<split>/<scene>/{poses.txt,intrinsics.txt}` | [`PoseFormat::Mapfree`] | as in the file (`seq1/frame_NNNNN.jpg`) |
//!
//! 12-Scenes' split is the one of its `split.txt` (first line `sequence0 [frames=N] …`): the
//! first `N` frames of `data/` in name order are the test frames, the others the training frames,
//! as DSAC*'s `setup_12scenes.py` splits them (frames with an invalid pose are skipped after the
//! split, not before). Without `split.txt` every frame is a test frame and there are no training
//! frames. Its `info.txt` gives the colour camera (`m_calibrationColorIntrinsic`, `m_colorWidth`,
//! `m_colorHeight`): every frame's intrinsics, and the focal length of the pgt DCRE,
//! `(f_x + f_y) / 2` as that script computes it.
//!
//! A root that is itself a scene folder is one scene; otherwise every sub-folder that is a scene
//! of the layout is one, in name order.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::camera::Intrinsics;
use crate::dataset::{ParseIssues, ParseOptions};
use crate::error::{escaped, Error, Result};
use crate::formats::{frame_key, PoseEntry, PoseFile, PoseFormat};

/// A dataset layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Microsoft 7-Scenes.
    SevenScenes,
    /// Stanford 12-Scenes.
    TwelveScenes,
    /// Cambridge Landmarks.
    Cambridge,
    /// Niantic map-free (one split folder).
    Mapfree,
}

impl Layout {
    /// Every layout.
    pub const ALL: [Layout; 4] =
        [Layout::SevenScenes, Layout::TwelveScenes, Layout::Cambridge, Layout::Mapfree];

    /// The command-line name (`7scenes`, `12scenes`, `cambridge`, `mapfree`).
    pub fn name(self) -> &'static str {
        match self {
            Layout::SevenScenes => "7scenes",
            Layout::TwelveScenes => "12scenes",
            Layout::Cambridge => "cambridge",
            Layout::Mapfree => "mapfree",
        }
    }

    /// The layout called `name`.
    pub fn from_name(name: &str) -> Option<Layout> {
        Layout::ALL.into_iter().find(|l| l.name() == name)
    }

    fn is_scene(self, dir: &Path) -> bool {
        match self {
            Layout::SevenScenes => {
                dir.join("TestSplit.txt").is_file() || dir.join("TrainSplit.txt").is_file()
            }
            Layout::TwelveScenes => dir.join("data").is_dir(),
            Layout::Cambridge => {
                dir.join("dataset_test.txt").is_file() || dir.join("dataset_train.txt").is_file()
            }
            Layout::Mapfree => dir.join("poses.txt").is_file(),
        }
    }
}

/// Which frames of a scene: the test (query) frames or the training (mapping) frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LayoutSplit {
    /// `TestSplit.txt`, `dataset_test.txt`, the first frames of 12-Scenes' `split.txt`; map-free:
    /// every frame of the folder.
    #[default]
    Test,
    /// `TrainSplit.txt`, `dataset_train.txt`, the other frames of 12-Scenes' `split.txt`.
    Train,
}

/// One scene of a layout.
#[derive(Clone, Debug, PartialEq)]
pub struct LayoutScene {
    /// The scene's folder name.
    pub name: String,
    /// Its folder.
    pub dir: PathBuf,
    /// Its ground truth (camera-to-world), in the dataset's order.
    pub ground_truth: PoseFile,
    /// Depth files by [`frame_key`] (7-Scenes, 12-Scenes: 16-bit millimetres; 7-Scenes marks
    /// invalid pixels 65535).
    pub depth: HashMap<String, PathBuf>,
    /// Intrinsics by [`frame_key`] (map-free's `intrinsics.txt`, 12-Scenes' `info.txt`).
    pub intrinsics: HashMap<String, Intrinsics>,
    /// Frames without ground truth (12-Scenes' `inf` poses), skipped.
    pub skipped: Vec<String>,
}

/// Opens the scenes of `layout` under `root`.
///
/// Errors: a root with no scene of the layout, a malformed split file or pose file (naming the
/// file and the line), a split naming a sequence folder that does not exist.
pub fn open_layout(layout: Layout, root: impl AsRef<Path>, split: LayoutSplit) -> Result<Vec<LayoutScene>> {
    let root = root.as_ref();
    let dirs: Vec<PathBuf> = if layout.is_scene(root) {
        vec![root.to_path_buf()]
    } else {
        let mut d: Vec<PathBuf> = std::fs::read_dir(root)
            .map_err(|e| Error::io(root, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir() && layout.is_scene(p))
            .collect();
        d.sort();
        d
    };
    if dirs.is_empty() {
        return Err(Error::invalid(
            root.display().to_string(),
            format!("holds no {} scene (and is not one)", layout.name()),
        ));
    }
    dirs.iter().map(|d| open_scene(layout, d, split)).collect()
}

fn scene_name(dir: &Path) -> String {
    dir.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| dir.display().to_string())
}

fn open_scene(layout: Layout, dir: &Path, split: LayoutSplit) -> Result<LayoutScene> {
    let mut scene = LayoutScene {
        name: scene_name(dir),
        dir: dir.to_path_buf(),
        ground_truth: PoseFile {
            format: PoseFormat::Rio10,
            path: dir.to_path_buf(),
            entries: Vec::new(),
            issues: ParseIssues::default(),
        },
        depth: HashMap::new(),
        intrinsics: HashMap::new(),
        skipped: Vec::new(),
    };
    match layout {
        Layout::SevenScenes => {
            let file = dir.join(if split == LayoutSplit::Test { "TestSplit.txt" } else { "TrainSplit.txt" });
            let text = std::fs::read_to_string(&file).map_err(|e| Error::io(&file, e))?;
            for (i, raw) in text.lines().enumerate() {
                let line = raw.trim();
                if line.is_empty() {
                    continue;
                }
                let n = line
                    .to_ascii_lowercase()
                    .strip_prefix("sequence")
                    .and_then(|d| d.trim().parse::<u32>().ok())
                    .ok_or_else(|| {
                        Error::parse(
                            &file,
                            Some(i + 1),
                            format!("expected `sequenceN`, found `{}`", escaped(line)),
                        )
                    })?;
                let seq = format!("seq-{n:02}");
                if !dir.join(&seq).is_dir() {
                    return Err(Error::parse(
                        &file,
                        Some(i + 1),
                        format!(
                            "`{}` names the folder {seq}, which {} does not hold",
                            escaped(line),
                            dir.display()
                        ),
                    ));
                }
                read_frames(&mut scene, &dir.join(&seq), &format!("{seq}/"), "color.png", false, ..)?;
            }
        }
        Layout::TwelveScenes => {
            let range = twelve_scenes_split(dir, split)?;
            read_frames(&mut scene, &dir.join("data"), "", "color.jpg", true, range)?;
            let info = dir.join("info.txt");
            if info.is_file() {
                let k = twelve_scenes_intrinsics(&info)?;
                for e in &mut scene.ground_truth.entries {
                    e.focal = Some((k.fx + k.fy) / 2.0);
                    scene.intrinsics.insert(frame_key(&e.name), k);
                }
            }
        }
        Layout::Cambridge => {
            let file =
                dir.join(if split == LayoutSplit::Test { "dataset_test.txt" } else { "dataset_train.txt" });
            scene.ground_truth = PoseFile::read(&file, PoseFormat::Cambridge, ParseOptions::default())?;
        }
        Layout::Mapfree => {
            scene.ground_truth =
                PoseFile::read(dir.join("poses.txt"), PoseFormat::Mapfree, ParseOptions::default())?;
            let k = dir.join("intrinsics.txt");
            if k.is_file() {
                scene.intrinsics = crate::protocols::read_mapfree_intrinsics(&k)?;
            }
        }
    }
    Ok(scene)
}

/// The frame indices (in name order) of 12-Scenes' `split` of the scene in `dir`.
fn twelve_scenes_split(dir: &Path, split: LayoutSplit) -> Result<std::ops::Range<usize>> {
    let file = dir.join("split.txt");
    if !file.is_file() {
        return match split {
            LayoutSplit::Test => Ok(0..usize::MAX),
            LayoutSplit::Train => Err(Error::invalid(
                file.display().to_string(),
                "is missing: without it every frame is a test frame and there are no training frames",
            )),
        };
    }
    let text = std::fs::read_to_string(&file).map_err(|e| Error::io(&file, e))?;
    let first = text.lines().next().unwrap_or("");
    let n = first
        .split_whitespace()
        .find_map(|t| t.strip_prefix("[frames=").and_then(|t| t.strip_suffix(']')))
        .and_then(|t| t.parse::<usize>().ok())
        .ok_or_else(|| {
            Error::parse(
                &file,
                Some(1),
                format!("expected `sequence0 [frames=N] …`, found `{}`", escaped(first)),
            )
        })?;
    Ok(match split {
        LayoutSplit::Test => 0..n,
        LayoutSplit::Train => n..usize::MAX,
    })
}

/// The colour camera of a 12-Scenes `info.txt`: `m_calibrationColorIntrinsic` (a row-major 4×4
/// matrix: `f_x 0 c_x 0 0 f_y c_y 0 …`), `m_colorWidth`, `m_colorHeight`.
fn twelve_scenes_intrinsics(file: &Path) -> Result<Intrinsics> {
    let text = std::fs::read_to_string(file).map_err(|e| Error::io(file, e))?;
    let mut values: HashMap<&str, (usize, &str)> = HashMap::new();
    for (i, line) in text.lines().enumerate() {
        if let Some((key, value)) = line.split_once('=') {
            values.insert(key.trim(), (i + 1, value.trim()));
        }
    }
    let get = |key: &str| {
        values
            .get(key)
            .copied()
            .ok_or_else(|| Error::invalid(file.display().to_string(), format!("no `{key} = …` line")))
    };
    let (line, k) = get("m_calibrationColorIntrinsic")?;
    let m: Vec<f64> =
        k.split_whitespace().map(str::parse).collect::<std::result::Result<_, _>>().map_err(|_| {
            Error::parse(
                file,
                Some(line),
                format!("m_calibrationColorIntrinsic: expected 16 numbers, found `{}`", escaped(k)),
            )
        })?;
    let size = |key: &str| -> Result<u32> {
        let (line, v) = get(key)?;
        v.parse().map_err(|_| {
            Error::parse(
                file,
                Some(line),
                format!("{key}: expected a positive integer, found `{}`", escaped(v)),
            )
        })
    };
    let (width, height) = (size("m_colorWidth")?, size("m_colorHeight")?);
    let valid = m.len() == 16 && m[0] > 0.0 && m[5] > 0.0 && m.iter().all(|v| v.is_finite());
    if !valid || width == 0 || height == 0 {
        return Err(Error::parse(
            file,
            Some(line),
            "m_calibrationColorIntrinsic: expected 16 finite numbers with f_x, f_y > 0 and a non-zero image size",
        ));
    }
    Ok(Intrinsics { fx: m[0], fy: m[5], cx: m[2], cy: m[6], width, height })
}

/// The `frame-NNNNNN.pose.txt` files of `seq_dir` in frame order, as entries named
/// `<prefix>frame-NNNNNN.<color>`, with their depth files; only the frames whose index in that
/// order lies in `range`. With `allow_invalid`, a pose with non-finite entries is a skipped frame.
fn read_frames(
    scene: &mut LayoutScene,
    seq_dir: &Path,
    prefix: &str,
    color: &str,
    allow_invalid: bool,
    range: impl std::ops::RangeBounds<usize>,
) -> Result<()> {
    let listing = std::fs::read_dir(seq_dir).map_err(|e| Error::io(seq_dir, e))?;
    let mut stems: Vec<String> = listing
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().to_str().and_then(|n| n.strip_suffix(".pose.txt")).map(str::to_string))
        .filter(|s| s.starts_with("frame-"))
        .collect();
    stems.sort();
    for (_, stem) in stems.into_iter().enumerate().filter(|(i, _)| range.contains(i)) {
        let pose_path = seq_dir.join(format!("{stem}.pose.txt"));
        let name = format!("{prefix}{stem}.{color}");
        if allow_invalid {
            let text = std::fs::read_to_string(&pose_path).map_err(|e| Error::io(&pose_path, e))?;
            let lower = text.to_ascii_lowercase();
            if lower.contains("inf") || lower.contains("nan") {
                scene.skipped.push(name);
                continue;
            }
        }
        let pose = crate::dataset::rio10::read_pose_txt(&pose_path)?;
        let depth = seq_dir.join(format!("{stem}.depth.png"));
        if depth.is_file() {
            scene.depth.insert(frame_key(&name), depth);
        }
        scene.ground_truth.entries.push(PoseEntry::new(name, Some(pose)));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Pose;
    use glam::{DQuat, DVec3};

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("relocbench-layout-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn pose_txt(p: &Pose) -> String {
        let m = p.world_from_camera.transpose().to_cols_array();
        (0..4)
            .map(|r| {
                format!("{:e}\t{:e}\t{:e}\t{:e}\t\n", m[4 * r], m[4 * r + 1], m[4 * r + 2], m[4 * r + 3])
            })
            .collect()
    }

    #[test]
    fn seven_scenes_reads_the_split_and_the_poses() {
        let root = tmp("7s");
        let chess = root.join("chess");
        for seq in ["seq-01", "seq-03"] {
            std::fs::create_dir_all(chess.join(seq)).unwrap();
            for i in 0..2 {
                let p = Pose::from_quat_translation(
                    DQuat::from_rotation_y(0.1 * i as f64),
                    DVec3::new(i as f64, 0.0, 1.0),
                );
                std::fs::write(chess.join(seq).join(format!("frame-{i:06}.pose.txt")), pose_txt(&p)).unwrap();
                std::fs::write(chess.join(seq).join(format!("frame-{i:06}.depth.png")), b"").unwrap();
            }
        }
        std::fs::write(chess.join("TestSplit.txt"), "sequence3\n").unwrap();
        std::fs::write(chess.join("TrainSplit.txt"), "Sequence1\n\n").unwrap();
        let scenes = open_layout(Layout::SevenScenes, &root, LayoutSplit::Test).unwrap();
        assert_eq!(scenes.len(), 1);
        let s = &scenes[0];
        assert_eq!(s.name, "chess");
        let names: Vec<&str> = s.ground_truth.entries.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["seq-03/frame-000000.color.png", "seq-03/frame-000001.color.png"]);
        assert_eq!(s.ground_truth.entries[1].pose.unwrap().center(), DVec3::new(1.0, 0.0, 1.0));
        assert!(s.depth.contains_key("seq-03/frame-000001"));
        let train = open_layout(Layout::SevenScenes, &chess, LayoutSplit::Train).unwrap();
        assert_eq!(train[0].ground_truth.entries[0].name, "seq-01/frame-000000.color.png");
        std::fs::write(chess.join("TestSplit.txt"), "sequence3\nseq4\n").unwrap();
        let e = open_layout(Layout::SevenScenes, &root, LayoutSplit::Test).unwrap_err().to_string();
        assert!(e.contains("TestSplit.txt:2: expected `sequenceN`"), "{e}");
        // A sequence the split names but the scene does not hold: the split's file and line.
        std::fs::write(chess.join("TestSplit.txt"), "sequence3\nsequence9\n").unwrap();
        let e = open_layout(Layout::SevenScenes, &root, LayoutSplit::Test).unwrap_err().to_string();
        assert!(e.contains("TestSplit.txt:2: `sequence9` names the folder seq-09"), "{e}");
        let e = open_layout(Layout::Cambridge, &root, LayoutSplit::Test).unwrap_err().to_string();
        assert!(e.contains("holds no cambridge scene"), "{e}");
        std::fs::remove_dir_all(&root).ok();
    }

    #[test]
    fn twelve_scenes_skips_inf_poses() {
        let root = tmp("12s");
        let data = root.join("apt1_kitchen/data");
        std::fs::create_dir_all(&data).unwrap();
        std::fs::write(data.join("frame-000000.pose.txt"), pose_txt(&Pose::IDENTITY)).unwrap();
        std::fs::write(
            data.join("frame-000001.pose.txt"),
            "-inf -inf -inf -inf\n-inf -inf -inf -inf\n-inf -inf -inf -inf\n-inf -inf -inf -inf\n",
        )
        .unwrap();
        let s = &open_layout(Layout::TwelveScenes, &root, LayoutSplit::Test).unwrap()[0];
        assert_eq!(s.ground_truth.entries.len(), 1);
        assert_eq!(s.ground_truth.entries[0].name, "frame-000000.color.jpg");
        assert_eq!(s.skipped, ["frame-000001.color.jpg"]);
        std::fs::write(data.join("frame-000002.pose.txt"), "1 0 0 0\n0 1 0 0\n0 0 1 0\n").unwrap();
        let e = open_layout(Layout::TwelveScenes, &root, LayoutSplit::Test).unwrap_err().to_string();
        assert!(e.contains("frame-000002.pose.txt:4: expected 4 rows"), "{e}");
        std::fs::remove_dir_all(&root).ok();
    }

    #[test]
    fn twelve_scenes_split_and_info() {
        let root = tmp("12split");
        let scene = root.join("apt2_bed");
        let data = scene.join("data");
        std::fs::create_dir_all(&data).unwrap();
        for i in 0..5 {
            let p = if i == 1 { "inf inf inf inf\n".repeat(4) } else { pose_txt(&Pose::IDENTITY) };
            std::fs::write(data.join(format!("frame-{i:06}.pose.txt")), p).unwrap();
        }
        std::fs::write(scene.join("split.txt"), "sequence0 [frames=3]  [start=0 ; end=2]\n").unwrap();
        let info = "m_versionNumber = 4\nm_sensorName = StructureSensor\nm_colorWidth = 1296\n\
                    m_colorHeight = 968\nm_depthWidth = 640\nm_depthHeight = 480\nm_depthShift = 1000\n\
                    m_calibrationColorIntrinsic = 1170.19 0 647.75 0 0 1170.5 483.75 0 0 0 1 0 0 0 0 1 \n";
        std::fs::write(scene.join("info.txt"), info).unwrap();
        let names = |split| {
            let s = open_layout(Layout::TwelveScenes, &root, split).unwrap().remove(0);
            let n: Vec<String> = s.ground_truth.entries.iter().map(|e| e.name.clone()).collect();
            (n, s)
        };
        // The first three frames by name are the test frames; frame 1's invalid pose is skipped
        // after the split.
        let (test, s) = names(LayoutSplit::Test);
        assert_eq!(test, ["frame-000000.color.jpg", "frame-000002.color.jpg"]);
        assert_eq!(s.skipped, ["frame-000001.color.jpg"]);
        assert_eq!(s.ground_truth.entries[0].focal, Some((1170.19 + 1170.5) / 2.0));
        let k = s.intrinsics["frame-000002"];
        assert_eq!((k.fx, k.fy, k.cx, k.cy, k.width, k.height), (1170.19, 1170.5, 647.75, 483.75, 1296, 968));
        let (train, _) = names(LayoutSplit::Train);
        assert_eq!(train, ["frame-000003.color.jpg", "frame-000004.color.jpg"]);
        // Negative controls: a malformed split and a malformed intrinsic line name file and line.
        std::fs::write(scene.join("split.txt"), "sequence0 frames=3\n").unwrap();
        let e = open_layout(Layout::TwelveScenes, &root, LayoutSplit::Test).unwrap_err().to_string();
        assert!(e.contains("split.txt:1: expected `sequence0 [frames=N]"), "{e}");
        std::fs::remove_file(scene.join("split.txt")).unwrap();
        assert_eq!(names(LayoutSplit::Test).0.len(), 4);
        let e = open_layout(Layout::TwelveScenes, &root, LayoutSplit::Train).unwrap_err().to_string();
        assert!(e.contains("split.txt: is missing"), "{e}");
        std::fs::write(scene.join("info.txt"), info.replace("1170.5 483.75", "x 483.75")).unwrap();
        let e = open_layout(Layout::TwelveScenes, &root, LayoutSplit::Test).unwrap_err().to_string();
        assert!(e.contains("info.txt:8: m_calibrationColorIntrinsic: expected 16 numbers"), "{e}");
        // A missing key is about the whole file: Error::Invalid naming it.
        std::fs::write(scene.join("info.txt"), info.replace("m_colorWidth = 1296\n", "")).unwrap();
        let e = open_layout(Layout::TwelveScenes, &root, LayoutSplit::Test).unwrap_err();
        assert!(matches!(e, Error::Invalid { .. }), "{e:?}");
        assert!(e.to_string().contains("info.txt: no `m_colorWidth = …` line"), "{e}");
        // A huge token is quoted cut, with its length.
        let long = "x".repeat(100_000);
        std::fs::write(scene.join("info.txt"), info.replace("1170.5 483.75", &long)).unwrap();
        let e = open_layout(Layout::TwelveScenes, &root, LayoutSplit::Test).unwrap_err().to_string();
        assert!(e.len() < 600 && e.contains("bytes in all)"), "{}", e.len());
        std::fs::remove_dir_all(&root).ok();
    }

    #[test]
    fn mapfree_and_cambridge_scenes() {
        let root = tmp("mf");
        let s = root.join("s00460");
        std::fs::create_dir_all(&s).unwrap();
        std::fs::write(s.join("poses.txt"), "seq1/frame_00000.jpg 1 0 0 0 -1 0 0\n").unwrap();
        std::fs::write(s.join("intrinsics.txt"), "seq1/frame_00000.jpg 590 590 270 360 540 720\n").unwrap();
        let scenes = open_layout(Layout::Mapfree, &root, LayoutSplit::Test).unwrap();
        assert_eq!(scenes[0].ground_truth.entries[0].pose.unwrap().center(), DVec3::new(1.0, 0.0, 0.0));
        assert_eq!(scenes[0].intrinsics["seq1/frame_00000"].width, 540);
        let c = root.join("ShopFacade");
        std::fs::create_dir_all(&c).unwrap();
        std::fs::write(c.join("dataset_test.txt"), "Visual Landmark Dataset V1\nImageFile, Camera Position [X Y Z W P Q R]\n\nseq2/frame00001.png 1 2 3 1 0 0 0\n").unwrap();
        let scenes = open_layout(Layout::Cambridge, &c, LayoutSplit::Test).unwrap();
        assert_eq!(scenes[0].ground_truth.entries[0].pose.unwrap().center(), DVec3::new(1.0, 2.0, 3.0));
        std::fs::remove_dir_all(&root).ok();
    }
}
