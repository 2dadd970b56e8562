//! What one episode measured: the plain-data record a suite writes per
//! episode and reports aggregate.

use serde::{Deserialize, Serialize};

use super::scene::Encounter;
use crate::sim::monitor::PflRecord;
use crate::sim::pfl::ContactClass;

/// Each replan's wall-clock times, ms (rounded to 0.01 ms): what a suite's
/// pooled percentiles are computed from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReplanTimes {
    /// Planning (CHOMP, the QP, fallbacks) per replan.
    pub planning_ms: Vec<f64>,
    /// Prediction and selection plus planning per replan: the closed loop's
    /// time from an observation to a plan.
    pub closed_loop_ms: Vec<f64>,
}

/// Mean and 99th percentile of a latency series, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Latency {
    /// Mean, ms.
    pub mean_ms: f64,
    /// 99th percentile (nearest rank), ms.
    pub p99_ms: f64,
}

impl Latency {
    /// Summarises samples in milliseconds (zeros when empty).
    pub fn from_samples(samples: &[f64]) -> Self {
        if samples.is_empty() {
            return Latency::default();
        }
        let mut s = samples.to_vec();
        s.sort_by(f64::total_cmp);
        let rank = ((0.99 * s.len() as f64).ceil() as usize).clamp(1, s.len());
        Latency {
            mean_ms: s.iter().sum::<f64>() / s.len() as f64,
            p99_ms: s[rank - 1],
        }
    }
}

/// Contact events per ISO/TS 15066 class.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClassCounts {
    /// The person touched a still robot.
    pub robot_still: usize,
    /// A moving robot, below the permissible speed.
    pub pfl_ok: usize,
    /// A moving robot, above the permissible speed.
    pub pfl_violation: usize,
    /// A pinned region, the robot below the clamping limit.
    #[serde(default)]
    pub clamping_ok: usize,
    /// A pinned region, the robot above the clamping limit.
    #[serde(default)]
    pub clamping_violation: usize,
}

impl ClassCounts {
    /// Counts one event of `class`.
    pub fn add(&mut self, class: ContactClass) {
        match class {
            ContactClass::RobotStill => self.robot_still += 1,
            ContactClass::PflOk => self.pfl_ok += 1,
            ContactClass::PflViolation => self.pfl_violation += 1,
            ContactClass::ClampingOk => self.clamping_ok += 1,
            ContactClass::ClampingViolation => self.clamping_violation += 1,
        }
    }

    /// Contacts made by a moving robot (every class but `robot_still`).
    pub fn moving(&self) -> usize {
        self.pfl_ok + self.clamping_ok + self.unsafe_contacts()
    }

    /// Unsafe contacts (`pfl_violation` and `clamping_violation`).
    pub fn unsafe_contacts(&self) -> usize {
        self.pfl_violation + self.clamping_violation
    }

    /// Every contact.
    pub fn total(&self) -> usize {
        self.robot_still + self.moving()
    }

    /// Adds another count.
    pub fn merge(&mut self, other: &ClassCounts) {
        self.robot_still += other.robot_still;
        self.pfl_ok += other.pfl_ok;
        self.pfl_violation += other.pfl_violation;
        self.clamping_ok += other.clamping_ok;
        self.clamping_violation += other.clamping_violation;
    }
}

/// One robot–human contact event of an episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactRecord {
    /// First tick in contact, s.
    pub start_s: f64,
    /// First tick out of contact (or the last tick), s.
    pub end_s: f64,
    /// The arm link.
    pub robot_link: String,
    /// The person touched (their index in the scene; absent in files: 0).
    #[serde(default, skip_serializing_if = "is_first")]
    pub person: usize,
    /// Segment, body region, class and speeds.
    #[serde(flatten)]
    pub pfl: PflRecord,
    /// Deepest penetration, m.
    pub max_depth_m: f64,
}

fn is_first(i: &usize) -> bool {
    *i == 0
}

fn one_person(people: &[PersonMetrics]) -> bool {
    people.len() < 2
}

/// One person's share of an episode with several people.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PersonMetrics {
    /// Robot–person contact events.
    pub contacts: usize,
    /// Of them, with the arm moving (every class but `robot_still`).
    pub moving_contacts: usize,
    /// Of them, unsafe (`pfl_violation` or `clamping_violation`).
    pub unsafe_contacts: usize,
    /// Smallest robot–person distance over the episode, m (1000 if never measured).
    pub min_clearance_m: f64,
    /// Replans whose observation of this person the UMD rejected.
    pub umd_rejections: usize,
}

/// The metrics of one episode (one scenario, condition and seed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// Scenario name.
    pub scenario: String,
    /// Condition label (a condition name, or `name@lambda=x` in a sweep).
    pub condition: String,
    /// Seed.
    pub seed: u64,
    /// Whether the robot touched a person at all.
    pub collision: bool,
    /// Robot-human contact events (start to end).
    pub collision_events: usize,
    /// Total robot-human contact time, seconds.
    pub contact_time_s: f64,
    /// Largest penetration depth, metres.
    pub max_penetration_m: f64,
    /// Smallest signed robot-human clearance, metres (negative = penetration).
    pub min_clearance_m: f64,
    /// Arm-environment contact events (the table, ...).
    #[serde(default)]
    pub environment_contacts: usize,
    /// Contact events between non-neighbouring arm links.
    #[serde(default)]
    pub self_contacts: usize,
    /// Time in ISO/TS 15066 speed-and-separation violation, seconds: the
    /// robot moving (its point nearest the person at
    /// [`crate::sim::pfl::STILL_SPEED`] or faster) with the separation
    /// below S_p.
    pub ssm_violation_s: f64,
    /// Time the robot was moving (same rule), seconds.
    #[serde(default)]
    pub robot_moving_s: f64,
    /// `ssm_violation_s / robot_moving_s` (0 when it never moved).
    #[serde(default)]
    pub ssm_violation_fraction: f64,
    /// What the seed made of each person (time shift, start shift): two
    /// episodes of a scenario with the same encounters are copies.
    #[serde(default)]
    pub encounters: Vec<Encounter>,
    /// Every robot–human contact event, with its ISO/TS 15066 class.
    #[serde(default)]
    pub contacts: Vec<ContactRecord>,
    /// What makes this episode's figures less meaningful than they look
    /// (a sensor noise outside the model's calibration, ...).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// Whether any contact was unsafe: a `pfl_violation` or a
    /// `clamping_violation` (the robot's own speed above the limit).
    #[serde(default)]
    pub unsafe_contact: bool,
    /// Whether any contact exceeded the permissible speed by the stricter,
    /// relative reading ([`crate::sim::pfl::relative_exceedance`]).
    #[serde(default)]
    pub relative_exceedance: bool,
    /// Whether any contact was made by a moving robot (not `robot_still`).
    #[serde(default)]
    pub robot_moving_contact: bool,
    /// Contact events per class.
    #[serde(default)]
    pub contacts_by_class: ClassCounts,
    /// The largest ratio of the robot's own to the permissible speed over
    /// the contacts made by a moving robot (0 without any).
    #[serde(default)]
    pub worst_speed_ratio: f64,
    /// Goals reached.
    pub goals_reached: usize,
    /// Goals the task asked for.
    pub goals_required: usize,
    /// When the task was not done: the goal the arm was heading for and
    /// why it was not reached (absent in older episode files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_miss: Option<super::goal_watch::GoalMiss>,
    /// Time at which the last required goal was reached, or the episode
    /// length if the task was not finished, seconds.
    pub task_time_s: f64,
    /// Tool path length, metres.
    pub path_length_m: f64,
    /// Mean squared joint jerk, rad²/s⁶.
    pub mean_squared_jerk: f64,
    /// Observations rejected by the unseen-motion detector.
    pub umd_rejections: usize,
    /// Replans.
    pub replans: usize,
    /// Mean trustworthy length T*, seconds (0 without a probabilistic predictor).
    pub t_star_mean_s: f64,
    /// Prediction latency.
    pub prediction_latency: Latency,
    /// Planning latency.
    pub planning_latency: Latency,
    /// Each replan's times (absent in episode files older than them).
    #[serde(default)]
    pub replan_times: ReplanTimes,
    /// Replans whose CHOMP ran its whole iteration budget (stopped by the
    /// budget, not by convergence).
    #[serde(default)]
    pub chomp_budget_hits: usize,
    /// Simulated seconds.
    pub duration_s: f64,
    /// What the safety shield did (`+shield` conditions only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield: Option<crate::shield::ShieldStats>,
    /// Per person, in scene order, when the scene has several (absent for one).
    #[serde(default, skip_serializing_if = "one_person")]
    pub people: Vec<PersonMetrics>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_summary() {
        let l = Latency::from_samples(&(1..=100).map(f64::from).collect::<Vec<_>>());
        assert!((l.mean_ms - 50.5).abs() < 1e-12);
        assert_eq!(l.p99_ms, 99.0);
        assert_eq!(Latency::from_samples(&[]), Latency::default());
    }
}
