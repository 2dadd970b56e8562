//! Why a goal was not reached. The episode watches the goal the arm heads
//! for: how close the measured arm and its command came, how much of the
//! time a shield or the separation monitor held or slowed it, and how the
//! replans went. An episode that ends before its task is done reports the
//! goal it was heading for with a reason, so that "0 of 4 goals" comes with
//! its cause (a goal the scene cannot reach at all is refused when the
//! scenario loads: an unreachable position, a joint value outside its
//! limits).

use serde::{Deserialize, Serialize};

use super::task::TaskTracker;

/// A share at or above which a cause explains the miss.
const MOST: f64 = 0.5;

/// Why the goal the episode ended on was not reached, checked in this order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissReason {
    /// The arm got within the tolerance but the episode ended during the
    /// dwell.
    Dwell,
    /// The command got within the tolerance, the measured arm did not: its
    /// motors, its mass or a contact kept it short.
    Tracking,
    /// A shield or the separation monitor held the arm still for most of
    /// the time it headed there.
    Held,
    /// It ran the arm at under half its planned speed on average.
    Slowed,
    /// Most replans replaced the primary plan (a fallback or a protective
    /// stop).
    Planner,
    /// Most replans ran CHOMP's whole iteration budget.
    PlannerBudget,
    /// None of the above: the arm was on its way when the episode ended.
    Time,
}

impl std::fmt::Display for MissReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MissReason::Dwell => "dwell",
            MissReason::Tracking => "tracking",
            MissReason::Held => "held",
            MissReason::Slowed => "slowed",
            MissReason::Planner => "planner",
            MissReason::PlannerBudget => "planner_budget",
            MissReason::Time => "time",
        })
    }
}

/// The goal an unfinished episode was heading for, and why it was not
/// reached.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoalMiss {
    /// Its index in the task's goals.
    pub goal: usize,
    /// Time the arm headed for it, s.
    pub heading_s: f64,
    /// The measured arm's closest joint-space distance to it, rad.
    pub closest_rad: f64,
    /// The command's closest joint-space distance to it, rad.
    pub command_closest_rad: f64,
    /// The tolerance it is reached within, rad.
    pub tolerance_rad: f64,
    /// Share of the control ticks with the arm held (speed fraction 0).
    pub held_share: f64,
    /// Mean speed fraction the arm ran at (1 when nothing governs it).
    pub mean_speed_fraction: f64,
    /// Share of the replans whose primary plan was replaced.
    pub fallback_share: f64,
    /// Share of the replans that ran CHOMP's whole budget.
    pub budget_share: f64,
    /// The reason, from the figures above.
    pub reason: MissReason,
}

/// The watch over the current goal (module docs).
#[derive(Clone, Debug, Default)]
pub struct GoalWatch {
    goal: Option<usize>,
    since: f64,
    closest: f64,
    command_closest: f64,
    reached_tolerance: bool,
    ticks: usize,
    held_ticks: usize,
    speed_sum: f64,
    replans: usize,
    fallbacks: usize,
    budget_hits: usize,
}

impl GoalWatch {
    /// Follows the task with the arm measured at `q` at `now`; a new
    /// current goal starts a fresh watch.
    pub fn arm(&mut self, task: &TaskTracker, q: &[f64], now: f64) {
        let current = task.current();
        if current != self.goal {
            *self = GoalWatch {
                goal: current,
                since: now,
                closest: f64::INFINITY,
                command_closest: f64::INFINITY,
                ..GoalWatch::default()
            };
        }
        if let Some(d) = task.distance_to_goal(q) {
            self.closest = self.closest.min(d);
        }
        self.reached_tolerance |= task.dwelling();
    }

    /// A control tick: the command sent and the speed fraction it ran at.
    pub fn command(&mut self, task: &TaskTracker, q_command: &[f64], speed_fraction: f64) {
        if let Some(d) = task.distance_to_goal(q_command) {
            self.command_closest = self.command_closest.min(d);
        }
        self.ticks += 1;
        self.speed_sum += speed_fraction;
        if speed_fraction <= 0.0 {
            self.held_ticks += 1;
        }
    }

    /// A replan: whether its primary plan was replaced and whether CHOMP
    /// ran its whole budget.
    pub fn replan(&mut self, fallback: bool, budget_hit: bool) {
        self.replans += 1;
        self.fallbacks += usize::from(fallback);
        self.budget_hits += usize::from(budget_hit);
    }

    /// The miss at the end of an episode at `now`, if the task is not done.
    pub fn finish(&self, task: &TaskTracker, now: f64) -> Option<GoalMiss> {
        let goal = task.current()?;
        let share = |n: usize, of: usize| n as f64 / of.max(1) as f64;
        let mut miss = GoalMiss {
            goal,
            heading_s: now - self.since,
            closest_rad: self.closest,
            command_closest_rad: self.command_closest,
            tolerance_rad: task.tolerance(),
            held_share: share(self.held_ticks, self.ticks),
            mean_speed_fraction: if self.ticks == 0 {
                1.0
            } else {
                self.speed_sum / self.ticks as f64
            },
            fallback_share: share(self.fallbacks, self.replans),
            budget_share: share(self.budget_hits, self.replans),
            reason: MissReason::Time,
        };
        miss.reason = classify(&miss, self.reached_tolerance);
        Some(miss)
    }
}

/// The first reason of [`MissReason`]'s order that the figures show.
fn classify(m: &GoalMiss, reached: bool) -> MissReason {
    if reached || m.closest_rad < m.tolerance_rad {
        MissReason::Dwell
    } else if m.command_closest_rad < m.tolerance_rad {
        MissReason::Tracking
    } else if m.held_share >= MOST {
        MissReason::Held
    } else if m.mean_speed_fraction < MOST {
        MissReason::Slowed
    } else if m.fallback_share >= MOST {
        MissReason::Planner
    } else if m.budget_share >= MOST {
        MissReason::PlannerBudget
    } else {
        MissReason::Time
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A task between two 2-joint goals, tolerance 0.1 rad.
    fn task() -> TaskTracker {
        TaskTracker::new(vec![vec![0.0, 0.0], vec![1.0, 0.0]], 0.1, 0.5, 1)
    }

    /// A watch over `task` that saw `ticks` commands at `command` with
    /// `speed` and the arm at `arm`, and `replans` replans.
    fn watched(arm: f64, command: f64, speed: f64, replans: &[(bool, bool)]) -> GoalMiss {
        let t = task();
        let mut w = GoalWatch::default();
        for k in 0..10 {
            w.arm(&t, &[arm, 0.0], 0.1 * k as f64);
            w.command(&t, &[command, 0.0], speed);
        }
        for &(fallback, budget) in replans {
            w.replan(fallback, budget);
        }
        w.finish(&t, 1.0).expect("the task is not done")
    }

    #[test]
    fn each_reason_is_given_when_its_figures_show_it() {
        let ok = [(false, false); 4];
        assert_eq!(watched(0.95, 1.0, 1.0, &ok).reason, MissReason::Dwell);
        assert_eq!(watched(0.5, 0.95, 1.0, &ok).reason, MissReason::Tracking);
        assert_eq!(watched(0.2, 0.2, 0.0, &ok).reason, MissReason::Held);
        assert_eq!(watched(0.2, 0.2, 0.3, &ok).reason, MissReason::Slowed);
        let fallbacks = [(true, false), (true, true), (false, false)];
        assert_eq!(
            watched(0.2, 0.2, 1.0, &fallbacks).reason,
            MissReason::Planner
        );
        let budget = [(false, true), (false, true), (false, false)];
        assert_eq!(
            watched(0.2, 0.2, 1.0, &budget).reason,
            MissReason::PlannerBudget
        );
        let m = watched(0.2, 0.3, 0.8, &ok);
        assert_eq!(m.reason, MissReason::Time);
        assert_eq!(m.goal, 1);
        assert!((m.closest_rad - 0.8).abs() < 1e-12);
        assert!((m.command_closest_rad - 0.7).abs() < 1e-12);
        assert!((m.mean_speed_fraction - 0.8).abs() < 1e-12);
        assert!((m.heading_s - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_done_task_has_no_miss_and_a_new_goal_starts_a_fresh_watch() {
        let mut t = TaskTracker::new(vec![vec![0.0], vec![1.0]], 0.1, 0.0, 1);
        let mut w = GoalWatch::default();
        w.arm(&t, &[0.0], 0.0);
        w.command(&t, &[0.0], 0.0);
        assert_eq!(w.finish(&t, 0.0).unwrap().held_share, 1.0);
        // Reach goal 1 (no dwell): the task of one cycle over two goals
        // heads back for goal 0.
        t.update(&[1.0], 1.0);
        t.update(&[1.0], 1.0);
        w.arm(&t, &[1.0], 1.0);
        let m = w.finish(&t, 1.0).unwrap();
        assert_eq!((m.goal, m.held_share), (0, 0.0), "a fresh watch");
        t.update(&[0.0], 2.0);
        t.update(&[0.0], 2.0);
        assert!(w.finish(&t, 2.0).is_none(), "the task is done");
    }
}
