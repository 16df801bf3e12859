//! Unit tests of the plots (Figs. 6 and 7): SVG structure, PNG pixels, failed writes.

use std::collections::HashMap;
use std::path::PathBuf;

use super::filters::{change_correlation, Measure};
use super::plot::{plot_change_correlation, plot_cumulative, MethodBins, MethodCurves};
use super::tests::base_row;
use crate::stats::StatsRow;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("relocbench-analysis-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn svg_attr(svg: &str, name: &str) -> u32 {
    let start = svg.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
    svg[start..].split('"').next().unwrap().parse().unwrap()
}

/// Checks the PNG decodes at the SVG's size, is not blank, and contains each method colour.
#[track_caller]
fn check_png(png: &std::path::Path, svg: &str, colors: &[[u8; 3]]) {
    let img = image::open(png).unwrap().into_rgb8();
    assert_eq!(img.dimensions(), (svg_attr(svg, "width"), svg_attr(svg, "height")));
    let white = img.pixels().filter(|p| p.0 == [255, 255, 255]).count();
    let total = img.pixels().count();
    assert!(white < total * 98 / 100 && white > total / 2, "{white} of {total} pixels white");
    let dark = img.pixels().filter(|p| p.0.iter().all(|c| *c < 80)).count();
    assert!(dark > 2000, "axes and text are drawn: {dark} dark pixels");
    for c in colors {
        let n = img.pixels().filter(|p| p.0.iter().zip(c).all(|(a, b)| a.abs_diff(*b) <= 8)).count();
        assert!(n > 50, "colour {c:?} appears in {n} pixels");
    }
}

#[test]
fn change_correlation_plot_svg_and_png() {
    let dir = tmp_dir("plots");
    let stats: Vec<StatsRow> = (0..200)
        .map(|i| {
            let x = i as f64 / 200.0;
            StatsRow {
                semantic_change: x,
                geometric_change: 400.0 * x,
                nssd: x,
                nccoeff: 1.0 - 2.0 * x,
                ..base_row(&format!("f{i}"))
            }
        })
        .collect();
    let methods: Vec<MethodBins> = [0.8, 0.5]
        .iter()
        .enumerate()
        .map(|(k, scale)| {
            let dcre: HashMap<String, Option<f64>> = (0..200)
                .map(|i| {
                    let ok = (i * 7 + k * 3) % 10 + 3 * k < 10 - i / 20;
                    (format!("f{i}"), ok.then_some(0.1 * scale))
                })
                .collect();
            let per =
                Measure::CHANGE.iter().map(|m| (*m, change_correlation(&stats, &dcre, *m, 10))).collect();
            (format!("method {k}"), per)
        })
        .collect();
    let paths = plot_change_correlation(&dir.join("fig7"), &methods).unwrap();
    let svg = std::fs::read_to_string(&paths[0]).unwrap();
    assert_eq!(svg.matches("class=\"running-average\"").count(), 8, "2 methods × 4 panels");
    assert_eq!(svg.matches("class=\"bin\"").count(), 2 * 4 * 10);
    assert_eq!(svg.matches("class=\"legend-entry\"").count(), 2);
    for m in Measure::CHANGE {
        assert!(svg.contains(&format!(">{}</text>", m.column())), "panel for {m:?}");
    }
    check_png(&paths[1], &svg, &[[31, 119, 180], [255, 127, 14]]);
    assert!(plot_change_correlation(&dir.join("fig7"), &[]).is_err());
    assert!(plot_change_correlation(&dir.join("fig7"), &[("m".into(), vec![])]).is_err());
}

// Fig. 6 (`plot_cumulative`, internal: `eval::Report::write_to` draws it), moved from tests/suite/analysis.rs.

#[test]
fn cumulative_plot_svg_and_png() {
    let dir = tmp_dir("plots");
    let stem = dir.join("fig6.cumulative");
    let n = 400;
    let a = MethodCurves {
        name: "Grove v2 & <friends>".into(),
        dcre: (0..300).map(|i| i as f64 / 1000.0).collect(),
        translation_m: (0..300).map(|i| i as f64 / 500.0).collect(),
        rotation_deg: (0..300).map(|i| i as f64 / 10.0).collect(),
        total_frames: n,
    };
    let b = MethodCurves {
        name: "D2-Net".into(),
        dcre: (0..n).map(|i| (i as f64 / n as f64).powi(2)).collect(),
        translation_m: (0..n).map(|i| i as f64 / n as f64).collect(),
        rotation_deg: vec![f64::NAN; n],
        total_frames: n,
    };
    let c = MethodCurves {
        name: "Active Search".into(),
        dcre: vec![0.01; 50],
        translation_m: vec![0.01; 50],
        rotation_deg: vec![1.0; 50],
        total_frames: n,
    };
    let paths = plot_cumulative(&stem, &[a, b, c]).unwrap();
    assert_eq!(paths, [dir.join("fig6.cumulative.svg"), dir.join("fig6.cumulative.png")]);
    let svg = std::fs::read_to_string(&paths[0]).unwrap();
    assert!(
        svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\"") && svg.trim_end().ends_with("</svg>")
    );
    assert_eq!(svg.matches("class=\"curve\"").count(), 9, "3 methods × 3 panels");
    assert_eq!(svg.matches("class=\"legend-entry\"").count(), 3);
    assert_eq!(svg.matches("class=\"marker\"").count(), 4, "0.05, 0.15, 0.05 m, 5°");
    assert!(svg.contains("Grove v2 &amp; &lt;friends&gt;"), "names are escaped");
    assert!(svg.contains(">Δθ [°]</text>"));
    // Every tag is closed: as many '<' as '>' outside text, and no raw '&' left unescaped.
    assert_eq!(svg.matches('<').count(), svg.matches('>').count());
    check_png(&paths[1], &svg, &[[31, 119, 180], [255, 127, 14], [44, 160, 44]]);
    // Errors.
    assert!(plot_cumulative(&stem, &[]).is_err());
    let bad = MethodCurves {
        name: "x".into(),
        dcre: vec![],
        translation_m: vec![],
        rotation_deg: vec![],
        total_frames: 0,
    };
    assert!(plot_cumulative(&stem, std::slice::from_ref(&bad)).is_err());
    let one = MethodCurves { total_frames: 1, ..bad };
    // Missing folders are created; a regular file where the folder should be is an output error
    // naming it, and nothing is written.
    let blocker = dir.join("blocker");
    std::fs::write(&blocker, "not a folder").unwrap();
    let err = plot_cumulative(&blocker.join("fig"), std::slice::from_ref(&one)).unwrap_err();
    assert!(matches!(err, crate::Error::Output { .. }), "{err}");
    assert!(err.to_string().contains("blocker"), "{err}");
    let made = plot_cumulative(&dir.join("no/such/dir/fig"), &[one]).unwrap();
    assert!(made.iter().all(|p| p.is_file()), "{made:?}");
}

#[test]
fn cumulative_curve_plateaus_at_predicted_fraction() {
    // One method, half of the frames predicted with zero error: the curve's right end sits at
    // y = 0.5, i.e. halfway up the panel; the full method reaches the top.
    let dir = tmp_dir("plots");
    let half = MethodCurves {
        name: "half".into(),
        dcre: vec![0.0; 10],
        translation_m: vec![0.0; 10],
        rotation_deg: vec![0.0; 10],
        total_frames: 20,
    };
    let full = MethodCurves { name: "full".into(), total_frames: 10, ..half.clone() };
    let paths = plot_cumulative(&dir.join("plateau"), &[half, full]).unwrap();
    let svg = std::fs::read_to_string(&paths[0]).unwrap();
    let curves: Vec<&str> = svg.lines().filter(|l| l.contains("class=\"curve\"")).collect();
    let last_y = |l: &str| -> f64 {
        let pts = l.split("points=\"").nth(1).unwrap().split('"').next().unwrap();
        pts.split(' ').next_back().unwrap().split(',').nth(1).unwrap().parse().unwrap()
    };
    let first_y = |l: &str| -> f64 {
        let pts = l.split("points=\"").nth(1).unwrap().split('"').next().unwrap();
        pts.split(' ').next().unwrap().split(',').nth(1).unwrap().parse().unwrap()
    };
    // Panel 1: curves[0] = half, curves[1] = full.
    let bottom = first_y(curves[0]); // y = 0 at x = 0 (nothing is below 0)
    let top_full = last_y(curves[1]);
    let mid = last_y(curves[0]);
    assert!(bottom > top_full);
    assert!((mid - (bottom + top_full) / 2.0).abs() < 0.01, "{bottom} {mid} {top_full}");
}
