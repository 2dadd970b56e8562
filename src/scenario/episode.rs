//! One episode to run: a scenario, a condition, a seed; and the trait of
//! whatever runs it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::{EpisodeMetrics, ScenarioSpec};

/// One episode to run.
#[derive(Clone, Debug)]
pub struct Episode {
    /// The scenario (shared between its episodes).
    pub scenario: Arc<ScenarioSpec>,
    /// Condition name (a [`super::condition::Condition`] name).
    pub condition: String,
    /// Label in results: the condition name, or `bnn-oms@lambda=x` in a sweep.
    pub label: String,
    /// λ override of a sweep episode.
    pub lambda: Option<f64>,
    /// Seed.
    pub seed: u64,
}

impl Episode {
    /// The episode of `condition` and `seed` in `scenario`, labelled with
    /// the condition's name.
    pub fn new(scenario: Arc<ScenarioSpec>, condition: super::Condition, seed: u64) -> Self {
        Episode {
            scenario,
            condition: condition.as_str().to_string(),
            label: condition.as_str().to_string(),
            lambda: None,
            seed,
        }
    }

    /// Where the episode's result lives under a suite's output folder.
    pub fn result_path(&self, out: &Path) -> PathBuf {
        episode_path(out, &self.scenario.name, &self.label, self.seed)
    }
}

/// Where an episode's result lives under a suite's output folder.
pub fn episode_path(out: &Path, scenario: &str, label: &str, seed: u64) -> PathBuf {
    out.join("episodes")
        .join(scenario)
        .join(label)
        .join(format!("seed-{seed}.json"))
}

/// Runs one episode. The scenario runner implements it; tests may use
/// stand-ins to exercise the suite machinery.
pub trait EpisodeRunner: Sync {
    /// Runs `episode` and returns its metrics.
    fn run(&self, episode: &Episode) -> Result<EpisodeMetrics, String>;

    /// Runs the episodes of one encounter (the same scenario and seed),
    /// calling `done` as each finishes; a runner may share between them
    /// what does not depend on the condition. Each result must be the one
    /// [`EpisodeRunner::run`] gives. By default: one by one.
    fn run_encounter(
        &self,
        episodes: &[&Episode],
        done: &mut dyn FnMut(&Episode, Result<EpisodeMetrics, String>),
    ) {
        for e in episodes {
            done(e, self.run(e));
        }
    }
}
