//! Procedural, seamlessly tiling textures and the per-scene texture atlas.
//!
//! The atlas is [`ATLAS_TILES`]×[`ATLAS_TILES`] square tiles of [`TILE`] pixels. Every material is
//! one tile; surfaces larger than a tile's physical size are split into cells that each map onto the
//! whole tile (the patterns are periodic, so cells join without seams). UVs stay [`INSET`] pixels
//! inside a tile so bilinear filtering never reads a neighbour.

use glam::Vec2;

use crate::image::ColorImage;
use relocbench_rng::Rng;

/// Tile edge in pixels.
pub(crate) const TILE: u32 = 256;
/// Tiles per atlas row/column.
pub(crate) const ATLAS_TILES: u32 = 8;
/// Atlas edge in pixels.
pub(crate) const ATLAS: u32 = TILE * ATLAS_TILES;
/// UV inset from a tile's border, pixels.
pub(crate) const INSET: f32 = 2.0;

/// A procedural pattern.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Pattern {
    /// One colour with faint noise (amplitude in 8-bit levels): texture-less surfaces.
    Plain {
        /// Base colour.
        color: [f32; 3],
        /// Noise amplitude, levels.
        noise: f32,
    },
    /// A checkerboard with `cells` cells per tile edge.
    Checker {
        /// First colour.
        a: [f32; 3],
        /// Second colour.
        b: [f32; 3],
        /// Cells per tile edge (divides [`TILE`]).
        cells: u32,
    },
    /// Stripes of period `TILE / count` pixels; `vertical` picks the direction.
    Stripes {
        /// First colour.
        a: [f32; 3],
        /// Second colour.
        b: [f32; 3],
        /// Stripes per tile.
        count: u32,
        /// Stripes run vertically (vary along u).
        vertical: bool,
    },
    /// Multi-octave periodic value noise around a colour.
    Noise {
        /// Base colour.
        color: [f32; 3],
        /// Amplitude, levels.
        amplitude: f32,
    },
    /// Wood-like: warped rings/grain.
    Wood {
        /// Base colour.
        color: [f32; 3],
    },
    /// Floor tiles: square tiles with grout lines.
    Tiles {
        /// Tile colour.
        color: [f32; 3],
        /// Grout colour.
        grout: [f32; 3],
        /// Tiles per texture edge.
        cells: u32,
    },
    /// Woven fabric: fine crosshatch plus noise.
    Fabric {
        /// Base colour.
        color: [f32; 3],
    },
    /// A painting/poster: random blobs and rectangles over a background.
    Picture,
}

/// Periodic value noise on a `period`-cell lattice over the tile, smooth-step interpolated, in
/// `[-1, 1]`.
struct PeriodicNoise {
    period: usize,
    values: Vec<f32>,
}

impl PeriodicNoise {
    fn new(rng: &mut Rng, period: usize) -> Self {
        PeriodicNoise { period, values: (0..period * period).map(|_| rng.range(-1.0, 1.0) as f32).collect() }
    }

    /// At tile coordinates `(u, v)` in `[0, 1)`.
    fn at(&self, u: f32, v: f32) -> f32 {
        let p = self.period;
        let x = u * p as f32;
        let y = v * p as f32;
        // Truncation is floor for the tile's non-negative coordinates (no libm call on baseline
        // x86-64); negative ones take `floor`.
        let fl = |t: f32| if t >= 0.0 { t as i64 as f32 } else { t.floor() };
        let (x0, y0) = (fl(x), fl(y));
        let (fx, fy) = (x - x0, y - y0);
        let s = |t: f32| t * t * (3.0 - 2.0 * t);
        let (sx, sy) = (s(fx), s(fy));
        let i0 = (x0 as i64).rem_euclid(p as i64) as usize;
        let j0 = (y0 as i64).rem_euclid(p as i64) as usize;
        let (i1, j1) = ((i0 + 1) % p, (j0 + 1) % p);
        let g = |i: usize, j: usize| self.values[j * p + i];
        let a = g(i0, j0) + (g(i1, j0) - g(i0, j0)) * sx;
        let b = g(i0, j1) + (g(i1, j1) - g(i0, j1)) * sx;
        a + (b - a) * sy
    }
}

fn fbm(octaves: &[PeriodicNoise], u: f32, v: f32) -> f32 {
    let mut sum = 0.0;
    let mut amp = 1.0;
    let mut norm = 0.0;
    for o in octaves {
        sum += amp * o.at(u, v);
        norm += amp;
        amp *= 0.55;
    }
    sum / norm
}

fn octaves(rng: &mut Rng, base: usize, n: usize) -> Vec<PeriodicNoise> {
    (0..n).map(|i| PeriodicNoise::new(rng, base << i)).collect()
}

fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

/// Renders one `TILE × TILE` tile as linear float RGB in 8-bit levels (0–255, unclamped).
pub(crate) fn render_tile(pattern: &Pattern, rng: &mut Rng) -> Vec<[f32; 3]> {
    let n = TILE as usize;
    let fine = octaves(rng, 16, 4);
    let coarse = octaves(rng, 4, 3);
    // Texel-level grain (uniform, ±`grain` levels) for patterned surfaces: the pixel-scale detail
    // real surfaces have, which keeps their variance of the Laplacian above the texture-less
    // threshold while plain surfaces stay under it.
    let grain = match *pattern {
        Pattern::Plain { .. } => 0.0,
        Pattern::Checker { .. } | Pattern::Stripes { .. } | Pattern::Picture => 13.0,
        Pattern::Noise { amplitude, .. } => 1.04 * amplitude,
        Pattern::Wood { .. } | Pattern::Tiles { .. } => 23.4,
        Pattern::Fabric { .. } => 31.2,
    };
    let grain_seed = rng.next_u64();
    let mut rects: Vec<([f32; 4], [f32; 3])> = Vec::new();
    let mut bg = [0.0; 3];
    if let Pattern::Picture = pattern {
        bg = [rng.range(40.0, 230.0) as f32, rng.range(40.0, 230.0) as f32, rng.range(40.0, 230.0) as f32];
        for _ in 0..rng.below(28) + 12 {
            let (x, y) = (rng.range(0.0, 0.95) as f32, rng.range(0.0, 0.95) as f32);
            let (w, h) = (rng.range(0.02, 0.35) as f32, rng.range(0.02, 0.35) as f32);
            let c =
                [rng.range(0.0, 255.0) as f32, rng.range(0.0, 255.0) as f32, rng.range(0.0, 255.0) as f32];
            rects.push(([x, y, x + w, y + h], c));
        }
    }
    let mut out = vec![[0.0f32; 3]; n * n];
    for r in 0..n {
        for c in 0..n {
            let u = (c as f32 + 0.5) / n as f32;
            let v = (r as f32 + 0.5) / n as f32;
            let px = match *pattern {
                Pattern::Plain { color, noise } => {
                    let d = noise * fbm(&fine, u, v);
                    [color[0] + d, color[1] + d, color[2] + d]
                }
                Pattern::Checker { a, b, cells } => {
                    let i = (u * cells as f32) as u32 + (v * cells as f32) as u32;
                    let base = if i.is_multiple_of(2) { a } else { b };
                    let d = 4.0 * fbm(&fine, u, v);
                    [base[0] + d, base[1] + d, base[2] + d]
                }
                Pattern::Stripes { a, b, count, vertical } => {
                    let t = if vertical { u } else { v };
                    let s = ((t * count as f32).fract() < 0.5) as u32 as f32;
                    let base = mix(a, b, s);
                    let d = 5.0 * fbm(&fine, u, v);
                    [base[0] + d, base[1] + d, base[2] + d]
                }
                Pattern::Noise { color, amplitude } => {
                    let d = amplitude * fbm(&coarse, u, v) + 0.5 * amplitude * fbm(&fine, u, v);
                    [color[0] + d, color[1] + d * 0.9, color[2] + d * 0.8]
                }
                Pattern::Wood { color } => {
                    let warp = 0.6 * fbm(&coarse, u, v);
                    let rings = ((v * 6.0 + warp) * std::f32::consts::TAU).sin();
                    let grain = fbm(&fine, u * 0.25, v);
                    let t = 0.5 + 0.35 * rings + 0.25 * grain;
                    let dark = [color[0] * 0.6, color[1] * 0.55, color[2] * 0.5];
                    mix(dark, color, t.clamp(0.0, 1.2))
                }
                Pattern::Tiles { color, grout, cells } => {
                    let fu = (u * cells as f32).fract();
                    let fv = (v * cells as f32).fract();
                    let line = fu < 0.04 || fv < 0.04;
                    let d = 10.0 * fbm(&coarse, u, v) + 4.0 * fbm(&fine, u, v);
                    let base = if line { grout } else { color };
                    [base[0] + d, base[1] + d, base[2] + d]
                }
                Pattern::Fabric { color } => {
                    let weave = ((u * 128.0 * std::f32::consts::TAU).sin()
                        * (v * 128.0 * std::f32::consts::TAU).sin())
                        * 20.0;
                    let d = weave + 12.0 * fbm(&coarse, u, v) + 6.0 * fbm(&fine, u, v);
                    [color[0] + d, color[1] + d, color[2] + d]
                }
                Pattern::Picture => {
                    let mut p = bg;
                    for (rect, col) in &rects {
                        if u >= rect[0] && u < rect[2] && v >= rect[1] && v < rect[3] {
                            p = *col;
                        }
                    }
                    let d = 25.0 * fbm(&coarse, u, v);
                    [p[0] + d, p[1] + d, p[2] + d]
                }
            };
            let g = if grain > 0.0 {
                let h = relocbench_rng::derive_index(grain_seed, (r * n + c) as u64);
                grain * ((h >> 40) as f32 / (1u64 << 23) as f32 - 1.0)
            } else {
                0.0
            };
            out[r * n + c] = [px[0] + g, px[1] + g, px[2] + g];
        }
    }
    out
}

/// The atlas of one scene under one illumination: tiles as float RGB plus a lighting transform.
#[derive(Clone, Debug)]
pub(crate) struct Atlas {
    tiles: Vec<Option<Vec<[f32; 3]>>>,
}

/// How a scan is lit, applied to every texel: `out = clamp(gain · rgb_gain ⊙ in · shade + offset)`
/// with `shade = 1 + shading · n(u, v)`, `n` a smooth periodic noise in `[-1, 1]` drawn per tile
/// from `shading_seed` (local light and shadow, different in every capture).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Lighting {
    /// Global brightness factor.
    pub(crate) gain: f32,
    /// Per-channel colour balance.
    pub(crate) rgb_gain: [f32; 3],
    /// Per-channel additive shift, levels.
    pub(crate) offset: [f32; 3],
    /// Amplitude of the local shading.
    pub(crate) shading: f32,
    /// Seed of the local shading.
    pub(crate) shading_seed: u64,
}

impl Lighting {
    /// No change.
    #[allow(dead_code)]
    pub(crate) const NEUTRAL: Lighting =
        Lighting { gain: 1.0, rgb_gain: [1.0; 3], offset: [0.0; 3], shading: 0.0, shading_seed: 0 };
}

impl Default for Atlas {
    fn default() -> Self {
        Atlas { tiles: vec![None; Atlas::SLOTS as usize] }
    }
}

impl Atlas {
    /// Number of tile slots.
    pub(crate) const SLOTS: u32 = ATLAS_TILES * ATLAS_TILES;

    /// Sets tile `slot` to `pattern` rendered with `rng`.
    pub(crate) fn set(&mut self, slot: u32, pattern: &Pattern, rng: &mut Rng) {
        self.tiles[slot as usize] = Some(render_tile(pattern, rng));
    }

    /// Sets tile `slot` to a copy of tile `from` brightened by a Gaussian highlight of peak
    /// `strength` (fraction) centred at `(u, v)` with radius `sigma` (tile units), warm tinted.
    pub(crate) fn set_highlight(&mut self, slot: u32, from: u32, u: f32, v: f32, sigma: f32, strength: f32) {
        let Some(base) = self.tiles[from as usize].clone() else { return };
        let n = TILE as usize;
        let tile = base
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let du = ((i % n) as f32 + 0.5) / n as f32 - u;
                let dv = ((i / n) as f32 + 0.5) / n as f32 - v;
                let g = strength * (-(du * du + dv * dv) / (2.0 * sigma * sigma)).exp();
                [p[0] * (1.0 + g) + 60.0 * g, p[1] * (1.0 + g) + 50.0 * g, p[2] * (1.0 + 0.8 * g) + 30.0 * g]
            })
            .collect();
        self.tiles[slot as usize] = Some(tile);
    }

    /// The UV rectangle `(min, max)` of tile `slot`, inset by [`INSET`] pixels, top-left origin.
    pub(crate) fn uv_rect(slot: u32) -> (Vec2, Vec2) {
        let (tx, ty) = ((slot % ATLAS_TILES) as f32, (slot / ATLAS_TILES) as f32);
        let a = ATLAS as f32;
        let t = TILE as f32;
        (
            Vec2::new((tx * t + INSET) / a, (ty * t + INSET) / a),
            Vec2::new(((tx + 1.0) * t - INSET) / a, ((ty + 1.0) * t - INSET) / a),
        )
    }

    /// The atlas image under `lighting` (unset tiles mid grey).
    pub(crate) fn image(&self, lighting: &Lighting) -> ColorImage {
        let n = TILE as usize;
        let a = ATLAS as usize;
        let mut img = ColorImage::filled(ATLAS, ATLAS, [128, 128, 128, 255]);
        for (slot, tile) in self.tiles.iter().enumerate() {
            let Some(tile) = tile else { continue };
            let (tx, ty) = (slot % ATLAS_TILES as usize, slot / ATLAS_TILES as usize);
            let mut srng =
                Rng::new(lighting.shading_seed ^ (slot as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let shade = [PeriodicNoise::new(&mut srng, 2), PeriodicNoise::new(&mut srng, 4)];
            for r in 0..n {
                for c in 0..n {
                    let p = tile[r * n + c];
                    let g = if lighting.shading > 0.0 {
                        let (u, v) = ((c as f32 + 0.5) / n as f32, (r as f32 + 0.5) / n as f32);
                        lighting.gain
                            * (1.0 + lighting.shading * (0.7 * shade[0].at(u, v) + 0.3 * shade[1].at(u, v)))
                    } else {
                        lighting.gain
                    };
                    // Clamped first, so `+ 0.5` and truncation round like `round()` (no libm call).
                    let q = |k: usize| {
                        ((g * lighting.rgb_gain[k] * p[k] + lighting.offset[k]).clamp(0.0, 255.0) + 0.5) as u8
                    };
                    img.data[(ty * n + r) * a + tx * n + c] = [q(0), q(1), q(2), 255];
                }
            }
        }
        img
    }
}
