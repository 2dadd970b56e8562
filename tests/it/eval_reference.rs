//! Zero-velocity MPJPE on S11 against an independent numpy implementation
//! of the same definitions (tests/data/reference_mpjpe_S11.json): every
//! protocol, joint set and frame convention, to 1e-6 m (the acceptance bar
//! is 0.1 mm).

use safehri::motion::protocol::{DEFAULT_OBSERVED, DEFAULT_PREDICTED};
use safehri::motion::{FrameConvention, JointSet};
use safehri::predict::ZeroVelocity;
use safehri::predict::eval::{EvalConfig, evaluate};

use crate::common::{h36m, test_data};

#[test]
#[cfg_attr(
    not(h36m),
    ignore = "needs Human3.6M (SAFEHRI_DATA or ../shared/data/h36m)"
)]
fn zero_velocity_matches_the_numpy_reference() {
    let data = h36m();
    let reference = test_data("reference_mpjpe_S11.json");
    let horizons: Vec<u32> = reference["horizons_ms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h.as_u64().unwrap() as u32)
        .collect();
    let results = reference["results"].as_array().unwrap();
    assert_eq!(results.len(), 12);
    for r in results {
        let protocol = r["protocol"].as_str().unwrap().parse().unwrap();
        let joints: JointSet = r["joints"].to_string().parse().unwrap();
        let frame: FrameConvention = r["frame"].as_str().unwrap().parse().unwrap();
        let config = EvalConfig {
            subject: "S11".into(),
            actions: safehri::motion::ACTIONS
                .iter()
                .map(|s| s.to_string())
                .collect(),
            protocol,
            joints,
            frame,
            horizons_ms: horizons.clone(),
            observed: DEFAULT_OBSERVED,
            predicted: DEFAULT_PREDICTED,
            samples: 1,
            seed: 0,
            sensor: Default::default(),
        };
        let report = evaluate(&data, &ZeroVelocity, &config).unwrap();
        let label = format!("{protocol} J{} {frame}", joints.len());
        let expected_actions = r["per_action"].as_object().unwrap();
        assert_eq!(
            report.per_action.0.len(),
            expected_actions.len(),
            "{label}: actions"
        );
        for (action, got) in &report.per_action.0 {
            let want = expected_actions[action].as_array().unwrap();
            for (g, w) in got.iter().zip(want) {
                let w = w.as_f64().unwrap();
                assert!((g - w).abs() < 1e-6, "{label} {action}: {g} vs numpy {w}");
            }
        }
        for (g, w) in report.mean.iter().zip(r["mean"].as_array().unwrap()) {
            assert!(
                (g - w.as_f64().unwrap()).abs() < 1e-6,
                "{label} mean: {g} vs {w}"
            );
        }
        let skipped: Vec<String> = r["skipped"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap().to_string())
            .collect();
        assert_eq!(report.skipped, skipped, "{label}: skipped");
    }
}
