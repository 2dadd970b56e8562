//! The goals part of a report: why the unfinished episodes of each
//! condition did not reach the goal they were heading for.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::{ConditionMap, nearest_rank};
use crate::scenario::EpisodeMetrics;
use crate::scenario::goal_watch::MissReason;

/// The reasons, in the order a miss is classified.
const REASONS: [MissReason; 7] = [
    MissReason::Dwell,
    MissReason::Tracking,
    MissReason::Held,
    MissReason::Slowed,
    MissReason::Planner,
    MissReason::PlannerBudget,
    MissReason::Time,
];

/// The unfinished episodes of a condition (distinct ones), by reason.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GoalMissSummary {
    /// Distinct episodes that ended before their task was done.
    pub unfinished: usize,
    /// Of those, per reason (`dwell`, `tracking`, ...).
    pub by_reason: BTreeMap<String, usize>,
    /// Median over them of the measured arm's closest distance to the goal
    /// it was heading for, rad.
    pub median_closest_rad: f64,
}

/// The summary of `episodes` (already distinct); `None` when every task
/// was done or the files predate the field.
pub(super) fn goal_miss_summary(episodes: &[&EpisodeMetrics]) -> Option<GoalMissSummary> {
    let misses: Vec<_> = episodes
        .iter()
        .filter_map(|e| e.goal_miss.as_ref())
        .collect();
    if misses.is_empty() {
        return None;
    }
    let mut by_reason = BTreeMap::new();
    for m in &misses {
        *by_reason.entry(m.reason.to_string()).or_insert(0) += 1;
    }
    let mut closest: Vec<f64> = misses.iter().map(|m| m.closest_rad).collect();
    Some(GoalMissSummary {
        unfinished: misses.len(),
        by_reason,
        median_closest_rad: nearest_rank(&mut closest, 0.5),
    })
}

/// The table of why goals were missed, one row per condition with an
/// unfinished episode.
pub(super) fn goal_miss_table(map: &ConditionMap) -> String {
    let rows: Vec<_> = map
        .0
        .iter()
        .filter_map(|(c, v)| v.goal_misses.as_ref().map(|g| (c, v, g)))
        .collect();
    if rows.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\nWhy the task was not done: the goal each unfinished episode was heading for, by the first reason that applies (dwell: reached, the episode ended in the dwell; tracking: the command reached it, the arm did not; held: held still most of the time; slowed: under half speed on average; planner: most replans fell back; planner_budget: most replans ran CHOMP's whole budget; time: on its way at the end).\n\n| condition | unfinished (distinct) |",
    );
    for r in REASONS {
        let _ = write!(s, " {r} |");
    }
    s.push_str(" median closest (rad) |\n|---|---|");
    s.push_str(&"---|".repeat(REASONS.len() + 1));
    s.push('\n');
    for (c, v, g) in rows {
        let _ = write!(s, "| {c} | {} of {} |", g.unfinished, v.distinct_episodes);
        for r in REASONS {
            let _ = write!(s, " {} |", g.by_reason.get(&r.to_string()).unwrap_or(&0));
        }
        let _ = writeln!(s, " {:.3} |", g.median_closest_rad);
    }
    s
}
