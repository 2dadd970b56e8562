//! Aggregating episode results into a report: per condition (overall and per
//! scenario) collision rates with Wilson 95% intervals, a paired comparison
//! against `none` by McNemar's exact test, clearance and task time, and the
//! λ sweep beside `none`, `reactive` and `bnn-oms` on the sweep's own
//! encounters; written as JSON, CSV and markdown.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

mod goals;
mod people;
mod shield;

pub use goals::GoalMissSummary;
use goals::{goal_miss_summary, goal_miss_table};
pub use people::PersonSummary;
use people::{people_summary, people_table};
pub use shield::ShieldSummary;
use shield::{shield_summary, shield_table};

use super::stats::{McNemar, RateInterval, mcnemar_exact, wilson_interval};
use crate::scenario::EpisodeMetrics;
use crate::scenario::metrics::ClassCounts;
use crate::scenario::{Condition, RunCondition};

/// Aggregate of one condition's episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionSummary {
    /// Episodes.
    pub episodes: usize,
    /// Distinct episodes: copies of an encounter (same scenario, same
    /// shifts of every person) count once. Every rate, interval, test and
    /// mean below rests on these.
    #[serde(default)]
    pub distinct_episodes: usize,
    /// Episodes with at least one robot-human contact.
    pub collisions: usize,
    /// `collisions / episodes`.
    pub collision_rate: f64,
    /// Wilson 95% interval of the collision rate.
    pub collision_rate_ci95: RateInterval,
    /// Episodes with at least one unsafe contact (ISO/TS 15066
    /// `pfl_violation` or `clamping_violation`: the robot's own speed).
    #[serde(default)]
    pub unsafe_contacts: usize,
    /// `unsafe_contacts / episodes`.
    #[serde(default)]
    pub unsafe_contact_rate: f64,
    /// Wilson 95% interval of the unsafe-contact rate.
    #[serde(default)]
    pub unsafe_contact_rate_ci95: RateInterval,
    /// McNemar's exact test of unsafe contacts against `none`.
    #[serde(default)]
    pub unsafe_vs_none: Option<McNemar>,
    /// Episodes with a contact over the permissible speed by the stricter,
    /// relative reading, over distinct episodes.
    #[serde(default)]
    pub relative_exceedance_rate: f64,
    /// Episodes with a contact made by a moving robot, over episodes.
    #[serde(default)]
    pub robot_moving_contact_rate: f64,
    /// Contact events per class, all episodes.
    #[serde(default)]
    pub contacts_by_class: ClassCounts,
    /// Contact events per body region and class, all episodes.
    #[serde(default)]
    pub contacts_by_region: BTreeMap<String, ClassCounts>,
    /// Largest ratio of relative to permissible contact speed.
    #[serde(default)]
    pub worst_speed_ratio: f64,
    /// Mean fraction of the robot's moving time in SSM violation.
    #[serde(default)]
    pub ssm_violation_fraction: f64,
    /// Smallest clearance over all episodes, metres.
    pub min_clearance_m: f64,
    /// Median over episodes of each episode's minimum clearance, metres.
    pub median_min_clearance_m: f64,
    /// Mean task time, seconds.
    pub task_time_s: f64,
    /// Mean time in SSM violation, seconds.
    pub ssm_violation_s: f64,
    /// Mean contact time, seconds.
    pub contact_time_s: f64,
    /// Largest penetration, metres.
    pub max_penetration_m: f64,
    /// Mean goals reached.
    pub goals_reached: f64,
    /// Mean tool path length, metres.
    pub path_length_m: f64,
    /// Total UMD rejections.
    pub umd_rejections: usize,
    /// Mean T*, seconds.
    pub t_star_mean_s: f64,
    /// Mean prediction latency, ms (mean of episode means).
    pub prediction_ms: f64,
    /// Worst episode p99 prediction latency, ms.
    pub prediction_p99_ms: f64,
    /// Mean planning latency, ms.
    pub planning_ms: f64,
    /// Worst episode p99 planning latency, ms.
    pub planning_p99_ms: f64,
    /// Replans of the distinct episodes.
    #[serde(default)]
    pub replans: usize,
    /// Median planning time over every replan of the distinct episodes, ms.
    #[serde(default)]
    pub planning_pooled_median_ms: f64,
    /// 99th percentile of the planning time over every replan of the
    /// distinct episodes, ms (the figure a controller's deadline meets).
    #[serde(default)]
    pub planning_pooled_p99_ms: f64,
    /// Median closed-loop time (prediction + planning) over every replan, ms.
    #[serde(default)]
    pub closed_loop_median_ms: f64,
    /// 99th percentile of the closed-loop time over every replan, ms.
    #[serde(default)]
    pub closed_loop_p99_ms: f64,
    /// Replans whose CHOMP ran its whole iteration budget.
    #[serde(default)]
    pub chomp_budget_hits: usize,
    /// Arm-environment (table) contact events, all distinct episodes.
    #[serde(default)]
    pub environment_contacts: usize,
    /// McNemar's exact test of collisions against `none` on the same
    /// scenarios and seeds (absent for `none` itself or without pairs).
    pub vs_none: Option<McNemar>,
    /// Every episode's minimum clearance, for distributions.
    pub min_clearances_m: Vec<f64>,
    /// The episodes' warnings, each once.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// What the shield did (`+shield` conditions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield: Option<ShieldSummary>,
    /// Why the unfinished episodes did not reach their goal (absent when
    /// every task was done).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_misses: Option<GoalMissSummary>,
    /// Per person, in scene order, over the distinct episodes with several
    /// people (absent when every episode has one).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub people: Vec<PersonSummary>,
}

/// Ordered map of condition label → summary, serialised as a JSON object.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConditionMap(pub Vec<(String, ConditionSummary)>);

impl Serialize for ConditionMap {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for ConditionMap {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let map = BTreeMap::<String, ConditionSummary>::deserialize(d)?;
        let mut v: Vec<_> = map.into_iter().collect();
        v.sort_by_key(|(k, _)| condition_order(k));
        Ok(ConditionMap(v))
    }
}

impl ConditionMap {
    /// The summary of `label`, if present.
    pub fn get(&self, label: &str) -> Option<&ConditionSummary> {
        self.0.iter().find(|(k, _)| k == label).map(|(_, v)| v)
    }
}

/// The report of a suite or a scenario run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Episodes aggregated.
    pub episodes: usize,
    /// Per condition over all scenarios.
    pub conditions: ConditionMap,
    /// Per scenario, per condition.
    pub scenarios: BTreeMap<String, ConditionMap>,
    /// The λ sweep's labels (`bnn-oms@lambda=x`) beside the conditions of
    /// [`SWEEP_REFERENCES`], all counted on the encounters (scenario and
    /// seed) the sweep ran, so the sweep's points and its references rest
    /// on the same population. Absent without a sweep, and in reports
    /// written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<ConditionMap>,
}

/// The conditions the λ sweep is compared with in [`Report::sweep`].
pub const SWEEP_REFERENCES: [&str; 3] = ["none", "reactive", "bnn-oms"];

/// Whether `label` is a λ-sweep label (`bnn-oms@lambda=x`).
pub fn is_sweep_label(label: &str) -> bool {
    label.contains("lambda=")
}

/// Report order: the conditions in [`Condition::ALL`] order, each
/// followed by its `+shield` form, then sweep labels by λ, then anything
/// else by name.
fn condition_order(label: &str) -> (usize, u64, String) {
    let base = label.split('@').next().unwrap_or(label);
    let rank = base
        .parse::<RunCondition>()
        .map_or(2 * Condition::ALL.len(), RunCondition::rank);
    let lambda = label
        .split("lambda=")
        .nth(1)
        .and_then(|l| l.parse::<f64>().ok())
        .map_or(0, |l| (l * 1e6) as u64);
    (
        rank + usize::from(label.contains('@')) * 100,
        lambda,
        label.to_string(),
    )
}

fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The encounter an episode is one of: its scenario and what its seed made
/// of each person. Episodes of one condition with the same key are copies.
fn encounter_key(e: &EpisodeMetrics) -> String {
    format!("{}|{:?}", e.scenario, e.encounters)
}

/// `episodes` with copies of an encounter counted once (the first kept).
fn distinct<'a>(episodes: &[&'a EpisodeMetrics]) -> Vec<&'a EpisodeMetrics> {
    let mut seen = std::collections::BTreeSet::new();
    episodes
        .iter()
        .copied()
        .filter(|e| seen.insert(encounter_key(e)))
        .collect()
}

fn summarise(all: &[&EpisodeMetrics], none: &BTreeMap<String, (bool, bool)>) -> ConditionSummary {
    // Copies of an encounter count once: rates, intervals, tests and means
    // rest on the distinct episodes.
    let episodes = &distinct(all)[..];
    let n = episodes.len();
    let mean = |f: &dyn Fn(&EpisodeMetrics) -> f64| {
        episodes.iter().map(|e| f(e)).sum::<f64>() / n.max(1) as f64
    };
    let max = |f: &dyn Fn(&EpisodeMetrics) -> f64| {
        episodes
            .iter()
            .map(|e| f(e))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let collisions = episodes.iter().filter(|e| e.collision).count();
    let clearances: Vec<f64> = episodes.iter().map(|e| e.min_clearance_m).collect();
    let is_none = episodes.first().is_some_and(|e| e.condition == "none");
    let pairs: Vec<(bool, bool)> = episodes
        .iter()
        .filter_map(|e| none.get(&encounter_key(e)).map(|&(n, _)| (n, e.collision)))
        .collect();
    let unsafe_pairs: Vec<(bool, bool)> = episodes
        .iter()
        .filter_map(|e| {
            none.get(&encounter_key(e))
                .map(|&(_, n)| (n, e.unsafe_contact))
        })
        .collect();
    let unsafe_contacts = episodes.iter().filter(|e| e.unsafe_contact).count();
    let mut by_class = ClassCounts::default();
    let mut by_region: BTreeMap<String, ClassCounts> = BTreeMap::new();
    for c in episodes.iter().flat_map(|e| &e.contacts) {
        by_class.add(c.pfl.class);
        by_region
            .entry(c.pfl.body_region.as_str().to_string())
            .or_default()
            .add(c.pfl.class);
    }
    ConditionSummary {
        episodes: all.len(),
        distinct_episodes: n,
        collisions,
        collision_rate: collisions as f64 / n.max(1) as f64,
        collision_rate_ci95: wilson_interval(collisions as u64, n as u64, 0.95),
        unsafe_contacts,
        unsafe_contact_rate: unsafe_contacts as f64 / n.max(1) as f64,
        unsafe_contact_rate_ci95: wilson_interval(unsafe_contacts as u64, n as u64, 0.95),
        unsafe_vs_none: if is_none || unsafe_pairs.is_empty() {
            None
        } else {
            Some(mcnemar_exact(unsafe_pairs))
        },
        relative_exceedance_rate: episodes.iter().filter(|e| e.relative_exceedance).count() as f64
            / n.max(1) as f64,
        robot_moving_contact_rate: episodes.iter().filter(|e| e.robot_moving_contact).count()
            as f64
            / n.max(1) as f64,
        contacts_by_class: by_class,
        contacts_by_region: by_region,
        worst_speed_ratio: max(&|e| e.worst_speed_ratio).max(0.0),
        ssm_violation_fraction: mean(&|e| e.ssm_violation_fraction),
        min_clearance_m: clearances.iter().copied().fold(f64::INFINITY, f64::min),
        median_min_clearance_m: median(&clearances),
        task_time_s: mean(&|e| e.task_time_s),
        ssm_violation_s: mean(&|e| e.ssm_violation_s),
        contact_time_s: mean(&|e| e.contact_time_s),
        max_penetration_m: max(&|e| e.max_penetration_m).max(0.0),
        goals_reached: mean(&|e| e.goals_reached as f64),
        path_length_m: mean(&|e| e.path_length_m),
        umd_rejections: episodes.iter().map(|e| e.umd_rejections).sum(),
        t_star_mean_s: mean(&|e| e.t_star_mean_s),
        prediction_ms: mean(&|e| e.prediction_latency.mean_ms),
        prediction_p99_ms: max(&|e| e.prediction_latency.p99_ms).max(0.0),
        planning_ms: mean(&|e| e.planning_latency.mean_ms),
        planning_p99_ms: max(&|e| e.planning_latency.p99_ms).max(0.0),
        replans: episodes.iter().map(|e| e.replans).sum(),
        planning_pooled_median_ms: pooled(episodes, |t| &t.planning_ms, 0.5),
        planning_pooled_p99_ms: pooled(episodes, |t| &t.planning_ms, 0.99),
        closed_loop_median_ms: pooled(episodes, |t| &t.closed_loop_ms, 0.5),
        closed_loop_p99_ms: pooled(episodes, |t| &t.closed_loop_ms, 0.99),
        chomp_budget_hits: episodes.iter().map(|e| e.chomp_budget_hits).sum(),
        environment_contacts: episodes.iter().map(|e| e.environment_contacts).sum(),
        vs_none: if is_none || pairs.is_empty() {
            None
        } else {
            Some(mcnemar_exact(pairs))
        },
        min_clearances_m: clearances,
        shield: shield_summary(episodes),
        goal_misses: goal_miss_summary(episodes),
        people: people_summary(episodes),
        warnings: {
            let mut w: Vec<String> = all.iter().flat_map(|e| e.warnings.clone()).collect();
            w.sort();
            w.dedup();
            w
        },
    }
}

/// The `q` quantile (nearest rank) of one per-replan time series pooled
/// over `episodes`, ms (0 without samples).
fn pooled(
    episodes: &[&EpisodeMetrics],
    series: impl Fn(&crate::scenario::ReplanTimes) -> &Vec<f64>,
    q: f64,
) -> f64 {
    let mut all: Vec<f64> = episodes
        .iter()
        .flat_map(|e| series(&e.replan_times).iter().copied())
        .collect();
    nearest_rank(&mut all, q)
}

/// The `q` quantile (nearest rank) of `values`, sorting them (0 when empty).
fn nearest_rank(values: &mut [f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let rank = ((q * values.len() as f64).ceil() as usize).clamp(1, values.len());
    values[rank - 1]
}

fn group(episodes: &[&EpisodeMetrics]) -> ConditionMap {
    let none: BTreeMap<String, (bool, bool)> = episodes
        .iter()
        .filter(|e| e.condition == "none")
        .map(|e| (encounter_key(e), (e.collision, e.unsafe_contact)))
        .collect();
    let mut labels: Vec<&str> = episodes.iter().map(|e| e.condition.as_str()).collect();
    labels.sort_by_key(|l| condition_order(l));
    labels.dedup();
    ConditionMap(
        labels
            .into_iter()
            .map(|l| {
                let mine: Vec<&EpisodeMetrics> = episodes
                    .iter()
                    .copied()
                    .filter(|e| e.condition == l)
                    .collect();
                (l.to_string(), summarise(&mine, &none))
            })
            .collect(),
    )
}

/// The sweep's labels and [`SWEEP_REFERENCES`] on the encounters the
/// sweep ran; `None` without a sweep.
fn sweep(all: &[&EpisodeMetrics]) -> Option<ConditionMap> {
    let keys: std::collections::BTreeSet<String> = all
        .iter()
        .filter(|e| is_sweep_label(&e.condition))
        .map(|e| encounter_key(e))
        .collect();
    if keys.is_empty() {
        return None;
    }
    let mine: Vec<&EpisodeMetrics> = all
        .iter()
        .copied()
        .filter(|e| {
            (is_sweep_label(&e.condition) || SWEEP_REFERENCES.contains(&e.condition.as_str()))
                && keys.contains(&encounter_key(e))
        })
        .collect();
    Some(group(&mine))
}

impl Report {
    /// Aggregates episode results.
    pub fn from_episodes(episodes: &[EpisodeMetrics]) -> Report {
        let all: Vec<&EpisodeMetrics> = episodes.iter().collect();
        let mut scenarios = BTreeMap::new();
        let mut names: Vec<&str> = episodes.iter().map(|e| e.scenario.as_str()).collect();
        names.sort();
        names.dedup();
        for name in names {
            let mine: Vec<&EpisodeMetrics> =
                all.iter().copied().filter(|e| e.scenario == name).collect();
            scenarios.insert(name.to_string(), group(&mine));
        }
        Report {
            episodes: episodes.len(),
            conditions: group(&all),
            scenarios,
            sweep: sweep(&all),
        }
    }

    /// The comparison table as markdown.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# Results ({} episodes)\n", self.episodes);
        let _ = writeln!(s, "## All scenarios\n");
        s.push_str(&table(&self.conditions));
        if let Some(sweep) = &self.sweep {
            let n = sweep
                .0
                .iter()
                .filter(|(k, _)| is_sweep_label(k))
                .map(|(_, v)| v.distinct_episodes)
                .max()
                .unwrap_or(0);
            let _ = writeln!(s, "\n## λ sweep (same encounters)\n");
            let _ = writeln!(
                s,
                "The sweep beside {} on the encounters (scenarios and seeds) the sweep ran: \
                 {n} distinct episodes per sweep point.\n",
                SWEEP_REFERENCES.join(", ")
            );
            s.push_str(&table(sweep));
        }
        for (name, c) in &self.scenarios {
            let _ = writeln!(s, "\n## {name}\n");
            s.push_str(&table(c));
        }
        let _ = writeln!(
            s,
            "\nUnsafe contact rate: episodes with an ISO/TS 15066 PFL violation (the robot's contact point \
             moving at 0.01 m/s or more and approaching faster than the body region's permissible transient \
             speed). Contact rate: episodes with any robot-human contact (a person touching a still arm \
             included). Wilson 95% intervals; McNemar p: exact two-sided test against `none` on the same \
             scenarios and seeds. SSM violation: time the robot moved with the separation below S_p."
        );
        s
    }

    /// One CSV row per (scope, condition); scope `all` or a scenario name.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "scope,condition,episodes,collisions,collision_rate,ci95_lower,ci95_upper,mcnemar_p_vs_none,\
             min_clearance_m,median_min_clearance_m,task_time_s,ssm_violation_s,contact_time_s,max_penetration_m,\
             goals_reached,path_length_m,umd_rejections,t_star_mean_s,prediction_ms,planning_ms,planning_p99_ms,\
             environment_contacts,replans,chomp_budget_hits,planning_pooled_median_ms,planning_pooled_p99_ms,\
             closed_loop_median_ms,closed_loop_p99_ms\n",
        );
        let scopes = std::iter::once(("all", &self.conditions))
            .chain(self.scenarios.iter().map(|(k, v)| (k.as_str(), v)));
        for (scope, map) in scopes {
            for (c, v) in &map.0 {
                let p = v
                    .vs_none
                    .map_or(String::new(), |m| format!("{:.6}", m.p_value));
                let _ = writeln!(
                    s,
                    "{scope},{c},{},{},{:.6},{:.6},{:.6},{p},{:.6},{:.6},{:.4},{:.4},{:.4},{:.6},{:.3},{:.4},{},{:.4},{:.3},{:.3},{:.3},{},{},{},{:.2},{:.2},{:.2},{:.2}",
                    v.episodes,
                    v.collisions,
                    v.collision_rate,
                    v.collision_rate_ci95.lower,
                    v.collision_rate_ci95.upper,
                    v.min_clearance_m,
                    v.median_min_clearance_m,
                    v.task_time_s,
                    v.ssm_violation_s,
                    v.contact_time_s,
                    v.max_penetration_m,
                    v.goals_reached,
                    v.path_length_m,
                    v.umd_rejections,
                    v.t_star_mean_s,
                    v.prediction_ms,
                    v.planning_ms,
                    v.planning_p99_ms,
                    v.environment_contacts,
                    v.replans,
                    v.chomp_budget_hits,
                    v.planning_pooled_median_ms,
                    v.planning_pooled_p99_ms,
                    v.closed_loop_median_ms,
                    v.closed_loop_p99_ms
                );
            }
        }
        s
    }
}

/// A markdown table of conditions.
pub fn table(map: &ConditionMap) -> String {
    let mut s = String::from(
        "| condition | episodes (distinct) | unsafe contact rate [95% CI] | McNemar p vs none | contact rate [95% CI] | McNemar p vs none | relative exceedance rate | contacts still / ok / unsafe | clamping ok / unsafe | min clearance (m) | median min clearance (m) | task time (s) | SSM violation (s, % of moving) | UMD rejections | table contacts | planning ms median / p99 | closed loop ms median / p99 | CHOMP budget hits |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let p = |m: Option<McNemar>| m.map_or("-".to_string(), |m| format!("{:.3}", m.p_value));
    for (c, v) in &map.0 {
        let k = &v.contacts_by_class;
        let _ = writeln!(
            s,
            "| {c} | {} ({}) | {:.2} [{:.2}, {:.2}] | {} | {:.2} [{:.2}, {:.2}] | {} | {:.2} | {} / {} / {} | {} / {} | {:.3} | {:.3} | {:.2} | {:.2} ({:.0}%) | {} | {} | {:.1} / {:.1} | {:.1} / {:.1} | {} of {} |",
            v.episodes,
            v.distinct_episodes,
            v.unsafe_contact_rate,
            v.unsafe_contact_rate_ci95.lower,
            v.unsafe_contact_rate_ci95.upper,
            p(v.unsafe_vs_none),
            v.collision_rate,
            v.collision_rate_ci95.lower,
            v.collision_rate_ci95.upper,
            p(v.vs_none),
            v.relative_exceedance_rate,
            k.robot_still,
            k.pfl_ok,
            k.pfl_violation,
            k.clamping_ok,
            k.clamping_violation,
            v.min_clearance_m,
            v.median_min_clearance_m,
            v.task_time_s,
            v.ssm_violation_s,
            100.0 * v.ssm_violation_fraction,
            v.umd_rejections,
            v.environment_contacts,
            v.planning_pooled_median_ms,
            v.planning_pooled_p99_ms,
            v.closed_loop_median_ms,
            v.closed_loop_p99_ms,
            v.chomp_budget_hits,
            v.replans
        );
    }
    // Each warning once, with the conditions that gave it.
    let mut warned: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (k, v) in &map.0 {
        for w in &v.warnings {
            warned.entry(w.as_str()).or_default().push(k.as_str());
        }
    }
    for (w, conditions) in warned {
        let _ = writeln!(s, "\nwarning ({}): {w}", conditions.join(", "));
    }
    s.push_str(&shield_table(map));
    s.push_str(&goal_miss_table(map));
    s.push_str(&people_table(map));
    s
}
