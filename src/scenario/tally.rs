//! The episode's running totals and the metrics they end in.

use nalgebra::Vector3;

use super::metrics::{
    ClassCounts, ContactRecord, EpisodeMetrics, Latency, PersonMetrics, ReplanTimes,
};
use super::scene::Encounter;
use super::task::TaskTracker;
use crate::sim::pfl::ContactClass;
use crate::sim::{ContactKind, MonitorSummary};

/// What an episode counts while it runs: replans and their outcomes, the
/// tool point's path and the commanded joint positions.
pub struct EpisodeTally {
    encounters: Vec<Encounter>,
    prediction_ms: Vec<f64>,
    planning_ms: Vec<f64>,
    closed_loop_ms: Vec<f64>,
    chomp_budget_hits: usize,
    umd_rejections: usize,
    person_umd_rejections: Vec<usize>,
    replans: usize,
    t_star_sum: f64,
    last_tip: Option<Vector3<f64>>,
    path_length: f64,
    commanded: Vec<Vec<f64>>,
}

/// What one replan contributes to the tally.
pub struct ReplanTally {
    /// Time spent predicting and selecting, ms, where a learned model ran.
    pub prediction_ms: Option<f64>,
    /// Planning time, ms.
    pub planning_ms: f64,
    /// Whether the plan fell back because the UMD rejected an observation.
    pub umd_rejected: bool,
    /// Per person, whether the UMD rejected their observation.
    pub person_umd_rejections: Vec<bool>,
    /// Whether CHOMP stopped on its iteration budget.
    pub chomp_budget_hit: bool,
    /// T*, s.
    pub t_star_s: f64,
}

/// What the episode's tally is finished with.
pub struct EpisodeEnd<'a> {
    /// Scenario name.
    pub scenario: &'a str,
    /// Condition label.
    pub label: &'a str,
    /// Seed.
    pub seed: u64,
    /// The monitor's totals.
    pub summary: &'a MonitorSummary,
    /// The task.
    pub task: &'a TaskTracker,
    /// Physics rate, Hz.
    pub physics_hz: u32,
    /// Control rate, Hz.
    pub control_hz: u32,
    /// Episode length, s.
    pub duration_s: f64,
}

impl EpisodeTally {
    /// A tally of an episode whose people met the robot as `encounters`.
    pub fn new(encounters: Vec<Encounter>) -> Self {
        EpisodeTally {
            encounters,
            prediction_ms: Vec::new(),
            planning_ms: Vec::new(),
            closed_loop_ms: Vec::new(),
            chomp_budget_hits: 0,
            umd_rejections: 0,
            person_umd_rejections: Vec::new(),
            replans: 0,
            t_star_sum: 0.0,
            last_tip: None,
            path_length: 0.0,
            commanded: Vec::new(),
        }
    }

    /// Replans done so far.
    pub fn replans(&self) -> usize {
        self.replans
    }

    /// Counts one replan.
    pub fn replan(&mut self, r: ReplanTally) {
        if let Some(ms) = r.prediction_ms {
            self.prediction_ms.push(ms);
        }
        self.umd_rejections += usize::from(r.umd_rejected);
        if self.person_umd_rejections.len() < r.person_umd_rejections.len() {
            self.person_umd_rejections
                .resize(r.person_umd_rejections.len(), 0);
        }
        for (n, rejected) in self
            .person_umd_rejections
            .iter_mut()
            .zip(&r.person_umd_rejections)
        {
            *n += usize::from(*rejected);
        }
        self.t_star_sum += r.t_star_s;
        self.planning_ms.push(r.planning_ms);
        self.closed_loop_ms
            .push(r.prediction_ms.unwrap_or(0.0) + r.planning_ms);
        self.chomp_budget_hits += usize::from(r.chomp_budget_hit);
        self.replans += 1;
    }

    /// Counts one control tick: the command sent and where the tool point is.
    pub fn command(&mut self, q: Vec<f64>, tip: Vector3<f64>) {
        self.commanded.push(q);
        if let Some(prev) = self.last_tip {
            self.path_length += (tip - prev).norm();
        }
        self.last_tip = Some(tip);
    }

    /// Mean squared jerk of the commanded joint positions (third
    /// differences at the control rate).
    fn mean_squared_jerk(&self, control_hz: u32) -> f64 {
        let control_dt = 1.0 / control_hz as f64;
        let jerk: Vec<f64> = self
            .commanded
            .windows(4)
            .flat_map(|w| {
                (0..w[0].len()).map(move |j| {
                    (w[3][j] - 3.0 * w[2][j] + 3.0 * w[1][j] - w[0][j]) / control_dt.powi(3)
                })
            })
            .map(|v| v * v)
            .collect();
        if jerk.is_empty() {
            0.0
        } else {
            jerk.iter().sum::<f64>() / jerk.len() as f64
        }
    }

    /// The episode's metrics.
    pub fn finish(self, end: EpisodeEnd) -> EpisodeMetrics {
        let summary = end.summary;
        let human_events: Vec<_> = summary
            .events
            .iter()
            .filter(|e| e.kind == ContactKind::RobotHuman)
            .collect();
        let count = |kind: ContactKind| summary.events.iter().filter(|e| e.kind == kind).count();
        let contacts = contact_records(summary);
        let mut by_class = ClassCounts::default();
        for c in &contacts {
            by_class.add(c.pfl.class);
        }
        let moving: Vec<&ContactRecord> = contacts
            .iter()
            .filter(|c| c.pfl.class != ContactClass::RobotStill)
            .collect();
        let worst_speed_ratio = moving
            .iter()
            .map(|c| match c.pfl.permissible_speed_mps {
                Some(p) => c.pfl.robot_speed_mps / p,
                None => f64::INFINITY,
            })
            .fold(0.0, f64::max);
        let people = person_metrics(summary, &contacts, &self.person_umd_rejections);
        let robot_moving_s = summary.robot_moving_ticks as f64 / end.physics_hz as f64;
        let ssm_violation_s = summary.ssm_violation_ticks as f64 / end.physics_hz as f64;
        EpisodeMetrics {
            scenario: end.scenario.to_string(),
            condition: end.label.to_string(),
            seed: end.seed,
            collision: !human_events.is_empty(),
            collision_events: human_events.len(),
            contact_time_s: human_events.iter().map(|e| e.duration).sum(),
            max_penetration_m: human_events.iter().map(|e| e.max_depth).fold(0.0, f64::max),
            min_clearance_m: if summary.min_clearance.is_finite() {
                summary.min_clearance
            } else {
                1e3
            },
            environment_contacts: count(ContactKind::Environment),
            self_contacts: count(ContactKind::SelfContact),
            ssm_violation_s,
            robot_moving_s,
            ssm_violation_fraction: if robot_moving_s > 0.0 {
                ssm_violation_s / robot_moving_s
            } else {
                0.0
            },
            unsafe_contact: by_class.unsafe_contacts() > 0,
            relative_exceedance: contacts.iter().any(|c| c.pfl.relative_exceedance),
            robot_moving_contact: !moving.is_empty(),
            contacts_by_class: by_class,
            worst_speed_ratio,
            contacts,
            warnings: Vec::new(),
            encounters: self.encounters.clone(),
            goals_reached: end.task.reached(),
            goals_required: end.task.required(),
            goal_miss: None,
            task_time_s: end.task.done_at().unwrap_or(end.duration_s),
            path_length_m: self.path_length,
            mean_squared_jerk: self.mean_squared_jerk(end.control_hz),
            umd_rejections: self.umd_rejections,
            replans: self.replans,
            t_star_mean_s: if self.replans > 0 {
                self.t_star_sum / self.replans as f64
            } else {
                0.0
            },
            prediction_latency: Latency::from_samples(&self.prediction_ms),
            planning_latency: Latency::from_samples(&self.planning_ms),
            replan_times: ReplanTimes {
                planning_ms: self.planning_ms.iter().map(|&v| centi(v)).collect(),
                closed_loop_ms: self.closed_loop_ms.iter().map(|&v| centi(v)).collect(),
            },
            chomp_budget_hits: self.chomp_budget_hits,
            duration_s: end.duration_s,
            shield: None,
            people,
        }
    }
}

/// Each person's contacts, clearance and UMD rejections.
fn person_metrics(
    summary: &MonitorSummary,
    contacts: &[ContactRecord],
    umd_rejections: &[usize],
) -> Vec<PersonMetrics> {
    summary
        .person_min_clearance
        .iter()
        .enumerate()
        .map(|(i, &clearance)| {
            let mine = || contacts.iter().filter(move |c| c.person == i);
            PersonMetrics {
                contacts: mine().count(),
                moving_contacts: mine()
                    .filter(|c| c.pfl.class != ContactClass::RobotStill)
                    .count(),
                unsafe_contacts: mine().filter(|c| c.pfl.class.is_unsafe()).count(),
                min_clearance_m: if clearance.is_finite() {
                    clearance
                } else {
                    1e3
                },
                umd_rejections: umd_rejections.get(i).copied().unwrap_or(0),
            }
        })
        .collect()
}

/// `v` rounded to 0.01 (ms: finer than any timer's noise, and short files).
fn centi(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

/// The robot–human events of a monitor summary as episode records.
fn contact_records(summary: &MonitorSummary) -> Vec<ContactRecord> {
    summary
        .events
        .iter()
        .filter_map(|e| {
            let p = e.pfl.as_ref()?;
            Some(ContactRecord {
                start_s: e.start,
                end_s: e.end,
                robot_link: e.a.clone(),
                person: e.person.unwrap_or(0),
                pfl: p.clone(),
                max_depth_m: e.max_depth,
            })
        })
        .collect()
}
