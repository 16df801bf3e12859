//! Convex hull volume in 3D (quickhull, f64), for the context volume ν of SPEC §7.
//!
//! Robust by construction for this use: degenerate inputs (fewer than 4 points, duplicates,
//! collinear or coplanar points, or a spread below the tolerance) give volume 0 instead of a
//! panic; non-finite points are ignored. The tolerance is relative to the points' extent.

use std::collections::HashMap;

use glam::DVec3;

use crate::camera::Intrinsics;
use crate::image::DepthImage;
use crate::measures::cpu::back_project_points;

struct Face {
    v: [usize; 3],
    normal: DVec3,
    offset: f64,
    outside: Vec<usize>,
    alive: bool,
}

impl Face {
    fn new(points: &[DVec3], v: [usize; 3]) -> Face {
        let (a, b, c) = (points[v[0]], points[v[1]], points[v[2]]);
        let normal = (b - a).cross(c - a).normalize_or_zero();
        Face { v, normal, offset: normal.dot(a), outside: Vec::new(), alive: true }
    }

    fn distance(&self, p: DVec3) -> f64 {
        self.normal.dot(p) - self.offset
    }
}

/// Volume (cubic units of the input) of the convex hull of `points`. 0 for degenerate input.
pub fn convex_hull_volume(points: &[DVec3]) -> f64 {
    let pts: Vec<DVec3> = points.iter().copied().filter(|p| p.is_finite()).collect();
    if pts.len() < 4 {
        return 0.0;
    }
    // Initial simplex: the extreme pair among the axis extremes, then the farthest from that line,
    // then the farthest from that plane.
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
    let extent = (0..3).map(|a| pts[ext[2 * a + 1]][a] - pts[ext[2 * a]][a]).fold(0.0, f64::max);
    let max_abs = pts.iter().fold(0.0f64, |m, p| m.max(p.abs().max_element()));
    let eps = 1e-12 * max_abs.max(extent) + 1e-9 * extent;
    if !(extent > 0.0) || extent <= eps {
        return 0.0;
    }
    let (mut i0, mut i1, mut best) = (0, 0, -1.0);
    for &a in &ext {
        for &b in &ext {
            let d = pts[a].distance_squared(pts[b]);
            if d > best {
                (i0, i1, best) = (a, b, d);
            }
        }
    }
    let dir = (pts[i1] - pts[i0]).normalize();
    let line_dist = |p: DVec3| (p - pts[i0]).reject_from_normalized(dir).length();
    let i2 =
        (0..pts.len()).max_by(|&a, &b| line_dist(pts[a]).total_cmp(&line_dist(pts[b]))).expect("non-empty");
    if line_dist(pts[i2]) <= eps {
        return 0.0;
    }
    let n = (pts[i1] - pts[i0]).cross(pts[i2] - pts[i0]).normalize();
    let plane_dist = |p: DVec3| n.dot(p - pts[i0]);
    let i3 = (0..pts.len())
        .max_by(|&a, &b| plane_dist(pts[a]).abs().total_cmp(&plane_dist(pts[b]).abs()))
        .expect("non-empty");
    if plane_dist(pts[i3]).abs() <= eps {
        return 0.0;
    }
    let centre = (pts[i0] + pts[i1] + pts[i2] + pts[i3]) / 4.0;
    let mut faces: Vec<Face> = Vec::new();
    let mut edges: HashMap<(usize, usize), usize> = HashMap::new();
    let add_face = |faces: &mut Vec<Face>, edges: &mut HashMap<(usize, usize), usize>, v: [usize; 3]| {
        let mut f = Face::new(&pts, v);
        if f.distance(centre) > 0.0 {
            f = Face::new(&pts, [v[0], v[2], v[1]]);
        }
        let id = faces.len();
        let w = f.v;
        for e in 0..3 {
            edges.insert((w[e], w[(e + 1) % 3]), id);
        }
        faces.push(f);
        id
    };
    for v in [[i0, i1, i2], [i0, i1, i3], [i0, i2, i3], [i1, i2, i3]] {
        add_face(&mut faces, &mut edges, v);
    }
    for (i, &p) in pts.iter().enumerate() {
        if [i0, i1, i2, i3].contains(&i) {
            continue;
        }
        if let Some(f) = faces.iter_mut().find(|f| f.distance(p) > eps) {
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
        let apex = *face
            .outside
            .iter()
            .max_by(|&&a, &&b| face.distance(pts[a]).total_cmp(&face.distance(pts[b])))
            .expect("non-empty");
        let p = pts[apex];
        // Visible faces: connected region around fi (flood fill across edges).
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
                let vis = faces[nb].alive && faces[nb].distance(p) > eps;
                is_visible.insert(nb, vis);
                if vis {
                    todo.push(nb);
                }
            }
        }
        // Horizon: edges of visible faces whose neighbour is not visible.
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
            let f = Face::new(&pts, [a, b, apex]);
            let id = faces.len();
            edges.insert((a, b), id);
            edges.insert((b, apex), id);
            edges.insert((apex, a), id);
            faces.push(f);
        }
        for i in orphans {
            if i == apex {
                continue;
            }
            let q = pts[i];
            if let Some(f) = faces[first_new..].iter_mut().find(|f| f.distance(q) > eps) {
                f.outside.push(i);
            }
        }
        stack.extend(first_new..faces.len());
    }
    let volume: f64 = faces
        .iter()
        .filter(|f| f.alive)
        .map(|f| {
            let (a, b, c) = (pts[f.v[0]] - centre, pts[f.v[1]] - centre, pts[f.v[2]] - centre);
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    volume.abs()
}

/// ν ("Context", SPEC §7): volume in m³ of the convex hull of the frame's back-projected valid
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

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn unit_cube_and_interior_points() {
        let mut pts: Vec<DVec3> = (0..8)
            .map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        assert!((convex_hull_volume(&pts) - 1.0).abs() < 1e-12);
        let mut s = 7;
        for _ in 0..2000 {
            pts.push(DVec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)));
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
        let mut s = 11;
        let mut pts = Vec::new();
        while pts.len() < 20000 {
            let p = DVec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 2.0 - 1.0;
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
