//! Convex hull volume in 3D (quickhull, f64), for the context volume ν of docs/measures.md#frame-difficulty (§7).
//!
//! Robust by construction: points are snapped to an integer grid (2^26 steps across their extent)
//! and every predicate is exact in `i128`, so degenerate inputs (fewer than 4 points, duplicates,
//! collinear or coplanar points) give volume 0 and many coplanar points (walls in depth images)
//! cannot corrupt the hull. Non-finite points are ignored. (A float-epsilon version of this code
//! lost up to 20% of the volume on rendered room depth; see the subsampling test.)

use std::collections::HashMap;

use glam::DVec3;

use crate::camera::Intrinsics;
use crate::image::DepthImage;
use crate::measures::cpu::back_project_points;

/// Grid of the exact predicates: points are snapped to `2^GRID_BITS` steps across their extent.
const GRID_BITS: u32 = 26;

type P = [i64; 3];

fn sub(a: P, b: P) -> [i128; 3] {
    [(a[0] - b[0]) as i128, (a[1] - b[1]) as i128, (a[2] - b[2]) as i128]
}

fn cross(u: [i128; 3], v: [i128; 3]) -> [i128; 3] {
    [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
}

fn dot(u: [i128; 3], v: [i128; 3]) -> i128 {
    u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
}

/// `6 × signed volume` of the tetrahedron `(a, b, c, p)`: positive when `p` lies on the side the
/// normal `(b − a) × (c − a)` points to. Exact: coordinates < 2^27, so every product fits i128.
fn orient(a: P, b: P, c: P, p: P) -> i128 {
    dot(cross(sub(b, a), sub(c, a)), sub(p, a))
}

struct Face {
    v: [usize; 3],
    /// `(b − a) × (c − a)`, exact.
    normal: [i128; 3],
    outside: Vec<usize>,
    alive: bool,
}

impl Face {
    fn new(pts: &[P], v: [usize; 3]) -> Face {
        Face {
            v,
            normal: cross(sub(pts[v[1]], pts[v[0]]), sub(pts[v[2]], pts[v[0]])),
            outside: Vec::new(),
            alive: true,
        }
    }
}

/// Volume (cubic units of the input) of the convex hull of `points`; 0 for degenerate input.
///
/// Quickhull with exact integer predicates: points are snapped to a grid of `2^26` steps across
/// their bounding box (relative quantisation ~1.5e-8 of the extent, far below the 1% the context
/// volume needs), after which every orientation test and the volume sum are exact in `i128`, so
/// coplanar, collinear and duplicate points cannot break the hull. Non-finite points are ignored.
pub(crate) fn convex_hull_volume(points: &[DVec3]) -> f64 {
    let finite: Vec<DVec3> = points.iter().copied().filter(|p| p.is_finite()).collect();
    if finite.len() < 4 {
        return 0.0;
    }
    let lo = finite.iter().fold(DVec3::INFINITY, |m, p| m.min(*p));
    let hi = finite.iter().fold(DVec3::NEG_INFINITY, |m, p| m.max(*p));
    let extent = (hi - lo).max_element();
    if extent <= 0.0 || !extent.is_finite() {
        return 0.0;
    }
    let step = extent / (1u64 << GRID_BITS) as f64;
    if step <= 0.0 {
        return 0.0;
    }
    let pts: Vec<P> = finite
        .iter()
        .map(|p| {
            let q = ((*p - lo) / step).round();
            [q.x as i64, q.y as i64, q.z as i64]
        })
        .collect();
    // Initial simplex: the farthest pair among the axis extremes, the farthest point from that
    // line, the farthest from that plane. Any of them zero: degenerate.
    let mut ext = [0usize; 6];
    for (i, p) in pts.iter().enumerate() {
        for axis in 0..3 {
            if p[axis] < pts[ext[2 * axis]][axis] {
                ext[2 * axis] = i;
            }
            if p[axis] > pts[ext[2 * axis + 1]][axis] {
                ext[2 * axis + 1] = i;
            }
        }
    }
    let (mut i0, mut i1, mut best) = (0, 0, 0i128);
    for &a in &ext {
        for &b in &ext {
            let d = sub(pts[a], pts[b]);
            if dot(d, d) > best {
                (i0, i1, best) = (a, b, dot(d, d));
            }
        }
    }
    if best == 0 {
        return 0.0;
    }
    let line = sub(pts[i1], pts[i0]);
    let off_line = |i: usize| {
        let c = cross(line, sub(pts[i], pts[i0]));
        dot(c, c)
    };
    let i2 = (0..pts.len()).max_by_key(|&i| off_line(i)).expect("non-empty");
    if off_line(i2) == 0 {
        return 0.0;
    }
    let i3 =
        (0..pts.len()).max_by_key(|&i| orient(pts[i0], pts[i1], pts[i2], pts[i]).abs()).expect("non-empty");
    if orient(pts[i0], pts[i1], pts[i2], pts[i3]) == 0 {
        return 0.0;
    }
    let mut faces: Vec<Face> = Vec::new();
    let mut edges: HashMap<(usize, usize), usize> = HashMap::new();
    for (v, opposite) in [([i0, i1, i2], i3), ([i0, i1, i3], i2), ([i0, i2, i3], i1), ([i1, i2, i3], i0)] {
        // Outward: the opposite vertex lies below.
        let v =
            if orient(pts[v[0]], pts[v[1]], pts[v[2]], pts[opposite]) > 0 { [v[0], v[2], v[1]] } else { v };
        let id = faces.len();
        for e in 0..3 {
            edges.insert((v[e], v[(e + 1) % 3]), id);
        }
        faces.push(Face::new(&pts, v));
    }
    let above = |f: &Face, p: usize| dot(f.normal, sub(pts[p], pts[f.v[0]]));
    for i in 0..pts.len() {
        if let Some(f) = faces.iter_mut().find(|f| above(f, i) > 0) {
            f.outside.push(i);
        }
    }
    let mut stack: Vec<usize> = (0..4).collect();
    let mut visible: Vec<usize> = Vec::new();
    let mut is_visible: HashMap<usize, bool> = HashMap::new();
    while let Some(fi) = stack.pop() {
        if !faces[fi].alive || faces[fi].outside.is_empty() {
            continue;
        }
        let face = &faces[fi];
        let apex = *face.outside.iter().max_by_key(|&&i| above(face, i)).expect("non-empty");
        // Visible faces: the connected region around fi (exact predicates keep it a disc).
        visible.clear();
        is_visible.clear();
        let mut todo = vec![fi];
        is_visible.insert(fi, true);
        while let Some(f) = todo.pop() {
            visible.push(f);
            let v = faces[f].v;
            for e in 0..3 {
                let Some(&nb) = edges.get(&(v[(e + 1) % 3], v[e])) else { continue };
                if is_visible.contains_key(&nb) {
                    continue;
                }
                let vis = above(&faces[nb], apex) > 0;
                is_visible.insert(nb, vis);
                if vis {
                    todo.push(nb);
                }
            }
        }
        let mut horizon: Vec<(usize, usize)> = Vec::new();
        for &f in &visible {
            let v = faces[f].v;
            for e in 0..3 {
                let (a, b) = (v[e], v[(e + 1) % 3]);
                let nb = edges.get(&(b, a)).copied();
                if nb.is_none_or(|nb| !is_visible.get(&nb).copied().unwrap_or(false)) {
                    horizon.push((a, b));
                }
            }
        }
        let mut orphans: Vec<usize> = Vec::new();
        for &f in &visible {
            faces[f].alive = false;
            let v = faces[f].v;
            for e in 0..3 {
                if edges.get(&(v[e], v[(e + 1) % 3])) == Some(&f) {
                    edges.remove(&(v[e], v[(e + 1) % 3]));
                }
            }
            orphans.append(&mut faces[f].outside);
        }
        let first_new = faces.len();
        for &(a, b) in &horizon {
            let id = faces.len();
            edges.insert((a, b), id);
            edges.insert((b, apex), id);
            edges.insert((apex, a), id);
            faces.push(Face::new(&pts, [a, b, apex]));
        }
        for i in orphans {
            if i == apex {
                continue;
            }
            if let Some(f) = faces[first_new..].iter_mut().find(|f| above(f, i) > 0) {
                f.outside.push(i);
            }
        }
        stack.extend(first_new..faces.len());
    }
    // 6 × volume, exactly: signed tetrahedra from a hull vertex to every face.
    let o = pts[i0];
    let six_volume: i128 =
        faces.iter().filter(|f| f.alive).map(|f| orient(pts[f.v[0]], pts[f.v[1]], pts[f.v[2]], o)).sum();
    six_volume.unsigned_abs() as f64 / 6.0 * step * step * step
}

/// ν ("Context", docs/measures.md#frame-difficulty (§7)): volume in m³ of the convex hull of the frame's back-projected valid
/// depth points (every `stride`-th row and column; 1 = all pixels) together with the camera centre
/// (the camera-frame origin). 0 when degenerate (flat, fewer than 4 points).
///
/// `tests/measures_difficulty.rs` measures how far strides 2 and 4 are from stride 1.
pub fn context_volume(depth: &DepthImage, k: &Intrinsics, stride: usize) -> f64 {
    let mut points = back_project_points(depth, k, stride);
    points.push(DVec3::ZERO);
    convex_hull_volume(&points)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::synth::Rng;

    #[test]
    fn unit_cube_and_interior_points() {
        let mut pts: Vec<DVec3> = (0..8)
            .map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        assert!((convex_hull_volume(&pts) - 1.0).abs() < 1e-12);
        let mut s = Rng::new(7);
        for _ in 0..2000 {
            pts.push(DVec3::new(s.f64(), s.f64(), s.f64()));
        }
        // Duplicates and points on faces too.
        pts.extend_from_slice(&pts.clone()[..50]);
        pts.push(DVec3::new(0.5, 0.5, 1.0));
        assert!((convex_hull_volume(&pts) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_inputs_give_zero() {
        assert_eq!(convex_hull_volume(&[]), 0.0);
        assert_eq!(convex_hull_volume(&[DVec3::ONE; 10]), 0.0);
        let line: Vec<DVec3> = (0..20).map(|i| DVec3::splat(i as f64)).collect();
        assert_eq!(convex_hull_volume(&line), 0.0);
        let plane: Vec<DVec3> = (0..100).map(|i| DVec3::new((i % 10) as f64, (i / 10) as f64, 2.0)).collect();
        assert_eq!(convex_hull_volume(&plane), 0.0);
        let tiny = [DVec3::ZERO, DVec3::X * 1e-300, DVec3::Y * 1e-300, DVec3::Z * 1e-300];
        assert!(convex_hull_volume(&tiny) < 1e-300);
        assert_eq!(convex_hull_volume(&[DVec3::ZERO, DVec3::X, DVec3::NAN, DVec3::Y]), 0.0);
    }

    #[test]
    fn random_points_in_a_ball_and_a_tetrahedron() {
        let mut s = Rng::new(11);
        let mut pts = Vec::new();
        while pts.len() < 20000 {
            let p = DVec3::new(s.f64(), s.f64(), s.f64()) * 2.0 - 1.0;
            if p.length() <= 1.0 {
                pts.push(p);
            }
        }
        // Points on the sphere's surface make the hull approach 4/3 π.
        for p in pts.iter_mut().take(5000) {
            *p = p.normalize();
        }
        let v = convex_hull_volume(&pts);
        let ball = 4.0 / 3.0 * std::f64::consts::PI;
        assert!(v < ball && v > 0.97 * ball, "{v} vs {ball}");
        let tet = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        assert!((convex_hull_volume(&tet) - 1.0 / 6.0).abs() < 1e-15);
    }
}

#[cfg(test)]
mod coplanar_tests {
    use super::*;

    #[test]
    fn grid_on_box_surface() {
        let mut pts = Vec::new();
        let n = 40;
        for i in 0..=n {
            for j in 0..=n {
                let (u, v) = (i as f64 / n as f64 * 2.0 - 1.0, j as f64 / n as f64 * 3.0 - 1.5);
                pts.push(DVec3::new(u, v, 2.0));
                pts.push(DVec3::new(u, -1.5, 0.5 + 1.5 * (j as f64 / n as f64)));
                pts.push(DVec3::new(1.0, v, 0.5 + 1.5 * (i as f64 / n as f64)));
            }
        }
        pts.push(DVec3::ZERO);
        let v = convex_hull_volume(&pts);
        let sub: Vec<DVec3> = pts.iter().copied().step_by(3).collect();
        let vs = convex_hull_volume(&sub);
        assert!(vs <= v * (1.0 + 1e-6), "{vs} vs {v}");
    }
}
