//! `change_rank STATS ERRORS...`: Spearman's rank correlation of each method's per-frame DCRE with
//! the change measures `ρ_v` (NCCOEFF), `ζ_v` (NSSD), `ζ_s` (SemanticChange) and `ζ_g`
//! (GeometricChange) of `stats.txt`, with a 95% confidence interval (Fisher's z with Fieller et
//! al.'s variance 1.06 / (n − 3)). ERRORS are `relocbench eval`'s `<method>/errors.txt`; a frame of
//! `stats.txt` that a method did not predict ranks as the worst DCRE (+∞), as `E_f` counts it a
//! failure. Frames whose measure is NaN are left out of that measure's correlation. Ties take their
//! average rank.

use std::collections::HashMap;

use relocbench::stats::read_stats;

/// Average ranks (1-based) of `v`, ties sharing the mean of their positions.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = avg;
        }
        i = j + 1;
    }
    r
}

/// Pearson's correlation of the ranks (Spearman's ρ), in f64; 0 when either has no spread.
fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let (rx, ry) = (ranks(x), ranks(y));
    let n = x.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx == 0.0 || syy == 0.0 {
        0.0
    } else {
        sxy / (sxx * syy).sqrt()
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Self-checks of the definition: monotone data give ±1, ties are averaged.
    assert_eq!(spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 90.0]), 1.0);
    assert_eq!(spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]), -1.0);
    assert_eq!(ranks(&[5.0, 1.0, 5.0, f64::INFINITY]), [2.5, 1.0, 2.5, 4.0]);
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (stats_path, errors) = args.split_first().ok_or("usage: change_rank STATS ERRORS...")?;
    let stats = read_stats(stats_path)?;
    println!("| method | measure | n | Spearman ρ | 95% CI |\n|---|---|---:|---:|---|");
    for path in errors {
        let text = std::fs::read_to_string(path)?;
        let dcre: HashMap<&str, f64> = text
            .lines()
            .filter(|l| !l.starts_with('#'))
            .filter_map(|l| {
                let f: Vec<&str> = l.split_whitespace().collect();
                Some((*f.first()?, f.get(3)?.parse::<f64>().ok()?))
            })
            .collect();
        let method = std::path::Path::new(path)
            .parent()
            .and_then(|p| p.file_name())
            .map_or(path.clone(), |n| n.to_string_lossy().into_owned());
        for (name, get) in [
            ("ρ_v", (|r: &relocbench::StatsRow| r.nccoeff) as fn(&relocbench::StatsRow) -> f64),
            ("ζ_v", |r| r.nssd),
            ("ζ_s", |r| r.semantic_change),
            ("ζ_g", |r| r.geometric_change),
        ] {
            let (x, y): (Vec<f64>, Vec<f64>) = stats
                .iter()
                .filter(|r| get(r).is_finite())
                .map(|r| {
                    (
                        get(r),
                        dcre.get(r.frame.as_str())
                            .copied()
                            .filter(|d| d.is_finite())
                            .unwrap_or(f64::INFINITY),
                    )
                })
                .unzip();
            let n = x.len();
            let rho = spearman(&x, &y);
            let (lo, hi) = if n > 3 {
                let z = rho.clamp(-0.999_999, 0.999_999).atanh();
                let se = (1.06 / (n as f64 - 3.0)).sqrt();
                ((z - 1.96 * se).tanh(), (z + 1.96 * se).tanh())
            } else {
                (f64::NAN, f64::NAN)
            };
            println!("| {method} | {name} | {n} | {rho:.3} | [{lo:.3}, {hi:.3}] |");
        }
    }
    Ok(())
}
