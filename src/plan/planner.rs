//! The [`Planner`]: CHOMP then the QP against the obstacles a condition
//! hands it, with fallbacks.
//!
//! The planner never runs a predictor and does not know the conditions: it
//! receives plain data ([`PlanInput`]), the forecasts to plan against (none:
//! the nominal plan, blind to the human) or why there are none (the UMD
//! rejected the observation, or the condition could not make them), and the
//! forecasts its fallback plans against. What each condition hands it is
//! decided in one place, the scenario layer's `condition` module.
//!
//! # Fallbacks
//! A UMD rejection, an infeasible QP or a planning error switches to the
//! configured [`Fallback`]; if the fallback cannot produce a feasible plan
//! either, the protective stop (decelerate at the acceleration limit, then
//! hold), which is finite by construction, is used. A non-finite plan is
//! never returned.

use std::sync::Arc;
use std::time::Instant;

use super::chomp::{ChompConfig, ChompReport, optimise, warm_start};
use super::costs::{
    CostSet, EnvironmentCost, GoalCost, ObstacleCost, Smoothness, SpeedWeightedHinge,
    TrajectoryShape,
};
use super::environment::StaticObstacles;
use super::memo::{PlanMemo, PlannerId, Question};
use super::obstacles::{HumanForecast, ObstacleConfig, PredictedObstacles};
use super::qp::{QpConfig, QpObstacles, QpOutcome, QpReport, default_constraints, refine};
use super::{
    DEFAULT_WAYPOINTS, DT, JointLimits, Plan, PlanError, PlanSource, ProxyArm, RobotState,
    check_finite,
};

/// What to do when the UMD rejects an observation (or a plan fails).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fallback {
    /// Decelerate at the acceleration limit and hold.
    ProtectiveStop,
    /// Plan against the current pose held static with velocity and
    /// acceleration limits scaled by `factor` (0 < factor ≤ 1).
    SlowDown {
        /// Limit scale.
        factor: f64,
    },
    /// Plan against the current pose held static, every radius grown by
    /// `inflation` m.
    ReactiveInflated {
        /// Extra radius, m.
        inflation: f64,
    },
    /// Plan against a constant-velocity forecast of the observation (the
    /// model-free predictor, for motion the learned one does not know),
    /// every radius grown by `inflation` m.
    ConstantVelocity {
        /// Extra radius, m.
        inflation: f64,
    },
}

impl Default for Fallback {
    fn default() -> Self {
        Fallback::ReactiveInflated { inflation: 0.3 }
    }
}

/// Why a condition hands the planner no forecasts to plan against.
#[derive(Clone, Debug, PartialEq)]
pub enum NoForecast {
    /// The UMD rejected the observation.
    UmdRejected,
    /// The condition could not make its forecasts (the reason).
    Failed(String),
}

/// What a condition hands the planner: plain data.
#[derive(Clone, Debug)]
pub struct PlanInput {
    /// The forecasts to plan against (empty: blind to the human), or why
    /// there are none (then the fallback plans).
    pub forecasts: Result<Vec<HumanForecast>, NoForecast>,
    /// The forecasts the [`Fallback`] plans against (its own obstacle rule,
    /// e.g. the current pose held), or why they could not be made.
    pub fallback: Result<Vec<HumanForecast>, PlanError>,
}

impl PlanInput {
    /// The input of a condition blind to the human: no obstacles, and none
    /// for the fallback.
    pub fn blind() -> Self {
        PlanInput {
            forecasts: Ok(Vec::new()),
            fallback: Ok(Vec::new()),
        }
    }

    /// Whether the input is blind: no forecasts for the plan or for its
    /// fallback.
    pub fn is_blind(&self) -> bool {
        matches!(&self.forecasts, Ok(f) if f.is_empty())
            && matches!(&self.fallback, Ok(f) if f.is_empty())
    }
}

/// Cost weights and hinge parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostWeights {
    /// Smoothness.
    pub smoothness: Smoothness,
    /// Goal term weight.
    pub goal: f64,
    /// Goal term's extra weight on the last waypoint.
    pub goal_terminal: f64,
    /// Obstacle term weight.
    pub obstacle: f64,
    /// Environment term weight (its hinge margin is the QP's
    /// [`QpConfig::d_environment`]).
    pub environment: f64,
    /// Hinge margin (distance treated as contact), m.
    pub margin: f64,
    /// Hinge influence beyond the margin, m.
    pub epsilon: f64,
    /// Speed floor of the obstacle weighting, m/s.
    pub speed_floor: f64,
}

impl Default for CostWeights {
    fn default() -> Self {
        CostWeights {
            smoothness: Smoothness::default(),
            goal: 20.0,
            goal_terminal: 1.0,
            obstacle: 200.0,
            environment: 200.0,
            margin: 0.08,
            epsilon: 0.15,
            speed_floor: 0.2,
        }
    }
}

/// Everything the planner is configured with.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannerConfig {
    /// Waypoints after the current state (K).
    pub waypoints: usize,
    /// How forecasts become obstacles.
    pub obstacles: ObstacleConfig,
    /// Cost weights.
    pub costs: CostWeights,
    /// CHOMP budgets.
    pub chomp: ChompConfig,
    /// QP parameters.
    pub qp: QpConfig,
    /// Whether the QP refines CHOMP's result (false: CHOMP alone, no
    /// clearance certificate).
    pub refine_with_qp: bool,
    /// The UMD-rejection (and failure) fallback.
    pub fallback: Fallback,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            waypoints: DEFAULT_WAYPOINTS,
            obstacles: ObstacleConfig::default(),
            costs: CostWeights::default(),
            chomp: ChompConfig::default(),
            qp: QpConfig::default(),
            refine_with_qp: true,
            fallback: Fallback::default(),
        }
    }
}

/// A plan and how it was made.
#[derive(Clone, Debug)]
pub struct PlanOutcome {
    /// The plan (always finite).
    pub plan: Plan,
    /// Whether the UMD rejected the observation.
    pub umd_rejected: bool,
    /// Why the primary plan was replaced, if it was.
    pub fallback_reason: Option<String>,
    /// CHOMP's report of the plan used (absent for a protective stop).
    pub chomp: Option<ChompReport>,
    /// The QP's report of the plan used.
    pub qp: Option<QpReport>,
    /// CHOMP time of this replan (all attempts), ms.
    pub chomp_ms: f64,
    /// QP time of this replan (all attempts), ms.
    pub qp_ms: f64,
    /// Total time, ms.
    pub total_ms: f64,
}

/// The planner: a robot, a configuration and the previous plan (the warm
/// start).
#[derive(Clone, Debug)]
pub struct Planner {
    robot: ProxyArm,
    config: PlannerConfig,
    environment: StaticObstacles,
    previous: Option<Plan>,
    last_q: Vec<f64>,
    /// Where blind answers are shared, and this planner's id there.
    memo: Option<(Arc<PlanMemo>, PlannerId)>,
}

struct Attempt {
    plan: Plan,
    chomp: ChompReport,
    qp: Option<QpReport>,
}

impl Planner {
    /// A planner for `robot`.
    pub fn new(robot: ProxyArm, config: PlannerConfig) -> Result<Self, PlanError> {
        if config.waypoints < 2 {
            return Err(PlanError::Parameter {
                name: "waypoints",
                problem: format!("need at least 2, got {}", config.waypoints),
            });
        }
        let c = &config.costs;
        for (name, v) in [
            ("goal weight", c.goal),
            ("obstacle weight", c.obstacle),
            ("margin", c.margin),
            ("epsilon", c.epsilon),
            ("speed floor", c.speed_floor),
            ("smoothness velocity weight", c.smoothness.velocity),
            ("smoothness acceleration weight", c.smoothness.acceleration),
            ("d_safe", config.qp.d_safe),
            ("d_environment", config.qp.d_environment),
            ("environment weight", c.environment),
            ("trust region", config.qp.trust_region),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PlanError::Parameter {
                    name,
                    problem: format!("must be finite and non-negative, got {v}"),
                });
            }
        }
        if !(c.epsilon > 0.0 && c.smoothness.velocity > 0.0) {
            return Err(PlanError::Parameter {
                name: "epsilon / smoothness",
                problem: "the hinge influence and the velocity smoothness weight must be positive"
                    .into(),
            });
        }
        match config.fallback {
            Fallback::SlowDown { factor } if !(factor > 0.0 && factor <= 1.0) => {
                return Err(PlanError::Parameter {
                    name: "slow-down factor",
                    problem: format!("must be in (0, 1], got {factor}"),
                });
            }
            Fallback::ReactiveInflated { inflation }
                if !(inflation.is_finite() && inflation >= 0.0) =>
            {
                return Err(PlanError::Parameter {
                    name: "fallback inflation",
                    problem: format!("must be finite and non-negative, got {inflation}"),
                });
            }
            _ => {}
        }
        let last_q = robot
            .limits
            .lower
            .iter()
            .zip(&robot.limits.upper)
            .map(|(l, u)| {
                if *l <= 0.0 && 0.0 <= *u {
                    0.0
                } else {
                    0.5 * (l + u)
                }
            })
            .collect();
        Ok(Planner {
            robot,
            config,
            environment: StaticObstacles::none(),
            previous: None,
            last_q,
            memo: None,
        })
    }

    /// The planner with the cell's static shapes to keep clear of (the
    /// table): every plan, of every condition and fallback, avoids them.
    pub fn with_environment(mut self, environment: StaticObstacles) -> Self {
        self.environment = environment;
        // A memo knows the planner by its cell too: register it anew.
        match self.memo.take() {
            Some((memo, _)) => self.with_memo(memo),
            None => self,
        }
    }

    /// Shares this planner's blind answers through `memo` (see
    /// [`super::memo`]) when its budgets are iteration counts; with a time
    /// budget the answers depend on the machine, and nothing is shared.
    /// The planner's arm, configuration and cell identify it there (a later
    /// [`Planner::with_environment`] registers it anew).
    pub fn with_memo(mut self, memo: Arc<PlanMemo>) -> Self {
        if self.config.chomp.time_budget.is_none() && self.config.qp.time_limit.is_none() {
            let description = format!("{:?}", (&self.robot, &self.config, &self.environment));
            self.memo = memo.planner_id(description).map(|id| (memo, id));
        }
        self
    }

    /// The cell's static shapes.
    pub fn environment(&self) -> &StaticObstacles {
        &self.environment
    }

    /// The robot.
    pub fn robot(&self) -> &ProxyArm {
        &self.robot
    }

    /// The configuration.
    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    /// Forgets the warm start.
    pub fn reset(&mut self) {
        self.previous = None;
    }

    /// The cost composition for a set of obstacles (no obstacle term when
    /// there are none; the environment term when the cell has shapes).
    pub fn costs(&self, goal: &[f64], obstacles: &PredictedObstacles) -> CostSet {
        let w = &self.config.costs;
        let mut set = CostSet::new().with(1.0, w.smoothness).with(
            w.goal,
            GoalCost {
                goal: goal.to_vec(),
                terminal: w.goal_terminal,
            },
        );
        if !self.environment.is_empty() && w.environment > 0.0 {
            set = set.with(
                w.environment,
                EnvironmentCost {
                    environment: self.environment.clone(),
                    moving: self.robot.moving.clone(),
                    hinge: SpeedWeightedHinge {
                        margin: self.config.qp.d_environment,
                        epsilon: w.epsilon,
                        speed_floor: w.speed_floor,
                    },
                },
            );
        }
        if !obstacles.has_no_capsules() && w.obstacle > 0.0 {
            set = set.with(
                w.obstacle,
                ObstacleCost {
                    obstacles: obstacles.clone(),
                    moving: self.robot.moving.clone(),
                    hinge: SpeedWeightedHinge {
                        margin: w.margin,
                        epsilon: w.epsilon,
                        speed_floor: w.speed_floor,
                    },
                },
            );
        }
        set
    }

    /// CHOMP then the QP against `obstacles` with `limits`.
    #[allow(clippy::too_many_arguments)] // one attempt's inputs and its two timers
    fn attempt(
        &self,
        state: &RobotState,
        goal: &[f64],
        obstacles: &PredictedObstacles,
        limits: &JointLimits,
        source: PlanSource,
        chomp_ms: &mut f64,
        qp_ms: &mut f64,
    ) -> Result<Attempt, PlanError> {
        let k = self.config.waypoints;
        let shape = TrajectoryShape {
            dof: self.robot.dof(),
            waypoints: k,
            dt: DT,
            q0: &state.q,
            v0: &state.qd,
        };
        let costs = self.costs(goal, obstacles);
        let init = warm_start(self.previous.as_ref(), state.time, &state.q, k, DT, limits);
        let t = Instant::now();
        let chomp = optimise(
            &self.robot,
            &costs,
            &shape,
            limits,
            &init,
            &self.config.chomp,
        );
        *chomp_ms += t.elapsed().as_secs_f64() * 1e3;
        let (x, chomp) = chomp?;
        let (x, qp) = if self.config.refine_with_qp {
            let t = Instant::now();
            let refined = refine(
                &self.robot,
                &costs,
                &shape,
                limits,
                QpObstacles {
                    humans: obstacles,
                    environment: &self.environment,
                },
                &x,
                &default_constraints(),
                &self.config.qp,
            );
            *qp_ms += t.elapsed().as_secs_f64() * 1e3;
            let (x, qp) = refined?;
            if let QpOutcome::Infeasible(why) = &qp.outcome {
                return Err(PlanError::Infeasible(format!("QP: {why}")));
            }
            (x, Some(qp))
        } else {
            (x, None)
        };
        let n = self.robot.dof();
        let mut q = vec![state.q.clone()];
        q.extend(x.chunks(n).map(|r| r.to_vec()));
        let plan = Plan {
            t0: state.time,
            dt: DT,
            q,
            source,
        };
        if !plan.is_finite() {
            return Err(PlanError::NotFinite {
                what: "plan",
                place: "CHOMP/QP result".into(),
            });
        }
        Ok(Attempt { plan, chomp, qp })
    }

    fn validate_state(&self, state: &RobotState, goal: &[f64]) -> Result<(), PlanError> {
        let n = self.robot.dof();
        for (what, v) in [("state q", &state.q), ("state qd", &state.qd)] {
            if v.len() != n {
                return Err(PlanError::Shape {
                    what: "robot state",
                    problem: format!("{what} has {} values for {n} joints", v.len()),
                });
            }
        }
        if goal.len() != n {
            return Err(PlanError::Shape {
                what: "goal",
                problem: format!("{} values for {n} joints", goal.len()),
            });
        }
        check_finite("robot state q", &state.q)?;
        check_finite("robot state qd", &state.qd)?;
        check_finite("goal", goal)?;
        if !state.time.is_finite() {
            return Err(PlanError::NotFinite {
                what: "robot state time",
                place: format!("{}", state.time),
            });
        }
        Ok(())
    }

    /// Plans from `state` toward `goal` against `input`. Never fails: any
    /// problem becomes a fallback plan, and the reason is reported.
    pub fn plan(&mut self, state: &RobotState, goal: &[f64], input: &PlanInput) -> PlanOutcome {
        let shared = match &self.memo {
            Some((memo, id)) if input.is_blind() => {
                let question =
                    Question::new(*id, state, goal, &self.last_q, self.previous.as_ref());
                if let Some(outcome) = memo.lookup(&question) {
                    self.adopt(&outcome.plan);
                    return outcome;
                }
                Some((memo.clone(), question))
            }
            _ => None,
        };
        let outcome = self.plan_afresh(state, goal, input);
        if let Some((memo, question)) = shared {
            memo.keep(question, &outcome);
        }
        outcome
    }

    /// The plan's warm start and hold pose for the next replan.
    fn adopt(&mut self, plan: &Plan) {
        debug_assert!(plan.is_finite());
        if plan.is_finite() {
            self.last_q = plan.q[0].clone();
        }
        self.previous = (plan.source != PlanSource::ProtectiveStop).then(|| plan.clone());
    }

    /// [`Planner::plan`] computed, not looked up.
    fn plan_afresh(&mut self, state: &RobotState, goal: &[f64], input: &PlanInput) -> PlanOutcome {
        let start = Instant::now();
        let mut chomp_ms = 0.0;
        let mut qp_ms = 0.0;
        let k = self.config.waypoints;
        let umd_rejected = input.forecasts == Err(NoForecast::UmdRejected);
        let primary: Result<Attempt, String> = self
            .validate_state(state, goal)
            .map_err(|e| e.to_string())
            .and_then(|()| match &input.forecasts {
                Ok(forecasts) => Ok(forecasts),
                Err(NoForecast::UmdRejected) => Err("UMD rejected the observation".to_string()),
                Err(NoForecast::Failed(why)) => Err(why.clone()),
            })
            .and_then(|forecasts| {
                PredictedObstacles::build(forecasts, &self.config.obstacles, k)
                    .and_then(|obstacles| {
                        self.attempt(
                            state,
                            goal,
                            &obstacles,
                            &self.robot.limits,
                            PlanSource::Optimised,
                            &mut chomp_ms,
                            &mut qp_ms,
                        )
                    })
                    .map_err(|e| e.to_string())
            });
        let (plan, fallback_reason, chomp, qp) = match primary {
            Ok(a) => (a.plan, None, Some(a.chomp), a.qp),
            Err(reason) => match self.fallback(state, goal, input, &mut chomp_ms, &mut qp_ms) {
                Ok(a) => (a.plan, Some(reason), Some(a.chomp), a.qp),
                Err(e2) => {
                    let plan =
                        Plan::protective_stop(state, &self.robot.limits, k, DT, &self.last_q);
                    let why = if matches!(self.config.fallback, Fallback::ProtectiveStop) {
                        reason
                    } else {
                        format!("{reason}; fallback failed: {e2}")
                    };
                    (plan, Some(why), None, None)
                }
            },
        };
        self.adopt(&plan);
        PlanOutcome {
            plan,
            umd_rejected,
            fallback_reason,
            chomp,
            qp,
            chomp_ms,
            qp_ms,
            total_ms: start.elapsed().as_secs_f64() * 1e3,
        }
    }

    fn fallback(
        &self,
        state: &RobotState,
        goal: &[f64],
        input: &PlanInput,
        chomp_ms: &mut f64,
        qp_ms: &mut f64,
    ) -> Result<Attempt, PlanError> {
        self.validate_state(state, goal)?;
        let k = self.config.waypoints;
        // The fallback's forecasts come with the input (its own obstacle
        // rule), grown by `extra`.
        let inflated = |extra: f64| -> Result<PredictedObstacles, PlanError> {
            let forecasts = input.fallback.as_ref().map_err(Clone::clone)?;
            let config = ObstacleConfig {
                extra,
                ..self.config.obstacles
            };
            PredictedObstacles::build(forecasts, &config, k)
        };
        match self.config.fallback {
            Fallback::ProtectiveStop => Err(PlanError::Parameter {
                name: "fallback",
                problem: "protective stop".into(),
            }),
            Fallback::SlowDown { factor } => {
                let obstacles = inflated(0.0)?;
                let limits = self.robot.limits.scaled(factor);
                // Start within the scaled limits: the current velocity may be
                // above them; the QP's first acceleration row needs v0 ≤ limit.
                let mut s = state.clone();
                for (j, v) in s.qd.iter_mut().enumerate() {
                    *v = v.clamp(-limits.velocity[j], limits.velocity[j]);
                }
                self.attempt(
                    &s,
                    goal,
                    &obstacles,
                    &limits,
                    PlanSource::SlowDown,
                    chomp_ms,
                    qp_ms,
                )
            }
            Fallback::ConstantVelocity { inflation } => self.attempt(
                state,
                goal,
                &inflated(inflation)?,
                &self.robot.limits,
                PlanSource::ConstantVelocityFallback,
                chomp_ms,
                qp_ms,
            ),
            Fallback::ReactiveInflated { inflation } => self.attempt(
                state,
                goal,
                &inflated(inflation)?,
                &self.robot.limits,
                PlanSource::ReactiveInflated,
                chomp_ms,
                qp_ms,
            ),
        }
    }
}
