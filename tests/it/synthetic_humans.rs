//! Synthetic humans: deterministic, exact bone lengths, plausible motion.

use safehri::motion::skeleton::{COINCIDENT, JOINT_COUNT, PARENTS, bone_length_m};
use safehri::motion::synth::{Arm, SYNTHETIC_ACTIONS, SynthAction, SynthScript, SyntheticSet};
use safehri::motion::{FrameConvention, MotionSource};

#[test]
fn every_synthetic_sequence_is_deterministic_with_exact_bones() {
    for action in SYNTHETIC_ACTIONS {
        for sub in [1, 2] {
            let a = SyntheticSet
                .load("x", action, sub, FrameConvention::Global)
                .unwrap();
            let b = SyntheticSet
                .load("x", action, sub, FrameConvention::Global)
                .unwrap();
            assert_eq!(a, b, "{action}_{sub} differs between runs");
            assert!(
                a.frames() > 25 * 30,
                "{action}_{sub}: only {} frames",
                a.frames()
            );
            for t in 0..a.frames() {
                let f = a.frame(t);
                for j in 1..JOINT_COUNT {
                    let d = (f[j] - f[PARENTS[j] as usize]).norm();
                    assert!(
                        (d - bone_length_m(j)).abs() < 1e-12,
                        "{action}_{sub} frame {t} joint {j}"
                    );
                }
                for &(x, y) in &COINCIDENT {
                    assert!((f[x] - f[y]).norm() < 1e-12);
                }
                let lowest = f.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
                assert!(
                    lowest.abs() < 1e-12,
                    "{action}_{sub}: feet off the floor at frame {t}"
                );
            }
        }
    }
}

#[test]
fn a_walk_reaches_its_waypoint_at_a_walking_speed() {
    let script = SynthScript {
        start: [0.0, 0.0],
        heading_deg: 0.0,
        actions: vec![SynthAction::Walk {
            waypoints: vec![[5.0, 0.0]],
            speed: 1.2,
        }],
    };
    let m = script.generate().unwrap();
    let end = m.frame(m.frames() - 1)[0];
    assert!(
        (end.xy() - nalgebra::Vector2::new(5.0, 0.0)).norm() < 0.1,
        "ended at {end}"
    );
    let seconds = m.frames() as f64 / 25.0;
    let mean_speed = 5.0 / seconds;
    assert!((0.7..1.2).contains(&mean_speed), "mean speed {mean_speed}");
    // The legs alternate: the ankles pass each other several times.
    let sign = |t: usize| (m.frame(t)[3].x - m.frame(t)[8].x).signum();
    let crossings = (1..m.frames()).filter(|&t| sign(t) != sign(t - 1)).count();
    assert!(crossings >= 6, "only {crossings} ankle crossings");
}

#[test]
fn a_reach_brings_the_hand_to_the_target() {
    let target = [0.4, -0.15, 1.2];
    let script = SynthScript {
        start: [0.0, 0.0],
        heading_deg: 0.0,
        actions: vec![SynthAction::Reach {
            arm: Arm::Right,
            target,
            seconds: 2.0,
        }],
    };
    let m = script.generate().unwrap();
    let closest = (0..m.frames())
        .map(|t| (m.frame(t)[27] - nalgebra::Vector3::from(target)).norm())
        .fold(f64::INFINITY, f64::min);
    assert!(
        closest < 0.03,
        "right wrist got within {closest} m of the target"
    );
    // And back: the last frame is the rest pose.
    let first = m.frame(0)[27];
    assert!((m.frame(m.frames() - 1)[27] - first).norm() < 1e-6);
}

#[test]
fn bad_scripts_are_rejected() {
    let script = SynthScript {
        start: [0.0, f64::NAN],
        heading_deg: 0.0,
        actions: vec![SynthAction::Stand {
            seconds: 1.0,
            sway: 0.0,
        }],
    };
    assert!(script.generate().is_err());
    let script = SynthScript {
        start: [0.0, 0.0],
        heading_deg: 0.0,
        actions: vec![SynthAction::Walk {
            waypoints: vec![[1.0, 1.0]],
            speed: -1.0,
        }],
    };
    let err = script.generate().unwrap_err().to_string();
    assert!(err.contains("actions[0].speed = -1"), "{err}");
}

/// A script of one action, refused with `expected` in its message.
fn refused(action: SynthAction, expected: &str) {
    let script = SynthScript {
        start: [0.0, 0.0],
        heading_deg: 0.0,
        actions: vec![action],
    };
    let err = script.validate().unwrap_err().to_string();
    assert!(err.contains(expected), "{err}");
    // Generating validates first: nothing is allocated for a bad script.
    assert!(script.generate().is_err());
}

#[test]
fn huge_durations_are_refused_before_any_frame_is_made() {
    for seconds in [1e20, 1e308, 4294967297.0, f64::INFINITY] {
        let range = "expected seconds in (0, 3600]";
        refused(
            SynthAction::Stand { seconds, sway: 0.0 },
            &format!(
                "actions[0].seconds = {}",
                safehri::motion::synth::bounds::short(seconds)
            ),
        );
        refused(
            SynthAction::Turn {
                degrees: 90.0,
                seconds,
            },
            range,
        );
        refused(
            SynthAction::Reach {
                arm: Arm::Left,
                target: [0.5, 0.0, 1.0],
                seconds,
            },
            range,
        );
    }
}

#[test]
fn far_waypoints_and_targets_are_refused() {
    refused(
        SynthAction::Walk {
            waypoints: vec![[1.0, 0.0], [4294967297.0, 0.0]],
            speed: 1.0,
        },
        "actions[0].waypoints[1][0] = 4294967297: expected metres in [-100, 100]",
    );
    refused(
        SynthAction::Reach {
            arm: Arm::Right,
            target: [0.5, 0.0, 1e308],
            seconds: 1.0,
        },
        "actions[0].target[2] = 1e308",
    );
    let script = SynthScript {
        start: [-1e20, 0.0],
        heading_deg: 0.0,
        actions: vec![SynthAction::Stand {
            seconds: 1.0,
            sway: 0.0,
        }],
    };
    let err = script.validate().unwrap_err().to_string();
    assert!(err.contains("start[0] = -1e20"), "{err}");
}

#[test]
fn speeds_angles_and_sways_have_ranges() {
    refused(
        SynthAction::Walk {
            waypoints: vec![[1.0, 0.0]],
            speed: 1e-300,
        },
        "speed = 1e-300: expected m/s in [0.1, 3]",
    );
    refused(
        SynthAction::Turn {
            degrees: 1e308,
            seconds: 1.0,
        },
        "degrees = 1e308: expected degrees in [-360, 360]",
    );
    refused(
        SynthAction::Stand {
            seconds: 1.0,
            sway: 0.2,
        },
        "sway = 0.2: expected metres in (-0.2, 0.2)",
    );
}

#[test]
fn a_script_longer_than_an_hour_is_refused() {
    // Each action is in range; together they last 2 hours.
    let script = SynthScript {
        start: [0.0, 0.0],
        heading_deg: 0.0,
        actions: vec![
            SynthAction::Stand {
                seconds: 3600.0,
                sway: 0.0,
            };
            2
        ],
    };
    let err = script.validate().unwrap_err().to_string();
    assert!(err.contains("lasts about 7200 s"), "{err}");
    // Walking there and back along 100 m at 0.1 m/s: 2000 s each way.
    let walk = |x: f64| SynthAction::Walk {
        waypoints: vec![[x, 0.0]],
        speed: 0.1,
    };
    let script = SynthScript {
        start: [-100.0, 0.0],
        heading_deg: 0.0,
        actions: vec![walk(100.0), walk(-100.0)],
    };
    let err = script.validate().unwrap_err().to_string();
    assert!(err.contains("lasts about 4000 s"), "{err}");
}

#[test]
fn unknown_script_keys_are_refused() {
    let err = toml::from_str::<SynthScript>(
        r#"start = [0.0, 0.0]
heading_deg = 0.0
actions = [{ kind = "walk", waypoints = [[1.0, 0.0]], speed = 1.0, sped = 2.0 }]"#,
    )
    .unwrap_err();
    assert!(err.message().contains("sped"), "{err}");
    let err = toml::from_str::<SynthScript>(
        "start = [0.0, 0.0]\nheading = 0.0\nheading_deg = 0.0\nactions = []",
    )
    .unwrap_err();
    assert!(err.message().contains("heading"), "{err}");
}

#[test]
fn local_synthetic_motion_keeps_the_root_still() {
    let m = SyntheticSet
        .load("x", "synth-walking", 1, FrameConvention::Local)
        .unwrap();
    for t in 0..m.frames() {
        assert!(m.frame(t)[0].norm() < 1e-12);
    }
}
