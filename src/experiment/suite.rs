//! Suites: many scenarios × conditions × seeds, run in parallel, sharded
//! across machines, resumable, one result file per episode.
//!
//! Every episode has a fixed place, `OUT/episodes/<scenario>/<condition>/seed-<seed>.json`,
//! written atomically; an episode whose file exists is not run again, so an
//! interrupted suite resumes where it stopped and shards of one suite merge
//! by copying files.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::io::write_json;
use crate::scenario::condition::RunCondition;
use crate::scenario::encounter::by_encounter;
pub use crate::scenario::episode::{Episode, EpisodeRunner, episode_path};
use crate::scenario::{EpisodeMetrics, ScenarioError, ScenarioSpec};

/// A suite file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteSpec {
    /// Name of the suite.
    pub name: String,
    /// Scenario files, relative to the suite file's folder.
    pub scenarios: Vec<PathBuf>,
    /// Conditions for every scenario (default: each scenario's own).
    #[serde(default)]
    pub conditions: Option<Vec<String>>,
    /// Seeds for every scenario (default: each scenario's own).
    #[serde(default)]
    pub seeds: Option<Vec<u64>>,
    /// Extra `bnn-oms` episodes at each of these inflation factors λ, for the
    /// collision-rate / task-time Pareto front.
    #[serde(default)]
    pub lambda_sweep: Vec<f64>,
    /// Predictor keys set in every scenario (`[predictor]` of the suite):
    /// run the same encounters with another model or inflation.
    #[serde(default)]
    pub predictor: Option<PredictorOverride>,
    /// An arm set in every scenario (`[robot]` of the suite, paths relative
    /// to the suite file): run the same encounters with another robot.
    #[serde(default)]
    pub robot: Option<crate::scenario::spec::RobotSpec>,
}

/// A suite's `[predictor]`: keys that replace each scenario's own.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PredictorOverride {
    /// The Bayesian model folder, relative to the suite file's folder.
    #[serde(default)]
    pub model: Option<PathBuf>,
    /// The `seq2seq` condition's model folder, relative to the suite file's
    /// folder.
    #[serde(default)]
    pub seq2seq_model: Option<PathBuf>,
    /// `gaussian` or `conformal`.
    #[serde(default)]
    pub inflation: Option<crate::scenario::spec::Inflation>,
    /// The conformal level α.
    #[serde(default)]
    pub alpha: Option<f64>,
    /// The Gaussian inflation factor λ (a value selected on another
    /// subject's suite, for instance).
    #[serde(default)]
    pub lambda: Option<f64>,
}

/// Validates a scenario after the suite `file` set its `table` keys; a
/// problem names the suite file and the table.
fn validate_as_set(spec: &ScenarioSpec, file: &Path, table: &str) -> Result<(), ScenarioError> {
    spec.validate(file).map_err(|e| match e {
        ScenarioError::Invalid { place, problem, .. } => ScenarioError::Invalid {
            file: file.into(),
            place: format!("{table} ({place} as the suite sets it)"),
            problem,
        },
        other => other,
    })
}

/// `i/n`: this process runs the episodes whose index modulo `n` is `i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 0-based shard index.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let err = || format!("shard '{s}': expected i/n with 0 <= i < n (e.g. 0/4)");
        let (i, n) = s.split_once('/').ok_or_else(err)?;
        let (index, count) = (
            i.trim().parse().map_err(|_| err())?,
            n.trim().parse().map_err(|_| err())?,
        );
        if count == 0 || index >= count {
            return Err(err());
        }
        Ok(Shard { index, count })
    }
}

/// Errors of a suite.
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    /// A suite or scenario file is wrong.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Writing a result failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Some episodes failed; the others are saved.
    #[error("{} episode(s) failed:\n{}", .0.len(), .0.join("\n"))]
    Failed(Vec<String>),
    /// Two result folders disagree about an episode.
    #[error("{0}")]
    Conflict(String),
}

impl SuiteSpec {
    /// Reads a suite file and the scenarios it names.
    pub fn load(file: &Path) -> Result<(SuiteSpec, Vec<Arc<ScenarioSpec>>), ScenarioError> {
        let text = std::fs::read_to_string(file).map_err(|source| ScenarioError::Io {
            file: file.into(),
            source,
        })?;
        let suite: SuiteSpec = toml::from_str(&text).map_err(|e| {
            let offset = e.span().map_or(0, |s| s.start);
            let before = &text[..offset.min(text.len())];
            ScenarioError::Parse {
                file: file.into(),
                line: before.matches('\n').count() + 1,
                column: before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1,
                message: e.message().trim().to_string(),
            }
        })?;
        let invalid = |place: &str, problem: String| ScenarioError::Invalid {
            file: file.into(),
            place: place.into(),
            problem,
        };
        if suite.scenarios.is_empty() {
            return Err(invalid(
                "scenarios",
                "a suite needs at least one scenario".into(),
            ));
        }
        if let Some(c) = &suite.conditions
            && let Some(problem) = c.iter().find_map(|c| c.parse::<RunCondition>().err())
        {
            return Err(invalid("conditions", problem));
        }
        if suite.seeds.as_ref().is_some_and(|s| s.is_empty()) {
            return Err(invalid("seeds", "an empty seed list runs nothing".into()));
        }
        if suite
            .lambda_sweep
            .iter()
            .any(|l| !(l.is_finite() && *l >= 0.0))
        {
            return Err(invalid(
                "lambda_sweep",
                "values must be non-negative numbers".into(),
            ));
        }
        let dir = file.parent().unwrap_or(Path::new(""));
        let mut scenarios = Vec::new();
        for s in &suite.scenarios {
            let mut spec = ScenarioSpec::load(&dir.join(s))?;
            if let Some(r) = &suite.robot {
                let mut r = r.clone();
                r.urdf = dir.join(&r.urdf);
                r.package_paths.iter_mut().for_each(|p| *p = dir.join(&*p));
                spec.robot = r;
                validate_as_set(&spec, file, "robot")?;
            }
            if let Some(o) = &suite.predictor {
                if let Some(m) = &o.model {
                    spec.predictor.model = Some(dir.join(m));
                }
                if let Some(i) = o.inflation {
                    spec.predictor.inflation = i;
                }
                if let Some(a) = o.alpha {
                    spec.predictor.alpha = a;
                }
                if let Some(l) = o.lambda {
                    spec.predictor.lambda = l;
                }
                if let Some(m) = &o.seq2seq_model {
                    spec.predictor.seq2seq_model = Some(dir.join(m));
                }
                validate_as_set(&spec, file, "predictor")?;
            }
            if scenarios
                .iter()
                .any(|o: &Arc<ScenarioSpec>| o.name == spec.name)
            {
                return Err(invalid(
                    "scenarios",
                    format!("two scenarios are named '{}'", spec.name),
                ));
            }
            scenarios.push(Arc::new(spec));
        }
        Ok((suite, scenarios))
    }

    /// Every episode of the suite, in a fixed order (scenario, condition, seed;
    /// then the λ sweep).
    pub fn episodes(&self, scenarios: &[Arc<ScenarioSpec>]) -> Vec<Episode> {
        let mut out = Vec::new();
        for s in scenarios {
            let conditions = self
                .conditions
                .clone()
                .unwrap_or_else(|| s.conditions.clone());
            let seeds = self.seeds.clone().unwrap_or_else(|| s.seeds.clone());
            for c in &conditions {
                for &seed in &seeds {
                    out.push(Episode {
                        scenario: s.clone(),
                        condition: c.clone(),
                        label: c.clone(),
                        lambda: None,
                        seed,
                    });
                }
            }
            for &l in &self.lambda_sweep {
                for &seed in &seeds {
                    out.push(Episode {
                        scenario: s.clone(),
                        condition: "bnn-oms".into(),
                        label: format!("bnn-oms@lambda={l}"),
                        lambda: Some(l),
                        seed,
                    });
                }
            }
        }
        out
    }
}

/// The episodes of one shard: whole encounters (a scenario and seed, with
/// every condition), dealt round-robin in the order of their first
/// episode, so that an encounter's conditions run in one place and share
/// their work.
pub fn shard(episodes: Vec<Episode>, shard: Shard) -> Vec<Episode> {
    by_encounter(&episodes, 0, |e| e)
        .into_iter()
        .enumerate()
        .filter(|(i, _)| i % shard.count == shard.index)
        .flat_map(|(_, group)| group.into_iter().cloned())
        .collect()
}

/// What a suite run did.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct RunSummary {
    /// Episodes run now.
    pub ran: usize,
    /// Episodes found already finished (resumed).
    pub already_done: usize,
}

/// Runs the episodes that have no result yet, `jobs` at a time, writing one
/// file per episode as each finishes. Failed episodes are listed in the
/// error; every finished one is kept.
pub fn run_episodes(
    episodes: &[Episode],
    runner: &dyn EpisodeRunner,
    out: &Path,
    jobs: usize,
    progress: bool,
) -> Result<RunSummary, SuiteError> {
    let todo: Vec<&Episode> = episodes
        .iter()
        .filter(|e| read_episode(&e.result_path(out)).is_err())
        .collect();
    let already_done = episodes.len() - todo.len();
    let bar = if progress && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(todo.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} episodes {elapsed_precise} eta {eta} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| SuiteError::Failed(vec![format!("cannot start {jobs} workers: {e}")]))?;
    let ran = AtomicUsize::new(0);
    // The conditions of one encounter run one after another in one worker,
    // sharing what does not depend on the condition; encounters in parallel.
    let units = by_encounter(&todo, jobs.max(1), |e| e);
    let failures: Vec<String> = pool.install(|| {
        units
            .par_iter()
            .flat_map_iter(|unit| {
                let unit: Vec<&Episode> = unit.iter().map(|e| **e).collect();
                let mut failed = Vec::new();
                runner.run_encounter(&unit, &mut |e, result| {
                    bar.inc(1);
                    let label = format!("{}/{}/seed-{}", e.scenario.name, e.label, e.seed);
                    let failure = match result {
                        Ok(m) => match write_json(&e.result_path(out), &m) {
                            Ok(()) => {
                                ran.fetch_add(1, Ordering::Relaxed);
                                None
                            }
                            Err(err) => Some(format!("{label}: writing the result: {err}")),
                        },
                        Err(err) => Some(format!("{label}: {err}")),
                    };
                    failed.extend(failure);
                });
                failed
            })
            .collect()
    });
    bar.finish_and_clear();
    if failures.is_empty() {
        Ok(RunSummary {
            ran: ran.into_inner(),
            already_done,
        })
    } else {
        Err(SuiteError::Failed(failures))
    }
}

/// Reads one episode file.
pub fn read_episode(path: &Path) -> Result<EpisodeMetrics, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text)
        .map_err(|e| format!("{}: not an episode result: {e}", path.display()))
}

/// Every episode result under a suite's output folder, sorted by scenario,
/// condition and seed. An unreadable file is an error, not a gap.
pub fn collect_episodes(out: &Path) -> Result<Vec<EpisodeMetrics>, SuiteError> {
    let mut files = Vec::new();
    list_json(&out.join("episodes"), &mut files)?;
    let mut episodes = files
        .iter()
        .map(|f| read_episode(f))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| SuiteError::Failed(vec![e]))?;
    episodes.sort_by(|a, b| {
        (&a.scenario, &a.condition, a.seed).cmp(&(&b.scenario, &b.condition, b.seed))
    });
    Ok(episodes)
}

fn list_json(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), SuiteError> {
    if !dir.is_dir() {
        return Ok(());
    }
    let io = |source| SuiteError::Io {
        path: dir.to_owned(),
        source,
    };
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let p = entry.map_err(io)?.path();
        if p.is_dir() {
            list_json(&p, out)?;
        } else if p.extension().is_some_and(|e| e == "json") {
            out.push(p);
        }
    }
    Ok(())
}

/// Merges the episode results of several output folders (e.g. shards) into
/// `out`. The same episode in two inputs must have identical metrics.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<usize, SuiteError> {
    let mut written = 0;
    for input in inputs {
        if !input.join("episodes").is_dir() {
            return Err(SuiteError::Conflict(format!(
                "{}: no episodes/ folder: not a suite output",
                input.display()
            )));
        }
        for m in collect_episodes(input)? {
            let dest = episode_path(out, &m.scenario, &m.condition, m.seed);
            if let Ok(existing) = read_episode(&dest) {
                if existing != m {
                    return Err(SuiteError::Conflict(format!(
                        "{}: differs from the same episode in {}; were the shards run with different code or settings?",
                        dest.display(),
                        input.display()
                    )));
                }
                continue;
            }
            write_json(&dest, &m).map_err(|source| SuiteError::Io {
                path: dest.clone(),
                source,
            })?;
            written += 1;
        }
    }
    Ok(written)
}
