//! Joining the `objectId` labels of a 3RScan/RIO10 labels PLY onto an OBJ model (docs/rendering.md#models (§3)).
//!
//! In 3RScan v2 the OBJ and the PLY have the same vertices in the same order, so the id is taken by
//! position index ([`LabelJoin::ByIndex`]). Where the counts differ, every OBJ position takes the id
//! of the nearest PLY vertex ([`LabelJoin::NearestVertex`], Euclidean distance, a k-d tree
//! search; ties go to the lower PLY index), and the loader warns with both counts.

use glam::Vec3;
use rayon::prelude::*;

use crate::model::ply::PlyMesh;
use crate::model::Model;

/// How labels were joined by [`join_labels_counted`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum LabelJoin {
    /// By position index: the PLY has exactly one vertex per OBJ position.
    ByIndex,
    /// The counts differ: each OBJ position took the id of the nearest PLY vertex.
    NearestVertex {
        /// Number of OBJ positions.
        obj_vertices: usize,
        /// Number of PLY vertices.
        ply_vertices: usize,
    },
    /// The PLY has no `objectId` property (or no vertices); the model is unchanged.
    NoObjectIds,
}

/// Sets `model.instance_ids` from the `objectId` of `labels`, through [`Model::source_index`]
/// when present; `n_src` is the OBJ's real position count (which counts unreferenced `v` lines
/// too). See the module docs for the rule; the caller reports the outcome.
pub(crate) fn join_labels_counted(model: &mut Model, n_src: usize, labels: &PlyMesh) -> LabelJoin {
    let Some(ids) = labels.object_ids.as_ref().filter(|ids| !ids.is_empty()) else {
        return LabelJoin::NoObjectIds;
    };
    let src: Vec<u32> = match &model.source_index {
        Some(s) => s.clone(),
        None => (0..model.positions.len() as u32).collect(),
    };
    if n_src == ids.len() {
        model.instance_ids = Some(src.iter().map(|&s| ids.get(s as usize).copied().unwrap_or(0)).collect());
        return LabelJoin::ByIndex;
    }
    let tree = KdTree::new(&labels.positions);
    // One query per source position (seam copies share it): the first vertex of each.
    let n = model.positions.len();
    let mut query_of = vec![u32::MAX; n_src.max(src.iter().map(|&s| s as usize + 1).max().unwrap_or(0))];
    let mut queries: Vec<u32> = Vec::with_capacity(n);
    for (v, &s) in src.iter().enumerate() {
        if query_of[s as usize] == u32::MAX {
            query_of[s as usize] = queries.len() as u32;
            queries.push(v as u32);
        }
    }
    let found: Vec<u32> = queries
        .par_iter()
        .map(|&v| tree.nearest(model.positions[v as usize]).map_or(0, |k| ids[k as usize]))
        .collect();
    model.instance_ids = Some(src.iter().map(|&s| found[query_of[s as usize] as usize]).collect());
    LabelJoin::NearestVertex { obj_vertices: n_src, ply_vertices: ids.len() }
}

/// Leaf size of the k-d tree.
const LEAF: usize = 8;

/// A balanced k-d tree over points for exact nearest-neighbour queries (implicit layout: the
/// node of the index range `lo..hi` is its median `mid = (lo + hi) / 2`, split on `axis[mid]`;
/// ranges of at most [`LEAF`] points are scanned). Non-finite points are left out.
pub(crate) struct KdTree {
    /// The finite points in tree order (contiguous leaves, no indirection while searching).
    points: Vec<Vec3>,
    /// Original index of each point in tree order.
    order: Vec<u32>,
    /// Split axis of the node at each median position.
    axis: Vec<u8>,
}

impl KdTree {
    /// Builds the tree (`O(n log n)`), splitting each node on the axis of largest extent.
    pub(crate) fn new(points: &[Vec3]) -> Self {
        let mut order: Vec<u32> =
            (0..points.len() as u32).filter(|&i| points[i as usize].is_finite()).collect();
        let mut axis = vec![0u8; order.len()];
        build(points, &mut order, &mut axis);
        let points = order.iter().map(|&i| points[i as usize]).collect();
        KdTree { points, order, axis }
    }

    /// Index of the point nearest to `q` (ties: lowest index); `None` when there are no finite
    /// points or `q` is not finite.
    pub(crate) fn nearest(&self, q: Vec3) -> Option<u32> {
        if self.order.is_empty() || !q.is_finite() {
            return None;
        }
        let mut best = (f32::INFINITY, u32::MAX);
        self.search(0, self.order.len(), q, &mut best);
        Some(best.1)
    }

    fn search(&self, lo: usize, hi: usize, q: Vec3, best: &mut (f32, u32)) {
        let visit = |k: usize, best: &mut (f32, u32)| {
            let d = self.points[k].distance_squared(q);
            if d < best.0 || (d == best.0 && self.order[k] < best.1) {
                *best = (d, self.order[k]);
            }
        };
        if hi - lo <= LEAF {
            for k in lo..hi {
                visit(k, best);
            }
            return;
        }
        let mid = (lo + hi) / 2;
        let a = self.axis[mid] as usize;
        visit(mid, best);
        let diff = q[a] - self.points[mid][a];
        let (near, far) = if diff < 0.0 { ((lo, mid), (mid + 1, hi)) } else { ((mid + 1, hi), (lo, mid)) };
        self.search(near.0, near.1, q, best);
        // `<=` so that a point at exactly the best distance with a lower index is still found.
        if diff * diff <= best.0 {
            self.search(far.0, far.1, q, best);
        }
    }
}

fn build(points: &[Vec3], order: &mut [u32], axis: &mut [u8]) {
    if order.len() <= LEAF {
        return;
    }
    let (lo, hi) = order.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), &i| {
        let p = points[i as usize];
        (lo.min(p), hi.max(p))
    });
    let ext = hi - lo;
    let a = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&i, &j| points[i as usize][a].total_cmp(&points[j as usize][a]));
    axis[mid] = a as u8;
    let (ol, or) = order.split_at_mut(mid);
    let (al, ar) = axis.split_at_mut(mid);
    let (or, ar) = (&mut or[1..], &mut ar[1..]);
    if ol.len() > 4096 {
        rayon::join(|| build(points, ol, al), || build(points, or, ar));
    } else {
        build(points, ol, al);
        build(points, or, ar);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(points: &[Vec3], q: Vec3) -> u32 {
        let mut best = (f32::INFINITY, 0);
        for (i, p) in points.iter().enumerate() {
            let d = p.distance_squared(q);
            if d < best.0 {
                best = (d, i as u32);
            }
        }
        best.1
    }

    #[test]
    fn kd_tree_matches_brute_force() {
        // Clustered points on two planes plus a few far outliers (the crate's seeded PRNG).
        let mut s = relocbench_rng::Rng::new(0x1234_5678);
        let mut rnd = || s.f64() as f32;
        let mut pts = Vec::new();
        for _ in 0..2000 {
            pts.push(Vec3::new(rnd() * 4.0, rnd() * 3.0, 0.0));
            pts.push(Vec3::new(rnd() * 4.0, 3.0, rnd() * 2.5));
        }
        pts.push(Vec3::new(40.0, -7.0, 3.0));
        pts.push(Vec3::NAN);
        let grid = KdTree::new(&pts);
        for _ in 0..500 {
            let q = Vec3::new(rnd() * 10.0 - 3.0, rnd() * 10.0 - 3.0, rnd() * 6.0 - 2.0);
            let g = grid.nearest(q).unwrap();
            let b = brute(&pts, q);
            assert_eq!(g, b, "query {q}");
        }
        assert_eq!(grid.nearest(Vec3::new(100.0, 0.0, 0.0)), Some(4000));
        assert_eq!(grid.nearest(Vec3::NAN), None);
        assert_eq!(KdTree::new(&[]).nearest(Vec3::ZERO), None);
        assert_eq!(KdTree::new(&[Vec3::ONE]).nearest(Vec3::ZERO), Some(0));
        // Ties go to the lowest index, also across a split and among many duplicates.
        let two = [Vec3::X, -Vec3::X];
        assert_eq!(KdTree::new(&two).nearest(Vec3::ZERO), Some(0));
        let mut dups = vec![Vec3::ONE; 100];
        dups.extend(vec![Vec3::ZERO; 100]);
        dups.push(Vec3::ONE);
        assert_eq!(KdTree::new(&dups).nearest(Vec3::splat(0.9)), Some(0));
        assert_eq!(KdTree::new(&dups).nearest(Vec3::splat(0.1)), Some(100));
        // Negative control: the brute force is not trivially satisfied.
        assert_ne!(brute(&dups, Vec3::splat(0.1)), brute(&dups, Vec3::splat(0.9)));
    }
}
