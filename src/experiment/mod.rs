//! Experiments across episodes: statistics, suites, reports and regression
//! checks.

pub mod batch;
pub mod check;
pub mod plots;
pub mod report;
pub mod stats;
pub mod suite;
