use super::*;
use crate::image::Image;
use crate::measures::reference as cpu;
use crate::render::FrameImages;

fn frame(rng: &mut relocbench_rng::Rng, w: u32, h: u32, constant: bool) -> FrameImages {
    let mut next = || (rng.next_u64() >> 33) as u32;
    let color = (0..w * h)
        .map(|_| if constant { [7, 7, 7, 255] } else { [next() as u8, next() as u8, next() as u8, 255] })
        .collect();
    let depth = (0..w * h).map(|_| (next() % 4) as f32 * 0.7).collect();
    let ids = (0..w * h).map(|_| next() % 3).collect();
    FrameImages {
        color: Some(Image::from_vec(w, h, color)),
        depth: Some(Image::from_vec(w, h, depth)),
        ids: Some(Image::from_vec(w, h, ids)),
    }
}

/// The GPU's integer-sum formulation of ρ_v and ζ_v equals the two-pass f64 reference.
#[test]
fn integer_sums_match_the_two_pass_reference() {
    let mut rng = relocbench_rng::Rng::new(3);
    for (w, h, constant) in [(1, 1, false), (13, 7, false), (64, 48, false), (9, 9, true)] {
        let a = frame(&mut rng, w, h, false);
        let b = frame(&mut rng, w, h, constant);
        let (rho, zeta) = cpu::change_sums(&a, &b).colour_measures();
        let reference = cpu::change(&a, &b);
        assert!((rho - reference.rho_v).abs() < 1e-12, "{rho} vs {}", reference.rho_v);
        assert!((zeta - reference.zeta_v).abs() < 1e-12, "{zeta} vs {}", reference.zeta_v);
        if constant {
            assert_eq!(rho, 0.0);
        }
    }
}

/// `frame`'s images as textures (colour, depth, ids) on `gpu`.
fn textures(gpu: &Gpu, f: &FrameImages) -> [wgpu::Texture; 3] {
    fn texture<T: bytemuck::Pod>(gpu: &Gpu, img: &Image<T>, format: wgpu::TextureFormat) -> wgpu::Texture {
        let size = wgpu::Extent3d { width: img.width, height: img.height, depth_or_array_layers: 1 };
        let t = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("change test"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let layout = wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(std::mem::size_of::<T>() as u32 * img.width),
            rows_per_image: None,
        };
        gpu.queue.write_texture(t.as_image_copy(), bytemuck::cast_slice(&img.data), layout, size);
        t
    }
    [
        texture(gpu, f.color.as_ref().unwrap(), wgpu::TextureFormat::Rgba8Unorm),
        texture(gpu, f.depth.as_ref().unwrap(), wgpu::TextureFormat::R32Float),
        texture(gpu, f.ids.as_ref().unwrap(), wgpu::TextureFormat::R32Uint),
    ]
}

/// Depth like a render's: metres with a fractional part, zeros (no surface) in places.
fn render_like_depth(rng: &mut relocbench_rng::Rng, img: &mut FrameImages, holes: f64) {
    for z in &mut img.depth.as_mut().unwrap().data {
        *z = if rng.f64() < holes { 0.0 } else { (0.3 + 6.0 * rng.f64()) as f32 };
    }
}

/// The CPU path (`change_of_images`, the one `stats` takes on a CPU adapter) gives the
/// shader's bits for all four measures: random images of awkward sizes with render-like depth
/// (holes, fractional metres) and quantized depth, identical frames (no change), an all-black
/// and a constant frame (the OpenCV guards), no common id or depth pixel (`None`s). Analytic:
/// depths 1.0 m and 1.5 m everywhere give ζ_g = 500 mm exactly. Negative controls: a compensated
/// (Kahan) f32 total of the rows, as the shader is written, or an f64 depth sum, gives other ζ_g bits than the shader on
/// the large random frame, and one changed colour pixel changes ζ_v's bits.
#[test]
fn cpu_path_has_the_shader_bits() {
    let gpu = Gpu::new(&crate::gpu::GpuOptions::cpu()).unwrap();
    let change = Change::new(&gpu);
    let gpu_measures = |a: &FrameImages, b: &FrameImages| {
        change.of_textures(&textures(&gpu, a), &textures(&gpu, b)).unwrap()
    };
    let bits = |m: &ChangeMeasures| {
        (m.rho_v.to_bits(), m.zeta_v.to_bits(), m.zeta_s.map(f64::to_bits), m.zeta_g_mm.map(f64::to_bits))
    };
    let mut rng = relocbench_rng::Rng::new(11);
    let mut cases = Vec::new();
    for (w, h, holes) in [(1, 1, 0.0), (1, 9, 0.3), (13, 7, 0.1), (64, 48, 0.5), (540, 960, 0.2)] {
        let (mut a, mut b) = (frame(&mut rng, w, h, false), frame(&mut rng, w, h, false));
        render_like_depth(&mut rng, &mut a, holes);
        render_like_depth(&mut rng, &mut b, holes);
        cases.push((a.clone(), b));
        cases.push((a.clone(), a)); // identical: no change
    }
    let (a, b) = (frame(&mut rng, 37, 11, false), frame(&mut rng, 37, 11, true));
    cases.push((a.clone(), b)); // constant reference: zero variance
    let mut black = a.clone();
    black.color.as_mut().unwrap().data.iter_mut().for_each(|p| *p = [0, 0, 0, 255]);
    black.ids.as_mut().unwrap().data.iter_mut().for_each(|l| *l = 0);
    black.depth.as_mut().unwrap().data.iter_mut().for_each(|z| *z = 0.0);
    cases.push((a, black)); // all black, no ids, no depth
    for (i, (a, b)) in cases.iter().enumerate() {
        let (c, g) = (change_of_images(a, b).unwrap(), gpu_measures(a, b));
        assert_eq!(bits(&c), bits(&g), "case {i}: {c:?} vs {g:?}");
    }
    // Every pair in one submission (as `stats` on a real GPU): the bits of one at a time.
    let uploaded: Vec<_> = cases.iter().map(|(a, b)| (textures(&gpu, a), textures(&gpu, b))).collect();
    let batched = change.of_texture_pairs(&uploaded).unwrap();
    assert_eq!(batched.len(), cases.len());
    for (i, ((a, b), m)) in cases.iter().zip(&batched).enumerate() {
        assert_eq!(bits(m), bits(&change_of_images(a, b).unwrap()), "batched case {i}");
    }
    assert!(change.of_texture_pairs(&[]).unwrap().is_empty());
    let black = change_of_images(&cases[11].0, &cases[11].1).unwrap();
    assert_eq!((black.zeta_v, black.zeta_s, black.zeta_g_mm), (1.0, None, None));

    // Analytic ζ_g.
    let mut a = frame(&mut rng, 30, 20, false);
    let mut b = a.clone();
    a.depth.as_mut().unwrap().data.iter_mut().for_each(|z| *z = 1.0);
    b.depth.as_mut().unwrap().data.iter_mut().for_each(|z| *z = 1.5);
    let m = change_of_images(&a, &b).unwrap();
    assert_eq!((m.zeta_g_mm, m.zeta_v), (Some(500.0), 0.0));
    assert_eq!(bits(&m), bits(&gpu_measures(&a, &b)));

    // Negative controls on the 540×960 random pair.
    let (a, b) = &cases[8];
    let shader = gpu_measures(a, b).zeta_g_mm.unwrap();
    let t = totals_of_images(a, b).unwrap();
    let (da, db) = (&a.depth.as_ref().unwrap().data, &b.depth.as_ref().unwrap().data);
    let valid = |(&x, &y): (&f32, &f32)| x > 0.0 && y > 0.0;
    let rows: Vec<f32> = da
        .chunks(540)
        .zip(db.chunks(540))
        .map(|(ra, rb)| ra.iter().zip(rb).filter(|p| valid(*p)).map(|(x, y)| (x - y).abs()).sum::<f32>())
        .collect();
    let (mut kahan, mut comp) = (0.0f32, 0.0f32);
    for &r in &rows {
        let y = r - comp;
        let next = kahan + y;
        comp = (next - kahan) - y;
        kahan = next;
    }
    let kahan = kahan as f64 - comp as f64;
    let f64_sum: f64 =
        da.iter().zip(db).filter(|p| valid(*p)).map(|(&x, &y)| (x as f64 - y as f64).abs()).sum();
    for (what, other) in [("compensated f32", kahan), ("f64", f64_sum)] {
        let zeta = other / t.both_depth as f64 * 1000.0;
        assert_ne!(zeta.to_bits(), shader.to_bits(), "{what} sum should differ in the last bits");
        assert!((zeta / shader - 1.0).abs() < 1e-5, "{what}: {zeta} vs {shader}");
    }
    let mut moved = a.clone();
    moved.color.as_mut().unwrap().data[1000][0] ^= 0x10;
    assert_ne!(change_of_images(&moved, b).unwrap().zeta_v.to_bits(), gpu_measures(a, b).zeta_v.to_bits());
}

#[test]
fn opencv_guards() {
    assert_eq!(cc_normed(1.0, 0.0, 4.0), 0.0);
    assert_eq!(cc_normed(2.1, 2.0, 2.0), 1.0); // within 12.5% above the denominator: ±1
    assert_eq!(cc_normed(-2.1, 2.0, 2.0), -1.0);
    assert_eq!(cc_normed(3.0, 2.0, 2.0), 0.0);
    assert_eq!(sqdiff_normed(5.0, 0.0, 3.0), 1.0);
    assert_eq!(sqdiff_normed(5.0, 2.0, 2.0), 1.0);
    assert_eq!(sqdiff_normed(2.0, 4.0, 4.0), 0.5);
}
