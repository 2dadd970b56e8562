//! safehri: a workbench for safe robot trajectories around people.
//!
//! The crate follows the loop in `DESIGN.md`: human motion comes in
//! ([`motion`]), predictors forecast it ([`predict`]), and later stages plan
//! and simulate the robot around the predicted people.

pub mod bench;
pub mod experiment;
pub mod io;
pub mod memo;
pub mod motion;
pub mod plan;
pub mod predict;
pub mod record;
pub mod robot;
pub mod scenario;
pub mod shield;
pub mod sim;
