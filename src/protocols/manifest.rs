//! Multi-scene runs: the pseudo-ground-truth study's JSON config as a manifest, and map-free's
//! `intrinsics.txt`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::camera::Intrinsics;
use crate::error::{escaped, Error, Result};
use crate::formats::frame_key;

/// One scene of a [`Manifest`].
#[derive(Clone, Debug, PartialEq)]
pub struct ManifestScene {
    /// The scene's name (`Chess`).
    pub name: String,
    /// Its ground-truth pose file.
    pub ground_truth: PathBuf,
    /// `(method, estimate file)` pairs.
    pub estimates: Vec<(String, PathBuf)>,
    /// The scene's dataset folder (`folder`, under the manifest's `folder`), for the depth files
    /// of the DCRE.
    pub folder: Option<PathBuf>,
}

/// A multi-scene run in the format of the pseudo-ground-truth study's config
/// (`config_7scenes_sfm_pgt.json`):
/// `{"scenes": [{"name": …, "pgt": FILE, "estimates": [{"algo": …, "estimated_poses": FILE}, …]}, …]}`.
/// Relative paths are relative to the manifest's folder (the study's configs sit at the root of
/// its repository, where its script is run).
#[derive(Clone, Debug, PartialEq)]
pub struct Manifest {
    /// The manifest file.
    pub path: PathBuf,
    /// Its scenes, in file order.
    pub scenes: Vec<ManifestScene>,
    /// The RGB image width (`image_width`), for the DCRE.
    pub image_width: Option<f64>,
}

impl Manifest {
    /// Reads a manifest. Errors name the file and what is missing (`scenes[2].pgt`).
    pub fn read(path: impl AsRef<Path>) -> Result<Manifest> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| Error::parse(path, Some(e.line()), format!("not valid JSON: {e}")))?;
        let base = path.parent().unwrap_or(Path::new(""));
        let bad = |what: String| Error::parse(path, None, what);
        let scenes =
            v.get("scenes").and_then(|s| s.as_array()).ok_or_else(|| bad("no `scenes` array".into()))?;
        let dataset = v.get("folder").and_then(|f| f.as_str()).map(|f| base.join(f));
        let image_width = v.get("image_width").and_then(|w| w.as_f64());
        let mut out = Vec::with_capacity(scenes.len());
        for (i, s) in scenes.iter().enumerate() {
            let field = |k: &str| -> Result<String> {
                s.get(k)
                    .and_then(|x| x.as_str())
                    .map(str::to_string)
                    .ok_or_else(|| bad(format!("scenes[{i}].{k} is missing or not a string")))
            };
            let name = field("name")?;
            let ground_truth = base.join(field("pgt")?);
            let list = s
                .get("estimates")
                .and_then(|e| e.as_array())
                .ok_or_else(|| bad(format!("scenes[{i}].estimates is missing or not an array")))?;
            let mut estimates = Vec::with_capacity(list.len());
            for (j, e) in list.iter().enumerate() {
                let get = |k: &str| {
                    e.get(k).and_then(|x| x.as_str()).ok_or_else(|| {
                        bad(format!("scenes[{i}].estimates[{j}].{k} is missing or not a string"))
                    })
                };
                estimates.push((get("algo")?.to_string(), base.join(get("estimated_poses")?)));
            }
            if out.iter().any(|o: &ManifestScene| o.name == name) {
                return Err(bad(format!("scene `{}` is listed twice", escaped(&name))));
            }
            let folder =
                s.get("folder").and_then(|f| f.as_str()).map(|f| dataset.as_deref().unwrap_or(base).join(f));
            out.push(ManifestScene { name, ground_truth, estimates, folder });
        }
        Ok(Manifest { path: path.to_path_buf(), scenes: out, image_width })
    }

    /// The methods of every scene, in first-seen order.
    pub fn methods(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for s in &self.scenes {
            for (m, _) in &s.estimates {
                if !out.contains(m) {
                    out.push(m.clone());
                }
            }
        }
        out
    }
}

/// Reads map-free's `intrinsics.txt`: `frame_path fx fy cx cy W H` per line (`#` lines skipped),
/// keyed by [`frame_key`]. A bad line is an [`Error::Parse`] naming the file and the line.
pub fn read_mapfree_intrinsics(path: impl AsRef<Path>) -> Result<HashMap<String, Intrinsics>> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut out = HashMap::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let t: Vec<&str> = line.split_whitespace().collect();
        if t.len() != 7 {
            return Err(Error::parse(
                path,
                Some(i + 1),
                format!("expected 7 fields (frame fx fy cx cy W H), found {}", t.len()),
            ));
        }
        let mut v = [0.0; 6];
        for (k, tok) in t[1..].iter().enumerate() {
            v[k] = tok.parse().map_err(|_| {
                Error::parse(path, Some(i + 1), format!("`{}` is not a number", escaped(tok)))
            })?;
        }
        let size = |x: f64| (x.fract() == 0.0 && x >= 1.0 && x <= u32::MAX as f64).then_some(x as u32);
        let (Some(w), Some(h)) = (size(v[4]), size(v[5])) else {
            return Err(Error::parse(path, Some(i + 1), "the image size W H must be positive integers"));
        };
        let k = Intrinsics::new(v[0], v[1], v[2], v[3], w, h)
            .checked()
            .map_err(|m| Error::parse(path, Some(i + 1), m))?;
        out.insert(frame_key(t[0]), k);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_studys_config_shape() {
        let dir = std::env::temp_dir().join(format!("relocbench-manifest-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("config.json");
        std::fs::write(
            &path,
            r#"{"scenes": [{"name": "Chess", "pgt": "pgt/chess_test.txt",
                "estimates": [{"algo": "HLoc", "estimated_poses": "est/chess_hloc.txt"},
                              {"algo": "DSAC*", "estimated_poses": "est/chess_dsac.txt"}]},
               {"name": "Fire", "pgt": "pgt/fire_test.txt",
                "estimates": [{"algo": "DSAC*", "estimated_poses": "est/fire_dsac.txt"}]}]}"#,
        )
        .unwrap();
        let m = Manifest::read(&path).unwrap();
        assert_eq!(m.scenes.len(), 2);
        assert_eq!(m.scenes[0].ground_truth, dir.join("pgt/chess_test.txt"));
        assert_eq!(m.scenes[1].estimates[0], ("DSAC*".to_string(), dir.join("est/fire_dsac.txt")));
        assert_eq!(m.methods(), ["HLoc", "DSAC*"]);
        std::fs::write(&path, r#"{"scenes": [{"name": "Chess", "estimates": []}]}"#).unwrap();
        let e = Manifest::read(&path).unwrap_err().to_string();
        assert!(e.contains("scenes[0].pgt"), "{e}");
        std::fs::write(&path, "{\"scenes\": [\n,]}").unwrap();
        assert!(Manifest::read(&path).unwrap_err().to_string().contains("config.json:2: "));
        let k = dir.join("intrinsics.txt");
        std::fs::write(&k, "seq0/frame_00000.jpg 590.5 590.5 270 360 540 720\n").unwrap();
        let map = read_mapfree_intrinsics(&k).unwrap();
        assert_eq!(map["seq0/frame_00000"], Intrinsics::new(590.5, 590.5, 270.0, 360.0, 540, 720));
        std::fs::write(&k, "a.jpg 590 590 270 360 540\n").unwrap();
        assert!(read_mapfree_intrinsics(&k)
            .unwrap_err()
            .to_string()
            .contains("intrinsics.txt:1: expected 7"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
