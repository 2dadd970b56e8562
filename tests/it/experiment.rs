//! The suite machinery (sharding, resuming, merging), reports and regression
//! checks, driven by a stand-in episode runner whose metrics are a fixed
//! function of the episode, so the machinery is tested apart from physics.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use safehri::experiment::check::{Baseline, Tolerances, junit_xml};
use safehri::experiment::report::Report;
use safehri::experiment::suite::{
    Episode, EpisodeRunner, Shard, SuiteSpec, collect_episodes, merge, run_episodes, shard,
};
use safehri::scenario::EpisodeMetrics;
use safehri::scenario::scene::Encounter;

/// Metrics that depend only on the episode; counts its calls; fails on
/// request to simulate an interruption.
struct StandIn {
    calls: AtomicUsize,
    fail_after: Option<usize>,
}

impl EpisodeRunner for StandIn {
    fn run(&self, e: &Episode) -> Result<EpisodeMetrics, String> {
        let n = self.calls.fetch_add(1, Ordering::SeqCst);
        if self.fail_after.is_some_and(|k| n >= k) {
            return Err("interrupted".into());
        }
        let risky = match e.condition.as_str() {
            "none" => 3,
            "reactive" => 5,
            _ => 9,
        };
        let collision = (e.seed % 10) < 10 / risky;
        // Every seed a different encounter, except seeds 100 and 101,
        // copies of one.
        let time_shift_s = 0.01 * e.seed.min(100) as f64;
        Ok(EpisodeMetrics {
            collision,
            collision_events: collision as usize,
            contact_time_s: if collision { 0.2 } else { 0.0 },
            max_penetration_m: if collision { 0.01 } else { 0.0 },
            min_clearance_m: if collision {
                -0.01
            } else {
                0.05 + 0.01 * (e.seed % 7) as f64
            },
            unsafe_contact: collision && e.seed.is_multiple_of(2),
            robot_moving_contact: collision,
            task_time_s: 10.0 + e.lambda.unwrap_or(0.0) + risky as f64 * 0.1,
            ..super::common::quiet_episode(&e.scenario.name, &e.label, e.seed, time_shift_s)
        })
    }
}

fn stand_in(fail_after: Option<usize>) -> StandIn {
    StandIn {
        calls: AtomicUsize::new(0),
        fail_after,
    }
}

fn suite_files(dir: &Path) -> std::path::PathBuf {
    let scenario =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/demo.toml"))
            .unwrap()
            .replace(
                "../robots/",
                concat!(env!("CARGO_MANIFEST_DIR"), "/robots/"),
            );
    std::fs::write(dir.join("a.toml"), &scenario).unwrap();
    std::fs::write(
        dir.join("b.toml"),
        scenario.replace("name = \"demo\"", "name = \"demo-b\""),
    )
    .unwrap();
    let suite = dir.join("suite.toml");
    std::fs::write(
        &suite,
        "name = \"t\"\nscenarios = [\"a.toml\", \"b.toml\"]\nconditions = [\"none\", \"reactive\", \"bnn-oms\"]\n\
         seeds = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]\nlambda_sweep = [0.5, 2.0]\n",
    )
    .unwrap();
    suite
}

fn load(suite: &Path) -> Vec<Episode> {
    let (spec, scenarios) = SuiteSpec::load(suite).unwrap();
    spec.episodes(&scenarios)
}

#[test]
fn a_resumed_suite_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let episodes = load(&suite_files(dir.path()));
    assert_eq!(episodes.len(), 2 * (3 + 2) * 10);
    let whole = dir.path().join("whole");
    let s = run_episodes(&episodes, &stand_in(None), &whole, 2, false).unwrap();
    assert_eq!((s.ran, s.already_done), (100, 0));

    let resumed = dir.path().join("resumed");
    let first = run_episodes(&episodes, &stand_in(Some(37)), &resumed, 2, false);
    let failed = first.unwrap_err().to_string();
    assert!(
        failed.contains("63 episode(s) failed") && failed.contains("interrupted"),
        "{failed}"
    );
    let again = stand_in(None);
    let s = run_episodes(&episodes, &again, &resumed, 2, false).unwrap();
    assert_eq!((s.ran, s.already_done), (63, 37));
    assert_eq!(
        again.calls.load(Ordering::SeqCst),
        63,
        "finished episodes must not run again"
    );
    assert_eq!(
        collect_episodes(&whole).unwrap(),
        collect_episodes(&resumed).unwrap()
    );
}

#[test]
fn shards_merge_to_the_unsharded_result() {
    let dir = tempfile::tempdir().unwrap();
    let episodes = load(&suite_files(dir.path()));
    let whole = dir.path().join("whole");
    run_episodes(&episodes, &stand_in(None), &whole, 2, false).unwrap();
    let mut parts = Vec::new();
    let mut placed = std::collections::HashMap::new();
    for i in 0..3 {
        let part = dir.path().join(format!("shard{i}"));
        let mine = shard(episodes.clone(), Shard { index: i, count: 3 });
        // An encounter's conditions all run in one shard (they share work).
        for e in &mine {
            let at = *placed.entry((e.scenario.name.clone(), e.seed)).or_insert(i);
            assert_eq!(
                at, i,
                "{} seed {} split across shards",
                e.scenario.name, e.seed
            );
        }
        run_episodes(&mine, &stand_in(None), &part, 1, false).unwrap();
        parts.push(part);
    }
    let merged = dir.path().join("merged");
    assert_eq!(merge(&parts, &merged).unwrap(), 100);
    assert_eq!(
        collect_episodes(&merged).unwrap(),
        collect_episodes(&whole).unwrap()
    );
    // Merging again is idempotent; a conflicting copy is refused.
    assert_eq!(merge(&parts, &merged).unwrap(), 0);
    let victim = std::fs::read_dir(parts[0].join("episodes/demo/none"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let text = std::fs::read_to_string(&victim)
        .unwrap()
        .replace("\"goals_reached\": 4", "\"goals_reached\": 3");
    std::fs::write(&victim, text).unwrap();
    let err = merge(&parts, &merged).unwrap_err().to_string();
    assert!(err.contains("differs"), "{err}");
    assert!(
        "3/3".parse::<Shard>().is_err()
            && "1/0".parse::<Shard>().is_err()
            && "x".parse::<Shard>().is_err()
    );
}

#[test]
fn reports_aggregate_with_intervals_and_paired_tests() {
    let dir = tempfile::tempdir().unwrap();
    let episodes = load(&suite_files(dir.path()));
    let out = dir.path().join("out");
    run_episodes(&episodes, &stand_in(None), &out, 2, false).unwrap();
    let report = Report::from_episodes(&collect_episodes(&out).unwrap());
    assert_eq!(report.episodes, 100);
    let labels: Vec<&str> = report
        .conditions
        .0
        .iter()
        .map(|(k, _)| k.as_str())
        .collect();
    assert_eq!(
        labels,
        [
            "none",
            "reactive",
            "bnn-oms",
            "bnn-oms@lambda=0.5",
            "bnn-oms@lambda=2"
        ]
    );
    let none = report.conditions.get("none").unwrap();
    // Seeds 0..9 with collisions where seed % 10 < 3: 3 per scenario, 6 of 20.
    assert_eq!((none.episodes, none.collisions), (20, 6));
    assert!((none.collision_rate - 0.3).abs() < 1e-12);
    assert!(none.collision_rate_ci95.lower < 0.3 && none.collision_rate_ci95.upper > 0.3);
    assert!(none.vs_none.is_none());
    let oms = report.conditions.get("bnn-oms").unwrap();
    assert_eq!(oms.collisions, 2);
    let m = oms.vs_none.unwrap();
    assert_eq!((m.only_first, m.only_second), (4, 0));
    assert!((m.p_value - 0.125).abs() < 1e-12, "{m:?}");
    // JSON carries the documented keys.
    let v: serde_json::Value = serde_json::to_value(&report).unwrap();
    for key in [
        "episodes",
        "collision_rate",
        "collisions",
        "min_clearance_m",
        "task_time_s",
    ] {
        assert!(v["conditions"]["none"].get(key).is_some(), "missing {key}");
    }
    let back: Report = serde_json::from_value(v).unwrap();
    assert_eq!(back, report);
    let md = report.markdown();
    assert!(md.contains("| bnn-oms | 20 (20) | "), "{md}");
    assert_eq!(report.csv().lines().count(), 1 + 5 * 3);
}

#[test]
#[cfg_attr(
    not(plot_font),
    ignore = "needs a TrueType font for the plots (fonts-dejavu-core, or SAFEHRI_FONT)"
)]
fn reports_draw_their_plots() {
    let dir = tempfile::tempdir().unwrap();
    let episodes = load(&suite_files(dir.path()));
    let out = dir.path().join("out");
    run_episodes(&episodes, &stand_in(None), &out, 2, false).unwrap();
    let report = Report::from_episodes(&collect_episodes(&out).unwrap());
    let files = safehri::experiment::plots::write_plots(&report, &dir.path().join("plots"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(files.len(), 6, "{files:?}");
    for f in files {
        assert!(
            std::fs::metadata(&f).unwrap().len() > 1000,
            "{} is too small",
            f.display()
        );
    }
}

#[test]
fn check_fails_on_a_planted_regression() {
    let dir = tempfile::tempdir().unwrap();
    let episodes = load(&suite_files(dir.path()));
    let out = dir.path().join("out");
    run_episodes(&episodes, &stand_in(None), &out, 2, false).unwrap();
    let mut all = collect_episodes(&out).unwrap();
    let report = Report::from_episodes(&all);
    let baseline = Baseline::from_report(&report, Tolerances::default());
    assert!(baseline.check(&report).iter().all(|i| i.passed));
    // Plant a regression: one more bnn-oms collision and a deeper minimum clearance.
    let victim = all
        .iter_mut()
        .find(|e| e.condition == "bnn-oms" && !e.collision)
        .unwrap();
    victim.collision = true;
    victim.min_clearance_m = -0.05;
    // And a table contact where the baseline has none.
    let base_env = baseline.conditions["bnn-oms"].environment_contacts;
    victim.environment_contacts += 1;
    let items = baseline.check(&Report::from_episodes(&all));
    let failed: Vec<String> = items
        .iter()
        .filter(|i| !i.passed)
        .map(|i| format!("{}.{}", i.condition, i.metric))
        .collect();
    assert_eq!(base_env, Some(0));
    assert_eq!(
        failed,
        [
            "bnn-oms.collision_rate",
            "bnn-oms.min_clearance_m",
            "bnn-oms.environment_contacts"
        ]
    );
    let xml = junit_xml("demo", &items).unwrap();
    assert!(
        xml.contains("<failure") && xml.contains("bnn-oms.collision_rate"),
        "{xml}"
    );
    assert_eq!(xml.matches("<testcase").count(), items.len());
    // A missing condition fails too.
    let fewer: Vec<EpisodeMetrics> = all
        .into_iter()
        .filter(|e| e.condition != "reactive")
        .collect();
    assert!(
        baseline
            .check(&Report::from_episodes(&fewer))
            .iter()
            .any(|i| i.condition == "reactive" && !i.passed)
    );
}

#[test]
fn check_fails_when_a_shield_premise_is_broken_more_often() {
    let dir = tempfile::tempdir().unwrap();
    let episodes = load(&suite_files(dir.path()));
    let out = dir.path().join("out");
    run_episodes(&episodes, &stand_in(None), &out, 2, false).unwrap();
    let mut all = collect_episodes(&out).unwrap();
    // Give bnn-oms's episodes the stats of a shield that never broke a premise.
    for e in all.iter_mut().filter(|e| e.condition == "bnn-oms") {
        e.shield = Some(safehri::shield::ShieldStats::default());
    }
    let baseline = Baseline::from_report(&Report::from_episodes(&all), Tolerances::default());
    let premises = baseline.conditions["bnn-oms"].shield_premises.unwrap();
    assert_eq!(premises.settle_excess_ticks, 0);
    assert!(baseline.conditions["none"].shield_premises.is_none());
    let victim = all.iter_mut().find(|e| e.condition == "bnn-oms").unwrap();
    let stats = victim.shield.as_mut().unwrap();
    stats.settle_excess_ticks = 3;
    stats.premise_breaches = 1;
    let failed: Vec<String> = baseline
        .check(&Report::from_episodes(&all))
        .iter()
        .filter(|i| !i.passed)
        .map(|i| format!("{}.{}", i.condition, i.metric))
        .collect();
    assert_eq!(
        failed,
        ["bnn-oms.premise_breaches", "bnn-oms.settle_excess_ticks"]
    );
}

#[test]
fn copies_of_an_encounter_count_once() {
    let dir = tempfile::tempdir().unwrap();
    let episodes = load(&suite_files(dir.path()));
    let out = dir.path().join("out");
    run_episodes(&episodes, &stand_in(None), &out, 2, false).unwrap();
    let all = collect_episodes(&out).unwrap();
    let report = Report::from_episodes(&all);
    let none = report.conditions.get("none").unwrap();
    assert_eq!(none.distinct_episodes, none.episodes, "every seed differs");
    // Two more seeds that repeat one encounter: two episodes, one distinct.
    let mut more = all.clone();
    let template = all.iter().find(|e| e.condition == "none").unwrap().clone();
    for seed in [100, 101] {
        let mut e = template.clone();
        e.seed = seed;
        e.encounters = vec![Encounter {
            time_shift_s: 1.0,
            start_shift_s: 0.0,
        }];
        e.collision = seed == 100;
        more.push(e);
    }
    let report = Report::from_episodes(&more);
    let none2 = report.conditions.get("none").unwrap();
    assert_eq!(none2.episodes, none.episodes + 2);
    assert_eq!(none2.distinct_episodes, none.distinct_episodes + 1);
    // The rate rests on the distinct episodes: the first copy (a collision) counts.
    let expected = (none.collisions + 1) as f64 / none2.distinct_episodes as f64;
    assert!((none2.collision_rate - expected).abs() < 1e-12);
}

#[test]
fn the_report_says_why_unfinished_tasks_were_not_done() {
    use safehri::scenario::goal_watch::{GoalMiss, MissReason};
    let miss = |reason, closest| GoalMiss {
        goal: 1,
        heading_s: 4.0,
        closest_rad: closest,
        command_closest_rad: closest,
        tolerance_rad: 0.05,
        held_share: 0.0,
        mean_speed_fraction: 0.3,
        fallback_share: 0.0,
        budget_share: 0.0,
        reason,
    };
    let mut eps: Vec<_> = (0..4)
        .map(|k| super::common::quiet_episode("s", "reactive", k, k as f64))
        .collect();
    eps[0].goal_miss = Some(miss(MissReason::Slowed, 0.4));
    eps[1].goal_miss = Some(miss(MissReason::Slowed, 0.2));
    eps[2].goal_miss = Some(miss(MissReason::Time, 0.1));
    let report = Report::from_episodes(&eps);
    let g = report
        .conditions
        .get("reactive")
        .unwrap()
        .goal_misses
        .as_ref()
        .unwrap();
    assert_eq!(g.unfinished, 3);
    assert_eq!(g.by_reason["slowed"], 2);
    assert_eq!(g.by_reason["time"], 1);
    assert_eq!(g.median_closest_rad, 0.2);
    let md = report.markdown();
    assert!(
        md.contains("| reactive | 3 of 4 | 0 | 0 | 0 | 2 | 0 | 0 | 1 | 0.200 |"),
        "{md}"
    );
    // Every task done: no table.
    let done: Vec<_> = eps
        .iter()
        .cloned()
        .map(|mut e| {
            e.goal_miss = None;
            e
        })
        .collect();
    assert!(
        !Report::from_episodes(&done)
            .markdown()
            .contains("Why the task was not done")
    );
}

/// A suite file `name` in `dir` over the shipped demo scenario, with the
/// suite-level `tables` (TOML) after its scenario list.
fn demo_suite(dir: &Path, name: &str, tables: &str) -> std::path::PathBuf {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/demo.toml");
    let suite = dir.join(name);
    let text = format!(
        "name = \"s\"\nscenarios = [\"{}\"]\n{tables}",
        demo.display()
    );
    std::fs::write(&suite, text).unwrap();
    suite
}

#[test]
fn a_suites_robot_table_replaces_every_scenarios_arm() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (_, scenarios) = SuiteSpec::load(&root.join("scenarios/panda-mesh.toml")).unwrap();
    let demo = safehri::scenario::ScenarioSpec::load(&root.join("scenarios/demo.toml")).unwrap();
    let spec = &scenarios[0];
    assert_eq!(spec.name, "demo");
    assert_eq!(
        spec.robot.urdf,
        root.join("scenarios/../robots/panda_mesh/urdf/panda.urdf")
    );
    assert_eq!(spec.robot.tool_offset, [0.0, 0.0, 0.1034]);
    assert_eq!(spec.robot.base, demo.robot.base);
    // Everything else is the scenario's own.
    assert_eq!(spec.task, demo.task);
    assert_eq!(spec.humans, demo.humans);
    // A bad key the suite sets names the suite and the table.
    let dir = tempfile::tempdir().unwrap();
    let suite = demo_suite(
        dir.path(),
        "bad.toml",
        "[robot]\nurdf = \"x.urdf\"\ntool_offset = [0.0, 0.0, 1e9]\n",
    );
    let e = SuiteSpec::load(&suite).unwrap_err().to_string();
    assert!(
        e.contains("bad.toml") && e.contains("robot (robot.tool_offset"),
        "{e}"
    );
}

#[test]
fn a_suites_predictor_table_sets_the_models_of_every_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let suite = demo_suite(
        dir.path(),
        "s.toml",
        "[predictor]\nmodel = \"m/fmp\"\nseq2seq_model = \"m/s2s\"\ninflation = \"conformal\"\nalpha = 0.1\nlambda = 0.75\n",
    );
    let (_, scenarios) = SuiteSpec::load(&suite).unwrap();
    let p = &scenarios[0].predictor;
    assert_eq!(p.model.as_deref(), Some(dir.path().join("m/fmp").as_path()));
    assert_eq!(
        p.seq2seq_model.as_deref(),
        Some(dir.path().join("m/s2s").as_path())
    );
    assert_eq!(p.alpha, 0.1);
    assert_eq!(p.lambda, 0.75);
    for bad in ["alpha = 1.5", "lambda = -1.0"] {
        let suite = demo_suite(dir.path(), "s.toml", &format!("[predictor]\n{bad}\n"));
        let e = SuiteSpec::load(&suite).unwrap_err().to_string();
        assert!(
            e.contains("s.toml") && e.contains("predictor ("),
            "{bad}: {e}"
        );
    }
}
