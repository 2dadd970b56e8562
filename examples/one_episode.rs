//! Running one episode from code: the demo scenario, the paper's method
//! (`bnn-oms`) and the no-prediction baseline on the same person and seed,
//! with their metrics side by side.
//!
//!     cargo run --release --example one_episode [-- scenarios/other.toml]

use std::path::PathBuf;
use std::sync::Arc;

use safehri::scenario::runner::{EpisodeOptions, RunContext, run_episode};
use safehri::scenario::{Condition, Episode, ScenarioSpec};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let file = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("scenarios/demo.toml"), PathBuf::from);
    let spec = Arc::new(ScenarioSpec::load(&file)?);
    let seed = spec.seeds[0];
    // Human3.6M people are read from $SAFEHRI_DATA or ../shared/data/h36m.
    let context = RunContext::new(None);
    for condition in [Condition::None, Condition::BnnOms] {
        let episode = Episode::new(spec.clone(), condition, seed);
        let m = run_episode(&episode, &context, &EpisodeOptions::default())?;
        println!(
            "{:<8} collision {:<5} min clearance {:.3} m, goals {}/{}, task time {:.1} s, UMD rejections {}/{}, planning p99 {:.1} ms",
            m.condition,
            m.collision,
            m.min_clearance_m,
            m.goals_reached,
            m.goals_required,
            m.task_time_s,
            m.umd_rejections,
            m.replans,
            m.planning_latency.p99_ms,
        );
    }
    Ok(())
}
