//! The episode runner end to end, on the demo scenario (synthetic person,
//! no data needed), shortened.

use std::path::PathBuf;

use std::sync::Arc;

use safehri::scenario::encounter::SharedEncounter;
use safehri::scenario::runner::{EpisodeOptions, RunContext, run_episode};
use safehri::scenario::{Condition, Episode, EpisodeMetrics, RunError, ScenarioSpec};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The demo, cut to `seconds` (the person walks up by 2.2 s and reaches in
/// from 3 s to 6 s).
fn demo(seconds: f64) -> ScenarioSpec {
    let mut spec = ScenarioSpec::load(&root().join("scenarios/demo.toml")).unwrap();
    spec.timing.duration_s = seconds;
    // The shipped models live at the repository root, whatever the test's cwd.
    spec.predictor.model = Some(root().join("models/fmp-default"));
    spec.predictor.seq2seq_model = Some(root().join("models/seq2seq-default"));
    spec
}

fn episode(
    spec: &ScenarioSpec,
    c: Condition,
    seed: u64,
    options: &EpisodeOptions,
) -> EpisodeMetrics {
    let e = Episode::new(Arc::new(spec.clone()), c, seed);
    run_episode(&e, &RunContext::new(None), options).unwrap_or_else(|e| panic!("{c}: {e}"))
}

/// Everything but the wall-clock latencies.
fn deterministic_part(m: &EpisodeMetrics) -> serde_json::Value {
    let mut v = serde_json::to_value(m).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("prediction_latency");
    o.remove("planning_latency");
    o.remove("replan_times");
    if let Some(shield) = o.get_mut("shield").and_then(|s| s.as_object_mut()) {
        shield.remove("check_ms");
    }
    v
}

#[test]
fn the_same_episode_twice_gives_identical_metrics() {
    let spec = demo(5.0);
    let a = episode(&spec, Condition::BnnOms, 3, &EpisodeOptions::default());
    let b = episode(&spec, Condition::BnnOms, 3, &EpisodeOptions::default());
    assert_eq!(deterministic_part(&a), deterministic_part(&b));
    assert!(a.replans > 0 && a.t_star_mean_s > 0.0, "{a:?}");
    // Another seed draws other sensor noise and dropout masks.
    let c = episode(&spec, Condition::BnnOms, 4, &EpisodeOptions::default());
    assert_ne!(deterministic_part(&a), deterministic_part(&c));
}

#[test]
fn an_encounters_conditions_sharing_their_work_give_the_episodes_they_give_alone() {
    use safehri::scenario::EpisodeRunner;
    use safehri::scenario::runner::ScenarioRunner;
    let spec = Arc::new(demo(4.0));
    let conditions = ["bnn-mean", "bnn-oms", "bnn-oms+shield", "constant-velocity"];
    let episodes: Vec<Episode> = conditions
        .iter()
        .map(|c| Episode {
            scenario: spec.clone(),
            condition: c.to_string(),
            label: c.to_string(),
            lambda: None,
            seed: 2,
        })
        .collect();
    let runner = ScenarioRunner {
        context: RunContext::new(None),
    };
    let refs: Vec<&Episode> = episodes.iter().collect();
    let mut shared = Vec::new();
    runner.run_encounter(&refs, &mut |e, m| {
        shared.push((e.label.clone(), m.unwrap()))
    });
    assert_eq!(shared.len(), conditions.len());
    for (e, (label, m)) in episodes.iter().zip(&shared) {
        assert_eq!(&e.label, label);
        let alone = runner.run(e).unwrap();
        assert_eq!(deterministic_part(&alone), deterministic_part(m), "{label}");
        // The prediction latency is the model's, measured when it computed.
        if e.condition.starts_with("bnn") {
            assert!(
                m.prediction_latency.mean_ms > 0.0,
                "{label}: {:?}",
                m.prediction_latency
            );
        }
    }
    // The shared forecasts are the ones the conditions would each compute:
    // they differ only where their rules differ.
    assert_ne!(
        deterministic_part(&shared[0].1),
        deterministic_part(&shared[1].1)
    );
    // bnn-oms asks the model every question bnn-mean asked, and no other.
    let share = Arc::new(SharedEncounter::new(&spec, 2));
    let options = EpisodeOptions {
        shared: Some(share.clone()),
        ..EpisodeOptions::default()
    };
    let ctx = RunContext::new(None);
    run_episode(&episodes[0], &ctx, &options).unwrap();
    let (_, asked) = share.predictions().counts();
    run_episode(&episodes[1], &ctx, &options).unwrap();
    assert!(asked > 0);
    assert_eq!(share.predictions().counts(), (asked, asked));
}

#[test]
fn blind_episodes_sharing_their_plans_give_the_episodes_they_give_alone() {
    let spec = Arc::new(demo(4.0));
    let shared = RunContext::new(None);
    let mut asked = 0;
    for c in [Condition::None, Condition::Reactive] {
        for seed in [1, 2] {
            let e = Episode::new(spec.clone(), c, seed);
            let with_others = run_episode(&e, &shared, &EpisodeOptions::default()).unwrap();
            let alone =
                run_episode(&e, &RunContext::new(None), &EpisodeOptions::default()).unwrap();
            assert_eq!(
                deterministic_part(&with_others),
                deterministic_part(&alone),
                "{c} seed {seed}"
            );
            asked += with_others.replans as u64;
        }
    }
    let (hits, misses) = shared.plans().counts();
    assert_eq!(
        hits + misses,
        asked,
        "every blind replan asks the memo once"
    );
    // `none` ignores the person, so its second seed asks only what the first
    // asked.
    assert!(hits * 4 >= asked, "{hits} hits of {asked}");
    // A condition that plans against forecasts asks the memo nothing.
    let e = Episode::new(spec.clone(), Condition::ConstantVelocity, 1);
    run_episode(&e, &shared, &EpisodeOptions::default()).unwrap();
    assert_eq!(shared.plans().counts(), (hits, misses));
}

#[test]
fn ignoring_the_person_collides_and_planning_around_the_true_future_does_not() {
    let spec = demo(8.0);
    let none = episode(&spec, Condition::None, 1, &EpisodeOptions::default());
    assert!(none.collision, "none should hit the reaching arm: {none:?}");
    assert!(none.min_clearance_m < 0.0);
    let oracle = episode(&spec, Condition::Oracle, 1, &EpisodeOptions::default());
    assert!(!oracle.collision, "oracle touched the person: {oracle:?}");
    assert!(oracle.min_clearance_m > 0.0);
    assert!(
        oracle.goals_reached >= 1,
        "oracle made no progress: {oracle:?}"
    );
    assert_eq!(none.environment_contacts, 0, "the arm touched the table");
    assert_eq!(oracle.environment_contacts, 0, "the arm touched the table");
}

/// Every replan's times are kept (the suites' pooled percentiles rest on
/// them), and CHOMP's budget hits are counted: a budget of one iteration
/// hits it in every replan where CHOMP runs its step without converging.
#[test]
fn replan_times_and_chomp_budget_hits_are_counted() {
    let mut spec = demo(3.0);
    let full = episode(
        &spec,
        Condition::ZeroVelocity,
        1,
        &EpisodeOptions::default(),
    );
    assert_eq!(full.replan_times.planning_ms.len(), full.replans);
    assert_eq!(full.replan_times.closed_loop_ms.len(), full.replans);
    assert!(full.replan_times.planning_ms.iter().all(|&t| t > 0.0));
    spec.planner.iterations = 1;
    let one = episode(
        &spec,
        Condition::ZeroVelocity,
        1,
        &EpisodeOptions::default(),
    );
    assert!(
        one.chomp_budget_hits > full.chomp_budget_hits,
        "1 iteration: {} hits, 40: {}",
        one.chomp_budget_hits,
        full.chomp_budget_hits
    );
    assert!(one.chomp_budget_hits <= one.replans);
}

/// An episode that ends before its task is done says which goal it was
/// heading for and why; a finished one says nothing.
#[test]
fn an_unfinished_task_says_why_its_goal_was_not_reached() {
    use safehri::scenario::goal_watch::MissReason;
    let mut spec = demo(3.0);
    let short = episode(&spec, Condition::None, 1, &EpisodeOptions::default());
    let miss = short
        .goal_miss
        .as_ref()
        .expect("3 s do not finish the task");
    assert_eq!(miss.reason, MissReason::Time, "{miss:?}");
    assert!(miss.closest_rad > miss.tolerance_rad && miss.closest_rad.is_finite());
    assert!(miss.heading_s > 0.0 && miss.heading_s <= 3.0 + 1e-9);
    assert_eq!((miss.held_share, miss.mean_speed_fraction), (0.0, 1.0));
    // A planner held to one CHOMP iteration runs its budget every replan.
    spec.planner.iterations = 1;
    let starved = episode(&spec, Condition::None, 1, &EpisodeOptions::default());
    let miss = starved.goal_miss.as_ref().unwrap();
    assert!(miss.budget_share >= 0.5, "{miss:?}");
    assert_eq!(miss.reason, MissReason::PlannerBudget, "{miss:?}");
    // The whole clip finishes the task: no miss.
    let full = episode(&demo(20.0), Condition::None, 1, &EpisodeOptions::default());
    assert_eq!(full.goals_reached, full.goals_required);
    assert!(full.goal_miss.is_none(), "{:?}", full.goal_miss);
}

#[test]
fn the_recording_shows_what_each_replan_decided() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("oms.rrd");
    let spec = demo(4.0);
    let options = EpisodeOptions {
        record: Some(file.clone()),
        record_every: 25,
        shared: None,
    };
    let m = episode(&spec, Condition::BnnOms, 1, &options);
    let v = super::record::read_back(&file);
    let e = |p: &str| super::record::entity(&v, p);
    // One entry per replan for the per-replan series.
    assert_eq!(e("/plan/umd_accepted").rows, m.replans);
    assert_eq!(e("/plan/t_star_s").rows, m.replans);
    assert_eq!(e("/world/prediction/samples").rows, m.replans);
    assert_eq!(e("/world/plan/tool_path").rows, m.replans);
    assert!(e("/plan/chomp_cost").rows > 0);
    // Accepted replans draw the selected sample's λσ volumes.
    assert_eq!(
        e("/world/prediction/selected").rows,
        m.replans,
        "selected-sample volumes missing"
    );
    assert!(e("/world/human0").rows > 0 && e("/metrics/clearance").rows > 0);
    // The decisions read back are the ones the metrics counted: a 1 or a 0
    // per replan, a warning per rejection, and T* averaging to its mean.
    let accepted = &e("/plan/umd_accepted").scalars;
    assert!(
        accepted.iter().all(|&a| a == 0.0 || a == 1.0),
        "{accepted:?}"
    );
    let rejected = accepted.iter().filter(|&&a| a == 0.0).count();
    assert_eq!(rejected, m.umd_rejections);
    let warnings = v.entity("/plan/events").map_or(0, |ev| {
        ev.texts
            .iter()
            .filter(|t| t.starts_with("UMD rejected"))
            .count()
    });
    assert_eq!(warnings, m.umd_rejections);
    let t_star = &e("/plan/t_star_s").scalars;
    assert_eq!(t_star.len(), m.replans);
    let mean = t_star.iter().sum::<f64>() / m.replans as f64;
    assert!((mean - m.t_star_mean_s).abs() < 1e-12, "{mean} vs {m:?}");
    // Every replan tick is on the replan grid (5 Hz of 500 Hz physics).
    let ticks = &e("/plan/umd_accepted").ticks;
    assert!(ticks.iter().all(|t| t % 100 == 0), "{ticks:?}");
}

/// The error of an episode that must not start.
fn setup_error(spec: &ScenarioSpec, c: Condition) -> RunError {
    let e = Episode::new(Arc::new(spec.clone()), c, 1);
    run_episode(&e, &RunContext::new(None), &EpisodeOptions::default()).unwrap_err()
}

#[test]
fn a_goal_out_of_reach_is_refused_with_its_place() {
    let mut spec = demo(1.0);
    spec.task.goals[1].position = Some([3.0, 0.0, 1.0]);
    let err = setup_error(&spec, Condition::None);
    assert!(matches!(err, RunError::Task { .. }), "{err:?}");
    let err = err.to_string();
    assert!(
        err.contains(&spec.name) && err.contains("task.goals[1]") && err.contains("out of reach"),
        "{err}"
    );
}

#[test]
fn errors_name_their_source_and_the_scenario() {
    let mut spec = demo(1.0);
    spec.robot.urdf = root().join("robots/no-such-arm.urdf");
    let err = setup_error(&spec, Condition::None);
    assert!(matches!(err, RunError::Robot { .. }), "{err:?}");
    assert!(err.to_string().contains("no-such-arm.urdf"), "{err}");

    let mut spec = demo(1.0);
    spec.predictor.model = Some(root().join("models/no-such-model"));
    let err = setup_error(&spec, Condition::BnnMean);
    assert!(matches!(err, RunError::Model { .. }), "{err:?}");

    let mut spec = demo(1.0);
    spec.humans[0].start_s = 1e6;
    let err = setup_error(&spec, Condition::None);
    assert!(matches!(err, RunError::Human { .. }), "{err:?}");
    assert!(err.to_string().contains(&spec.name), "{err}");

    let e = Episode {
        condition: "bnn".into(),
        ..Episode::new(Arc::new(demo(1.0)), Condition::None, 1)
    };
    let err = run_episode(&e, &RunContext::new(None), &EpisodeOptions::default()).unwrap_err();
    assert!(matches!(err, RunError::Condition { .. }), "{err:?}");
    assert!(err.to_string().contains("bnn-oms"), "{err}");
}

#[test]
fn without_the_qp_chomp_plans_alone() {
    let mut spec = demo(2.0);
    spec.planner.qp = false;
    let with_qp = episode(
        &demo(2.0),
        Condition::ZeroVelocity,
        1,
        &EpisodeOptions::default(),
    );
    let alone = episode(
        &spec,
        Condition::ZeroVelocity,
        1,
        &EpisodeOptions::default(),
    );
    assert_eq!(alone.replans, with_qp.replans);
    // Without the QP's repair the plans differ, so the arm moves differently.
    assert_ne!(alone.path_length_m, with_qp.path_length_m);
}

#[test]
fn the_paper_method_needs_a_calibrated_model() {
    let mut spec = demo(1.0);
    // fmp-p025 is shipped without a UMD threshold.
    spec.predictor.model = Some(root().join("models/fmp-p025"));
    let err = setup_error(&spec, Condition::BnnOms).to_string();
    assert!(
        err.contains("UMD threshold") && err.contains("calibrate"),
        "{err}"
    );
}

#[test]
fn a_umd_calibrated_over_another_horizon_is_refused() {
    let mut spec = demo(1.0);
    // fmp-default's threshold is a mean over 50 predicted frames.
    spec.planner.waypoints = 40;
    let err = setup_error(&spec, Condition::BnnOms);
    assert!(matches!(err, RunError::Model { .. }), "{err:?}");
    let err = err.to_string();
    assert!(
        err.contains("calibrated over 50 predicted frames")
            && err.contains("planner.waypoints = 40"),
        "{err}"
    );
    // Conditions without the UMD run at that horizon.
    episode(&spec, Condition::BnnMean, 1, &EpisodeOptions::default());
}

#[test]
fn a_noise_beyond_the_umd_calibration_is_a_warning_in_the_metrics_and_the_report() {
    let options = EpisodeOptions::default();
    // fmp-default was calibrated at 5 mm, as the demo observes.
    let calibrated = episode(&demo(0.5), Condition::BnnOms, 1, &options);
    assert!(calibrated.warnings.is_empty(), "{:?}", calibrated.warnings);
    let mut noisy = demo(0.5);
    noisy.sensing.position_noise_m = 0.02;
    let m = episode(&noisy, Condition::BnnOms, 1, &options);
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    assert!(
        m.warnings[0].contains("position_noise_m = 0.02 m")
            && m.warnings[0].contains("0-0.005 m")
            && m.warnings[0].contains("fmp-default"),
        "{}",
        m.warnings[0]
    );
    // Conditions without the UMD are not warned.
    assert!(
        episode(&noisy, Condition::BnnMean, 1, &options)
            .warnings
            .is_empty()
    );
    let report = safehri::experiment::report::Report::from_episodes(&[m]);
    assert!(
        report
            .markdown()
            .contains("warning (bnn-oms): sensing.position_noise_m"),
        "{}",
        report.markdown()
    );
}

#[test]
fn the_observation_filter_is_the_scenarios_choice() {
    use safehri::predict::input::ObservationFilter;
    // Constant velocity extrapolates the last observed velocity: unfiltered
    // noise moves its plans, so the two episodes differ.
    let mut raw = demo(3.0);
    raw.sensing.filter = ObservationFilter::None;
    let filtered = demo(3.0);
    assert_eq!(filtered.sensing.filter, ObservationFilter::KalmanCa);
    let options = EpisodeOptions::default();
    let a = episode(&raw, Condition::ConstantVelocity, 1, &options);
    let b = episode(&filtered, Condition::ConstantVelocity, 1, &options);
    assert_ne!(a.path_length_m, b.path_length_m);
    // Without noise the filter has nothing to do: identical episodes.
    let (mut clean_raw, mut clean) = (raw.clone(), filtered.clone());
    clean_raw.sensing.position_noise_m = 0.0;
    clean.sensing.position_noise_m = 0.0;
    assert_eq!(
        deterministic_part(&episode(
            &clean_raw,
            Condition::ConstantVelocity,
            1,
            &options
        )),
        deterministic_part(&episode(&clean, Condition::ConstantVelocity, 1, &options))
    );
}

#[test]
fn run_writes_the_documented_json() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("short.toml");
    let text = std::fs::read_to_string(root().join("scenarios/demo.toml"))
        .unwrap()
        .replace("../robots/", &format!("{}/robots/", root().display()))
        .replace("duration_s = 20.0", "duration_s = 2.0")
        .lines()
        .map(|l| {
            if l.starts_with("seeds =") {
                "seeds = [1, 2]"
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&scenario, text).unwrap();
    let json = dir.path().join("out.json");
    let out = super::common::succeed(
        std::process::Command::new(env!("CARGO_BIN_EXE_safehri"))
            .current_dir(root())
            .args(["run"])
            .arg(&scenario)
            .args(["--conditions", "none,reactive", "--json"])
            .arg(&json),
    );
    let v = super::common::read_json(&json);
    for c in ["none", "reactive"] {
        let s = &v["conditions"][c];
        assert_eq!(s["episodes"], 2, "{v}");
        for key in [
            "collision_rate",
            "collisions",
            "min_clearance_m",
            "task_time_s",
        ] {
            assert!(s[key].is_number(), "{c}.{key} missing in {v}");
        }
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("| none |") && stdout.contains("| reactive |"),
        "{stdout}"
    );
}

#[test]
fn recentring_puts_the_mean_root_at_the_origin() {
    use safehri::scenario::runner::human_motion;
    use safehri::scenario::spec::{HumanSource, HumanSpec};
    let spec = demo(1.0);
    let script: safehri::motion::synth::SynthScript = toml::from_str(
        r#"start = [2.0, 1.0]
heading_deg = 90.0
actions = [{ kind = "walk", waypoints = [[2.0, 3.0]], speed = 1.0 }]"#,
    )
    .unwrap();
    let mut h = HumanSpec {
        script: Some(script),
        ..HumanSpec::of(HumanSource::Synthetic)
    };
    let mean = |m: &safehri::motion::Motion| {
        (0..m.frames())
            .map(|f| m.frame(f)[0])
            .sum::<nalgebra::Vector3<f64>>()
            / m.frames() as f64
    };
    let raw = human_motion(&spec, &h, None).unwrap();
    assert!((mean(&raw).x - 2.0).abs() < 0.05 && mean(&raw).y > 1.5);
    // Recentred: the root's mean is at the origin (position applies later),
    // the height is kept.
    h.placement.recentre = true;
    let m = human_motion(&spec, &h, None).unwrap();
    assert!(mean(&m).xy().norm() < 1e-9);
    assert!((mean(&m).z - mean(&raw).z).abs() < 1e-12);
}

#[test]
fn a_time_jitter_gives_each_seed_its_own_moment_and_every_condition_the_same() {
    let mut spec = demo(6.0);
    let strip = |m: &EpisodeMetrics| {
        let mut v = deterministic_part(m);
        v.as_object_mut().unwrap().remove("seed");
        v
    };
    // Without jitter, `none` (blind to sensing noise) is the same for every seed.
    for h in &mut spec.humans {
        h.placement.time_jitter_s = 0.0;
    }
    let a = episode(&spec, Condition::None, 1, &EpisodeOptions::default());
    let b = episode(&spec, Condition::None, 2, &EpisodeOptions::default());
    assert_eq!(strip(&a), strip(&b));
    // With it, seeds see the person at different moments...
    spec.humans[0].placement.time_jitter_s = 1.0;
    let c = episode(&spec, Condition::None, 1, &EpisodeOptions::default());
    let d = episode(&spec, Condition::None, 2, &EpisodeOptions::default());
    assert_ne!(strip(&c), strip(&d));
    // ...and the shift is drawn from the seed alone, apart from the sensing
    // noise, so a rerun (or another condition) sees the same person.
    let again = episode(&spec, Condition::None, 1, &EpisodeOptions::default());
    assert_eq!(strip(&c), strip(&again));
}

#[test]
fn the_exported_shipped_fmp_runs_the_episode_the_native_model_runs() {
    // models/fmp-default.onnx: models/fmp-default through the ONNX contract
    // (safehri export-weights, then benches/fmp_torch.py --export-onnx),
    // with its calibration file.
    let native = demo(5.0);
    let mut onnx = native.clone();
    onnx.predictor.model = Some(root().join("models/fmp-default.onnx"));
    for c in [Condition::BnnMean, Condition::BnnOms] {
        let a = episode(&native, c, 3, &EpisodeOptions::default());
        let b = episode(&onnx, c, 3, &EpisodeOptions::default());
        assert!(a.replans > 0);
        // tract and the native path round floats differently (~1e-7 m on a
        // prediction): every count, class and decision is the same, every
        // continuous figure equal to 1e-5 of its size (measured: path length
        // and jerk differ by up to 3e-6, clearances not at all).
        same_within(&deterministic_part(&a), &deterministic_part(&b), 1e-5, c);
    }
}

/// Asserts two JSON values equal, numbers to a relative `tol`.
fn same_within(a: &serde_json::Value, b: &serde_json::Value, tol: f64, c: Condition) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= tol * x.abs().max(y.abs()).max(1e-3),
                "{c}: {x} vs {y}"
            );
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{c}: {a} vs {b}");
            x.iter().zip(y).for_each(|(x, y)| same_within(x, y, tol, c));
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(
                x.keys().collect::<Vec<_>>(),
                y.keys().collect::<Vec<_>>(),
                "{c}"
            );
            x.iter()
                .zip(y.values())
                .for_each(|((_, x), y)| same_within(x, y, tol, c));
        }
        _ => assert_eq!(a, b, "{c}"),
    }
}

#[test]
fn a_root_relative_model_is_refused_by_the_runner() {
    use safehri::predict::fmp::config::ModelKind;
    use safehri::predict::fmp::training::Backend;
    use safehri::predict::model_file;
    let dir = tempfile::tempdir().unwrap();
    let p =
        safehri::predict::fmp::bench::random_predictor(ModelKind::Fmp, 8, Backend::Flex).unwrap();
    let mut meta = p.meta().clone();
    meta.net.frame = safehri::motion::FrameConvention::Local;
    model_file::save(dir.path(), p.net().unwrap(), &mut meta).unwrap();
    let mut spec = demo(1.0);
    spec.predictor.model = Some(dir.path().to_owned());
    let err = setup_error(&spec, Condition::BnnMean).to_string();
    assert!(
        err.contains("trained in the local frame") && err.contains("global-frame model"),
        "{err}"
    );
}

/// The demo, cut to `seconds`, with `extra` (TOML `[[humans]]` tables)
/// added after its person; written into `dir` and loaded.
fn demo_with_people(dir: &std::path::Path, seconds: f64, extra: &str) -> ScenarioSpec {
    let file = super::common::short_demo(dir, seconds);
    let text = std::fs::read_to_string(&file).unwrap();
    let at = text
        .find("[timing]")
        .expect("the demo has a [timing] table");
    std::fs::write(&file, format!("{}{extra}\n{}", &text[..at], &text[at..])).unwrap();
    let mut spec = ScenarioSpec::load(&file).unwrap();
    spec.predictor.model = Some(root().join("models/fmp-default"));
    spec.predictor.seq2seq_model = Some(root().join("models/seq2seq-default"));
    spec
}

/// One more person, walking behind the arm's base and back.
const COLLEAGUE: &str = r#"
[[humans]]
source = "synthetic"
script = { start = [-1.0, -1.8], heading_deg = 90.0, actions = [
  { kind = "walk", waypoints = [[-0.9, 1.8]], speed = 0.9 },
  { kind = "walk", waypoints = [[-1.0, -1.8]], speed = 0.9 },
] }
"#;

#[test]
fn two_people_are_observed_predicted_and_measured_each() {
    let dir = tempfile::tempdir().unwrap();
    // The demo's two people: one reaching in from the far side, one
    // beside the pick point.
    let spec = demo(10.0);
    assert_eq!(spec.humans.len(), 2);
    let record = dir.path().join("two.rrd");
    let options = EpisodeOptions {
        record: Some(record.clone()),
        record_every: 10,
        shared: None,
    };
    let m = episode(&spec, Condition::BnnOms, 1, &options);
    // Results carry the scenario's name; its file only goes into errors.
    assert_eq!(m.scenario, "demo");
    assert!(
        spec.label().contains("scenarios/demo.toml"),
        "{}",
        spec.label()
    );
    assert_eq!(m.people.len(), 2, "{m:?}");
    assert_eq!(m.encounters.len(), 2);
    // The episode's clearance is the smaller of the two people's.
    let least = m.people[0].min_clearance_m.min(m.people[1].min_clearance_m);
    assert!((m.min_clearance_m - least).abs() < 1e-12, "{m:?}");
    let per_person: usize = m.people.iter().map(|p| p.contacts).sum();
    assert_eq!(per_person, m.contacts.len());
    // Every replan judged each person: the UMD counts are per person, and a
    // replan falls back when either is rejected.
    let rejected: usize = m.people.iter().map(|p| p.umd_rejections).sum();
    assert!(m.umd_rejections <= rejected && rejected <= 2 * m.umd_rejections);
    // The recording shows each person's samples and decisions.
    let content = safehri::record::readback::RecordingContent::read(&record).unwrap();
    for entity in [
        "/world/prediction/samples",
        "/world/prediction/person1/samples",
        "/plan/umd_accepted",
        "/plan/person1/umd_accepted",
    ] {
        assert!(
            content.entity(entity).is_some(),
            "{entity} missing from the recording: {:?}",
            content.entities.keys().collect::<Vec<_>>()
        );
    }
    // The same episode again: identical.
    let again = episode(&spec, Condition::BnnOms, 1, &EpisodeOptions::default());
    assert_eq!(deterministic_part(&m), deterministic_part(&again));
    // Planning around the truth of both, the arm makes no unsafe contact.
    let oracle = episode(&spec, Condition::Oracle, 1, &EpisodeOptions::default());
    assert!(!oracle.unsafe_contact, "{:?}", oracle.contacts);
    // The report breaks the figures down per person.
    let report = safehri::experiment::report::Report::from_episodes(&[m.clone(), oracle]);
    let oms = report.conditions.get("bnn-oms").unwrap();
    assert_eq!(oms.people.len(), 2);
    assert_eq!(oms.people[1].min_clearance_m, m.people[1].min_clearance_m);
    let md = report.markdown();
    assert!(
        md.contains("| condition | person |") && md.contains("| bnn-oms | 2 |"),
        "{md}"
    );
}

#[test]
fn too_many_people_or_people_inside_each_other_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = super::common::short_demo(dir.path(), 1.0);
    let text = std::fs::read_to_string(&file).unwrap();
    let at = text.find("[timing]").unwrap();
    let five = format!("{}{}\n{}", &text[..at], COLLEAGUE.repeat(3), &text[at..]);
    let err = ScenarioSpec::parse(&file, &five).unwrap_err().to_string();
    assert!(
        err.contains("short-demo.toml") && err.contains("humans") && err.contains("at most 4"),
        "{err}"
    );
    // A copy of the demo's first person stands where the first does.
    let start = text.find("[[humans]]").unwrap();
    let end = start + 1 + text[start + 1..].find("[[humans]]").unwrap();
    let first = &text[start..end];
    let twin = demo_with_people(dir.path(), 1.0, first);
    let err = setup_error(&twin, Condition::None).to_string();
    assert!(
        err.contains("humans[0] and humans[2] are inside each other")
            && err.contains("short-demo.toml"),
        "the error names the people and the file: {err}"
    );
}

#[test]
fn conformal_inflation_needs_a_conformal_calibration_and_runs_with_one() {
    use safehri::scenario::spec::Inflation;
    let mut spec = demo(2.0);
    spec.predictor.inflation = Inflation::Conformal;
    // fmp-default has a UMD threshold and σ factor but no conformal factors.
    let err = setup_error(&spec, Condition::BnnOms).to_string();
    assert!(
        err.contains("no conformal calibration") && err.contains("safehri calibrate"),
        "{err}"
    );
    // mlp-default was calibrated on S9, which it never trained on.
    spec.predictor.model = Some(root().join("models/mlp-default"));
    let conformal = episode(&spec, Condition::BnnOms, 1, &EpisodeOptions::default());
    spec.predictor.inflation = Inflation::Gaussian;
    let gaussian = episode(&spec, Condition::BnnOms, 1, &EpisodeOptions::default());
    assert!(conformal.replans > 0);
    // The conformal radii (4-7 σ) trust fewer frames than λσ (1.28 σ).
    assert!(
        conformal.t_star_mean_s < gaussian.t_star_mean_s,
        "T* {} s (conformal) against {} s (gaussian)",
        conformal.t_star_mean_s,
        gaussian.t_star_mean_s
    );
    // The factors are those of the scenario's noise: mlp-default has them
    // at 0, 5, 10 and 20 mm; between two, the noisier one, with a warning.
    spec.predictor.inflation = Inflation::Conformal;
    assert!(
        !conformal.warnings.iter().any(|w| w.contains("conformal")),
        "{:?}",
        conformal.warnings
    );
    spec.sensing.position_noise_m = 0.015;
    let between = episode(&spec, Condition::BnnOms, 1, &EpisodeOptions::default());
    assert!(
        between
            .warnings
            .iter()
            .any(|w| w.contains("conformal factors") && w.contains("calibrated at 0.02 m")),
        "{:?}",
        between.warnings
    );
    // Wider noise than any calibration is refused, naming what there is.
    spec.sensing.position_noise_m = 0.05;
    let err = setup_error(&spec, Condition::BnnOms).to_string();
    assert!(
        err.contains("position_noise_m = 0.05")
            && err.contains("0.02 m")
            && err.contains("--conformal-noise-m"),
        "{err}"
    );
}

#[test]
fn a_panda_described_as_its_maker_does_reaches_every_goal_of_the_demo() {
    // robots/panda_mesh/: mesh colliders by package://, fingers on
    // prismatic joints, no TCP link; the suite sets it in the demo.
    let (_, scenarios) =
        safehri::experiment::suite::SuiteSpec::load(&root().join("scenarios/panda-mesh.toml"))
            .unwrap();
    let mut spec = (*scenarios[0]).clone();
    spec.predictor.model = Some(root().join("models/fmp-default"));
    let arm = safehri::scenario::scene::load_arm(&spec).unwrap();
    assert_eq!(arm.model.links[arm.model.tip()].name, "panda_hand");
    let reference = demo(20.0);
    for c in [Condition::None, Condition::Oracle] {
        let mesh = episode(&spec, c, 1, &EpisodeOptions::default());
        let like = episode(&reference, c, 1, &EpisodeOptions::default());
        assert_eq!(mesh.goals_reached, 4, "{c}: {mesh:?}");
        assert!(mesh.goal_miss.is_none(), "{c}");
        // The same task in about the same time as the primitive arm.
        assert!(
            (mesh.task_time_s - like.task_time_s).abs() < 0.25 * like.task_time_s,
            "{c}: {} s against {} s",
            mesh.task_time_s,
            like.task_time_s
        );
    }
}
