//! Scenarios: the files that describe an experiment, what each condition
//! is, the episode runner and the metrics it produces.
//!
//! The runner ([`runner`]) reads like the loop of DESIGN.md; its stages
//! live beside it: the scene ([`scene`]), the sensor ([`observer`]), the
//! conditions ([`condition`]), the task ([`task`]), why a goal was missed
//! ([`goal_watch`]) and the tally of the metrics ([`tally`]).

pub mod condition;
pub mod encounter;
pub mod episode;
pub mod error;
pub mod goal_watch;
pub mod metrics;
pub mod observer;
pub mod replay;
pub mod runner;
pub mod scene;
mod setup;
pub mod spec;
pub mod speed_profile;
pub mod tally;
pub mod task;

pub use condition::{Condition, RunCondition};
pub use episode::{Episode, EpisodeRunner};
pub use error::RunError;
pub use metrics::{EpisodeMetrics, Latency, ReplanTimes};
pub use spec::{ScenarioError, ScenarioSpec};
