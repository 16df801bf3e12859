//! Procedural rooms: structure, furniture-like objects, and their state in each scan.
//!
//! World frame: z up (like 3RScan), metres, the room spans `[0, w] × [0, d] × [0, h]`. Instance
//! ids: floor [`FLOOR_ID`], ceiling [`CEILING_ID`], walls `WALL_ID..WALL_ID+4`, objects from
//! [`FIRST_OBJECT_ID`] on (ids are kept across the scans of a scene, like 3RScan's `objectId`).
//!
//! A scene is built in three steps, one file each: the catalogue of materials and object kinds
//! (`catalogue.rs`), their placement in the reference scan and the changes of every rescan
//! (`layout.rs`), and the meshing of one scan into a [`Model`](crate::model::Model) (`mesh.rs`).

mod catalogue;
mod layout;
pub(crate) use layout::{exposure_log_ratio, SAME_LIGHT};
mod mesh;
pub(crate) mod recon;

use glam::{DMat4, DVec2, DVec3};

use crate::synth::textures::{Atlas, Lighting};
pub(crate) use catalogue::{Kind, Object};

/// Instance id of the floor.
pub(crate) const FLOOR_ID: u32 = 1;
/// Instance id of the ceiling.
pub(crate) const CEILING_ID: u32 = 2;
/// Instance id of the first wall (the four walls are `3..=6`: y=0, x=w, y=d, x=0).
pub(crate) const WALL_ID: u32 = 3;
/// The first object instance id.
pub(crate) const FIRST_OBJECT_ID: u32 = 10;

/// An object's placement in one scan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Placed {
    /// Index into [`Scene::objects`].
    pub(crate) object: usize,
    /// `world_from_object`.
    pub(crate) pose: DMat4,
}

/// The state of the scene in one scan.
#[derive(Clone, Debug)]
pub(crate) struct ScanState {
    /// Sequence name, e.g. `seq01_02`.
    pub(crate) name: String,
    /// Present objects.
    pub(crate) placed: Vec<Placed>,
    /// Rigid motions `(instance, T_o)` relative to the reference scan.
    pub(crate) moved: Vec<(u32, DMat4)>,
    /// Instances of the reference that are absent here.
    pub(crate) removed: Vec<u32>,
    /// Instances deformed non-rigidly.
    pub(crate) nonrigid: Vec<u32>,
    /// Illumination.
    pub(crate) lighting: Lighting,
    /// Seed of the non-rigid deformation.
    pub(crate) deform_seed: u64,
    /// Wall cells `(wall, column, row)` carrying a baked highlight, with the highlight's slot.
    pub(crate) highlights: Vec<(u32, u32, u32, u32)>,
    /// How this capture's reconstruction differs from the ideal geometry.
    pub(crate) recon: recon::Reconstruction,
}

/// A generated scene: room, materials, every object that appears in any scan.
#[derive(Clone, Debug)]
pub(crate) struct Scene {
    /// Room size `(w, d, h)`, metres.
    pub(crate) size: DVec3,
    /// Every object of any scan.
    pub(crate) objects: Vec<Object>,
    /// The material atlas (unlit).
    pub(crate) atlas: Atlas,
}

impl Scene {
    /// The footprints (pose, half-extents, height) of the floor objects of a scan, for keeping the
    /// camera out of furniture.
    pub(crate) fn obstacles(&self, scan: &ScanState) -> Vec<(DMat4, DVec2, f64)> {
        scan.placed
            .iter()
            .map(|p| (p.pose, &self.objects[p.object]))
            .filter(|(_, o)| o.kind != Kind::Picture && o.kind != Kind::Blanket && o.support.is_none())
            .map(|(m, o)| (m, o.half, o.height))
            .collect()
    }

    /// Object centres (world) with their id and whether they are large, for aiming the camera.
    pub(crate) fn object_centres(&self, scan: &ScanState) -> Vec<(u32, DVec3, f64, bool)> {
        scan.placed
            .iter()
            .map(|p| (p.pose, &self.objects[p.object]))
            .filter(|(_, o)| o.kind != Kind::Blanket)
            .map(|(m, o)| {
                let zc = if o.kind == Kind::Picture { 0.0 } else { o.height * 0.5 };
                (
                    o.id,
                    m.transform_point3(DVec3::new(0.0, 0.0, zc)),
                    o.half.length().max(o.height * 0.5),
                    o.kind.is_large(),
                )
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use relocbench_rng::Rng;

    #[test]
    fn scenes_are_furnished_and_rescans_change() {
        let mut total_moved = 0;
        for seed in 0..4 {
            let mut rng = Rng::new(seed);
            let (mut scene, reference) = Scene::generate(&mut rng, 18, "seq01_01");
            let kinds: Vec<Kind> = reference.placed.iter().map(|p| scene.objects[p.object].kind).collect();
            assert!(
                // The smaller rooms (×0.85) leave fewer free footprints.
                reference.placed.len() >= 12,
                "seed {seed}: {} placed: {kinds:?}",
                reference.placed.len()
            );
            assert!(kinds.iter().any(|k| k.is_large()));
            let mut next = scene.objects.iter().map(|o| o.id).max().unwrap() + 1;
            let r = scene.rescan(&mut rng, &reference, "seq01_02", &mut next, 0.3, false);
            // The rescan's exposure is its reference's times the ratio it was given.
            let ratio = r.lighting.gain as f64 / reference.lighting.gain as f64;
            assert!((ratio - 0.3f64.exp()).abs() < 1e-5, "seed {seed}: exposure ratio {ratio}");
            assert!(!r.moved.is_empty());
            total_moved += r.moved.len();
            assert!(r.moved.iter().all(|(id, t)| {
                let o = scene.objects.iter().find(|o| o.id == *id).unwrap();
                let before =
                    reference.placed.iter().find(|p| scene.objects[p.object].id == *id).unwrap().pose;
                (*t * before - r.placed.iter().find(|p| scene.objects[p.object].id == o.id).unwrap().pose)
                    .abs()
                    .to_cols_array()
                    .iter()
                    .all(|v| *v < 1e-9)
            }));
        }
        assert!(total_moved >= 6, "{total_moved} rigid motions over 4 rescans");
    }

    /// The exposure law: zero at u = 0, through its knots, increasing, brighter 1.35× darker, and
    /// a pure gain ratio of `exp(m)` has NSSD `2 (cosh m − 1)`: small at u = 0.1, about 0.27 at the
    /// median (plus the 0.06 base of the renders: RIO10's 0.32) and saturated (≥ 1 with the base)
    /// from u = 0.85 on; for a brighter pair 0.55 of it (clipping) lands at the same values.
    #[test]
    fn exposure_ratio_follows_its_quantile_law() {
        let m = |u: f64| -exposure_log_ratio(u, false);
        assert_eq!(m(0.0), 0.0);
        for (u, want) in [(0.1, 0.1), (0.5, 0.51), (0.85, 0.95), (1.0, 1.3)] {
            assert!((m(u) - want).abs() < 1e-12, "m({u}) = {}", m(u));
            assert!((exposure_log_ratio(u, true) - 1.35 * want).abs() < 1e-12);
        }
        assert!((m(0.4) - 0.43).abs() < 1e-12, "between knots: {}", m(0.4));
        let us: Vec<f64> = (0..=100).map(|i| i as f64 / 100.0).collect();
        assert!(us.windows(2).all(|w| m(w[1]) > m(w[0])), "increasing");
        let nssd = |x: f64| 2.0 * (x.cosh() - 1.0);
        let dark = |u: f64| 0.06 + nssd(m(u));
        let bright = |u: f64| 0.06 + 0.55 * nssd(exposure_log_ratio(u, true));
        assert!(nssd(m(0.1)) < 0.02, "{}", nssd(m(0.1)));
        let laws: [&dyn Fn(f64) -> f64; 2] = [&dark, &bright];
        for f in laws {
            assert!((0.27..0.37).contains(&f(0.5)), "{}", f(0.5));
            assert!(f(0.85) >= 1.0, "{}", f(0.85));
        }
    }

    /// A rescan in the reference's light keeps the reference's shading and (nearly) its white
    /// balance and offset, bakes no highlights, and still takes its exposure ratio; the objects
    /// it moves are those of the same rescan in its own light (the random stream does not depend
    /// on the light). The negative control: in its own light the shading differs.
    #[test]
    fn same_light_rescans_keep_the_references_light() {
        for seed in 0..4 {
            let rescan = |same: bool| {
                let mut rng = Rng::new(seed);
                let (mut scene, reference) = Scene::generate(&mut rng, 18, "seq01_01");
                let mut next = scene.objects.iter().map(|o| o.id).max().unwrap() + 1;
                let r = scene.rescan(&mut rng, &reference, "seq01_02", &mut next, -0.1, same);
                (reference, r)
            };
            let (reference, own) = rescan(false);
            let (_, same) = rescan(true);
            assert_eq!(own.moved, same.moved);
            assert_eq!(own.removed, same.removed);
            assert_eq!(own.recon, same.recon);
            assert!(!own.highlights.is_empty() && same.highlights.is_empty());
            let (a, b) = (reference.lighting, same.lighting);
            assert!(((b.gain / a.gain) as f64 - (-0.1f64).exp()).abs() < 1e-5);
            assert_eq!((a.shading, a.shading_seed), (b.shading, b.shading_seed));
            assert_ne!(own.lighting.shading_seed, a.shading_seed);
            for c in 0..3 {
                // White balance within 4σ of the reference's (σ 0.07 / 4), offset within ±5 / 4 levels.
                assert!((b.rgb_gain[c] / a.rgb_gain[c]).ln().abs() < 0.07, "{b:?} vs {a:?}");
                assert!((b.offset[c] - a.offset[c]).abs() <= 1.25 + 1e-6, "{b:?} vs {a:?}");
            }
        }
    }
}
