//! Unit tests of the analysis internals (filters, Table 7, change correlation, the Fig. 7 plot),
//! moved here from `tests/suite/analysis.rs` when these items left the public API; the front doors keep
//! their tests in `tests/suite/analysis.rs`.

use std::collections::HashMap;

use super::filters::{change_correlation, filter_table, Constraint, Measure, E_F_THRESHOLD, FILTERS};
use crate::stats::StatsRow;

/// A frame every filter with the "default" column constraints keeps, with easy changes.
pub(super) fn base_row(frame: &str) -> StatsRow {
    StatsRow {
        frame: frame.to_string(),
        nssd: 0.2,
        nccoeff: 0.9,
        semantic_change: 0.05,
        geometric_change: 10.0,
        vol: 20.0,
        context: 1.0,
        pose_novelty: 300.0,
    }
}

// ---------------------------------------------------------------------------------------------
// Filters

fn keeps(id: u8, row: &StatsRow) -> bool {
    FILTERS.iter().find(|f| f.id == id).unwrap().keeps(row)
}

/// `f(v)` applied to copies of the base row at `v`, just below and just above.
fn at(v: f64, set: impl Fn(&mut StatsRow, f64)) -> [StatsRow; 3] {
    [v.next_down(), v, v.next_up()].map(|x| {
        let mut r = base_row("f");
        set(&mut r, x);
        r
    })
}

#[test]
fn filter_table_is_spec_table() {
    assert_eq!(FILTERS.len(), 11);
    let names: Vec<&str> = FILTERS.iter().map(|f| f.name).collect();
    assert_eq!(
        names,
        [
            "no filter",
            "default",
            "well-textured",
            "texture-less",
            "high context",
            "medium context",
            "low context",
            "novel poses",
            "not novel poses",
            "easy changes",
            "hard changes"
        ]
    );
    for (i, f) in FILTERS.iter().enumerate() {
        assert_eq!(f.id as usize, i + 1);
    }
    assert_eq!(FILTERS[0].vol, Constraint::Any);
    assert_eq!(FILTERS[10].nccoeff, Constraint::Le(0.7));
}

#[test]
fn filter_vol_boundaries() {
    // σ > 7.2 (default), > 33 (well-textured), ≤ 33 (texture-less).
    let [below, on, above] = at(7.2, |r, v| r.vol = v);
    assert!(!keeps(2, &below) && !keeps(2, &on) && keeps(2, &above));
    let [below, on, above] = at(33.0, |r, v| r.vol = v);
    assert!(!keeps(3, &below) && !keeps(3, &on) && keeps(3, &above));
    assert!(keeps(4, &below) && keeps(4, &on) && !keeps(4, &above));
    assert!(keeps(4, &at(7.2, |r, v| r.vol = v)[1]), "texture-less has no lower bound");
}

#[test]
fn filter_context_boundaries() {
    // ν ∈ [0.2, 8] (default), > 2.4 (high), [0.9, 2.4] (medium), ≤ 0.9 (low).
    let [below, on, above] = at(0.2, |r, v| r.context = v);
    assert!(!keeps(2, &below) && keeps(2, &on) && keeps(2, &above));
    let [below, on, above] = at(8.0, |r, v| r.context = v);
    assert!(keeps(2, &below) && keeps(2, &on) && !keeps(2, &above));
    assert!(keeps(5, &above), "high context has no upper bound");
    let [below, on, above] = at(2.4, |r, v| r.context = v);
    assert!(!keeps(5, &below) && !keeps(5, &on) && keeps(5, &above));
    assert!(keeps(6, &below) && keeps(6, &on) && !keeps(6, &above));
    let [below, on, above] = at(0.9, |r, v| r.context = v);
    assert!(!keeps(6, &below) && keeps(6, &on) && keeps(6, &above));
    assert!(keeps(7, &below) && keeps(7, &on) && !keeps(7, &above));
    assert!(keeps(7, &at(0.0, |r, v| r.context = v)[1]), "low context has no lower bound");
}

#[test]
fn filter_novelty_boundaries() {
    // η ≤ 650 (default), > 500 (novel), ≤ 150 (not novel).
    let [below, on, above] = at(650.0, |r, v| r.pose_novelty = v);
    assert!(keeps(2, &below) && keeps(2, &on) && !keeps(2, &above));
    for id in [3, 4, 5, 6, 7, 10, 11] {
        let mut r = above.clone();
        r.vol = 40.0;
        r.nccoeff = 0.5;
        r.semantic_change = 0.5;
        r.geometric_change = 50.0;
        r.vol = if id == 4 { 20.0 } else { 40.0 };
        r.context = if id == 5 {
            3.0
        } else if id == 7 {
            0.5
        } else {
            1.0
        };
        assert!(!keeps(id, &r), "filter {id} bounds η ≤ 650");
    }
    let [below, on, above] = at(500.0, |r, v| r.pose_novelty = v);
    assert!(!keeps(8, &below) && !keeps(8, &on) && keeps(8, &above));
    assert!(keeps(8, &at(1000.0, |r, v| r.pose_novelty = v)[1]), "novel poses has no upper bound");
    let [below, on, above] = at(150.0, |r, v| r.pose_novelty = v);
    assert!(keeps(9, &below) && keeps(9, &on) && !keeps(9, &above));
}

#[test]
fn filter_change_boundaries() {
    // easy: ρ_v > 0.8, ζ_s ≤ 0.1, ζ_g ≤ 30. hard: ρ_v ≤ 0.7, ζ_s > 0.4, ζ_g > 30.
    let hard = |r: &mut StatsRow| {
        r.nccoeff = 0.5;
        r.semantic_change = 0.5;
        r.geometric_change = 50.0;
    };
    let [below, on, above] = at(0.8, |r, v| r.nccoeff = v);
    assert!(!keeps(10, &below) && !keeps(10, &on) && keeps(10, &above));
    let [below, on, above] = at(0.1, |r, v| r.semantic_change = v);
    assert!(keeps(10, &below) && keeps(10, &on) && !keeps(10, &above));
    let [below, on, above] = at(30.0, |r, v| r.geometric_change = v);
    assert!(keeps(10, &below) && keeps(10, &on) && !keeps(10, &above));

    let [below, on, above] = at(0.7, |r, v| {
        hard(r);
        r.nccoeff = v
    });
    assert!(keeps(11, &below) && keeps(11, &on) && !keeps(11, &above));
    let [below, on, above] = at(0.4, |r, v| {
        hard(r);
        r.semantic_change = v
    });
    assert!(!keeps(11, &below) && !keeps(11, &on) && keeps(11, &above));
    let [below, on, above] = at(30.0, |r, v| {
        hard(r);
        r.geometric_change = v
    });
    assert!(!keeps(11, &below) && !keeps(11, &on) && keeps(11, &above));
    // Change filters also apply the default difficulty constraints.
    let mut r = base_row("f");
    r.vol = 7.0;
    assert!(!keeps(10, &r));
    hard(&mut r);
    assert!(!keeps(11, &r));
    r.vol = 20.0;
    assert!(keeps(11, &r) && !keeps(10, &r));
}

/// A row the filter keeps (each filter's other constraints satisfied with margin).
fn passing_row(id: u8) -> StatsRow {
    let mut r = base_row("p");
    match id {
        3 => r.vol = 40.0,
        5 => r.context = 3.0,
        7 => r.context = 0.5,
        8 => r.pose_novelty = 600.0,
        9 => r.pose_novelty = 100.0,
        11 => {
            r.nccoeff = 0.5;
            r.semantic_change = 0.5;
            r.geometric_change = 50.0;
        }
        _ => {}
    }
    assert!(keeps(id, &r), "passing row of filter {id}");
    r
}

type Setter = fn(&mut StatsRow, f64);

#[test]
fn every_filter_boundary_from_spec_table() {
    // (filter, column, threshold, kept just below / at / just above), transcribed from docs/measures.md#filters (§8).
    let vol: Setter = |r, v| r.vol = v;
    let ctx: Setter = |r, v| r.context = v;
    let nov: Setter = |r, v| r.pose_novelty = v;
    let ncc: Setter = |r, v| r.nccoeff = v;
    let sem: Setter = |r, v| r.semantic_change = v;
    let geo: Setter = |r, v| r.geometric_change = v;
    const GT: [bool; 3] = [false, false, true]; // "> x"
    const LE: [bool; 3] = [true, true, false]; // "≤ x"
    const LO: [bool; 3] = [false, true, true]; // lower end of "[lo, hi]"
    let mut cases: Vec<(u8, Setter, f64, [bool; 3])> = Vec::new();
    for id in [2, 5, 6, 7, 8, 9, 10, 11] {
        cases.push((id, vol, 7.2, GT));
    }
    cases.push((3, vol, 33.0, GT));
    cases.push((4, vol, 33.0, LE));
    for id in [2, 3, 4, 8, 9, 10, 11] {
        cases.push((id, ctx, 0.2, LO));
        cases.push((id, ctx, 8.0, LE));
    }
    cases.push((5, ctx, 2.4, GT));
    cases.push((6, ctx, 0.9, LO));
    cases.push((6, ctx, 2.4, LE));
    cases.push((7, ctx, 0.9, LE));
    for id in [2, 3, 4, 5, 6, 7, 10, 11] {
        cases.push((id, nov, 650.0, LE));
    }
    cases.push((8, nov, 500.0, GT));
    cases.push((9, nov, 150.0, LE));
    cases.push((10, ncc, 0.8, GT));
    cases.push((10, sem, 0.1, LE));
    cases.push((10, geo, 30.0, LE));
    cases.push((11, ncc, 0.7, LE));
    cases.push((11, sem, 0.4, GT));
    cases.push((11, geo, 30.0, GT));
    for (id, set, x, expected) in cases {
        let got = [x.next_down(), x, x.next_up()].map(|v| {
            let mut r = passing_row(id);
            set(&mut r, v);
            keeps(id, &r)
        });
        assert_eq!(got, expected, "filter {id} at {x}");
        // NaN in the constrained column is never kept.
        let mut r = passing_row(id);
        set(&mut r, f64::NAN);
        assert!(!keeps(id, &r), "filter {id}: NaN at the column bounded by {x}");
    }
    // "no filter" keeps every value of every column.
    for set in [vol, ctx, nov, ncc, sem, geo] {
        for v in [f64::NAN, -1e9, 0.0, 1e9] {
            let mut r = base_row("x");
            set(&mut r, v);
            assert!(keeps(1, &r));
        }
    }
}

#[test]
fn filter_nan_policy() {
    let mut r = base_row("f");
    r.vol = f64::NAN;
    assert!(keeps(1, &r), "no filter keeps everything");
    assert!((2..=11).all(|id| !keeps(id, &r)), "NaN in a constrained column is not kept");
    let mut r = base_row("f");
    r.semantic_change = f64::NAN;
    r.nssd = f64::NAN;
    assert!(keeps(2, &r), "NaN in an unconstrained column does not matter");
    assert!(!keeps(10, &r) && !keeps(11, &r));
    let nan_row = StatsRow {
        frame: "n".into(),
        nssd: f64::NAN,
        nccoeff: f64::NAN,
        semantic_change: f64::NAN,
        geometric_change: f64::NAN,
        vol: f64::NAN,
        context: f64::NAN,
        pose_novelty: f64::NAN,
    };
    assert!(keeps(1, &nan_row));
}

fn dcre_map(entries: &[(&str, Option<f64>)]) -> HashMap<String, Option<f64>> {
    entries.iter().map(|(k, v)| (k.to_string(), *v)).collect()
}

#[test]
fn filter_table_hand_made() {
    // a: default, well-textured, medium context; b: texture-less (σ = 20), low context (ν = 0.5);
    // c: σ = 5 (no filter, texture-less); d: well-textured, novel (η = 600), hard changes.
    let a = StatsRow { vol: 50.0, context: 1.0, ..base_row("a") };
    let b = StatsRow { vol: 20.0, context: 0.5, ..base_row("b") };
    let c = StatsRow { vol: 5.0, ..base_row("c") };
    let d = StatsRow {
        vol: 40.0,
        pose_novelty: 600.0,
        nccoeff: 0.3,
        semantic_change: 0.6,
        geometric_change: 80.0,
        ..base_row("d")
    };
    let stats = [a, b, c, d];
    let m1 =
        dcre_map(&[("a", Some(0.01)), ("b", Some(0.2)), ("c", Some(0.149)), ("d", None), ("zz", Some(0.0))]);
    // m2 has no entry for c (failure), and exactly the threshold for a (failure: < 0.15 is strict).
    let m2 = dcre_map(&[("a", Some(E_F_THRESHOLD)), ("b", Some(0.0)), ("d", Some(0.1))]);
    let table = filter_table(&stats, &[("M1".into(), m1), ("M2".into(), m2)]);
    assert_eq!(table.methods, ["M1", "M2"]);
    assert_eq!(table.total, 4);
    // M1 succeeds on a, c; M2 on b, d.
    let expect: [(usize, [Option<f64>; 2]); 11] = [
        (4, [Some(0.5), Some(0.5)]),             // 1 no filter: a, b, c, d
        (3, [Some(1.0 / 3.0), Some(2.0 / 3.0)]), // 2 default: a, b, d
        (2, [Some(0.5), Some(0.5)]),             // 3 well-textured (σ > 33): a, d
        (2, [Some(0.5), Some(0.5)]),             // 4 texture-less (σ ≤ 33): b, c
        (0, [None, None]),                       // 5 high context
        (2, [Some(0.5), Some(0.5)]),             // 6 medium context: a, d
        (1, [Some(0.0), Some(1.0)]),             // 7 low context: b
        (1, [Some(0.0), Some(1.0)]),             // 8 novel poses: d
        (0, [None, None]),                       // 9 not novel poses (η = 300 > 150)
        (2, [Some(0.5), Some(0.5)]),             // 10 easy changes: a, b
        (1, [Some(0.0), Some(1.0)]),             // 11 hard changes: d
    ];
    for (row, (kept, e_f)) in table.rows.iter().zip(expect) {
        assert_eq!(row.kept, kept, "filter {} {}", row.filter.id, row.filter.name);
        for (got, want) in row.e_f.iter().zip(e_f) {
            match (got, want) {
                (Some(g), Some(w)) => assert!((g - w).abs() < 1e-12, "filter {}: {g} vs {w}", row.filter.id),
                (None, None) => {}
                _ => panic!("filter {}: {got:?} vs {want:?}", row.filter.id),
            }
        }
    }
    let md = table.to_markdown();
    assert!(md.starts_with("| # | filter | frames | M1 | M2 |\n|---|---|---:|---:|---:|\n"), "{md}");
    assert!(md.contains("| 2 | default | 3 | 0.333 | 0.667 |"), "{md}");
    assert!(md.contains("| 5 | high context | 0 | – | – |"), "{md}");
    let csv = table.to_csv();
    assert_eq!(csv.lines().count(), 12);
    assert!(csv.starts_with("id,filter,frames,M1,M2\n1,no filter,4,0.5,0.5\n"), "{csv}");
    assert!(csv.contains("\n5,high context,0,,\n"), "{csv}");
    // Display is the Markdown table (what `relocbench eval --stats` prints).
    assert_eq!(table.to_string(), md);
}

#[test]
fn change_correlation_bins() {
    // Measure values 0..=9 (SemanticChange scaled), 5 bins of width 1.8 over [0, 9].
    let stats: Vec<StatsRow> = (0..10)
        .map(|i| StatsRow { geometric_change: i as f64, ..base_row(&format!("f{i}")) })
        .chain([StatsRow { geometric_change: f64::NAN, ..base_row("nan") }])
        .collect();
    // Success on even frames; f9 absent (failure), nan frame would be a success but is skipped.
    let dcre: HashMap<String, Option<f64>> = (0..9)
        .map(|i| (format!("f{i}"), Some(if i % 2 == 0 { 0.01 } else { 0.5 })))
        .chain([("nan".to_string(), Some(0.0))])
        .collect();
    let bins = change_correlation(&stats, &dcre, Measure::GeometricChange, 5);
    assert_eq!(bins.len(), 5);
    // Bin b holds values in [1.8 b, 1.8 (b+1)): {0,1}, {2,3}, {4,5}, {6,7}, {8,9}.
    let counts: Vec<usize> = bins.iter().map(|b| b.count).collect();
    assert_eq!(counts, [2, 2, 2, 2, 2]);
    for (b, p) in bins.iter().enumerate() {
        assert!((p.center - 1.8 * (b as f64 + 0.5)).abs() < 1e-12);
        assert_eq!(p.e_f, Some(0.5));
    }
    // Last bin: f8 success, f9 absent → 0.5. Running average over ±2 bins: all 0.5.
    assert!(bins.iter().all(|b| b.running_avg == Some(0.5)));

    // Uneven case: 3 bins over [0, 9] (width 3): {0,1,2}, {3,4,5}, {6,7,8,9}.
    let bins = change_correlation(&stats, &dcre, Measure::GeometricChange, 3);
    assert_eq!(bins.iter().map(|b| b.count).collect::<Vec<_>>(), [3, 3, 4]);
    assert_eq!(bins[0].e_f, Some(2.0 / 3.0));
    assert_eq!(bins[1].e_f, Some(1.0 / 3.0));
    assert_eq!(bins[2].e_f, Some(2.0 / 4.0));
    // Window ±2 covers all three bins: 5 successes / 10 frames.
    assert_eq!(bins[0].running_avg, Some(0.5));

    // Empty bins: values 0 and 9 only, 4 bins.
    let two = [stats[0].clone(), stats[9].clone()];
    let bins = change_correlation(&two, &dcre, Measure::GeometricChange, 4);
    assert_eq!(bins.iter().map(|b| b.count).collect::<Vec<_>>(), [1, 0, 0, 1]);
    assert_eq!(bins[1].e_f, None);
    assert_eq!(bins[1].running_avg, Some(0.5), "window of bin 1 holds bins 0..=3");
    assert_eq!(bins[0].running_avg, Some(1.0), "window of bin 0 holds bins 0..=2 (f0 succeeds)");

    // All values equal → one populated bin; no finite value → nothing.
    let same = [stats[0].clone(), stats[2].clone()].map(|r| StatsRow { geometric_change: 3.0, ..r });
    let bins = change_correlation(&same, &dcre, Measure::GeometricChange, 3);
    assert_eq!(bins[0].count, 2);
    assert_eq!(bins[0].e_f, Some(1.0));
    assert!(change_correlation(&stats[10..], &dcre, Measure::GeometricChange, 3).is_empty());
    // Measure selects the column.
    assert_eq!(Measure::Vol.value(&stats[0]), 20.0);
    assert_eq!(Measure::PoseNovelty.column(), "PoseNovelity");
}

// ---------------------------------------------------------------------------------------------
// Plots
