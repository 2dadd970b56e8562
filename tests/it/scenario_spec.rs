//! Scenario files: the shipped ones parse, and every kind of mistake is
//! refused with the file, the place and what was expected.

use std::path::{Path, PathBuf};

use safehri::scenario::{ScenarioError, ScenarioSpec};

fn repo(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(p)
}

#[test]
fn shipped_scenarios_parse_and_resolve_paths() {
    let spec = ScenarioSpec::load(&repo("scenarios/demo.toml")).unwrap();
    assert_eq!(spec.name, "demo");
    assert!(
        spec.robot.urdf.is_file(),
        "{} should exist",
        spec.robot.urdf.display()
    );
    assert!(spec.environment.iter().all(|o| o.urdf.is_file()));
    assert!(spec.conditions.iter().any(|c| c == "bnn-oms"));
    assert!(!spec.humans.is_empty());
}

const MINIMAL: &str = r#"
name = "t"
seeds = [1]
conditions = ["none"]
[robot]
urdf = "arm.urdf"
[task]
goals = [{ joints = [0.0] }, { joints = [1.0] }]
"#;

fn parse(text: &str) -> Result<ScenarioSpec, ScenarioError> {
    ScenarioSpec::parse(Path::new("bad.toml"), text)
}

#[test]
fn defaults_fill_a_minimal_scenario() {
    let spec = parse(MINIMAL).unwrap();
    assert_eq!(spec.timing.physics_hz, 500);
    assert_eq!(spec.predictor.samples, 64);
    assert!((spec.predictor.lambda - 1.28).abs() < 1e-12);
    assert!(spec.humans.is_empty());
}

#[test]
fn unknown_keys_are_refused_with_their_line() {
    let text = MINIMAL.replace("[task]", "[task]\nspeed_up = 2");
    let err = parse(&text).unwrap_err();
    let ScenarioError::Parse {
        line, ref message, ..
    } = err
    else {
        panic!("{err:?}")
    };
    assert_eq!(line, 8, "{err}");
    assert!(
        message.contains("speed_up") && message.contains("expected"),
        "{message}"
    );
    assert!(err.to_string().starts_with("bad.toml:8:"), "{err}");
}

#[test]
fn wrong_types_and_syntax_are_refused_with_their_line() {
    let err = parse(&MINIMAL.replace("seeds = [1]", "seeds = \"one\"")).unwrap_err();
    assert!(matches!(err, ScenarioError::Parse { line: 3, .. }), "{err}");
    let err = parse(&MINIMAL.replace("[robot]", "[robot")).unwrap_err();
    assert!(matches!(err, ScenarioError::Parse { line: 5, .. }), "{err}");
    let err = parse(&MINIMAL.replace("seeds = [1]\n", "")).unwrap_err();
    assert!(err.to_string().contains("seeds"), "{err}");
}

#[test]
fn bad_values_name_their_place() {
    let cases = [
        (
            MINIMAL.replace("[\"none\"]", "[\"none\", \"teleport\"]"),
            "conditions[1]",
            "unknown condition 'teleport'",
        ),
        (
            MINIMAL.replace("[\"none\"]", "[\"none\", \"none\"]"),
            "conditions[1]",
            "listed twice",
        ),
        (
            MINIMAL.replace(
                "{ joints = [1.0] }",
                "{ joints = [1.0], position = [0.0, 0.0, 1.0] }",
            ),
            "task.goals[1]",
            "exactly one",
        ),
        (
            MINIMAL.to_string() + "[timing]\nphysics_hz = 500\ncontrol_hz = 30\n",
            "timing.control_hz",
            "must divide",
        ),
        (
            MINIMAL.to_string() + "[sensing]\njoint_dropout = 1.5\n",
            "sensing.joint_dropout",
            "probability",
        ),
        (
            MINIMAL.to_string() + "[[humans]]\nsource = \"h36m\"\naction = \"walking\"\n",
            "humans[0].source",
            "subject",
        ),
        (
            MINIMAL.to_string() + "[[humans]]\nsource = \"synthetic\"\naction = \"synth-flying\"\n",
            "humans[0].action",
            "not a built-in",
        ),
        (
            MINIMAL.to_string()
                + "[[humans]]\nsource = \"synthetic\"\naction = \"synth-walking\"\nplacement = { rate = 0.0 }\n",
            "humans[0].placement.rate",
            "playback rate",
        ),
        (
            MINIMAL.to_string() + "[predictor]\nsamples = 0\n",
            "predictor.samples",
            "expected 1 to 1024",
        ),
    ];
    for (text, place, problem) in cases {
        let err = parse(&text).unwrap_err();
        let ScenarioError::Invalid {
            place: ref got_place,
            problem: ref got_problem,
            ..
        } = err
        else {
            panic!("{place}: expected an Invalid error, got {err}")
        };
        assert_eq!(got_place, place, "{err}");
        assert!(got_problem.contains(problem), "{err}");
        assert!(err.to_string().starts_with("bad.toml: "), "{err}");
    }
}

/// A synthetic person with a one-action script, `extra` added to its table.
fn person(action: &str, extra: &str) -> String {
    format!(
        "{MINIMAL}[[humans]]\nsource = \"synthetic\"\n{extra}\nscript = {{ start = [0.0, 0.0], heading_deg = 0.0, actions = [{action}] }}\n"
    )
}

const STAND: &str = r#"{ kind = "stand", seconds = 1.0, sway = 0.0 }"#;

/// Asserts `text` is refused at `place` with `problem` in the message.
fn refused_at(text: &str, place: &str, problem: &str) {
    let err = parse(text).unwrap_err();
    let ScenarioError::Invalid {
        place: ref got_place,
        problem: ref got_problem,
        ..
    } = err
    else {
        panic!("{place}: expected an Invalid error, got {err}")
    };
    assert_eq!(got_place, place, "{err}");
    assert!(got_problem.contains(problem), "{err}");
}

#[test]
fn an_infinite_planner_budget_is_refused() {
    // It used to panic in `Duration::from_secs_f64`.
    for v in ["inf", "nan", "1e308", "0.0"] {
        refused_at(
            &format!("{MINIMAL}[planner]\nbudget_ms = {v}\n"),
            "planner.budget_ms",
            "expected milliseconds in (0, 60000]",
        );
    }
}

#[test]
fn huge_script_durations_and_distances_are_refused() {
    // These were killed for memory (or hung) while generating the motion.
    for seconds in ["1e20", "1e308"] {
        refused_at(
            &person(
                &format!(r#"{{ kind = "stand", seconds = {seconds}, sway = 0.0 }}"#),
                "",
            ),
            "humans[0].script",
            &format!("actions[0].seconds = {seconds}: expected seconds in (0, 3600]"),
        );
    }
    refused_at(
        &person(
            r#"{ kind = "walk", waypoints = [[4294967297.0, 0.0]], speed = 1.0 }"#,
            "",
        ),
        "humans[0].script",
        "actions[0].waypoints[0][0] = 4294967297: expected metres in [-100, 100]",
    );
}

#[test]
fn huge_start_and_duration_of_a_person_are_refused() {
    // These overflowed a frame index in the runner.
    refused_at(
        &person(STAND, "start_s = 1e20"),
        "humans[0].start_s",
        "1e20: expected seconds in [0, 3600]",
    );
    refused_at(
        &person(STAND, "duration_s = 1e308"),
        "humans[0].duration_s",
        "1e308: expected seconds in (0, 3600]",
    );
    refused_at(
        &person(STAND, "start_s = -1.0"),
        "humans[0].start_s",
        "-1: expected seconds in [0, 3600]",
    );
}

#[test]
fn every_number_has_a_range() {
    let cases = [
        (
            "[robot]\nbase = [0.0, 0.0, 1e20]",
            "robot.base[2]",
            "metres in [-100, 100]",
        ),
        (
            "[robot]\nbase_yaw_deg = inf",
            "robot.base_yaw_deg",
            "degrees in [-360, 360]",
        ),
        (
            "[task]\ndwell_s = 1e20",
            "task.dwell_s",
            "seconds in [0, 3600]",
        ),
        (
            "[task]\ncycles = 4294967297",
            "task.cycles",
            "4294967297: expected 1 to 1000",
        ),
        (
            "[task]\ntolerance_rad = 1e308",
            "task.tolerance_rad",
            "radians in (0, 3.14",
        ),
        (
            "[timing]\nphysics_hz = 0",
            "timing.physics_hz",
            "0: expected 100 to 10000",
        ),
        (
            "[timing]\nreplan_hz = 0",
            "timing.replan_hz",
            "0: expected 1 to 50",
        ),
        ("[timing]\nduration_s = 1e-300", "", ""),
        (
            "[timing]\nduration_s = 4294967297",
            "timing.duration_s",
            "seconds in (0, 3600]",
        ),
        (
            "[sensing]\nlatency_s = nan",
            "sensing.latency_s",
            "NaN: expected seconds in [0, 2)",
        ),
        (
            "[predictor]\nlambda = 1e308",
            "predictor.lambda",
            "a factor in [0, 10]",
        ),
        (
            "[predictor]\ne_max_m = -1",
            "predictor.e_max_m",
            "metres in (0, 10]",
        ),
        (
            "[planner]\niterations = 4294967297",
            "planner.iterations",
            "expected 1 to 1000",
        ),
        (
            "[planner]\nmargin_m = -1",
            "planner.margin_m",
            "metres in [0, 1)",
        ),
        (
            "[planner]\nwaypoints = 0",
            "planner.waypoints",
            "expected 3 to 500",
        ),
    ];
    for (section, place, problem) in cases {
        // Sections of MINIMAL are extended in place, new ones appended.
        let (header, body) = section.split_once('\n').unwrap();
        let text = if MINIMAL.contains(header) {
            MINIMAL.replace(header, section)
        } else {
            format!("{MINIMAL}{section}\n")
        };
        if place.is_empty() {
            parse(&text).unwrap_or_else(|e| panic!("{body}: {e}"));
        } else {
            refused_at(&text, place, problem);
        }
    }
    let placement = |p: &str| person(STAND, &format!("placement = {{ {p} }}"));
    refused_at(
        &placement("position = [nan, 0.0]"),
        "humans[0].placement.position[0]",
        "NaN: expected metres",
    );
    refused_at(
        &placement("time_offset_s = -1e20"),
        "humans[0].placement.time_offset_s",
        "seconds in [-3600, 3600]",
    );
    refused_at(
        &placement("time_jitter_s = 1e308"),
        "humans[0].placement.time_jitter_s",
        "seconds in [0, 3600]",
    );
    refused_at(
        &placement("rate = 1e-300"),
        "humans[0].placement.rate",
        "a playback rate in [0.1, 4]",
    );
}

#[test]
fn a_wrong_type_names_its_key() {
    let err = parse(&format!("{MINIMAL}[timing]\nphysics_hz = -1\n")).unwrap_err();
    let ScenarioError::Parse {
        line, ref message, ..
    } = err
    else {
        panic!("{err:?}")
    };
    assert_eq!(line, 10, "{err}");
    assert!(message.starts_with("`physics_hz`: "), "{message}");
    let err = parse(&MINIMAL.replace("seeds = [1]", "seeds = [1, nan]")).unwrap_err();
    assert!(err.to_string().contains("`seeds`"), "{err}");
}

#[test]
fn the_removed_horizon_key_says_what_to_use_instead() {
    let text = format!("{MINIMAL}[planner]\nwaypoints = 50\nhorizon_s = 2.0\n");
    let err = parse(&text).unwrap_err();
    let ScenarioError::Parse {
        line, ref message, ..
    } = err
    else {
        panic!("{err:?}")
    };
    assert_eq!(line, 11, "{err}");
    assert!(
        message.contains("planner.horizon_s") && message.contains("`planner.waypoints` × "),
        "{message}"
    );
    assert!(err.to_string().starts_with("bad.toml:11:"), "{err}");
}

#[test]
fn qp_is_still_a_planner_key() {
    let spec = parse(&format!("{MINIMAL}[planner]\nqp = false\n")).unwrap();
    assert!(!spec.planner.qp);
    assert!(parse(MINIMAL).unwrap().planner.qp);
}

#[test]
fn a_missing_file_names_itself() {
    let err = ScenarioSpec::load(Path::new("/no/such/scenario.toml")).unwrap_err();
    assert!(err.to_string().contains("/no/such/scenario.toml"), "{err}");
}

/// A `[pfl]` table giving every body region the same limits, with `edit`
/// applied to the text.
fn pfl_table(edit: impl Fn(String) -> String) -> String {
    let regions = [
        "face",
        "chest",
        "pelvis",
        "upper_arm",
        "lower_arm",
        "hand",
        "thigh",
        "lower_leg",
    ];
    let mut text = format!("{MINIMAL}[pfl]\npayload_kg = 1.5\n[pfl.regions]\n");
    for r in regions {
        text.push_str(&format!(
            "{r} = {{ max_force_n = 100.0, spring_n_per_mm = 50.0, mass_kg = 2.0 }}\n"
        ));
    }
    edit(text)
}

#[test]
fn a_body_region_table_overrides_the_standard() {
    use safehri::sim::pfl::BodyRegion;
    let spec = parse(&pfl_table(|t| t)).unwrap();
    assert!((spec.pfl.payload_kg - 1.5).abs() < 1e-12);
    let table = spec.pfl.table();
    for r in BodyRegion::ALL {
        let l = table.limits(r);
        assert_eq!(
            (l.max_force_n, l.spring_n_per_mm, l.mass_kg),
            (100.0, 50.0, 2.0)
        );
        // v = 2 F / √(μ k) with μ = (1/2 + 1/3)⁻¹ (F alone for the head).
        let mu = 1.0 / (1.0 / 2.0 + 1.0 / 3.0);
        let factor = if r == BodyRegion::Face { 0.5 } else { 1.0 };
        let v = factor * 200.0 / (mu * 50_000.0f64).sqrt();
        assert!((table.transient_speed(r, 3.0) - v).abs() < 1e-12);
    }
    // Without a table, the standard's.
    let spec = parse(MINIMAL).unwrap();
    assert_eq!(
        spec.pfl.table().limits(BodyRegion::Hand),
        BodyRegion::Hand.limits()
    );
    assert_eq!(spec.pfl.payload_kg, 0.0);
}

#[test]
fn a_bad_body_region_table_names_its_key() {
    refused_at(
        &pfl_table(|t| t.replace("hand = {", "# hand = {")),
        "pfl.regions.hand",
        "missing: a body-region table must give every region",
    );
    refused_at(
        &pfl_table(|t| t.replace("thigh = {", "tail = {")),
        "pfl.regions.tail",
        "not a body region",
    );
    for (key, bad) in [
        ("max_force_n", "0.0"),
        ("spring_n_per_mm", "-5.0"),
        ("mass_kg", "nan"),
    ] {
        let text = pfl_table(|t| {
            let line = "chest = { max_force_n = 100.0, spring_n_per_mm = 50.0, mass_kg = 2.0 }";
            let value = match key {
                "max_force_n" => "100.0",
                "spring_n_per_mm" => "50.0",
                _ => "2.0",
            };
            t.replace(
                line,
                &line.replace(&format!("{key} = {value}"), &format!("{key} = {bad}")),
            )
        });
        refused_at(&text, &format!("pfl.regions.chest.{key}"), "expected");
    }
    refused_at(
        &pfl_table(|t| t.replace("payload_kg = 1.5", "payload_kg = -1.0")),
        "pfl.payload_kg",
        "kilograms",
    );
    // A limit key the table does not know is a parse error with its line.
    let err = parse(&pfl_table(|t| t.replace("mass_kg = 2.0 }", "mass = 2.0 }"))).unwrap_err();
    assert!(matches!(err, ScenarioError::Parse { .. }), "{err}");
}

#[test]
fn a_bad_travel_envelope_is_refused_at_its_entry() {
    let table = |trunk: &str, arms: &str| {
        format!(
            "{MINIMAL}[shield.travel]\ntrunk_m = [{trunk}]\narms_m = [{arms}]\nlegs_m = [0.3, 0.5]\n"
        )
    };
    refused_at(
        &table("0.2, 0.1", "0.2, 0.4"),
        "shield.travel.trunk_m[1]",
        "cannot be shorter",
    );
    refused_at(
        &table("0.2, 0.3", "0.2"),
        "shield.travel.arms_m",
        "as many as trunk_m (2)",
    );
    refused_at(
        &table("0.2, nan", "0.2, 0.4"),
        "shield.travel.trunk_m[1]",
        "metres",
    );
    refused_at(&table("", ""), "shield.travel.trunk_m", "give 1 to 50");
    let ok = parse(&table("0.2, 0.3", "0.2, 0.4")).unwrap();
    let e = ok.shield.travel.unwrap().envelope();
    assert_eq!(
        (e.len, e.trunk[1], e.upper_body[1], e.legs[0]),
        (2, 0.3, 0.4, 0.3)
    );
}

#[test]
fn a_conformal_level_that_calibrate_does_not_fit_is_refused() {
    refused_at(
        &format!("{MINIMAL}[predictor]\ninflation = \"conformal\"\nalpha = 0.03\n"),
        "predictor.alpha",
        "the levels `safehri calibrate` fits",
    );
    let ok = parse(&format!(
        "{MINIMAL}[predictor]\ninflation = \"conformal\"\nalpha = 0.1\n"
    ))
    .unwrap();
    assert_eq!(ok.predictor.alpha, 0.1);
    assert!(parse(&format!("{MINIMAL}[predictor]\ninflation = \"wide\"\n")).is_err());
}
