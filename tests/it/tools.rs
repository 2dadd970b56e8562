//! The repository's Python tools, run with a bare `python3`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn write_episode(out: &Path, name: &str, goals: u32, planning_ms: f64) {
    let dir = out.join("episodes/scene/none");
    std::fs::create_dir_all(&dir).unwrap();
    let body = serde_json::json!({
        "scenario": "scene",
        "goals_reached": goals,
        "planning_latency": {"mean_ms": planning_ms, "p99_ms": 2.0 * planning_ms},
        "replan_times": {"planning_ms": [planning_ms]},
        "shield": {"check_ms": planning_ms, "interventions": 1},
    });
    std::fs::write(dir.join(name), body.to_string()).unwrap();
}

fn episode_diff(a: &Path, b: &Path) -> (bool, String) {
    let out = Command::new("python3")
        .arg(root().join("tools/episode_diff.py"))
        .arg(a)
        .arg(b)
        .output()
        .expect("python3 runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

#[test]
fn episode_diff_ignores_the_timings_and_names_what_changed() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for (out, ms) in [(&a, 3.0), (&b, 7.5)] {
        write_episode(out, "seed-1.json", 2, ms);
        write_episode(out, "seed-2.json", 4, ms);
    }
    let (same, text) = episode_diff(&a, &b);
    assert!(same, "{text}");
    assert!(text.contains("2 episodes compared, 0 differ"), "{text}");

    write_episode(&b, "seed-2.json", 3, 7.5);
    let (same, text) = episode_diff(&a, &b);
    assert!(!same, "{text}");
    assert!(text.contains("seed-2.json: goals_reached"), "{text}");

    write_episode(&b, "seed-2.json", 4, 7.5);
    write_episode(&a, "seed-3.json", 4, 3.0);
    let (same, text) = episode_diff(&a, &b);
    assert!(!same, "{text}");
    assert!(text.contains("only in"), "{text}");
}
