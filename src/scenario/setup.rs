//! What an episode's planning is set up from: the planner's configuration
//! and the condition's forecaster (its learned model, UMD selector and
//! conformal factors), with the warnings and errors their setup gives.

use std::sync::Arc;
use std::time::Duration;

use super::condition::{Condition, ForecastSource, Forecaster, ObstacleRule};
use super::error::{RunError, Source};
use super::runner::RunContext;
use super::spec::{Inflation, ScenarioSpec, UmdFallback};
use crate::motion::FPS;
use crate::plan::{Fallback, PlannerConfig};
use crate::predict::conformal;
use crate::predict::input::SensorModel;
use crate::predict::oms::OmsConfig;
use crate::predict::{Predictor, Selector};

/// The planner's configuration from the scenario's `planner` and
/// `predictor` tables, with the episode's λ.
pub(super) fn planner_config(spec: &ScenarioSpec, lambda: f64) -> Result<PlannerConfig, RunError> {
    let mut c = PlannerConfig {
        waypoints: spec.planner.waypoints,
        refine_with_qp: spec.planner.qp,
        ..Default::default()
    };
    c.obstacles.lambda = lambda;
    c.costs.margin = spec.planner.margin_m;
    c.qp.d_safe = spec.planner.margin_m;
    c.chomp.max_iterations = spec.planner.iterations;
    if let Some(m) = spec.planner.max_certified {
        c.qp.max_certified = Some(m);
    }
    c.chomp.time_budget = spec
        .planner
        .budget_ms
        .map(|ms| {
            Duration::try_from_secs_f64(ms / 1000.0).map_err(|e| {
                RunError::new(
                    Source::Planner,
                    &spec.label(),
                    format!("planner.budget_ms = {ms}: {e}"),
                )
            })
        })
        .transpose()?;
    c.fallback = match spec.predictor.umd_fallback {
        UmdFallback::ProtectiveStop => Fallback::ProtectiveStop,
        UmdFallback::SlowDown => Fallback::SlowDown { factor: 0.3 },
        UmdFallback::ReactiveInflated => Fallback::ReactiveInflated { inflation: 0.3 },
        UmdFallback::ConstantVelocity => Fallback::ConstantVelocity { inflation: 0.1 },
    };
    Ok(c)
}

/// The condition's forecaster, with the learned model and selector its
/// recipe needs, and the warnings its setup gives.
pub(super) fn forecaster(
    spec: &ScenarioSpec,
    condition: Condition,
    lambda: f64,
    fallback: Fallback,
    ctx: &RunContext,
) -> Result<(Forecaster, Vec<String>), RunError> {
    let mut warnings = Vec::new();
    let model_error = |problem: String| RunError::new(Source::Model, &spec.label(), problem);
    let recipe = condition.recipe();
    let path = match recipe.source {
        ForecastSource::DeterministicModel => Some(spec.predictor.seq2seq_path()),
        ForecastSource::BayesianModel => Some(spec.predictor.model_path()),
        _ => None,
    };
    let learned = path
        .as_ref()
        .map(|p| ctx.model(p).map_err(model_error))
        .transpose()?;
    // A root-relative model predicts poses, not where the person goes.
    if let (Some(p), Some(m)) = (&path, &learned)
        && m.meta().net.frame == crate::motion::FrameConvention::Local
    {
        return Err(model_error(format!(
            "{}: trained in the local frame (root-relative: it predicts poses, not where the person goes); \
             the runner needs a global-frame model (e.g. models/fmp-default)",
            p.display()
        )));
    }
    let selector = match (recipe.obstacles, &learned) {
        (ObstacleRule::GatedOmsSample, Some(m)) => {
            let umd = m.meta().umd.as_ref().ok_or_else(|| {
                model_error(format!(
                    "{}: the model has no UMD threshold; run `safehri calibrate` on it",
                    spec.predictor.model_path().display()
                ))
            })?;
            // D is a mean over predicted frames: a threshold calibrated over
            // another horizon means something else.
            if let Some(frames) = umd.frames
                && frames != spec.planner.waypoints
            {
                return Err(model_error(format!(
                    "{}: its UMD threshold was calibrated over {frames} predicted frames, but planner.waypoints = {} predicts {}; recalibrate with `safehri calibrate --predicted {}` or set planner.waypoints = {frames}",
                    spec.predictor.model_path().display(),
                    spec.planner.waypoints,
                    spec.planner.waypoints,
                    spec.planner.waypoints
                )));
            }
            if let Some(w) = calibration_warning(spec, &umd.sensor) {
                warnings.push(w);
            }
            Some(Selector {
                umd_threshold: umd.threshold,
                umd: umd.score,
                oms: OmsConfig {
                    lambda,
                    e_max: spec.predictor.e_max_m,
                    ..OmsConfig::default()
                },
                conformal: conformal_factors(spec, m.meta(), &mut warnings).map_err(model_error)?,
            })
        }
        _ => None,
    };
    let forecaster = Forecaster::new(
        condition,
        learned.map(|m| m as Arc<dyn Predictor>),
        spec.predictor.samples,
        selector,
        spec.planner.waypoints,
        fallback,
    )
    .with_latency_frames(latency_frames(spec.sensing.latency_s));
    Ok((forecaster, warnings))
}

/// The conformal factors of a `conformal` scenario, indexed from now (the
/// calibration's from the observation, `sensing.latency_s` later), for
/// `planner.waypoints` frames; `None` for `gaussian`. The calibration is the
/// one fitted at the scenario's `sensing.position_noise_m` (else the least
/// noisy one above it, with a warning, see [`conformal::pick`]). Refuses a
/// model without a conformal calibration at that noise or above, or one too
/// short for the horizon.
fn conformal_factors(
    spec: &ScenarioSpec,
    meta: &crate::predict::model_file::ModelMeta,
    warnings: &mut Vec<String>,
) -> Result<Option<Arc<[f64]>>, String> {
    if spec.predictor.inflation != Inflation::Conformal {
        return Ok(None);
    }
    let model = spec.predictor.model_path();
    let calibrations = meta.conformal_calibrations();
    if calibrations.is_empty() {
        return Err(format!(
            "{}: predictor.inflation = \"conformal\" but the model has no conformal calibration; run `safehri calibrate` on it (on subjects it was not trained on)",
            model.display()
        ));
    }
    let noise_m = spec.sensing.position_noise_m;
    let picked = conformal::pick(&calibrations, noise_m).map_err(|e| {
        format!(
            "{}: sensing.position_noise_m = {noise_m}: {e}",
            model.display()
        )
    })?;
    let cal = picked.calibration;
    if !picked.exact {
        warnings.push(format!(
            "sensing.position_noise_m = {noise_m} but the conformal factors of {} were calibrated at {} m (the least noisy calibration above it: its regions are wider than needed); run `safehri calibrate --conformal-noise-m {noise_m}` for exact ones",
            model.display(),
            cal.sensor.noise_m
        ));
    }
    let factors = cal.factors_at(spec.predictor.alpha).ok_or_else(|| {
        format!(
            "{}: no conformal factors at predictor.alpha = {} (calibrated: {:?})",
            model.display(),
            spec.predictor.alpha,
            cal.alphas
        )
    })?;
    let lag = latency_frames(spec.sensing.latency_s);
    let need = lag + spec.planner.waypoints;
    if factors.len() < need {
        return Err(format!(
            "{}: its conformal factors cover {} predicted frames; planner.waypoints = {} with a latency of {lag} frames needs {need}",
            model.display(),
            factors.len(),
            spec.planner.waypoints
        ));
    }
    Ok(Some(factors[lag..need].into()))
}

/// A warning when the scenario observes people more noisily than the UMD
/// threshold was calibrated for (noise raises D, so rejections there may
/// say "noisy" rather than "unseen"), or through another filter.
fn calibration_warning(spec: &ScenarioSpec, calibrated: &SensorModel) -> Option<String> {
    let s = &spec.sensing;
    let model = spec.predictor.model_path();
    if s.filter != calibrated.filter {
        return Some(format!(
            "sensing.filter = {} but the UMD threshold of {} was calibrated with filter {}",
            s.filter.as_str(),
            model.display(),
            calibrated.filter.as_str()
        ));
    }
    (s.position_noise_m > calibrated.noise_m + 1e-12).then(|| {
        format!(
            "sensing.position_noise_m = {} m is outside the 0-{} m the UMD threshold of {} was calibrated for: its rejections may flag noise, not unseen motion (recalibrate with `safehri calibrate --noise-m {}`)",
            s.position_noise_m,
            calibrated.noise_m,
            model.display(),
            s.position_noise_m
        )
    })
}

/// The sensing latency in whole frames at 25 fps (rounded: forecasts are
/// frame-indexed).
fn latency_frames(latency_s: f64) -> usize {
    (latency_s * FPS).round() as usize
}
