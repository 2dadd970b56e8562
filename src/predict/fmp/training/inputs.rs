//! The data stage of training: the training and validation sequences and
//! their windows.

use super::validation::evenly_spaced;
use super::{TrainConfig, TrainError};
use crate::motion::MotionSource;
use crate::predict::fmp::data::{Sequence, WindowRef, load_sequences, windows};

/// The sequences and windows a run trains and validates on.
pub(super) struct TrainingData {
    /// Training sequences.
    pub(super) train_seqs: Vec<Sequence>,
    /// Every training window (`stride` apart).
    pub(super) train_refs: Vec<WindowRef>,
    /// Validation sequences.
    pub(super) val_seqs: Vec<Sequence>,
    /// Validation windows, evenly spaced, at most `val_windows`.
    pub(super) val_refs: Vec<WindowRef>,
    /// Sequences missing from the data folder.
    pub(super) missing: Vec<String>,
}

impl TrainingData {
    /// Loads the training and validation subjects; refuses a run without
    /// training windows.
    pub(super) fn load(
        source: &dyn MotionSource,
        config: &TrainConfig,
    ) -> Result<TrainingData, TrainError> {
        let net_cfg = &config.net;
        let length = net_cfg.observed + net_cfg.predicted;
        let (train_seqs, mut missing) = load_sequences(
            source,
            &config.subjects,
            &config.actions,
            net_cfg.frame,
            net_cfg.joints,
        )?;
        let train_refs = windows(&train_seqs, length, config.stride);
        if train_refs.is_empty() {
            return Err(TrainError::Config(format!(
                "no training windows of {length} frames in {} for subjects {} and actions {}",
                source.describe(),
                config.subjects.join(","),
                config.actions.join(",")
            )));
        }
        let (val_seqs, val_missing) = load_sequences(
            source,
            std::slice::from_ref(&config.val_subject),
            &config.actions,
            net_cfg.frame,
            net_cfg.joints,
        )?;
        missing.extend(val_missing);
        let val_refs = evenly_spaced(windows(&val_seqs, length, 5), config.val_windows);
        Ok(TrainingData {
            train_seqs,
            train_refs,
            val_seqs,
            val_refs,
            missing,
        })
    }
}
