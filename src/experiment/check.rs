//! Regression checks for CI: a report against a committed baseline with
//! tolerances; any regression fails the check and is written as JUnit XML.

use std::collections::BTreeMap;

use quick_junit::{NonSuccessKind, Report as JunitReport, TestCase, TestCaseStatus, TestSuite};
use serde::{Deserialize, Serialize};

use super::report::Report;

/// Allowed slack before a change counts as a regression.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerances {
    /// Unsafe-contact rate (ISO/TS 15066 PFL violations) may rise by this
    /// much (absolute).
    #[serde(default)]
    pub unsafe_contact_rate: f64,
    /// Collision rate may rise by this much (absolute).
    pub collision_rate: f64,
    /// Minimum clearance may fall by this much, metres.
    pub min_clearance_m: f64,
    /// Mean task time may rise by this much, seconds.
    pub task_time_s: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            unsafe_contact_rate: 0.0,
            collision_rate: 0.0,
            min_clearance_m: 0.02,
            task_time_s: 1.0,
        }
    }
}

/// Baseline figures of one condition.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineFigures {
    /// Episodes in the baseline run.
    pub episodes: usize,
    /// Unsafe-contact rate (absent in baselines older than the PFL classes).
    #[serde(default)]
    pub unsafe_contact_rate: Option<f64>,
    /// Collision rate.
    pub collision_rate: f64,
    /// Minimum clearance, metres.
    pub min_clearance_m: f64,
    /// Mean task time, seconds.
    pub task_time_s: f64,
    /// Arm-environment (table) contact events, which may not rise (absent
    /// in baselines older than the table as a planning obstacle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment_contacts: Option<usize>,
    /// A shielded condition's premise figures, which may not rise (absent
    /// for unshielded conditions and in older baselines).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield_premises: Option<ShieldPremises>,
}

/// What a shielded condition's guarantee rests on, counted over the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShieldPremises {
    /// Times a person went over the shield's bounds.
    pub premise_breaches: usize,
    /// Control ticks with the arm further than the tracking margin from
    /// the certified path.
    pub tracking_excess_ticks: usize,
    /// Control ticks of a failsafe's settling over its bound.
    pub settle_excess_ticks: usize,
}

impl ShieldPremises {
    fn of(summary: &super::report::ShieldSummary) -> Self {
        ShieldPremises {
            premise_breaches: summary.premise_breaches,
            tracking_excess_ticks: summary.tracking_excess_ticks,
            settle_excess_ticks: summary.settle_excess_ticks,
        }
    }
}

/// A committed baseline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Baseline {
    /// Tolerances.
    #[serde(default)]
    pub tolerances: Tolerances,
    /// Figures per condition label.
    pub conditions: BTreeMap<String, BaselineFigures>,
}

/// One comparison of the check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckItem {
    /// Condition label.
    pub condition: String,
    /// Metric name.
    pub metric: String,
    /// Baseline value.
    pub baseline: f64,
    /// Current value.
    pub current: f64,
    /// Whether it passed.
    pub passed: bool,
    /// Explanation.
    pub message: String,
}

impl Baseline {
    /// A baseline from a report, with the given tolerances.
    pub fn from_report(report: &Report, tolerances: Tolerances) -> Baseline {
        Baseline {
            tolerances,
            conditions: report
                .conditions
                .0
                .iter()
                .map(|(k, v)| {
                    (
                        k.clone(),
                        BaselineFigures {
                            episodes: v.episodes,
                            unsafe_contact_rate: Some(v.unsafe_contact_rate),
                            collision_rate: v.collision_rate,
                            min_clearance_m: v.min_clearance_m,
                            task_time_s: v.task_time_s,
                            environment_contacts: Some(v.environment_contacts),
                            shield_premises: v.shield.as_ref().map(ShieldPremises::of),
                        },
                    )
                })
                .collect(),
        }
    }

    /// Compares a report with the baseline, metric by metric.
    pub fn check(&self, report: &Report) -> Vec<CheckItem> {
        let t = self.tolerances;
        let mut items = Vec::new();
        for (label, base) in &self.conditions {
            let Some(cur) = report.conditions.get(label) else {
                items.push(CheckItem {
                    condition: label.clone(),
                    metric: "present".into(),
                    baseline: base.episodes as f64,
                    current: 0.0,
                    passed: false,
                    message: format!(
                        "condition '{label}' is in the baseline but has no episodes now"
                    ),
                });
                continue;
            };
            let mut push =
                |metric: &str, baseline: f64, current: f64, passed: bool, rule: String| {
                    items.push(CheckItem {
                        condition: label.clone(),
                        metric: metric.into(),
                        baseline,
                        current,
                        passed,
                        message: format!(
                            "{label} {metric}: {current:.4} against baseline {baseline:.4} ({rule})"
                        ),
                    });
                };
            push(
                "episodes",
                base.episodes as f64,
                cur.episodes as f64,
                cur.episodes == base.episodes,
                "must be equal".into(),
            );
            if let Some(base_unsafe) = base.unsafe_contact_rate {
                push(
                    "unsafe_contact_rate",
                    base_unsafe,
                    cur.unsafe_contact_rate,
                    cur.unsafe_contact_rate <= base_unsafe + t.unsafe_contact_rate + 1e-12,
                    format!("may rise by {}", t.unsafe_contact_rate),
                );
            }
            push(
                "collision_rate",
                base.collision_rate,
                cur.collision_rate,
                cur.collision_rate <= base.collision_rate + t.collision_rate + 1e-12,
                format!("may rise by {}", t.collision_rate),
            );
            push(
                "min_clearance_m",
                base.min_clearance_m,
                cur.min_clearance_m,
                cur.min_clearance_m >= base.min_clearance_m - t.min_clearance_m - 1e-12,
                format!("may fall by {} m", t.min_clearance_m),
            );
            push(
                "task_time_s",
                base.task_time_s,
                cur.task_time_s,
                cur.task_time_s <= base.task_time_s + t.task_time_s + 1e-12,
                format!("may rise by {} s", t.task_time_s),
            );
            if let Some(base_env) = base.environment_contacts {
                push(
                    "environment_contacts",
                    base_env as f64,
                    cur.environment_contacts as f64,
                    cur.environment_contacts <= base_env,
                    "may not rise".into(),
                );
            }
            if let Some(base_sh) = base.shield_premises {
                let cur_sh = cur.shield.as_ref().map(ShieldPremises::of);
                for (metric, b, c) in [
                    (
                        "premise_breaches",
                        base_sh.premise_breaches,
                        cur_sh.map(|s| s.premise_breaches),
                    ),
                    (
                        "tracking_excess_ticks",
                        base_sh.tracking_excess_ticks,
                        cur_sh.map(|s| s.tracking_excess_ticks),
                    ),
                    (
                        "settle_excess_ticks",
                        base_sh.settle_excess_ticks,
                        cur_sh.map(|s| s.settle_excess_ticks),
                    ),
                ] {
                    let c = c.map_or(f64::NAN, |c| c as f64);
                    push(
                        metric,
                        b as f64,
                        c,
                        c <= b as f64,
                        "may not rise (the shield's premises)".into(),
                    );
                }
            }
        }
        items
    }
}

/// The check's items as JUnit XML (one test case per condition and metric).
pub fn junit_xml(suite_name: &str, items: &[CheckItem]) -> Result<String, String> {
    let mut suite = TestSuite::new(suite_name);
    for item in items {
        let status = if item.passed {
            TestCaseStatus::success()
        } else {
            let mut s = TestCaseStatus::non_success(NonSuccessKind::Failure);
            s.set_message(item.message.clone());
            s
        };
        let mut case = TestCase::new(format!("{}.{}", item.condition, item.metric), status);
        case.set_classname(format!("safehri.check.{suite_name}"));
        suite.add_test_case(case);
    }
    let mut report = JunitReport::new("safehri-check");
    report.add_test_suite(suite);
    report.to_string().map_err(|e| e.to_string())
}
