//! Renders a model from a few poses around it and writes what a person can look at, under RIO10's
//! file names ([`FrameImages::save_rio10`](relocbench::FrameImages::save_rio10)):
//! `frame-NNNNNN.color.png`, raw 16-bit `.rendered.depth.png` (mm) and `.instances.png`, plus
//! colour-mapped previews.
//!
//! ```text
//! cargo run --release --example render_views -- path/to/mesh.obj out_dir
//! cargo run --release --example render_views            # a built-in demo scene
//! ```

use std::path::PathBuf;

use relocbench::glam::{DVec3, Vec2, Vec3};
use relocbench::{Gpu, GpuOptions, Image, Intrinsics, Model, Pose, RenderOptions, Renderer, Targets};

/// A small room: checkered floor, striped walls and three coloured boxes with their own ids.
fn demo_scene() -> Model {
    let mut tex = Image::filled(256, 256, [0u8; 4]);
    for r in 0..256 {
        for c in 0..256 {
            let checker = ((c / 32 + r / 32) % 2) as u8;
            *tex.get_mut(c, r) = [90 + 120 * checker, 80 + 100 * checker, 60 + 60 * checker, 255];
        }
    }
    let quad = |a: Vec3, b: Vec3, c: Vec3, d: Vec3, id: u32, uv: f32| Model {
        positions: vec![a, b, c, d],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        uvs: Some(vec![Vec2::new(0.0, 0.0), Vec2::new(uv, 0.0), Vec2::new(uv, uv), Vec2::new(0.0, uv)]),
        instance_ids: Some(vec![id; 4]),
        texture: Some(tex.clone()),
        ..Default::default()
    };
    let mut m = quad(
        Vec3::new(-3., -3., 0.),
        Vec3::new(3., -3., 0.),
        Vec3::new(3., 3., 0.),
        Vec3::new(-3., 3., 0.),
        0,
        4.0,
    );
    m.append(&quad(
        Vec3::new(-3., 3., 0.),
        Vec3::new(3., 3., 0.),
        Vec3::new(3., 3., 2.5),
        Vec3::new(-3., 3., 2.5),
        0,
        2.0,
    ));
    m.append(&quad(
        Vec3::new(3., -3., 0.),
        Vec3::new(3., 3., 0.),
        Vec3::new(3., 3., 2.5),
        Vec3::new(3., -3., 2.5),
        0,
        1.0,
    ));
    for (id, (lo, hi)) in [
        (Vec3::new(-1.0, 1.0, 0.0), Vec3::new(0.2, 2.0, 0.8)),
        (Vec3::new(1.2, -0.5, 0.0), Vec3::new(2.0, 0.5, 1.6)),
        (Vec3::new(-0.4, -1.5, 0.0), Vec3::new(0.2, -0.9, 0.5)),
    ]
    .into_iter()
    .enumerate()
    {
        let corners = [
            Vec3::new(lo.x, lo.y, lo.z),
            Vec3::new(hi.x, lo.y, lo.z),
            Vec3::new(hi.x, hi.y, lo.z),
            Vec3::new(lo.x, hi.y, lo.z),
            Vec3::new(lo.x, lo.y, hi.z),
            Vec3::new(hi.x, lo.y, hi.z),
            Vec3::new(hi.x, hi.y, hi.z),
            Vec3::new(lo.x, hi.y, hi.z),
        ];
        let faces = [[0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7], [4, 5, 6, 7]];
        for f in faces {
            m.append(&quad(corners[f[0]], corners[f[1]], corners[f[2]], corners[f[3]], id as u32 + 1, 0.5));
        }
    }
    m.name = "demo room".into();
    m
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let model = match args.first() {
        Some(path) => Model::load(path)?,
        None => demo_scene(),
    };
    let out = PathBuf::from(args.get(1).cloned().unwrap_or_else(|| "out/render_views".into()));
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let gpu = Gpu::new(&GpuOptions::default())?;
    println!("{} triangles on {}", model.triangles.len(), gpu.describe());
    let renderer = Renderer::new(&gpu, RenderOptions::default());
    let scene = renderer.upload(&model)?;
    let (lo, hi) = model.bounds().expect("validated");
    let centre = ((lo + hi) * 0.5).as_dvec3();
    // Scans are rooms: stand inside, at 70 % of the half extent, a little above the middle height.
    let half = ((hi - lo) * 0.5).as_dvec3();
    let k = Intrinsics::RIO10;
    for view in 0..4 {
        let a = view as f64 * std::f64::consts::FRAC_PI_2 + 0.4;
        let eye = centre + DVec3::new(a.cos() * 0.7 * half.x, a.sin() * 0.7 * half.y, 0.2 * half.z);
        let pose = Pose::look_at(eye, centre, DVec3::Z).expect("eye differs from target");
        let img = renderer.render_images(&scene, &pose, &k, Targets::ALL)?;
        img.save_rio10(&out, view)?;
    }
    println!("wrote 4 views to {}", out.display());
    Ok(())
}
