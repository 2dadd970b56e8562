//! Helpers shared by the integration tests.

use std::path::PathBuf;

use safehri::motion::dataset::H36mFolder;

/// Why a data test is ignored: the reason every data test gives in
/// `#[cfg_attr(not(h36m), ignore = "...")]` (build.rs sets `cfg(h36m)` when
/// the folder is there), and what [`h36m`] says when called without it.
pub const NEEDS_H36M: &str = "needs Human3.6M (SAFEHRI_DATA or ../shared/data/h36m)";

/// The Human3.6M folder build.rs found ($SAFEHRI_DATA, else
/// ../shared/data/h36m beside the repository). Only tests that run under
/// `cfg(h36m)` call it; elsewhere (`--ignored` without the data) it panics
/// with [`NEEDS_H36M`].
pub fn h36m() -> H36mFolder {
    let path = option_env!("SAFEHRI_H36M_DIR").unwrap_or_else(|| {
        panic!("{NEEDS_H36M}: build.rs found none (after adding it at the default place, touch build.rs)")
    });
    H36mFolder::open(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e} ({NEEDS_H36M})"))
}

/// A committed test-data file under tests/data.
pub fn test_data(name: &str) -> serde_json::Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs a `safehri` command and asserts it
/// succeeded, showing its stderr when it did not.
pub fn succeed(cmd: &mut std::process::Command) -> std::process::Output {
    let out = cmd.output().expect("the safehri binary runs");
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Asserts a hand-written gradient `got` equals autodiff's `want` within
/// 1e-3 of `want`'s largest entry, which must not be zero; `what` names it.
pub fn assert_gradient_close(what: &str, got: &[f32], want: &[f32]) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    let scale = want.iter().fold(0.0f32, |a, v| a.max(v.abs()));
    assert!(scale > 0.0, "{what} has a zero gradient");
    let worst = got
        .iter()
        .zip(want)
        .fold(0.0f32, |a, (g, w)| a.max((g - w).abs()));
    assert!(
        worst <= 1e-3 * scale,
        "{what}: largest difference {worst} against a largest gradient {scale}"
    );
}

/// A JSON file written by a command.
pub fn read_json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// scenarios/demo.toml cut to `seconds` and seed 1, written into `dir` with
/// its robot paths made absolute (for `safehri run` from any folder).
pub fn short_demo(dir: &std::path::Path, seconds: f64) -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("scenarios/demo.toml"))
        .unwrap()
        .replace("../robots/", &format!("{}/robots/", root.display()))
        .lines()
        .map(|l| {
            if l.starts_with("seeds =") {
                "seeds = [1]".to_string()
            } else if l.starts_with("duration_s =") {
                format!("duration_s = {seconds:?}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let file = dir.join("short-demo.toml");
    std::fs::write(&file, text).unwrap();
    file
}

/// Synthetic episode metrics without contacts, for the report and suite
/// machinery: a clearance of 5 cm, a 10 s task, fixed latencies and one
/// encounter shifted by `time_shift_s`. Tests override what they vary.
pub fn quiet_episode(
    scenario: &str,
    condition: &str,
    seed: u64,
    time_shift_s: f64,
) -> safehri::scenario::EpisodeMetrics {
    use safehri::scenario::Latency;
    safehri::scenario::EpisodeMetrics {
        scenario: scenario.into(),
        condition: condition.into(),
        seed,
        collision: false,
        collision_events: 0,
        contact_time_s: 0.0,
        max_penetration_m: 0.0,
        min_clearance_m: 0.05,
        environment_contacts: 0,
        self_contacts: 0,
        ssm_violation_s: 0.5,
        robot_moving_s: 10.0,
        ssm_violation_fraction: 0.05,
        encounters: vec![safehri::scenario::scene::Encounter {
            time_shift_s,
            start_shift_s: 0.0,
        }],
        contacts: Vec::new(),
        warnings: Vec::new(),
        unsafe_contact: false,
        relative_exceedance: false,
        robot_moving_contact: false,
        contacts_by_class: Default::default(),
        worst_speed_ratio: 0.0,
        goals_reached: 4,
        goals_required: 4,
        goal_miss: None,
        task_time_s: 10.0,
        path_length_m: 3.0,
        mean_squared_jerk: 1.0,
        umd_rejections: 0,
        replans: 50,
        t_star_mean_s: 1.0,
        prediction_latency: Latency {
            mean_ms: 5.0,
            p99_ms: 9.0,
        },
        planning_latency: Latency {
            mean_ms: 8.0,
            p99_ms: 15.0,
        },
        replan_times: Default::default(),
        chomp_budget_hits: 0,
        duration_s: 15.0,
        shield: None,
        people: Vec::new(),
    }
}
