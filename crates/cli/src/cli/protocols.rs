//! `relocbench eval --protocol …` beyond RIO10 and `relocbench convert`: the field's pose files
//! scored with each benchmark's own protocol ([`relocbench::protocols`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use relocbench::dataset::{ParseOptions, Predictions};
use relocbench::eval::Evaluation;
use relocbench::eval::{
    protocol_plot_names, protocol_topdown, up_from_cameras, write_protocol_report, ProtocolRuns,
};
use relocbench::formats::{
    convention_warning, detect_format, frame_key, write_pose_file, PoseFile, PoseFormat,
};
use relocbench::protocols::{
    pair_scene, read_mapfree_intrinsics, score, write_tables, Manifest, MethodScores, Protocol,
    ProtocolFrame, ProtocolOptions, SceneFrames,
};
use relocbench::Pose;

use super::common::{gpu_options, lib, writing, CliResult, Failure, Ui};
use super::outputs::Claims;

/// The protocol arguments of `eval`.
#[derive(Debug, Clone)]
pub(crate) struct ProtocolArgs {
    /// `--format`: the prediction files' format (`None`: detected, else RIO10).
    pub(crate) format: Option<PoseFormat>,
    /// `--gt-format`: the ground-truth files' format (`None`: detected, else an input error).
    pub(crate) gt_format: Option<PoseFormat>,
    /// `--protocol`.
    pub(crate) protocols: Vec<Protocol>,
    /// Thresholds and policies.
    pub(crate) options: ProtocolOptions,
    /// `--latex`: also write a `.tex` table.
    pub(crate) latex: bool,
    /// `--gt`: one ground-truth file per scene (pose-only scoring without `--data`).
    pub(crate) gt: Vec<PathBuf>,
    /// `--manifest`: the pseudo-ground-truth study's JSON config.
    pub(crate) manifest: Option<PathBuf>,
    /// `--intrinsics`: map-free `intrinsics.txt` (for VCRE).
    pub(crate) intrinsics: Option<PathBuf>,
    /// `--rgb-width` was given (it overrides a manifest's `image_width` and RIO10's width).
    pub(crate) rgb_width_given: bool,
    /// `--force`: empty a non-empty `--out` no relocbench run wrote.
    pub(crate) force: bool,
    /// `--depth render`: the pgt DCRE's depth rendered from each scene's mesh.
    pub(crate) render_depth: bool,
    /// `--mesh SCENE=PATH`.
    pub(crate) meshes: Vec<(String, PathBuf)>,
    /// `--report`: also write `report.html` (tables, plots, the scenes seen from above).
    pub(crate) report: bool,
    /// Print no tables (the demo prints one line per run).
    pub(crate) quiet: bool,
}

impl Default for ProtocolArgs {
    /// RIO10 alone, as `eval` does without `--protocol`.
    fn default() -> Self {
        ProtocolArgs {
            format: None,
            gt_format: None,
            protocols: vec![Protocol::Rio10],
            options: ProtocolOptions::default(),
            latex: false,
            gt: Vec::new(),
            manifest: None,
            intrinsics: None,
            rgb_width_given: false,
            force: false,
            render_depth: false,
            meshes: Vec::new(),
            report: false,
            quiet: false,
        }
    }
}

impl ProtocolArgs {
    /// Whether RIO10's own evaluation runs.
    pub(crate) fn wants_rio10(&self) -> bool {
        self.protocols.contains(&Protocol::Rio10)
    }

    /// Whether any other protocol runs.
    pub(crate) fn wants_others(&self) -> bool {
        self.protocols.iter().any(|p| *p != Protocol::Rio10)
    }
}

/// What `--depth render` needs of a pose-only or layout run: a GPU, and the meshes.
struct DepthRender<'a> {
    gpu: relocbench::Gpu,
    args: &'a ProtocolArgs,
    out: PathBuf,
}

impl<'a> DepthRender<'a> {
    /// `Some` when the run renders depth: `--depth render` with a DCRE error (`--pgt-error
    /// dcre_max|dcre_mean`) and the pgt protocol; a warning when `--depth render` has nothing to do.
    fn new(ui: &Ui, args: &'a ProtocolArgs, out: &Path) -> CliResult<Option<DepthRender<'a>>> {
        if !args.render_depth {
            return Ok(None);
        }
        let dcre = args.options.pgt_error != relocbench::protocols::PgtError::Pose
            && args.protocols.contains(&Protocol::Pgt);
        if !dcre {
            ui.warn("--depth render: only the pgt DCRE (--protocol pgt --pgt-error dcre_max|dcre_mean) uses depth; nothing rendered");
            return Ok(None);
        }
        let gpu = lib(relocbench::Gpu::new(&super::common::gpu_options()))?;
        Ok(Some(DepthRender { gpu, args, out: out.to_path_buf() }))
    }

    /// The mesh of `scene` ([`scene_mesh_path`]), or an input error saying how to give one.
    fn mesh(&self, scene: &str, folder: Option<&Path>) -> CliResult<PathBuf> {
        scene_mesh_path(self.args, scene, folder).ok_or_else(|| {
            Failure::Input(format!(
                "--depth render: no mesh for scene {scene} (pass --mesh {scene}=PATH, or put mesh.obj in {})",
                folder.map(|d| d.display().to_string()).unwrap_or_else(|| "the scene's folder".into())
            ))
        })
    }

    /// Renders `scene`'s depth at every pose of `ground_truth` into `<out>/depth/<scene>/`, at the
    /// size of the scene's first depth file in `existing` (else 640 × 480); the files by frame key.
    fn render(
        &self,
        ui: &Ui,
        scene: &str,
        folder: Option<&Path>,
        ground_truth: &PoseFile,
        existing: Option<&Path>,
        rgb_width: f64,
    ) -> CliResult<HashMap<String, PathBuf>> {
        let mesh = self.mesh(scene, folder)?;
        let (model, warnings) = lib(relocbench::Model::load_with_report(&mesh))?;
        for w in warnings {
            ui.warn(format!("{}: {w}", mesh.display()));
        }
        let (width, height) = match existing {
            Some(p) => {
                let (_, w, h) = lib(relocbench::protocols::read_depth_mm(p))?;
                (w, h)
            }
            None => (640, 480),
        };
        let camera = relocbench::protocols::DepthCamera {
            width,
            height,
            rgb_width,
            focal: self.args.options.pgt_focal,
        };
        let dir = self.out.join("depth").join(scene);
        let started = std::time::Instant::now();
        let files =
            lib(relocbench::protocols::render_pgt_depth(&self.gpu, &model, ground_truth, &camera, &dir, ui))?;
        ui.note(format!(
            "{scene}: depth of {} frames rendered from {} at {width}×{height} in {:.1} s",
            files.len(),
            mesh.display(),
            started.elapsed().as_secs_f64()
        ));
        Ok(files)
    }
}

/// The format to read `path` in: `format`, else the detected one ([`detect_format`]), else
/// `fallback`; without any, an input error asking for `flag`.
pub(crate) fn resolve_format(
    path: &Path,
    format: Option<PoseFormat>,
    fallback: Option<PoseFormat>,
    flag: &str,
) -> CliResult<PoseFormat> {
    if let Some(f) = format {
        return Ok(f);
    }
    // An unreadable file: the reader names it and the cause.
    let detected = std::fs::read_to_string(path).ok().and_then(|t| detect_format(&t));
    detected.or(fallback).ok_or_else(|| {
        Failure::Input(format!(
            "{}: cannot tell its format (hloc, pgt and map-free lines look alike); pass {flag} \
             rio10|hloc|pgt|ace|kapture|mapfree|cambridge|colmap",
            path.display()
        ))
    })
}

/// Reads a pose file in the format of [`resolve_format`].
pub(crate) fn read_pose_file(
    path: &Path,
    format: Option<PoseFormat>,
    fallback: Option<PoseFormat>,
    flag: &str,
    options: ParseOptions,
) -> CliResult<PoseFile> {
    if !path.is_file() {
        // Any format's reader reports the missing or unreadable file.
        return lib(PoseFile::read(path, format.unwrap_or(PoseFormat::Hloc), options));
    }
    let format = resolve_format(path, format, fallback, flag)?;
    let file = lib(PoseFile::read(path, format, options))?;
    if let Some(first) = file.first_skipped() {
        log::warn!(
            "{}: {} malformed line(s) skipped (--lenient); the first, {first}",
            path.display(),
            file.skipped_lines()
        );
    }
    Ok(file)
}

/// The ground truth of `frames` keyed by [`frame_key`], for [`convention_warning`].
fn truth_map<'a>(frames: impl IntoIterator<Item = &'a ProtocolFrame>) -> HashMap<String, Pose> {
    frames.into_iter().map(|f| (frame_key(&f.name), f.ground_truth)).collect()
}

fn method_name(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

/// Writes `<out>/<stem>.{md,csv,json[,tex]}`, prints the Markdown.
fn finish(ui: &Ui, out: &Path, stem: &str, scores: &[MethodScores], args: &ProtocolArgs) -> CliResult {
    for s in scores {
        if s.unmatched_estimates > 0 {
            ui.warn(format!(
                "{}: {} estimates name no ground-truth frame (ignored; check the image names)",
                s.method, s.unmatched_estimates
            ));
        }
    }
    let (md, written) = writing(write_tables(out, stem, scores, &args.options, args.latex))?;
    if !args.quiet {
        print!("{}", super::text::shown(&md));
    }
    for f in &written.files {
        ui.note(format!("wrote {}", f.display()));
    }
    Ok(())
}

/// `eval --gt … | --manifest …`: pose-only scoring, no dataset. `--out` is checked first.
pub(crate) fn run_pose_only(
    ui: &Ui,
    predictions: &[PathBuf],
    out: &Path,
    lenient: bool,
    args: &ProtocolArgs,
) -> CliResult {
    let mut inputs: Vec<&Path> = predictions.iter().map(PathBuf::as_path).collect();
    inputs.extend(args.gt.iter().map(PathBuf::as_path));
    inputs.extend(args.manifest.as_deref());
    inputs.extend(args.intrinsics.as_deref());
    let mut claims = Claims::new("eval", &inputs, None);
    claims.folder(out, args.force, &table_names(args))?;
    if args.wants_rio10() {
        return Err(Failure::Input(
            "--protocol rio10 needs --data (a RIO10 dataset: its depth gives DCRE); with --gt or --manifest \
             choose among pgt, ace, hloc, mapfree, ltvl"
                .into(),
        ));
    }
    let options = ParseOptions { lenient };
    let intrinsics = args.intrinsics.as_deref().map(|p| lib(read_mapfree_intrinsics(p))).transpose()?;
    // Per method, in first-seen order: its scenes.
    let mut methods: Vec<(String, Vec<SceneFrames>)> = Vec::new();
    let mut add = |method: &str, scene: SceneFrames| match methods.iter_mut().find(|m| m.0 == method) {
        Some(m) => m.1.push(scene),
        None => methods.push((method.to_string(), vec![scene])),
    };
    // Depth: the rendered files when `--depth render` made them, else the folder's depth files.
    let score_file = |scene: &str,
                      gt: &PoseFile,
                      est_path: &Path,
                      folder: Option<&Path>,
                      rendered: Option<&HashMap<String, PathBuf>>|
     -> CliResult<SceneFrames> {
        let est = read_pose_file(est_path, args.format, None, "--format", options)?;
        let mut pairs = lib(pair_scene(scene, gt, &est, intrinsics.as_ref()))?;
        match (rendered, folder) {
            (Some(files), _) => attach_depth(&mut pairs, files),
            (None, Some(folder)) => {
                for f in &mut pairs.frames {
                    f.depth = Some(folder.join(relocbench::protocols::depth_file_of(&f.name)));
                }
            }
            (None, None) => {}
        }
        convention_warning(&est, &truth_map(&pairs.frames));
        ui.note(format!(
            "{}: {} entries ({} with a pose) against {} ground-truth frames of {scene}",
            est_path.display(),
            est.entries.len(),
            est.valid_count(),
            pairs.frames.len()
        ));
        Ok(pairs)
    };
    let mut options_used = args.options.clone();
    let render = DepthRender::new(ui, args, out)?;
    if let Some(path) = &args.manifest {
        let manifest = lib(Manifest::read(path))?;
        if let (Some(w), false) = (manifest.image_width, args.rgb_width_given) {
            options_used.pgt_rgb_width = w;
        }
        for s in &manifest.scenes {
            let gt = read_pose_file(
                &s.ground_truth,
                args.gt_format,
                None,
                "--gt-format",
                ParseOptions::default(),
            )?;
            let rendered = match &render {
                Some(r) => {
                    let existing = gt.entries.first().and_then(|e| {
                        let p = s.folder.as_ref()?.join(relocbench::protocols::depth_file_of(&e.name));
                        p.is_file().then_some(p)
                    });
                    Some(r.render(
                        ui,
                        &s.name,
                        s.folder.as_deref(),
                        &gt,
                        existing.as_deref(),
                        options_used.pgt_rgb_width,
                    )?)
                }
                None => None,
            };
            for (algo, est) in &s.estimates {
                add(algo, score_file(&s.name, &gt, est, s.folder.as_deref(), rendered.as_ref())?);
            }
        }
    } else {
        if predictions.is_empty() {
            return Err(Failure::Input("--gt needs --predictions (one file per method)".into()));
        }
        let mut seen = Vec::new();
        for gt_path in &args.gt {
            let gt = read_pose_file(gt_path, args.gt_format, None, "--gt-format", ParseOptions::default())?;
            let scene = method_name(gt_path);
            let rendered = match &render {
                Some(r) => {
                    Some(r.render(ui, &scene, gt_path.parent(), &gt, None, options_used.pgt_rgb_width)?)
                }
                None => None,
            };
            for p in predictions {
                let method = method_name(p);
                if seen.contains(&(scene.clone(), method.clone())) {
                    return Err(Failure::Input(format!(
                        "{}: method name `{method}` (the file stem) is used by two prediction files; rename one",
                        p.display()
                    )));
                }
                seen.push((scene.clone(), method.clone()));
                add(&method, score_file(&scene, &gt, p, None, rendered.as_ref())?);
            }
        }
    }
    let scores: Vec<MethodScores> =
        methods.iter().map(|(m, scenes)| score(m, scenes, &args.protocols, &options_used)).collect();
    finish(ui, out, "summary", &scores, args)?;
    if args.report {
        let scenes: Vec<Vec<SceneFrames>> = methods.into_iter().map(|(_, s)| s).collect();
        let runs = ProtocolRuns {
            protocols: &args.protocols,
            options: &options_used,
            scores: &scores,
            scenes: &scenes,
        };
        let views = protocol_topdown(&runs, |s| (up_of(s), None));
        write_report(ui, out, &runs, &views, None)?;
    }
    claims.finish()
}

/// The up direction of a scene whose world frame documents none ([`up_from_cameras`]).
fn up_of(scene: &SceneFrames) -> relocbench::glam::DVec3 {
    up_from_cameras(&scene.frames.iter().map(|f| f.ground_truth).collect::<Vec<_>>())
}

/// Writes `<out>/report.html` and its plots; prints what it wrote and how long it took.
fn write_report(
    ui: &Ui,
    out: &Path,
    runs: &ProtocolRuns,
    views: &[relocbench::eval::TopDownScene],
    gpu: Option<&relocbench::Gpu>,
) -> CliResult {
    let started = std::time::Instant::now();
    let (page, plots) = writing(write_protocol_report(out, runs, views, gpu))?;
    for f in &plots {
        ui.note(format!("wrote {}", f.display()));
    }
    ui.note(format!("wrote {} in {:.2} s", page.display(), started.elapsed().as_secs_f64()));
    Ok(())
}

/// The mesh of `scene`: `--mesh scene=PATH`, else `mesh.{obj,ply,glb,gltf}` in `folder`, the
/// first that exists.
fn scene_mesh_path(args: &ProtocolArgs, scene: &str, folder: Option<&Path>) -> Option<PathBuf> {
    if let Some((_, p)) = args.meshes.iter().find(|(s, _)| s == scene) {
        return Some(p.clone());
    }
    let folder = folder?;
    ["mesh.obj", "mesh.ply", "mesh.glb", "mesh.gltf"].iter().map(|n| folder.join(n)).find(|p| p.is_file())
}

/// A scene's mesh for the view from above ([`scene_mesh_path`]; none: `None`; one that cannot be
/// read is warned about and left out).
fn layout_mesh(ui: &Ui, args: &ProtocolArgs, scene: &str, dir: &Path) -> Option<relocbench::model::Model> {
    let path = scene_mesh_path(args, scene, Some(dir))?;
    match relocbench::model::Model::load(&path) {
        Ok(m) => Some(m),
        Err(e) => {
            ui.warn(format!("{}: not drawn in the view from above: {e}", path.display()));
            None
        }
    }
}

/// Sets each frame's depth file from `files` (keyed by [`frame_key`]; a frame without one has none).
fn attach_depth(pairs: &mut SceneFrames, files: &HashMap<String, PathBuf>) {
    for f in &mut pairs.frames {
        f.depth = files.get(&frame_key(&f.name)).cloned();
    }
}

/// The estimates of `scene` for a method given as `path`: a folder holds one file per scene
/// (`pose_<scene>.txt`, `poses_<scene>.txt`, `<scene>.txt` or `<scene>/results.txt`, the first
/// that exists; none: every frame missing); a file serves a one-scene dataset as it is, and
/// several scenes through names prefixed `<scene>/`.
fn layout_estimates(
    path: &Path,
    scene: &str,
    scenes: usize,
    format: Option<PoseFormat>,
    options: ParseOptions,
) -> CliResult<Option<PoseFile>> {
    if path.is_dir() {
        let candidates = [
            path.join(format!("pose_{scene}.txt")),
            path.join(format!("poses_{scene}.txt")),
            path.join(format!("{scene}.txt")),
            path.join(scene).join("results.txt"),
        ];
        return match candidates.iter().find(|c| c.is_file()) {
            Some(c) => read_pose_file(c, format, None, "--format", options).map(Some),
            None => Ok(None),
        };
    }
    let mut file = read_pose_file(path, format, None, "--format", options)?;
    if scenes > 1 {
        let prefix = format!("{scene}/");
        file.entries.retain(|e| e.name.starts_with(&prefix));
        for e in &mut file.entries {
            e.name = e.name[prefix.len()..].to_string();
        }
    }
    Ok(Some(file))
}

/// `eval --layout 7scenes|12scenes|cambridge|mapfree --data DIR`: the layout's scenes are the
/// ground truth ([`relocbench::layouts`]); each prediction path is one method (a folder of
/// per-scene files, a map-free submission archive, or one file). `--out` is checked first.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_layout(
    ui: &Ui,
    layout: relocbench::layouts::Layout,
    root: &Path,
    split: relocbench::layouts::LayoutSplit,
    predictions: &[PathBuf],
    out: &Path,
    lenient: bool,
    args: &ProtocolArgs,
) -> CliResult {
    let mut inputs: Vec<&Path> = predictions.iter().map(PathBuf::as_path).collect();
    inputs.extend(args.intrinsics.as_deref());
    let mut claims = Claims::new("eval", &inputs, Some(root));
    claims.folder(out, args.force, &table_names(args))?;
    if args.wants_rio10() {
        return Err(Failure::Input(format!(
            "--protocol rio10 needs a RIO10 dataset; with --layout {} choose among pgt, ace, hloc, mapfree, ltvl",
            layout.name()
        )));
    }
    let options = ParseOptions { lenient };
    let scenes = lib(relocbench::layouts::open_layout(layout, root, split))?;
    for s in &scenes {
        if !s.skipped.is_empty() {
            ui.warn(format!(
                "{}: {} frames without ground truth (inf poses) skipped",
                s.name,
                s.skipped.len()
            ));
        }
        ui.note(format!("{}: {} ground-truth frames", s.name, s.ground_truth.entries.len()));
    }
    let mut scenes = scenes;
    let mut options_used = args.options.clone();
    if let (relocbench::layouts::Layout::TwelveScenes, false) = (layout, args.rgb_width_given) {
        // The focal length of `info.txt` is the colour camera's: its width scales it to depth.
        let widths: std::collections::BTreeSet<u32> =
            scenes.iter().flat_map(|s| s.intrinsics.values().map(|k| k.width)).collect();
        match widths.len() {
            0 => {}
            1 => options_used.pgt_rgb_width = f64::from(*widths.first().expect("one")),
            _ => ui.warn(format!(
                "the scenes' info.txt give colour widths {widths:?}; the pgt DCRE uses --rgb-width {}",
                options_used.pgt_rgb_width
            )),
        }
    }
    if let Some(render) = DepthRender::new(ui, args, out)? {
        for s in &mut scenes {
            let existing = s.depth.values().min().cloned();
            s.depth = render.render(
                ui,
                &s.name,
                Some(&s.dir),
                &s.ground_truth,
                existing.as_deref(),
                options_used.pgt_rgb_width,
            )?;
        }
    }
    let mut scores = Vec::with_capacity(predictions.len());
    let mut all_frames = Vec::with_capacity(predictions.len());
    for p in predictions {
        let method = method_name(p);
        // A map-free submission archive: one `pose_<scene>.txt` per scene.
        let mut submission = if p.is_file() && relocbench::formats::is_zip(p) {
            let files = lib(relocbench::formats::read_mapfree_submission(p, options))?;
            let outside: Vec<&str> =
                files.iter().map(|f| f.0.as_str()).filter(|n| !scenes.iter().any(|s| s.name == *n)).collect();
            if !outside.is_empty() {
                ui.warn(format!(
                    "{}: estimates for {} scene(s) outside the dataset ({}), ignored",
                    p.display(),
                    outside.len(),
                    outside.join(", ")
                ));
            }
            Some(files.into_iter().collect::<HashMap<String, PoseFile>>())
        } else {
            None
        };
        let mut frames = Vec::with_capacity(scenes.len());
        for s in &scenes {
            let k = (!s.intrinsics.is_empty()).then_some(&s.intrinsics);
            let est = match &mut submission {
                Some(files) => files.remove(&s.name),
                None => layout_estimates(p, &s.name, scenes.len(), args.format, options)?,
            };
            let est = match est {
                Some(e) => e,
                None => {
                    ui.warn(format!(
                        "{}: no estimates for scene {} (every frame missing)",
                        p.display(),
                        s.name
                    ));
                    lib(PoseFile::parse("", p, PoseFormat::Hloc, options))?
                }
            };
            let mut pairs = lib(pair_scene(&s.name, &s.ground_truth, &est, k))?;
            attach_depth(&mut pairs, &s.depth);
            convention_warning(&est, &truth_map(&pairs.frames));
            frames.push(pairs);
        }
        scores.push(score(&method, &frames, &args.protocols, &options_used));
        all_frames.push(frames);
    }
    finish(ui, out, "summary", &scores, args)?;
    if args.report {
        let runs = ProtocolRuns {
            protocols: &args.protocols,
            options: &options_used,
            scores: &scores,
            scenes: &all_frames,
        };
        let mut meshes: HashMap<String, relocbench::model::Model> = HashMap::new();
        for s in &scenes {
            if let Some(m) = layout_mesh(ui, args, &s.name, &s.dir) {
                meshes.insert(s.name.clone(), m);
            }
        }
        let gpu = if meshes.is_empty() { None } else { Some(lib(relocbench::Gpu::new(&gpu_options()))?) };
        let views = protocol_topdown(&runs, |s| (up_of(s), meshes.remove(&s.scene)));
        write_report(ui, out, &runs, &views, gpu.as_ref())?;
    }
    claims.finish()
}

/// The table files a pose-only or layout run writes at the top of `--out`.
fn table_names(args: &ProtocolArgs) -> Vec<String> {
    let mut names: Vec<String> = ["summary.md", "summary.csv", "summary.json"].map(String::from).into();
    if args.latex {
        names.push("summary.tex".into());
    }
    if args.render_depth {
        names.push("depth".into());
    }
    if args.report {
        names.push("report.html".into());
        names.extend(protocol_plot_names(&args.protocols));
    }
    names
}

/// The evaluation's ground-truth frames as protocol scenes, one per sequence (intrinsics from
/// the dataset), with each method's predictions; the options with RIO10's image width.
pub(crate) struct DatasetRuns {
    pub(crate) scenes: Vec<Vec<SceneFrames>>,
    pub(crate) scores: Vec<MethodScores>,
    pub(crate) options: ProtocolOptions,
}

/// Scores the evaluation's frames with each protocol of `args` (see [`DatasetRuns`]).
pub(crate) fn score_dataset(eval: &Evaluation, preds: &[Predictions], args: &ProtocolArgs) -> DatasetRuns {
    let mut options = args.options.clone();
    if let (Some(f), false) = (eval.frames().first(), args.rgb_width_given) {
        // RIO10: depth and colour share the resolution.
        options.pgt_rgb_width = f.intrinsics.width as f64;
    }
    let mut all = Vec::with_capacity(preds.len());
    let mut scores = Vec::with_capacity(preds.len());
    for p in preds {
        let mut scenes: Vec<SceneFrames> = Vec::new();
        for f in eval.frames() {
            if scenes.last().is_none_or(|s| s.scene != f.sequence) {
                scenes.push(SceneFrames { scene: f.sequence.clone(), ..SceneFrames::default() });
            }
            let scene = scenes.last_mut().expect("pushed");
            scene.frames.push(ProtocolFrame {
                name: f.id.clone(),
                ground_truth: f.ground_truth,
                estimate: p.poses.get(&f.id).copied().flatten(),
                confidence: None,
                intrinsics: Some(f.intrinsics),
                depth: f.depth.clone(),
                focal: Some(f.intrinsics.fx),
            });
        }
        let known: std::collections::HashSet<&str> = eval.frames().iter().map(|f| f.id.as_str()).collect();
        let unmatched = p.poses.keys().filter(|k| !known.contains(k.as_str())).count();
        let mut s = score(&p.method, &scenes, &args.protocols, &options);
        // Predictions for sequences outside the selection are expected; only report them
        // when none of the method's predictions matched.
        if unmatched == p.poses.len() && !p.poses.is_empty() {
            s.unmatched_estimates = unmatched;
        }
        scores.push(s);
        all.push(scenes);
    }
    DatasetRuns { scenes: all, scores, options }
}

/// `eval --data … --protocol …` with protocols beside RIO10's: `runs` written to
/// `<out>/protocols.{md,csv,json[,tex]}` (`summary.*` stays RIO10's Table 3), or to `summary.*`
/// when RIO10 itself is not requested.
pub(crate) fn write_dataset_tables(
    ui: &Ui,
    runs: &DatasetRuns,
    out: &Path,
    args: &ProtocolArgs,
) -> CliResult {
    let stem = if args.wants_rio10() { "protocols" } else { "summary" };
    let args = ProtocolArgs { options: runs.options.clone(), ..args.clone() };
    finish(ui, out, stem, &runs.scores, &args)
}

/// The convention check of every prediction file against the evaluation's ground truth.
pub(crate) fn check_conventions(files: &[PoseFile], eval: &Evaluation) {
    let truth: HashMap<String, Pose> = eval.frames().iter().map(|f| (f.id.clone(), f.ground_truth)).collect();
    for f in files {
        convention_warning(f, &truth);
    }
}

/// The file beside a kapture trajectory file that names its images.
const KAPTURE_RECORDS: &str = "records_camera.txt";

/// `relocbench convert --from F --to G INPUT OUTPUT`. `OUTPUT` (and, for kapture, the
/// `records_camera.txt` written beside it) is claimed first: neither may be an input (a kapture
/// input's own `records_camera.txt` included).
pub(crate) fn convert(
    ui: &Ui,
    from: Option<PoseFormat>,
    to: PoseFormat,
    input: &Path,
    output: &Path,
) -> CliResult {
    // A kapture input's image names come from `records_camera.txt` beside it: an input too.
    let reads_records = match from {
        Some(f) => f == PoseFormat::Kapture,
        None => {
            input.is_file() && resolve_format(input, None, None, "--from").ok() == Some(PoseFormat::Kapture)
        }
    };
    let input_records = input.with_file_name(KAPTURE_RECORDS);
    let mut inputs = vec![input];
    if reads_records && input_records.is_file() {
        inputs.push(&input_records);
    }
    let mut claims = Claims::new("convert", &inputs, None).output_named("OUTPUT");
    if to == PoseFormat::Kapture && output.file_name().is_some_and(|n| n == KAPTURE_RECORDS) {
        return Err(Failure::Input(format!(
            "OUTPUT {}: kapture writes the image names to {KAPTURE_RECORDS} beside OUTPUT, so OUTPUT \
             cannot be named {KAPTURE_RECORDS} (it would be both files): name it e.g. trajectories.txt",
            output.display()
        )));
    }
    claims.file(output)?;
    if to == PoseFormat::Kapture {
        let records = output.with_file_name(KAPTURE_RECORDS);
        let what = format!(
            "{} (the kapture image names written beside OUTPUT {})",
            records.display(),
            output.display()
        );
        claims.file_as(&records, &what)?;
    }
    let file = read_pose_file(input, from, None, "--from", ParseOptions::default())?;
    lib(write_pose_file(output, to, &file.entries))?;
    claims.finish()?;
    ui.note(format!(
        "{} ({}, {}) → {} ({}, {}): {} entries ({} with a pose)",
        input.display(),
        file.format.name(),
        file.format.convention().name(),
        output.display(),
        to.name(),
        to.convention().name(),
        file.entries.len(),
        file.valid_count()
    ));
    Ok(())
}
