//! README's Layout section names every room (issue 13): each file and folder
//! of src/ (by its stem), each script, each folder of tests/ and each page
//! of docs/. A new room that the section does not name fails here, so a
//! newcomer reading the section finds everything there is.

use std::collections::BTreeSet;
use std::path::Path;

/// The text of README's `## Layout` section.
fn layout(readme: &str) -> Option<&str> {
    let start = readme.find("\n## Layout")?;
    let rest = &readme[start + 1..];
    let end = rest[3..].find("\n## ").map_or(rest.len(), |e| e + 3);
    Some(&rest[..end])
}

/// The names a section mentions: runs of letters, digits, `_` and `-`, plus
/// the same runs cut at `.` (`make-big-dem.py` names `make-big-dem`).
fn names(text: &str) -> BTreeSet<&str> {
    text.split(|c: char| !(c.is_alphanumeric() || c == '_' || c == '-'))
        .filter(|w| !w.is_empty())
        .collect()
}

/// The stems a folder holds that the layout must name: files (without their
/// extension) and sub-folders, recursively for `src`; `mod.rs` is its folder's.
fn rooms(dir: &Path, recurse: bool, out: &mut Vec<(String, String)>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        let stem = name.split('.').next().unwrap_or_default().to_string();
        if name.starts_with('.') || stem == "mod" {
            continue;
        }
        out.push((path.display().to_string(), stem));
        if recurse && path.is_dir() {
            rooms(&path, true, out);
        }
    }
}

fn missing(root: &Path, section: &str) -> Vec<String> {
    let said = names(section);
    let mut all = Vec::new();
    rooms(&root.join("src"), true, &mut all);
    rooms(&root.join("scripts"), false, &mut all);
    rooms(&root.join("docs"), false, &mut all);
    // tests/: its folders and the tests about the layout itself; the test
    // files are too many to list, one per feature.
    if let Ok(entries) = std::fs::read_dir(root.join("tests")) {
        for e in entries.flatten() {
            if e.path().is_dir() {
                let stem = e.file_name().to_string_lossy().into_owned();
                all.push((e.path().display().to_string(), stem));
            }
        }
    }
    all.push(("tests/layers.rs".into(), "layers".into()));
    all.push(("tests/layout.rs".into(), "layout".into()));
    let mut miss: Vec<String> = all
        .into_iter()
        .filter(|(_, stem)| !said.contains(stem.as_str()))
        .map(|(path, _)| path)
        .collect();
    miss.sort();
    miss
}

#[test]
fn readme_layout_names_every_room() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md");
    let section = layout(&readme).expect("README.md has a `## Layout` section");
    let miss = missing(root, section);
    assert!(
        miss.is_empty(),
        "README's Layout section does not name these rooms (add a line for each):\n{}",
        miss.join("\n")
    );
}

#[test]
fn a_room_left_out_of_the_layout_is_caught() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md");
    let section = layout(&readme).expect("layout");
    // The same section with one room's name taken out.
    let cut = section.replace("zone_geom", "zone-geometry");
    let miss = missing(root, &cut);
    assert_eq!(miss.len(), 1, "{miss:?}");
    assert!(miss[0].ends_with("zone_geom.rs"), "{miss:?}");
    // And the section is found between its heading and the next one.
    let text = "# x\n\n## Layout\nsrc/ lib.rs\n\n## Data\nmore\n";
    assert_eq!(layout(text), Some("## Layout\nsrc/ lib.rs\n"));
}
