//! The layers point one way (docs/architecture.md): a module of the library
//! may name only modules of a lower rank. This reads every `src/**/*.rs`,
//! strips comments, string literals and `#[cfg(test)] mod … { … }` blocks,
//! collects the `crate::<top>` references (in `use` lines, `use crate::{…}`
//! groups and paths, and `super::` chains that climb to the crate root), and
//! fails naming the file, the line and the edge of each import that runs up.
//!
//! A test, not a workspace of crates: one crate keeps one compile and one
//! link (a split would build and link each crate and its test binaries again
//! on two-core CI), keeps every public path (`terracover::plan::Plan`), and
//! can hold a finer rule than crate boundaries (siblings of one rank stay
//! apart; the binary's `cli/` is outside it).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Each top-level module of the library with its rank, lowest first, and why
/// it sits there. A module may import only modules of a strictly lower rank.
const RANKS: &[(&str, u32, &str)] = &[
    (
        "atomic",
        0,
        "writing files safely: used by every layer that writes",
    ),
    ("progress", 0, "progress reporting: used by the long stages"),
    (
        "geo",
        1,
        "CRS, polygons, areas and zones: plain coordinates, no terrain",
    ),
    ("surface", 2, "the B-spline surface of a plain height grid"),
    (
        "dem",
        3,
        "reading elevation rasters (the fit of scattered points is a surface)",
    ),
    (
        "assets",
        4,
        "the bundled DEM and area, read by the DEM and area readers",
    ),
    (
        "plan",
        5,
        "the planner: terrain (DEM → surface), lines, photos, path, via points",
    ),
    (
        "analysis",
        6,
        "checking a plan: coverage, overlap, clearance; the plan file with its coverage",
    ),
    (
        "mission",
        7,
        "the autopilot's mission from a checked plan (uses the clearance check)",
    ),
    ("plot", 8, "2D pictures of an analysis"),
    ("scene", 8, "a plan and its analysis as CPU draw lists"),
    ("colmap", 8, "the planned cameras as a COLMAP model"),
    (
        "brief",
        8,
        "the field briefing page of a plan, its analysis and mission",
    ),
    ("flightlog", 8, "a flown log against its plan and mission"),
    ("render", 9, "the wgpu renderer of a scene"),
    ("ui", 10, "the egui panels, drawn by the renderer"),
    (
        "photos",
        10,
        "synthetic photos rendered through the planned cameras",
    ),
    (
        "headless",
        11,
        "the PNG path: the renderer and the panels offscreen",
    ),
    ("app", 12, "the viewer: every layer below it"),
];

/// Back-edges tolerated while a move is under way: (importer, imported),
/// allowed until the move lands. An entry that no longer occurs fails the
/// test, so the list cannot go stale. None now (issue 13 removed the last,
/// `analysis -> scene`, by moving the coverage drape into `scene::drape`).
const KNOWN_BACK_EDGES: &[(&str, &str)] = &[];

/// One import that runs up (or sideways).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct Violation {
    file: String,
    line: usize,
    from: String,
    to: String,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}:{}: {} -> {}",
            self.file, self.line, self.from, self.to
        )
    }
}

fn rank(module: &str) -> Option<u32> {
    RANKS.iter().find(|r| r.0 == module).map(|r| r.1)
}

/// `text` with comments and the contents of string and char literals
/// blanked (newlines kept, so line numbers stay).
fn strip_comments(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let blank = |out: &mut Vec<u8>, c: u8| out.push(if c == b'\n' { b'\n' } else { b' ' });
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == b'/' && next == Some(b'/') {
            while i < b.len() && b[i] != b'\n' {
                out.push(b' ');
                i += 1;
            }
        } else if c == b'/' && next == Some(b'*') {
            // Block comments nest in Rust.
            let mut depth = 0;
            while i < b.len() {
                if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
                    depth += 1;
                    out.extend_from_slice(b"  ");
                    i += 2;
                } else if b[i] == b'*' && b.get(i + 1) == Some(&b'/') {
                    depth -= 1;
                    out.extend_from_slice(b"  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, b[i]);
                    i += 1;
                }
            }
        } else if c == b'r'
            && matches!(next, Some(b'"') | Some(b'#'))
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
        {
            // A raw string r"…" or r#"…"#.
            let mut j = i + 1;
            while j < b.len() && b[j] == b'#' {
                j += 1;
            }
            if b.get(j) != Some(&b'"') {
                out.push(c);
                i += 1;
                continue;
            }
            let hashes = j - i - 1;
            out.extend(std::iter::repeat_n(b' ', j + 1 - i));
            i = j + 1;
            while i < b.len() {
                if b[i] == b'"'
                    && b[i + 1..]
                        .iter()
                        .take(hashes)
                        .filter(|&&h| h == b'#')
                        .count()
                        == hashes
                {
                    out.extend(std::iter::repeat_n(b' ', 1 + hashes));
                    i += 1 + hashes;
                    break;
                }
                blank(&mut out, b[i]);
                i += 1;
            }
        } else if c == b'"' {
            out.push(b' ');
            i += 1;
            while i < b.len() && b[i] != b'"' {
                if b[i] == b'\\' && i + 1 < b.len() {
                    blank(&mut out, b[i]);
                    i += 1;
                }
                blank(&mut out, b[i]);
                i += 1;
            }
            out.push(b' ');
            i += 1;
        } else if c == b'\'' {
            // A char literal ('x', '\n', '"'), or else a lifetime ('a).
            let len = if next == Some(b'\\') {
                b[i + 2..].iter().position(|&q| q == b'\'').map(|p| p + 3)
            } else if b.get(i + 2) == Some(&b'\'') {
                Some(3)
            } else {
                // A multi-byte char: up to 4 bytes, then the quote.
                (2..=5)
                    .find(|&k| {
                        b.get(i + k) == Some(&b'\'')
                            && std::str::from_utf8(&b[i + 1..i + k])
                                .is_ok_and(|s| s.chars().count() == 1)
                    })
                    .map(|k| k + 1)
            };
            match len {
                Some(n) => {
                    out.extend(std::iter::repeat_n(b' ', n));
                    i += n;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    String::from_utf8(out).expect("only ASCII was replaced")
}

/// `text` (already stripped) without its `#[cfg(test)] mod name { … }`
/// blocks, newlines kept.
fn strip_test_modules(text: &str) -> String {
    let mut out = text.as_bytes().to_vec();
    let mut from = 0;
    while let Some(p) = text[from..].find("#[cfg(test)]") {
        let at = from + p;
        let rest = text[at + "#[cfg(test)]".len()..].trim_start();
        from = at + 1;
        let Some(after_mod) = rest.strip_prefix("mod ") else {
            continue;
        };
        let name_len = after_mod
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(after_mod.len());
        if !after_mod[name_len..].trim_start().starts_with('{') {
            continue;
        }
        let open = text.len() - after_mod[name_len..].trim_start().len();
        let mut depth = 0usize;
        let mut end = text.len();
        for (k, ch) in text[open..].char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = open + k + 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        for c in &mut out[at..end] {
            if *c != b'\n' {
                *c = b' ';
            }
        }
        from = end;
    }
    String::from_utf8(out).expect("only ASCII was replaced")
}

fn ident_at(s: &str) -> &str {
    let n = s
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..n]
}

/// The crate-root modules `code` (stripped) names, with their byte offsets:
/// `crate::a`, `crate::{a, b::c}`, and `super::…::a` climbing `depth` levels
/// (the file's depth below the crate root) to it.
fn references(code: &str, depth: usize) -> Vec<(usize, String)> {
    let mut refs = Vec::new();
    let b = code.as_bytes();
    let starts_word = |i: usize| {
        i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b':')
    };
    let mut i = 0;
    while i < code.len() {
        let rest = &code[i..];
        let root = if rest.starts_with("crate::") && starts_word(i) {
            Some("crate::".len())
        } else if rest.starts_with("super::") && starts_word(i) && depth > 0 {
            let mut k = 0;
            let mut n = 0;
            while code[i + k..].starts_with("super::") {
                k += "super::".len();
                n += 1;
            }
            (n >= depth).then_some(k)
        } else {
            None
        };
        let Some(skip) = root else {
            i += rest.chars().next().map_or(1, char::len_utf8);
            continue;
        };
        let after = code[i + skip..].trim_start();
        let at = code.len() - after.len();
        if let Some(group) = after.strip_prefix('{') {
            // The names at the group's own level, before any `::` or `{`.
            let mut level = 0usize;
            let mut expect_name = true;
            let base = code.len() - group.len();
            for (k, ch) in group.char_indices() {
                match ch {
                    '{' => level += 1,
                    '}' if level == 0 => break,
                    '}' => level -= 1,
                    ',' if level == 0 => expect_name = true,
                    c if level == 0 && expect_name && (c.is_alphabetic() || c == '_') => {
                        let name = ident_at(&group[k..]);
                        if name != "self" {
                            refs.push((base + k, name.to_string()));
                        }
                        expect_name = false;
                    }
                    _ => {}
                }
            }
        } else {
            let name = ident_at(after);
            if !name.is_empty() {
                refs.push((at, name.to_string()));
            }
        }
        i += skip;
    }
    refs
}

/// The violations of one file: `path` relative to `src/`, `text` its source.
/// Files of the binary (`main.rs`, `cli/`) and the crate root are not checked.
fn check_file(path: &str, text: &str, allowed: &[(&str, &str)]) -> Result<Vec<Violation>, String> {
    let parts: Vec<&str> = path.split('/').collect();
    let top = parts[0].trim_end_matches(".rs");
    if matches!(top, "lib" | "main" | "cli") {
        return Ok(Vec::new());
    }
    let own = rank(top).ok_or_else(|| format!("src/{path}: module {top} has no rank in RANKS"))?;
    // Module depth below the crate root: plan/mod.rs is 1, plan/lines.rs 2.
    let last = parts[parts.len() - 1];
    let depth = parts.len() - usize::from(last == "mod.rs");
    let code = strip_test_modules(&strip_comments(text));
    let mut found = Vec::new();
    for (at, to) in references(&code, depth) {
        if to == top {
            continue;
        }
        let line = code[..at].matches('\n').count() + 1;
        let theirs = rank(&to).ok_or_else(|| {
            format!("src/{path}:{line}: crate::{to} is not a module with a rank in RANKS")
        })?;
        if theirs >= own && !allowed.contains(&(top, to.as_str())) {
            found.push(Violation {
                file: format!("src/{path}"),
                line,
                from: top.to_string(),
                to,
            });
        }
    }
    Ok(found)
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("src/ is readable") {
        let p = e.expect("a directory entry").path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Every edge between top-level modules of the library (allowed or not).
fn edges(src: &Path) -> BTreeMap<(String, String), BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut edges: BTreeMap<(String, String), BTreeSet<String>> = BTreeMap::new();
    for f in files {
        let rel = f
            .strip_prefix(src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let top = rel
            .split('/')
            .next()
            .unwrap()
            .trim_end_matches(".rs")
            .to_string();
        if matches!(top.as_str(), "lib" | "main" | "cli") {
            continue;
        }
        let parts = rel.split('/').count();
        let depth = parts - usize::from(rel.ends_with("mod.rs"));
        let text = std::fs::read_to_string(&f).unwrap();
        let code = strip_test_modules(&strip_comments(&text));
        for (_, to) in references(&code, depth) {
            if to != top {
                edges
                    .entry((top.clone(), to))
                    .or_default()
                    .insert(rel.clone());
            }
        }
    }
    edges
}

#[test]
fn no_module_imports_a_higher_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(
        files.len() > 50,
        "only {} files under {}",
        files.len(),
        src.display()
    );
    let mut violations = Vec::new();
    let mut errors = Vec::new();
    for f in &files {
        let rel = f
            .strip_prefix(&src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let text = std::fs::read_to_string(f).unwrap();
        match check_file(&rel, &text, KNOWN_BACK_EDGES) {
            Ok(v) => violations.extend(v),
            Err(e) => errors.push(e),
        }
    }
    violations.sort();
    let listed: Vec<String> = violations.iter().map(|v| v.to_string()).collect();
    assert!(errors.is_empty(), "{}", errors.join("\n"));
    assert!(
        violations.is_empty(),
        "imports that run up the layers (docs/architecture.md):\n{}",
        listed.join("\n")
    );
    // Each known back-edge must still occur, or its entry goes.
    let all = edges(&src);
    for &(from, to) in KNOWN_BACK_EDGES {
        assert!(
            all.contains_key(&(from.to_string(), to.to_string())),
            "{from} -> {to} no longer occurs: remove it from KNOWN_BACK_EDGES"
        );
    }
}

#[test]
fn every_module_has_a_rank() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let code = strip_comments(&lib);
    let declared: Vec<&str> = code
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|m| m.trim_end_matches(';').trim())
        .collect();
    assert!(declared.len() > 10, "{declared:?}");
    for m in &declared {
        assert!(rank(m).is_some(), "{m} (src/lib.rs) has no rank in RANKS");
    }
    for (m, _, why) in RANKS {
        assert!(
            declared.contains(m),
            "RANKS names {m}, which lib.rs does not declare"
        );
        assert!(!why.is_empty());
    }
}

#[test]
fn the_checker_catches_an_upward_import() {
    // geo (rank 1) naming plan (rank 5), in a use line and in a path.
    let src = "use crate::geo::Polygon;\nuse crate::plan::Plan;\nfn f() { crate::analysis::analyze(); }\n";
    let v = check_file("geo/polygon.rs", src, &[]).unwrap();
    let got: Vec<String> = v.iter().map(|v| v.to_string()).collect();
    assert_eq!(
        got,
        [
            "src/geo/polygon.rs:2: geo -> plan",
            "src/geo/polygon.rs:3: geo -> analysis"
        ]
    );
    // In a group, and through super:: from a nested file.
    let v = check_file(
        "dem/fit.rs",
        "use crate::{geo, plan::Terrain};\nuse super::super::mission;\n",
        &[],
    )
    .unwrap();
    let got: Vec<String> = v.iter().map(|v| v.to_string()).collect();
    assert_eq!(
        got,
        [
            "src/dem/fit.rs:1: dem -> plan",
            "src/dem/fit.rs:2: dem -> mission"
        ]
    );
    // Siblings of one rank stay apart.
    let v = check_file("plot/map.rs", "use crate::scene::Scene;\n", &[]).unwrap();
    assert_eq!(v.len(), 1);
    // A module missing from the table is an error, not a pass.
    assert!(check_file("newthing.rs", "", &[]).is_err());
    assert!(check_file("geo/x.rs", "use crate::nowhere::X;\n", &[]).is_err());
}

#[test]
fn comments_strings_and_test_modules_are_not_imports() {
    let src = r##"
//! See [`crate::app`] for the viewer.
/* crate::app /* nested crate::ui */ still a comment crate::render */
use crate::surface::Surface; // crate::plan in a comment
const S: &str = "crate::plan::run";
const R: &str = r#"crate::mission "quoted""#;
const C: char = '"';
fn f<'a>(x: &'a str) -> &'a str { x }
#[cfg(test)]
mod tests {
    use crate::plan::Plan;
    fn g() { let _ = "}"; }
}
use crate::plan::Terrain;
"##;
    let v = check_file("dem/mod.rs", src, &[]).unwrap();
    let got: Vec<String> = v.iter().map(|v| v.to_string()).collect();
    // Only the import after the test module counts, on its own line.
    assert_eq!(got, ["src/dem/mod.rs:14: dem -> plan"]);
    // The known list lets one edge through, no other.
    let v = check_file(
        "analysis/raster.rs",
        "use crate::scene::X;\nuse crate::ui::Y;\n",
        &[("analysis", "scene")],
    )
    .unwrap();
    assert_eq!(v.len(), 1);
    assert_eq!(v[0].to, "ui");
}
