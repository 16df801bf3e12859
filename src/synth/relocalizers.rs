//! Simulated re-localizers: deterministic stand-ins for real methods, to exercise the evaluation.
//! [`simulate`] and [`SimKind`] are re-exported as `synth::simulate` and `synth::SimKind`, the
//! front door; this module's path stays public for existing callers.
//!
//! Every kind starts from the ground-truth pose `P` of each frame ([`Dataset::ground_truth`](crate::dataset::Dataset::ground_truth)) and
//! perturbs it; randomness comes from a stream per (kind, seed, frame id), so results do not depend
//! on the order of `seqs`. Perturbations act in the world frame about the camera centre: rotation
//! `R̂ = ΔR·R` about a uniformly random axis, translation `t̂ = t + Δt`.
//!
//! | kind | behaviour |
//! |---|---|
//! | [`SimKind::Accurate`] | Δt ~ N(0, (1 cm)²) per axis (≈1.6 cm), angle ~ \|N(0, 0.5°)\| |
//! | [`SimKind::Noisy`] | Δt ~ N(0, (8 cm)²) per axis, angle ~ \|N(0, 4°)\|, 5% no prediction |
//! | [`SimKind::Failing`] | 55% no prediction, 10% all-NaN pose, the rest noisy |
//! | [`SimKind::Outliers`] | 70% accurate, 30% gross outliers: turned 180° about the vertical axis through the centre of the scene's training cameras (the "wrong room half") |
//! | [`SimKind::Object`] | on frames where a rigidly moved object covers ≥ 20% of the valid pixels of `instances.png` (rendered from `mesh.obj` where the sequence has none, as RIO10 test sequences), the pose relative to that object `P_o = T_o⁻¹·P` (docs/measures.md#object-relocalization (§9), plus accurate noise); elsewhere accurate |
//! | [`SimKind::Drift`] | error growing linearly along the sequence: frame i of n is off by `0.3 m · i/(n−1)` along a fixed random direction and `10° · i/(n−1)` about a fixed axis, plus accurate noise |

use glam::{DMat4, DQuat, DVec3};

use crate::camera::Pose;
use crate::dataset::{Dataset, Sequence};
use crate::error::Result;
use crate::gpu::{Gpu, GpuOptions};
use crate::render::{GpuModel, Renderer, Targets};
use relocbench_rng::Rng;

/// Which simulated re-localizer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SimKind {
    /// Small noise (~1.6 cm, 0.5°).
    Accurate,
    /// Large noise (~14 cm, 4°), a few misses.
    Noisy,
    /// Mostly no prediction or NaN.
    Failing,
    /// Gross outliers in the wrong half of the room.
    Outliers,
    /// Localizes against a moved object instead of the scene.
    Object,
    /// Error growing over the sequence.
    Drift,
}

impl SimKind {
    /// All kinds.
    pub const ALL: [SimKind; 6] = [
        SimKind::Accurate,
        SimKind::Noisy,
        SimKind::Failing,
        SimKind::Outliers,
        SimKind::Object,
        SimKind::Drift,
    ];

    /// Lower-case name (`"accurate"`, …).
    pub fn name(self) -> &'static str {
        match self {
            SimKind::Accurate => "accurate",
            SimKind::Noisy => "noisy",
            SimKind::Failing => "failing",
            SimKind::Outliers => "outliers",
            SimKind::Object => "object",
            SimKind::Drift => "drift",
        }
    }

    /// Parses [`SimKind::name`].
    pub fn from_name(s: &str) -> Option<SimKind> {
        SimKind::ALL.into_iter().find(|k| k.name() == s)
    }
}

fn random_axis(rng: &mut Rng) -> DVec3 {
    loop {
        let v = DVec3::new(rng.normal(), rng.normal(), rng.normal());
        if let Some(v) = v.try_normalize() {
            return v;
        }
    }
}

/// `P` rotated by `angle_deg` about `axis` (world frame, about the camera centre) and shifted by
/// `dt`.
fn perturb(p: &Pose, axis: DVec3, angle_deg: f64, dt: DVec3) -> Pose {
    let q = DQuat::from_axis_angle(axis, angle_deg.to_radians());
    let r = DMat4::from_quat(q) * DMat4::from_mat3(p.rotation());
    let mut m = r;
    m.w_axis = (p.center() + dt).extend(1.0);
    Pose::new(m)
}

fn noise(rng: &mut Rng, p: &Pose, sigma_t: f64, sigma_deg: f64) -> Pose {
    let dt = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * sigma_t;
    let axis = random_axis(rng);
    perturb(p, axis, rng.normal().abs() * sigma_deg, dt)
}

/// Runs simulated re-localizer `kind` on every frame of `seqs` with a ground-truth pose.
/// Frames without ground truth get `None`. Output order: sequences as given, frames in order.
pub fn simulate(
    dataset: &Dataset,
    kind: SimKind,
    seqs: &[&Sequence],
    seed: u64,
) -> Result<Vec<(String, Option<Pose>)>> {
    let gt = dataset.ground_truth(seqs)?;
    let mut out = Vec::new();
    for seq in seqs {
        let mut srng = Rng::stream(seed, &format!("{}/{}", kind.name(), seq.name));
        let drift_dir = random_axis(&mut srng);
        let drift_axis = random_axis(&mut srng);
        // Centre of the scene's training cameras, for the outliers' 180° turn.
        let centre = match dataset.reference_of(&seq.name) {
            Some(r) if kind == SimKind::Outliers => {
                let g = dataset.ground_truth(&[r])?;
                let n = g.poses.len().max(1) as f64;
                g.poses.values().map(|p| p.center()).sum::<DVec3>() / n
            }
            _ => DVec3::ZERO,
        };
        let mut renderer: Option<(Renderer, GpuModel)> = None;
        let motions = if kind == SimKind::Object { dataset.object_motions(&seq.name)? } else { Vec::new() };
        for (i, f) in seq.frames.iter().enumerate() {
            let Some(p) = gt.poses.get(&f.id) else {
                out.push((f.id.clone(), None));
                continue;
            };
            let mut rng = Rng::stream(seed, &format!("{}/{}", kind.name(), f.id));
            let pred = match kind {
                SimKind::Accurate => Some(noise(&mut rng, p, 0.01, 0.5)),
                SimKind::Noisy => (!rng.chance(0.05)).then(|| noise(&mut rng, p, 0.08, 4.0)),
                SimKind::Failing => {
                    let u = rng.f64();
                    if u < 0.55 {
                        None
                    } else if u < 0.65 {
                        Some(Pose::new(DMat4::from_cols_array(&[f64::NAN; 16])))
                    } else {
                        Some(noise(&mut rng, p, 0.08, 4.0))
                    }
                }
                SimKind::Outliers => {
                    let base = noise(&mut rng, p, 0.01, 0.5);
                    if rng.chance(0.3) {
                        let turn = DMat4::from_translation(centre)
                            * DMat4::from_rotation_z(std::f64::consts::PI)
                            * DMat4::from_translation(-centre);
                        Some(base.transformed(turn))
                    } else {
                        Some(base)
                    }
                }
                SimKind::Object => {
                    let base = noise(&mut rng, p, 0.01, 0.5);
                    let dominant = if motions.is_empty() {
                        None
                    } else {
                        let (ids, depth) = if f.instances.is_some() {
                            (seq.load_instances(f)?, seq.load_depth(f).ok())
                        } else {
                            // Test sequences have no instances.png: render R_S from the model.
                            if renderer.is_none() {
                                let gpu = Gpu::new(&GpuOptions::default())?;
                                let r = Renderer::new(&gpu, Default::default());
                                let m = r.upload(&seq.load_model()?)?;
                                renderer = Some((r, m));
                            }
                            let (r, m) = renderer.as_ref().expect("set above");
                            let im = r.render_images(m, p, &seq.intrinsics, Targets::DEPTH_IDS)?;
                            (im.ids.expect("ids rendered"), im.depth)
                        };
                        let mut valid = 0usize;
                        let mut counts = std::collections::HashMap::<u32, usize>::new();
                        for (j, &id) in ids.data.iter().enumerate() {
                            if depth.as_ref().is_none_or(|d| d.data.get(j).is_some_and(|z| *z > 0.0)) {
                                valid += 1;
                                *counts.entry(id).or_default() += 1;
                            }
                        }
                        motions
                            .iter()
                            .map(|m| (m, counts.get(&m.instance).copied().unwrap_or(0)))
                            .filter(|(_, c)| *c as f64 >= 0.2 * valid as f64 && *c > 0)
                            .max_by_key(|(m, c)| (*c, std::cmp::Reverse(m.instance)))
                            .map(|(m, _)| *m)
                    };
                    Some(match dominant {
                        Some(m) => base.transformed(m.reference_to_rescan.inverse()),
                        None => base,
                    })
                }
                SimKind::Drift => {
                    let k = i as f64 / (seq.frames.len().max(2) - 1) as f64;
                    let drifted = perturb(p, drift_axis, 10.0 * k, drift_dir * 0.3 * k);
                    Some(noise(&mut rng, &drifted, 0.01, 0.5))
                }
            };
            out.push((f.id.clone(), pred));
        }
    }
    Ok(out)
}
