//! `report.html` (docs/report.md): one self-contained page per evaluation — Table 3, the
//! per-sequence breakdown, the cumulative plots, Table 7 and Fig. 7 when statistics were given, the
//! each sequence seen from above, the other protocols (with [`HtmlOptions::protocols`]), the
//! worst frames of every method with their renders and DCRE maps, and a frame browser per
//! sequence. Images are inlined as `data:` URIs, plots as inline SVG, one small inline script;
//! a Content-Security-Policy forbids any request (`default-src 'none'`), so the page opens
//! offline and never touches the network.
//!
//! Every number of the tables is formatted from the same [`Summary`] values that `summary.json`
//! serialises ([`Summary::row`]); each cell also carries the full-precision value in `data-v`.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use maud::{html, Markup, PreEscaped, DOCTYPE};

use super::html_browser::browser_svg;
use super::html_images::base64;
use super::html_panels::Panel;
use super::protocol_report::{section_html, write_protocol_plots, ProtocolRuns};
use super::report::Report;
use super::summary::{FrameError, Summary, TABLE3_COLUMNS};
use super::{EvalFrame, Evaluation, Written};
use crate::dataset::{Dataset, Predictions};
use crate::error::{Error, Result};
use crate::stats::StatsRow;

/// Options of [`Evaluation::write_html`].
#[derive(Clone, Copy, Debug)]
pub struct HtmlOptions<'d> {
    /// Worst frames shown per method (by DCRE; frames without DCRE are not ranked). Default 5.
    pub worst: usize,
    /// The dataset, for the query colour images of the worst frames (`None`: not shown).
    pub dataset: Option<&'d Dataset>,
    /// Per-frame statistics (a `stats.txt`), for the change measures of each frame.
    pub stats: Option<&'d [StatsRow]>,
    /// The other benchmarks' protocols scored on the same frames: a "Protocols" section (their
    /// tables and plots, the plots also written into `out`).
    pub protocols: Option<ProtocolRuns<'d>>,
}

impl Default for HtmlOptions<'_> {
    fn default() -> Self {
        HtmlOptions { worst: 5, dataset: None, stats: None, protocols: None }
    }
}

/// Method colours (Tableau 10) in the frame browser.
pub(super) const PALETTE: [&str; 10] = [
    "#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f", "#edc948", "#b07aa1", "#ff9da7", "#9c755f",
    "#bab0ac",
];

impl Evaluation<'_> {
    /// Writes `out/report.html` (atomically) for `report`, the result of running this evaluation
    /// on `predictions` (in the same order), whose other outputs [`Report::write_to`] already
    /// wrote into `out` (`written`: the plots and Table 7 are inlined from there). Renders the
    /// worst frames of every method at their ground-truth and predicted poses on the GPU, batched
    /// per sequence, and maps their DCRE on the backend that scored ([`Report::dcre_backend`]);
    /// renders each sequence's model from above; with [`HtmlOptions::protocols`], writes their
    /// plots into `out` too. Returns the page's path.
    ///
    /// A sequence whose model cannot be loaded gets panels without renders (warned); a missing
    /// query colour image is left out (warned). Errors: `predictions` do not match the report's
    /// methods, a GPU failure, [`Error::Output`].
    pub fn write_html(
        &self,
        report: &Report,
        predictions: &[Predictions],
        written: &Written,
        out: &Path,
        options: &HtmlOptions,
    ) -> Result<PathBuf> {
        if predictions.len() != report.methods.len() {
            return Err(Error::invalid(
                "report.html",
                format!("{} prediction files for {} methods", predictions.len(), report.methods.len()),
            ));
        }
        let panels = self.worst_panels(report, predictions, options)?;
        let views = self.topdown_scenes(report, predictions);
        let views = if views.is_empty() {
            None
        } else {
            Some(super::topdown::views_html(Some(self.gpu()?), &views)?)
        };
        let protocols = match &options.protocols {
            Some(runs) => Some(section_html(runs, &write_protocol_plots(out, runs)?)?),
            None => None,
        };
        let extra = html! {
            @if let Some(v) = &views {
                h2 id="topdown" { "Seen from above" }
                (v)
            }
            @if let Some(p) = &protocols { (p) }
        };
        let html = page(self, report, written, options, &panels, &extra)?;
        let path = out.join("report.html");
        crate::atomic_write::write_atomic_bytes(&path, html.into_string().as_bytes())?;
        Ok(path)
    }
}

/// A Table 3 row's cells with `data-key`/`data-v` (the full-precision values of `summary.json`).
fn table3_cells(s: &Summary) -> Markup {
    let row = s.row();
    let keys: [(&str, Option<f64>); 8] = [
        ("e_a", Some(s.e_a)),
        ("median_translation_m", s.median_translation_m),
        ("e_f_005", Some(s.e_f_005)),
        ("e_f_015", Some(s.e_f_015)),
        ("na", Some(s.na)),
        ("outliers_a", Some(s.outliers_a)),
        ("outliers_f", Some(s.outliers_f)),
        ("obj", s.obj),
    ];
    let full = |v: Option<f64>| v.map_or("null".to_string(), |v| v.to_string());
    html! {
        @for (cell, (key, v)) in row.iter().zip(keys) {
            @if key == "median_translation_m" {
                td data-key=(key) data-v=(full(v)) data-v2=(full(s.median_rotation_deg)) { (cell) }
            } @else {
                td data-key=(key) data-v=(full(v)) { (cell) }
            }
        }
    }
}

/// The header cells of the Table 3 columns.
fn table3_heads() -> Markup {
    html! { @for c in TABLE3_COLUMNS { th { (c) } } }
}

/// An SVG file written by the plots, inlined (its XML prolog, if any, dropped). The library wrote
/// it (its texts escaped by the plot writer), so it goes into the page as it is.
pub(super) fn inline_svg(path: &Path) -> Result<PreEscaped<String>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let start = text.find("<svg").unwrap_or(0);
    Ok(PreEscaped(text[start..].to_string()))
}

pub(super) fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".to_string(), |v| format!("{v:.digits$}"))
}

pub(super) fn fmt_num(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "nan".into()
    }
}

const STYLE: &str = "body{font-family:DejaVu Sans,Verdana,Arial,sans-serif;margin:16px 24px;color:#222;background:#fff}\
h1{font-size:22px}h2{font-size:18px;margin-top:28px;border-bottom:1px solid #ccc}h3{font-size:15px}\
table{border-collapse:collapse;margin:8px 0;font-size:13px}td,th{border:1px solid #ccc;padding:3px 7px}\
td{text-align:right;font-variant-numeric:tabular-nums}td.l,th.l{text-align:left}th{background:#f0f0f0}\
.plot svg{max-width:100%;height:auto}.panel{border:1px solid #ccc;margin:10px 0;padding:8px;background:#fcfcfc}\
.imgs{display:flex;flex-wrap:wrap;gap:8px}figure{margin:0;font-size:11px;max-width:164px}figure img{display:block;border:1px solid #888}\
.browser circle{cursor:pointer}.browser svg,.browser{max-width:100%;height:auto}.meta{font-size:13px;color:#444}\
.legend span{display:inline-block;margin-right:14px;font-size:12px}.sw{display:inline-block;width:12px;height:12px;margin-right:4px;vertical-align:middle}\
#fp{min-height:40px}summary{cursor:pointer;margin:4px 0;font-size:14px}";

/// The page's script: the frame browser (click a point → the frame's panel) and, for tests, each
/// image's decoded size written into the DOM (`data-natural-width`) and `data-ready` on `<body>`.
///
/// It reads its data from the `application/json` block `#frames` ([`json_data_block`]) and builds
/// every element with `createElement` and `textContent`, never `innerHTML`: a method name or frame
/// id from the inputs is shown as text, whatever it holds. The page's CSP allows this one script by
/// its SHA-256 hash ([`csp`]), so no inline handler or injected script can run.
const SCRIPT: &str = r#"(function(){
var data=JSON.parse(document.getElementById('frames').textContent);
function el(tag,text,cls){var e=document.createElement(tag);if(text!==undefined&&text!==null){e.textContent=String(text);}if(cls){e.className=cls;}return e;}
function show(seq,frame){
 var box=document.getElementById('fp-'+seq);var d=Object.prototype.hasOwnProperty.call(data.seqs,seq)?data.seqs[seq]:null;
 if(!box||!d){return;}var fi=d.frames.indexOf(frame);if(fi<0){return;}
 while(box.firstChild){box.removeChild(box.firstChild);}
 box.appendChild(el('h4',frame));
 var t=el('table');var hr=el('tr');var heads=['method','Δt [m]','Δθ [°]','DCRE','Obj.'];
 for(var k=0;k<heads.length;k++){hr.appendChild(el('th',heads[k],k===0?'l':''));}
 t.appendChild(hr);
 for(var m=0;m<data.methods.length;m++){var v=d.values[m][fi];var tr=el('tr');tr.appendChild(el('td',data.methods[m],'l'));
  if(v){for(var j=0;j<3;j++){tr.appendChild(el('td',v[j]));}tr.appendChild(el('td',v[3]?'yes':'no'));}
  else{var c=el('td','no prediction');c.colSpan=4;tr.appendChild(c);}
  t.appendChild(tr);}
 box.appendChild(t);
 if(d.stats&&d.stats[fi]){box.appendChild(el('p',d.stats[fi],'meta'));}
 var panels=document.querySelectorAll('.panel');
 for(var i=0;i<panels.length;i++){if(panels[i].getAttribute('data-f')===frame){box.appendChild(panels[i].cloneNode(true));}}
}
var dots=document.querySelectorAll('svg.browser circle');
for(var i=0;i<dots.length;i++){dots[i].addEventListener('click',function(ev){var c=ev.currentTarget;show(c.closest('svg').getAttribute('data-seq'),c.getAttribute('data-f'));});}
function sizes(){var imgs=document.images;var ok=0;for(var i=0;i<imgs.length;i++){imgs[i].setAttribute('data-natural-width',imgs[i].naturalWidth);if(imgs[i].naturalWidth>0){ok++;}}
 document.body.setAttribute('data-images-decoded',ok);document.body.setAttribute('data-ready','1');}
if(document.readyState==='complete'){sizes();}else{window.addEventListener('load',sizes);}
for(var s in data.seqs){if(Object.prototype.hasOwnProperty.call(data.seqs,s)&&data.seqs[s].first){show(s,data.seqs[s].first);}}
})();"#;

/// The `<head>` every report page shares: the charset, the CSP ([`csp`]), the viewport, the title
/// and the style sheet.
pub(super) fn head() -> Markup {
    html! {
        head {
            meta charset="utf-8";
            meta http-equiv="Content-Security-Policy" content=(csp());
            meta name="viewport" content="width=device-width, initial-scale=1";
            title { "relocbench report" }
            style { (PreEscaped(STYLE)) }
        }
    }
}

/// The page's Content-Security-Policy: nothing is loaded (`default-src 'none'`), images only from
/// `data:` URIs, inline styles, and only the one script whose SHA-256 is [`SCRIPT`]'s (no
/// `'unsafe-inline'` for scripts, so inline event handlers never run).
pub(super) fn csp() -> String {
    format!(
        "default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'sha256-{}'",
        base64(&super::sha256::sha256(SCRIPT.as_bytes()))
    )
}

/// `value` as the text of a `<script type="application/json">` block: JSON whose `<`, `>`, `&`,
/// U+2028 and U+2029 are written as `\uXXXX` escapes, so no string in it can end the block
/// (`</script>`), open a comment (`<!--`) or break a line for a JavaScript parser. These characters
/// occur in JSON text only inside strings, where the escape means the same character.
pub(crate) fn json_data_block(value: &serde_json::Value) -> String {
    let json = value.to_string();
    let mut out = String::with_capacity(json.len() + 64);
    for c in json.chars() {
        match c {
            '<' => out.push_str("\\u003c"),
            '>' => out.push_str("\\u003e"),
            '&' => out.push_str("\\u0026"),
            '\u{2028}' => out.push_str("\\u2028"),
            '\u{2029}' => out.push_str("\\u2029"),
            c => out.push(c),
        }
    }
    out
}

/// The whole page. Every text and attribute value is escaped by the template; the raw parts are
/// the style sheet, the JSON data block ([`json_data_block`]), the page's script (whose hash the
/// CSP allows) and the SVG plots the library wrote.
fn page(
    eval: &Evaluation<'_>,
    report: &Report,
    written: &Written,
    options: &HtmlOptions,
    panels: &[Panel],
    extra: &Markup,
) -> Result<Markup> {
    let frames_of: BTreeMap<&str, Vec<&EvalFrame>> = eval.frames.iter().fold(BTreeMap::new(), |mut m, f| {
        m.entry(f.sequence.as_str()).or_insert_with(Vec::new).push(f);
        m
    });
    // Per method: per sequence, its summary over the sequence's frames.
    let per_seq: Vec<Vec<(&str, usize, Summary)>> = report
        .methods
        .iter()
        .map(|m| {
            frames_of
                .iter()
                .map(|(seq, frames)| {
                    let errors: Vec<FrameError> = m
                        .errors
                        .iter()
                        .filter(|e| e.frame.split_once('/').is_some_and(|(s, _)| s == *seq))
                        .cloned()
                        .collect();
                    let s = Summary::compute(
                        &m.summary.method,
                        frames.len(),
                        &errors,
                        report.with_objects,
                        Default::default(),
                    );
                    (*seq, frames.len(), s)
                })
                .collect()
        })
        .collect();
    // Plots.
    let mut plots = Vec::new();
    for p in written.plots.iter().filter(|p| p.extension().is_some_and(|e| e == "svg")) {
        let name = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let title = if name == "cumulative" {
            "Cumulative error distributions"
        } else {
            "Fig. 7: DCRE vs scene change"
        };
        plots.push((name, title, inline_svg(p)?));
    }
    // Worst frames.
    let stats: HashMap<&str, &StatsRow> =
        options.stats.unwrap_or_default().iter().map(|r| (r.frame.as_str(), r)).collect();
    let change_line = |id: &str| {
        stats.get(id).map(|r| {
            format!(
                "change: ζs {} · ζg {} mm · ζv {} · ρv {} · σ {} · η {} px",
                fmt_num(r.semantic_change, 3),
                fmt_num(r.geometric_change, 1),
                fmt_num(r.nssd, 3),
                fmt_num(r.nccoeff, 3),
                fmt_num(r.vol, 1),
                fmt_num(r.pose_novelty, 1)
            )
        })
    };
    // The frame browsers' data.
    let mut seqs = serde_json::Map::new();
    let lookup: Vec<HashMap<&str, &FrameError>> =
        report.methods.iter().map(|m| m.errors.iter().map(|e| (e.frame.as_str(), e)).collect()).collect();
    for (seq, frames) in &frames_of {
        let values: Vec<serde_json::Value> = lookup
            .iter()
            .map(|l| {
                frames
                    .iter()
                    .map(|f| match l.get(f.id.as_str()) {
                        Some(e) => serde_json::json!([
                            fmt_num(e.translation_m, 3),
                            fmt_num(e.rotation_deg, 2),
                            fmt_opt(e.dcre, 4),
                            e.object_relocalized
                        ]),
                        None => serde_json::Value::Null,
                    })
                    .collect()
            })
            .collect();
        // The first frame shown: the worst frame of the first method in this sequence, else the first.
        let first = panels
            .iter()
            .find(|p| p.error.frame.split_once('/').is_some_and(|(s, _)| s == *seq))
            .map_or(frames[0].id.clone(), |p| p.error.frame.clone());
        seqs.insert(
            seq.to_string(),
            serde_json::json!({
                "frames": frames.iter().map(|f| f.id.clone()).collect::<Vec<_>>(),
                "values": values,
                "stats": frames.iter().map(|f| change_line(&f.id)).collect::<Vec<_>>(),
                "first": first,
            }),
        );
    }
    let data = serde_json::json!({
        "methods": report.methods.iter().map(|m| m.summary.method.clone()).collect::<Vec<_>>(),
        "seqs": seqs,
    });
    Ok(html! {
        (DOCTYPE)
        html lang="en" {
            (head())
            body {
                h1 { "relocbench evaluation report" }
                p class="meta" {
                    (report.frames) " ground-truth frames in " (report.sequences.len()) " sequence(s) ("
                    (report.sequences.join(", ")) "); depth: " (report.depth_source) "; DCRE backend: "
                    (report.dcre_backend.to_string()) "; Obj.: "
                    (if report.with_objects { "computed" } else { "no object motions" }) "."
                }
                // Table 3.
                h2 id="table3" { "Table 3" }
                table id="table3-table" {
                    tr { th class="l" { "method" } (table3_heads()) }
                    @for m in &report.methods {
                        tr data-method=(m.summary.method) {
                            td class="l" { (m.summary.method) }
                            (table3_cells(&m.summary))
                        }
                    }
                }
                // Per-sequence breakdown.
                h2 id="sequences" { "Per sequence (open a method)" }
                @for (m, rows) in report.methods.iter().zip(&per_seq) {
                    details {
                        summary { b { (m.summary.method) } }
                        table class="per-seq" {
                            tr { th class="l" { "sequence" } th { "frames" } (table3_heads()) }
                            @for (seq, n, s) in rows {
                                tr { td class="l" { (seq) } td { (n) } (table3_cells(s)) }
                            }
                        }
                    }
                }
                @for (name, title, svg) in &plots {
                    h2 id=(name) { (title) }
                    div class="plot" { (svg) }
                }
                // Table 7.
                @if let Some(t) = &written.filters {
                    h2 id="table7" { "Table 7: E_f(0.15) per filter (" (t.total) " frames with statistics)" }
                    table id="table7-table" {
                        tr {
                            th { "#" }
                            th class="l" { "filter" }
                            th { "frames" }
                            @for name in &t.methods { th { (name) } }
                        }
                        @for r in &t.rows {
                            tr {
                                td { (r.filter.id) }
                                td class="l" { (r.filter.name) }
                                td { (r.kept) }
                                @for v in &r.e_f {
                                    td data-v=(v.map_or("null".to_string(), |v| v.to_string())) { (fmt_opt(*v, 3)) }
                                }
                            }
                        }
                    }
                }
                (extra)
                h2 id="worst" { "Worst frames (top " (options.worst) " by DCRE per method)" }
                @for (mi, m) in report.methods.iter().enumerate() {
                    h3 { (m.summary.method) }
                    @for p in panels.iter().filter(|p| p.method == mi) {
                        div class="panel" data-f=(p.error.frame) data-m=(mi) {
                            b { (m.summary.method) }
                            " — " (p.error.frame) ": Δt " (fmt_num(p.error.translation_m, 3)) " m, Δθ "
                            (fmt_num(p.error.rotation_deg, 2)) "°, DCRE " (fmt_opt(p.error.dcre, 4))
                            @if let Some(v) = p.map_mean { " (map mean " (format!("{v:.4}")) ")" }
                            @if p.error.object_relocalized { ", object re-localized" }
                            @if let Some(c) = change_line(&p.error.frame) {
                                div class="meta" { (c) }
                            }
                            div class="imgs" {
                                @for (caption, uri) in &p.images {
                                    figure {
                                        img src=(uri) alt=(caption);
                                        figcaption { (caption) }
                                    }
                                }
                            }
                        }
                    }
                }
                // Frame browsers and their data.
                h2 id="browser" { "Frame browser" }
                div class="legend" {
                    @for (mi, m) in report.methods.iter().enumerate() {
                        span {
                            i class="sw" style=(format!("background:{}", PALETTE[mi % PALETTE.len()])) {}
                            (m.summary.method)
                        }
                    }
                }
                @for (seq, frames) in &frames_of {
                    h3 { (seq) }
                    (browser_svg(seq, frames, report))
                    div class="fp" id=(format!("fp-{seq}")) {}
                }
                script type="application/json" id="frames" { (PreEscaped(json_data_block(&data))) }
                script { (PreEscaped(SCRIPT)) }
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csp_allows_exactly_the_page_script() {
        let c = csp();
        let script_src =
            c.split(';').map(str::trim).find(|d| d.starts_with("script-src")).expect("script-src");
        assert!(!script_src.contains("unsafe"), "{c}");
        let hash = base64(&super::super::sha256::sha256(SCRIPT.as_bytes()));
        assert!(c.ends_with(&format!("script-src 'sha256-{hash}'")), "{c}");
        // Negative control: another script text has another hash.
        let other = base64(&super::super::sha256::sha256(format!("{SCRIPT} ").as_bytes()));
        assert!(!c.contains(&other));
        // The script never parses strings as HTML.
        for sink in ["innerHTML", "outerHTML", "insertAdjacentHTML", "document.write", "eval("] {
            assert!(!SCRIPT.contains(sink), "the script uses {sink}");
        }
    }

    #[test]
    fn json_data_block_cannot_close_its_script() {
        let hostile = "\"></script><script>alert(1)</script><!-- & \u{2028}\u{2029}";
        let v = serde_json::json!({ "methods": [hostile], "k": { hostile: 1 } });
        let block = json_data_block(&v);
        for bad in ['<', '>', '&', '\u{2028}', '\u{2029}'] {
            assert!(!block.contains(bad), "{bad:?} in {block}");
        }
        // The escaped text is the same JSON value.
        assert_eq!(serde_json::from_str::<serde_json::Value>(&block).unwrap(), v);
        // Negative control: plain JSON text does hold the closing tag.
        assert!(v.to_string().contains("</script>"));
    }

    /// A hostile method name, scene name and frame id come out escaped from the page, the
    /// protocol section and page, and the views from above.
    #[test]
    fn hostile_names_are_escaped_in_every_generator() {
        use crate::camera::{Intrinsics, Pose};
        use crate::protocols::{score, Protocol, ProtocolFrame, ProtocolOptions, SceneFrames};
        use glam::{DMat4, DVec3};

        let method = "M\"><img src=x onerror=alert(1)>";
        let scene = "S\"><img src=x onerror=alert(2)>";
        let frame = format!("{scene}/F\"><svg onload=alert(3)>");
        let escaped = [
            "M&quot;&gt;&lt;img src=x onerror=alert(1)&gt;",
            "S&quot;&gt;&lt;img src=x onerror=alert(2)&gt;",
            "F&quot;&gt;&lt;svg onload=alert(3)&gt;",
        ];
        let check = |what: &str, out: &str| {
            assert!(
                !out.contains("<img src=x") && !out.contains("<svg onload"),
                "{what}: markup from a name"
            );
            for e in escaped {
                assert!(out.contains(e), "{what}: {e} missing");
            }
        };
        // Negative control: the same strings spliced raw would be markup.
        let raw = html! { (PreEscaped(method)) (PreEscaped(scene)) (PreEscaped(&frame)) }.into_string();
        assert!(raw.contains("<img src=x") && raw.contains("<svg onload"));
        assert!(!escaped.iter().any(|e| raw.contains(e)));

        // The evaluation page: Table 3, the per-sequence tables, a worst-frame panel, the browser.
        let k = Intrinsics::new(100.0, 100.0, 50.0, 40.0, 100, 80);
        let eval_frame = EvalFrame {
            id: frame.clone(),
            sequence: scene.to_string(),
            intrinsics: k,
            ground_truth: Pose::IDENTITY,
            depth: None,
            instances: None,
        };
        let eval = Evaluation::from_frames(
            vec![eval_frame],
            BTreeMap::new(),
            Box::new(|_| Err(Error::invalid("model", "none"))),
            Default::default(),
        )
        .unwrap();
        let error = FrameError {
            frame: frame.clone(),
            translation_m: 0.1,
            rotation_deg: 1.0,
            dcre: Some(0.2),
            object_relocalized: false,
        };
        let report = Report {
            sequences: vec![scene.to_string()],
            frames: 1,
            with_objects: false,
            depth_source: "rendered".into(),
            dcre_backend: crate::measures::DcreBackend::Fast,
            dataset_problems: Default::default(),
            methods: vec![super::super::report::MethodReport {
                summary: Summary::compute(method, 1, std::slice::from_ref(&error), false, Default::default()),
                errors: vec![error.clone()],
                problems: Default::default(),
            }],
        };
        let panels = [Panel { method: 0, error, images: Vec::new(), map_mean: None }];
        let written = Written { plots: Vec::new(), filters: None, stats_frames: 0 };
        let out = page(&eval, &report, &written, &HtmlOptions::default(), &panels, &html! {})
            .unwrap()
            .into_string();
        check("page", &out);
        assert!(out.contains(&format!("<script>{SCRIPT}</script>")), "the script as hashed");

        // The protocol section and the pose-only page (with its views from above).
        let frames = SceneFrames {
            scene: scene.to_string(),
            frames: vec![ProtocolFrame {
                name: frame.clone(),
                ground_truth: Pose::IDENTITY,
                estimate: Some(Pose::new(DMat4::from_translation(DVec3::new(0.1, 0.0, 0.0)))),
                confidence: None,
                intrinsics: None,
                depth: None,
                focal: None,
            }],
            unmatched_estimates: 0,
        };
        let options = ProtocolOptions::default();
        let scenes = vec![vec![frames]];
        let scores = vec![score(method, &scenes[0], &[Protocol::Ace], &options)];
        let runs =
            ProtocolRuns { protocols: &[Protocol::Ace], options: &options, scores: &scores, scenes: &scenes };
        let section = section_html(&runs, &[]).unwrap().into_string();
        assert!(
            !section.contains("<img src=x") && section.contains(escaped[0]) && section.contains(escaped[1])
        );
        let views = super::super::protocol_report::protocol_topdown(&runs, |_| (DVec3::Z, None));
        let dir = std::env::temp_dir().join(format!("relocbench-html-escape-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (path, _) =
            super::super::protocol_report::write_protocol_report(&dir, &runs, &views, None).unwrap();
        let protocol_page = std::fs::read_to_string(path).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        check("protocol page", &protocol_page);

        // The views from above alone.
        let topdown = super::super::topdown::views_html(None, &views).unwrap().into_string();
        check("views from above", &topdown);
    }
}
