//! Simulation: the Rapier world with the arm, kinematic humans and static
//! objects ([`world`]), the replayed people ([`human`]; their body model is
//! [`crate::motion::body`]), the
//! safety monitor ([`monitor`]) and ISO/TS 15066 speed and separation
//! monitoring ([`ssm`]).
//!
//! [`run_replay`] is the loop `safehri replay` and the benchmark use: step
//! the world while the arm follows a scripted joint path, observe every
//! tick, optionally record.

pub mod bench;
pub mod human;
pub mod monitor;
pub mod pfl;
pub mod ssm;
pub mod world;

pub use human::{HumanReplay, Placement};
pub use monitor::{ContactEvent, ContactKind, Monitor, MonitorSummary, TickMetrics};
pub use ssm::{SsmParams, SsmState};
pub use world::{ArmMode, JointPath, SimError, World, WorldConfig};

/// Something that receives every tick (a recorder, a progress display).
pub trait TickSink {
    /// Called after each observed tick.
    fn tick(
        &mut self,
        world: &World,
        monitor: &Monitor,
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>>;
}

/// Steps `world` for `duration` seconds while its command follows `path`,
/// observing every tick with `monitor` and passing it to `sink`.
pub fn run_replay(
    world: &mut World,
    monitor: &mut Monitor,
    path: &JointPath,
    duration: f64,
    mut sink: Option<&mut dyn TickSink>,
) -> Result<MonitorSummary, Box<dyn std::error::Error + Send + Sync>> {
    let steps = (duration / world.config().dt).round().max(0.0) as u64;
    for _ in 0..steps {
        let (q, qd) = path.sample(world.time() + world.config().dt);
        world.set_command(&q, &qd)?;
        world.step()?;
        monitor.observe(world);
        if let Some(s) = sink.as_deref_mut() {
            s.tick(world, monitor)?;
        }
    }
    Ok(monitor.summary())
}
