//! Hostile values in the library's readers and the report: a huge token is quoted cut (its length
//! stated) in every message and problem record; overflowing values in `stats.txt` and values
//! outside the domain of `errors.txt` are refused with file and line; a merge of statistics over a
//! selection refuses a missing row unless `stats` skips that frame; a pose the renderer cannot
//! render at is left out of the report with a warning; a dataset's model file that is a symlink
//! out of the dataset is refused. Each with a negative control.

use relocbench_test_support as common;
use relocbench_test_support::eval_data::*;

use std::path::{Path, PathBuf};

use relocbench::dataset::{Dataset, ParseOptions, Predictions, Selection, Split};
use relocbench::eval::{DepthMode, EvalFrame, EvalOptions, Evaluation, HtmlOptions};
use relocbench::formats::{PoseFile, PoseFormat};
use relocbench::glam::{DMat4, DVec3, Vec3};
use relocbench::render::{unrenderable, RenderOptions, Renderer, Targets};
use relocbench::stats::{merge_errors, merge_stats, merge_stats_complete, read_stats, write_stats, StatsRow};
use relocbench::Pose;

/// The length of the huge tokens: 1 MiB.
const BIG: usize = 1 << 20;

fn dir(name: &str) -> PathBuf {
    let d = scratch(&format!("hostile-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `msg` quotes a huge token cut: it is short and states the token's length.
fn assert_cut(msg: &str, what: &str) {
    let head: String = msg.chars().take(300).collect();
    assert!(msg.len() < 2_000, "{what}: a {} byte message: {head}", msg.len());
    assert!(msg.contains("bytes in all)"), "{what}: the length is not stated: {head}");
}

/// A short quote is in full (the negative control of [`assert_cut`]).
fn assert_whole(msg: &str, token: &str, what: &str) {
    assert!(msg.contains(&format!("`{token}`")) && !msg.contains("bytes in all"), "{what}: {msg}");
}

#[test]
fn huge_tokens_in_pose_files_are_quoted_cut() {
    let big = "A".repeat(BIG);
    let rio10 = |token: &str| {
        let text = format!("seq01_02/frame-000001 1 0 0 {token} 0 0 0\n");
        Predictions::parse(&text, "p.txt", "m", ParseOptions::default()).unwrap_err().to_string()
    };
    let e = rio10(&big);
    assert!(e.starts_with("p.txt:1: field qz is not a number"), "{}", &e[..80]);
    assert_cut(&e, "rio10 number");
    assert_whole(&rio10("x1"), "x1", "rio10 number");
    let e = Predictions::parse(&format!("{big} 1 0 0 0 0 0 0\n"), "p.txt", "m", ParseOptions::default())
        .unwrap_err()
        .to_string();
    assert_cut(&e, "rio10 frame id");

    let hloc = |line: &str| PoseFile::parse(line, "h.txt", PoseFormat::Hloc, ParseOptions::default());
    let e = hloc(&format!("img.jpg 1 0 0 {big} 0 0 0\n")).unwrap_err().to_string();
    assert!(e.starts_with("h.txt:1:"), "{}", &e[..80]);
    assert_cut(&e, "hloc number");
    assert_whole(&hloc("img.jpg 1 0 0 y2 0 0 0\n").unwrap_err().to_string(), "y2", "hloc number");
    // The image name of a line that does not name a RIO10 frame.
    let file = hloc(&format!("{big}.jpg 1 0 0 0 0 0 0\n")).unwrap();
    let e = file.to_predictions("m").unwrap_err().to_string();
    assert!(e.starts_with("h.txt:1:"), "{}", &e[..80]);
    assert_cut(&e, "hloc name");
    let e = hloc("short.jpg 1 0 0 0 0 0 0\n").unwrap().to_predictions("m").unwrap_err().to_string();
    assert_whole(&e, "short.jpg", "hloc name");
}

const HEADER: &str = "frame\tNSSD\tNCCOEFF\tSemanticChange\tGeometricChange\tVoL\tContext\tPoseNovelity\n";

fn stats_line(frame: &str, geometric: &str) -> String {
    format!("{frame}\t0.5\t0.25\tnan\t{geometric}\t1\t2\t4\n")
}

#[test]
fn huge_tokens_in_stats_and_errors_files_are_quoted_cut() {
    let d = dir("quote-stats");
    let big = "A".repeat(BIG);
    let read = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        read_stats(&p).unwrap_err().to_string()
    };
    let value = |v: &str| read("v.txt", &format!("{HEADER}{}", stats_line("seq01_02/frame-000000", v)));
    let e = value(&big);
    assert!(e.contains("v.txt:2") && e.contains("GeometricChange"), "{}", &e[..200]);
    assert_cut(&e, "stats value");
    assert_whole(&value("z3"), "z3", "stats value");
    let e = read("h.txt", &HEADER.replace("VoL", &big));
    assert!(e.contains("h.txt:1") && e.contains("unknown header column"), "{}", &e[..200]);
    assert_cut(&e, "stats header");
    let frame = format!("seq01_02/frame-{big}");
    let e = read("f.txt", &format!("{HEADER}{}{}", stats_line(&frame, "3"), stats_line(&frame, "3")));
    assert!(e.contains("f.txt:3") && e.contains("already appeared on line 2"), "{}", &e[..200]);
    assert_cut(&e, "stats frame id");

    let merge = |line: &str| {
        let p = d.join("errors.txt");
        std::fs::write(&p, format!("{line}\n")).unwrap();
        merge_errors(&[&p], &d.join("merged.txt")).unwrap_err().to_string()
    };
    let e = merge(&format!("seq01_02/frame-000001 0.1 {big} 0.5"));
    assert!(e.contains("errors.txt:1") && e.contains("Δθ"), "{}", &e[..200]);
    assert_cut(&e, "errors.txt number");
    assert_whole(&merge("seq01_02/frame-000001 0.1 w4 0.5"), "w4", "errors.txt number");
    assert_cut(&merge(&format!("{big} 0.1 1 0.5")), "errors.txt frame id");
    assert_cut(&merge(&format!("{big} 0.1")), "errors.txt line");
}

/// One escaping function: a control character is written `\u{001b}` once (no `\\u`, no Debug
/// quoting), in the merge readers as in the pose readers.
#[test]
fn control_characters_are_escaped_once_in_merge_messages() {
    let d = dir("escape-merge");
    let p = d.join("errors.txt");
    std::fs::write(&p, "hello\u{1b}[2J world\n").unwrap();
    let e = merge_errors(&[&p], &d.join("m.txt")).unwrap_err().to_string();
    assert!(e.contains("hello\\u{001b}[2J") && !e.contains("\\\\u") && !e.contains('\u{1b}'), "{e}");
    let s = d.join("stats.txt");
    std::fs::write(&s, format!("{HEADER}{}", stats_line("seq01_02/frame-000000", "x\u{1b}y"))).unwrap();
    let e = merge_stats(&[&s], None).unwrap_err().to_string();
    assert!(e.contains("`x\\u{001b}y`") && !e.contains("\\u{1b}"), "{e}");
    let e =
        Predictions::parse("seq01_02/frame-000001 1 0 0 x\u{1b}y 0 0 0\n", "p.txt", "m", Default::default())
            .unwrap_err()
            .to_string();
    assert!(e.contains("`x\\u{001b}y`"), "{e}");
}

#[test]
fn lenient_problem_records_are_bounded_and_name_no_empty_frame() {
    let d = dir("lenient");
    let tiny = write_tiny(&d.join("data"), 6);
    let data = Dataset::open(&tiny.root).unwrap();
    let eval = Evaluation::new(
        &data,
        &Selection::Split(Split::Val),
        EvalOptions { depth: DepthMode::Png, ..Default::default() },
    )
    .unwrap();
    let big = "A".repeat(BIG);
    let digits = "7".repeat(BIG);
    let text = format!(
        "seq01_02/frame-000000 1 0 0 0 0 0 0\n{big}\nseq01_02/frame-000001 1 0 0 {big} 0 0 0\n\
         seq01_02/frame-{digits} 1 0 0 0 0 0 0\nseq01_02/frame-000002 1 0 0 q 0 0 0\n"
    );
    let path = d.join("x.txt");
    std::fs::write(&path, text).unwrap();
    let preds = Predictions::read(&path, ParseOptions { lenient: true }).unwrap();
    let report = eval.run(&[preds], &()).unwrap();
    let p = &report.methods[0].problems;
    let x = path.display().to_string();
    let skipped = &p.skipped_lines.examples;
    assert_eq!(skipped.len(), 3, "{skipped:?}");
    // A line that is no pose line at all has no frame to name: no empty field between colons.
    assert!(skipped[0].starts_with(&format!("{x}:2: expected a frame id")), "{}", &skipped[0][..200]);
    assert_cut(&skipped[0], "skipped line without a frame");
    assert!(
        skipped[1].starts_with(&format!("{x}:3: seq01_02/frame-000001: field qz")),
        "{}",
        &skipped[1][..200]
    );
    assert_cut(&skipped[1], "skipped line with a frame");
    // Control: a short token is quoted whole, after the frame.
    assert!(skipped[2].starts_with(&format!("{x}:5: seq01_02/frame-000002: field qz")), "{}", skipped[2]);
    assert_whole(&skipped[2], "q", "skipped line");
    assert_eq!(p.unknown_frames.count, 1);
    assert_cut(&p.unknown_frames.examples[0], "unknown frame");
    let json = serde_json::to_string(&report.methods[0].problems).unwrap();
    assert!(json.len() < 10_000, "{} bytes of problems in summary.json", json.len());
}

fn row(frame: &str) -> StatsRow {
    StatsRow {
        frame: frame.into(),
        nssd: 0.5,
        nccoeff: 0.25,
        semantic_change: f64::NAN,
        geometric_change: 3.0,
        vol: 1.0,
        context: 2.0,
        pose_novelty: 4.0,
    }
}

#[test]
fn overflowing_stats_values_are_refused_with_line_and_column() {
    let d = dir("stats-overflow");
    let p = d.join("st.txt");
    for v in ["1e309", "1e400", "-1e400", "-1e15000"] {
        let text = format!(
            "{HEADER}{}{}",
            stats_line("seq01_02/frame-000000", "1"),
            stats_line("seq01_02/frame-000001", v)
        );
        std::fs::write(&p, text).unwrap();
        let e = read_stats(&p).unwrap_err().to_string();
        assert!(
            e.contains("st.txt:3") && e.contains("GeometricChange") && e.contains(&format!("`{v}`")),
            "{v}: {e}"
        );
        let e = merge_stats(&[&p], None).unwrap_err().to_string();
        assert!(e.contains("st.txt:3"), "merge of {v}: {e}");
    }
    // Controls: nan and a written infinity (undefined) and ±1e15 are read; merge writes the
    // undefined value as `nan`, never `inf`.
    for v in ["nan", "inf", "-Infinity", "1e15", "-1e15"] {
        std::fs::write(&p, format!("{HEADER}{}", stats_line("seq01_02/frame-000000", v))).unwrap();
        let rows = read_stats(&p).unwrap();
        assert_eq!(rows.len(), 1, "{v}");
        assert_eq!(rows[0].geometric_change.is_nan(), !v.contains("1e15"), "{v}");
        let merged = merge_stats(&[&p], None).unwrap();
        write_stats(d.join("m.txt"), &merged).unwrap();
        let text = std::fs::read_to_string(d.join("m.txt")).unwrap();
        assert!(!text.to_ascii_lowercase().contains("inf"), "{v}: {text}");
    }
    // The writer refuses an infinite value, so that every file it writes reads back; NaN is
    // written `nan`.
    let mut r = row("seq01_02/frame-000000");
    r.geometric_change = f64::INFINITY;
    let e = write_stats(d.join("w.txt"), &[r.clone()]).unwrap_err().to_string();
    assert!(e.contains("GeometricChange") && e.contains("inf"), "{e}");
    r.geometric_change = f64::NAN;
    write_stats(d.join("w.txt"), &[r]).unwrap();
    assert_eq!(read_stats(d.join("w.txt")).unwrap().len(), 1);
}

#[test]
fn errors_txt_values_outside_their_domain_are_refused() {
    let d = dir("errors-domain");
    let good = d.join("good.txt");
    std::fs::write(&good, "seq01_01/frame-000000 0.010000 0.500000 0.020000\n").unwrap();
    let merged = d.join("merged.txt");
    let merge = |line: &str| {
        let p = d.join("part.txt");
        std::fs::write(&p, format!("seq01_01/frame-000001 {line}\n")).unwrap();
        merge_errors(&[&good, &p], &merged)
    };
    for (line, field) in [
        ("-1 0.5 0.1", "Δt"),
        ("0.1 1e400 0.1", "Δθ"),
        ("0.1 0.5 -0", "DCRE"),
        ("inf 0.5 0.1", "Δt"),
        ("nan 0.5 0.1", "Δt"),
        ("0.1 nan 0.1", "Δθ"),
        ("0.1 180.5 0.1", "Δθ"),
        ("0.1 0.5 2", "DCRE"),
        ("0.1 0.5 -1", "DCRE"),
        ("0.1 0.5 inf", "DCRE"),
    ] {
        let e = merge(line).unwrap_err().to_string();
        assert!(e.contains("part.txt:1") && e.contains(field) && e.contains("out of range"), "{line}: {e}");
    }
    assert!(merge("0.1 0.5 -1").unwrap_err().to_string().contains("writes nan"));
    // Controls: the values eval writes, the undefined DCRE `nan` and the bounds.
    for line in ["0.100000 0.500000 0.100000", "0.1 0.5 nan", "0.000000 180.000000 1.000000", "0 0 0"] {
        assert_eq!(merge(line).unwrap(), 2, "{line}");
    }
    // An input with no line is accepted: a method that predicted no frame of a sequence has an
    // empty errors.txt there.
    let empty = d.join("empty.txt");
    std::fs::write(&empty, "").unwrap();
    assert_eq!(merge_errors(&[&good, &empty], &merged).unwrap(), 1);
}

/// `write_tiny`'s val frames: frame 3 has no depth PNG (`stats` would render it), frame 4 an
/// all-zero one (`stats` skips it).
#[test]
fn a_missing_stats_row_is_an_error_unless_stats_skips_the_frame() {
    let d = dir("merge-complete");
    let tiny = write_tiny(&d.join("data"), 8);
    let data = Dataset::open(&tiny.root).unwrap();
    let seqs = Selection::Split(Split::Val).sequences(&data).unwrap();
    let shard = d.join("stats-seq01_02.txt");
    let write = |skip: &[u32]| {
        let rows: Vec<StatsRow> =
            (0..8).filter(|i| !skip.contains(i)).map(|i| row(&format!("seq01_02/frame-{i:06}"))).collect();
        write_stats(&shard, &rows).unwrap();
    };
    // Control: the frames `stats` skips (all-zero depth) or cannot be checked (no depth PNG) have
    // no row, and the merge passes.
    write(&[NO_DEPTH_FRAME, EMPTY_DEPTH_FRAME]);
    assert_eq!(merge_stats_complete(&[&shard], &data, &seqs).unwrap().len(), 6);
    // A shard cut at a line boundary: the last rows of frames with valid depth are missing.
    write(&[NO_DEPTH_FRAME, EMPTY_DEPTH_FRAME, 6, 7]);
    let e = merge_stats_complete(&[&shard], &data, &seqs).unwrap_err();
    assert!(e.is_input());
    let e = e.to_string();
    assert!(e.contains("stats-seq01_02.txt") && e.contains("frame-000006") && e.contains("cut"), "{e}");
    // The merge without a selection does not know the frames, and takes the shard (the difference
    // the check makes).
    assert_eq!(merge_stats(&[&shard], None).unwrap().len(), 4);
    // A row of a frame the dataset does not have, and a selection without its sequence's rows.
    let rows = vec![row("seq01_02/frame-000000"), row("seq01_02/frame-000999")];
    write_stats(&shard, &rows).unwrap();
    let e = merge_stats_complete(&[&shard], &data, &seqs).unwrap_err().to_string();
    assert!(e.contains("frame-000999") && e.contains("not a ground-truth frame"), "{e}");
    write_stats(&shard, &[]).unwrap();
    let e = merge_stats_complete(&[&shard], &data, &seqs).unwrap_err().to_string();
    assert!(e.contains("no rows of 1 sequence") && e.contains("seq01_02"), "{e}");
}

/// A translation of 1.7e308 m is a finite f64 pose, but beyond the f32 range the GPU renders in.
fn far_pose() -> Pose {
    Pose::new(DMat4::from_translation(DVec3::new(1.7e308, 1.7e308, -1.7e308)))
}

#[test]
fn a_pose_the_renderer_cannot_render_at_is_named_with_why() {
    let why = unrenderable(&far_pose()).expect("unrenderable");
    assert!(why.contains("f32") && why.contains("1.7e308"), "{why}");
    assert!(unrenderable(&Pose::new(DMat4::from_translation(DVec3::new(f64::NAN, 0.0, 0.0)))).is_some());
    assert_eq!(unrenderable(&pose(1)), None, "an ordinary pose renders");
    let r = Renderer::new(common::gpu(), RenderOptions::default());
    let m =
        r.upload(&common::cuboid(Vec3::new(-1.0, -1.0, 2.0), Vec3::new(1.0, 1.0, 4.0), 1, [200; 4])).unwrap();
    let e = r.render_batch(&m, &[pose(1), far_pose()], &K, Targets::DEPTH).unwrap_err().to_string();
    assert!(e.contains("pose 2 of a batch of 2") && e.contains("f32"), "{e}");
    assert_eq!(r.render_batch(&m, &[pose(1), pose(2)], &K, Targets::DEPTH).unwrap().len(), 2);
}

#[test]
fn the_report_leaves_out_the_render_of_an_unrenderable_prediction() {
    let d = dir("report-far");
    let tiny = write_tiny(&d.join("data"), 4);
    let frames: Vec<EvalFrame> = tiny
        .val
        .iter()
        .enumerate()
        .map(|(i, (id, p))| EvalFrame {
            id: id.clone(),
            sequence: "seq01_02".into(),
            intrinsics: K,
            ground_truth: *p,
            depth: Some(tiny.root.join(format!("seq01/seq01_02/frame-{i:06}.rendered.depth.png")))
                .filter(|p| p.is_file()),
            instances: None,
        })
        .collect();
    let model = || common::cuboid(Vec3::new(-5.0, -5.0, 3.0), Vec3::new(5.0, 5.0, 3.5), 1, [180; 4]);
    let eval = Evaluation::from_frames(
        frames,
        Default::default(),
        Box::new(move |_| Ok(model())),
        EvalOptions { depth: DepthMode::Png, gpu: Some(common::gpu().clone()), ..Default::default() },
    )
    .unwrap();
    // Frame 1's prediction is the far pose: its DCRE is the worst, so the report renders it first.
    let lines: Vec<(String, Option<Pose>)> = tiny
        .val
        .iter()
        .enumerate()
        .map(|(i, (id, p))| (id.clone(), Some(if i == 1 { far_pose() } else { *p })))
        .collect();
    let path = d.join("far.txt");
    write_preds(&path, &lines);
    let preds = vec![Predictions::read(&path, ParseOptions::default()).unwrap()];
    let report = eval.run(&preds, &()).unwrap();
    let out = d.join("out");
    let written = report.write_to(&out, None).unwrap();
    let page = eval.write_html(&report, &preds, &written, &out, &HtmlOptions::default()).unwrap();
    let html = std::fs::read_to_string(page).unwrap();
    assert!(html.contains("seq01_02/frame-000001"), "the frame's panel is there");
    // The view from above: the far centre is counted outside the view, never drawn at inf.
    assert!(html.contains("outside the view"), "the far prediction is outside the view from above");
    for bad in ["=\"inf", "=\"-inf", "=\"NaN", "\"nan\""] {
        assert!(!html.contains(bad), "{bad} in report.html");
    }
}

#[test]
fn a_model_file_symlinked_out_of_the_dataset_is_refused() {
    let d = dir("model-symlink");
    let tiny = write_tiny(&d.join("data"), 2);
    let obj = "v 0 0 3\nv 1 0 3\nv 0 1 3\nf 1 2 3\n";
    let outside = d.join("elsewhere");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::write(outside.join("secret.obj"), obj).unwrap();
    let inside = tiny.root.join("store");
    std::fs::create_dir_all(&inside).unwrap();
    std::fs::write(inside.join("mesh.obj"), obj).unwrap();
    let mesh = tiny.root.join("seq01/seq01_02/mesh.obj");
    let load = |target: &Path| {
        let _ = std::fs::remove_file(&mesh);
        std::os::unix::fs::symlink(target, &mesh).unwrap();
        let data = Dataset::open(&tiny.root).unwrap();
        let seq = data.sequence("seq01_02").unwrap();
        assert_eq!(seq.model_path().as_deref(), Some(mesh.as_path()));
        seq.load_model()
    };
    let e = load(&outside.join("secret.obj")).unwrap_err();
    assert!(e.is_input());
    let e = e.to_string();
    assert!(
        e.contains("mesh.obj")
            && e.contains("resolves to")
            && e.contains("secret.obj")
            && e.contains("outside"),
        "{e}"
    );
    // Control: a symlink to a model inside the dataset is read.
    assert_eq!(load(&inside.join("mesh.obj")).unwrap().triangles.len(), 1);
}
