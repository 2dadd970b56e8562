//! The architecture's layering rule (DESIGN.md): every module imports only
//! the layers below it. Reads the sources and fails on any `crate::LAYER`
//! path (outside comments) that points upward.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Each layer and the layers it may use.
fn allowed() -> BTreeMap<&'static str, &'static [&'static str]> {
    BTreeMap::from([
        ("io", &[][..]),
        // The exact-answer memo under the prediction and plan memos.
        ("memo", &[][..]),
        ("motion", &["io"][..]),
        ("robot", &["io"][..]),
        ("predict", &["motion", "io", "memo"][..]),
        ("sim", &["robot", "motion", "io"][..]),
        ("plan", &["predict", "robot", "motion", "io", "memo"][..]),
        (
            "record",
            &["sim", "plan", "predict", "robot", "motion", "io"][..],
        ),
        // Beside the planner, not above it: the command, the arm's proxies
        // and the capsule geometry they share live in robot/.
        ("shield", &["sim", "robot", "motion", "io"][..]),
        (
            "scenario",
            &[
                "shield", "record", "sim", "plan", "predict", "robot", "motion", "io",
            ][..],
        ),
        (
            "experiment",
            &[
                "scenario", "shield", "record", "sim", "plan", "predict", "robot", "motion", "io",
            ][..],
        ),
    ])
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The upward imports of the source tree, as `file:line: from -> to`.
fn upward_imports(src: &Path) -> Vec<String> {
    let allowed = allowed();
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut bad = Vec::new();
    for file in files {
        let rel = file.strip_prefix(src).unwrap();
        let first = rel.iter().next().unwrap().to_string_lossy();
        let layer = first.trim_end_matches(".rs");
        let Some(may_use) = allowed.get(layer) else {
            continue; // the CLI and the crate root sit on top
        };
        let text = std::fs::read_to_string(&file).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for (at, _) in code.match_indices("crate::") {
                let target: String = code[at + 7..]
                    .chars()
                    .take_while(|c| c.is_ascii_lowercase() || *c == '_')
                    .collect();
                let target = target.as_str();
                if target != layer && allowed.contains_key(target) && !may_use.contains(&target) {
                    bad.push(format!("{}:{}: {layer} -> {target}", rel.display(), i + 1));
                }
            }
        }
    }
    bad
}

#[test]
fn no_module_imports_a_layer_above_it() {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src");
    let bad = upward_imports(&src);
    assert!(bad.is_empty(), "upward imports:\n{}", bad.join("\n"));
}

#[test]
fn the_layer_check_sees_an_upward_import() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("plan")).unwrap();
    std::fs::write(
        dir.path().join("plan/x.rs"),
        "// crate::scenario in a comment is fine\nuse crate::sim::World;\nuse crate::robot::RobotModel;\n",
    )
    .unwrap();
    assert_eq!(upward_imports(dir.path()), vec!["plan/x.rs:2: plan -> sim"]);
}
