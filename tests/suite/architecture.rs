//! The module layers of docs/architecture.md hold: every `crate::` path in the library's code
//! (`use` lines and paths in expressions; comments, string literals and `#[cfg(test)]` code left
//! out) names a module of a lower layer than the file's own module.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Module name → layer, read from the "Layers" table of docs/architecture.md.
fn layers() -> BTreeMap<String, u32> {
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/architecture.md"))
        .expect("docs/architecture.md");
    let section = doc.split("## Layers").nth(1).expect("a Layers section");
    let mut out = BTreeMap::new();
    for line in section.lines().filter(|l| l.starts_with('|')) {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        if let (Some(Ok(layer)), Some(module)) = (cells.first().map(|c| c.parse::<u32>()), cells.get(1)) {
            out.insert(module.trim_matches('`').to_string(), layer);
        }
    }
    assert!(out.len() >= 10, "the layer table has the crate's modules: {out:?}");
    out
}

/// `src` with comments and string/char literals blanked out (lengths kept, so positions stay).
fn strip_comments_and_literals(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                out.push(b' ');
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            let mut depth = 0;
            while i < b.len() {
                if b[i..].starts_with(b"/*") {
                    depth += 1;
                    out.extend_from_slice(b"  ");
                    i += 2;
                } else if b[i..].starts_with(b"*/") {
                    depth -= 1;
                    out.extend_from_slice(b"  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(if b[i] == b'\n' { b'\n' } else { b' ' });
                    i += 1;
                }
            }
        } else if b[i] == b'r'
            && (b.get(i + 1) == Some(&b'"') || b.get(i + 1) == Some(&b'#'))
            && !ident_before(b, i)
        {
            // Raw string r"…" / r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&b'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&b'"') {
                out.push(b[i]);
                i += 1;
                continue;
            }
            let mut end = j + 1;
            loop {
                if end >= b.len() {
                    break;
                }
                if b[end] == b'"'
                    && b[end + 1..].iter().take(hashes).filter(|&&c| c == b'#').count() == hashes
                {
                    end += 1 + hashes;
                    break;
                }
                end += 1;
            }
            out.extend(b[i..end.min(b.len())].iter().map(|&c| if c == b'\n' { b'\n' } else { b' ' }));
            i = end;
        } else if b[i] == b'"' {
            out.push(b' ');
            i += 1;
            while i < b.len() && b[i] != b'"' {
                if b[i] == b'\\' {
                    out.push(b' ');
                    i += 1;
                }
                if i < b.len() {
                    out.push(if b[i] == b'\n' { b'\n' } else { b' ' });
                    i += 1;
                }
            }
            out.push(b' ');
            i += 1;
        } else if b[i] == b'\'' {
            // A char literal ('x', '\n', '\u{..}') or a lifetime ('a).
            let close = if b.get(i + 1) == Some(&b'\\') {
                b[i + 2..].iter().position(|&c| c == b'\'').map(|p| i + 2 + p)
            } else {
                // One UTF-8 character, then a quote.
                let len = src[i + 1..].chars().next().map_or(1, char::len_utf8);
                (b.get(i + 1 + len) == Some(&b'\'')).then_some(i + 1 + len)
            };
            match close {
                Some(c) => {
                    out.extend(std::iter::repeat_n(b' ', c + 1 - i));
                    i = c + 1;
                }
                None => {
                    out.push(b'\'');
                    i += 1;
                }
            }
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).expect("only ASCII was replaced")
}

fn ident_before(b: &[u8], i: usize) -> bool {
    i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')
}

/// The end (exclusive) of the item that starts at `from`: through its matching `}` when a `{`
/// comes before any `;`, else through the `;`.
fn item_end(code: &[u8], from: usize) -> usize {
    let mut i = from;
    while i < code.len() && code[i] != b'{' && code[i] != b';' {
        i += 1;
    }
    if i >= code.len() || code[i] == b';' {
        return (i + 1).min(code.len());
    }
    let mut depth = 0;
    while i < code.len() {
        match code[i] {
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return i + 1;
                }
            }
            _ => {}
        }
        i += 1;
    }
    code.len()
}

/// Whether a `#[cfg(…)]` predicate holds only under test (`test`, `all(test, …)`).
fn test_only(pred: &str) -> bool {
    let p: String = pred.chars().filter(|c| !c.is_whitespace()).collect();
    p == "test" || (p.starts_with("all(") && p[4..p.len() - 1].split(',').any(|x| x == "test"))
}

/// The code with `#[cfg(test)]` items removed, and the names of `#[cfg(test)] mod name;` files.
fn strip_test_code(code: &str) -> (String, Vec<String>) {
    let mut bytes = code.as_bytes().to_vec();
    let mut test_mods = Vec::new();
    let mut search = 0;
    while let Some(p) = code[search..].find("#[cfg(").map(|p| p + search) {
        let pred_start = p + "#[cfg(".len();
        let Some(close) = code[pred_start..].find(")]").map(|c| c + pred_start) else { break };
        search = close + 2;
        if !test_only(&code[pred_start..close]) {
            continue;
        }
        let end = item_end(code.as_bytes(), close + 2);
        let item = code[close + 2..end].trim();
        // `#[cfg(test)] mod name;` (possibly after more attributes): a test-only file.
        let tail = item.rsplit(']').next().unwrap_or(item).trim();
        if let Some(name) = tail.strip_prefix("mod ").and_then(|r| r.strip_suffix(';')) {
            test_mods.push(name.trim().to_string());
        }
        for b in &mut bytes[p..end] {
            if *b != b'\n' {
                *b = b' ';
            }
        }
        search = end;
    }
    (String::from_utf8(bytes).unwrap(), test_mods)
}

/// The first segment of every `crate::` path in `code` (groups `crate::{a, b::c}` give `a`, `b`).
fn crate_paths(code: &str) -> Vec<(usize, String)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(p) = code[from..].find("crate::").map(|p| p + from) {
        from = p + "crate::".len();
        if p > 0 && (ident_before(b, p) || b[p - 1] == b'$') {
            continue;
        }
        let line = code[..p].matches('\n').count() + 1;
        let rest = code[from..].trim_start();
        if let Some(group) = rest.strip_prefix('{') {
            // Top-level names of the group.
            let mut depth = 0;
            let mut seg = String::new();
            let mut at_start = true;
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        at_start = true;
                        continue;
                    }
                    _ => {}
                }
                if depth == 0 && at_start {
                    if c.is_alphanumeric() || c == '_' {
                        seg.push(c);
                    } else if !seg.is_empty() {
                        out.push((line, std::mem::take(&mut seg)));
                        at_start = false;
                    }
                }
            }
            if !seg.is_empty() {
                out.push((line, seg));
            }
        } else {
            let seg: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            if !seg.is_empty() {
                out.push((line, seg));
            }
        }
    }
    out
}

/// Every violation in one file's source: `(line, module used)`.
fn violations(module: &str, src: &str, layers: &BTreeMap<String, u32>) -> Vec<(usize, String)> {
    let code = strip_comments_and_literals(src);
    let (code, _) = strip_test_code(&code);
    let own = layers[module];
    crate_paths(&code)
        .into_iter()
        .filter(|(_, used)| used != module)
        .filter(|(_, used)| layers.get(used).is_none_or(|&l| l >= own))
        .collect()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn every_crate_path_goes_down_the_layers() {
    let layers = layers();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    // Files that are test-only as a whole (`#[cfg(test)] mod tests;`).
    let mut test_files = Vec::new();
    for f in &files {
        let code = strip_comments_and_literals(&std::fs::read_to_string(f).unwrap());
        let dir = if f.file_name().is_some_and(|n| n == "mod.rs" || n == "lib.rs") {
            f.parent().unwrap().to_path_buf()
        } else {
            f.with_extension("")
        };
        for m in strip_test_code(&code).1 {
            test_files.push(dir.join(format!("{m}.rs")));
            test_files.push(dir.join(&m).join("mod.rs"));
        }
    }
    let mut bad = Vec::new();
    let mut checked = 0;
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let first = rel.components().next().unwrap().as_os_str().to_str().unwrap();
        let module = first.trim_end_matches(".rs");
        if matches!(module, "lib" | "main" | "cli") || test_files.iter().any(|t| t == f) {
            continue;
        }
        assert!(
            layers.contains_key(module),
            "src/{} is in module `{module}`, which docs/architecture.md's layer table lacks",
            rel.display()
        );
        checked += 1;
        for (line, used) in violations(module, &std::fs::read_to_string(f).unwrap(), &layers) {
            let l = layers.get(&used).map_or("no layer".to_string(), |l| format!("layer {l}"));
            bad.push(format!(
                "src/{}:{line}: `{module}` (layer {}) uses `crate::{used}` ({l})",
                rel.display(),
                layers[module]
            ));
        }
    }
    assert!(checked > 50, "only {checked} files checked");
    assert!(
        bad.is_empty(),
        "{} path(s) against docs/architecture.md's layers:\n{}",
        bad.len(),
        bad.join("\n")
    );
}

#[test]
fn the_checker_sees_what_it_must_and_only_that() {
    let layers: BTreeMap<String, u32> =
        [("error", 1), ("image", 5), ("dataset", 10), ("eval", 13)].map(|(m, l)| (m.to_string(), l)).into();
    // Negative control: an upward `use`, a grouped upward import and an upward path in an
    // expression are each found, with their lines.
    let src = "use crate::error::Result;\nuse crate::{image::Image, eval::Report};\nfn f() { crate::eval::run(); }\n";
    assert_eq!(violations("dataset", src, &layers), vec![(2, "eval".to_string()), (3, "eval".to_string())]);
    // Comments, strings, `$crate`, `pub(crate)` and test-only code are not paths of the code.
    let src = "// crate::eval::x\n/* crate::eval::y */\n/// [`crate::eval`]\nconst S: &str = \"crate::eval\";\n\
               pub(crate) fn g<'a>(c: char) -> bool { c == '{' }\nmacro_rules! m { () => { $crate::eval::z() } }\n\
               #[cfg(test)]\nmod tests { use crate::eval::Report; }\n#[cfg(all(test, feature = \"synth\"))]\nfn h() { crate::eval::q(); }\n";
    assert_eq!(violations("dataset", src, &layers), vec![]);
    // Non-test cfg items count.
    let src = "#[cfg(feature = \"plot\")]\nuse crate::eval::HtmlOptions;\n";
    assert_eq!(violations("dataset", src, &layers), vec![(2, "eval".to_string())]);
    // A module missing from the table is a violation too.
    assert_eq!(violations("dataset", "use crate::nowhere::X;", &layers), vec![(1, "nowhere".to_string())]);
}
