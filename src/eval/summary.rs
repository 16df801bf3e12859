//! The summary statistics of one method: the columns of the paper's Table 3 (docs/README.md §5, §4, §9).

use serde::Serialize;

/// The error of one predicted frame (one line of `errors.txt`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameError {
    /// `seqXX_YY/frame-NNNNNN`.
    pub frame: String,
    /// `Δt = ‖t̂ − t‖`, metres.
    pub translation_m: f64,
    /// `Δθ = 2·acos(|q·q̂|)`, degrees.
    pub rotation_deg: f64,
    /// DCRE (docs/measures.md#dcre (§4), fraction of the image diagonal, in `[0, 1]`); `None` when the frame's depth is
    /// missing or has no valid pixel (an error for that frame: it never counts as a success).
    pub dcre: Option<f64>,
    /// docs/measures.md#object-relocalization (§9): the failed prediction (`DCRE ≥ 0.15`) matches the camera pose relative to a moved
    /// object. `false` when the dataset has no object motions.
    pub object_relocalized: bool,
}

impl FrameError {
    /// Whether the prediction failed: its DCRE is available and at least [`FAILURE_THRESHOLD`].
    pub(crate) fn failed(&self) -> bool {
        self.dcre.is_some_and(|d| d >= FAILURE_THRESHOLD)
    }
}

/// Counts of input problems, per method (first few of each are listed in the report).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ProblemCounts {
    /// Predicted frame ids that are not ground-truth frames of the selection (ignored).
    pub unknown_frames: usize,
    /// Lines repeating an earlier frame (the later one was used).
    pub duplicates: usize,
    /// Lines with NaN/infinite values or a zero quaternion ("no prediction").
    pub nan_predictions: usize,
    /// Quaternions with `|‖q‖ − 1| > 1e-3` (normalised and used).
    pub non_unit_quaternions: usize,
    /// Malformed lines skipped in lenient mode.
    pub skipped_lines: usize,
    /// Predicted frames whose depth was missing or had no valid pixel (DCRE unavailable; counted
    /// as DCRE failures, never as successes).
    pub missing_depth: usize,
}

/// Table 3 of the paper for one method, plus the counts behind it.
///
/// `p` = number of ground-truth frames of the selection. All fractions divide by `p`:
/// inliers and outliers are counted over the predicted frames, so a missing prediction is neither
/// (it is `N/A`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// The method (prediction file stem).
    pub method: String,
    /// `p`: ground-truth frames evaluated.
    pub frames: usize,
    /// Frames of the `p` with a valid prediction.
    pub predicted: usize,
    /// `E_a(0.05 m, 5°) = (1/p) Σ 1[Δt < 0.05 ∧ Δθ < 5]`.
    pub e_a: f64,
    /// `Δt̃`: median translation error over the predicted frames, metres (`None` if none).
    pub median_translation_m: Option<f64>,
    /// `Δθ̃`: median rotation error over the predicted frames, degrees (`None` if none).
    pub median_rotation_deg: Option<f64>,
    /// `E_f(0.05) = (1/p) Σ 1[DCRE < 0.05]`.
    pub e_f_005: f64,
    /// `E_f(0.15) = (1/p) Σ 1[DCRE < 0.15]`.
    pub e_f_015: f64,
    /// `N/A`: fraction of the `p` frames without a valid prediction.
    pub na: f64,
    /// `Ē_a(0.5 m, 25°) = (1/p) Σ_predicted 1[Δt ≥ 0.5 ∨ Δθ ≥ 25]`.
    pub outliers_a: f64,
    /// `Ē_f(0.5) = (1/p) Σ_predicted 1[DCRE ≥ 0.5]` (frames with unavailable DCRE excluded).
    pub outliers_f: f64,
    /// `Obj.` = object re-localizations / failed predicted frames (`DCRE ≥ 0.15`). `None` when the
    /// dataset has no object motions or the method has no failed frame.
    pub obj: Option<f64>,
    /// Failed predicted frames (`DCRE ≥ 0.15`), the denominator of `Obj.`.
    pub failed: usize,
    /// Object re-localizations among them, the numerator of `Obj.`.
    pub object_relocalized: usize,
    /// Input problems.
    pub problems: ProblemCounts,
}

/// The DCRE at and above which a predicted frame has failed (docs/README.md §5, §9): `E_f(0.15)` counts the
/// frames below it, `Obj.` looks at the frames at or above it. The one constant for the crate (the
/// filter table of [`crate::analysis`] uses the same value).
pub(crate) const FAILURE_THRESHOLD: f64 = crate::analysis::filters::E_F_THRESHOLD;

/// The column headers of [`Summary::row`], in the paper's order.
pub(crate) const TABLE3_COLUMNS: [&str; 8] =
    ["E_a(0.05m,5°)", "(Δt̃, Δθ̃)", "E_f(0.05)", "E_f(0.15)", "N/A", "Ē_a(0.5m,25°)", "Ē_f(0.5)", "Obj."];

/// Median of `v` (mean of the two middle values for an even count); `None` for an empty slice.
pub(crate) fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) })
}

impl Summary {
    /// Computes the summary of `errors` (the predicted frames among the `p` ground-truth frames).
    /// `with_objects`: whether the dataset has object motions (else `Obj.` is `None`).
    pub(crate) fn compute(
        method: impl Into<String>,
        p: usize,
        errors: &[FrameError],
        with_objects: bool,
        problems: ProblemCounts,
    ) -> Summary {
        let frac = |n: usize| if p == 0 { 0.0 } else { n as f64 / p as f64 };
        let count = |f: &dyn Fn(&FrameError) -> bool| errors.iter().filter(|e| f(e)).count();
        let inliers_a = count(&|e| e.translation_m < 0.05 && e.rotation_deg < 5.0);
        let outliers_a = count(&|e| e.translation_m >= 0.5 || e.rotation_deg >= 25.0);
        let f005 = count(&|e| e.dcre.is_some_and(|d| d < 0.05));
        let f015 = count(&|e| e.dcre.is_some_and(|d| d < FAILURE_THRESHOLD));
        let outliers_f = count(&|e| e.dcre.is_some_and(|d| d >= 0.5));
        let failed = count(&|e| e.failed());
        let object_relocalized = count(&|e| e.object_relocalized && e.failed());
        let mut t: Vec<f64> = errors.iter().map(|e| e.translation_m).collect();
        let mut r: Vec<f64> = errors.iter().map(|e| e.rotation_deg).collect();
        Summary {
            method: method.into(),
            frames: p,
            predicted: errors.len(),
            e_a: frac(inliers_a),
            median_translation_m: median(&mut t),
            median_rotation_deg: median(&mut r),
            e_f_005: frac(f005),
            e_f_015: frac(f015),
            na: frac(p.saturating_sub(errors.len())),
            outliers_a: frac(outliers_a),
            outliers_f: frac(outliers_f),
            obj: (with_objects && failed > 0).then(|| object_relocalized as f64 / failed as f64),
            failed,
            object_relocalized,
            problems,
        }
    }

    /// The eight Table 3 cells, formatted as in the paper (see [`TABLE3_COLUMNS`]).
    pub(crate) fn row(&self) -> [String; 8] {
        let medians = match (self.median_translation_m, self.median_rotation_deg) {
            (Some(t), Some(r)) => format!("({t:.2}, {r:.2})"),
            _ => "(–, –)".to_string(),
        };
        [
            format!("{:.4}", self.e_a),
            medians,
            format!("{:.3}", self.e_f_005),
            format!("{:.3}", self.e_f_015),
            format!("{:.3}", self.na),
            format!("{:.4}", self.outliers_a),
            format!("{:.3}", self.outliers_f),
            self.obj.map_or("–".to_string(), |o| format!("{o:.3}")),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fe(t: f64, r: f64, d: Option<f64>, obj: bool) -> FrameError {
        FrameError {
            frame: "s/frame-0".into(),
            translation_m: t,
            rotation_deg: r,
            dcre: d,
            object_relocalized: obj,
        }
    }

    #[test]
    fn denominators_follow_spec() {
        // p = 10 frames, 5 predicted.
        let errors = vec![
            fe(0.01, 1.0, Some(0.01), false),  // inlier everywhere
            fe(0.04, 6.0, Some(0.10), false),  // rotation too large for E_a; E_f(0.15) only
            fe(0.60, 1.0, Some(0.60), true),   // outlier in both; object re-localization
            fe(0.10, 30.0, Some(0.20), false), // outlier a; failed
            fe(0.02, 2.0, None, false),        // missing depth: E_a yes, E_f no, Ē_f no
        ];
        let s = Summary::compute("m", 10, &errors, true, ProblemCounts::default());
        assert_eq!(s.predicted, 5);
        assert!((s.e_a - 0.2).abs() < 1e-12);
        assert!((s.e_f_005 - 0.1).abs() < 1e-12);
        assert!((s.e_f_015 - 0.2).abs() < 1e-12);
        assert!((s.na - 0.5).abs() < 1e-12);
        assert!((s.outliers_a - 0.2).abs() < 1e-12);
        assert!((s.outliers_f - 0.1).abs() < 1e-12);
        assert_eq!(s.failed, 2);
        assert_eq!(s.obj, Some(0.5));
        assert_eq!(s.median_translation_m, Some(0.04));
        assert_eq!(s.median_rotation_deg, Some(2.0));
        let without = Summary::compute("m", 10, &errors, false, ProblemCounts::default());
        assert_eq!(without.obj, None);
    }

    #[test]
    fn medians_and_empty() {
        assert_eq!(median(&mut []), None);
        assert_eq!(median(&mut [3.0, 1.0]), Some(2.0));
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        let s = Summary::compute("m", 4, &[], true, ProblemCounts::default());
        assert_eq!(s.na, 1.0);
        assert_eq!(s.obj, None);
        assert_eq!(s.row()[1], "(–, –)");
        let z = Summary::compute("m", 0, &[], false, ProblemCounts::default());
        assert_eq!(z.e_a, 0.0);
    }

    #[test]
    fn row_has_eight_cells() {
        let s =
            Summary::compute("m", 2, &[fe(0.012, 1.5, Some(0.01), false)], true, ProblemCounts::default());
        let row = s.row();
        assert_eq!(row[0], "0.5000");
        assert_eq!(row[1], "(0.01, 1.50)");
        assert_eq!(row[4], "0.500");
        assert_eq!(row[7], "–");
    }
}
