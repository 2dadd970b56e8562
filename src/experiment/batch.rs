//! Running every condition and seed of one scenario (what `safehri run`
//! and `safehri demo` do), in parallel, into a report.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;

use super::report::Report;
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
            jobs.push((episode, rec));
        }
    }
    let episodes: Vec<EpisodeMetrics> = jobs
        .par_iter()
        .map(|(episode, rec)| {
            let options = EpisodeOptions {
                record: rec.clone(),
                record_every: 10,
            };
            run_episode(episode, ctx, &options).map_err(|e| e.to_string())
        })
        .collect::<Result<_, _>>()?;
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
