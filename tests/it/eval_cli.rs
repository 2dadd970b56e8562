//! The `safehri eval`, `safehri experiment` and `safehri train` commands end
//! to end: table, JSON, model files, and clear errors.

use std::process::Command;

fn safehri() -> Command {
    Command::new(env!("CARGO_BIN_EXE_safehri"))
}

#[test]
fn eval_on_the_synthetic_set_writes_the_documented_json() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("out/eval.json");
    let out = safehri()
        .args([
            "eval",
            "--synthetic",
            "--protocol",
            "srnn8",
            "--joints",
            "32",
            "--frame",
            "global",
            "--json",
        ])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("synth-walking") && stdout.contains("mean"),
        "{stdout}"
    );
    let v = super::common::read_json(&json);
    assert_eq!(v["protocol"], "srnn8");
    assert_eq!(v["joints"], 32);
    assert_eq!(v["frame"], "global");
    assert_eq!(v["predictor"], "zero-velocity");
    assert_eq!(v["horizons_ms"].as_array().unwrap().len(), 10);
    let walking = v["per_action"]["synth-walking"].as_array().unwrap();
    assert_eq!(walking.len(), 10);
    // A walking person held still: the error grows with the horizon.
    let first = walking[0].as_f64().unwrap();
    let last = walking[9].as_f64().unwrap();
    assert!(first > 0.0 && last > 5.0 * first, "{first} -> {last}");
    assert_eq!(v["mean"].as_array().unwrap().len(), 10);
    assert!(v["skipped"].as_array().unwrap().is_empty());
}

#[test]
fn constant_velocity_beats_zero_velocity_on_synthetic_walking_at_80ms() {
    let dir = tempfile::tempdir().unwrap();
    let run = |p: &str| {
        let json = dir.path().join(format!("{p}.json"));
        let out = safehri()
            .args([
                "eval",
                "--synthetic",
                "--actions",
                "synth-walking",
                "--frame",
                "global",
                "--horizons-ms",
                "80",
            ])
            .args(["--protocol", "stride:20", "--predictor", p, "--json"])
            .arg(&json)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v = super::common::read_json(&json);
        v["mean"][0].as_f64().unwrap()
    };
    let zero = run("zero-velocity");
    let constant = run("constant-velocity");
    assert!(
        constant < zero,
        "constant velocity {constant} vs zero velocity {zero}"
    );
}

#[test]
fn noise_hurts_constant_velocity_and_the_filter_wins_most_of_it_back() {
    let mean_at_400 = |extra: &[&str]| {
        let dir = tempfile::tempdir().unwrap();
        let json = dir.path().join("cv.json");
        let out = safehri()
            .args([
                "eval",
                "--synthetic",
                "--frame",
                "global",
                "--predictor",
                "constant-velocity",
                "--horizons-ms",
                "400",
                "--json",
            ])
            .arg(&json)
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        v["mean"][0].as_f64().unwrap()
    };
    let clean = mean_at_400(&[]);
    let raw = mean_at_400(&["--noise-m", "0.01", "--filter", "none"]);
    let filtered = mean_at_400(&["--noise-m", "0.01"]);
    assert!(raw > 1.5 * clean, "noise: {raw} against {clean}");
    assert!(
        filtered < raw - 0.5 * (raw - clean),
        "filter: {filtered}, raw {raw}, clean {clean}"
    );
    // Another noise seed, another draw.
    let other = mean_at_400(&["--noise-m", "0.01", "--filter", "none", "--noise-seed", "5"]);
    assert_ne!(other, raw);
}

#[test]
fn bad_flags_fail_with_a_clear_message() {
    for (args, expected) in [
        (
            vec!["eval", "--synthetic", "--horizons-ms", "90"],
            "90 ms is not a positive multiple of 40",
        ),
        (
            vec!["eval", "--synthetic", "--horizons-ms", "2400"],
            "past the 50 predicted frames",
        ),
        (
            vec!["eval", "--synthetic", "--actions", "dancing"],
            "unknown action 'dancing'",
        ),
        (
            vec!["eval", "--data", "/no/such/folder"],
            "/no/such/folder: data folder not found",
        ),
        (
            vec!["eval", "--synthetic", "--protocol", "srnn9"],
            "unknown protocol 'srnn9'",
        ),
        (
            vec!["eval", "--synthetic", "--predictor", "/no/model"],
            "/no/model: no such predictor",
        ),
        (
            vec!["eval", "--synthetic", "--noise-m", "-0.01"],
            "--noise-m -0.01: expected metres in [0, 1)",
        ),
        (
            vec!["eval", "--synthetic", "--noise-m", "inf"],
            "--noise-m inf: expected metres in [0, 1)",
        ),
        (
            vec!["eval", "--synthetic", "--filter", "median"],
            "unknown observation filter 'median'",
        ),
        (
            vec![
                "calibrate",
                "--synthetic",
                "--predictor",
                "models/fmp-default",
                "--samples",
                "1",
            ],
            "use --samples 2 or more",
        ),
        (
            vec![
                "eval",
                "--synthetic",
                "--predictor",
                "models/fmp-default",
                "--umd",
                "--predicted",
                "40",
                "--horizons-ms",
                "400",
            ],
            "calibrated over 50 predicted frames",
        ),
        (
            vec![
                "eval",
                "--synthetic",
                "--predictor",
                "models/fmp-default",
                "--frame",
                "local",
            ],
            "the model was trained in the global frame; --frame local",
        ),
        (
            vec![
                "eval",
                "--synthetic",
                "--predictor",
                "tests/fixtures/onnx/gru-point-lbr0.onnx",
            ],
            "gru-point-lbr0.onnx: GRU node",
        ),
    ] {
        let out = safehri().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?} should fail");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains(expected),
            "{args:?}: '{stderr}' should contain '{expected}'"
        );
        assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    }
    // The library names the configuration; the CLI adds the flag that fixes it.
    for (args, hint) in [
        (
            vec!["eval", "--synthetic", "--horizons-ms", "90"],
            "hint: set the horizons with --horizons-ms",
        ),
        (
            vec!["eval", "--data", "/no/such/folder"],
            "hint: pass --data DIR",
        ),
    ] {
        let out = safehri().args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains(hint),
            "{args:?}: '{stderr}' should contain '{hint}'"
        );
    }
}

#[test]
fn experiment_table2_on_the_synthetic_set_scores_every_row() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("table2.json");
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/fmp-default");
    let out = safehri()
        .args([
            "experiment",
            "table2",
            "--synthetic",
            "--subject",
            "synthetic",
        ])
        .args(["--samples", "3", "--horizons-ms", "80,400", "--fmp"])
        .arg(&model)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("FMP+UMD") && stdout.contains("rejected"),
        "{stdout}"
    );
    let v = super::common::read_json(&json);
    // No Seq2Seq model given: its row is left out.
    assert!(v.get("Seq2Seq").is_none(), "{v}");
    for row in [
        "Zero-velocity",
        "Constant-velocity",
        "FMP",
        "FMP+UMD",
        "FMP+UMD+OMS",
        "FMP+OMS",
        "FMP+UMD+any sample",
    ] {
        assert_eq!(v[row]["mean"].as_array().unwrap().len(), 2, "{row}: {v}");
    }
    let rejected = v["FMP+UMD"]["rejection_rate"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&rejected), "{rejected}");
    assert_eq!(v["FMP"]["rejection_rate"].as_f64(), Some(0.0));
    assert!(v["umd_threshold"].as_f64().unwrap() > 0.0);
    assert!(v["skipped"].as_array().unwrap().is_empty());
}

#[test]
fn fit_settle_prints_settling_keys_a_scenario_reads() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("settle.json");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = safehri()
        .arg("fit-settle")
        .arg(root.join("robots/ur5e_like.urdf"))
        .args(["--trials", "1", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout).to_string();
    let fit = super::common::read_json(&json);
    assert_eq!(fit["samples"].as_array().unwrap().len(), 9);
    // The printed keys, in the demo's [shield] table, make a valid scenario
    // whose settling is at or above the raw fit.
    let demo = std::fs::read_to_string(root.join("scenarios/demo.toml")).unwrap();
    let keys = &table[table.find("[shield]\n").unwrap() + "[shield]\n".len()..];
    let text = demo.replacen("[shield]\n", &format!("[shield]\n{keys}"), 1);
    let spec =
        safehri::scenario::ScenarioSpec::parse(&root.join("scenarios/fit-settle-test.toml"), &text)
            .unwrap();
    let steps = fit["fit"]["steps"].as_array().unwrap();
    assert_eq!(spec.shield.settle_s.len(), steps.len());
    for (k, step) in steps.iter().enumerate() {
        assert!(spec.shield.settle_gain[k] >= step["gain"].as_f64().unwrap());
        assert!(spec.shield.settle_s[k] >= step["until_s"].as_f64().unwrap());
    }
    // Bad options are refused with the option's name.
    let out = safehri()
        .arg("fit-settle")
        .arg(root.join("robots/ur5e_like.urdf"))
        .args(["--duration-quantile", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--duration-quantile 0"));
}

#[test]
fn fit_reach_prints_a_shield_table_a_scenario_reads() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("fit.json");
    let out = safehri()
        .args([
            "fit-reach",
            "--synthetic",
            "--subjects",
            "S1",
            "--frames",
            "10",
            "--json",
        ])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout).to_string();
    let fit = super::common::read_json(&json);
    assert_eq!(fit["travel"][0].as_array().unwrap().len(), 10);
    // The printed keys, appended to the demo, make a valid scenario whose
    // bounds are at or above the raw fit.
    let demo = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/demo.toml"),
    )
    .unwrap();
    let cut = demo
        .find("[shield]")
        .expect("the demo has a [shield] table");
    let end = demo[cut + 1..]
        .find("\n[")
        .map_or(demo.len(), |k| cut + 1 + k);
    let text = format!("{}{}{}", &demo[..cut], table, &demo[end..]);
    let file =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fit-reach-test.toml");
    let spec = safehri::scenario::ScenarioSpec::parse(&file, &text).unwrap();
    let travel = spec.shield.travel.expect("a [shield.travel] table");
    for (k, fitted) in fit["travel"][1].as_array().unwrap().iter().enumerate() {
        assert!(travel.arms_m[k] >= fitted.as_f64().unwrap());
    }
    assert!(spec.shield.human_speed_m_s >= fit["speed"][1].as_f64().unwrap());
    // Bad options are refused with the option's name.
    let out = safehri()
        .args(["fit-reach", "--synthetic", "--frames", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--frames 0"));
}

#[test]
fn train_predicted_sets_the_frames_a_model_is_trained_on() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m");
    let mut cmd = safehri();
    cmd.args([
        "train",
        "--synthetic",
        "--model",
        "mlp",
        "--blocks",
        "1",
        "--predicted",
        "25",
        "--subjects",
        "S1",
        "--val-subject",
        "S1",
        "--actions",
        "synth-walking",
        "--batch",
        "4",
        "--steps",
        "2",
        "--stride",
        "40",
        "--val-every",
        "2",
        "--val-windows",
        "4",
        "--checkpoint-every",
        "2",
        "--out",
    ])
    .arg(&model);
    super::common::succeed(&mut cmd);
    let meta = super::common::read_json(&model.join("model.json"));
    assert_eq!(meta["net"]["predicted"], 25);
    assert_eq!(meta["net"]["observed"], 48);
    // A model cannot be trained on no frames.
    let out = safehri()
        .args(["train", "--synthetic", "--predicted", "0", "--out"])
        .arg(dir.path().join("none"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("predicted = 0"), "{err}");
}
