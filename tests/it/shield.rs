//! The safety shield: its guarantee on adversarial people (no contact with
//! a moving arm, ever, under the `stop` rule), the premise it rests on (the
//! people stay within its speed bound), the check itself on hand-placed
//! people, and its bad input.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Isometry3, Point3};
use safehri::experiment::batch::run_scenario;
use safehri::motion::FPS;
use safehri::motion::body::capsules;
use safehri::plan::MotorCommand;
use safehri::robot::RobotModel;
use safehri::scenario::runner::{RunContext, human_motion};
use safehri::scenario::{Episode, EpisodeMetrics, ScenarioSpec};
use safehri::shield::Shield;
use safehri::shield::reach::SpeedBounds;
use safehri::shield::{ShieldConfig, ShieldRule};
use safehri::sim::pfl::PflTable;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn adversarial() -> Vec<ScenarioSpec> {
    ["run-at-arm", "reach-fast", "lunge-from-side"]
        .iter()
        .map(|n| {
            let mut s = ScenarioSpec::load(&root().join(format!("scenarios/adversarial/{n}.toml")))
                .unwrap();
            s.predictor.model = Some(root().join("models/fmp-default"));
            s.predictor.seq2seq_model = Some(root().join("models/seq2seq-default"));
            s
        })
        .collect()
}

/// A person's motion in the 17 joints the capsules are built from.
fn j17(m: safehri::motion::Motion) -> safehri::motion::Motion {
    if m.joints() == 17 {
        m
    } else {
        m.select(safehri::motion::JointSet::J17)
    }
}

/// The fastest any capsule end point of the scenario's person moves, m/s:
/// of the upper body and of the legs (the shield's two bounds).
fn fastest_points(spec: &ScenarioSpec, data: Option<&Path>) -> (f64, f64) {
    let m = j17(human_motion(spec, &spec.humans[0], data).unwrap());
    let frame =
        |t: usize| -> [Point3<f64>; 17] { std::array::from_fn(|j| Point3::from(m.frame(t)[j])) };
    let (mut upper, mut legs) = (0.0f64, 0.0f64);
    for t in 1..m.frames() {
        let (a, b) = (capsules(&frame(t - 1)), capsules(&frame(t)));
        for (s, (x, y)) in a.iter().zip(&b).enumerate() {
            let v = (y.a - x.a).norm().max((y.b - x.b).norm()) * FPS;
            if s >= safehri::shield::reach::FIRST_LEG_SEGMENT {
                legs = legs.max(v);
            } else {
                upper = upper.max(v);
            }
        }
    }
    (upper, legs)
}

/// Asserts the premise of the guarantee: the person stays within the
/// shield's bounds (10% for the rotation of a capsule's surface about its
/// axis).
fn assert_within_bounds(spec: &ScenarioSpec, data: Option<&Path>) -> (f64, f64) {
    let (upper, legs) = fastest_points(spec, data);
    let s = &spec.shield;
    assert!(
        upper * 1.1 <= s.human_speed_m_s && legs * 1.1 <= s.leg_speed(),
        "{}: upper body at {upper:.2} m/s, legs at {legs:.2} m/s; the shield assumes {} and {}",
        spec.name,
        s.human_speed_m_s,
        s.leg_speed()
    );
    (upper, legs)
}

#[test]
fn the_demo_person_stays_within_the_demos_shield_bounds() {
    let spec = ScenarioSpec::load(&root().join("scenarios/demo.toml")).unwrap();
    let (upper, legs) = assert_within_bounds(&spec, None);
    println!("demo: upper body {upper:.2} m/s, legs {legs:.2} m/s");
}

#[test]
fn the_adversarial_people_stay_within_the_shields_speed_bounds() {
    for spec in adversarial() {
        let (upper, _) = assert_within_bounds(&spec, None);
        assert!(
            upper > 1.8,
            "{}: {upper:.2} m/s is not adversarial",
            spec.name
        );
    }
}

fn moving_contacts(e: &EpisodeMetrics) -> usize {
    e.contacts_by_class.pfl_ok + e.contacts_by_class.pfl_violation
}

#[test]
fn under_the_shield_no_adversarial_episode_touches_a_person_with_a_moving_arm() {
    let ctx = RunContext::new(None);
    for mut spec in adversarial() {
        // Two of the four seeds (the suite runs all of them).
        spec.seeds.truncate(2);
        let (episodes, _) = run_scenario(&spec, None, &ctx, None).unwrap();
        let shielded: Vec<_> = episodes
            .iter()
            .filter(|e| e.condition.ends_with("+shield"))
            .collect();
        assert_eq!(
            shielded.len(),
            10,
            "{}: five shielded conditions, two seeds",
            spec.name
        );
        for e in &shielded {
            assert_eq!(
                moving_contacts(e),
                0,
                "{} {} seed {}: {:?}",
                spec.name,
                e.condition,
                e.seed,
                e.contacts
            );
            assert!(!e.unsafe_contact && !e.robot_moving_contact);
            let stats = e.shield.expect("a shielded episode reports its shield");
            assert!(stats.checked_ticks > 0);
        }
        // The people are adversarial: without the shield the arm hits them
        // while moving.
        let unshielded_hits: usize = episodes
            .iter()
            .filter(|e| e.condition == "none")
            .map(moving_contacts)
            .sum();
        assert!(
            unshielded_hits > 0,
            "{}: `none` never touched the person while moving",
            spec.name
        );
        // The shield intervenes, and a shielded episode of `none` reports it.
        assert!(
            shielded
                .iter()
                .filter(|e| e.condition == "none+shield")
                .all(|e| e.shield.unwrap().interventions > 0)
        );
    }
}

fn panda() -> RobotModel {
    safehri::robot::load_urdf(&root().join("robots/panda_like.urdf"), &Default::default()).unwrap()
}

fn shield_for(
    model: &RobotModel,
    rule: ShieldRule,
) -> Result<Shield, safehri::shield::ShieldError> {
    Shield::new(
        model,
        Isometry3::translation(0.0, 0.0, 0.752),
        &ShieldConfig {
            rule,
            ..ShieldConfig::default()
        },
        50,
        &PflTable::default(),
        2.0,
    )
}

/// A standing person whose hips are at (x, y).
fn person_at(x: f64, y: f64) -> [Point3<f64>; 17] {
    let spec = adversarial().remove(1);
    let m = j17(human_motion(&spec, &spec.humans[0], None).unwrap());
    let first = m.frame(0);
    let root = first[0];
    std::array::from_fn(|j| {
        Point3::new(first[j].x - root.x + x, first[j].y - root.y + y, first[j].z)
    })
}

#[test]
fn the_check_stops_the_arm_for_a_near_person_and_lets_it_go_for_a_far_one() {
    let model = panda();
    let q0 = model.neutral();
    let moving = MotorCommand {
        q: q0.clone(),
        qd: vec![1.0; q0.len()],
    };
    let rest = vec![0.0; q0.len()];
    // Far away: the command passes.
    let mut shield = shield_for(&model, ShieldRule::Stop).unwrap();
    let far = shield.reach(&person_at(6.0, 0.0), 0.0);
    let out = shield.filter(0.0, (&q0, &rest), &moving, &[far]);
    assert_eq!(out, moving);
    assert_eq!(shield.stats().rejected_ticks, 0);
    // A person at the arm: the failsafe of the last verified command runs,
    // braking from where that command was heading, to rest.
    let near = shield.reach(&person_at(0.45, 0.0), 0.02);
    let out = shield.filter(0.02, (&q0, &rest), &moving, std::slice::from_ref(&near));
    assert_ne!(out, moving);
    assert!(
        out.qd.iter().all(|v| (*v - 1.0).abs() < 1e-12),
        "braking starts at the verified speed"
    );
    let later = shield.filter(1.0, (&q0, &rest), &moving, &[near]);
    assert!(later.qd.iter().all(|v| *v == 0.0), "then holds: {later:?}");
    let s = shield.stats();
    assert_eq!(
        (s.interventions, s.rejected_ticks, s.checked_ticks),
        (1, 2, 3)
    );
    assert!(s.braking_s > 0.0 && s.stopped_s > 0.0);
    // An arm at rest may stay at rest beside a person.
    let mut shield = shield_for(&model, ShieldRule::Stop).unwrap();
    let hold = MotorCommand {
        q: q0.clone(),
        qd: rest.clone(),
    };
    let near = shield.reach(&person_at(0.45, 0.0), 0.0);
    assert_eq!(shield.filter(0.0, (&q0, &rest), &hold, &[near]), hold);
}

#[test]
fn the_pfl_rule_lets_the_arm_creep_into_a_slow_person_where_the_stop_rule_does_not() {
    let model = panda();
    let q0 = model.neutral();
    let rest = vec![0.0; q0.len()];
    let creep = MotorCommand {
        q: q0.clone(),
        qd: vec![0.02; q0.len()],
    };
    let mut verdicts = Vec::new();
    for rule in [ShieldRule::Stop, ShieldRule::Pfl] {
        // A person bounded at 0.1 m/s, at the arm: every region's
        // permissible speed less 0.1 m/s is well above a creeping arm's.
        let mut shield = Shield::new(
            &model,
            Isometry3::translation(0.0, 0.0, 0.752),
            &ShieldConfig {
                rule,
                speed: SpeedBounds {
                    upper_body: 0.1,
                    legs: 0.1,
                },
                ..ShieldConfig::default()
            },
            50,
            &PflTable::default(),
            2.0,
        )
        .unwrap();
        let near = shield.reach(&person_at(0.3, 0.0), 0.0);
        verdicts.push(shield.filter(0.0, (&q0, &rest), &creep, &[near]) == creep);
    }
    assert_eq!(
        verdicts,
        vec![false, true],
        "stop refuses, pfl certifies the creep"
    );
}

/// Seed 1 of `spec` under `none+shield`.
fn none_shielded(spec: ScenarioSpec) -> Episode {
    Episode {
        scenario: Arc::new(spec),
        condition: "none+shield".into(),
        label: "none+shield".into(),
        lambda: None,
        seed: 1,
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_robot_without_effort_limits_is_refused_by_name_before_it_moves() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = std::fs::read_to_string(root().join("robots/panda_like.urdf")).unwrap();
    // Drop the first joint's effort limit.
    let i = urdf.find("effort=\"").unwrap();
    let j = i + urdf[i + 8..].find('"').unwrap() + 9;
    let broken = format!("{}{}", &urdf[..i], &urdf[j..]);
    let path = write(dir.path(), "no_effort.urdf", &broken);
    let model = safehri::robot::load_urdf(&path, &Default::default()).unwrap();
    let err = shield_for(&model, ShieldRule::Stop)
        .expect_err("refused")
        .to_string();
    assert!(err.contains("effort limit"), "{err}");
    assert!(
        err.contains(&model.joints[model.dof_joints[0]].name),
        "{err}"
    );
    // In a scenario, the run stops before any episode with the same words.
    let mut spec = adversarial().remove(0);
    spec.robot.urdf = path;
    let e = none_shielded(spec);
    let err =
        safehri::scenario::runner::run_episode(&e, &RunContext::new(None), &Default::default())
            .expect_err("refused")
            .to_string();
    assert!(
        err.contains("effort limit") && err.contains("no_effort.urdf"),
        "{err}"
    );
}

#[test]
fn bad_shield_tables_and_conditions_name_their_key() {
    let dir = tempfile::tempdir().unwrap();
    let full = std::fs::read_to_string(root().join("scenarios/demo.toml")).unwrap();
    // The demo without its own [shield] table (the last one of the file).
    let demo = &full[..full.find("[shield]").unwrap()];
    for (extra, conditions, expected) in [
        (
            "[shield]\nhuman_speed_m_s = 0.0\n",
            None,
            "shield.human_speed_m_s",
        ),
        (
            "[shield]\nbraking_rad_s2 = -1.0\n",
            None,
            "shield.braking_rad_s2",
        ),
        (
            "[shield]\ntracking_margin_m = nan\n",
            None,
            "shield.tracking_margin_m",
        ),
        (
            "[shield]\nlatency_s = 0.01\n",
            Some("latency"),
            "below sensing.latency_s",
        ),
        ("[shield]\nrule = \"slow\"\n", None, "rule"),
        (
            "",
            Some("oracle+sheild"),
            "unknown condition 'oracle+sheild'",
        ),
        ("", Some("orakel+shield"), "before '+shield'"),
    ] {
        let mut text = format!("{demo}\n{extra}");
        match conditions {
            Some("latency") => {
                text = text.replace(
                    "position_noise_m = 0.005",
                    "position_noise_m = 0.005\nlatency_s = 0.1",
                )
            }
            Some(c) => {
                text = text.replace(
                    "conditions = [\"none\",",
                    &format!("conditions = [\"{c}\", \"none\","),
                )
            }
            None => {}
        }
        let path = write(dir.path(), "bad.toml", &text);
        let err = ScenarioSpec::load(&path).expect_err("refused").to_string();
        assert!(err.contains(expected), "{extra} {conditions:?}: {err}");
        assert!(err.contains("bad.toml"), "{err}");
    }
}

#[test]
#[cfg_attr(
    not(h36m),
    ignore = "needs Human3.6M (SAFEHRI_DATA or ../shared/data/h36m)"
)]
fn every_s11_person_of_the_shield_suites_stays_within_their_bounds() {
    let data = PathBuf::from(
        option_env!("SAFEHRI_H36M_DIR").unwrap_or_else(|| panic!("{}", crate::common::NEEDS_H36M)),
    );
    for arm in ["panda", "ur5e"] {
        let suite = root().join(format!("scenarios/h36m/{arm}-shield.toml"));
        let text = std::fs::read_to_string(&suite).unwrap();
        let spec: safehri::experiment::suite::SuiteSpec = toml::from_str(&text).unwrap();
        assert_eq!(spec.scenarios.len(), 22, "{arm}: every clip");
        for s in &spec.scenarios {
            let scenario = ScenarioSpec::load(&suite.parent().unwrap().join(s)).unwrap();
            assert_within_bounds(&scenario, Some(&data));
        }
    }
}

#[test]
fn a_recording_shows_when_the_shield_takes_over() {
    use safehri::record::readback::RecordingContent;
    let dir = tempfile::tempdir().unwrap();
    let mut spec = adversarial().remove(1);
    spec.timing.duration_s = 3.0;
    let file = dir.path().join("shield.rrd");
    let e = none_shielded(spec);
    let options = safehri::scenario::runner::EpisodeOptions {
        record: Some(file.clone()),
        record_every: 10,
    };
    let m = safehri::scenario::runner::run_episode(&e, &RunContext::new(None), &options).unwrap();
    let stats = m.shield.unwrap();
    let v = RecordingContent::read(&file).unwrap();
    let flag = &v.entities["/shield/taken_over"].scalars;
    assert_eq!(
        flag.len(),
        stats.checked_ticks,
        "one value per control tick"
    );
    let over = flag.iter().filter(|x| **x == 1.0).count();
    assert_eq!(over, stats.rejected_ticks);
    let texts = &v.entities["/events"].texts;
    let took = texts
        .iter()
        .filter(|t| t.starts_with("shield: the command failed"))
        .count();
    assert_eq!(took, stats.interventions);
    assert!(took > 0, "the reaching person makes the shield take over");
}
