//! The checks of a parsed scenario: every number within a physically
//! sensible range and every combination consistent, each refusal naming the
//! key, the value and what is allowed. They run before anything is built,
//! so no number of a scenario sizes an allocation or a loop unchecked.

use std::f64::consts::PI;
use std::path::Path;

use super::{
    HumanSource, HumanSpec, PflSpec, PlannerSpec, PredictorSpec, ScenarioError, ScenarioSpec,
    SensingSpec, TaskSpec, TimingSpec, TravelSpec,
};
use crate::motion::synth::bounds::{ANGLE_DEG, Bounds, COORDINATE_M, DURATION_S, SHIFT_S, SPAN_S};
use crate::motion::synth::{SYNTHETIC_ACTIONS, SyntheticSet};
use crate::scenario::condition::RunCondition;
use crate::shield::reach::MAX_TRAVEL_FRAMES;
use crate::sim::pfl::BodyRegion;

/// A goal's tolerance, joint-space distance.
const TOLERANCE_RAD: Bounds = Bounds::above(0.0, PI, "radians");
/// A tool point's offset from its link's origin.
const TOOL_OFFSET_M: Bounds = Bounds::closed(-2.0, 2.0, "metres");
/// A joint-space goal's value (radians, or metres for a sliding joint); the
/// runner checks it against the robot's limits.
const JOINT_VALUE: Bounds = Bounds::closed(-100.0, 100.0, "joint positions (rad or m)");
/// Times the goals are visited.
const CYCLES: (usize, usize) = (1, 1000);
/// Physics rate, Hz.
const PHYSICS_HZ: (u32, u32) = (100, 10_000);
/// A person's playback rate.
const PLAYBACK_RATE: Bounds = Bounds::closed(0.1, 4.0, "a playback rate");
/// Sensor noise, metres.
const NOISE_M: Bounds = Bounds::below(0.0, 1.0, "metres");
/// Probability that a joint drops out.
const DROPOUT: Bounds = Bounds::below(0.0, 1.0, "a probability");
/// Sensor latency, seconds.
const LATENCY_S: Bounds = Bounds::below(0.0, 2.0, "seconds");
/// How far ahead the shield yields to the forecast (the forecasts reach 2 s).
const LOOKAHEAD_S: Bounds = Bounds::closed(0.0, 2.0, "seconds");
/// Sampled futures per prediction.
const SAMPLES: (usize, usize) = (1, 1024);
/// Inflation factor λ on σ.
const LAMBDA: Bounds = Bounds::closed(0.0, 10.0, "a factor");
/// Trust threshold e_max, metres.
const E_MAX_M: Bounds = Bounds::above(0.0, 10.0, "metres");
/// Planner waypoints.
const WAYPOINTS: (usize, usize) = (3, 500);
/// Required clearance, metres.
const MARGIN_M: Bounds = Bounds::below(0.0, 1.0, "metres");
/// CHOMP iterations per replan.
const ITERATIONS: (usize, usize) = (1, 1000);
/// Wall-clock budget per replan, milliseconds.
const BUDGET_MS: Bounds = Bounds::above(0.0, 60_000.0, "milliseconds");

/// A speed bound of the person, m/s.
const HUMAN_SPEED: Bounds = Bounds::above(0.0, 20.0, "m/s");
/// The arm's settling time after a stop, s.
const SETTLE_S: Bounds = Bounds::below(0.0, 10.0, "seconds");
/// The arm's residual speed per unit of the speed it braked from.
const SETTLE_GAIN: Bounds = Bounds::below(0.0, 100.0, "a factor");
/// Where a second settling staircase starts, |q| of its joint, rad.
const SETTLE_AWAY_ABS: Bounds = Bounds::below(0.0, 10.0, "rad");
/// The arm's residual speed after braking from rest, m/s.
const SETTLE_FLOOR: Bounds = Bounds::below(0.0, 10.0, "m/s");
/// A braking deceleration, rad/s².
const BRAKING: Bounds = Bounds::above(0.0, 1000.0, "rad/s^2");
/// A probability per episode, exclusive of 0 and 1.
const PROBABILITY: Bounds = Bounds::open(0.0, 1.0, "a probability");
/// A geometric margin of the shield, m.
const SHIELD_MARGIN_M: Bounds = Bounds::below(0.0, 1.0, "metres");
/// The frame period of a travel envelope, s.
const TRAVEL_STEP_S: Bounds = Bounds::above(0.0, 1.0, "seconds");
/// A travel envelope's entry, m.
const TRAVEL_M: Bounds = Bounds::closed(0.0, 100.0, "metres");

/// A payload, kg.
const PAYLOAD_KG: Bounds = Bounds::below(0.0, 1000.0, "kilograms");
/// A body region's maximum quasi-static force, N.
const FORCE_N: Bounds = Bounds::above(0.0, 10_000.0, "newtons");
/// A body region's effective spring constant, N/mm.
const SPRING_N_PER_MM: Bounds = Bounds::above(0.0, 10_000.0, "N/mm");
/// A body region's effective mass, kg.
const REGION_MASS_KG: Bounds = Bounds::above(0.0, 1000.0, "kilograms");

/// A key and what is wrong with its value.
type Problem = (String, String);

use crate::motion::MAX_PEOPLE;

/// `value` within `bounds`, else a problem at `place`.
fn number(place: &str, bounds: &Bounds, value: f64) -> Result<(), Problem> {
    bounds.check(value).map_err(|e| (place.to_string(), e))
}

/// Every value within `bounds`, else a problem at `place[i]`.
fn numbers(place: &str, bounds: &Bounds, values: &[f64]) -> Result<(), Problem> {
    bounds
        .check_all(values)
        .map_err(|(i, e)| (format!("{place}[{i}]"), e))
}

/// A count in `lo..=hi`, else a problem at `place`.
fn count<T: PartialOrd + std::fmt::Display>(
    place: &str,
    value: T,
    (lo, hi): (T, T),
) -> Result<(), Problem> {
    if value >= lo && value <= hi {
        Ok(())
    } else {
        Err((place.to_string(), format!("{value}: expected {lo} to {hi}")))
    }
}

impl ScenarioSpec {
    /// Checks values that parse but are out of range or inconsistent.
    pub fn validate(&self, file: &Path) -> Result<(), ScenarioError> {
        self.check()
            .map_err(|(place, problem)| ScenarioError::Invalid {
                file: file.into(),
                place,
                problem,
            })
    }

    /// Every section's checks, in file order.
    fn check(&self) -> Result<(), Problem> {
        self.check_header()?;
        self.check_places()?;
        self.task.check()?;
        if self.humans.len() > MAX_PEOPLE {
            return Err((
                "humans".into(),
                format!(
                    "{} people; a scenario has at most {MAX_PEOPLE} [[humans]]",
                    self.humans.len()
                ),
            ));
        }
        for (i, h) in self.humans.iter().enumerate() {
            h.check(&format!("humans[{i}]"))?;
        }
        self.timing.check()?;
        self.sensing.check()?;
        self.predictor.check()?;
        self.planner.check()?;
        self.pfl.check()?;
        self.check_shield()
    }

    /// Name, seeds and conditions.
    fn check_header(&self) -> Result<(), Problem> {
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err((
                "name".into(),
                format!(
                    "'{}' must be non-empty letters, digits, '-' or '_'",
                    self.name
                ),
            ));
        }
        if self.seeds.is_empty() {
            return Err(("seeds".into(), "at least one seed is needed".into()));
        }
        if self.conditions.is_empty() {
            return Err((
                "conditions".into(),
                "at least one condition is needed".into(),
            ));
        }
        for (i, c) in self.conditions.iter().enumerate() {
            if let Err(problem) = c.parse::<RunCondition>() {
                return Err((format!("conditions[{i}]"), problem));
            }
            if self.conditions[..i].contains(c) {
                return Err((format!("conditions[{i}]"), format!("'{c}' is listed twice")));
            }
        }
        Ok(())
    }

    /// Where the robot and the objects stand.
    fn check_places(&self) -> Result<(), Problem> {
        numbers("robot.base", &COORDINATE_M, &self.robot.base)?;
        number("robot.base_yaw_deg", &ANGLE_DEG, self.robot.base_yaw_deg)?;
        numbers("robot.tool_offset", &TOOL_OFFSET_M, &self.robot.tool_offset)?;
        for (i, o) in self.environment.iter().enumerate() {
            numbers(
                &format!("environment[{i}].position"),
                &COORDINATE_M,
                &o.position,
            )?;
            number(&format!("environment[{i}].yaw_deg"), &ANGLE_DEG, o.yaw_deg)?;
        }
        Ok(())
    }
}

impl TaskSpec {
    fn check(&self) -> Result<(), Problem> {
        if self.goals.len() < 2 {
            return Err((
                "task.goals".into(),
                "a pick-and-place task needs at least two goals".into(),
            ));
        }
        for (i, g) in self.goals.iter().enumerate() {
            let place = format!("task.goals[{i}]");
            match (&g.joints, &g.position) {
                (Some(q), None) if !q.is_empty() => {
                    numbers(&format!("{place}.joints"), &JOINT_VALUE, q)?
                }
                (None, Some(p)) => numbers(&format!("{place}.position"), &COORDINATE_M, p)?,
                _ => {
                    return Err((
                        place,
                        "give exactly one of `joints = [...]` or `position = [x, y, z]`".into(),
                    ));
                }
            }
        }
        number("task.dwell_s", &SPAN_S, self.dwell_s)?;
        number("task.tolerance_rad", &TOLERANCE_RAD, self.tolerance_rad)?;
        count("task.cycles", self.cycles, CYCLES)
    }
}

impl HumanSpec {
    /// Checks one person; `at` is its place (`humans[i]`).
    fn check(&self, at: &str) -> Result<(), Problem> {
        let place = |k: &str| format!("{at}.{k}");
        self.check_source(at)?;
        if let Some(s) = self.subaction
            && !(s == 1 || s == 2)
        {
            return Err((place("subaction"), format!("{s}: expected 1 or 2")));
        }
        number(&place("start_s"), &SPAN_S, self.start_s)?;
        number(&place("start_jitter_s"), &SPAN_S, self.start_jitter_s)?;
        if let Some(d) = self.duration_s {
            number(&place("duration_s"), &DURATION_S, d)?;
        }
        let p = &self.placement;
        numbers(&place("placement.position"), &COORDINATE_M, &p.position)?;
        number(&place("placement.yaw_deg"), &ANGLE_DEG, p.yaw_deg)?;
        number(&place("placement.time_offset_s"), &SHIFT_S, p.time_offset_s)?;
        number(&place("placement.time_jitter_s"), &SPAN_S, p.time_jitter_s)?;
        number(&place("placement.rate"), &PLAYBACK_RATE, p.rate)
    }

    /// Where the motion comes from: the keys each source needs (and no key
    /// of another source), a valid script, a known built-in sequence, a
    /// file's frame rate and joint map.
    fn check_source(&self, at: &str) -> Result<(), Problem> {
        let place = |k: &str| format!("{at}.{k}");
        let file_source = matches!(self.source, HumanSource::Bvh | HumanSource::Positions);
        let file_keys = [
            ("file", self.file.is_some()),
            ("units", self.units.is_some()),
            ("up", self.up.is_some()),
            ("fps", self.fps.is_some()),
            ("joint_map", self.joint_map.is_some()),
            ("joints", self.joints.is_some()),
            ("array", self.array.is_some()),
        ];
        let clip_keys = [
            ("subject", self.subject.is_some()),
            ("action", self.action.is_some()),
            ("subaction", self.subaction.is_some()),
            ("script", self.script.is_some()),
        ];
        let (foreign, owners) = if file_source {
            (&clip_keys[..], "h36m and synthetic")
        } else {
            (&file_keys[..], "bvh and positions")
        };
        if let Some((key, _)) = foreign.iter().find(|(_, given)| *given) {
            return Err((place(key), format!("only {owners} people have `{key}`")));
        }
        match self.source {
            HumanSource::H36m => {
                if self.subject.is_none() || self.action.is_none() {
                    return Err((
                        place("source"),
                        "an h36m person needs `subject` and `action`".into(),
                    ));
                }
                if self.script.is_some() {
                    return Err((
                        place("script"),
                        "only synthetic people have a script".into(),
                    ));
                }
                Ok(())
            }
            HumanSource::Synthetic => match (&self.script, &self.action) {
                (Some(script), None) => script.check().map_err(|e| (place("script"), e)),
                (None, Some(action)) => {
                    if SyntheticSet::script(action, self.subaction.unwrap_or(1)).is_none() {
                        return Err((
                            place("action"),
                            format!(
                                "'{action}' is not a built-in synthetic sequence; expected one of {}",
                                SYNTHETIC_ACTIONS.join(", ")
                            ),
                        ));
                    }
                    Ok(())
                }
                _ => Err((
                    place("source"),
                    "a synthetic person needs exactly one of `script` or `action`".into(),
                )),
            },
            HumanSource::Bvh | HumanSource::Positions => self.check_file(at),
        }
    }

    /// The keys of a person from a motion file: a `file`, and the reading
    /// keys that fit its format ([`crate::motion::person_file::PersonFile::check`]).
    fn check_file(&self, at: &str) -> Result<(), Problem> {
        let Some(person) = self.person_file() else {
            return Err((
                format!("{at}.file"),
                format!(
                    "a {} person needs `file = \"...\"`",
                    if self.source == HumanSource::Bvh {
                        "bvh"
                    } else {
                        "positions"
                    }
                ),
            ));
        };
        person
            .check()
            .map_err(|(key, problem)| (format!("{at}.{key}"), problem))
    }
}

impl TimingSpec {
    fn check(&self) -> Result<(), Problem> {
        count("timing.physics_hz", self.physics_hz, PHYSICS_HZ)?;
        count("timing.control_hz", self.control_hz, (1, self.physics_hz))?;
        count("timing.replan_hz", self.replan_hz, (1, self.control_hz))?;
        if !self.physics_hz.is_multiple_of(self.control_hz) {
            return Err((
                "timing.control_hz".into(),
                format!(
                    "{} Hz must divide physics_hz = {}",
                    self.control_hz, self.physics_hz
                ),
            ));
        }
        if !self.control_hz.is_multiple_of(self.replan_hz) {
            return Err((
                "timing.replan_hz".into(),
                format!(
                    "{} Hz must divide control_hz = {}",
                    self.replan_hz, self.control_hz
                ),
            ));
        }
        number("timing.duration_s", &DURATION_S, self.duration_s)
    }
}

impl SensingSpec {
    fn check(&self) -> Result<(), Problem> {
        number("sensing.position_noise_m", &NOISE_M, self.position_noise_m)?;
        number("sensing.joint_dropout", &DROPOUT, self.joint_dropout)?;
        number("sensing.latency_s", &LATENCY_S, self.latency_s)
    }
}

impl PredictorSpec {
    fn check(&self) -> Result<(), Problem> {
        count("predictor.samples", self.samples, SAMPLES)?;
        number("predictor.lambda", &LAMBDA, self.lambda)?;
        if !crate::predict::conformal::ALPHAS
            .iter()
            .any(|a| (a - self.alpha).abs() < 1e-12)
        {
            return Err((
                "predictor.alpha".into(),
                format!(
                    "is {}; expected one of {:?} (the levels `safehri calibrate` fits)",
                    self.alpha,
                    crate::predict::conformal::ALPHAS
                ),
            ));
        }
        number("predictor.e_max_m", &E_MAX_M, self.e_max_m)
    }
}

impl PlannerSpec {
    fn check(&self) -> Result<(), Problem> {
        count("planner.waypoints", self.waypoints, WAYPOINTS)?;
        number("planner.margin_m", &MARGIN_M, self.margin_m)?;
        count("planner.iterations", self.iterations, ITERATIONS)?;
        if let Some(m) = self.max_certified {
            count("planner.max_certified", m, WAYPOINTS)?;
        }
        match self.budget_ms {
            Some(b) => number("planner.budget_ms", &BUDGET_MS, b),
            None => Ok(()),
        }
    }
}

/// `[shield.travel]`: a positive frame period and, per group, 1 to
/// [`MAX_TRAVEL_FRAMES`] finite non-negative entries that never decrease,
/// as many for each group.
fn check_travel(t: &TravelSpec) -> Result<(), Problem> {
    number("shield.travel.step_s", &TRAVEL_STEP_S, t.step_s)?;
    let len = t.trunk_m.len();
    for (key, v) in t.groups() {
        let place = format!("shield.travel.{key}");
        if v.is_empty() || v.len() > MAX_TRAVEL_FRAMES || v.len() != len {
            return Err((
                place,
                format!(
                    "has {} entries; give 1 to {MAX_TRAVEL_FRAMES}, as many as trunk_m ({len})",
                    v.len()
                ),
            ));
        }
        for (k, &d) in v.iter().enumerate() {
            number(&format!("{place}[{k}]"), &TRAVEL_M, d)?;
            if k > 0 && d < v[k - 1] {
                return Err((
                    format!("{place}[{k}]"),
                    format!(
                        "is {d} m, less than the {} m before it: travel in more frames cannot be shorter",
                        v[k - 1]
                    ),
                ));
            }
        }
    }
    Ok(())
}

impl ScenarioSpec {
    /// The settling windows: as many gains as windows, the windows' ends
    /// increasing, every figure in range.
    fn check_settling(s: &super::ShieldSpec) -> Result<(), Problem> {
        Self::check_staircase("shield.", &s.settle_s, &s.settle_gain)?;
        if let Some(a) = &s.settle_away {
            Self::check_staircase("shield.settle_away.", &a.settle_s, &a.settle_gain)?;
            number(
                "shield.settle_away.min_abs_rad",
                &SETTLE_AWAY_ABS,
                a.min_abs_rad,
            )?;
        }
        number("shield.settle_floor_m_s", &SETTLE_FLOOR, s.settle_floor_m_s)
    }

    /// One staircase (keys `<prefix>settle_s` and `<prefix>settle_gain`): as
    /// many gains as windows, the windows' ends increasing, every figure in
    /// range.
    fn check_staircase(prefix: &str, ends: &[f64], gains: &[f64]) -> Result<(), Problem> {
        if ends.is_empty() || ends.len() != gains.len() {
            return Err((
                format!("{prefix}settle_gain"),
                format!(
                    "{} gains for {} settling windows ({prefix}settle_s): give one gain per window",
                    gains.len(),
                    ends.len()
                ),
            ));
        }
        for (&t, &g) in ends.iter().zip(gains) {
            number(&format!("{prefix}settle_s"), &SETTLE_S, t)?;
            number(&format!("{prefix}settle_gain"), &SETTLE_GAIN, g)?;
        }
        if ends.windows(2).any(|w| w[1] <= w[0]) {
            return Err((
                format!("{prefix}settle_s"),
                format!("{ends:?}: the windows' ends must increase"),
            ));
        }
        Ok(())
    }

    /// The shield's bounds: positive and finite; its latency not below the
    /// sensor's (the observation is at least that old).
    fn check_shield(&self) -> Result<(), Problem> {
        let s = &self.shield;
        number("shield.human_speed_m_s", &HUMAN_SPEED, s.human_speed_m_s)?;
        if let Some(v) = s.leg_speed_m_s {
            number("shield.leg_speed_m_s", &HUMAN_SPEED, v)?;
        }
        if let Some(v) = s.trunk_speed_m_s {
            number("shield.trunk_speed_m_s", &HUMAN_SPEED, v)?;
        }
        if let Some(t) = &s.travel {
            check_travel(t)?;
        }
        number("shield.braking_rad_s2", &BRAKING, s.braking_rad_s2)?;
        number(
            "shield.tracking_margin_m",
            &SHIELD_MARGIN_M,
            s.tracking_margin_m,
        )?;
        Self::check_settling(s)?;
        if let Some(m) = s.measurement_margin_m {
            number("shield.measurement_margin_m", &SHIELD_MARGIN_M, m)?;
        }
        number(
            "shield.margin_probability",
            &PROBABILITY,
            s.margin_probability,
        )?;
        number("shield.lookahead_s", &LOOKAHEAD_S, s.lookahead_s)?;
        if let Some(l) = s.latency_s {
            number("shield.latency_s", &LATENCY_S, l)?;
            if l < self.sensing.latency_s {
                return Err((
                    "shield.latency_s".into(),
                    format!(
                        "{l}: below sensing.latency_s = {}; the shield's observation is at least as old as the sensor's",
                        self.sensing.latency_s
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl PflSpec {
    /// A payload of zero or more; an override table names only body
    /// regions, names every one, and gives positive limits.
    fn check(&self) -> Result<(), Problem> {
        number("pfl.payload_kg", &PAYLOAD_KG, self.payload_kg)?;
        let Some(regions) = &self.regions else {
            return Ok(());
        };
        let names: Vec<&str> = BodyRegion::ALL.iter().map(|r| r.as_str()).collect();
        for (name, limits) in regions {
            if BodyRegion::from_name(name).is_none() {
                return Err((
                    format!("pfl.regions.{name}"),
                    format!("not a body region: expected one of {}", names.join(", ")),
                ));
            }
            let place = format!("pfl.regions.{name}");
            number(
                &format!("{place}.max_force_n"),
                &FORCE_N,
                limits.max_force_n,
            )?;
            number(
                &format!("{place}.spring_n_per_mm"),
                &SPRING_N_PER_MM,
                limits.spring_n_per_mm,
            )?;
            number(&format!("{place}.mass_kg"), &REGION_MASS_KG, limits.mass_kg)?;
        }
        if let Some(missing) = names.iter().find(|n| !regions.contains_key(**n)) {
            return Err((
                format!("pfl.regions.{missing}"),
                format!(
                    "missing: a body-region table must give every region ({})",
                    names.join(", ")
                ),
            ));
        }
        Ok(())
    }
}
