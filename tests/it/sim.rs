//! The world, the human, the monitor and SSM.

use std::path::PathBuf;

use crate::common;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use safehri::motion::Motion;
use safehri::motion::body::{SEGMENTS, SegmentEnds, capsules};
use safehri::motion::synth::{SynthAction, SynthScript};
use safehri::robot::{LoadOptions, RobotModel, load_urdf};
use safehri::scenario::replay::{ReplayHuman, ReplaySpec, build_world, run};
use safehri::sim::ssm::protective_distance;
use safehri::sim::{
    ArmMode, ContactKind, HumanReplay, JointPath, Monitor, Placement, SsmParams, World,
    WorldConfig, run_replay,
};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub(crate) fn fixture(name: &str) -> PathBuf {
    root().join("tests/fixtures/urdf").join(name)
}

pub(crate) fn load(path: PathBuf) -> RobotModel {
    load_urdf(
        &path,
        &LoadOptions {
            use_ros_package_path: false,
            ..Default::default()
        },
    )
    .unwrap()
}

pub(crate) fn standing(seconds: f64) -> Motion {
    SynthScript {
        start: [0.0, 0.0],
        heading_deg: 0.0,
        actions: vec![SynthAction::Stand { seconds, sway: 0.0 }],
    }
    .generate()
    .unwrap()
}

fn point_segment(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// Independent clearance between the swing arm's capsule at angle `theta`
/// and a set of human capsules: dense sampling of the arm's axis.
fn swing_clearance(theta: f64, caps: &[safehri::motion::body::Capsule; 15]) -> (f64, usize) {
    let u = Vector3::new(theta.cos(), theta.sin(), 0.0);
    let mut best = (f64::INFINITY, 0);
    for k in 0..=3000 {
        let s = 0.15 + 0.6 * k as f64 / 3000.0;
        let p = Point3::new(0.0, 0.0, 1.0) + u * s;
        for (i, c) in caps.iter().enumerate() {
            let d = point_segment(&p, &c.a, &c.b) - c.radius - 0.05;
            if d < best.0 {
                best = (d, i);
            }
        }
    }
    best
}

#[test]
fn human_capsule_endpoints_sit_on_the_joints() {
    let m = standing(1.0);
    let replay = HumanReplay::new(&m, Placement::default()).unwrap();
    let pose = replay.pose_at(0.0);
    let caps = capsules(&pose);
    let mut bones = 0;
    for (s, c) in SEGMENTS.iter().zip(caps.iter()) {
        assert_eq!(c.radius, s.radius);
        assert!(c.radius > 0.03 && c.radius < 0.2, "{}", s.name);
        match s.ends {
            SegmentEnds::Bone(i, j) => {
                assert!(
                    (c.a - pose[i]).norm() < 1e-12 && (c.b - pose[j]).norm() < 1e-12,
                    "{}",
                    s.name
                );
                bones += 1;
            }
            SegmentEnds::Hand { wrist, .. } => assert!((c.a - pose[wrist]).norm() < 1e-12),
            SegmentEnds::Foot { ankle, .. } => {
                assert!((c.a - pose[ankle]).norm() < 1e-12);
                assert!(c.b.z >= c.radius - 1e-12, "foot below the floor");
            }
        }
    }
    assert_eq!(bones, 11);
    let names: Vec<&str> = SEGMENTS.iter().map(|s| s.name).collect();
    for n in [
        "head",
        "torso",
        "pelvis",
        "left_hand",
        "right_foot",
        "left_thigh",
        "right_shin",
        "left_upper_arm",
        "right_lower_arm",
    ] {
        assert!(names.contains(&n), "{n}");
    }
}

#[test]
fn replay_interpolates_frames_and_applies_the_placement() {
    // A synthetic motion: every joint moves +1 m in x per frame.
    let frames = 4;
    let positions: Vec<Vector3<f64>> = (0..frames)
        .flat_map(|t| (0..17).map(move |j| Vector3::new(t as f64, j as f64 * 0.1, 1.0)))
        .collect();
    let m = Motion::new(17, positions);
    let place = Placement {
        x: 2.0,
        y: -1.0,
        yaw: std::f64::consts::FRAC_PI_2,
        time_offset: 1.0,
        rate: 2.0,
    };
    let r = HumanReplay::new(&m, place).unwrap();
    // Before the offset: frame 0. Frame 0 joint 0 at (0,0,1) -> yaw 90° -> (0,0,1) -> +(2,-1).
    let p = r.pose_at(0.5)[0];
    assert!((p - Point3::new(2.0, -1.0, 1.0)).norm() < 1e-12, "{p}");
    // Motion time = (t - offset) * rate; frame = motion time * 25. Pick t so frame = 1.5.
    let t = 1.0 + 1.5 / 25.0 / 2.0;
    let p = r.pose_at(t)[0];
    // Joint 0 at x = 1.5 in the motion -> yaw 90° maps (1.5, 0) to (0, 1.5) -> + (2, -1).
    assert!((p - Point3::new(2.0, 0.5, 1.0)).norm() < 1e-9, "{p}");
    // After the end: the last frame.
    let p = r.pose_at(100.0)[0];
    assert!((p - Point3::new(2.0, -1.0 + 3.0, 1.0)).norm() < 1e-9, "{p}");
    assert!(HumanReplay::new(&m, Placement { rate: 0.0, ..place }).is_err());
    assert!(HumanReplay::new(&Motion::new(5, vec![Vector3::zeros(); 5]), place).is_err());
}

fn swing_world(path_end: f64, seconds: f64, env: bool) -> (World, JointPath) {
    let arm = load(fixture("swing_arm.urdf"));
    let human = HumanReplay::new(
        &standing(seconds + 1.0),
        Placement {
            x: 0.6,
            y: 0.0,
            yaw: std::f64::consts::PI,
            ..Default::default()
        },
    )
    .unwrap();
    let mut objects = Vec::new();
    if env {
        let post = load_urdf(
            &fixture("post.urdf"),
            &LoadOptions {
                require_movable_joint: false,
                use_ros_package_path: false,
                ..Default::default()
            },
        )
        .unwrap();
        objects.push((
            post,
            Isometry3::from_parts(
                Translation3::new(-0.45, 0.3, 0.0),
                UnitQuaternion::identity(),
            ),
        ));
    }
    let start = -std::f64::consts::FRAC_PI_2;
    let path = JointPath::new(vec![0.0, seconds], vec![vec![start], vec![path_end]], 1).unwrap();
    let config = WorldConfig {
        mode: ArmMode::Kinematic,
        ..Default::default()
    };
    let world = World::new(&arm, &[start], vec![human], objects, config).unwrap();
    (world, path)
}

#[test]
fn an_arm_swung_into_a_standing_human_is_detected_with_link_segment_and_time() {
    // Swing from -90° to +90° in 3 s (1.047 rad/s).
    let (mut world, path) = swing_world(std::f64::consts::FRAC_PI_2, 3.0, false);
    let mut monitor = Monitor::new(&world, SsmParams::default());
    let summary = run_replay(&mut world, &mut monitor, &path, 3.0, None).unwrap();
    // Independent expectation: first tick whose clearance is <= 0.
    let dt = world.config().dt;
    let replay = world.human_replay(0).clone();
    let mut expected = None;
    for k in 1..=1500u64 {
        let t = k as f64 * dt;
        let theta = path.sample(t).0[0];
        let (d, seg) = swing_clearance(theta, &replay.capsules_at(t));
        if d <= 0.0 {
            expected = Some((t, seg));
            break;
        }
    }
    let (t_hit, seg) = expected.expect("the swing reaches the human");
    let first = summary
        .events
        .iter()
        .filter(|e| e.kind == ContactKind::RobotHuman)
        .min_by(|a, b| a.start.total_cmp(&b.start))
        .unwrap();
    assert_eq!(first.a, "arm");
    assert!(
        (first.start - t_hit).abs() <= 1.5 * dt,
        "contact at {} s, expected {t_hit} s",
        first.start
    );
    let hit_segment = format!("human0/{}", SEGMENTS[seg].name);
    assert!(
        summary
            .events
            .iter()
            .any(|e| e.b == hit_segment && (e.start - t_hit).abs() <= 1.5 * dt),
        "expected {hit_segment} at {t_hit}: {:?}",
        summary.events
    );
    // The arm passes through: events end, with positive durations.
    for e in &summary.events {
        assert!(!e.open, "{e:?}");
        assert!(
            e.duration > 0.0 && (e.duration - (e.end - e.start)).abs() < 1e-12,
            "{e:?}"
        );
        assert!(e.max_depth > 0.0);
    }
    assert!(summary.min_clearance < 0.0);
}

#[test]
fn a_scripted_near_miss_gives_the_expected_clearance_within_1mm() {
    // Swing from -90° to -30° in 2 s, then hold.
    let stop = -30f64.to_radians();
    let (mut world, path) = swing_world(stop, 2.0, false);
    let mut monitor = Monitor::new(&world, SsmParams::default());
    let summary = run_replay(&mut world, &mut monitor, &path, 2.5, None).unwrap();
    let dt = world.config().dt;
    let replay = world.human_replay(0).clone();
    let mut expected = f64::INFINITY;
    for k in 1..=1250u64 {
        let t = k as f64 * dt;
        let (d, _) = swing_clearance(path.sample(t).0[0], &replay.capsules_at(t));
        expected = expected.min(d);
    }
    assert!(
        expected > 0.01,
        "the scenario must be a miss, clearance {expected}"
    );
    assert!(
        (summary.min_clearance - expected).abs() < 1e-3,
        "monitor {} vs expected {expected}",
        summary.min_clearance
    );
    assert_eq!(summary.robot_human_contacts, 0);
    let pair = summary.min_clearance_pair.unwrap();
    assert_eq!(pair.robot_link, "arm");
    // The closest points are `clearance` apart.
    let d = (Vector3::from(pair.robot_point) - Vector3::from(pair.human_point)).norm();
    assert!((d - summary.min_clearance).abs() < 1e-4, "{d}");
}

#[test]
fn environment_contacts_are_events_too() {
    // The arm swings through a post standing at (-0.45, 0.3): from -90° to 180°.
    let (mut world, path) = swing_world(3.0, 3.0, true);
    let mut monitor = Monitor::new(&world, SsmParams::default());
    let summary = run_replay(&mut world, &mut monitor, &path, 3.0, None).unwrap();
    let env: Vec<_> = summary
        .events
        .iter()
        .filter(|e| e.kind == ContactKind::Environment)
        .collect();
    assert_eq!(env.len(), 1, "{:?}", summary.events);
    assert_eq!(env[0].a, "arm");
    assert_eq!(env[0].b, "post/post");
    assert_eq!(summary.environment_contacts, 1);
    assert_eq!(summary.self_contacts, 0);
}

#[test]
fn ssm_protective_distance_follows_the_documented_formula() {
    let p = SsmParams::default();
    assert_eq!(
        (p.human_speed, p.reaction_time, p.stopping_time),
        (1.6, 0.1, 0.3)
    );
    // 1.6 (0.1 + 0.3) + 0.5 * 0.1 + 0.5 * 0.5 * 0.3 + 0 + 0.05 + 0.01
    let sp = protective_distance(&p, 0.5, 1.6);
    assert!((sp - 0.825).abs() < 1e-12, "{sp}");
    // Moving away counts as zero robot speed.
    assert!((protective_distance(&p, -1.0, 1.6) - (0.64 + 0.06)).abs() < 1e-12);
}

#[test]
fn the_monitor_flags_ssm_violations_near_the_human() {
    let (mut world, path) = swing_world(-30f64.to_radians(), 2.0, false);
    let mut monitor = Monitor::new(&world, SsmParams::default());
    let summary = run_replay(&mut world, &mut monitor, &path, 2.5, None).unwrap();
    // Clearance ~0.08 m is far below S_p >= 0.7 m: a violation while the
    // arm moves...
    assert!(summary.ssm_violation_ticks > 0);
    assert!(summary.ssm_violation_ticks <= summary.robot_moving_ticks);
    // ...and none once it holds still (ISO/TS 15066 asks the robot to be
    // stopped within S_p), though the margin is still negative.
    assert!(summary.robot_moving_ticks < summary.ticks);
    let last = monitor.last().unwrap();
    assert!(!last.ssm.violated && last.ssm.margin < 0.0);
    assert!(last.robot_speed < 1e-6);
    // Holding still: no speed toward the human.
    assert!(
        last.speed_toward_human < 1e-6,
        "{}",
        last.speed_toward_human
    );
}

fn panda() -> RobotModel {
    load(root().join("robots/panda_like.urdf"))
}

const PANDA_READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

#[test]
fn gravity_compensated_motors_hold_the_arm() {
    for (m, q) in [
        (panda(), PANDA_READY.to_vec()),
        (
            load(root().join("robots/ur5e_like.urdf")),
            vec![0.0, -1.57, 1.2, -1.2, -1.57, 0.0],
        ),
    ] {
        let mut world = World::new(&m, &q, vec![], vec![], WorldConfig::default()).unwrap();
        for _ in 0..500 {
            world.step().unwrap();
        }
        let got = world.joint_positions();
        for (a, b) in got.iter().zip(&q) {
            assert!((a - b).abs() < 2e-3, "{}: {got:?} vs {q:?}", m.name);
        }
        // Holding takes real torque against gravity, and it is within the limits.
        let tau = world.gravity_torques(&got);
        assert!(tau.iter().any(|t| t.abs() > 1.0), "{tau:?}");
        for (d, t) in tau.iter().enumerate() {
            assert!(
                t.abs() < m.joints[m.dof_joints[d]].effort,
                "{}: joint {d} needs {t}",
                m.name
            );
        }
    }
}

#[test]
fn motors_track_a_scripted_path_and_respect_effort_limits() {
    let m = panda();
    let mut target = PANDA_READY.to_vec();
    target[0] += 1.0;
    let path = JointPath::new(
        vec![0.0, 0.5],
        vec![PANDA_READY.to_vec(), target.clone()],
        7,
    )
    .unwrap();
    let run_with = |model: &RobotModel| {
        let mut world =
            World::new(model, &PANDA_READY, vec![], vec![], WorldConfig::default()).unwrap();
        let mut monitor = Monitor::new(&world, SsmParams::default());
        run_replay(&mut world, &mut monitor, &path, 0.6, None).unwrap();
        world.joint_positions()
    };
    let q = run_with(&m);
    assert!(
        (q[0] - target[0]).abs() < 0.03,
        "tracked to {} (target {})",
        q[0],
        target[0]
    );
    // A 0.5 N·m joint 1 cannot accelerate the arm through 1 rad in 0.5 s.
    let mut weak = m.clone();
    let j = weak.dof_joints[0];
    weak.joints[j].effort = 0.5;
    let q = run_with(&weak);
    assert!(
        (q[0] - target[0]).abs() > 0.3,
        "an effort-limited joint reached {}",
        q[0]
    );
}

#[test]
fn the_kinematic_mode_follows_the_command_within_velocity_limits() {
    let m = panda();
    let mut target = PANDA_READY.to_vec();
    target[0] = 2.0; // 2 rad at 2.175 rad/s takes at least 0.92 s
    let mut world = World::new(
        &m,
        &PANDA_READY,
        vec![],
        vec![],
        WorldConfig {
            mode: ArmMode::Kinematic,
            ..Default::default()
        },
    )
    .unwrap();
    world.set_command(&target, &[0.0; 7]).unwrap();
    for _ in 0..250 {
        world.step().unwrap();
    }
    let q = world.joint_positions();
    assert!((q[0] - 2.175 * 0.5).abs() < 1e-6, "{}", q[0]);
    for _ in 0..500 {
        world.step().unwrap();
    }
    assert!((world.joint_positions()[0] - 2.0).abs() < 1e-9);
    // Commands outside the limits are clamped.
    world
        .set_command(&[10.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0], &[0.0; 7])
        .unwrap();
    for _ in 0..2000 {
        world.step().unwrap();
    }
    assert!(world.within_limits(1e-9));
    assert!(world.set_command(&[0.0; 3], &[0.0; 3]).is_err());
}

fn walking_spec() -> ReplaySpec {
    ReplaySpec {
        robot: root().join("robots/panda_like.urdf"),
        package_paths: vec![],
        human: "synth:synth-walking:1".parse::<ReplayHuman>().unwrap(),
        data: None,
        placement: Placement {
            x: -1.5,
            y: -1.0,
            yaw: 0.0,
            time_offset: 0.0,
            rate: 1.0,
        },
        table: Some((root().join("robots/table.urdf"), [1.3, 0.0, 0.0])),
        path: Some(safehri::sim::bench::sweep_path(
            &PANDA_READY,
            &panda().dof_limits(),
            1.5,
        )),
        duration: 1.5,
        world: WorldConfig::default(),
        ssm: SsmParams::default(),
        record: None,
    }
}

#[test]
fn repeated_runs_give_identical_results() {
    let spec = walking_spec();
    let a = run(&spec).unwrap();
    let b = run(&spec).unwrap();
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    assert!(a.summary.ticks == 750 && a.summary.min_clearance.is_finite());
    let (_, mut w1) = build_world(&spec).unwrap();
    let (_, mut w2) = build_world(&spec).unwrap();
    for _ in 0..200 {
        w1.step().unwrap();
        w2.step().unwrap();
    }
    let (q1, q2) = (w1.joint_positions(), w2.joint_positions());
    assert!(q1.iter().zip(&q2).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn folding_an_arm_onto_itself_is_a_self_contact() {
    let arm = load(fixture("fold_arm.urdf"));
    // In both modes: Rapier does not make the arm collide with itself (the
    // motors reach the fold), and the monitor reports the contact.
    for mode in [ArmMode::Kinematic, ArmMode::Dynamic] {
        let config = WorldConfig {
            mode,
            ..Default::default()
        };
        let mut world = World::new(&arm, &[0.0, 0.0], vec![], vec![], config).unwrap();
        let mut monitor = Monitor::new(&world, SsmParams::default());
        // Neighbours (l1-l2, l2-l3) are never reported.
        assert_eq!(monitor.allowed_self_pairs(), 2);
        let path = JointPath::new(vec![0.0, 1.0], vec![vec![0.0, 0.0], vec![0.0, 2.9]], 2).unwrap();
        let summary = run_replay(&mut world, &mut monitor, &path, 1.2, None).unwrap();
        let q = world.joint_positions();
        assert!((q[1] - 2.9).abs() < 0.02, "{mode:?}: folded to {q:?}");
        let selfs: Vec<_> = summary
            .events
            .iter()
            .filter(|e| e.kind == ContactKind::SelfContact)
            .collect();
        assert_eq!(selfs.len(), 1, "{mode:?}: {:?}", summary.events);
        let mut pair = [selfs[0].a.as_str(), selfs[0].b.as_str()];
        pair.sort();
        assert_eq!(pair, ["l1", "l3"]);
        assert!(selfs[0].open, "the arm stays folded");
        assert!(summary.min_clearance.is_infinite() && summary.min_clearance_pair.is_none());
    }
}

#[test]
fn bench_world_writes_its_figures_beside_a_kinematic_peer() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("world.json");
    common::succeed(
        std::process::Command::new(env!("CARGO_BIN_EXE_safehri"))
            .current_dir(root())
            .args(["bench", "world", "--seconds", "0.5", "--json"])
            .arg(&json),
    );
    let v = common::read_json(&json);
    assert_eq!(v["mode"], "dynamic");
    assert_eq!(v["ticks"], 250);
    assert_eq!(v["peer"]["mode"], "kinematic");
    for key in ["ticks_per_s", "real_time_factor", "speed_vs_peer"] {
        assert!(v[key].as_f64().unwrap() > 0.0, "{key}: {v}");
    }
    // The arm starts on the sweep and follows it closely.
    assert!(v["tracking_rms_rad"].as_f64().unwrap() < 0.01, "{v}");
}

#[test]
fn the_replay_command_reports_contacts_and_writes_json_and_a_recording() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("path.csv");
    std::fs::write(&csv, "# time, swing\n0.0, -1.5708\n1.5, 1.5708\n").unwrap();
    let json = dir.path().join("report.json");
    let rrd = dir.path().join("replay.rrd");
    let out = super::common::succeed(
        std::process::Command::new(env!("CARGO_BIN_EXE_safehri"))
            .arg("replay")
            .arg("--robot")
            .arg(fixture("swing_arm.urdf"))
            .args([
                "--human",
                "stand",
                "--at",
                "0.6,0",
                "--yaw-deg",
                "180",
                "--mode",
                "kinematic",
                "--duration",
                "2",
            ])
            .arg("--path")
            .arg(&csv)
            .arg("--json")
            .arg(&json)
            .arg("--record")
            .arg(&rrd),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("minimum clearance") && stdout.contains("robot-human"),
        "{stdout}"
    );
    let v = super::common::read_json(&json);
    let events = v["summary"]["events"].as_array().unwrap();
    assert!(
        events
            .iter()
            .any(|e| e["kind"] == "robot_human" && e["a"] == "arm"),
        "{v}"
    );
    assert!(v["summary"]["min_clearance"].as_f64().unwrap() < 0.0);
    assert!(std::fs::metadata(&rrd).unwrap().len() > 1000);
    // Bad input: a clear message, a non-zero exit, no panic.
    for (args, needle) in [
        (vec!["--human", "walk"], "person 'walk'"),
        (vec!["--hold", "1,2,3"], "--hold"),
        (vec!["--mode", "ghost"], "ghost"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_safehri"))
            .arg("replay")
            .arg("--robot")
            .arg(fixture("swing_arm.urdf"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(needle) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "0.0, 1.0\n0.5, x\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_safehri"))
        .arg("replay")
        .arg("--robot")
        .arg(fixture("swing_arm.urdf"))
        .arg("--path")
        .arg(&bad)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("bad.csv:2"), "{err}");
}

#[cfg(unix)]
#[test]
fn printing_into_a_closed_pipe_ends_quietly() {
    // `safehri bench world | head` once panicked inside println!.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_safehri"))
        .current_dir(root())
        .args(["bench", "world", "--seconds", "0.2"])
        .stdout(writer)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(
        out.status.signal(),
        Some(13),
        "ended by SIGPIPE: {:?}",
        out.status
    );
}
