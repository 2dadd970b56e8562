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
        .forecast(std::slice::from_ref(&observed), |_, _| observed.clone(), 0)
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
        conformal: None,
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
    let future = |_, _| truth.cloned().unwrap_or_else(|| observed.clone());
    forecaster
        .forecast(std::slice::from_ref(observed), future, 0)
        .unwrap_or_else(|e| panic!("{condition}: {e}"))
        .input
}

/// A person of 17 joints walking along +x at `speed` m/s: 48 observed
/// frames ending at time `end_s` (frame k at `end_s − (47 − k) / 25`).
fn walker(speed: f64, end_s: f64) -> Motion {
    let positions = (0..48)
        .flat_map(|k| {
            let t = end_s - (47 - k) as f64 / 25.0;
            (0..17).map(move |j| Vector3::new(1.0 + speed * t, 0.1 * j as f64, 1.0))
        })
        .collect();
    Motion::new(17, positions)
}

#[test]
fn a_latency_is_compensated_by_forecasting_from_the_observations_time() {
    // Observed 0.2 s late (5 frames): the sensor's last frame is at −0.2 s.
    let observed = walker(1.0, -0.2);
    for (condition, model) in [
        (Condition::ConstantVelocity, None),
        (
            Condition::BnnMean,
            // A model that continues at 1 m/s from the last observed frame.
            Some(Arc::new(Fixed(Prediction::deterministic(Motion::new(
                17,
                (1..=55)
                    .flat_map(|k| {
                        let t = -0.2 + k as f64 / 25.0;
                        (0..17).map(move |j| Vector3::new(1.0 + t, 0.1 * j as f64, 1.0))
                    })
                    .collect(),
            )))) as Arc<dyn Predictor>),
        ),
    ] {
        let forecast = |lag: usize| {
            let f = Forecaster::new(condition, model.clone(), 1, None, 50, Fallback::default())
                .with_latency_frames(lag);
            let out = f
                .forecast(std::slice::from_ref(&observed), |_, _| observed.clone(), 0)
                .unwrap();
            out.input.forecasts.unwrap().remove(0)
        };
        // Compensated: frame f of the forecast is at (f + 1) / 25 s from now,
        // where the person is at x = 1 + (f + 1) / 25; the current pose is
        // where the person is now.
        let now = forecast(5);
        assert_eq!(now.poses.len(), 50, "{condition}");
        for (f, pose) in now.poses.iter().enumerate() {
            let x = 1.0 + (f + 1) as f64 / 25.0;
            assert!(
                (pose[0].x - x).abs() < 1e-9,
                "{condition} frame {f}: {}",
                pose[0].x
            );
        }
        assert!((now.current[0].x - 1.0).abs() < 1e-9, "{condition}");
        // Uncompensated, the obstacles lag 0.2 s (0.2 m) behind.
        let late = forecast(0);
        assert!(
            (late.poses[0][0].x - (0.8 + 0.04)).abs() < 1e-9,
            "{condition}"
        );
    }
}

#[test]
fn a_conformal_selector_inflates_by_its_factors_and_takes_t_star_from_their_radii() {
    use safehri::plan::obstacles::PredictedObstacles;
    let observed = standing(1.5, 0.0, 10);
    let future = standing(1.5, 0.0, 50);
    // σ of 2 cm per coordinate: |σ| = 3.46 cm per joint.
    let sigma = 0.02;
    let prediction = Prediction {
        sigma: Some(vec![vec![Vector3::new(sigma, sigma, sigma); 50 * 17]]),
        ..Prediction::deterministic(future)
    };
    // Factors growing from 1 to 10.8 per frame (0.2 a frame).
    let factors: Arc<[f64]> = (0..50).map(|k| 1.0 + 0.2 * k as f64).collect();
    let forecast = |conformal: Option<Arc<[f64]>>| {
        let selector = Selector {
            umd_threshold: f64::INFINITY,
            umd: Default::default(),
            oms: OmsConfig::default(),
            conformal,
        };
        Forecaster::new(
            Condition::BnnOms,
            Some(Arc::new(Fixed(prediction.clone())) as Arc<dyn Predictor>),
            1,
            Some(selector),
            DEFAULT_WAYPOINTS,
            Fallback::default(),
        )
        .forecast(std::slice::from_ref(&observed), |_, _| observed.clone(), 0)
        .unwrap()
    };
    let gaussian = forecast(None);
    let conformal = forecast(Some(factors.clone()));
    let joint = sigma * 3f64.sqrt();
    // T*: the longest run with factor · |σ| < e_max = 0.2 m: factor < 5.77,
    // frames 0..=23; λσ (1.28 · 3.46 cm) trusts all 50.
    let t_star = |f: &safehri::scenario::condition::ConditionForecast| {
        f.people[0].selection.unwrap().pick.trustworthy_frames
    };
    assert_eq!(t_star(&gaussian), 50);
    let expected = factors.iter().take_while(|f| *f * joint < 0.2).count();
    assert_eq!(t_star(&conformal), expected);
    assert_eq!(expected, 24);
    let obstacles = |f: &safehri::scenario::condition::ConditionForecast| {
        let forecasts = f.input.forecasts.as_ref().unwrap();
        PredictedObstacles::build(forecasts, &Default::default(), DEFAULT_WAYPOINTS).unwrap()
    };
    let (g, c) = (obstacles(&gaussian), obstacles(&conformal));
    // Frame 10 (a trusted one): the torso grows by factor · |σ| over its body radius.
    let body = g.frames[10][1].radius - 1.28 * joint;
    assert!((c.frames[10][1].radius - body - factors[9] * joint).abs() < 1e-9);
    assert_eq!(c.trusted, expected);
}
