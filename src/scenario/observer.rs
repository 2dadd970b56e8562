//! The robot's sensor: what it reports of a person at a replanning tick.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::spec::SensingSpec;
use crate::motion::{FPS, Motion};
use crate::predict::input::standard_normal as normal;
use crate::sim::HumanReplay;

/// Observed frames fed to predictors (1.92 s at 25 fps).
pub const OBSERVED_FRAMES: usize = 48;

/// The sensor model: the last [`OBSERVED_FRAMES`] frames of the person's 17
/// joints at 25 fps ending `latency_s` before the tick, with Gaussian
/// position noise per joint and frame and joints that drop out (held from
/// the previous frame), then the scenario's filter
/// ([`crate::predict::input::ObservationFilter`]). Its random stream is the
/// episode seed's own.
pub struct Observer {
    sensing: SensingSpec,
    rng: ChaCha8Rng,
}

impl Observer {
    /// A sensor with `sensing`'s imperfections, drawing from `seed`.
    pub fn new(sensing: &SensingSpec, seed: u64) -> Self {
        Observer {
            sensing: sensing.clone(),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5afe_4852_4900_0000),
        }
    }

    /// What the sensor reports of `replay` at time `t`.
    pub fn observe(&mut self, replay: &HumanReplay, t: f64) -> Motion {
        let s = &self.sensing;
        let rng = &mut self.rng;
        let mut positions: Vec<Vector3<f64>> = Vec::with_capacity(OBSERVED_FRAMES * 17);
        for k in 0..OBSERVED_FRAMES {
            let time = t - s.latency_s - (OBSERVED_FRAMES - 1 - k) as f64 / FPS;
            let pose = replay.pose_at(time);
            for (j, p) in pose.iter().enumerate() {
                let dropped =
                    k > 0 && s.joint_dropout > 0.0 && rng.random::<f64>() < s.joint_dropout;
                let v = if dropped {
                    positions[(k - 1) * 17 + j]
                } else if s.position_noise_m > 0.0 {
                    p.coords
                        + Vector3::new(normal(rng), normal(rng), normal(rng)) * s.position_noise_m
                } else {
                    p.coords
                };
                positions.push(v);
            }
        }
        s.filter
            .apply(&Motion::new(17, positions), s.position_noise_m)
    }
}

/// The true future: the person's 17 joints at `t + k / 25 s`, k = 1..=frames.
pub fn true_future(replay: &HumanReplay, t: f64, frames: usize) -> Motion {
    let positions = (1..=frames)
        .flat_map(|k| replay.pose_at(t + k as f64 / FPS).map(|p| p.coords))
        .collect();
    Motion::new(17, positions)
}

/// The shield's sensor: the person's latest pose at every control tick,
/// `latency_s` old, with the scenario's position noise (no filter: one frame
/// has nothing to smooth against; the shield's margin covers the noise).
/// Its random stream is the episode seed's own, apart from [`Observer`]'s.
pub struct PoseSensor {
    noise_m: f64,
    latency_s: f64,
    rng: ChaCha8Rng,
}

impl PoseSensor {
    /// A sensor with `noise_m` noise whose reads are `latency_s` old.
    pub fn new(noise_m: f64, latency_s: f64, seed: u64) -> Self {
        PoseSensor {
            noise_m,
            latency_s,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5a1e_1d00_0000_0000),
        }
    }

    /// The pose of `replay` read at `t`, and when it was true.
    pub fn read(&mut self, replay: &HumanReplay, t: f64) -> ([nalgebra::Point3<f64>; 17], f64) {
        let at = t - self.latency_s;
        let mut pose = replay.pose_at(at);
        if self.noise_m > 0.0 {
            for p in pose.iter_mut() {
                let rng = &mut self.rng;
                *p += Vector3::new(normal(rng), normal(rng), normal(rng)) * self.noise_m;
            }
        }
        (pose, at)
    }
}
