//! What each condition hands the planner: the UMD gate and the configured
//! fallbacks, condition names, and learned conditions without their model.

use std::sync::Arc;

use nalgebra::Vector3;

use safehri::motion::Motion;
use safehri::plan::{
    DEFAULT_WAYPOINTS, DT, Fallback, PlanInput, PlanSource, Planner, PlannerConfig, RobotState,
};
use safehri::predict::oms::OmsConfig;
use safehri::predict::{PredictError, PredictRequest, Prediction, Predictor, Selector};
use safehri::scenario::condition::{Condition, Forecaster};

use super::plan::{panda, standing, start_goal};

#[test]
fn a_umd_rejection_triggers_the_configured_fallback() {
    let robot = panda();
    let (a, b) = start_goal();
    let observed = standing(1.5, 0.0, 10);
    let future = standing(1.5, 0.0, 50);
    // A σ small enough that T* covers the whole horizon.
    let prediction = Prediction {
        sigma: Some(vec![vec![Vector3::new(1e-4, 1e-4, 1e-4); 50 * 17]]),
        ..Prediction::deterministic(future)
    };
    let state = RobotState {
        q: a.clone(),
        qd: vec![0.0; 7],
        time: 0.0,
    };
    for (fallback, source) in [
        (Fallback::ProtectiveStop, PlanSource::ProtectiveStop),
        (Fallback::SlowDown { factor: 0.3 }, PlanSource::SlowDown),
        (
            Fallback::ReactiveInflated { inflation: 0.3 },
            PlanSource::ReactiveInflated,
        ),
        (
            Fallback::ConstantVelocity { inflation: 0.1 },
            PlanSource::ConstantVelocityFallback,
        ),
    ] {
        let config = PlannerConfig {
            fallback,
            ..Default::default()
        };
        let mut planner = Planner::new(robot.clone(), config).unwrap();
        let rejected = condition_input(
            Condition::BnnOms,
            &observed,
            Some(&prediction),
            None,
            false,
            fallback,
        );
        let out = planner.plan(&state, &b, &rejected);
        assert!(out.umd_rejected);
        assert_eq!(
            out.plan.source, source,
            "{fallback:?}: {:?}",
            out.fallback_reason
        );
        if let Fallback::SlowDown { factor } = fallback {
            for w in out.plan.q.windows(2) {
                for ((b, a), limit) in w[1].iter().zip(&w[0]).zip(&robot.limits.velocity) {
                    let v = (b - a).abs() / DT;
                    assert!(v <= factor * limit + 1e-6);
                }
            }
        }
        // Accepted: the primary plan.
        let accepted = condition_input(
            Condition::BnnOms,
            &observed,
            Some(&prediction),
            None,
            true,
            fallback,
        );
        let out = planner.plan(&state, &b, &accepted);
        assert!(!out.umd_rejected);
        assert_eq!(
            out.plan.source,
            PlanSource::Optimised,
            "{:?}",
            out.fallback_reason
        );
    }
    assert!(
        Planner::new(
            robot,
            PlannerConfig {
                fallback: Fallback::SlowDown { factor: 0.0 },
                ..Default::default()
            }
        )
        .is_err()
    );
}

#[test]
fn conditions_parse_and_missing_inputs_are_errors() {
    for c in Condition::ALL {
        assert_eq!(c.as_str().parse::<Condition>().unwrap(), c);
    }
    let err = "bnn".parse::<Condition>().unwrap_err();
    assert!(err.contains("bnn-oms"), "{err}");
    // A learned condition without its model is an error naming it.
    let observed = standing(1.2, 0.0, 10);
    let forecaster = Forecaster::new(Condition::BnnOms, None, 8, None, 50, Fallback::default());
    let e = forecaster
        .forecast(Some(&observed), |_| observed.clone(), 0)
        .err()
        .expect("bnn-oms without a model");
    assert!(e.to_string().contains("bnn-oms"), "{e}");
}

/// A predictor that returns a fixed prediction (a stand-in for a learned model).
struct Fixed(Prediction);

impl Predictor for Fixed {
    fn name(&self) -> String {
        "fixed".into()
    }
    fn predict(&self, _: &Motion, _: &PredictRequest) -> Result<Prediction, PredictError> {
        Ok(self.0.clone())
    }
}

/// What `condition` hands the planner for `observed`: `prediction` stands
/// in for its learned model, the UMD accepts (`accept`) or rejects
/// everything, `truth` is the oracle's future.
pub(crate) fn condition_input(
    condition: Condition,
    observed: &Motion,
    prediction: Option<&Prediction>,
    truth: Option<&Motion>,
    accept: bool,
    fallback: Fallback,
) -> PlanInput {
    let model = prediction.map(|p| Arc::new(Fixed(p.clone())) as Arc<dyn Predictor>);
    let selector = Selector {
        umd_threshold: if accept {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        },
        umd: Default::default(),
        oms: OmsConfig::default(),
    };
    let forecaster = Forecaster::new(
        condition,
        model,
        1,
        Some(selector),
        DEFAULT_WAYPOINTS,
        fallback,
    );
    let future = |_| truth.cloned().unwrap_or_else(|| observed.clone());
    forecaster
        .forecast(Some(observed), future, 0)
        .unwrap_or_else(|e| panic!("{condition}: {e}"))
        .input
}
