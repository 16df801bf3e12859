use super::*;
use crate::dataset::Split;
use crate::measures::reference;
use crate::synth::{generate_on, SynthConfig};

/// A tiny generated dataset (one scene, its train and val sequences, 3 frames of 90×160) in a
/// fresh temporary directory.
fn tiny(gpu: &Gpu, name: &str) -> (PathBuf, Dataset) {
    let dir = std::env::temp_dir().join(format!("relocbench-stats-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = SynthConfig {
        seed: 3,
        frames_per_sequence: Some(3),
        scenes: Some(1),
        image_size: Some((90, 160)),
        splits: Some(vec![Split::Train, Split::Val]),
        ..Default::default()
    };
    generate_on(gpu, &config, &dir, &mut |_, _| {}).unwrap();
    let data = Dataset::open(&dir).unwrap();
    (dir, data)
}

/// Undefined (NaN) as `None`, for comparisons.
fn defined(v: f64) -> Option<f64> {
    (!v.is_nan()).then_some(v)
}

/// Rows are the same bits whatever the chunk size, and each equals the CPU references computed
/// here from the same inputs. Tolerances (bounded by lavapipe): ρ_v, ζ_v, ζ_s 1e-12 (exact
/// integer sums on the GPU), ζ_g 1e-3 mm, η 1e-5 · diagonal px (f32 kernel vs the f64
/// reference); σ and ν are the same CPU functions on a CPU adapter, so equal.
#[test]
fn rows_match_the_cpu_references_whatever_the_chunk() {
    let gpu = Gpu::new(&GpuOptions::cpu()).unwrap();
    let (dir, data) = tiny(&gpu, "rows");
    let selection = Selection::Split(Split::Val);
    let with_chunk = |chunk| StatsOptions { chunk, gpu: Some(gpu.clone()), ..Default::default() };
    let one = Statistics::new(&data, &selection, with_chunk(1)).unwrap();
    let rows = one.collect(&()).unwrap();
    let all = Statistics::new(&data, &selection, with_chunk(16)).unwrap().collect(&()).unwrap();
    assert_eq!(rows.len(), 3);
    assert_eq!(one.frame_count(), 3);
    assert_eq!(format_stats(&rows), format_stats(&all));
    // Pipelined runs of one frame: every chunk a run of its own, the models handed from run
    // to run. Same bits.
    let runs: Vec<StatsRow> = one.rows_in_runs(&(), 1).collect::<Result<_>>().unwrap();
    assert_eq!(format_stats(&runs), format_stats(&all));
    // The change measures in the shader (the real-GPU path) have the bits of the CPU path
    // taken on this CPU adapter: the same rows, bit for bit.
    let mut on_device = Statistics::new(&data, &selection, with_chunk(2)).unwrap();
    assert!(on_device.change_on_cpu, "lavapipe takes the CPU path");
    on_device.change_on_cpu = false;
    let shader_rows = on_device.collect(&()).unwrap();
    for (a, b) in shader_rows.iter().zip(&rows) {
        let bits = |r: &StatsRow| {
            [r.nssd, r.nccoeff, r.semantic_change, r.geometric_change, r.vol, r.context, r.pose_novelty]
                .map(f64::to_bits)
        };
        assert_eq!((&a.frame, bits(a)), (&b.frame, bits(b)));
    }
    assert_eq!(shader_rows.len(), rows.len());

    let seq = data.sequence("seq01_02").unwrap();
    let reference = data.reference_of("seq01_02").unwrap();
    let gt = data.ground_truth(&[seq]).unwrap();
    let train: Vec<Pose> = data.ground_truth(&[reference]).unwrap().poses.into_values().collect();
    let renderer = Renderer::new(&gpu, Default::default());
    let m = renderer.upload(&seq.load_model().unwrap()).unwrap();
    let m_ref = renderer.upload(&reference.load_model().unwrap()).unwrap();
    let k = seq.intrinsics;
    for row in &rows {
        let pose = gt.poses[&row.frame];
        let (_, entry) = data.frame(&row.frame).unwrap();
        let a = renderer.render_images(&m, &pose, &k, Targets::ALL).unwrap();
        let b = renderer.render_images(&m_ref, &pose, &k, Targets::ALL).unwrap();
        let c = reference::change(&a, &b);
        assert!((row.nccoeff - c.rho_v).abs() <= 1e-12, "{}: ρ_v {} vs {}", row.frame, row.nccoeff, c.rho_v);
        assert!((row.nssd - c.zeta_v).abs() <= 1e-12, "{}: ζ_v {} vs {}", row.frame, row.nssd, c.zeta_v);
        let close = |x: Option<f64>, y: Option<f64>, tol: f64| match (x, y) {
            (None, None) => true,
            (Some(x), Some(y)) => (x - y).abs() <= tol,
            _ => false,
        };
        assert!(close(defined(row.semantic_change), c.zeta_s, 1e-12), "{}: ζ_s", row.frame);
        assert!(close(defined(row.geometric_change), c.zeta_g_mm, 1e-3), "{}: ζ_g", row.frame);
        let color = ColorImage::load(entry.color.as_ref().unwrap()).unwrap();
        assert_eq!(row.vol, reference::variance_of_laplacian(&color), "{}: σ", row.frame);
        let depth = crate::image::png16::read_depth_png(entry.depth.as_ref().unwrap()).unwrap();
        assert_eq!(row.context, context_volume(&depth, &k, 2), "{}: ν", row.frame);
        let eta = reference::pose_novelty(&depth, &k, &pose, &train);
        assert!(eta.is_finite() && (row.pose_novelty - eta).abs() <= 1e-5 * k.diagonal(), "{}: η", row.frame);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// With approximate novelty, `write` states it in the sidecar note, and η is never below the
/// exact value (the approximation's guarantee), up to the f32 kernel's 1e-5 · diagonal px that
/// the exact CPU-adapter path may differ from the f64 reference by (bounded by lavapipe).
#[test]
fn approximate_novelty_is_stated_and_bounded_below() {
    let gpu = Gpu::new(&GpuOptions::cpu()).unwrap();
    let (dir, data) = tiny(&gpu, "approx");
    let selection = Selection::Split(Split::Val);
    let options = StatsOptions {
        approx_novelty: Some(ApproxOptions::default()),
        gpu: Some(gpu.clone()),
        ..Default::default()
    };
    let out = dir.join("stats.txt");
    let written = Statistics::new(&data, &selection, options).unwrap().write(&out, &()).unwrap();
    assert_eq!(written.rows, 3);
    let note = written.approx_note.expect("a note");
    assert_eq!(note, dir.join("stats.approx-novelty.txt"));
    assert!(std::fs::read_to_string(&note).unwrap().contains("APPROXIMATE"));
    let approx = read_stats(&out).unwrap();
    let exact = Statistics::new(&data, &selection, StatsOptions { gpu: Some(gpu), ..Default::default() })
        .unwrap()
        .collect(&())
        .unwrap();
    let diagonal = data.sequence("seq01_02").unwrap().intrinsics.diagonal();
    for (a, e) in approx.iter().zip(&exact) {
        assert_eq!(a.frame, e.frame);
        assert!(
            a.pose_novelty >= e.pose_novelty - 1e-5 * diagonal,
            "{}: {} < {}",
            a.frame,
            a.pose_novelty,
            e.pose_novelty
        );
    }
    let zero = StatsOptions { context_stride: 0, ..Default::default() };
    assert!(matches!(Statistics::new(&data, &selection, zero), Err(Error::Invalid { .. })));
    let _ = std::fs::remove_dir_all(&dir);
}
