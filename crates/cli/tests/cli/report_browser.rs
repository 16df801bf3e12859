//! `eval --report` in a real headless browser (docs/report.md): a small synthetic dataset, three
//! methods (the ground truth, a copy 30 cm off, a copy rotated 20°), `stats`, then
//! `eval --stats --report`, and Debian's `chromium` loads `report.html`:
//!
//! (a) a screenshot that is not blank (pixel variance);
//! (b) the DOM after the page's script ran (`--dump-dom` with a virtual-time budget): every
//!     Table 3 cell equals `summary.json` (the full-precision `data-v` exactly, the shown text as
//!     the paper's formatting of that value), Table 7 and Fig. 7 are there, every `<img>` decoded
//!     (the script writes each image's `naturalWidth` into the DOM), the frame browser's panel was
//!     filled;
//! (c) no network: the page declares `default-src 'none'`, no `src`/`href` points outside `data:`
//!     or `#`, and chromium's net log of the page load holds no `http(s)` request of the page (its
//!     own background requests are told apart by their initiator) — with a negative control (a page
//!     that does load an `http://` image shows up in the same log).
//!
//! Needs `chromium` on `PATH` (or `RELOCBENCH_CHROMIUM`). `.ci/run` installs it (`apt-get install
//! chromium`) and sets `RELOCBENCH_REQUIRE_BROWSER=1`, under which a missing browser FAILS the
//! test. Elsewhere (a fresh machine with only the README's one prerequisite) the test passes
//! without the browser checks and says so on stderr (`SKIPPED: …`, shown with `--nocapture`).

use relocbench_test_support as common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    common::run_cli(env!("CARGO_BIN_EXE_relocbench"), args, &[])
}

/// The chromium binary, or None when the test may be skipped.
fn chromium() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("RELOCBENCH_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    for name in ["chromium", "chromium-browser"] {
        if let Ok(out) = Command::new("sh").arg("-c").arg(format!("command -v {name}")).output() {
            let p = String::from_utf8_lossy(&out.stdout).trim().to_string();
            if out.status.success() && !p.is_empty() {
                return Some(PathBuf::from(p));
            }
        }
    }
    let msg = "crates/cli/tests/cli/report_browser.rs needs Debian's `chromium` (apt-get install -y chromium; .ci/run \
               installs it), or RELOCBENCH_CHROMIUM=/path/to/chromium";
    if std::env::var("RELOCBENCH_REQUIRE_BROWSER").as_deref() == Ok("1") {
        panic!("{msg} (RELOCBENCH_REQUIRE_BROWSER=1)");
    }
    eprintln!("SKIPPED: the browser checks of report.html did not run: {msg}");
    None
}

/// Headless chromium with no background networking, in its own profile folder.
fn browser(bin: &Path, profile: &Path, extra: &[String], url: &str) -> Output {
    let out = Command::new(bin)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-default-apps",
            "--host-resolver-rules=MAP * ~NOTFOUND",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium runs");
    assert!(out.status.success(), "chromium failed: {}", String::from_utf8_lossy(&out.stderr));
    out
}

/// Every value of attribute `name` in `html`.
fn attr_values<'a>(html: &'a str, name: &str) -> Vec<&'a str> {
    let pat = format!(" {name}=\"");
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(i) = rest.find(&pat) {
        let v = &rest[i + pat.len()..];
        let end = v.find('"').expect("closed attribute");
        out.push(&v[..end]);
        rest = &v[end..];
    }
    out
}

fn between<'a>(s: &'a str, start: &str, end: &str) -> Option<&'a str> {
    let i = s.find(start)? + start.len();
    let j = s[i..].find(end)?;
    Some(&s[i..i + j])
}

/// `(key, data-v, data-v2, text)` of each `<td data-key=…>` of a row.
fn cells(row: &str) -> Vec<(String, String, Option<String>, String)> {
    let mut out = Vec::new();
    let mut rest = row;
    while let Some(i) = rest.find("<td data-key=\"") {
        let tag_end = rest[i..].find('>').unwrap() + i;
        let tag = &rest[i..tag_end];
        let text_end = rest[tag_end..].find("</td>").unwrap() + tag_end;
        let key = between(tag, "data-key=\"", "\"").unwrap().to_string();
        let v = between(tag, " data-v=\"", "\"").unwrap().to_string();
        let v2 = between(tag, " data-v2=\"", "\"").map(str::to_string);
        out.push((key, v, v2, rest[tag_end + 1..text_end].replace("&amp;", "&")));
        rest = &rest[text_end..];
    }
    out
}

/// The paper's formatting of a Table 3 value (independent of the crate's code).
fn expected_text(key: &str, s: &serde_json::Value) -> String {
    let f = |k: &str| s[k].as_f64();
    match key {
        "e_a" | "outliers_a" => format!("{:.4}", f(key).unwrap()),
        "median_translation_m" => match (f("median_translation_m"), f("median_rotation_deg")) {
            (Some(t), Some(r)) => format!("({t:.2}, {r:.2})"),
            _ => "(–, –)".into(),
        },
        "obj" => f("obj").map_or("–".into(), |v| format!("{v:.3}")),
        _ => format!("{:.3}", f(key).unwrap()),
    }
}

fn json_matches(v: &str, j: &serde_json::Value) -> bool {
    match (v, j.as_f64()) {
        ("null", None) => j.is_null(),
        (v, Some(x)) => v.parse::<f64>().ok() == Some(x),
        _ => false,
    }
}

fn write_method(gt: &str, path: &Path, edit: impl Fn(&mut Vec<f64>)) {
    let text: String = gt
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            if f.len() != 8 || l.starts_with('#') {
                return l.to_string() + "\n";
            }
            let mut v: Vec<f64> = f[1..].iter().map(|x| x.parse().unwrap()).collect();
            edit(&mut v);
            format!("{} {}\n", f[0], v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" "))
        })
        .collect();
    std::fs::write(path, text).unwrap();
}

#[test]
fn report_html_renders_offline_and_matches_summary_json() {
    let Some(bin) = chromium() else { return };
    let root = std::env::temp_dir().join(format!("relocbench-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let data = root.join("data");
    let d = data.to_str().unwrap();
    run(&["synth", "--out", d, "--size", "small", "--frames", "8", "--seed", "11"]);
    let gt = std::fs::read_to_string(data.join("GT_RIO10.txt")).unwrap();
    let methods = [root.join("perfect.txt"), root.join("off.txt"), root.join("turned.txt")];
    write_method(&gt, &methods[0], |_| {});
    write_method(&gt, &methods[1], |v| v[4] += 0.3);
    // Quaternion (w, x, y, z) times a 20° turn about z.
    write_method(&gt, &methods[2], |v| {
        let (c, s) = (10f64.to_radians().cos(), 10f64.to_radians().sin());
        let (w, x, y, z) = (v[0], v[1], v[2], v[3]);
        v[0] = w * c - z * s;
        v[1] = x * c + y * s;
        v[2] = y * c - x * s;
        v[3] = z * c + w * s;
    });
    let stats = root.join("stats.txt");
    run(&["stats", "--data", d, "--split", "val", "--out", stats.to_str().unwrap()]);
    let out = root.join("eval");
    let mut args: Vec<&str> = vec!["eval", "--data", d, "--split", "val", "--predictions"];
    args.extend(methods.iter().map(|p| p.to_str().unwrap()));
    args.extend([
        "--out",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
        "--report",
        "--report-worst",
        "3",
    ]);
    run(&args);
    let page = out.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    let url = format!("file://{}", page.display());

    // (c) Static: the CSP, and no reference outside data: URIs and fragments.
    assert!(html.contains("content=\"default-src 'none'; img-src data:;"), "no CSP meta");
    for name in ["src", "href", "xlink:href", "action", "poster"] {
        for v in attr_values(&html, name) {
            assert!(
                v.starts_with("data:") || v.starts_with('#'),
                "{name}=\"{}…\" points outside the page",
                &v[..v.len().min(60)]
            );
        }
    }
    assert!(!html.contains("url(") && !html.contains("@import"), "CSS must not load anything");

    // (a) Screenshot, not blank.
    let shot = root.join("shot.png");
    browser(
        &bin,
        &root.join("profile-a"),
        &[
            format!("--screenshot={}", shot.display()),
            "--window-size=1200,1800".into(),
            "--hide-scrollbars".into(),
        ],
        &url,
    );
    let img = image::open(&shot).expect("screenshot decodes").to_rgb8();
    let n = (img.width() * img.height()) as f64;
    let mean: f64 = img.pixels().map(|p| p[0] as f64 + p[1] as f64 + p[2] as f64).sum::<f64>() / (3.0 * n);
    let var: f64 =
        img.pixels().map(|p| (0..3).map(|c| (p[c] as f64 - mean).powi(2)).sum::<f64>()).sum::<f64>()
            / (3.0 * n);
    assert!(var > 100.0, "screenshot looks blank (variance {var:.1}, mean {mean:.1})");
    if let Ok(keep) = std::env::var("RELOCBENCH_REPORT_SCREENSHOT") {
        std::fs::copy(&shot, keep).unwrap();
    }

    // (b) The DOM after the script ran.
    let netlog = root.join("netlog.json");
    let dom = browser(
        &bin,
        &root.join("profile-b"),
        &[
            "--dump-dom".into(),
            "--virtual-time-budget=5000".into(),
            format!("--log-net-log={}", netlog.display()),
        ],
        &url,
    );
    let dom = String::from_utf8(dom.stdout).unwrap();
    assert!(dom.contains("data-ready=\"1\""), "the page's script did not finish");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let json_methods = json["methods"].as_array().unwrap();
    assert_eq!(json_methods.len(), 3);
    let table3 = between(&dom, "id=\"table3-table\"", "</table>").expect("Table 3 in the DOM");
    let mut checked = 0;
    for m in json_methods {
        let s = &m["summary"];
        let name = s["method"].as_str().unwrap();
        let row = between(table3, &format!("<tr data-method=\"{name}\">"), "</tr>")
            .unwrap_or_else(|| panic!("no row for {name}"));
        let cs = cells(row);
        assert_eq!(cs.len(), 8, "{name}: {row}");
        for (key, v, v2, text) in cs {
            assert!(
                json_matches(&v, &s[key.as_str()]),
                "{name} {key}: data-v {v} vs summary.json {}",
                s[key.as_str()]
            );
            if let Some(v2) = v2 {
                assert!(json_matches(&v2, &s["median_rotation_deg"]), "{name}: median rotation {v2}");
            }
            assert_eq!(text, expected_text(&key, s), "{name} {key}: shown text vs summary.json");
            checked += 1;
        }
    }
    assert_eq!(checked, 24);
    // Negative control of the comparison: a wrong value does not match.
    assert!(!json_matches("0.5", &serde_json::json!(0.25)) && !json_matches("null", &serde_json::json!(0.0)));
    assert!(
        dom.contains("id=\"table7-table\"") && dom.contains("id=\"change_correlation\""),
        "Table 7 / Fig. 7 missing"
    );
    assert!(dom.contains("id=\"cumulative\""), "cumulative plot missing");
    // Every image decoded.
    let widths = attr_values(&dom, "data-natural-width");
    let imgs = dom.matches("<img ").count();
    assert!(imgs >= 3 * 3 * 5, "expected the worst frames' images, found {imgs}");
    assert_eq!(widths.len(), imgs, "the script did not see every image");
    for w in &widths {
        assert!(w.parse::<u32>().unwrap() > 0, "an image did not decode (naturalWidth {w})");
    }
    assert_eq!(between(&dom, "data-images-decoded=\"", "\"").unwrap().parse::<usize>().unwrap(), imgs);
    // The frame browser showed a frame's panel.
    assert!(dom.contains("<h4>"), "the frame browser's panel is empty");

    // (c) Dynamic: the net log of loading the page holds no http(s) request.
    let log = std::fs::read_to_string(&netlog).unwrap();
    let requests = page_requests;
    assert!(requests(&log).is_empty(), "the page made network requests: {:?}", requests(&log));
    // Negative control: a page that loads an http image appears in the same kind of log.
    let bad = root.join("bad.html");
    std::fs::write(&bad, "<html><body><img src=\"http://relocbench.invalid/x.png\"></body></html>").unwrap();
    let badlog = root.join("badlog.json");
    browser(
        &bin,
        &root.join("profile-c"),
        &[
            "--dump-dom".into(),
            "--virtual-time-budget=2000".into(),
            format!("--log-net-log={}", badlog.display()),
        ],
        &format!("file://{}", bad.display()),
    );
    let bad_requests = requests(&std::fs::read_to_string(&badlog).unwrap());
    assert!(
        bad_requests.iter().any(|u| u.contains("relocbench.invalid")),
        "negative control: the http request was not seen in the net log ({bad_requests:?})"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// The http(s) URLs the page requested, from a chromium net log: `URL_REQUEST_START_JOB` events
/// whose initiator is an origin (a `file://` page's is `"null"`); chromium's own background
/// requests (update checks, account probes) carry `"not an origin"` and are not the page's.
fn page_requests(log: &str) -> Vec<String> {
    let j: serde_json::Value = serde_json::from_str(log).expect("net log is JSON");
    let start_job = j["constants"]["logEventTypes"]["URL_REQUEST_START_JOB"].as_u64().expect("event type");
    j["events"]
        .as_array()
        .expect("events")
        .iter()
        .filter(|e| e["type"].as_u64() == Some(start_job))
        .filter(|e| e["params"]["initiator"].as_str() != Some("not an origin"))
        .filter_map(|e| e["params"]["url"].as_str())
        .filter(|u| u.starts_with("http://") || u.starts_with("https://"))
        .map(str::to_string)
        .collect()
}

/// The method name of a prediction file named as an HTML attribute break plus an image with an
/// `onerror` handler. A page that builds markup from it runs the handler, which marks `<body>`.
const MARKUP_METHOD: &str = "\"><img src=x onerror=document.body.setAttribute('data-pwned','yes')>";

/// A prediction file named [`MARKUP_METHOD`]`.txt`, scored with `--report`: in the DOM after the
/// page's script ran (the frame browser's table is built from the method names), `<body>` has no
/// `data-pwned` (no handler ran) and the frame browser shows the name as text. Negative control:
/// the same browser on a page that puts the name into `innerHTML`, as the report's script once did,
/// does show `data-pwned="yes"`.
#[test]
fn a_method_named_as_markup_is_shown_as_text_and_runs_nothing() {
    let Some(bin) = chromium() else { return };
    let root = std::env::temp_dir().join(format!("relocbench-report-xss-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let data = root.join("data");
    let d = data.to_str().unwrap();
    run(&["synth", "--out", d, "--size", "small", "--frames", "4", "--seed", "3"]);
    let gt = std::fs::read_to_string(data.join("GT_RIO10.txt")).unwrap();
    let preds = root.join("preds");
    std::fs::create_dir_all(&preds).unwrap();
    let hostile = preds.join(format!("{MARKUP_METHOD}.txt"));
    write_method(&gt, &hostile, |v| v[4] += 0.1);
    let out = root.join("eval");
    let o = run(&[
        "eval",
        "--data",
        d,
        "--split",
        "val",
        "--predictions",
        hostile.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--report",
        "--report-worst",
        "1",
    ]);
    assert!(o.status.success(), "eval failed: {}", String::from_utf8_lossy(&o.stderr));
    let page = out.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.contains("; script-src 'sha256-") && !html.contains("script-src 'unsafe"), "CSP");
    // The raw name occurs nowhere in the page's bytes (escaped in HTML, \u-escaped in the JSON).
    assert!(!html.contains("<img src=x"), "the method name reached the page unescaped");
    let dom = browser(
        &bin,
        &root.join("profile"),
        &["--dump-dom".into(), "--virtual-time-budget=5000".into()],
        &format!("file://{}", page.display()),
    );
    let dom = String::from_utf8(dom.stdout).unwrap();
    assert!(dom.contains("data-ready=\"1\""), "the page's script did not finish");
    let body = between(&dom, "<body", ">").expect("a <body> tag");
    assert!(!body.contains("data-pwned"), "the method name ran as script: <body{body}>");
    let panel = between(&dom, "class=\"fp\"", "</table>").expect("a frame browser panel");
    assert!(
        panel.contains("<td class=\"l\">\"&gt;&lt;img src=x onerror=document.body.setAttribute('data-pwned','yes')&gt;</td>"),
        "the frame browser does not show the method name as text: {panel}"
    );

    // Negative control: the name built into innerHTML (no CSP) runs in this browser.
    let name_js = serde_json::to_string(MARKUP_METHOD).unwrap();
    let bad = root.join("innerhtml.html");
    std::fs::write(
        &bad,
        format!(
            "<!DOCTYPE html><html><body><div id=\"box\"></div><script>\
             document.getElementById('box').innerHTML='<table><tr><td>'+{name_js}+'</td></tr></table>';\
             </script></body></html>"
        ),
    )
    .unwrap();
    let dom = browser(
        &bin,
        &root.join("profile-bad"),
        &["--dump-dom".into(), "--virtual-time-budget=5000".into()],
        &format!("file://{}", bad.display()),
    );
    let dom = String::from_utf8(dom.stdout).unwrap();
    let body = between(&dom, "<body", ">").expect("a <body> tag");
    assert!(body.contains("data-pwned=\"yes\""), "negative control: the handler did not run: {dom}");
    let _ = std::fs::remove_dir_all(&root);
}
