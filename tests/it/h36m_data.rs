//! Facts about the real Human3.6M files: bone lengths, static and
//! coincident joints, plausible walking speeds in the global convention.

use rayon::prelude::*;
use safehri::motion::h36m::H36mSequence;
use safehri::motion::skeleton::{COINCIDENT, JOINT_COUNT, PARENTS, STATIC_IN_LOCAL, bone_length_m};
use safehri::motion::{FrameConvention, Motion};

use crate::common::{h36m, test_data};

fn max_bone_error(m: &Motion) -> f64 {
    let mut worst = 0.0_f64;
    for t in 0..m.frames() {
        let f = m.frame(t);
        for j in 1..JOINT_COUNT {
            let d = (f[j] - f[PARENTS[j] as usize]).norm();
            worst = worst.max((d - bone_length_m(j)).abs());
        }
    }
    worst
}

#[test]
#[cfg_attr(
    not(h36m),
    ignore = "needs Human3.6M (SAFEHRI_DATA or ../shared/data/h36m)"
)]
fn every_bone_keeps_its_length_in_every_frame_of_every_file() {
    let data = h36m();
    let files = data.all_files().unwrap();
    assert!(
        files.len() > 100,
        "expected the whole data set, found {} files",
        files.len()
    );
    let worst: f64 = files
        .par_iter()
        .map(|f| {
            let seq = H36mSequence::read(f).unwrap();
            let local = max_bone_error(&seq.motion(FrameConvention::Local));
            let global = max_bone_error(&seq.motion(FrameConvention::Global));
            local.max(global)
        })
        .reduce(|| 0.0, f64::max);
    assert!(worst < 1e-9, "bone length drifts by {worst} m");
}

#[test]
#[cfg_attr(
    not(h36m),
    ignore = "needs Human3.6M (SAFEHRI_DATA or ../shared/data/h36m)"
)]
fn static_and_coincident_joints_hold() {
    let data = h36m();
    for action in ["walking", "eating", "sitting", "greeting"] {
        let seq = data.read("S11", action, 1).unwrap();
        let local = seq.motion(FrameConvention::Local);
        let first = local.frame(0).to_vec();
        for t in 0..local.frames() {
            let f = local.frame(t);
            for &j in &STATIC_IN_LOCAL {
                assert!(
                    (f[j] - first[j]).norm() < 1e-12,
                    "{action}: joint {j} moved at frame {t}"
                );
            }
        }
        for m in [&local, &seq.motion(FrameConvention::Global)] {
            for t in 0..m.frames() {
                let f = m.frame(t);
                for &(a, b) in &COINCIDENT {
                    assert!(
                        (f[a] - f[b]).norm() < 1e-9,
                        "{action}: joints {a} and {b} apart at frame {t}"
                    );
                }
            }
        }
    }
}

/// Mean horizontal speed of the root, m/s, at 25 fps.
fn root_speed(m: &Motion) -> f64 {
    let n = m.frames();
    (1..n)
        .map(|t| (m.frame(t)[0] - m.frame(t - 1)[0]).xy().norm() * 25.0)
        .sum::<f64>()
        / (n - 1) as f64
}

#[test]
#[cfg_attr(
    not(h36m),
    ignore = "needs Human3.6M (SAFEHRI_DATA or ../shared/data/h36m)"
)]
fn global_walking_has_plausible_speeds() {
    let data = h36m();
    let reference = test_data("reference_mpjpe_S11.json");
    let numpy = reference["sanity"]["global_mean_horizontal_root_speed_mps"]
        .as_object()
        .unwrap();
    for sub in [1, 2] {
        let m = data
            .read("S11", "walking", sub)
            .unwrap()
            .motion(FrameConvention::Global);
        let v = root_speed(&m);
        let want = numpy[&format!("walking_{sub}")].as_f64().unwrap();
        assert!(
            (v - want).abs() < 1e-9,
            "S11 walking_{sub}: {v} vs numpy {want}"
        );
    }
    // Every subject's walking is a walk (0.5 - 2 m/s); local motion does not travel.
    for subject in ["S1", "S6", "S7", "S8", "S9", "S11"] {
        for sub in [1, 2] {
            let Ok(seq) = data.read(subject, "walking", sub) else {
                continue;
            };
            let v = root_speed(&seq.motion(FrameConvention::Global));
            assert!((0.5..2.0).contains(&v), "{subject} walking_{sub}: {v} m/s");
            assert!(root_speed(&seq.motion(FrameConvention::Local)) < 1e-12);
        }
    }
    // Standing-still actions are much slower than walking.
    let sitting = data
        .read("S11", "sitting", 1)
        .unwrap()
        .motion(FrameConvention::Global);
    assert!(
        root_speed(&sitting) < 0.3,
        "sitting moves at {} m/s",
        root_speed(&sitting)
    );
}

#[test]
#[cfg_attr(
    not(h36m),
    ignore = "needs Human3.6M (SAFEHRI_DATA or ../shared/data/h36m)"
)]
fn people_stand_upright_in_the_world_frame() {
    let data = h36m();
    let m = data
        .read("S11", "walking", 1)
        .unwrap()
        .motion(FrameConvention::Local);
    // Z is up: the head is above the hips and the feet below them.
    for t in (0..m.frames()).step_by(50) {
        let f = m.frame(t);
        assert!(f[15].z - f[0].z > 0.5, "frame {t}: head not above hips");
        assert!(f[0].z - f[3].z > 0.6, "frame {t}: ankle not below hips");
    }
}
