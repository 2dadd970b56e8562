//! Scenario files: TOML read through serde into plain data, with every
//! unknown key and bad value rejected with the file, the line and what was
//! expected.
//!
//! Relative paths in a scenario (robot and environment URDFs, model
//! folders, people's motion files) are resolved against the scenario file's folder.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::condition::Condition;
use crate::motion::joint_map::JointMapSpec;
use crate::motion::person_file::{PersonFile, PersonFormat};
use crate::motion::synth::SynthScript;
use crate::motion::units::{LengthUnit, UpAxis};
use crate::predict::input::ObservationFilter;
pub use crate::shield::ShieldRule;
use crate::sim::pfl::{BodyRegion, PflTable, RegionLimits};

mod shield;
mod toml_error;
mod validate;

pub use shield::{ShieldSpec, TravelSpec};

/// The condition names a scenario may list, in report order (the names of
/// [`Condition::ALL`]).
pub fn condition_names() -> impl Iterator<Item = &'static str> {
    Condition::ALL.iter().map(|c| c.as_str())
}

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Short name, used in result paths.
    pub name: String,
    /// What the scenario is for.
    #[serde(default)]
    pub description: String,
    /// The file it was read from (set by [`ScenarioSpec::parse`]; not part
    /// of the scenario), so that errors found while running name it.
    #[serde(skip)]
    pub file: Option<PathBuf>,
    /// Seeds: one episode per seed and condition.
    pub seeds: Vec<u64>,
    /// Conditions to compare, from [`condition_names`].
    pub conditions: Vec<String>,
    /// The arm.
    pub robot: RobotSpec,
    /// Static objects.
    #[serde(default)]
    pub environment: Vec<ObjectSpec>,
    /// What the robot has to do.
    pub task: TaskSpec,
    /// The people.
    #[serde(default)]
    pub humans: Vec<HumanSpec>,
    /// Rates and duration.
    #[serde(default)]
    pub timing: TimingSpec,
    /// Sensor imperfections.
    #[serde(default)]
    pub sensing: SensingSpec,
    /// The motion predictor.
    #[serde(default)]
    pub predictor: PredictorSpec,
    /// Planner parameters.
    #[serde(default)]
    pub planner: PlannerSpec,
    /// ISO/TS 15066 power and force limiting: the payload and, optionally,
    /// body-region limits replacing the standard's.
    #[serde(default)]
    pub pfl: PflSpec,
    /// The safety shield of `<condition>+shield` ([`crate::shield`]).
    #[serde(default)]
    pub shield: ShieldSpec,
}

/// The arm and where it stands.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// URDF file.
    pub urdf: PathBuf,
    /// Base position (x, y, z), metres.
    #[serde(default)]
    pub base: [f64; 3],
    /// Base yaw, degrees.
    #[serde(default)]
    pub base_yaw_deg: f64,
    /// Extra folders searched for `package://` meshes.
    #[serde(default)]
    pub package_paths: Vec<PathBuf>,
    /// The link whose origin is the tool point; by default the hand of a
    /// parallel gripper or the tip of the main chain (`safehri robot info`
    /// prints which and why).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool_link: Option<String>,
    /// The tool point in the tool link's frame, m (e.g. a gripper's TCP
    /// between its fingertips); 0 = the link's origin.
    #[serde(default, skip_serializing_if = "is_origin")]
    pub tool_offset: [f64; 3],
}

/// Whether an offset is zero (left out of a written spec).
fn is_origin(v: &[f64; 3]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

/// A static object from a URDF (a table, a shelf).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// URDF file.
    pub urdf: PathBuf,
    /// Position on the floor (x, y), metres.
    #[serde(default)]
    pub position: [f64; 2],
    /// Yaw, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
}

/// A goal of the task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    /// Joint-space goal (one value per degree of freedom).
    #[serde(default)]
    pub joints: Option<Vec<f64>>,
    /// Cartesian goal for the tool point (x, y, z), metres.
    #[serde(default)]
    pub position: Option<[f64; 3]>,
}

/// Cyclic pick-and-place between goals.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// The goals, visited in order and then again from the first.
    pub goals: Vec<GoalSpec>,
    /// Time held at each goal, seconds.
    #[serde(default = "default_dwell")]
    pub dwell_s: f64,
    /// A goal counts as reached within this joint-space distance (rad).
    #[serde(default = "default_goal_tolerance")]
    pub tolerance_rad: f64,
    /// Times the list of goals is visited; the task is done after
    /// `cycles × goals` goals.
    #[serde(default = "default_cycles")]
    pub cycles: usize,
}

/// Where a person comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HumanSource {
    /// A Human3.6M sequence in the global convention.
    H36m,
    /// A synthetic script or a sequence of the built-in synthetic set.
    Synthetic,
    /// A BVH file (`file`; `units`, `up`, `joint_map`).
    Bvh,
    /// Joint positions per frame from a CSV, `.npy` or `.npz` file (`file`,
    /// `fps`; `units`, `up`, `joint_map`, `joints`, `array`).
    Positions,
}

/// One person.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HumanSpec {
    /// Where the motion comes from.
    pub source: HumanSource,
    /// `h36m`: subject folder (e.g. `S11`).
    #[serde(default)]
    pub subject: Option<String>,
    /// `h36m`: action; `synthetic`: a built-in sequence (e.g. `synth-walking`).
    #[serde(default)]
    pub action: Option<String>,
    /// Subaction (1 or 2).
    #[serde(default)]
    pub subaction: Option<u32>,
    /// `synthetic`: an inline script.
    #[serde(default)]
    pub script: Option<SynthScript>,
    /// `bvh`, `positions`: the motion file (relative to the scenario file).
    #[serde(default)]
    pub file: Option<PathBuf>,
    /// `bvh`, `positions`: the unit of the file's coordinates (`m`, the
    /// default, `cm`, `mm` or `in`).
    #[serde(default)]
    pub units: Option<LengthUnit>,
    /// `bvh`, `positions`: the file's up axis (`y` or `z`; default `y` for
    /// BVH, `z` for positions).
    #[serde(default)]
    pub up: Option<UpAxis>,
    /// `positions`: the file's frames per second (a BVH file gives its own
    /// `Frame Time`).
    #[serde(default)]
    pub fps: Option<f64>,
    /// `bvh`, `positions`: which of the file's joints are the 17 body
    /// joints: a built-in map's name (`j17`, `h36m`, `cmu`) or a table
    /// from body joint to the file's name (absent: the first built-in map
    /// the file's joints fit).
    #[serde(default)]
    pub joint_map: Option<JointMapSpec>,
    /// `positions` from `.npy` / `.npz`: the array's joint names, in order
    /// (absent: the 17-joint names for 17 joints, Human3.6M's for 32).
    #[serde(default)]
    pub joints: Option<Vec<String>>,
    /// `positions` from `.npz`: the archive's array (absent: its only one).
    #[serde(default)]
    pub array: Option<String>,
    /// Seconds skipped at the start of the sequence.
    #[serde(default)]
    pub start_s: f64,
    /// Each seed skips up to this many seconds more (uniform, the seed's
    /// own draw): seeds start the person at different poses of the clip.
    #[serde(default)]
    pub start_jitter_s: f64,
    /// Seconds used (default: to the end).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Where and when the motion plays.
    #[serde(default)]
    pub placement: PlacementSpec,
}

impl HumanSpec {
    /// A person from `source` with every other key at its default (no
    /// subject, action, script or file; the whole clip; the default
    /// placement).
    pub fn of(source: HumanSource) -> Self {
        HumanSpec {
            source,
            subject: None,
            action: None,
            subaction: None,
            script: None,
            file: None,
            units: None,
            up: None,
            fps: None,
            joint_map: None,
            joints: None,
            array: None,
            start_s: 0.0,
            start_jitter_s: 0.0,
            duration_s: None,
            placement: PlacementSpec::default(),
        }
    }

    /// The motion file of a `bvh` or `positions` person and how to read it
    /// (`None` for the other sources, or without a `file`).
    pub fn person_file(&self) -> Option<PersonFile> {
        let (format, up) = match self.source {
            HumanSource::Bvh => (PersonFormat::Bvh, UpAxis::Y),
            HumanSource::Positions => (PersonFormat::Positions, UpAxis::Z),
            HumanSource::H36m | HumanSource::Synthetic => return None,
        };
        Some(PersonFile {
            path: self.file.clone()?,
            format,
            units: self.units.unwrap_or_default(),
            up: self.up.unwrap_or(up),
            fps: self.fps,
            joint_map: self.joint_map.clone(),
            joints: self.joints.clone(),
            array: self.array.clone(),
        })
    }
}

/// Placement of a replayed motion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacementSpec {
    /// Shift the motion first so that its mean root position over the used
    /// clip is at the origin (recorded motion sits wherever the capture
    /// volume put it; this makes `position` the centre of its activity).
    #[serde(default)]
    pub recentre: bool,
    /// Translation on the floor (x, y), metres, applied after the yaw.
    #[serde(default)]
    pub position: [f64; 2],
    /// Rotation about the world z axis, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Simulation time at which the motion starts, seconds.
    #[serde(default)]
    pub time_offset_s: f64,
    /// Each seed shifts the start by a uniform draw in ±this, seconds (the
    /// same shift for every condition of the seed), so seeds see the person
    /// at different moments of the task.
    #[serde(default)]
    pub time_jitter_s: f64,
    /// Playback rate (1 = real time).
    #[serde(default = "one")]
    pub rate: f64,
}

impl Default for PlacementSpec {
    fn default() -> Self {
        PlacementSpec {
            recentre: false,
            position: [0.0, 0.0],
            yaw_deg: 0.0,
            time_offset_s: 0.0,
            time_jitter_s: 0.0,
            rate: 1.0,
        }
    }
}

/// Rates and duration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingSpec {
    /// Physics rate, Hz.
    #[serde(default = "default_physics_hz")]
    pub physics_hz: u32,
    /// Control rate, Hz (divides the physics rate).
    #[serde(default = "default_control_hz")]
    pub control_hz: u32,
    /// Replanning rate, Hz (divides the control rate).
    #[serde(default = "default_replan_hz")]
    pub replan_hz: u32,
    /// Episode length, seconds.
    #[serde(default = "default_duration")]
    pub duration_s: f64,
}

impl Default for TimingSpec {
    fn default() -> Self {
        TimingSpec {
            physics_hz: default_physics_hz(),
            control_hz: default_control_hz(),
            replan_hz: default_replan_hz(),
            duration_s: default_duration(),
        }
    }
}

/// Sensor imperfections applied to the observed human, and the filter the
/// robot runs on what it observes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensingSpec {
    /// Standard deviation of Gaussian position noise per joint, metres.
    #[serde(default)]
    pub position_noise_m: f64,
    /// Probability that a joint is missing in a frame (held from the last frame).
    #[serde(default)]
    pub joint_dropout: f64,
    /// Delay between the world and the observation, seconds.
    #[serde(default)]
    pub latency_s: f64,
    /// The filter run on every observed window before any predictor sees
    /// it (`kalman-ca`, the default, or `none`; see
    /// [`crate::predict::input`]). It does nothing without position noise.
    #[serde(default = "default_filter")]
    pub filter: ObservationFilter,
}

impl Default for SensingSpec {
    fn default() -> Self {
        SensingSpec {
            position_noise_m: 0.0,
            joint_dropout: 0.0,
            latency_s: 0.0,
            filter: default_filter(),
        }
    }
}

fn default_filter() -> ObservationFilter {
    ObservationFilter::KalmanCa
}

/// What to do when the unseen-motion detector rejects an observation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum UmdFallback {
    /// Stop and hold until the observation is accepted again.
    ProtectiveStop,
    /// Keep planning with the reactive obstacle at reduced speed.
    SlowDown,
    /// Plan around the current pose held static with a large inflation.
    #[default]
    ReactiveInflated,
    /// Plan around a constant-velocity forecast of the observation, inflated
    /// by 0.1 m.
    ConstantVelocity,
}

/// How a Bayesian forecast's σ becomes the planner's region.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Inflation {
    /// λσ (the paper's; λ = `predictor.lambda`).
    #[default]
    Gaussian,
    /// The conformal factor of each frame at `predictor.alpha`.
    Conformal,
}

/// The motion predictor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PredictorSpec {
    /// Model folder of the Bayesian predictor (bnn-* conditions), relative
    /// to the scenario file; default: the shipped `models/fmp-default`
    /// (relative to the working directory, the repository root).
    #[serde(default)]
    pub model: Option<PathBuf>,
    /// Model folder of the deterministic seq2seq baseline (default: the
    /// shipped `models/seq2seq-default`, as for `model`).
    #[serde(default)]
    pub seq2seq_model: Option<PathBuf>,
    /// Sampled futures per prediction.
    #[serde(default = "default_samples")]
    pub samples: usize,
    /// Inflation factor λ on σ (`inflation = "gaussian"`).
    #[serde(default = "default_lambda")]
    pub lambda: f64,
    /// How `bnn-oms` turns the selected sample's σ into a region: `gaussian`
    /// (λσ, the paper's) or `conformal` (the model's calibrated factor per
    /// frame at `alpha`, [`crate::predict::conformal`]; T* from the same
    /// radii).
    #[serde(default)]
    pub inflation: Inflation,
    /// Miscoverage α of the conformal region: one of the levels `safehri
    /// calibrate` fits ([`crate::predict::conformal::ALPHAS`]; default 0.05).
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    /// Trust threshold e_max for T*, metres.
    #[serde(default = "default_e_max")]
    pub e_max_m: f64,
    /// What a UMD rejection does.
    #[serde(default)]
    pub umd_fallback: UmdFallback,
}

impl Default for PredictorSpec {
    fn default() -> Self {
        PredictorSpec {
            model: None,
            seq2seq_model: None,
            samples: default_samples(),
            lambda: default_lambda(),
            inflation: Inflation::default(),
            alpha: default_alpha(),
            e_max_m: default_e_max(),
            umd_fallback: UmdFallback::default(),
        }
    }
}

/// Planner parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerSpec {
    /// Waypoints over the horizon, one per planner step of
    /// [`crate::plan::DT`] (0.04 s): the planning horizon is
    /// `waypoints × 0.04 s` (2 s at the default 50).
    #[serde(default = "default_waypoints")]
    pub waypoints: usize,
    /// Required clearance from the (inflated) human, metres.
    #[serde(default = "default_margin")]
    pub margin_m: f64,
    /// CHOMP iteration budget per replan.
    #[serde(default = "default_iterations")]
    pub iterations: usize,
    /// Wall-clock safety net per replan, milliseconds (absent, the
    /// default: none; the iteration budget alone ends CHOMP, which keeps
    /// episodes deterministic; a budget that binds makes results
    /// machine-dependent).
    #[serde(default)]
    pub budget_ms: Option<f64>,
    /// Run the QP refinement after CHOMP.
    #[serde(default = "yes")]
    pub qp: bool,
    /// Waypoints whose clearance the QP certifies at most (T* beyond it is
    /// left to CHOMP's cost); absent: 25 (1 s), `QpConfig`'s default; the
    /// plan's `waypoints` certifies the whole trusted horizon.
    #[serde(default)]
    pub max_certified: Option<usize>,
}

impl Default for PlannerSpec {
    fn default() -> Self {
        PlannerSpec {
            waypoints: default_waypoints(),
            margin_m: default_margin(),
            iterations: default_iterations(),
            budget_ms: None,
            qp: true,
            max_certified: None,
        }
    }
}

/// ISO/TS 15066 power and force limiting parameters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PflSpec {
    /// The payload the arm carries, kg (`m_L` in the effective mass
    /// `m_R = M/2 + m_L`).
    #[serde(default)]
    pub payload_kg: f64,
    /// Limits per body region (`face`, `chest`, ... as in results) replacing
    /// the standard's Tables A.2 and A.3; when given, every region must be.
    #[serde(default)]
    pub regions: Option<std::collections::BTreeMap<String, RegionLimits>>,
}

impl PflSpec {
    /// The body-region table the monitor classifies contacts with: the
    /// override if the scenario gives one, else the standard's.
    pub fn table(&self) -> PflTable {
        match &self.regions {
            Some(regions) => PflTable::new(BodyRegion::ALL.map(|r| {
                regions
                    .get(r.as_str())
                    .copied()
                    .unwrap_or_else(|| r.limits())
            })),
            None => PflTable::default(),
        }
    }
}

fn one() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}
fn default_dwell() -> f64 {
    0.5
}
fn default_cycles() -> usize {
    2
}
fn default_goal_tolerance() -> f64 {
    0.05
}
fn default_physics_hz() -> u32 {
    500
}
fn default_control_hz() -> u32 {
    50
}
fn default_replan_hz() -> u32 {
    5
}
fn default_duration() -> f64 {
    20.0
}

impl PredictorSpec {
    /// The Bayesian model's folder.
    pub fn model_path(&self) -> PathBuf {
        self.model
            .clone()
            .unwrap_or_else(|| PathBuf::from("models/fmp-default"))
    }

    /// The seq2seq model's folder.
    pub fn seq2seq_path(&self) -> PathBuf {
        self.seq2seq_model
            .clone()
            .unwrap_or_else(|| PathBuf::from("models/seq2seq-default"))
    }
}
fn default_samples() -> usize {
    64
}
fn default_lambda() -> f64 {
    1.28
}
fn default_alpha() -> f64 {
    0.05
}
fn default_e_max() -> f64 {
    0.20
}
fn default_waypoints() -> usize {
    50
}
fn default_margin() -> f64 {
    0.05
}
fn default_iterations() -> usize {
    30
}

/// Why a scenario file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key or a value of the wrong type.
    #[error("{}:{line}:{column}: {message}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A value that parses but makes no sense.
    #[error("{}: {place}: {problem}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The key path, e.g. `humans[1].subaction`.
        place: String,
        /// What is wrong and what is expected.
        problem: String,
    },
}

impl ScenarioSpec {
    /// Reads and validates a scenario file; relative paths are made relative
    /// to the file's folder.
    pub fn load(file: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(file).map_err(|source| ScenarioError::Io {
            file: file.into(),
            source,
        })?;
        let mut spec = Self::parse(file, &text)?;
        let dir = file.parent().unwrap_or(Path::new(""));
        let resolve = |p: &mut PathBuf| {
            if p.is_relative() {
                *p = dir.join(&*p);
            }
        };
        resolve(&mut spec.robot.urdf);
        spec.robot.package_paths.iter_mut().for_each(resolve);
        spec.environment
            .iter_mut()
            .for_each(|o| resolve(&mut o.urdf));
        spec.predictor.model.iter_mut().for_each(resolve);
        spec.humans
            .iter_mut()
            .for_each(|h| h.file.iter_mut().for_each(resolve));
        spec.predictor.seq2seq_model.iter_mut().for_each(resolve);
        Ok(spec)
    }

    /// Parses and validates scenario text; `file` names it in errors.
    pub fn parse(file: &Path, text: &str) -> Result<Self, ScenarioError> {
        let mut spec: ScenarioSpec =
            toml::from_str(text).map_err(|e| toml_error::parse_error(file, text, &e))?;
        spec.validate(file)?;
        spec.file = Some(file.to_owned());
        Ok(spec)
    }

    /// How errors name the scenario: its name and, when known, its file
    /// (`demo (scenarios/demo.toml)`).
    pub fn label(&self) -> String {
        match &self.file {
            Some(f) => format!("{} ({})", self.name, f.display()),
            None => self.name.clone(),
        }
    }
}
