//! What the episodes of one encounter share.
//!
//! An encounter is a scenario and a seed: the seed places and jitters the
//! people and drives the sensors, so every condition of an encounter meets
//! the same people, observed the same way. What follows from the encounter
//! alone is computed once for all its conditions: the people's replays,
//! and the learned model's forecasts (through a [`PredictionMemo`], which
//! answers only questions asked bit for bit before). Sharing changes no
//! episode's result; it saves the work.

use std::sync::{Arc, Mutex};

use super::episode::Episode;
use super::error::RunError;
use super::scene::Encounter;
use super::spec::ScenarioSpec;
use crate::predict::memo::PredictionMemo;
use crate::sim::HumanReplay;

/// The people of an encounter as the scene places them, with what the seed
/// made of each.
pub type PlacedPeople = Vec<(HumanReplay, Encounter)>;

/// The work the conditions of one encounter share (see the module docs).
pub struct SharedEncounter {
    scenario: Arc<ScenarioSpec>,
    seed: u64,
    people: Mutex<Option<PlacedPeople>>,
    predictions: Arc<PredictionMemo>,
}

impl std::fmt::Debug for SharedEncounter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SharedEncounter")
            .field("scenario", &self.scenario.name)
            .field("seed", &self.seed)
            .field("predictions", &self.predictions)
            .finish()
    }
}

impl SharedEncounter {
    /// The shared work of `scenario` at `seed`, none of it done yet.
    pub fn new(scenario: &Arc<ScenarioSpec>, seed: u64) -> Self {
        SharedEncounter {
            scenario: scenario.clone(),
            seed,
            people: Mutex::new(None),
            predictions: Arc::new(PredictionMemo::default()),
        }
    }

    /// Whether `episode` is one of this encounter's (the same scenario
    /// object and seed).
    pub fn serves(&self, episode: &Episode) -> bool {
        Arc::ptr_eq(&self.scenario, &episode.scenario) && self.seed == episode.seed
    }

    /// The people, loaded by `load` the first time.
    pub fn people(
        &self,
        load: impl FnOnce() -> Result<PlacedPeople, RunError>,
    ) -> Result<PlacedPeople, RunError> {
        let mut people = match self.people.lock() {
            Ok(p) => p,
            // A panic elsewhere left the lock poisoned: load afresh.
            Err(_) => return load(),
        };
        if let Some(p) = people.as_ref() {
            return Ok(p.clone());
        }
        let loaded = load()?;
        *people = Some(loaded.clone());
        Ok(loaded)
    }

    /// The memo the encounter's forecasters ask their learned models through.
    pub fn predictions(&self) -> Arc<PredictionMemo> {
        self.predictions.clone()
    }
}

/// Groups episodes by encounter (scenario object and seed), each group in
/// the order its episodes come, the groups in the order of their first:
/// the units of work that share. With fewer encounters than `workers`,
/// every episode is a unit of its own, so that no worker idles (sharing
/// would save less than the lost parallelism).
pub fn by_encounter<T>(
    items: &[T],
    workers: usize,
    episode: impl Fn(&T) -> &Episode,
) -> Vec<Vec<&T>> {
    let mut groups: Vec<Vec<&T>> = Vec::new();
    let mut index: std::collections::HashMap<(*const ScenarioSpec, u64), usize> =
        std::collections::HashMap::new();
    for item in items {
        let e = episode(item);
        let key = (Arc::as_ptr(&e.scenario), e.seed);
        let g = *index.entry(key).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[g].push(item);
    }
    if groups.len() < workers {
        return items.iter().map(|item| vec![item]).collect();
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(scenario: &Arc<ScenarioSpec>, condition: &str, seed: u64) -> Episode {
        Episode {
            scenario: scenario.clone(),
            condition: condition.into(),
            label: condition.into(),
            lambda: None,
            seed,
        }
    }

    fn spec(name: &str) -> Arc<ScenarioSpec> {
        let mut s = ScenarioSpec::load(std::path::Path::new("scenarios/demo.toml")).unwrap();
        s.name = name.into();
        Arc::new(s)
    }

    #[test]
    fn episodes_group_by_scenario_and_seed_in_their_order() {
        let (a, b) = (spec("a"), spec("b"));
        let list = vec![
            episode(&a, "none", 1),
            episode(&a, "none", 2),
            episode(&a, "bnn-oms", 1),
            episode(&b, "none", 1),
            episode(&a, "bnn-oms", 2),
        ];
        let groups = by_encounter(&list, 2, |e| e);
        let names: Vec<Vec<(String, u64, String)>> = groups
            .iter()
            .map(|g| {
                g.iter()
                    .map(|e| (e.scenario.name.clone(), e.seed, e.condition.clone()))
                    .collect()
            })
            .collect();
        let t = |s: &str, seed, c: &str| (s.to_string(), seed, c.to_string());
        assert_eq!(
            names,
            vec![
                vec![t("a", 1, "none"), t("a", 1, "bnn-oms")],
                vec![t("a", 2, "none"), t("a", 2, "bnn-oms")],
                vec![t("b", 1, "none")],
            ]
        );
        let shared = SharedEncounter::new(&a, 1);
        assert!(shared.serves(&list[2]));
        assert!(!shared.serves(&list[1]) && !shared.serves(&list[3]));
    }

    #[test]
    fn fewer_encounters_than_workers_run_one_episode_a_unit() {
        let a = spec("a");
        let list = vec![episode(&a, "none", 1), episode(&a, "bnn-oms", 1)];
        assert_eq!(by_encounter(&list, 1, |e| e).len(), 1);
        assert_eq!(by_encounter(&list, 2, |e| e).len(), 2);
    }
}
