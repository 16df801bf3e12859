//! Convex hull volume in 3D (quickhull), for the context volume ν of docs/measures.md#frame-difficulty (§7).
//!
//! Robust by construction: points are snapped to an integer grid (2^26 steps across their extent)
//! and every predicate is exact, so degenerate inputs (fewer than 4 points, duplicates,
//! collinear or coplanar points) give volume 0 and many coplanar points (walls in depth images)
//! cannot corrupt the hull. Non-finite points are ignored. (A float-epsilon version of this code
//! lost up to 20% of the volume on rendered room depth; see the subsampling test.)
//!
//! Fast and exact: the snapped coordinates are integers in `[0, 2^26]`, so they, their
//! differences and every face normal `(b − a) × (c − a)` are exact in f64. Each orientation test
//! `n · p − n · a` is evaluated in f64 with a proven error bound (a filter, [`FILTER`]) and
//! recomputed in `i128` only when its sign is uncertain (points on or within rounding of a face's
//! plane); the volume is the exact `i128` sum of the faces' tetrahedra. The hull of the snapped
//! points is unique, and so is that sum whatever order the points are added in: the result has the
//! bits of an all-`i128` quickhull, which is kept as `reference` (the tests
//! compare the two bit for bit, and it handles extents below 2^-996, where the snapping is not
//! exact in f64).

use glam::DVec3;

use crate::camera::Intrinsics;
use crate::image::DepthImage;

/// Grid of the exact predicates: points are snapped to `2^GRID_BITS` steps across their extent.
const GRID_BITS: u32 = 26;

/// No face / no point.
const NONE: u32 = u32::MAX;

/// A snapped point: integer coordinates in `[0, 2^26]`, held as f64 (exact).
type Q = [f64; 3];

/// Half-width of the uncertain band of the f64 orientation filter, relative to `‖n‖₁`.
///
/// With coordinates in `[0, 2^26]` the normal `n` is exact in f64 and the test evaluates
/// `s̃ = fl(fl(n · p) − fl(n · a))` for the exact `s = n · (p − a)`. Each dot product of three
/// terms errs by at most `γ₃ Σ|nᵢ pᵢ| ≤ γ₃ 2^26 ‖n‖₁` (γ₃ = 3u/(1 − 3u), u = 2^-53, Higham), and
/// the subtraction by `u (|n · p| + |n · a|)(1 + γ₃) ≤ 2u 2^26 ‖n‖₁ (1 + γ₃)`: in all
/// `|s̃ − s| ≤ (8u + O(u²)) 2^26 ‖n‖₁`. The band is `2^-23 ‖n‖₁ = 16u · 2^26 ‖n‖₁`, twice that,
/// which also covers the rounding of `‖n‖₁` itself (relative `2u`). Outside the band the sign of
/// `s̃` is the sign of `s`; inside it `s` is recomputed exactly in `i128`. All values are integers
/// or sums of products of integers, so nothing underflows.
const FILTER: f64 = 1.0 / (1u64 << 23) as f64;

#[inline]
fn sub(a: Q, b: Q) -> Q {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Exact in f64 for differences of snapped points (|uᵢ|, |vᵢ| ≤ 2^26: products ≤ 2^52, their
/// difference ≤ 2^53, all integers).
#[inline]
fn cross(u: Q, v: Q) -> Q {
    [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
}

#[inline]
fn dot(u: Q, v: Q) -> f64 {
    u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
}

/// `u · v` exactly, for integer-valued `u` (|uᵢ| ≤ 2^53) and `v` (|vᵢ| ≤ 2^26).
#[inline]
fn dot_exact(u: Q, v: Q) -> i128 {
    (u[0] as i64 as i128) * (v[0] as i64 as i128)
        + (u[1] as i64 as i128) * (v[1] as i64 as i128)
        + (u[2] as i64 as i128) * (v[2] as i64 as i128)
}

/// Round half away from zero of `x ≥ 0` (`f64::round` without the libm call): the fraction
/// `x − trunc(x)` is exact for `0 ≤ x < 2^52`.
#[inline]
fn round_nonneg(x: f64) -> f64 {
    let t = (x as i64) as f64;
    if x - t >= 0.5 {
        t + 1.0
    } else {
        t
    }
}

/// The plane of a face `(a, b, c)`: `n = (b − a) × (c − a)` (exact), `off = fl(n · a)`, and the
/// half-width `eps` of the filter's uncertain band.
#[derive(Clone, Copy)]
struct Plane {
    n: Q,
    off: f64,
    eps: f64,
    a: Q,
}

impl Plane {
    /// The plane of `(a, b, c)` with the band `band · ‖n‖₁` ([`FILTER`]; the tests shrink it).
    fn new(a: Q, b: Q, c: Q, band: f64) -> Plane {
        let n = cross(sub(b, a), sub(c, a));
        Plane { n, off: dot(n, a), eps: (n[0].abs() + n[1].abs() + n[2].abs()) * band, a }
    }

    /// The sign of `n · (q − a)` (positive: `q` above, on the side `n` points to), exact, and its
    /// f64 value (approximate).
    #[inline]
    fn side(&self, q: Q) -> (i32, f64) {
        let s = dot(self.n, q) - self.off;
        if s > self.eps {
            (1, s)
        } else if s < -self.eps {
            (-1, s)
        } else {
            (dot_exact(self.n, sub(q, self.a)).signum() as i32, s)
        }
    }
}

/// A face of the hull under construction, counter-clockwise seen from outside.
struct Face {
    v: [u32; 3],
    /// The face across edge `e` (from `v[e]` to `v[e + 1]`).
    nb: [u32; 3],
    /// The outside set: points strictly above, with their coordinates.
    out: Vec<(Q, u32)>,
    /// The farthest point of the outside set (its index in `out`, by the f64 value) and that value.
    far: u32,
    far_d: f64,
    alive: bool,
}

/// The hull under construction: faces (alive or replaced) and their planes, by face index.
struct Hull<'p> {
    pts: &'p [Q],
    faces: Vec<Face>,
    planes: Vec<Plane>,
    /// Emptied outside sets, for reuse.
    pool: Vec<Vec<(Q, u32)>>,
}

impl Hull<'_> {
    /// Adds the face `v` (no neighbours yet, empty outside set); its index.
    fn add_face(&mut self, v: [u32; 3]) -> u32 {
        let [a, b, c] = v.map(|i| self.pts[i as usize]);
        self.planes.push(Plane::new(a, b, c, FILTER));
        let out = self.pool.pop().unwrap_or_default();
        self.faces.push(Face { v, nb: [NONE; 3], out, far: NONE, far_d: 0.0, alive: true });
        (self.faces.len() - 1) as u32
    }

    /// [`Plane::side`] of face `f`.
    #[inline]
    fn side(&self, f: u32, q: Q) -> (i32, f64) {
        self.planes[f as usize].side(q)
    }

    /// Puts `p` in the outside set of the first face of `faces` it lies strictly above; `false`
    /// when it is above none.
    #[inline]
    fn assign(&mut self, q: Q, p: u32, faces: std::ops::Range<u32>) -> bool {
        for f in faces {
            let (sign, s) = self.side(f, q);
            if sign > 0 {
                let face = &mut self.faces[f as usize];
                if face.far == NONE || s > face.far_d {
                    face.far = face.out.len() as u32;
                    face.far_d = s;
                }
                face.out.push((q, p));
                return true;
            }
        }
        false
    }
}

/// Volume (cubic units of the input) of the convex hull of `points`; 0 for degenerate input.
pub(crate) fn convex_hull_volume(points: &[DVec3]) -> f64 {
    let mut lo = DVec3::INFINITY;
    let mut hi = DVec3::NEG_INFINITY;
    let mut count = 0usize;
    for p in points {
        if p.is_finite() {
            lo = lo.min(*p);
            hi = hi.max(*p);
            count += 1;
        }
    }
    if count < 4 {
        return 0.0;
    }
    let extent = (hi - lo).max_element();
    if extent <= 0.0 || !extent.is_finite() {
        return 0.0;
    }
    let step = extent / (1u64 << GRID_BITS) as f64;
    if step <= 0.0 {
        return 0.0;
    }
    if !step.is_normal() {
        // Extents below 2^-996: `extent / 2^26` is inexact, the snapped coordinates may leave
        // [0, 2^26] and the f64 arithmetic here would not be exact. The reference handles it.
        return reference::convex_hull_volume(points);
    }
    let mut pts: Vec<Q> = Vec::with_capacity(count);
    for p in points {
        if p.is_finite() {
            let q = (*p - lo) / step;
            pts.push([round_nonneg(q.x), round_nonneg(q.y), round_nonneg(q.z)]);
        }
    }
    let n = pts.len();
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
    // The farthest pair among the extremes (squared distances exact in i128).
    let (mut i0, mut i1, mut best) = (0, 0, 0i128);
    for &a in &ext {
        for &b in &ext {
            let d = sub(pts[a], pts[b]);
            let dd = dot_exact(d, d);
            if dd > best {
                (i0, i1, best) = (a, b, dd);
            }
        }
    }
    if best == 0 {
        return 0.0;
    }
    // The farthest point from that line (by f64; the chosen point checked exactly, and an exact
    // scan when that check fails).
    let line = sub(pts[i1], pts[i0]);
    let off_line = |i: usize| cross(line, sub(pts[i], pts[i0]));
    let off_line_exact = |i: usize| {
        let c = off_line(i); // |line × d| components ≤ 2^53: exact
        dot_exact(c, c) != 0
    };
    let mut i2 = 0;
    let mut best2 = -1.0;
    for i in 0..n {
        let c = off_line(i);
        let d = dot(c, c);
        if d > best2 {
            (i2, best2) = (i, d);
        }
    }
    if !off_line_exact(i2) {
        match (0..n).find(|&i| off_line_exact(i)) {
            Some(i) => i2 = i,
            None => return 0.0,
        }
    }
    let normal = cross(line, sub(pts[i2], pts[i0]));
    let plane = |i: usize| dot(normal, sub(pts[i], pts[i0]));
    let mut i3 = 0;
    let mut best3 = -1.0;
    for i in 0..n {
        let d = plane(i).abs();
        if d > best3 {
            (i3, best3) = (i, d);
        }
    }
    if dot_exact(normal, sub(pts[i3], pts[i0])) == 0 {
        match (0..n).find(|&i| dot_exact(normal, sub(pts[i], pts[i0])) != 0) {
            Some(i) => i3 = i,
            None => return 0.0,
        }
    }
    let mut hull = Hull { pts: &pts, faces: Vec::new(), planes: Vec::new(), pool: Vec::new() };
    let (i0, i1, i2, i3) = (i0 as u32, i1 as u32, i2 as u32, i3 as u32);
    // The initial simplex, oriented outward: (i0, a, b) has i3 below it, and the other three
    // faces run every edge the opposite way, so they are outward too.
    let below = dot_exact(normal, sub(pts[i3 as usize], pts[i0 as usize])) < 0;
    let (a, b) = if below { (i1, i2) } else { (i2, i1) };
    let tet = [[i0, a, b], [i0, i3, a], [a, i3, b], [i0, b, i3]];
    for v in tet {
        hull.add_face(v);
    }
    link_all(&mut hull.faces, 0..4);
    for (p, &q) in pts.iter().enumerate() {
        hull.assign(q, p as u32, 0..4);
    }
    let mut stack: Vec<u32> = (0..4).collect();
    let mut visible: Vec<u32> = Vec::new();
    let mut todo: Vec<u32> = Vec::new();
    // Per face: the stamp of the last iteration that tested it, and whether it was visible then.
    let mut seen: Vec<(u32, bool)> = vec![(0, false); 4];
    let mut stamp = 0u32;
    let mut horizon: Vec<(u32, u32, u32)> = Vec::new();
    let mut start_of: Vec<u32> = vec![NONE; n];
    while let Some(fi) = stack.pop() {
        let face = &hull.faces[fi as usize];
        if !face.alive || face.out.is_empty() {
            continue;
        }
        // The farthest outside point by the f64 values. Any point strictly above `fi` (which every
        // point of its outside set is, exactly) is a valid next vertex; the farthest keeps
        // quickhull's order.
        let (apex_q, apex) = face.out[face.far as usize];
        stamp += 1;
        seen.resize(hull.faces.len(), (0, false));
        visible.clear();
        todo.clear();
        todo.push(fi);
        seen[fi as usize] = (stamp, true);
        while let Some(f) = todo.pop() {
            visible.push(f);
            for e in 0..3 {
                let nb = hull.faces[f as usize].nb[e];
                if seen[nb as usize].0 == stamp {
                    continue;
                }
                let vis = hull.side(nb, apex_q).0 > 0;
                seen[nb as usize] = (stamp, vis);
                if vis {
                    todo.push(nb);
                }
            }
        }
        horizon.clear();
        for &f in &visible {
            for e in 0..3 {
                let nb = hull.faces[f as usize].nb[e];
                // Every neighbour of a visible face was tested in this iteration.
                if seen[nb as usize] != (stamp, true) {
                    horizon.push((hull.faces[f as usize].v[e], hull.faces[f as usize].v[(e + 1) % 3], nb));
                }
            }
        }
        let first_new = hull.faces.len() as u32;
        for &(a, b, outer) in &horizon {
            let id = hull.add_face([a, b, apex]);
            hull.faces[id as usize].nb[0] = outer;
            let o = &mut hull.faces[outer as usize];
            let j = (0..3)
                .find(|&j| o.v[j] == b && o.v[(j + 1) % 3] == a)
                .expect("the horizon edge is the outer face's");
            o.nb[j] = id;
            start_of[a as usize] = id;
        }
        for id in first_new..hull.faces.len() as u32 {
            let b = hull.faces[id as usize].v[1];
            // The horizon is a simple cycle (the visible region is a disc), so the new face of the
            // horizon edge starting at `b` is the neighbour across `(b, apex)`.
            let g = start_of[b as usize];
            debug_assert!(hull.faces[g as usize].v[0] == b && g >= first_new);
            hull.faces[id as usize].nb[1] = g;
            hull.faces[g as usize].nb[2] = id;
        }
        let end_new = hull.faces.len() as u32;
        for &f in &visible {
            let face = &mut hull.faces[f as usize];
            face.alive = false;
            let mut out = std::mem::take(&mut face.out);
            for &(q, p) in &out {
                if p != apex {
                    hull.assign(q, p, first_new..end_new);
                }
            }
            out.clear();
            hull.pool.push(out);
        }
        stack.extend(first_new..end_new);
    }
    // 6 × volume, exactly: signed tetrahedra from a hull vertex to every face.
    let o = pts[i0 as usize];
    let six_volume: i128 = hull
        .faces
        .iter()
        .zip(&hull.planes)
        .filter(|(f, _)| f.alive)
        .map(|(f, pl)| dot_exact(pl.n, sub(o, pts[f.v[0] as usize])))
        .sum();
    six_volume.unsigned_abs() as f64 / 6.0 * step * step * step
}

/// Links the neighbours of faces `range` among themselves (by shared edges).
fn link_all(faces: &mut [Face], range: std::ops::Range<usize>) {
    for f in range.clone() {
        for e in 0..3 {
            let (a, b) = (faces[f].v[e], faces[f].v[(e + 1) % 3]);
            let g = range
                .clone()
                .find(|&g| (0..3).any(|j| faces[g].v[j] == b && faces[g].v[(j + 1) % 3] == a))
                .expect("closed");
            faces[f].nb[e] = g as u32;
        }
    }
}

/// ν ("Context", docs/measures.md#frame-difficulty (§7)): volume in m³ of the convex hull of the frame's back-projected valid
/// depth points (every `stride`-th row and column; 1 = all pixels) together with the camera centre
/// (the camera-frame origin). 0 when degenerate (flat, fewer than 4 points).
///
/// `tests/suite/measures_difficulty.rs` measures how far strides 2 and 4 are from stride 1.
pub fn context_volume(depth: &DepthImage, k: &Intrinsics, stride: usize) -> f64 {
    let mut points = back_project_points(depth, k, stride);
    points.push(DVec3::ZERO);
    convex_hull_volume(&points)
}

/// The all-`i128` quickhull (HashMap edges, exact predicates everywhere) that the filtered code
/// replaced: the fallback for extents whose grid step is subnormal, and the tests' reference.
mod reference {
    use std::collections::HashMap;

    use glam::DVec3;

    use super::GRID_BITS;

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
    pub(super) fn convex_hull_volume(points: &[DVec3]) -> f64 {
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
        let i3 = (0..pts.len())
            .max_by_key(|&i| orient(pts[i0], pts[i1], pts[i2], pts[i]).abs())
            .expect("non-empty");
        if orient(pts[i0], pts[i1], pts[i2], pts[i3]) == 0 {
            return 0.0;
        }
        let mut faces: Vec<Face> = Vec::new();
        let mut edges: HashMap<(usize, usize), usize> = HashMap::new();
        for (v, opposite) in [([i0, i1, i2], i3), ([i0, i1, i3], i2), ([i0, i2, i3], i1), ([i1, i2, i3], i0)]
        {
            // Outward: the opposite vertex lies below.
            let v = if orient(pts[v[0]], pts[v[1]], pts[v[2]], pts[opposite]) > 0 {
                [v[0], v[2], v[1]]
            } else {
                v
            };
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
}

/// Back-projects the valid depth pixels (`z > 0`, finite) on every `stride`-th row and column into
/// the camera frame (metres).
pub(crate) fn back_project_points(depth: &DepthImage, k: &Intrinsics, stride: usize) -> Vec<DVec3> {
    crate::measures::reference::check_size(depth.width, depth.height, k);
    let stride = stride.max(1);
    let mut out = Vec::new();
    for r in (0..depth.height).step_by(stride) {
        for c in (0..depth.width).step_by(stride) {
            let z = *depth.get(c, r);
            if z > 0.0 && z.is_finite() {
                out.push(k.back_project(c as f64, r as f64, z as f64));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    use relocbench_rng::Rng;

    /// The filtered hull and the all-`i128` reference, bit for bit.
    fn assert_same(points: &[DVec3], what: &str) {
        let (fast, exact) = (convex_hull_volume(points), reference::convex_hull_volume(points));
        assert_eq!(fast.to_bits(), exact.to_bits(), "{what}: {fast} vs reference {exact}");
    }

    #[test]
    fn matches_the_reference_bit_for_bit_on_random_and_degenerate_inputs() {
        let mut s = Rng::new(21);
        let mut nonzero = 0;
        for case in 0..400 {
            let n = [4, 5, 7, 12, 40, 300, 3000][case % 7];
            let kind = case / 7 % 8;
            let scale = [1.0, 1e-3, 1e5, 1e-280, 1e280][case % 5];
            let offset = DVec3::new(s.range(-1e3, 1e3), s.f64(), 7.0) * scale;
            let mut pts: Vec<DVec3> = (0..n)
                .map(|_| match kind {
                    // Uniform in a cube, and gaussian.
                    0 => DVec3::new(s.f64(), s.f64(), s.f64()),
                    1 => DVec3::new(s.normal(), s.normal(), s.normal()),
                    // On a sphere: every point a vertex.
                    2 => DVec3::new(s.normal(), s.normal(), s.normal()).normalize(),
                    // A small integer lattice: duplicates, many coplanar and collinear points.
                    3 => DVec3::new(s.below(4) as f64, s.below(3) as f64, s.below(5) as f64),
                    // On the faces of a box (coplanar), and on two planes only.
                    4 => {
                        let mut p = DVec3::new(s.f64(), s.f64(), s.f64());
                        p[s.below(3)] = s.below(2) as f64;
                        p
                    }
                    5 => DVec3::new(s.f64(), s.f64(), s.below(2) as f64 * 0.5),
                    // Flat (volume 0) and nearly flat.
                    6 => DVec3::new(s.f64(), s.f64(), 0.25),
                    _ => DVec3::new(s.f64(), s.f64(), 0.25 + s.f64() * 1e-9),
                })
                .map(|p| p * scale + offset)
                .collect();
            if case % 3 == 0 {
                pts.extend_from_slice(&pts.clone()[..n / 2]);
                pts.push(DVec3::NAN);
            }
            nonzero += (convex_hull_volume(&pts) > 0.0) as usize;
            assert_same(&pts, &format!("case {case} (kind {kind}, {n} points, scale {scale:e})"));
        }
        assert!(nonzero > 200, "{nonzero} non-degenerate cases");
    }

    /// Depth of a box room with a box of furniture seen from `eye` towards `target`, `w × h` pixels,
    /// in whole millimetres (as a depth PNG holds it): a ray cast, as a renderer would.
    fn room_depth(k: &Intrinsics, eye: DVec3, target: DVec3) -> DepthImage {
        let (room_lo, room_hi) = (DVec3::new(-2.0, -1.5, 0.0), DVec3::new(3.0, 2.5, 2.6));
        let (box_lo, box_hi) = (DVec3::new(0.5, 0.2, 0.0), DVec3::new(1.4, 1.0, 0.8));
        let f = (target - eye).normalize();
        let x = f.cross(DVec3::Z).normalize();
        let y = f.cross(x);
        let mut data = Vec::new();
        for r in 0..k.height {
            for c in 0..k.width {
                let d = x * ((c as f64 - k.cx) / k.fx) + y * ((r as f64 - k.cy) / k.fy) + f;
                // Leaving the room: the nearest wall ahead.
                let mut t = f64::INFINITY;
                for a in 0..3 {
                    let wall = if d[a] > 0.0 { room_hi[a] } else { room_lo[a] };
                    if d[a] != 0.0 {
                        t = t.min((wall - eye[a]) / d[a]);
                    }
                }
                // Entering the box, if the ray hits it first.
                let (t0, t1) = (0..3).fold((0.0f64, t), |(t0, t1), a| {
                    let (u, v) = ((box_lo[a] - eye[a]) / d[a], (box_hi[a] - eye[a]) / d[a]);
                    (t0.max(u.min(v)), t1.min(u.max(v)))
                });
                if t0 < t1 {
                    t = t0;
                }
                data.push(((t * 1000.0).round() / 1000.0) as f32);
            }
        }
        DepthImage::from_vec(k.width, k.height, data)
    }

    #[test]
    fn matches_the_reference_bit_for_bit_on_room_depth() {
        let k = Intrinsics::RIO10.scaled(0.25);
        for (eye, target) in [
            (DVec3::new(-1.5, -1.0, 1.2), DVec3::new(1.0, 2.0, 0.5)),
            (DVec3::new(2.5, 2.0, 1.5), DVec3::new(1.0, 0.5, 0.4)),
            (DVec3::new(0.0, 0.0, 1.0), DVec3::new(3.0, 0.0, 1.0)), // facing a wall square on
        ] {
            let depth = room_depth(&k, eye, target);
            for stride in [1, 2, 3] {
                let mut pts = back_project_points(&depth, &k, stride);
                pts.push(DVec3::ZERO);
                let v = convex_hull_volume(&pts);
                assert!(v > 0.1, "{v}");
                assert_same(&pts, &format!("room from {eye}, stride {stride}"));
                assert_eq!(context_volume(&depth, &k, stride).to_bits(), v.to_bits());
            }
        }
    }

    #[test]
    fn the_filter_gives_exact_signs_and_fails_without_its_band() {
        // Faces with coordinates up to 2^26 and points exactly on their planes, or one grid step
        // off: the f64 value of n · (p − a) has rounding error far above 1 there.
        let mut s = Rng::new(5);
        let big = (1u64 << 26) as f64;
        let mut rnd = |lo: f64, hi: f64| (s.range(lo, hi)).floor();
        let (mut wrong_without_band, mut tested) = (0, 0);
        for _ in 0..2000 {
            let a: Q = [rnd(0.0, big / 2.0), rnd(0.0, big / 2.0), rnd(0.0, big / 2.0)];
            let u: Q = [rnd(-big / 8.0, big / 8.0), rnd(-big / 8.0, big / 8.0), rnd(-big / 8.0, big / 8.0)];
            let v: Q = [rnd(-big / 8.0, big / 8.0), rnd(-big / 8.0, big / 8.0), rnd(-big / 8.0, big / 8.0)];
            let b = [a[0] + u[0], a[1] + u[1], a[2] + u[2]];
            let c = [a[0] + v[0], a[1] + v[1], a[2] + v[2]];
            let plane = Plane::new(a, b, c, FILTER);
            let no_band = Plane::new(a, b, c, 0.0);
            for (i, j) in [(1.0, 1.0), (-1.0, 2.0), (2.0, -1.0), (0.5, 0.5), (-0.5, 1.0)] {
                for off in [[0.0; 3], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]] {
                    let p: Q = [0, 1, 2].map(|k| a[k] + i * u[k] + j * v[k] + off[k]);
                    if p.iter().any(|&x| x < 0.0 || x > big || x.fract() != 0.0) {
                        continue;
                    }
                    let exact = dot_exact(plane.n, sub(p, a)).signum() as i32;
                    assert_eq!(plane.side(p).0, exact, "{a:?} {b:?} {c:?} {p:?}");
                    wrong_without_band += (no_band.side(p).0 != exact) as usize;
                    tested += 1;
                }
            }
        }
        // The negative control: without the band the f64 sign is wrong for some of these points.
        assert!(tested > 10_000, "{tested}");
        assert!(wrong_without_band > 100, "{wrong_without_band} of {tested} wrong without the band");
    }

    #[test]
    fn the_snapping_rounds_as_f64_round() {
        let mut s = Rng::new(3);
        for x in [0.0, 0.5, 1.5, 2.5, 0.49999999999999994, 4503599627370495.5, 67108864.0, 67108863.5] {
            assert_eq!(round_nonneg(x), x.round(), "{x}");
        }
        for _ in 0..100_000 {
            let x = s.f64() * (1u64 << 26) as f64;
            assert_eq!(round_nonneg(x), x.round(), "{x}");
            let h = x.floor() + 0.5;
            assert_eq!(round_nonneg(h), h.round(), "{h}");
        }
    }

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
