//! Noise augmentation: training windows observed as the robot's sensor
//! observes a person (Gaussian position noise of a level drawn per window,
//! then the runner's filter), so that a model learns from what it will be
//! given. Validation sees one fixed level, so that model selection compares
//! like with like.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::predict::fmp::config::NetConfig;
use crate::predict::fmp::data::{Batch, Sequence, WindowRef, sensed_batch};
use crate::predict::fmp::masks::sample_seed;
use crate::predict::input::{ObservationFilter, SensorModel};

/// How training windows are observed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseAugmentation {
    /// Each training window's noise is drawn uniformly from [0, this], m.
    pub max_noise_m: f64,
    /// The share of training windows observed clean instead (no noise, no
    /// filter: what `eval` at 0 mm gives a model), so that a model may
    /// learn to trust a clean window's last frames. Files written before
    /// the field read as 0.
    #[serde(default)]
    pub clean_share: f64,
    /// Validation windows' noise, m.
    pub validation_noise_m: f64,
    /// The filter run on every noisy window (the runner's `[sensing] filter`).
    pub filter: ObservationFilter,
}

impl NoiseAugmentation {
    /// Refuses negative or non-finite levels.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("max_noise_m", self.max_noise_m),
            ("validation_noise_m", self.validation_noise_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "noise augmentation: {name} must be finite and >= 0, got {v}"
                ));
            }
        }
        if !(0.0..=1.0).contains(&self.clean_share) {
            return Err(format!(
                "noise augmentation: clean_share must be in [0, 1], got {}",
                self.clean_share
            ));
        }
        Ok(())
    }

    /// Step `step`'s batch of `refs` (run seed `seed`): a level (0 for the
    /// clean share) and a noise stream per window, both functions of
    /// `(seed, step, row)` only, so a resumed run draws what an
    /// uninterrupted one would.
    pub fn training_batch(
        &self,
        sequences: &[Sequence],
        refs: &[WindowRef],
        config: &NetConfig,
        seed: u64,
        step: usize,
    ) -> Batch {
        let mut rng = ChaCha8Rng::seed_from_u64(sample_seed(seed ^ 0x0a06_3e47, step as u64));
        let sensors: Vec<SensorModel> = refs
            .iter()
            .map(|_| {
                // No extra draw without a clean share: older runs resume as
                // they were.
                if self.clean_share > 0.0 && rng.random::<f64>() < self.clean_share {
                    return SensorModel::default();
                }
                self.sensor(rng.random::<f64>() * self.max_noise_m)
            })
            .collect();
        let seeds: Vec<u64> = (0..refs.len())
            .map(|i| sample_seed(seed ^ 0x0a06_5eed, (step * refs.len() + i) as u64))
            .collect();
        sensed_batch(sequences, refs, config, &sensors, &seeds)
    }

    /// Validation chunk `chunk`'s batch: every window at the validation
    /// level, with noise streams fixed across the run.
    pub fn validation_batch(
        &self,
        sequences: &[Sequence],
        refs: &[WindowRef],
        config: &NetConfig,
        chunk: usize,
    ) -> Batch {
        let sensors = vec![self.sensor(self.validation_noise_m); refs.len()];
        let seeds: Vec<u64> = (0..refs.len())
            .map(|i| sample_seed(0x0007_a11d_0a06, (chunk * 100_000 + i) as u64))
            .collect();
        sensed_batch(sequences, refs, config, &sensors, &seeds)
    }

    fn sensor(&self, noise_m: f64) -> SensorModel {
        SensorModel {
            noise_m,
            noise_seed: 0,
            filter: self.filter,
        }
    }
}
