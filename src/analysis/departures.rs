//! Unit tests (inside the crate, since `DualQuat` is internal): where `relocbench sequence` departs from the public `compute_batched_relocalizations.py`, one test
//! per departure, each on a tiny hand-made case (docs/sequence.md), plus the window and
//! greedy-cluster rules of sequence-based re-localization (docs/measures.md#sequence).
//!
//! Everything here is CPU f64 code; no adapter is involved, so every tolerance below is bounded by
//! f64 rounding alone (the identities hold exactly in real arithmetic).

use glam::{DMat4, DQuat, DVec3};

use super::sequence::{blend_poses, sequence_predictions, DualQuat};
use crate::camera::Pose;

/// A quaternion as `[w, x, y, z]`, for the hand computations (independent of glam's product).
type Q = [f64; 4];

/// Hamilton product, written out.
fn hmul(a: Q, b: Q) -> Q {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

fn conj(a: Q) -> Q {
    [a[0], -a[1], -a[2], -a[3]]
}

fn wxyz(q: DQuat) -> Q {
    [q.w, q.x, q.y, q.z]
}

/// Rotation of `deg` degrees about `axis` as `[w, x, y, z]`, from the half-angle formula.
fn axis_angle(axis: [f64; 3], deg: f64) -> Q {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let h = deg.to_radians() / 2.0;
    let s = h.sin() / n;
    [h.cos(), axis[0] * s, axis[1] * s, axis[2] * s]
}

fn to_dquat(q: Q) -> DQuat {
    DQuat::from_xyzw(q[1], q[2], q[3], q[0])
}

fn pose(q: Q, t: [f64; 3]) -> Pose {
    Pose::from_quat_translation(to_dquat(q), DVec3::from_array(t))
}

/// Largest absolute difference of two poses' matrices.
fn max_diff(a: &Pose, b: &Pose) -> f64 {
    (a.world_from_camera - b.world_from_camera).abs().to_cols_array().into_iter().fold(0.0, f64::max)
}

/// Rotation angle between two poses in degrees, from `|q₁·q₂|` (sign-free).
fn angle_deg(a: &Pose, b: &Pose) -> f64 {
    2.0 * a.quat().dot(b.quat()).abs().min(1.0).acos().to_degrees()
}

/// Kavan's equal-weight DLB of rigid transforms `(q, t)`, by hand: `q̂ = q`, `q̂_ε = ½·(0, t)·q`,
/// sum the dual quaternions as given (no sign alignment: the caller chooses the signs), divide by the
/// norm of the real part, read `q = real`, `t = 2·dual·real*`.
fn hand_dlb(members: &[(Q, [f64; 3])]) -> (Q, [f64; 3]) {
    let mut real = [0.0; 4];
    let mut dual = [0.0; 4];
    for (q, t) in members {
        let d = hmul([0.0, t[0], t[1], t[2]], *q);
        for j in 0..4 {
            real[j] += q[j];
            dual[j] += 0.5 * d[j];
        }
    }
    let n = real.iter().map(|v| v * v).sum::<f64>().sqrt();
    let real = real.map(|v| v / n);
    let dual = dual.map(|v| v / n);
    let t = hmul(dual, conj(real));
    (real, [2.0 * t[1], 2.0 * t[2], 2.0 * t[3]])
}

/// The output of frame 1 of a two-frame sequence whose ground truth is the identity (so the moved
/// poses are the predictions themselves), window 2.
fn second_frame_output(a: Pose, b: Pose) -> Pose {
    let out = sequence_predictions(&[Pose::IDENTITY; 2], &[Some(a), Some(b)], 2);
    out[1].expect("frame 1 has valid predictions in its window")
}

// ---------------------------------------------------------------------------------------------
// Departure 1: the clustering angle is the unsigned rotation angle.

/// The public script takes a signed angle (from `mat2axangle`) and tests `angle < 5°`, so a pair 8°
/// apart passes whenever the sign comes out negative. Here the angle is the unsigned angle of
/// `R₂R₁ᵀ`: 8° apart is never clustered, however the rotation is written; 4° is.
#[test]
fn eight_degrees_apart_is_not_clustered_however_written() {
    let base = axis_angle([0.2, -0.5, 1.0], 30.0);
    let a = pose(base, [1.0, 2.0, 0.5]);
    // 3 cm apart: within the translation threshold, so only the angle decides.
    let t_b = [1.03, 2.0, 0.5];
    let axis = [0.3, 1.0, -0.2];
    let neg_axis = [-0.3, -1.0, 0.2];

    // 4° apart: clustered, so frame 1's output is the blend of both, not `a`.
    let b4 = pose(hmul(axis_angle(axis, 4.0), base), t_b);
    let out = second_frame_output(a, b4);
    let blend = blend_poses(&[a, b4]).unwrap();
    assert!(max_diff(&out, &blend) < 1e-12, "4° pair must be blended");
    assert!(max_diff(&out, &a) > 1e-3, "the blend of a 4°/3 cm pair is not one of its members");

    // 8° apart, written four ways: +8° about the axis, −8° about the axis, +8° about the opposite
    // axis written as −8° about it, and the negated quaternion of −8° (the same rotation). Each time
    // the two poses form two clusters of one; the tie goes to the earlier one, so the output is `a`.
    let ways = [
        ("+8° about axis", axis_angle(axis, 8.0)),
        ("−8° about axis", axis_angle(axis, -8.0)),
        ("−8° about −axis", axis_angle(neg_axis, -8.0)),
        ("352° about axis", axis_angle(axis, 352.0)),
        ("−q of −8°", axis_angle(axis, -8.0).map(|v| -v)),
    ];
    for (name, turn) in ways {
        let b8 = pose(hmul(turn, base), t_b);
        assert!((angle_deg(&a, &b8) - 8.0).abs() < 1e-9, "{name}: the pair is 8° apart");
        let out = second_frame_output(a, b8);
        assert!(max_diff(&out, &a) < 1e-12, "{name}: an 8° pair must not be clustered");
    }

    // The same 8° rotation with the poses swapped: still two clusters, output the earlier pose.
    let b8 = pose(hmul(axis_angle(axis, -8.0), base), t_b);
    let out = second_frame_output(b8, a);
    assert!(max_diff(&out, &b8) < 1e-12, "swapped 8° pair must not be clustered");
}

/// The translation threshold holds on its own: 4° apart but 8 cm apart is not clustered.
#[test]
fn close_angle_far_centres_is_not_clustered() {
    let base = axis_angle([1.0, 0.0, 0.0], 10.0);
    let a = pose(base, [0.0, 0.0, 0.0]);
    let b = pose(hmul(axis_angle([0.0, 1.0, 0.0], 4.0), base), [0.08, 0.0, 0.0]);
    assert!(max_diff(&second_frame_output(a, b), &a) < 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Departure 2: the blend is Kavan's DLB, exactly.

/// The blend of two poses equals a hand computation of Kavan's dual-quaternion linear blend (the
/// public script's `dual_quaternions` package differs from it by millimetres).
#[test]
fn blend_equals_hand_computed_kavan_dlb() {
    let qa = axis_angle([0.1, 0.9, -0.3], 25.0);
    let qb = hmul(axis_angle([1.0, 0.2, 0.4], 3.0), qa);
    let ta = [1.5, -0.4, 2.0];
    let tb = [1.53, -0.38, 1.98];
    assert!(qa.iter().zip(&qb).map(|(x, y)| x * y).sum::<f64>() > 0.0, "hand case has aligned signs");
    let (q, t) = hand_dlb(&[(qa, ta), (qb, tb)]);
    let expected = pose(q, t);

    let got = blend_poses(&[pose(qa, ta), pose(qb, tb)]).unwrap();
    assert!(max_diff(&got, &expected) < 1e-12, "blend_poses vs hand DLB: {}", max_diff(&got, &expected));

    // The same through DualQuat: its parts are the hand computation's, up to the overall sign.
    let dq = |q: Q, t: [f64; 3]| DualQuat::from_rotation_translation(to_dquat(q), DVec3::from_array(t));
    let blended = DualQuat::blend(&[dq(qa, ta), dq(qb, tb)]).unwrap();
    let (rq, rt) = blended.rotation_translation();
    let s = if wxyz(rq)[0] * q[0] < 0.0 { -1.0 } else { 1.0 };
    for (j, (got, want)) in wxyz(rq).iter().zip(&q).enumerate() {
        assert!((s * got - want).abs() < 1e-12, "rotation component {j}");
    }
    for (j, (got, want)) in rt.to_array().iter().zip(&t).enumerate() {
        assert!((got - want).abs() < 1e-12, "translation component {j}");
    }

    // The DLB of two different rotations is not the plain average of the centres: the hand
    // computation is not a restatement of a midpoint (the blend moves the centre by the rotation).
    let mid = [(ta[0] + tb[0]) / 2.0, (ta[1] + tb[1]) / 2.0, (ta[2] + tb[2]) / 2.0];
    let off = (0..3).map(|j| (t[j] - mid[j]).powi(2)).sum::<f64>().sqrt();
    assert!(off > 1e-7, "this case exercises the rotation-translation coupling ({off} m)");
}

/// For a pure-translation pair (same rotation), the blend is the midpoint with that rotation.
#[test]
fn pure_translation_blend_is_the_midpoint() {
    let q = axis_angle([0.0, 0.3, 1.0], 140.0);
    let a = pose(q, [0.2, -1.0, 3.0]);
    let b = pose(q, [0.24, -0.97, 2.99]);
    let got = blend_poses(&[a, b]).unwrap();
    let expected = pose(q, [0.22, -0.985, 2.995]);
    assert!(max_diff(&got, &expected) < 1e-12, "{}", max_diff(&got, &expected));
}

// ---------------------------------------------------------------------------------------------
// Departure 3: quaternion signs are aligned before blending.

/// `q` and `−q` are the same rotation. Blending a pose with a sign-flipped copy of a nearby pose
/// gives a pose near both; the unaligned sum (what the public script computes) is far off.
#[test]
fn sign_flipped_member_blends_near_both() {
    let qa = axis_angle([0.4, -0.2, 1.0], 75.0);
    let qb = hmul(axis_angle([0.0, 1.0, 0.3], 1.0), qa);
    let ta = [2.0, 1.0, -1.5];
    let tb = [2.01, 1.0, -1.49];
    let a = pose(qa, ta);
    let b = pose(qb, tb);
    let neg_qb = qb.map(|v| -v);

    let dq = |q: Q, t: [f64; 3]| DualQuat::from_rotation_translation(to_dquat(q), DVec3::from_array(t));
    let blended = DualQuat::blend(&[dq(qa, ta), dq(neg_qb, tb)]).unwrap().to_pose();
    let aligned = DualQuat::blend(&[dq(qa, ta), dq(qb, tb)]).unwrap().to_pose();
    // The flipped copy blends exactly like the unflipped one (f64 rounding only) …
    assert!(max_diff(&blended, &aligned) < 1e-12, "{}", max_diff(&blended, &aligned));
    // … and lands between the two members: within 1° and 1 cm of each.
    for m in [&a, &b] {
        assert!(angle_deg(&blended, m) < 1.0, "{}°", angle_deg(&blended, m));
        assert!((blended.center() - m.center()).length() < 0.01);
    }

    // Negative control: the same sum without the alignment, computed by hand.
    let (q, t) = hand_dlb(&[(qa, ta), (neg_qb, tb)]);
    let naive = pose(q, t);
    let naive_dist = (naive.center() - a.center()).length();
    let naive_angle = angle_deg(&naive, &a);
    assert!(
        naive_dist > 1.0 && naive_angle > 45.0,
        "the unaligned blend is an outlier: {naive_dist} m, {naive_angle}° from a"
    );
}

/// The same through the pipeline, where the sign comes from the data: two half-turns about axes
/// 1.7° apart, on either side of the place where the quaternion extracted from a rotation matrix
/// changes sign. Blended as extracted they would be an outlier; aligned, the output lies between them.
#[test]
fn sequence_blend_is_sign_safe_across_a_quaternion_sign_flip() {
    let a = pose(axis_angle([1.0, 0.0, -0.97], 180.0), [0.5, 0.5, 1.0]);
    let b = pose(axis_angle([1.0, 0.0, -1.03], 180.0), [0.51, 0.5, 1.0]);
    assert!(angle_deg(&a, &b) < 5.0, "within the clustering threshold: {}°", angle_deg(&a, &b));
    let (qa, qb) = (wxyz(a.quat()), wxyz(b.quat()));
    let dot: f64 = qa.iter().zip(&qb).map(|(x, y)| x * y).sum();
    assert!(dot < -0.9, "the case is real: the extracted quaternions have opposite signs ({dot})");

    let out = second_frame_output(a, b);
    for m in [&a, &b] {
        assert!(angle_deg(&out, m) < 2.0, "{}°", angle_deg(&out, m));
        assert!((out.center() - m.center()).length() < 0.01);
    }
    assert!(max_diff(&out, &a) > 1e-4, "clustered and blended, not the earlier pose alone");

    // Negative control: the unaligned hand DLB of the quaternions as extracted.
    let (q, t) = hand_dlb(&[(qa, a.center().to_array()), (qb, b.center().to_array())]);
    let naive = pose(q, t);
    assert!(angle_deg(&naive, &a) > 45.0, "unaligned: {}°", angle_deg(&naive, &a));
}

// ---------------------------------------------------------------------------------------------
// The window and greedy-cluster rules.

/// Predictions offset from the ground truth by one constant world-frame error `W` all move to the
/// same pose `W·P_i`: the relative motion `P̂_k · P_k⁻¹ · P_i` is applied, whatever the trajectory.
#[test]
fn relative_motion_moves_every_prediction_to_frame_i() {
    let gt: Vec<Pose> = (0..6)
        .map(|k| {
            let k = k as f64;
            pose(axis_angle([0.1, 0.2, 1.0], 7.0 * k), [0.3 * k, 0.1 * k * k, 1.5])
        })
        .collect();
    let w = pose(axis_angle([1.0, 0.0, 0.2], 2.0), [0.02, -0.01, 0.0]).world_from_camera;
    let pred: Vec<Option<Pose>> = gt.iter().map(|g| Some(g.transformed(w))).collect();
    let out = sequence_predictions(&gt, &pred, 4);
    for (i, o) in out.iter().enumerate() {
        let expected = gt[i].transformed(w);
        let d = max_diff(&o.unwrap(), &expected);
        assert!(d < 1e-9, "frame {i}: {d}");
    }
}

/// The window is `[max(0, i−N+1), i]`, and the largest cluster wins.
#[test]
fn window_bounds_and_largest_cluster() {
    let a = |dx: f64| pose(axis_angle([0.0, 0.0, 1.0], 20.0), [dx, 0.0, 1.0]);
    let c = |dx: f64| pose(axis_angle([0.0, 0.0, 1.0], 60.0), [3.0 + dx, 0.0, 1.0]);
    // Frames 0–2 agree on A, frames 3–4 on C (far from A).
    let pred = [a(0.0), a(0.01), a(0.02), c(0.0), c(0.01)].map(Some);
    let gt = [Pose::IDENTITY; 5];

    let w3 = sequence_predictions(&gt, &pred, 3);
    // Frame 0: window {0}. Frame 2: {0,1,2} all A.
    assert!(max_diff(&w3[0].unwrap(), &a(0.0)) < 1e-12);
    assert!(max_diff(&w3[2].unwrap(), &a(0.01)) < 1e-12, "mean of A at 0, 1, 2 cm");
    // Frame 3: {1,2,3} = A, A, C → A (2 members) wins.
    assert!(max_diff(&w3[3].unwrap(), &a(0.015)) < 1e-12);
    // Frame 4: {2,3,4} = A, C, C → C wins; frame 1 (A) has left the window.
    assert!(max_diff(&w3[4].unwrap(), &c(0.005)) < 1e-12);

    // Window 5 at frame 4: {0..4} = A ×3, C ×2 → A.
    let w5 = sequence_predictions(&gt, &pred, 5);
    assert!(max_diff(&w5[4].unwrap(), &a(0.01)) < 1e-12);

    // Window 1: each frame's own prediction.
    let w1 = sequence_predictions(&gt, &pred, 1);
    for (o, p) in w1.iter().zip(&pred) {
        assert!(max_diff(&o.unwrap(), &p.unwrap()) < 1e-12);
    }
}

/// Ties go to the cluster started earlier; a pose joins the first cluster with ANY member within
/// the thresholds (so clusters chain).
#[test]
fn ties_go_to_the_earlier_cluster_and_clusters_chain() {
    let z = |deg: f64, x: f64| pose(axis_angle([0.0, 0.0, 1.0], deg), [x, 0.0, 0.0]);
    let gt = [Pose::IDENTITY; 4];

    // C, A, C', A' → clusters {C, C'} (started first) and {A, A'}: a tie, C wins.
    let c0 = z(90.0, 2.0);
    let c1 = z(90.0, 2.02);
    let a0 = z(0.0, 0.0);
    let a1 = z(0.0, 0.02);
    let out = sequence_predictions(&gt, &[c0, a0, c1, a1].map(Some), 4);
    assert!(max_diff(&out[3].unwrap(), &z(90.0, 2.01)) < 1e-12, "tie → earlier cluster");
    // A, C, A', C' → A wins.
    let out = sequence_predictions(&gt, &[a0, c0, a1, c1].map(Some), 4);
    assert!(max_diff(&out[3].unwrap(), &z(0.0, 0.01)) < 1e-12, "tie → earlier cluster");

    // Chaining: 0°, 4°, 8° about z (4° steps, same centre). 8° is not within 5° of 0°, but it is
    // within 5° of 4°, so all three form one cluster; the blend is the 4° pose.
    let gt3 = [Pose::IDENTITY; 3];
    let out = sequence_predictions(&gt3, &[z(0.0, 0.0), z(4.0, 0.0), z(8.0, 0.0)].map(Some), 3);
    assert!(max_diff(&out[2].unwrap(), &z(4.0, 0.0)) < 1e-12, "one chained cluster");
}

/// No valid pose in the window → the frame's own prediction, possibly missing; invalid predictions
/// (NaN) and frames with invalid ground truth are skipped.
#[test]
fn no_valid_pose_gives_the_frame_its_own_prediction() {
    let p = pose(axis_angle([0.0, 1.0, 0.0], 10.0), [1.0, 0.0, 0.0]);
    let nan = Pose::new(DMat4::from_cols_array(&[f64::NAN; 16]));
    let gt = [Pose::IDENTITY; 4];

    // Frames 0, 1 have nothing valid in their window (window 2): frame 0 stays None, frame 1 keeps
    // its NaN pose as given. Frame 2 has p; frame 3 (None) inherits p from frame 2's window slot.
    let out = sequence_predictions(&gt, &[None, Some(nan), Some(p), None], 2);
    assert!(out[0].is_none());
    assert!(out[1].is_some_and(|o| !o.is_valid()), "own (invalid) prediction passed through");
    assert!(max_diff(&out[2].unwrap(), &p) < 1e-12);
    assert!(max_diff(&out[3].unwrap(), &p) < 1e-12, "a missing frame is filled from its window");

    // A frame whose ground truth is invalid returns its own prediction unchanged, and contributes
    // nothing to its neighbours' windows.
    let q = pose(axis_angle([0.0, 1.0, 0.0], 100.0), [-4.0, 0.0, 0.0]);
    let bad_gt = [Pose::IDENTITY, nan, Pose::IDENTITY];
    let out = sequence_predictions(&bad_gt, &[Some(p), Some(q), None], 3);
    assert!(max_diff(&out[1].unwrap(), &q) < 1e-12, "own prediction where the ground truth is invalid");
    assert!(max_diff(&out[2].unwrap(), &p) < 1e-12, "frame 1 contributed nothing");
}

/// Blending is invariant to the sign of each member's quaternion, also across hemispheres.
#[test]
fn blend_is_sign_invariant() {
    let q1 = DQuat::from_rotation_z(3.1);
    let q2 = DQuat::from_rotation_z(-3.1); // 2π − 6.2 rad ≈ 4.6° from q1, opposite hemisphere
    assert!(q1.dot(q2) < 0.0);
    let t1 = DVec3::new(1.0, 0.0, 0.0);
    let t2 = DVec3::new(1.02, 0.0, 0.0);
    let a = DualQuat::from_rotation_translation(q1, t1);
    let b = DualQuat::from_rotation_translation(q2, t2);
    let b_flipped = DualQuat::from_rotation_translation(-q2, t2);
    let r1 = DualQuat::blend(&[a, b]).unwrap().to_pose();
    let r2 = DualQuat::blend(&[a, b_flipped]).unwrap().to_pose();
    let r3 = DualQuat::blend(&[DualQuat::from_rotation_translation(-q1, t1), b]).unwrap().to_pose();
    assert!(max_diff(&r1, &r2) < 1e-12);
    assert!(max_diff(&r1, &r3) < 1e-12);
    // The blend is the rotation by π about z (halfway), not a near-identity cancellation.
    assert!((r1.quat().dot(DQuat::from_rotation_z(std::f64::consts::PI)).abs() - 1.0).abs() < 1e-12);
    assert!((r1.center() - DVec3::new(1.01, 0.0, 0.0)).length() < 1e-3);
    // Negative control: without sign alignment the real parts nearly cancel.
    let naive = DualQuat { real: a.real + b.real, dual: a.dual + b.dual };
    assert!(naive.real.length() < 0.1);
}
