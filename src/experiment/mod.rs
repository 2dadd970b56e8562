//! Experiments across episodes: statistics, suites, reports and regression
//! checks; the paper's prediction tables and uncertainty experiment.

pub mod batch;
pub mod check;
pub mod plots;
pub mod report;
pub mod stats;
pub mod suite;
pub mod tables;
pub mod uncertainty;
