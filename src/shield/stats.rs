//! What the shield did over an episode.

use serde::{Deserialize, Serialize};

/// What the shield did over an episode.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ShieldStats {
    /// Times the shield took over from the condition (a failed check after a
    /// verified one).
    pub interventions: usize,
    /// Control ticks whose command failed the check at every speed.
    pub rejected_ticks: usize,
    /// Control ticks checked.
    pub checked_ticks: usize,
    /// Control ticks that ran a verified fraction below 1 of the command.
    #[serde(default)]
    pub scaled_ticks: usize,
    /// Control ticks that ran slower than the check allows because the
    /// forecast's people would not let the command pass a little later
    /// (`shield.lookahead_s`).
    #[serde(default)]
    pub yielded_ticks: usize,
    /// Mean fraction of the commanded speed the arm ran at (0 while the
    /// failsafe holds it).
    #[serde(default)]
    pub mean_speed_scale: f64,
    /// Time the failsafe was braking, s.
    pub braking_s: f64,
    /// Time the failsafe held the arm at rest, s.
    pub stopped_s: f64,
    /// Largest distance of a proxy point of the measured arm from the
    /// certified path at a control tick, m.
    #[serde(default)]
    pub max_tracking_error_m: f64,
    /// Control ticks with the arm further than the tracking margin from the
    /// certified path.
    #[serde(default)]
    pub tracking_excess_ticks: usize,
    /// Control ticks in a failsafe's settling window with a proxy faster
    /// than the settling bound it was verified with, or after it with a
    /// proxy moving at all (faster than the monitor's still speed).
    #[serde(default)]
    pub settle_excess_ticks: usize,
    /// Times a person went over the speed bounds (onsets).
    #[serde(default)]
    pub premise_breaches: usize,
    /// Reads of a person over the speed bounds.
    #[serde(default)]
    pub premise_breach_reads: usize,
    /// The check's time per control tick, ms (rounded to 0.001 ms).
    #[serde(default)]
    pub check_ms: Vec<f64>,
}
