//! The 22-joint models of the literature's benchmark: root-relative only,
//! trained and predicting on their 22 joints, and scored over the 32 as the
//! published figures are (duplicates from their twins, static joints from
//! the truth), with UMD and OMS deciding on the model's own joints.

use safehri::motion::synth::SyntheticSet;
use safehri::motion::{FrameConvention, JointSet, MotionSource};
use safehri::predict::eval::{EvalConfig, evaluate};
use safehri::predict::fmp::config::{ModelKind, NetConfig};
use safehri::predict::fmp::training::train;
use safehri::predict::uq_eval::{CollectConfig, collect};
use safehri::predict::{PredictRequest, Predictor};

#[test]
fn a_22_joint_model_must_be_root_relative() {
    let mut net = NetConfig::new(ModelKind::Fmp, 16);
    net.joints = JointSet::J22;
    let e = net.validate().unwrap_err();
    assert!(e.contains("frame = local") && e.contains("global"), "{e}");
    net.frame = FrameConvention::Local;
    net.validate().unwrap();
    net.joints = JointSet::J32;
    let e = net.validate().unwrap_err();
    assert!(e.contains("train on 22"), "{e}");
}

/// A tiny root-relative 22-joint FMP trained on the synthetic set.
fn tiny_j22(dir: &std::path::Path) -> safehri::predict::fmp::LearnedPredictor {
    let mut c = super::predict_training::tiny(ModelKind::Fmp, dir.into());
    c.net.frame = FrameConvention::Local;
    c.net.joints = JointSet::J22;
    train(&SyntheticSet, &c).unwrap();
    safehri::predict::registry::load_learned(dir).unwrap()
}

fn eval_config(joints: JointSet) -> EvalConfig {
    EvalConfig {
        subject: "S11".into(),
        actions: vec!["synth-walking".into()],
        protocol: safehri::motion::protocol::Protocol::Srnn8,
        joints,
        frame: FrameConvention::Local,
        horizons_ms: vec![80, 240],
        observed: 12,
        predicted: 6,
        samples: 4,
        seed: 3,
        sensor: Default::default(),
    }
}

#[test]
fn a_22_joint_model_predicts_its_joints_and_is_scored_over_the_32() {
    let dir = tempfile::tempdir().unwrap();
    let p = tiny_j22(dir.path());
    assert_eq!(p.joint_set(), Some(JointSet::J22));
    assert_eq!(p.meta().norm.mean.len(), 9 * 22);

    // It sees and predicts 22 joints, and refuses the 17.
    let full = SyntheticSet
        .load("S11", "synth-walking", 1, FrameConvention::Local)
        .unwrap();
    let req = PredictRequest {
        frames: 6,
        samples: 3,
        seed: 1,
    };
    let pred = p
        .predict(&full.slice(0..12).select(JointSet::J22), &req)
        .unwrap();
    assert_eq!((pred.len(), pred.samples[0].joints()), (3, 22));
    let e = p
        .predict(&full.slice(0..12).select(JointSet::J17), &req)
        .unwrap_err()
        .to_string();
    assert!(e.contains("22-joint set") && e.contains("17 joints"), "{e}");

    // Scored over its 22, over the 32, and refused on the 17.
    let r22 = evaluate(&SyntheticSet, &p, &eval_config(JointSet::J22)).unwrap();
    let r32 = evaluate(&SyntheticSet, &p, &eval_config(JointSet::J32)).unwrap();
    assert_eq!((r22.joints, r32.joints), (22, 32));
    // The 32 hold the 22 once each, 6 copies of predicted joints and 4
    // static joints from the truth (no error): 32·e32 ≥ 22·e22.
    for (a, b) in r22.mean.iter().zip(&r32.mean) {
        assert!(*a > 0.0 && *b > 0.0 && a != b, "22: {a}, 32: {b}");
        assert!(32.0 * b >= 22.0 * a - 1e-12, "22: {a}, 32: {b}");
    }
    let e = evaluate(&SyntheticSet, &p, &eval_config(JointSet::J17))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("22-joint set") && e.contains("--joints 32"),
        "{e}"
    );

    // The records of --umd / --oms score the same errors over the 32.
    let cfg = eval_config(JointSet::J32);
    let collect_cfg = CollectConfig {
        subjects: vec![cfg.subject.clone()],
        actions: cfg.actions.clone(),
        protocol: cfg.protocol,
        frame: cfg.frame,
        joints: cfg.joints,
        observed: cfg.observed,
        predicted: cfg.predicted,
        samples: cfg.samples,
        seed: cfg.seed,
        oms: p.meta().oms,
        sensor: Default::default(),
        umd: Default::default(),
    };
    let (records, _) = collect(&SyntheticSet, &p, &collect_cfg).unwrap();
    let mean_at =
        |k: usize| records.iter().map(|r| r.err_mean[k]).sum::<f64>() / records.len() as f64;
    for (i, k) in [1usize, 5].into_iter().enumerate() {
        assert!(
            (mean_at(k) - r32.mean[i]).abs() < 1e-9,
            "records {} against eval {}",
            mean_at(k),
            r32.mean[i]
        );
    }
    // σ's coverage is counted over the model's own 22 joints.
    assert_eq!(records[0].coords, (6 * 22 * 3) as u32);
}

#[test]
fn calibrating_a_22_joint_model_root_relatively_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = tiny_j22(dir.path());
    let mut cfg = safehri::predict::umd::CalibrateConfig {
        subjects: vec!["S1".into()],
        actions: vec!["synth-walking".into()],
        frame: FrameConvention::Local,
        observed: 12,
        predicted: 6,
        stride: 25,
        max_windows: 8,
        samples: 4,
        seed: 0,
        quantile: 0.95,
        sensor: Default::default(),
        root_relative: true,
        conformal_noises_m: vec![],
    };
    let e = safehri::predict::umd::calibrate(&SyntheticSet, &p, &cfg)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--reduction global") && e.contains("22-joint"),
        "{e}"
    );
    cfg.root_relative = false;
    let c = safehri::predict::umd::calibrate(&SyntheticSet, &p, &cfg).unwrap();
    assert!(c.umd.threshold > 0.0, "{}", c.umd.threshold);
}

/// Zero-velocity as a 22-joint model would give it.
struct ZeroVelocity22;

impl Predictor for ZeroVelocity22 {
    fn name(&self) -> String {
        "zero-velocity-22".into()
    }
    fn joint_set(&self) -> Option<JointSet> {
        Some(JointSet::J22)
    }
    fn predict(
        &self,
        observed: &safehri::motion::Motion,
        request: &PredictRequest,
    ) -> Result<safehri::predict::Prediction, safehri::predict::PredictError> {
        assert_eq!(observed.joints(), 22, "it sees the 22 joints");
        safehri::predict::baselines::ZeroVelocity.predict(observed, request)
    }
}

#[test]
fn completing_22_to_32_is_the_published_rule() {
    // Root-relative, the static joints never move and the duplicates sit on
    // their twins: zero-velocity over 22 joints completed to the 32 scores
    // what zero-velocity over the 32 does (to float rounding of the
    // synthetic skeleton's FK, ~1e-8 m).
    let cfg = eval_config(JointSet::J32);
    let completed = evaluate(&SyntheticSet, &ZeroVelocity22, &cfg).unwrap();
    let direct = evaluate(
        &SyntheticSet,
        &safehri::predict::baselines::ZeroVelocity,
        &cfg,
    )
    .unwrap();
    assert_eq!(completed.joints, 32);
    for (a, b) in completed.mean.iter().zip(&direct.mean) {
        assert!(
            *a > 0.0 && (a - b).abs() < 1e-7,
            "completed {a}, direct {b}"
        );
    }
}
