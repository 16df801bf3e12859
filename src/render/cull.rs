//! Frustum culling of triangle runs: a model's triangles are cut, in their own order, into runs of
//! [`RUN_TRIANGLES`] with a bounding box each, and a frame draws only the runs whose box is not
//! wholly outside one of the six clip planes, as index ranges in the original order (adjacent
//! runs merged into one draw).
//!
//! The images do not change (docs/rendering.md#renderers (§2)): a box outside a clip plane holds
//! every vertex of its triangles, so each triangle lies in the clipped-away half-space and makes
//! no fragment, and the triangles that are drawn keep their order, so the depth test resolves
//! equal depths as without culling. The test is conservative: a box counts as outside only by a margin far
//! above the f32 rounding of the shader's transform. The tests compare culled and unculled renders
//! byte for byte.
//!
//! On lavapipe every drawn triangle costs vertex shading, clipping and binning on one thread
//! whether or not it lands on screen; a camera in a room sees a fraction of it.

use std::ops::Range;

use glam::{DMat4, DVec4};

use crate::gpu::types::GpuVertex;

/// Triangles per run: small enough that a run's box is tight on the synthetic rooms' dense
/// meshes, large enough that the per-run test and the draws of a frame stay cheap.
pub(crate) const RUN_TRIANGLES: usize = 1024;

/// Relative margin of the plane test, against the magnitude of the terms of the transform (the
/// shader's f32 rounding is ≈ 1e-7 of it).
const MARGIN: f64 = 1e-4;

/// A run of triangles: its index range in the chunk's index buffer and its bounding box.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Run {
    /// Indices `start..end` (three per triangle).
    pub(crate) indices: Range<u32>,
    lo: [f64; 3],
    hi: [f64; 3],
}

/// The runs of a chunk's triangle list `indices` (into `vertices`), in order.
pub(crate) fn runs(vertices: &[GpuVertex], indices: &[u32]) -> Vec<Run> {
    let per_run = 3 * RUN_TRIANGLES;
    indices
        .chunks(per_run)
        .enumerate()
        .map(|(n, run)| {
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for &i in run {
                let p = vertices[i as usize].position;
                for a in 0..3 {
                    lo[a] = lo[a].min(p[a] as f64);
                    hi[a] = hi[a].max(p[a] as f64);
                }
            }
            let start = (n * per_run) as u32;
            Run { indices: start..start + run.len() as u32, lo, hi }
        })
        .collect()
}

/// Whether the box of `run` lies wholly outside one clip plane of `clip_from_world` (Vulkan / wgpu
/// clip space: `−w ≤ x ≤ w`, `−w ≤ y ≤ w`, `0 ≤ z ≤ w`), by the margin.
pub(crate) fn outside(clip_from_world: &DMat4, run: &Run) -> bool {
    let m = clip_from_world;
    let abs = m.abs();
    // Plane values of the eight corners: x + w, w − x, y + w, w − y, z, w − z.
    let mut all_out = [true; 6];
    for c in 0..8 {
        let p = DVec4::new(
            if c & 1 == 0 { run.lo[0] } else { run.hi[0] },
            if c & 2 == 0 { run.lo[1] } else { run.hi[1] },
            if c & 4 == 0 { run.lo[2] } else { run.hi[2] },
            1.0,
        );
        let v = *m * p;
        // The magnitude of the terms summed into each clip coordinate.
        let s = abs * p.abs();
        let planes = [
            (v.x + v.w, s.x + s.w),
            (v.w - v.x, s.x + s.w),
            (v.y + v.w, s.y + s.w),
            (v.w - v.y, s.y + s.w),
            (v.z, s.z),
            (v.w - v.z, s.z + s.w),
        ];
        for (out, (d, mag)) in all_out.iter_mut().zip(planes) {
            // Inside or on the plane, within the margin: not culled by this plane.
            if d >= -MARGIN * mag - 1e-30 {
                *out = false;
            }
        }
        if !all_out.contains(&true) {
            return false;
        }
    }
    all_out.contains(&true)
}

/// The index ranges of `runs` to draw from `clip_from_world`, in order, adjacent runs merged.
pub(crate) fn visible_ranges(runs: &[Run], clip_from_world: &DMat4, out: &mut Vec<Range<u32>>) {
    out.clear();
    for run in runs.iter().filter(|r| !outside(clip_from_world, r)) {
        match out.last_mut() {
            Some(last) if last.end == run.indices.start => last.end = run.indices.end,
            _ => out.push(run.indices.clone()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vertex(p: [f32; 3]) -> GpuVertex {
        GpuVertex { position: p, uv: [0.0; 2], color: [0; 4], id: 0 }
    }

    /// Camera at the origin looking down +z, 90° field of view, near 0.05, far 100.
    fn clip() -> DMat4 {
        let k = crate::camera::Intrinsics::new(50.0, 50.0, 49.5, 49.5, 100, 100);
        super::super::clip_from_camera(&k, 0.05, 100.0)
    }

    fn run(lo: [f64; 3], hi: [f64; 3]) -> Run {
        Run { indices: 0..3, lo, hi }
    }

    #[test]
    fn boxes_outside_a_plane_are_culled_and_others_kept() {
        let m = clip();
        // In front of the camera, straddling the view, and just touching the right plane x = z.
        assert!(!outside(&m, &run([-0.1, -0.1, 2.0], [0.1, 0.1, 2.5])));
        assert!(!outside(&m, &run([-5.0, -5.0, 1.0], [5.0, 5.0, 1.5])));
        assert!(!outside(&m, &run([2.0, 0.0, 2.0], [3.0, 0.1, 2.1])));
        // Behind the camera, beyond far, left of / right of / above / below the view.
        assert!(outside(&m, &run([-1.0, -1.0, -3.0], [1.0, 1.0, -2.0])));
        assert!(outside(&m, &run([-1.0, -1.0, 1000.0], [1.0, 1.0, 1010.0])));
        assert!(outside(&m, &run([2.2, 0.0, 2.0], [3.0, 0.1, 2.1])));
        assert!(outside(&m, &run([-3.0, 0.0, 2.0], [-2.2, 0.1, 2.1])));
        assert!(outside(&m, &run([0.0, 2.2, 2.0], [0.1, 3.0, 2.1])));
        assert!(outside(&m, &run([0.0, -3.0, 2.0], [0.1, -2.2, 2.1])));
        // Closer than the near plane.
        assert!(outside(&m, &run([-1.0, -1.0, 0.01], [1.0, 1.0, 0.04])));
        // Outside two planes' corners but not wholly outside any one plane: kept.
        assert!(!outside(&m, &run([-10.0, -10.0, 1.0], [10.0, 10.0, 1.1])));
    }

    #[test]
    fn runs_cover_every_index_in_order_and_merge_when_adjacent() {
        let n = 3 * RUN_TRIANGLES + 5;
        // Triangle t sits at x = t (metres), z = 1: the first ones are in view, the rest to the right.
        let vertices: Vec<GpuVertex> = (0..n)
            .flat_map(|t| {
                let x = t as f32 * 0.001;
                [vertex([x, 0.0, 1.0]), vertex([x + 0.0005, 0.0, 1.0]), vertex([x, 0.0005, 1.0])]
            })
            .collect();
        let indices: Vec<u32> = (0..3 * n as u32).collect();
        let r = runs(&vertices, &indices);
        assert_eq!(r.len(), 4);
        assert_eq!(r[0].indices, 0..3 * RUN_TRIANGLES as u32);
        assert_eq!(r.last().unwrap().indices.end, indices.len() as u32);
        assert!(r.windows(2).all(|w| w[0].indices.end == w[1].indices.start));
        let mut out = Vec::new();
        visible_ranges(&r, &clip(), &mut out);
        // x up to ≈ 1.02 m at z = 1 is in the 90° view (|x| ≤ z): the first run only.
        assert_eq!(out, vec![0..3 * RUN_TRIANGLES as u32]);
        // Seen from further back, all runs are in view and merge into one range.
        let back = clip() * DMat4::from_translation(glam::DVec3::new(0.0, 0.0, 10.0));
        visible_ranges(&r, &back, &mut out);
        assert_eq!(out, vec![0..indices.len() as u32]);
    }
}
