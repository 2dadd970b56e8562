//! Running every condition and seed of one scenario (what `safehri run`
//! and `safehri demo` do), in parallel, into a report.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;

use super::report::Report;
use crate::scenario::encounter::{SharedEncounter, by_encounter};
use crate::scenario::runner::{EpisodeOptions, RunContext, run_episode};
use crate::scenario::{Episode, EpisodeMetrics, RunCondition, ScenarioSpec};

/// Runs `conditions` (default: the scenario's) × the scenario's seeds.
/// With `record`, the first seed of each condition is recorded to
/// `record` (one condition) or `<stem>-<condition>.rrd` beside it.
pub fn run_scenario(
    spec: &ScenarioSpec,
    conditions: Option<&[String]>,
    ctx: &RunContext,
    record: Option<&Path>,
) -> Result<(Vec<EpisodeMetrics>, Report), String> {
    let conditions: Vec<String> = conditions
        .map(<[String]>::to_vec)
        .unwrap_or_else(|| spec.conditions.clone());
    let scenario = Arc::new(spec.clone());
    let mut jobs = Vec::new();
    for c in &conditions {
        c.parse::<RunCondition>()?;
        for (k, &seed) in spec.seeds.iter().enumerate() {
            let rec = match record {
                Some(path) if k == 0 => Some(recording_path(path, c, conditions.len())),
                _ => None,
            };
            let episode = Episode {
                scenario: scenario.clone(),
                condition: c.clone(),
                label: c.clone(),
                lambda: None,
                seed,
            };
            jobs.push((jobs.len(), episode, rec));
        }
    }
    // The conditions of one seed run one after another in one worker,
    // sharing the people and the learned forecasts; the seeds in parallel
    // (fewer seeds than workers: every episode on its own).
    let groups = by_encounter(&jobs, rayon::current_num_threads(), |(_, episode, _)| {
        episode
    });
    let mut finished: Vec<(usize, EpisodeMetrics)> = groups
        .par_iter()
        .map(|group| {
            let shared = group
                .first()
                .map(|(_, e, _)| Arc::new(SharedEncounter::new(&e.scenario, e.seed)));
            group
                .iter()
                .map(|(at, episode, rec)| {
                    let options = EpisodeOptions {
                        record: rec.clone(),
                        record_every: 10,
                        shared: shared.clone(),
                    };
                    run_episode(episode, ctx, &options)
                        .map(|m| (*at, m))
                        .map_err(|e| e.to_string())
                })
                .collect::<Result<Vec<_>, String>>()
        })
        .collect::<Result<Vec<_>, String>>()?
        .into_iter()
        .flatten()
        .collect();
    // Reports read the episodes in the order the jobs were listed.
    finished.sort_by_key(|(at, _)| *at);
    let episodes: Vec<EpisodeMetrics> = finished.into_iter().map(|(_, m)| m).collect();
    let report = Report::from_episodes(&episodes);
    Ok((episodes, report))
}

/// The recording of `condition`: `path` itself when only one condition runs.
pub fn recording_path(path: &Path, condition: &str, conditions: usize) -> PathBuf {
    if conditions == 1 {
        return path.to_owned();
    }
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("episode");
    path.with_file_name(format!("{stem}-{condition}.rrd"))
}
