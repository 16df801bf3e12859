//! Joining the `objectId` labels of a 3RScan/RIO10 labels PLY onto an OBJ model (SPEC §3).
//!
//! In 3RScan v2 the OBJ and the PLY have the same vertices in the same order, so the id is taken by
//! position index ([`LabelJoin::ByIndex`]). Where the counts differ, every OBJ position takes the id
//! of the nearest PLY vertex ([`LabelJoin::NearestVertex`], Euclidean distance, a uniform grid
//! search; ties go to the lower PLY index), and a warning with both counts is logged.

use glam::Vec3;
use rayon::prelude::*;

use crate::model::ply::PlyMesh;
use crate::model::Model;

/// How labels were joined by [`join_labels`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabelJoin {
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
/// when present. The OBJ position count is taken as `max(source_index) + 1` (or the vertex count);
/// see the module docs for the rule.
pub fn join_labels(model: &mut Model, labels: &PlyMesh) -> LabelJoin {
    let n_src = match &model.source_index {
        Some(s) => s.iter().map(|&i| i as usize + 1).max().unwrap_or(0),
        None => model.positions.len(),
    };
    join_labels_counted(model, n_src, labels)
}

/// [`join_labels`] with the OBJ's real position count (which counts unreferenced `v` lines too).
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
    log::warn!(
        "{}: the OBJ has {n_src} positions but {} has {} vertices; joining objectId by nearest vertex",
        model.name,
        labels.name,
        ids.len()
    );
    let grid = Grid::new(&labels.positions);
    model.instance_ids =
        Some(model.positions.par_iter().map(|p| grid.nearest(*p).map_or(0, |k| ids[k as usize])).collect());
    LabelJoin::NearestVertex { obj_vertices: n_src, ply_vertices: ids.len() }
}

/// A uniform grid over points for exact nearest-neighbour queries.
pub(crate) struct Grid<'a> {
    points: &'a [Vec3],
    lo: Vec3,
    cell: f32,
    dims: [i64; 3],
    /// `start[c]..start[c + 1]` indexes `order` for cell `c`.
    start: Vec<u32>,
    order: Vec<u32>,
}

impl<'a> Grid<'a> {
    /// Builds the grid over the finite points (about 2 points per cell for volume-filling data,
    /// more for surfaces).
    pub(crate) fn new(points: &'a [Vec3]) -> Self {
        let finite = || points.iter().filter(|p| p.is_finite());
        let (lo, hi) = finite()
            .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let n = finite().count().max(1);
        let ext = if lo.x <= hi.x { (hi - lo).max(Vec3::splat(1e-6)) } else { Vec3::ONE };
        let lo = if lo.x <= hi.x { lo } else { Vec3::ZERO };
        let target_cells = (n as f64 / 2.0).max(1.0);
        let mut cell = ((ext.x as f64 * ext.y as f64 * ext.z as f64) / target_cells).cbrt() as f32;
        // Flat or thin clouds: do not let one axis have more cells than points.
        cell = cell.max(ext.max_element() / (n as f32).max(1.0)).max(1e-6);
        let dims = [0, 1, 2].map(|a| ((ext[a] / cell).floor() as i64 + 1).clamp(1, 1 << 20));
        let ncells = (dims[0] * dims[1] * dims[2]) as usize;
        let mut grid = Grid { points, lo, cell, dims, start: vec![0; ncells + 1], order: Vec::new() };
        let cells: Vec<u32> = points
            .iter()
            .map(|p| if p.is_finite() { grid.cell_index(grid.coords(*p)) as u32 } else { u32::MAX })
            .collect();
        for &c in &cells {
            if c != u32::MAX {
                grid.start[c as usize + 1] += 1;
            }
        }
        for c in 0..ncells {
            grid.start[c + 1] += grid.start[c];
        }
        let mut fill = grid.start.clone();
        grid.order = vec![0; grid.start[ncells] as usize];
        for (i, &c) in cells.iter().enumerate() {
            if c != u32::MAX {
                grid.order[fill[c as usize] as usize] = i as u32;
                fill[c as usize] += 1;
            }
        }
        grid
    }

    fn coords(&self, p: Vec3) -> [i64; 3] {
        [0, 1, 2].map(|a| (((p[a] - self.lo[a]) / self.cell).floor() as i64).clamp(0, self.dims[a] - 1))
    }

    fn cell_index(&self, c: [i64; 3]) -> usize {
        ((c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]) as usize
    }

    /// Index of the point nearest to `q` (ties: lowest index); `None` when there are no finite
    /// points or `q` is not finite.
    pub(crate) fn nearest(&self, q: Vec3) -> Option<u32> {
        if self.order.is_empty() || !q.is_finite() {
            return None;
        }
        let c = self.coords(q);
        // After rings 0..=r, an unvisited point is r + 1 cells away from c along some axis a, so at
        // least r·cell away from q along a, and at least the distance from q to the grid box along
        // the other axes: its distance² ≥ (r·cell)² + outside².
        let outside = {
            let lo = self.lo;
            let hi = self.lo
                + Vec3::new(self.dims[0] as f32, self.dims[1] as f32, self.dims[2] as f32) * self.cell;
            (q - q.clamp(lo, hi)).length()
        };
        let max_ring = self.dims.iter().copied().max().unwrap_or(1);
        let mut best: Option<(f32, u32)> = None;
        for r in 0..=max_ring {
            for z in (c[2] - r).max(0)..=(c[2] + r).min(self.dims[2] - 1) {
                for y in (c[1] - r).max(0)..=(c[1] + r).min(self.dims[1] - 1) {
                    let on_shell_yz = (z - c[2]).abs() == r || (y - c[1]).abs() == r;
                    // Inside the shell only the two x ends of the row are new cells.
                    let step = if on_shell_yz || r == 0 { 1 } else { 2 * r as usize };
                    let xs = (c[0] - r..=c[0] + r).step_by(step).filter(|&x| x >= 0 && x < self.dims[0]);
                    for x in xs {
                        let ci = self.cell_index([x, y, z]);
                        for &i in &self.order[self.start[ci] as usize..self.start[ci + 1] as usize] {
                            let d = self.points[i as usize].distance_squared(q);
                            if best.is_none_or(|(bd, bi)| d < bd || (d == bd && i < bi)) {
                                best = Some((d, i));
                            }
                        }
                    }
                }
            }
            if let Some((bd, _)) = best {
                // Unvisited points are ≥ sqrt((r·cell)² + outside²) away (module docs of nearest).
                let reach = (r as f32 * self.cell).powi(2) + outside * outside;
                if bd < reach {
                    break;
                }
            }
        }
        best.map(|(_, i)| i)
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
    fn grid_matches_brute_force() {
        // A deterministic LCG: clustered points on two planes plus a few far outliers.
        let mut s = 0x1234_5678u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 33) as f32) / (1u64 << 31) as f32
        };
        let mut pts = Vec::new();
        for _ in 0..2000 {
            pts.push(Vec3::new(rnd() * 4.0, rnd() * 3.0, 0.0));
            pts.push(Vec3::new(rnd() * 4.0, 3.0, rnd() * 2.5));
        }
        pts.push(Vec3::new(40.0, -7.0, 3.0));
        pts.push(Vec3::NAN);
        let grid = Grid::new(&pts);
        for _ in 0..500 {
            let q = Vec3::new(rnd() * 10.0 - 3.0, rnd() * 10.0 - 3.0, rnd() * 6.0 - 2.0);
            let g = grid.nearest(q).unwrap();
            let b = brute(&pts, q);
            assert_eq!(pts[g as usize].distance(q), pts[b as usize].distance(q), "query {q}");
        }
        assert_eq!(grid.nearest(Vec3::new(100.0, 0.0, 0.0)), Some(4000));
        assert_eq!(grid.nearest(Vec3::NAN), None);
        assert_eq!(Grid::new(&[]).nearest(Vec3::ZERO), None);
        assert_eq!(Grid::new(&[Vec3::ONE]).nearest(Vec3::ZERO), Some(0));
    }
}
