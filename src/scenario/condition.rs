//! What each experiment condition is, in one place.
//!
//! A condition is a recipe: where its forecast of the person comes from
//! ([`ForecastSource`]) and how the forecast's samples become the obstacles
//! the planner avoids ([`ObstacleRule`]). The scenario's fallback
//! (`predictor.umd_fallback`) is shared by every condition; what it plans
//! against is [`fallback_forecasts`]. Adding a condition is one variant of
//! [`Condition`] and one row of [`Condition::recipe`].
//!
//! | condition | forecast source | obstacles |
//! |---|---|---|
//! | `none` | none | none: the nominal plan, blind to the person |
//! | `reactive` | none | none: the nominal plan, its speed scaled by ISO/TS 15066 speed and separation monitoring ([`crate::shield::ssm`]), as today's cells do without prediction |
//! | `zero-velocity` | the zero-velocity predictor | its forecast |
//! | `constant-velocity` | the constant-velocity predictor | its forecast |
//! | `seq2seq` | the scenario's deterministic model, one sample | sample 0, σ ignored |
//! | `bnn-mean` | the scenario's Bayesian model, N samples | the sample mean, σ ignored |
//! | `bnn-oms` | the scenario's Bayesian model, N samples | UMD gate; if accepted the OMS sample i* inflated by λσ over T* |
//! | `oracle` | the person's true future | the true future |
//!
//! The planner ([`crate::plan::Planner`]) receives only the result, a
//! [`PlanInput`]; it never runs a predictor.

use std::sync::Arc;
use std::time::Instant;

use crate::motion::{FPS, Motion};
use crate::plan::{Fallback, HumanForecast, NoForecast, PlanError, PlanInput};
use crate::predict::memo::PredictionMemo;
use crate::predict::{
    ConstantVelocity, PredictRequest, Prediction, Predictor, Selection, Selector, ZeroVelocity,
};

/// An experiment condition.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Condition {
    /// Ignores the human.
    None,
    /// Today's cells: the nominal plan under ISO/TS 15066 speed and
    /// separation monitoring with speed scaling, no prediction.
    Reactive,
    /// Zero-velocity prediction.
    ZeroVelocity,
    /// Constant-velocity prediction.
    ConstantVelocity,
    /// A deterministic learned predictor (Seq2Seq).
    Seq2seq,
    /// The Bayesian predictor's sample mean, no σ.
    BnnMean,
    /// The paper's method: UMD gate, OMS sample, λσ inflation, T*.
    BnnOms,
    /// The true future.
    Oracle,
}

/// Where a condition's forecast of the person comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ForecastSource {
    /// Nothing: the person is not observed.
    Blind,
    /// The zero-velocity predictor (the last pose, through the predictor trait).
    ZeroVelocity,
    /// The constant-velocity predictor.
    ConstantVelocity,
    /// The scenario's deterministic model (`predictor.seq2seq_model`), one sample.
    DeterministicModel,
    /// The scenario's Bayesian model (`predictor.model`), `predictor.samples`
    /// MC-dropout samples.
    BayesianModel,
    /// The person's true future (from the replay, not the sensor).
    Truth,
}

/// How a forecast becomes the planner's obstacles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObstacleRule {
    /// No obstacles.
    Nothing,
    /// The first (or only) sample, σ ignored.
    FirstSample,
    /// The sample mean, σ ignored.
    SampleMean,
    /// The UMD gate, then the OMS sample i* inflated by λσ over T*.
    GatedOmsSample,
}

/// What a condition is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Recipe {
    /// Where the forecast comes from.
    pub source: ForecastSource,
    /// How it becomes obstacles.
    pub obstacles: ObstacleRule,
    /// Whether speed and separation monitoring scales the arm's speed at
    /// every control tick ([`crate::shield::ssm`]).
    pub separation_monitoring: bool,
}

impl Condition {
    /// Every condition, in report order.
    pub const ALL: [Condition; 8] = [
        Condition::None,
        Condition::Reactive,
        Condition::ZeroVelocity,
        Condition::ConstantVelocity,
        Condition::Seq2seq,
        Condition::BnnMean,
        Condition::BnnOms,
        Condition::Oracle,
    ];

    /// What the condition is: the one table of the module docs.
    pub fn recipe(self) -> Recipe {
        use ForecastSource as S;
        use ObstacleRule as O;
        let (source, obstacles) = match self {
            Condition::None => (S::Blind, O::Nothing),
            Condition::Reactive => (S::Blind, O::Nothing),
            Condition::ZeroVelocity => (S::ZeroVelocity, O::FirstSample),
            Condition::ConstantVelocity => (S::ConstantVelocity, O::FirstSample),
            Condition::Seq2seq => (S::DeterministicModel, O::FirstSample),
            Condition::BnnMean => (S::BayesianModel, O::SampleMean),
            Condition::BnnOms => (S::BayesianModel, O::GatedOmsSample),
            Condition::Oracle => (S::Truth, O::FirstSample),
        };
        Recipe {
            source,
            obstacles,
            separation_monitoring: self == Condition::Reactive,
        }
    }

    /// The name used in scenario files and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Condition::None => "none",
            Condition::Reactive => "reactive",
            Condition::ZeroVelocity => "zero-velocity",
            Condition::ConstantVelocity => "constant-velocity",
            Condition::Seq2seq => "seq2seq",
            Condition::BnnMean => "bnn-mean",
            Condition::BnnOms => "bnn-oms",
            Condition::Oracle => "oracle",
        }
    }
}

impl std::fmt::Display for Condition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Condition {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Condition::ALL
            .iter()
            .copied()
            .find(|c| c.as_str() == s)
            .ok_or_else(|| {
                format!(
                    "unknown condition '{s}'; expected one of {}",
                    Condition::ALL.map(|c| c.as_str()).join(", ")
                )
            })
    }
}

/// The suffix that wraps a condition in the safety shield (under the
/// scenario's `shield.rule`, `pfl` by default).
pub const SHIELD_SUFFIX: &str = "+shield";

/// The suffix that wraps a condition in the safety shield under the `stop`
/// rule, whatever the scenario's rule (for comparing the rules on the same
/// encounters).
pub const STOP_SHIELD_SUFFIX: &str = "+shield-stop";

/// What an episode runs: a condition, alone or under the safety shield
/// ([`crate::shield`]), named `<condition>`, `<condition>+shield` or
/// `<condition>+shield-stop`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RunCondition {
    /// The condition that plans.
    pub condition: Condition,
    /// Whether the shield verifies every command.
    pub shielded: bool,
    /// Whether the shield runs the `stop` rule whatever the scenario says.
    pub stop_rule: bool,
}

impl RunCondition {
    /// Report order: each condition in [`Condition::ALL`] order, its
    /// shielded form right after it.
    pub fn rank(self) -> usize {
        let base = Condition::ALL
            .iter()
            .position(|c| *c == self.condition)
            .unwrap_or(Condition::ALL.len());
        3 * base + usize::from(self.shielded) + usize::from(self.stop_rule)
    }
}

impl std::fmt::Display for RunCondition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.condition.as_str())?;
        match (self.shielded, self.stop_rule) {
            (true, true) => f.write_str(STOP_SHIELD_SUFFIX)?,
            (true, false) => f.write_str(SHIELD_SUFFIX)?,
            (false, _) => {}
        }
        Ok(())
    }
}

impl std::str::FromStr for RunCondition {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (base, shielded, stop_rule) = match (
            s.strip_suffix(STOP_SHIELD_SUFFIX),
            s.strip_suffix(SHIELD_SUFFIX),
        ) {
            (Some(base), _) => (base, true, true),
            (None, Some(base)) => (base, true, false),
            (None, None) => (s, false, false),
        };
        let condition = base.parse::<Condition>().map_err(|e| {
            if shielded {
                format!("{e} (before '{SHIELD_SUFFIX}')")
            } else {
                format!(
                    "{e}, each optionally followed by '{SHIELD_SUFFIX}' or '{STOP_SHIELD_SUFFIX}'"
                )
            }
        })?;
        Ok(RunCondition {
            condition,
            shielded,
            stop_rule,
        })
    }
}

/// The forecasts a fallback plans against: the current pose held (protective
/// slow-down and the inflated reactive plan) or a constant-velocity
/// forecast; none without an observation or for the protective stop.
pub fn fallback_forecasts(
    fallback: Fallback,
    observed: Option<&Motion>,
    frames: usize,
    lag: usize,
) -> Result<Vec<HumanForecast>, PlanError> {
    let Some(observed) = observed else {
        return Ok(Vec::new());
    };
    Ok(match fallback {
        Fallback::ProtectiveStop => Vec::new(),
        Fallback::SlowDown { .. } | Fallback::ReactiveInflated { .. } => {
            vec![current_pose(observed, frames)?]
        }
        Fallback::ConstantVelocity { .. } => {
            vec![baseline(&ConstantVelocity, observed, frames, lag)?]
        }
    })
}

fn current_pose(observed: &Motion, frames: usize) -> Result<HumanForecast, PlanError> {
    HumanForecast::holding(HumanForecast::last_pose(observed)?, frames)
}

/// A model-free predictor's forecast as obstacles, from an observation
/// `lag` frames old.
fn baseline(
    predictor: &dyn Predictor,
    observed: &Motion,
    frames: usize,
    lag: usize,
) -> Result<HumanForecast, PlanError> {
    let request = PredictRequest {
        frames: frames + lag,
        samples: 1,
        seed: 0,
    };
    let prediction = predictor
        .predict(observed, &request)
        .map_err(|e| PlanError::Shape {
            what: "observation",
            problem: e.to_string(),
        })?;
    Ok(HumanForecast::from_motion(observed, &prediction.samples[0])?.advanced(lag))
}

/// A learned model's prediction for one person, with the selector's pick
/// where the recipe gates it.
type LearnedForecast = (Prediction, Option<Selection>);

/// A condition ready to forecast: its recipe with the predictor and the
/// selector it needs, built once per episode.
pub struct Forecaster {
    condition: Condition,
    recipe: Recipe,
    model: Option<Arc<dyn Predictor>>,
    samples: usize,
    selector: Option<Selector>,
    frames: usize,
    fallback: Fallback,
    /// Frames between the observation's last frame and now (the sensing
    /// latency): predictors forecast this many frames more and the forecast
    /// is re-indexed from now.
    lag: usize,
    /// Where the learned model's answers are kept for the other conditions
    /// of the same encounter (none: every question goes to the model).
    memo: Option<Arc<PredictionMemo>>,
}

/// What a condition made of the observations of everyone in the scene.
pub struct ConditionForecast {
    /// What the planner gets: every person's obstacles, or (when any
    /// person's forecast is rejected or fails) the reason, with every
    /// person's fallback forecast.
    pub input: PlanInput,
    /// Per observed person, in scene order.
    pub people: Vec<PersonForecast>,
    /// T*, s: the shortest of the people's (0 where there is none).
    pub t_star_s: f64,
    /// Time spent predicting and selecting for everyone, ms (where a
    /// learned model ran).
    pub prediction_ms: Option<f64>,
}

/// What a condition made of one person's observation.
#[derive(Clone, Debug, Default)]
pub struct PersonForecast {
    /// The learned model's prediction, if one ran.
    pub prediction: Option<Prediction>,
    /// The selector's decision (`bnn-oms`).
    pub selection: Option<Selection>,
}

impl ConditionForecast {
    /// Per person, whether the UMD rejected their observation.
    pub fn umd_rejected(&self) -> Vec<bool> {
        self.people
            .iter()
            .map(|p| p.selection.is_some_and(|s| !s.accepted))
            .collect()
    }
}

/// Why a condition could not forecast (the episode stops with it).
#[derive(Debug, thiserror::Error)]
pub enum ForecastError {
    /// The learned model failed on the observation.
    #[error("{0}")]
    Predict(#[from] crate::predict::PredictError),
    /// The condition needs a learned model and was given none.
    #[error("condition {0} needs a learned model")]
    NoModel(Condition),
    /// The Bayesian model returned no σ, so OMS cannot pick.
    #[error("the Bayesian model returned no σ")]
    NoSigma,
}

impl Forecaster {
    /// A forecaster for `condition` over `frames` frames. `model` is the
    /// learned predictor its recipe needs (none for the others), `samples`
    /// the MC-dropout samples of a Bayesian model, `selector` the UMD/OMS
    /// parameters (`bnn-oms`), `fallback` the scenario's fallback.
    pub fn new(
        condition: Condition,
        model: Option<Arc<dyn Predictor>>,
        samples: usize,
        selector: Option<Selector>,
        frames: usize,
        fallback: Fallback,
    ) -> Self {
        Forecaster {
            condition,
            recipe: condition.recipe(),
            model,
            samples,
            selector,
            frames,
            fallback,
            lag: 0,
            memo: None,
        }
    }

    /// The forecaster asking its learned model through `memo`: a question
    /// another episode already asked (the same observations and seeds) is
    /// answered with that episode's prediction, bit for bit, and the time
    /// the model took for it.
    pub fn with_memo(mut self, memo: Arc<PredictionMemo>) -> Self {
        self.memo = Some(memo);
        self
    }

    /// The forecaster for observations `lag` frames old (a sensing latency
    /// of `lag / 25` s): every forecast is made `lag` frames longer and
    /// re-indexed from now, so obstacles stand where the person will be,
    /// not where they were. The oracle's true future is indexed from now
    /// already; a held current pose has no motion to shift.
    pub fn with_latency_frames(mut self, lag: usize) -> Self {
        self.lag = lag;
        self
    }

    /// The condition.
    pub fn condition(&self) -> Condition {
        self.condition
    }

    /// Whether the condition observes the person at all.
    pub fn observes(&self) -> bool {
        self.recipe.source != ForecastSource::Blind
    }

    /// What the condition makes of the people's observations (`observed[i]`
    /// of person `i`; empty: nobody, or not observed). `truth(i, frames)`
    /// gives person `i`'s true future (`oracle` only), `seed` the MC-dropout
    /// seed of this replan (person `i` draws from its own,
    /// [`crate::scenario::scene::person_seed`]).
    pub fn forecast(
        &self,
        observed: &[Motion],
        truth: impl Fn(usize, usize) -> Motion,
        seed: u64,
    ) -> Result<ConditionForecast, ForecastError> {
        let mut out = ConditionForecast {
            input: PlanInput::blind(),
            people: Vec::with_capacity(observed.len()),
            t_star_s: 0.0,
            prediction_ms: None,
        };
        if observed.is_empty() || self.recipe.source == ForecastSource::Blind {
            return Ok(out);
        }
        // A learned model predicts everyone in one batched pass.
        let mut learned = match self.recipe.source {
            ForecastSource::DeterministicModel | ForecastSource::BayesianModel => {
                let (all, ms) = self.predict(observed, seed)?;
                out.prediction_ms = Some(ms);
                all.into_iter().map(Some).collect()
            }
            _ => vec![None; observed.len()],
        };
        let mut forecasts = Ok(Vec::with_capacity(observed.len()));
        let mut fallbacks = Ok(Vec::new());
        let mut t_star: Option<f64> = None;
        for (i, obs) in observed.iter().enumerate() {
            let (forecast, person) =
                self.forecast_person(obs, |frames| truth(i, frames), learned[i].take());
            if let Some(sel) = person.selection {
                let t = sel.pick.trustworthy_frames as f64 / FPS;
                t_star = Some(t_star.map_or(t, |s: f64| s.min(t)));
            }
            // The first person without a forecast sends the plan to the fallback.
            match (&mut forecasts, forecast) {
                (Ok(all), Ok(f)) => all.push(f),
                (Ok(_), Err(why)) => forecasts = Err(why),
                (Err(_), _) => {}
            }
            match (
                &mut fallbacks,
                fallback_forecasts(self.fallback, Some(obs), self.frames, self.lag),
            ) {
                (Ok(all), Ok(f)) => all.extend(f),
                (Ok(_), Err(e)) => fallbacks = Err(e),
                (Err(_), _) => {}
            }
            out.people.push(person);
        }
        out.t_star_s = t_star.unwrap_or(0.0);
        out.input.forecasts = forecasts;
        out.input.fallback = fallbacks;
        Ok(out)
    }

    /// One person's forecast as obstacles (or why there is none) and what
    /// the model and selector made of them; `learned` is the learned
    /// model's prediction and selection for this person, where one ran.
    fn forecast_person(
        &self,
        obs: &Motion,
        truth: impl FnOnce(usize) -> Motion,
        learned: Option<(Prediction, Option<Selection>)>,
    ) -> (Result<HumanForecast, NoForecast>, PersonForecast) {
        let k = self.frames;
        let failed = |e: PlanError| NoForecast::Failed(e.to_string());
        let mut person = PersonForecast::default();
        let forecast = match (self.recipe.source, learned) {
            (_, Some((prediction, selection))) => {
                let f = self
                    .learned_obstacles(obs, &prediction, selection)
                    .map(|f| f.advanced(self.lag))
                    .and_then(|f| self.conformal_region(f));
                person.prediction = Some(match self.lag {
                    0 => prediction,
                    lag => prediction.advance(lag),
                });
                person.selection = selection;
                f
            }
            (ForecastSource::Blind, None) => Err(NoForecast::Failed(
                "a blind condition forecasts nobody".into(),
            )),
            (ForecastSource::ZeroVelocity, None) => {
                baseline(&ZeroVelocity, obs, k, self.lag).map_err(failed)
            }
            (ForecastSource::ConstantVelocity, None) => {
                baseline(&ConstantVelocity, obs, k, self.lag).map_err(failed)
            }
            (ForecastSource::Truth, None) => {
                HumanForecast::from_motion(obs, &truth(k)).map_err(failed)
            }
            (ForecastSource::DeterministicModel | ForecastSource::BayesianModel, None) => Err(
                NoForecast::Failed("the learned model made no prediction".into()),
            ),
        };
        (forecast, person)
    }

    /// The gated OMS sample's forecast with the selector's conformal
    /// factors in place of λ, where it has them (indexed from now, as the
    /// forecast is once advanced); any other forecast as it is.
    fn conformal_region(&self, f: HumanForecast) -> Result<HumanForecast, NoForecast> {
        match (self.recipe.obstacles, &self.selector) {
            (
                ObstacleRule::GatedOmsSample,
                Some(Selector {
                    conformal: Some(factors),
                    ..
                }),
            ) => f
                .with_radius_factors(factors.clone())
                .map_err(|e| NoForecast::Failed(e.to_string())),
            _ => Ok(f),
        }
    }

    /// Runs the learned model on everyone at once (person `i` with the
    /// seed [`crate::scenario::scene::person_seed`]`(seed, i)`), and the
    /// selector on each prediction for the gated rule; with the time both
    /// took, ms (the model's as measured when it computed the prediction).
    fn predict(
        &self,
        observed: &[Motion],
        seed: u64,
    ) -> Result<(Vec<LearnedForecast>, f64), ForecastError> {
        let Some(model) = &self.model else {
            return Err(ForecastError::NoModel(self.condition));
        };
        let samples = match self.recipe.source {
            ForecastSource::DeterministicModel => 1,
            _ => self.samples,
        };
        let requests: Vec<PredictRequest> = (0..observed.len())
            .map(|i| PredictRequest {
                frames: self.frames + self.lag,
                samples,
                seed: crate::scenario::scene::person_seed(seed, i),
            })
            .collect();
        let (predictions, model_ms) = match &self.memo {
            Some(memo) => {
                let (p, ms) = memo.predict_many(model, observed, &requests)?;
                (Arc::unwrap_or_clone(p), ms)
            }
            None => {
                let start = Instant::now();
                let p = model.predict_many(observed, &requests)?;
                (p, start.elapsed().as_secs_f64() * 1e3)
            }
        };
        let start = Instant::now();
        let selected = predictions
            .into_iter()
            .map(|prediction| {
                // The UMD and OMS judge the frames from now on, the horizon
                // they were calibrated over.
                let selection = match (self.recipe.obstacles, &self.selector) {
                    (ObstacleRule::GatedOmsSample, Some(selector)) => {
                        let from_now = match self.lag {
                            0 => selector.select(&prediction),
                            lag => selector.select(&prediction.advance(lag)),
                        };
                        Some(from_now.ok_or(ForecastError::NoSigma)?)
                    }
                    _ => None,
                };
                Ok((prediction, selection))
            })
            .collect::<Result<Vec<_>, ForecastError>>()?;
        Ok((selected, model_ms + start.elapsed().as_secs_f64() * 1e3))
    }

    /// A learned prediction as obstacles, by the recipe's rule (over all of
    /// its frames: the caller re-indexes it from now).
    fn learned_obstacles(
        &self,
        obs: &Motion,
        prediction: &Prediction,
        selection: Option<Selection>,
    ) -> Result<HumanForecast, NoForecast> {
        let failed = |e: PlanError| NoForecast::Failed(e.to_string());
        let shape = |problem: &str| {
            NoForecast::Failed(
                PlanError::Shape {
                    what: "prediction",
                    problem: problem.into(),
                }
                .to_string(),
            )
        };
        match self.recipe.obstacles {
            ObstacleRule::Nothing => Err(shape("a blind condition has no obstacles")),
            ObstacleRule::FirstSample => {
                let first = prediction
                    .samples
                    .first()
                    .ok_or_else(|| shape("no samples"))?;
                HumanForecast::from_motion(obs, first).map_err(failed)
            }
            ObstacleRule::SampleMean => {
                if prediction.is_empty() {
                    return Err(shape("no samples"));
                }
                let n = prediction.samples[0].positions().len();
                if prediction.samples.iter().any(|s| s.positions().len() != n) {
                    return Err(shape("samples differ in shape"));
                }
                HumanForecast::from_motion(obs, &prediction.sample_mean()).map_err(failed)
            }
            ObstacleRule::GatedOmsSample => {
                let sel = selection.ok_or_else(|| {
                    NoForecast::Failed(
                        PlanError::MissingInput {
                            condition: "bnn-oms",
                            needs: "the UMD/OMS selection",
                        }
                        .to_string(),
                    )
                })?;
                if !sel.accepted {
                    return Err(NoForecast::UmdRejected);
                }
                HumanForecast::from_prediction(
                    obs,
                    prediction,
                    sel.pick.index,
                    sel.pick.trustworthy_frames + self.lag,
                )
                .map_err(failed)
            }
        }
    }
}
