use super::*;
use glam::DVec4;

#[test]
fn projection_pins_pixel_centres() {
    let k = Intrinsics::new(500.0, 400.0, 10.0, 20.0, 64, 48);
    let m = clip_from_camera(&k, 0.05, 100.0);
    // A point on pixel centre (c, r) at z = 3 must land on framebuffer (c + 0.5, r + 0.5).
    for (c, r) in [(0.0, 0.0), (10.0, 20.0), (63.0, 47.0)] {
        let x = k.back_project(c, r, 3.0);
        let clip = m * DVec4::new(x.x, x.y, x.z, 1.0);
        let fx = (clip.x / clip.w + 1.0) / 2.0 * 64.0;
        let fy = (1.0 - clip.y / clip.w) / 2.0 * 48.0;
        assert!((fx - (c + 0.5)).abs() < 1e-9 && (fy - (r + 0.5)).abs() < 1e-9, "{c},{r} → {fx},{fy}");
        assert!((clip.w - 3.0).abs() < 1e-12);
    }
    let near = m * DVec4::new(0.0, 0.0, 0.05, 1.0);
    let far = m * DVec4::new(0.0, 0.0, 100.0, 1.0);
    assert!((near.z / near.w).abs() < 1e-12 && (far.z / far.w - 1.0).abs() < 1e-12);
}

/// Culled renders are byte-identical to unculled ones on the synthetic rooms (dense, textured
/// meshes, several buffer chunks) from random poses inside them, while drawing fewer
/// triangles; culling against a narrower frustum (the negative control) changes the images.
#[test]
#[cfg(feature = "synth")]
fn culled_renders_are_byte_identical() {
    let gpu = Gpu::new(&crate::gpu::GpuOptions::cpu()).unwrap();
    let config = crate::synth::SynthConfig {
        seed: 3,
        size: crate::synth::SynthSize::Small,
        scenes: Some(1),
        ..Default::default()
    };
    let models = crate::synth::scene_models(&config).unwrap();
    let (_, model) = &models[1];
    // Several buffer chunks (≈ 7k triangles each) as well as runs.
    let options = RenderOptions { max_buffer_bytes: Some(600_000), ..Default::default() };
    let mut renderer = Renderer::new(&gpu, options);
    let scene = renderer.upload(model).unwrap();
    let runs: usize = scene.chunks.iter().map(|c| c.runs.len()).sum();
    assert!(
        scene.chunk_count() > 1 && runs > 20,
        "{} triangles, {} chunks, {runs} runs",
        model.triangles.len(),
        scene.chunk_count()
    );
    let (lo, hi) = model.bounds().expect("a non-empty room");
    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
    let mut rng = relocbench_rng::Rng::new(11);
    let mut poses = Vec::new();
    while poses.len() < 12 {
        let mut u = || glam::DVec3::new(rng.f64(), rng.f64(), rng.f64());
        let eye = lo + (hi - lo) * (0.15 + 0.7 * u());
        let dir = u() * 2.0 - 1.0;
        if let Some(p) = Pose::look_at(eye, eye + dir, glam::DVec3::Z) {
            poses.push(p);
        }
    }
    let k = Intrinsics::new(380.0, 378.0, 135.25, 247.0, 270, 480);
    let mut culled_runs = 0;
    let render = |r: &mut Renderer, cull: Cull| {
        r.cull = cull;
        r.render_read_batch(&scene, &poses, &k, Targets::ALL).unwrap()
    };
    let reference = render(&mut renderer, Cull::Off);
    let culled = render(&mut renderer, Cull::View);
    let narrow = render(&mut renderer, Cull::Narrow);
    let clip = clip_from_camera(&k, 0.05, 100.0);
    let mut narrow_differs = 0;
    for (i, pose) in poses.iter().enumerate() {
        let (a, b, n) = (&reference[i], &culled[i], &narrow[i]);
        assert_eq!(a.color.as_ref().unwrap().data, b.color.as_ref().unwrap().data, "colour, pose {i}");
        assert_eq!(a.depth.as_ref().unwrap().data, b.depth.as_ref().unwrap().data, "depth, pose {i}");
        assert_eq!(a.ids.as_ref().unwrap().data, b.ids.as_ref().unwrap().data, "ids, pose {i}");
        assert!(a.depth.as_ref().unwrap().data.iter().any(|&z| z > 0.0), "pose {i} sees the room");
        narrow_differs += (a.color.as_ref().unwrap().data != n.color.as_ref().unwrap().data) as usize;
        let m = clip * pose.camera_from_world();
        culled_runs += scene.chunks.iter().flat_map(|c| &c.runs).filter(|r| cull::outside(&m, r)).count();
    }
    assert!(culled_runs > 0, "no run was culled: the test would not see a wrong cull");
    // How many views a narrower frustum visibly cuts depends on the room's layout (6 of the
    // 12 on one generated room): a quarter shows that a wrong cull fails the
    // byte comparison above without tying the test to one layout.
    assert!(narrow_differs >= poses.len() / 4, "the negative control changed only {narrow_differs} images");
}

#[test]
fn chunking_keeps_every_triangle() {
    let mut m = Model::named("grid");
    for i in 0..30 {
        m.positions.push(glam::Vec3::new(i as f32, 0.0, 1.0));
    }
    for i in 0..28u32 {
        m.triangles.push([i, i + 1, i + 2]);
    }
    let chunks = chunk_model(&m, 28 * 3 * 4).unwrap();
    assert!(chunks.len() > 1);
    let total: usize = chunks.iter().map(|(_, idx)| idx.len()).sum();
    assert_eq!(total, 28 * 3);
    for (v, idx) in &chunks {
        assert!(v.len() as u64 * 28 <= 28 * 3 * 4);
        assert!(idx.iter().all(|&i| (i as usize) < v.len()));
    }
    assert!(chunk_model(&m, 10).is_err());
}
