//! The episode runner: the loop of DESIGN.md, top to bottom.
//!
//! [`run_episode`] builds the episode once (world, monitor, planner, the
//! condition's forecaster, the sensor, the recorder), then every physics
//! tick: at control ticks the task bookkeeping, at replanning ticks
//! observe → predict → select → plan, then the motor command; the physics
//! step; the monitor; the recording. It ends in the episode's metrics. One
//! seed drives every random draw, and budgets are iteration counts (time
//! budgets are a safety net only), so an episode is deterministic.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use nalgebra::Vector3;

use super::condition::{ConditionForecast, Forecaster, RunCondition};
use super::encounter::SharedEncounter;
use super::episode::{Episode, EpisodeRunner};
use super::error::{OrRunError, RunError, Source};
use super::goal_watch::GoalWatch;
use super::metrics::EpisodeMetrics;
use super::observer::{Observer, PoseSensor, true_future};
use super::scene::{Arm, build_world, load_arm, load_environment, load_people, person_seed};
use super::setup::{forecaster, planner_config};
use super::spec::ScenarioSpec;
use super::speed_profile::{Lookahead, SpeedProfile};
use super::tally::{EpisodeEnd, EpisodeTally, ReplanTally};
use super::task::TaskTracker;
use crate::motion::Motion;
use crate::plan::memo::PlanMemo;
use crate::plan::{MotorGuard, Plan, PlanOutcome, Planner, QpOutcome, RobotState, StaticObstacles};
use crate::predict::fmp::LearnedPredictor;
use crate::predict::registry::load_learned;
use crate::record::{PersonRecord, Recorder, ReplanRecord, ShieldVerdict, ShieldView};
use crate::robot::{MotorCommand, ProxyArm};
use crate::shield::Shield;
use crate::shield::fixed::FixedGeometry;
use crate::shield::ssm::SeparationMonitor;
use crate::sim::{Monitor, SsmParams, World};

pub use super::observer::OBSERVED_FRAMES;
pub use super::scene::human_motion;

/// Shared state of many episodes: the data folder, the loaded models and
/// the blind plans.
pub struct RunContext {
    data: Option<PathBuf>,
    models: Mutex<HashMap<PathBuf, Arc<LearnedPredictor>>>,
    /// The blind plans the episodes share ([`crate::plan::memo`]).
    plans: Arc<PlanMemo>,
}

impl RunContext {
    /// A context reading Human3.6M from `data` (default: `$SAFEHRI_DATA`,
    /// else `../shared/data/h36m`).
    pub fn new(data: Option<PathBuf>) -> Self {
        RunContext {
            data,
            models: Mutex::new(HashMap::new()),
            plans: Arc::new(PlanMemo::default()),
        }
    }

    /// The memo of blind plans the episodes run in this context share.
    pub fn plans(&self) -> &Arc<PlanMemo> {
        &self.plans
    }

    pub(super) fn model(&self, path: &Path) -> Result<Arc<LearnedPredictor>, String> {
        if let Some(m) = self.models.lock().map_err(|e| e.to_string())?.get(path) {
            return Ok(m.clone());
        }
        let m = Arc::new(load_learned(path).map_err(|e| e.to_string())?);
        self.models
            .lock()
            .map_err(|e| e.to_string())?
            .insert(path.to_owned(), m.clone());
        Ok(m)
    }
}

/// Options of one episode that do not change its result.
#[derive(Clone, Debug, Default)]
pub struct EpisodeOptions {
    /// Write a Rerun recording here.
    pub record: Option<PathBuf>,
    /// Record every n-th physics tick (default 10).
    pub record_every: u64,
    /// The work this episode shares with the other conditions of its
    /// encounter (ignored when it is another encounter's).
    pub shared: Option<Arc<SharedEncounter>>,
}

/// The runner behind `safehri run`, `suite` and `demo`.
pub struct ScenarioRunner {
    /// Shared context.
    pub context: RunContext,
}

impl EpisodeRunner for ScenarioRunner {
    fn run(&self, e: &Episode) -> Result<EpisodeMetrics, String> {
        run_episode(e, &self.context, &EpisodeOptions::default()).map_err(|err| err.to_string())
    }

    /// One after another, sharing the people and the learned forecasts.
    fn run_encounter(
        &self,
        episodes: &[&Episode],
        done: &mut dyn FnMut(&Episode, Result<EpisodeMetrics, String>),
    ) {
        let Some(first) = episodes.first() else {
            return;
        };
        let options = EpisodeOptions {
            shared: Some(Arc::new(SharedEncounter::new(&first.scenario, first.seed))),
            ..EpisodeOptions::default()
        };
        for e in episodes {
            done(
                e,
                run_episode(e, &self.context, &options).map_err(|err| err.to_string()),
            );
        }
    }
}

/// Runs one episode: the loop of DESIGN.md.
pub fn run_episode(
    episode: &Episode,
    ctx: &RunContext,
    options: &EpisodeOptions,
) -> Result<EpisodeMetrics, RunError> {
    let mut e = EpisodeLoop::build(episode, ctx, options)?;
    for tick in 0..e.ticks {
        if tick % e.physics_per_control == 0 {
            let q = e.world.joint_positions();
            e.task.update(&q, e.world.time());
            e.goals.arm(&e.task, &q, e.world.time());
            if (tick / e.physics_per_control).is_multiple_of(e.control_per_replan) {
                e.replan(&q)?;
            }
            e.command(&q)?;
        }
        e.world
            .step()
            .or_run_error(Source::World, &e.spec.label())?;
        e.monitor.observe(&e.world);
        e.record_tick()?;
    }
    e.finish()
}

/// An episode being run: everything built once, and what changes per tick.
struct EpisodeLoop<'a> {
    spec: &'a ScenarioSpec,
    label: &'a str,
    seed: u64,
    arm: Arm,
    world: World,
    monitor: Monitor,
    recorder: Option<Recorder>,
    planner: Planner,
    forecaster: Forecaster,
    /// One sensor per person, each with its own random stream.
    observers: Vec<Observer>,
    lambda: f64,
    task: TaskTracker,
    /// Why the goal the arm heads for is not reached (if it is not).
    goals: GoalWatch,
    guard: MotorGuard,
    shield: Option<(Shield, PoseSensor)>,
    /// Speed and separation monitoring (`reactive`), with its own sensor.
    separation: Option<(SeparationMonitor, PoseSensor)>,
    plan: Option<Plan>,
    /// Where along the current plan the arm is commanded, s (absolute plan
    /// time). It runs at the speed fraction the shield or the separation
    /// monitor allows, so it stops while the arm is held and resumes where
    /// the arm is; without either it is the world's time.
    plan_clock: f64,
    /// The shield's speed profile along the current plan (shielded
    /// conditions with a forecast).
    profile: SpeedProfile,
    /// Where the forecast puts the people a little after each tick, for the
    /// shield to yield to (`shield.lookahead_s`).
    lookahead: Lookahead,
    tally: EpisodeTally,
    ticks: u64,
    physics_per_control: u64,
    control_per_replan: u64,
    warnings: Vec<String>,
}

impl<'a> EpisodeLoop<'a> {
    /// Builds the episode: scene, world, monitor, recorder, planner, the
    /// condition's forecaster and the sensor.
    fn build(
        episode: &'a Episode,
        ctx: &RunContext,
        options: &EpisodeOptions,
    ) -> Result<Self, RunError> {
        let spec = episode.scenario.as_ref();
        let label = spec.label();
        let name = label.as_str();
        let run: RunCondition = episode
            .condition
            .parse()
            .or_run_error(Source::Condition, name)?;
        let condition = run.condition;
        let arm = load_arm(spec)?;
        // PFL classes need the arm's effective mass: refuse a massless URDF.
        let robot_mass = crate::sim::pfl::effective_mass(&arm.model, spec.pfl.payload_kg)
            .or_run_error(Source::Robot, name)?;
        let environment = load_environment(spec)?;
        let static_obstacles = StaticObstacles::from_models(&environment);
        let shared = options.shared.as_ref().filter(|s| s.serves(episode));
        let load = || load_people(spec, episode.seed, ctx.data.as_deref());
        let (people, encounters) = match shared {
            Some(s) => s.people(load)?,
            None => load()?,
        }
        .into_iter()
        .unzip();
        let world = build_world(spec, &arm, people, environment)?;
        let shield = if run.shielded {
            let reads = (spec.timing.duration_s * spec.timing.control_hz as f64).ceil() as u64
                * spec.humans.len().max(1) as u64
                * 17;
            let mut config = spec.shield.config(&spec.sensing, reads);
            if run.stop_rule {
                config.rule = crate::shield::ShieldRule::Stop;
            }
            let shield = Shield::new(
                &arm.model,
                arm.base,
                &config,
                spec.timing.control_hz,
                (&spec.pfl.table(), robot_mass),
                FixedGeometry::of_world(&world),
            )
            .map_err(|e| {
                RunError::new(
                    Source::Robot,
                    name,
                    format!("{}: {e}", spec.robot.urdf.display()),
                )
            })?;
            let sensor = PoseSensor::new(
                spec.sensing.position_noise_m,
                shield.latency(),
                episode.seed,
            );
            Some((shield, sensor))
        } else {
            None
        };
        let separation = if condition.recipe().separation_monitoring {
            let arm_view =
                ProxyArm::new(&arm.model, arm.base).or_run_error(Source::Planner, name)?;
            let sensor = PoseSensor::new(
                spec.sensing.position_noise_m,
                spec.sensing.latency_s,
                episode.seed ^ SEPARATION_SENSOR_SEED,
            );
            Some((
                SeparationMonitor::new(arm_view, SsmParams::default()),
                sensor,
            ))
        } else {
            None
        };
        let monitor = Monitor::new(&world, SsmParams::default()).with_pfl(
            &world,
            spec.pfl.table(),
            spec.pfl.payload_kg,
        );
        let recorder = match &options.record {
            Some(path) => Some(
                Recorder::create(path, &world, options.record_every.max(1))
                    .or_run_error(Source::Recording, name)?,
            ),
            None => None,
        };
        let lambda = episode.lambda.unwrap_or(spec.predictor.lambda);
        let config = planner_config(spec, lambda)?;
        let fallback = config.fallback;
        let robot = ProxyArm::new(&arm.model, arm.base).or_run_error(Source::Planner, name)?;
        let planner = Planner::new(robot, config)
            .or_run_error(Source::Planner, name)?
            .with_environment(static_obstacles)
            .with_memo(ctx.plans().clone());
        let (forecaster, warnings) = forecaster(spec, condition, lambda, fallback, ctx)?;
        let forecaster = match shared {
            Some(s) => forecaster.with_memo(s.predictions()),
            None => forecaster,
        };
        let t = &spec.timing;
        let task = TaskTracker::new(
            arm.goals.clone(),
            spec.task.tolerance_rad,
            spec.task.dwell_s,
            spec.task.cycles,
        );
        Ok(EpisodeLoop {
            label: &episode.label,
            seed: episode.seed,
            guard: MotorGuard::new(&arm.goals[0]),
            shield,
            separation,
            plan_clock: 0.0,
            profile: SpeedProfile::none(),
            lookahead: Lookahead::new(spec.shield.lookahead_s),
            observers: (0..spec.humans.len())
                .map(|i| Observer::new(&spec.sensing, person_seed(episode.seed, i)))
                .collect(),
            ticks: (t.duration_s * t.physics_hz as f64).round() as u64,
            physics_per_control: (t.physics_hz / t.control_hz) as u64,
            control_per_replan: (t.control_hz / t.replan_hz) as u64,
            spec,
            arm,
            world,
            monitor,
            recorder,
            planner,
            forecaster,
            lambda,
            task,
            goals: GoalWatch::default(),
            plan: None,
            tally: EpisodeTally::new(encounters),
            warnings,
        })
    }

    /// One replan with the arm at `q`: observe → predict → select → plan,
    /// then count and record it.
    fn replan(&mut self, q: &[f64]) -> Result<(), RunError> {
        let now = self.world.time();
        let state = RobotState {
            q: q.to_vec(),
            qd: self.world.joint_velocities(),
            time: now,
        };
        let goal = self.task.target(q);
        let observed: Vec<Motion> = if self.forecaster.observes() {
            let world = &self.world;
            self.observers
                .iter_mut()
                .enumerate()
                .map(|(i, o)| o.observe(world.human_replay(i), now))
                .collect()
        } else {
            Vec::new()
        };
        let seed = self
            .seed
            .wrapping_mul(1_000_003)
            .wrapping_add(self.tally.replans() as u64);
        let world = &self.world;
        let forecast = self
            .forecaster
            .forecast(
                &observed,
                |i, frames| true_future(world.human_replay(i), now, frames),
                seed,
            )
            .or_run_error(Source::Model, &self.spec.label())?;
        let outcome = self.planner.plan(&state, &goal, &forecast.input);
        let chomp_budget_hit = outcome
            .chomp
            .as_ref()
            .is_some_and(|c| c.stop == "iterations");
        self.goals
            .replan(outcome.fallback_reason.is_some(), chomp_budget_hit);
        self.tally.replan(ReplanTally {
            prediction_ms: forecast.prediction_ms,
            planning_ms: outcome.total_ms,
            umd_rejected: outcome.umd_rejected,
            person_umd_rejections: forecast.umd_rejected(),
            chomp_budget_hit,
            t_star_s: forecast.t_star_s,
        });
        self.record_replan(&forecast, &outcome)?;
        self.plan_clock = outcome.plan.t0;
        if self.shield.is_some() {
            let input = &forecast.input;
            let forecasts = match (&input.forecasts, &input.fallback) {
                (Ok(f), _) => f.as_slice(),
                (Err(_), Ok(f)) => f.as_slice(),
                (Err(_), Err(_)) => &[],
            };
            self.lookahead.update(now, forecasts);
            if let Some((shield, _)) = self
                .shield
                .as_ref()
                .filter(|_| self.spec.shield.speed_profile)
            {
                self.profile = SpeedProfile::new(shield, &outcome.plan, forecasts);
            }
        }
        self.plan = Some(outcome.plan);
        Ok(())
    }

    /// Logs a replan's decisions to the recording, if there is one.
    fn record_replan(
        &mut self,
        forecast: &ConditionForecast,
        outcome: &PlanOutcome,
    ) -> Result<(), RunError> {
        let Some(rec) = self.recorder.as_mut() else {
            return Ok(());
        };
        let model = &self.arm.model;
        let tool_path: Vec<Vector3<f64>> = outcome
            .plan
            .q
            .iter()
            .map(|q| {
                model
                    .tool_point(&self.arm.kinematics.forward(q).links)
                    .coords
            })
            .collect();
        let people: Vec<PersonRecord> = forecast
            .people
            .iter()
            .map(|p| PersonRecord {
                prediction: p.prediction.as_ref(),
                selection: p.selection,
            })
            .collect();
        let record = ReplanRecord {
            people: &people,
            lambda: self.lambda,
            tool_path: &tool_path,
            chomp_cost: outcome.chomp.as_ref().map(|c| c.final_cost),
            qp_feasible: outcome
                .qp
                .as_ref()
                .map(|q| q.outcome == QpOutcome::Feasible),
            fallback: outcome.fallback_reason.as_deref(),
        };
        rec.record_replan(&self.world, &record)
            .or_run_error(Source::Recording, &self.spec.label())
    }

    /// The motor command of this control tick, from the current plan (the
    /// arm held where it is before the first), its speed scaled by the
    /// separation monitor and verified by the shield where the condition
    /// has them.
    fn command(&mut self, q: &[f64]) -> Result<(), RunError> {
        let now = self.world.time();
        let governed = self.shield.is_some() || self.separation.is_some();
        let mut cmd = match &self.plan {
            Some(p) if governed => self.guard.command(p, self.plan_clock),
            Some(p) => self.guard.command(p, now),
            None => self.guard.filter(q, &vec![0.0; q.len()]),
        };
        let people = self.world.human_count();
        let mut scale = self.profile.cap(self.plan_clock);
        if let Some((monitor, sensor)) = self.separation.as_mut() {
            let poses: Vec<_> = (0..people)
                .map(|i| sensor.read(self.world.human_replay(i), now).0)
                .collect();
            scale = scale.min(monitor.speed_scale(q, &cmd, &poses));
        }
        if let Some((shield, sensor)) = self.shield.as_mut() {
            let reach: Vec<_> = (0..people)
                .map(|i| {
                    let (pose, at) = sensor.read(self.world.human_replay(i), now);
                    shield.observe(i, &pose, at)
                })
                .collect();
            let read_at = now - shield.latency();
            let ahead: Vec<_> = self
                .lookahead
                .poses(now)
                .iter()
                .map(|pose| shield.reach_of(pose, read_at))
                .collect();
            let qd = self.world.joint_velocities();
            let before = shield.has_taken_over();
            let nominal = cmd.clone();
            let decision = shield.filter(
                now,
                (q, &qd),
                |f| scaled(&nominal, f),
                &reach,
                &ahead,
                scale,
            );
            scale = decision.scale;
            cmd = self.guard.filter(&decision.command.q, &decision.command.qd);
            if let Some(rec) = self.recorder.as_mut() {
                let verdict = match (decision.failsafe, shield.premise_breached()) {
                    (true, true) => ShieldVerdict::PremiseBreach,
                    (true, false) => ShieldVerdict::Failsafe,
                    (false, _) if decision.scale < 1.0 => ShieldVerdict::Scaled,
                    (false, _) => ShieldVerdict::Passed,
                };
                let view = ShieldView {
                    verdict,
                    changed: shield.has_taken_over() != before,
                    scale: decision.scale,
                    reach: &shield.checked_reach(&reach),
                    failsafe: &shield.verified_proxies(),
                };
                rec.record_shield(&self.world, &view)
                    .or_run_error(Source::Recording, &self.spec.label())?;
            }
        } else if scale < 1.0 {
            let slowed = scaled(&cmd, scale);
            cmd = self.guard.filter(&slowed.q, &slowed.qd);
        }
        if governed {
            self.plan_clock += scale / self.spec.timing.control_hz as f64;
        }
        self.goals.command(&self.task, &cmd.q, scale);
        self.world
            .set_command(&cmd.q, &cmd.qd)
            .or_run_error(Source::World, &self.spec.label())?;
        let tip = self.arm.model.tool_point(&self.world.fk().links).coords;
        self.tally.command(cmd.q, tip);
        Ok(())
    }

    /// Records this physics tick, if recording.
    fn record_tick(&mut self) -> Result<(), RunError> {
        match self.recorder.as_mut() {
            Some(r) => r
                .record(&self.world, &self.monitor)
                .or_run_error(Source::Recording, &self.spec.label()),
            None => Ok(()),
        }
    }

    /// Closes the recording and returns the metrics.
    fn finish(self) -> Result<EpisodeMetrics, RunError> {
        if let Some(r) = self.recorder {
            r.finish()
                .or_run_error(Source::Recording, &self.spec.label())?;
        }
        let t = &self.spec.timing;
        let mut metrics = self.tally.finish(EpisodeEnd {
            scenario: &self.spec.name,
            label: self.label,
            seed: self.seed,
            summary: &self.monitor.summary(),
            task: &self.task,
            physics_hz: t.physics_hz,
            control_hz: t.control_hz,
            duration_s: t.duration_s,
        });
        metrics.warnings = self.warnings;
        metrics.goal_miss = self.goals.finish(&self.task, self.world.time());
        metrics.shield = self.shield.map(|(s, _)| s.stats());
        Ok(metrics)
    }
}

/// Mixed into the episode seed for the separation monitor's sensor, so its
/// noise is drawn apart from the shield's.
const SEPARATION_SENSOR_SEED: u64 = 0x5353_4d5f_7365_6e73;

/// `command` with its velocity scaled by `f` (the position target stays:
/// the plan's clock, not the target, moves slower).
fn scaled(command: &MotorCommand, f: f64) -> MotorCommand {
    MotorCommand {
        q: command.q.clone(),
        qd: command.qd.iter().map(|v| v * f).collect(),
    }
}
