//! The safety shield: its guarantee on adversarial people (no unsafe
//! contact under the `pfl` rule, no contact with a moving arm under
//! `stop`), the premises it rests on (the people stay within its speed
//! bounds, the arm within its tracking margin), the check itself on
//! hand-placed people (speed scaling, the failsafe, the premise watch), and
//! its bad input.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Isometry3, Point3};
use safehri::experiment::batch::run_scenario;
use safehri::robot::MotorCommand;
use safehri::robot::RobotModel;
use safehri::scenario::runner::{RunContext, human_motion};
use safehri::scenario::{Episode, EpisodeMetrics, ScenarioSpec};
use safehri::shield::fit::fit_reach;
use safehri::shield::fixed::FixedGeometry;
use safehri::shield::reach::{FIRST_ARM_SEGMENT, FIRST_LEG_SEGMENT, SpeedBounds, TravelEnvelope};
use safehri::shield::{SPEED_SCALES, Shield, ShieldDecision};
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

/// The most frames of travel the shield's check can ask for in `spec`: a
/// read up to one 25 fps frame old, then one control period, the braking
/// of the arm's fastest joint from its velocity limit, the settling and
/// the latency.
fn check_horizon_frames(spec: &ScenarioSpec) -> usize {
    let arm = safehri::scenario::scene::load_arm(spec).unwrap();
    let fastest = arm
        .model
        .dof_joints
        .iter()
        .map(|&j| arm.model.joints[j].velocity)
        .fold(0.0f64, f64::max);
    let s = &spec.shield;
    let horizon = 1.0 / 25.0
        + 1.0 / spec.timing.control_hz as f64
        + fastest / s.braking_rad_s2
        + s.settle_s.last().copied().unwrap_or(0.0)
        + s.latency_s.unwrap_or(spec.sensing.latency_s);
    (horizon * 25.0 - 1e-9).ceil() as usize
}

/// Breaches the shield's premise watch counts over every 25 fps frame of
/// `m` read exactly (no noise, no margin).
fn watched_breaches(
    m: &safehri::motion::Motion,
    bounds: &safehri::shield::reach::ReachBounds,
) -> usize {
    let mut watch = safehri::shield::premise::PremiseWatch::default();
    for t in 0..m.frames() {
        let f = m.frame(t);
        let pose: [Point3<f64>; 17] = std::array::from_fn(|j| Point3::from(f[j]));
        let caps = safehri::motion::body::capsules(&pose);
        watch.observe(0, &caps, &[0.0; 15], t as f64 / 25.0, bounds);
    }
    watch.breaches
}

/// Asserts the premise of the guarantee: the person stays within the
/// shield's bounds: its speed bounds with 10% to spare, and, where the
/// scenario has one, its travel envelope at every frame count the check
/// can use (the envelope's own 10% is the fit's, so the test asks only for
/// the bound). Where the envelope is exceeded inside the check's horizon
/// (an S11 walker's legs are, from 19 frames on, 1.5% over) the premise is
/// missed, and the test asserts that the shield's premise watch catches it;
/// counts past the horizon are printed.
fn assert_within_bounds(spec: &ScenarioSpec, data: Option<&Path>) -> (f64, f64) {
    let m = j17(human_motion(spec, &spec.humans[0], data).unwrap());
    let f = SpeedBounds::fastest_in(&m);
    let (trunk, upper, legs) = (f.trunk, f.upper_body, f.legs);
    let s = &spec.shield;
    assert!(
        trunk * 1.1 <= s.trunk_speed()
            && upper * 1.1 <= s.human_speed_m_s
            && legs * 1.1 <= s.leg_speed(),
        "{}: trunk at {trunk:.2} m/s, arms at {upper:.2} m/s, legs at {legs:.2} m/s; the shield assumes {}, {} and {}",
        spec.name,
        s.trunk_speed(),
        s.human_speed_m_s,
        s.leg_speed()
    );
    if let Some(table) = &s.travel {
        let bound = table.envelope();
        let person = TravelEnvelope::farthest_in(&m, bound.len);
        let used = check_horizon_frames(spec).min(bound.len);
        for seg in [0, FIRST_ARM_SEGMENT, FIRST_LEG_SEGMENT] {
            for (k, (&d, &b)) in person
                .of_segment(seg)
                .iter()
                .zip(bound.of_segment(seg))
                .enumerate()
            {
                if k < used && d > b {
                    // Inside what the check relies on: the premise is
                    // missed, and the shield must notice it at run time.
                    println!(
                        "{}: segment {seg}'s group travels {d:.3} m in {} frames, over the envelope's {b}: premise missed (the check uses {used} frames)",
                        spec.name,
                        k + 1
                    );
                    assert!(
                        watched_breaches(&m, &s.config(&spec.sensing, 1).reach) > 0,
                        "{}: the premise watch misses segment {seg}'s {d:.3} m in {} frames",
                        spec.name,
                        k + 1
                    );
                } else if d > b {
                    // Past what the check can ask for: reported, not relied on.
                    println!(
                        "{}: segment {seg}'s group travels {d:.3} m in {} frames, over the envelope's {b} (the check uses at most {used} frames)",
                        spec.name,
                        k + 1
                    );
                }
            }
        }
    }
    (upper.max(trunk), legs)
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
    e.contacts_by_class.moving()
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
            .filter(|e| e.condition.contains("+shield"))
            .collect();
        assert_eq!(
            shielded.len(),
            14,
            "{}: five shielded conditions under pfl, two under stop, two seeds",
            spec.name
        );
        for e in &shielded {
            let stats = e
                .shield
                .as_ref()
                .expect("a shielded episode reports its shield");
            assert!(stats.checked_ticks > 0);
            // The guarantee holds while the person keeps to the bounds: no
            // unsafe contact under pfl, no contact with a moving arm under
            // stop.
            if stats.premise_breaches == 0 && e.condition.ends_with("+shield-stop") {
                assert_eq!(
                    moving_contacts(e),
                    0,
                    "{} {}: {:?}",
                    spec.name,
                    e.condition,
                    e.contacts
                );
            }
            if stats.premise_breaches == 0 {
                assert!(
                    !e.unsafe_contact,
                    "{} {} seed {}: {:?}",
                    spec.name, e.condition, e.seed, e.contacts
                );
            }
            assert!(
                stats.max_tracking_error_m <= spec.shield.tracking_margin_m,
                "{} {}: the arm left the certified path by {} m",
                spec.name,
                e.condition,
                stats.max_tracking_error_m
            );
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
                .all(|e| {
                    let s = e.shield.as_ref().unwrap();
                    s.interventions + s.scaled_ticks > 0
                })
        );
    }
}

/// In the demo the first person's hand comes down by the arm's wrist:
/// touched by two links at once it is caught between them, and the monitor
/// judges it on its clamping speed. The shield certifies the same (a
/// segment that can touch a proxy and another link's proxy at once holds
/// the proxy to the clamping limit), and it bounds the motors' catch-up
/// after each stop. Before the first, seed 2 of `bnn-oms+shield` caught the
/// hand at 0.21 m/s against 0.18; before the second, `oracle+shield` had
/// settling ticks over the staircase. In seed 7 today `panda_link6` and
/// `panda_link7` touch the pinned hand at once, at 0.11-0.12 m/s.
#[test]
fn under_the_shield_a_hand_caught_between_two_links_is_touched_slowly() {
    let mut spec = ScenarioSpec::load(&root().join("scenarios/demo.toml")).unwrap();
    spec.conditions = vec!["bnn-oms+shield".into(), "oracle+shield".into()];
    spec.seeds = vec![2, 7];
    let (episodes, _) = run_scenario(&spec, None, &RunContext::new(None), None).unwrap();
    assert_eq!(episodes.len(), 4);
    for e in &episodes {
        let stats = e.shield.as_ref().unwrap();
        assert_eq!(stats.premise_breaches, 0);
        assert!(!e.unsafe_contact, "{}: {:?}", e.condition, e.contacts);
        assert_eq!(stats.settle_excess_ticks, 0, "{}", e.condition);
    }
    // The situation arises: the hand is pinned, and touched slowly.
    assert!(
        episodes
            .iter()
            .any(|e| e.contacts.iter().any(
                |c| c.pfl.clamped && c.pfl.class == safehri::sim::pfl::ContactClass::ClampingOk
            )),
        "no hand was caught: {:?}",
        episodes.iter().map(|e| &e.contacts).collect::<Vec<_>>()
    );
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
        (&PflTable::default(), 2.0),
        FixedGeometry::none(),
    )
}

/// A command at `q` with every joint moving at `rate` rad/s.
fn every_joint_at(q: &[f64], rate: f64) -> MotorCommand {
    MotorCommand {
        q: q.to_vec(),
        qd: vec![rate; q.len()],
    }
}

/// `command` at the fraction `f` of its speed.
fn at(command: &MotorCommand, f: f64) -> MotorCommand {
    MotorCommand {
        q: command.q.clone(),
        qd: command.qd.iter().map(|v| v * f).collect(),
    }
}

/// One tick of `shield` with the arm at rest in `q`, the plan's `command`.
fn tick(
    shield: &mut Shield,
    t: f64,
    q: &[f64],
    command: &MotorCommand,
    people: &[safehri::shield::reach::HumanReach],
) -> ShieldDecision {
    let rest = vec![0.0; q.len()];
    shield.filter(t, (q, &rest), |f| at(command, f), people, &[], 1.0)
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

/// The Panda-like arm settles slowly only near q2 = 0: a command that
/// brakes with q2 away from it is checked with the short staircase, so a
/// person 6 m away (whose legs reach 8.6 m in the band's 1.12 s of
/// settling, 3 m in the 0.31 s outside it) stops the arm at q2 = 0 and not
/// at q2 = 0.96 (the S11 task's goals). A split naming a joint the arm does
/// not have is refused.
#[test]
fn the_settling_bound_follows_the_band_the_braking_runs_in() {
    let model = panda();
    let verdict = |q2: f64| {
        let mut q = model.neutral();
        q[1] = q2;
        let moving = MotorCommand {
            q: q.clone(),
            qd: vec![1.0; q.len()],
        };
        let mut shield = shield_for(&model, ShieldRule::Stop).unwrap();
        let person = shield.observe(0, &person_at(6.0, 0.0), 0.0);
        tick(&mut shield, 0.0, &q, &moving, &[person])
    };
    let near = verdict(0.0);
    assert!(near.failsafe || near.scale < 1.0, "{near:?}");
    let away = verdict(0.96);
    assert_eq!((away.scale, away.failsafe), (1.0, false), "{away:?}");
    let mut config = ShieldConfig::default();
    config.settling.away.as_mut().unwrap().joint = 7;
    let err = Shield::new(
        &model,
        Isometry3::identity(),
        &config,
        50,
        (&PflTable::default(), 2.0),
        FixedGeometry::none(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("settle_away.joint = 7") && err.contains("7 moving joints"),
        "{err}"
    );
}

/// `shield.lookahead_s`: a command that verifies against the person read
/// now but not against where the forecast puts them runs at the slowest
/// fraction that verifies (the arm yields); with nothing ahead, or a
/// forecast as far as the read, it runs as before. The yield never runs a
/// command the check did not pass.
#[test]
fn the_arm_yields_to_a_forecast_person_before_the_shield_must_stop_it() {
    let model = panda();
    let mut q = model.neutral();
    q[1] = 0.96;
    let moving = every_joint_at(&q, 1.0);
    let run = |ahead_at: Option<f64>| {
        let mut shield = shield_for(&model, ShieldRule::Stop).unwrap();
        let far = shield.observe(0, &person_at(6.0, 0.0), 0.0);
        let ahead: Vec<_> = ahead_at
            .map(|x| shield.reach_of(&person_at(x, 0.0), 0.0))
            .into_iter()
            .collect();
        let rest = vec![0.0; q.len()];
        let out = shield.filter(0.0, (&q, &rest), |f| at(&moving, f), &[far], &ahead, 1.0);
        (out, shield.stats())
    };
    let (alone, stats) = run(None);
    assert_eq!(
        (alone.scale, alone.failsafe, stats.yielded_ticks),
        (1.0, false, 0)
    );
    let (same, stats) = run(Some(6.0));
    assert_eq!(
        (same.scale, same.failsafe, stats.yielded_ticks),
        (1.0, false, 0)
    );
    // Forecast at the table: no fraction verifies against it under `stop`,
    // so the arm runs the slowest one the read person allows.
    let (yielded, stats) = run(Some(0.45));
    assert!(!yielded.failsafe, "{yielded:?}");
    assert_eq!(yielded.scale, SPEED_SCALES[SPEED_SCALES.len() - 1]);
    assert_eq!((stats.yielded_ticks, stats.interventions), (1, 0));
}

#[test]
fn the_check_stops_the_arm_for_a_near_person_and_lets_it_go_for_a_far_one() {
    let model = panda();
    let q0 = model.neutral();
    let moving = every_joint_at(&q0, 1.0);
    // Far away: the command passes at full speed. (At the neutral pose
    // q2 = 0, inside the band where the arm settles slowly: its 1.12 s of
    // settling let a leg reach 8.6 m at the default 6.6 m/s.)
    let mut shield = shield_for(&model, ShieldRule::Stop).unwrap();
    let far = shield.observe(0, &person_at(12.0, 0.0), 0.0);
    let out = tick(&mut shield, 0.0, &q0, &moving, &[far]);
    assert_eq!(
        (out.command.clone(), out.scale, out.failsafe),
        (moving.clone(), 1.0, false)
    );
    assert_eq!(shield.stats().rejected_ticks, 0);
    // A second person at the arm: under `stop` no fraction verifies, and the
    // failsafe of the last verified command runs, braking from where that
    // command was heading, to rest.
    let near = shield.observe(1, &person_at(0.45, 0.0), 0.02);
    let out = tick(&mut shield, 0.02, &q0, &moving, std::slice::from_ref(&near));
    assert!(out.failsafe);
    assert!(
        out.command.qd.iter().all(|v| (*v - 1.0).abs() < 1e-12),
        "braking starts at the verified speed"
    );
    assert!(
        (out.scale - 1.0).abs() < 1e-12,
        "the plan's clock runs with the arm"
    );
    // After the braking and the 1.12 s of settling near q2 = 0.
    let near = shield.observe(1, &person_at(0.45, 0.0), 1.5);
    let later = tick(&mut shield, 1.5, &q0, &moving, &[near]);
    assert!(
        later.command.qd.iter().all(|v| *v == 0.0),
        "then holds: {later:?}"
    );
    assert_eq!(later.scale, 0.0, "the plan's clock stops while held");
    let s = shield.stats();
    assert_eq!(
        (s.interventions, s.rejected_ticks, s.checked_ticks),
        (1, 2, 3)
    );
    assert!(s.braking_s > 0.0 && s.stopped_s > 0.0);
    assert_eq!(s.check_ms.len(), 3, "the check is timed at every tick");
    // An arm at rest may stay at rest beside a person.
    let mut shield = shield_for(&model, ShieldRule::Stop).unwrap();
    let hold = at(&moving, 0.0);
    let near = shield.observe(0, &person_at(0.45, 0.0), 0.0);
    assert_eq!(tick(&mut shield, 0.0, &q0, &hold, &[near]).command, hold);
}

#[test]
fn the_pfl_rule_lets_the_arm_creep_into_a_person_where_the_stop_rule_does_not() {
    let model = panda();
    let q0 = model.neutral();
    let creep = every_joint_at(&q0, 0.02);
    let mut verdicts = Vec::new();
    for rule in [ShieldRule::Stop, ShieldRule::Pfl] {
        // A person at the arm: every region's permissible speed (the head's
        // 0.14 m/s included, for a 2 kg effective mass) is above a creeping
        // arm's.
        let mut shield = shield_for(&model, rule).unwrap();
        let near = shield.observe(0, &person_at(0.3, 0.0), 0.0);
        let out = tick(&mut shield, 0.0, &q0, &creep, &[near]);
        verdicts.push(!out.failsafe && out.scale == 1.0);
    }
    assert_eq!(
        verdicts,
        vec![false, true],
        "stop refuses, pfl certifies the creep"
    );
}

#[test]
fn under_pfl_a_fast_command_near_a_person_runs_at_a_verified_fraction() {
    let model = panda();
    let q0 = model.neutral();
    // 1.2 rad/s on every joint: the arm's surface well above 1 m/s.
    let fast = every_joint_at(&q0, 1.2);
    let mut shield = shield_for(&model, ShieldRule::Pfl).unwrap();
    let near = shield.observe(0, &person_at(0.5, 0.0), 0.0);
    let out = tick(&mut shield, 0.0, &q0, &fast, &[near]);
    assert!(
        !out.failsafe && out.scale > 0.0 && out.scale < 1.0,
        "a slower fraction verifies: {out:?}"
    );
    assert_eq!(out.command, at(&fast, out.scale));
    assert_eq!(shield.stats().scaled_ticks, 1);
    // The same command far from anyone runs at full speed (at 6 m the
    // legs' reach over the band's 1.12 s of settling covers the arm, and
    // a foot caught between two links would hold it to a clamping speed).
    let mut shield = shield_for(&model, ShieldRule::Pfl).unwrap();
    let far = shield.observe(0, &person_at(30.0, 0.0), 0.0);
    assert_eq!(tick(&mut shield, 0.0, &q0, &fast, &[far]).scale, 1.0);
}

/// After a stop the motors pull the arm towards their last position
/// target at up to 12.9 s⁻¹ times the distance (the servo's slow mode), so an
/// arm that is away from the command's position may settle faster than the
/// braking fit allows: near a person the check runs it at a lower fraction.
#[test]
fn an_arm_away_from_its_commands_position_is_checked_with_its_catch_up() {
    let model = panda();
    let q0 = model.neutral();
    let fast = every_joint_at(&q0, 1.2);
    let scale_with_the_arm_at = |q: &[f64]| {
        let mut shield = shield_for(&model, ShieldRule::Pfl).unwrap();
        let near = shield.observe(0, &person_at(0.5, 0.0), 0.0);
        tick(&mut shield, 0.0, q, &fast, &[near]).scale
    };
    let on_target = scale_with_the_arm_at(&q0);
    // 0.03 rad off on the base joint: about 2 cm at the hand.
    let mut off = q0.clone();
    off[0] += 0.03;
    let off_target = scale_with_the_arm_at(&off);
    assert!(on_target > 0.0, "{on_target}");
    assert!(off_target < on_target, "{off_target} against {on_target}");
}

#[test]
fn a_person_faster_than_the_bounds_gets_the_failsafe_until_back_under_them() {
    let model = panda();
    let q0 = model.neutral();
    let slow = every_joint_at(&q0, 0.1);
    let mut shield = shield_for(&model, ShieldRule::Pfl).unwrap();
    let p = shield.observe(0, &person_at(6.0, 0.0), 0.0);
    assert!(!tick(&mut shield, 0.0, &q0, &slow, &[p]).failsafe);
    // 1 m in 20 ms (50 m/s), far from the arm: the premise is broken.
    let p = shield.observe(0, &person_at(5.0, 0.0), 0.02);
    assert!(shield.premise_breached());
    assert!(tick(&mut shield, 0.02, &q0, &slow, &[p]).failsafe);
    // Back under the bounds: the command runs again.
    let p = shield.observe(0, &person_at(5.0, 0.0), 0.04);
    assert!(!shield.premise_breached());
    assert!(!tick(&mut shield, 0.04, &q0, &slow, &[p]).failsafe);
    let s = shield.stats();
    assert_eq!((s.premise_breaches, s.premise_breach_reads), (1, 1));
}

#[test]
fn the_arm_is_compared_with_the_certified_path_at_every_tick() {
    let model = panda();
    let q0 = model.neutral();
    let moving = every_joint_at(&q0, 0.5);
    let mut shield = shield_for(&model, ShieldRule::Pfl).unwrap();
    let far = shield.observe(0, &person_at(6.0, 0.0), 0.0);
    tick(&mut shield, 0.0, &q0, &moving, std::slice::from_ref(&far));
    // The arm did not move in the period: it is 0.5 rad/s × 20 ms behind
    // on every joint, centimetres at the tool.
    tick(&mut shield, 0.02, &q0, &moving, &[far]);
    let s = shield.stats();
    assert!(
        s.max_tracking_error_m > 0.01 && s.max_tracking_error_m < 0.2,
        "{}",
        s.max_tracking_error_m
    );
    assert_eq!(
        s.tracking_excess_ticks,
        usize::from(s.max_tracking_error_m > ShieldConfig::default().tracking_margin_m)
    );
}

#[test]
fn a_link_turning_about_its_own_axis_is_moving() {
    // The Panda-like arm's first link sits on its joint's axis: its axis
    // points do not move, its surface does.
    let model = panda();
    let arm = safehri::robot::ProxyArm::new(&model, Isometry3::identity()).unwrap();
    let q0 = model.neutral();
    let mut qd = vec![0.0; q0.len()];
    qd[0] = 1.0;
    let first = arm
        .proxies
        .iter()
        .position(|p| model.links[p.link].name == "panda_link1")
        .expect("a proxy of panda_link1");
    let states = arm.moving_proxies(&q0, &[&qd]);
    assert!(!arm.moving[first], "the planner sees no Jacobian there");
    let r = states[first].radius;
    assert!(
        states[first].speed >= r - 1e-9,
        "its surface moves at ω r = {r} m/s at least: {}",
        states[first].speed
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
        ("[shield]\nsettle_gain = -0.5\n", None, "shield.settle_gain"),
        (
            "[shield.settle_away]\njoint = 1\nmin_abs_rad = 0.5\nsettle_s = [0.1, 0.2]\nsettle_gain = [0.5]\n",
            None,
            "shield.settle_away.settle_gain",
        ),
        (
            "[shield.settle_away]\njoint = 1\nmin_abs_rad = -0.5\nsettle_s = 0.1\nsettle_gain = 0.5\n",
            None,
            "shield.settle_away.min_abs_rad",
        ),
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
    // Under `stop` the reaching person makes the shield take over (under
    // `pfl` the arm may creep at a verified fraction instead).
    spec.shield.rule = ShieldRule::Stop;
    let file = dir.path().join("shield.rrd");
    let e = none_shielded(spec);
    let options = safehri::scenario::runner::EpisodeOptions {
        record: Some(file.clone()),
        record_every: 10,
        shared: None,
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
    // What the check used, at every control tick: the speed fraction, the
    // reachable set and the verified failsafe, coloured by the verdict.
    let scale = &v.entities["/shield/speed_scale"].scalars;
    assert_eq!(scale.len(), stats.checked_ticks);
    assert!(scale.iter().all(|f| (0.0..=1.0).contains(f)));
    let reach = &v.entities["/world/shield/reach/human0"];
    assert_eq!(
        reach.rows, stats.checked_ticks,
        "one reachable set per tick"
    );
    let failsafe = &v.entities["/world/shield/failsafe"];
    assert_eq!(failsafe.rows, stats.checked_ticks);
    let red = [220, 30, 30, 110];
    let yellow = [240, 200, 40, 110];
    assert!(reach.colors.contains(&red), "failsafe ticks drawn red");
    assert!(
        reach.colors.contains(&yellow) || stats.rejected_ticks == stats.checked_ticks,
        "passing ticks drawn yellow"
    );
    assert_eq!(
        v.entities["/shield/premise_breach"]
            .scalars
            .iter()
            .filter(|x| **x == 1.0)
            .count(),
        0,
        "the script keeps to its bounds"
    );
}

#[test]
#[cfg_attr(
    not(h36m),
    ignore = "needs Human3.6M (SAFEHRI_DATA or ../shared/data/h36m)"
)]
fn the_suites_speed_bounds_are_fitted_on_the_training_subjects() {
    use safehri::motion::dataset::H36mFolder;
    let data = PathBuf::from(
        option_env!("SAFEHRI_H36M_DIR").unwrap_or_else(|| panic!("{}", crate::common::NEEDS_H36M)),
    );
    let folder = H36mFolder::open(&data).unwrap();
    let fit = fit_reach(&folder, &["S1", "S6", "S7", "S8", "S9"], 25).unwrap();
    assert!(fit.clips >= 100, "{} training clips", fit.clips);
    let fastest = fit.speed_bounds();
    println!(
        "training subjects, {} clips: trunk {:.2} m/s ({}), arms {:.2} m/s ({}), legs {:.2} m/s ({}); travel in 0.2 / 0.5 s: trunk {:.2} / {:.2} m, arms {:.2} / {:.2} m, legs {:.2} / {:.2} m",
        fit.clips,
        fastest.trunk,
        fit.speed_clips[0],
        fastest.upper_body,
        fit.speed_clips[1],
        fastest.legs,
        fit.speed_clips[2],
        fit.travel[0][4],
        fit.travel[0][11],
        fit.travel[1][4],
        fit.travel[1][11],
        fit.travel[2][4],
        fit.travel[2][11],
    );
    for arm in ["panda", "ur5e"] {
        let suite = root().join(format!("scenarios/h36m/{arm}-shield.toml"));
        let text = std::fs::read_to_string(&suite).unwrap();
        let spec: safehri::experiment::suite::SuiteSpec = toml::from_str(&text).unwrap();
        for s in &spec.scenarios {
            let scenario = ScenarioSpec::load(&suite.parent().unwrap().join(s)).unwrap();
            let b = &scenario.shield;
            assert!(
                b.trunk_speed() >= fastest.trunk
                    && b.human_speed_m_s >= fastest.upper_body
                    && b.leg_speed() >= fastest.legs,
                "{}: the bounds {} / {} / {} m/s are below the training subjects' {:.2} / {:.2} / {:.2}",
                s.display(),
                b.trunk_speed(),
                b.human_speed_m_s,
                b.leg_speed(),
                fastest.trunk,
                fastest.upper_body,
                fastest.legs
            );
            let table = b
                .travel
                .as_ref()
                .expect("the suites give a travel envelope");
            assert_eq!(table.step_s, fit.step_s);
            for ((key, bound), fitted) in table.groups().into_iter().zip(&fit.travel) {
                assert_eq!(bound.len(), fitted.len(), "{}: {key}", s.display());
                for (k, (&b, &f)) in bound.iter().zip(fitted).enumerate() {
                    assert!(
                        b >= f,
                        "{}: {key}[{k}] = {b} m, below the training subjects' {f:.3} m",
                        s.display()
                    );
                }
            }
        }
    }
}

/// The settling bound a shield uses for `arm` in the S11 suites' scenarios.
fn suite_settling(arm: &str) -> safehri::shield::settling::SettleModel {
    let spec =
        ScenarioSpec::load(&root().join(format!("scenarios/h36m/{arm}/walking-1.toml"))).unwrap();
    spec.shield.config(&spec.sensing, 1).settling
}

#[test]
fn the_arms_settle_within_their_fitted_bounds_on_fresh_trials() {
    use safehri::shield::panda_settling;
    use safehri::shield::settling::{SettleSweep, holds, measure_settling};
    // Trials the fit never saw (another seed), at every speed of the fit.
    let sweep = SettleSweep {
        trials: 6,
        seed: 7,
        ..SettleSweep::default()
    };
    assert_eq!(suite_settling("panda"), panda_settling());
    for (arm, model) in [
        ("panda", panda_settling()),
        ("ur5e", suite_settling("ur5e")),
    ] {
        let robot = safehri::robot::load_urdf(
            &root().join(format!("robots/{arm}_like.urdf")),
            &Default::default(),
        )
        .unwrap();
        let samples = measure_settling(
            &robot,
            Isometry3::identity(),
            &safehri::sim::WorldConfig::default(),
            &sweep,
        )
        .unwrap();
        assert_eq!(samples.len(), 54);
        let later: Vec<_> = samples.iter().filter(|s| !holds(&model, s)).collect();
        println!(
            "{arm}: {} of {} fresh trials outside the bound, the latest still after {:.3} s (bound {} s)",
            later.len(),
            samples.len(),
            samples.iter().map(|s| s.still_after_s).fold(0.0, f64::max),
            model.duration_s()
        );
        // The UR5e-like arm's bound covers every trial of its fit, and so
        // does the Panda-like arm's away from q2 = 0; near it the settling
        // time covers 95% of the fit's trials (the slowest brakings drift,
        // see docs/shield.md), so a few fresh ones may settle later, but
        // never faster than the staircase allows.
        let near = |s: &&safehri::shield::settling::SettleSample| {
            model
                .away
                .as_ref()
                .is_some_and(|a| !a.holds_along(&s.q_brake, &s.q_stop))
        };
        let away_late = later.iter().filter(|s| !near(s)).count();
        assert_eq!(away_late, 0, "{arm}: {later:?} break {model:?}");
        let near_trials = samples.iter().filter(near).count();
        assert!(
            later.len() <= near_trials / 8,
            "{arm}: {later:?} break {model:?}"
        );
        if arm == "panda" {
            assert!(
                near_trials > 0 && near_trials < samples.len(),
                "both sides tried"
            );
        }
        for s in &later {
            let mut in_time = model.along(&s.q_brake, &s.q_stop);
            in_time.steps.last_mut().unwrap().until_s = f64::INFINITY;
            assert!(holds(&in_time, s), "{arm}: {s:?} faster than {model:?}");
        }
        // The arm does move after a stop: the bound is not vacuous.
        assert!(
            samples
                .iter()
                .any(|s| s.residual_speed > 10.0 * model.floor_m_s)
        );
    }
}
