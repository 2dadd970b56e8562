//! The human in the world: the body model of [`crate::motion::body`]
//! driven by a replayed [`Motion`] (25 fps, world frame, Z up) interpolated
//! between frames and placed in the scene (position, yaw, time offset,
//! playback rate).

use nalgebra::{Point3, Rotation3, Vector3};

use crate::motion::body::{Capsule, capsules};
use crate::motion::{FPS, JointSet, Motion, skeleton};

/// Where and when a replayed motion appears in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Translation added after the yaw (x, y on the floor), m.
    pub x: f64,
    /// See `x`.
    pub y: f64,
    /// Rotation about the world z axis through the origin, radians.
    pub yaw: f64,
    /// Simulation time at which the motion's frame 0 plays, s.
    pub time_offset: f64,
    /// Playback rate (1 = real time).
    pub rate: f64,
}

impl Default for Placement {
    fn default() -> Self {
        Placement {
            x: 0.0,
            y: 0.0,
            yaw: 0.0,
            time_offset: 0.0,
            rate: 1.0,
        }
    }
}

/// Why a replay could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The motion has neither 17 nor 32 joints.
    #[error("human motion has {0} joints; expected 32 (Human3.6M) or 17 (JointSet::J17)")]
    Joints(usize),
    /// The motion has no frames.
    #[error("human motion has no frames")]
    Empty,
    /// A placement value is not finite or the rate is not positive.
    #[error("human placement: {0}")]
    Placement(String),
    /// A position is not finite.
    #[error("human motion frame {0}: a joint position is not finite")]
    NotFinite(usize),
}

/// A motion replayed in the world.
#[derive(Clone, Debug)]
pub struct HumanReplay {
    frames: Vec<[Point3<f64>; 17]>,
    placement: Placement,
}

impl HumanReplay {
    /// A replay of `motion` (32 or 17 joints, 25 fps, world frame) placed by
    /// `placement`.
    pub fn new(motion: &Motion, placement: Placement) -> Result<Self, ReplayError> {
        let m17 = match motion.joints() {
            skeleton::JOINT_COUNT => motion.select(JointSet::J17),
            17 => motion.clone(),
            n => return Err(ReplayError::Joints(n)),
        };
        if m17.frames() == 0 {
            return Err(ReplayError::Empty);
        }
        let p = placement;
        if ![p.x, p.y, p.yaw, p.time_offset, p.rate]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(ReplayError::Placement("values must be finite".into()));
        }
        if p.rate <= 0.0 {
            return Err(ReplayError::Placement(format!(
                "rate must be positive, got {}",
                p.rate
            )));
        }
        let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), p.yaw);
        let shift = Vector3::new(p.x, p.y, 0.0);
        let mut frames = Vec::with_capacity(m17.frames());
        for t in 0..m17.frames() {
            let f = m17.frame(t);
            if f.iter().any(|v| !v.iter().all(|x| x.is_finite())) {
                return Err(ReplayError::NotFinite(t));
            }
            frames.push(std::array::from_fn(|j| Point3::from(rot * f[j] + shift)));
        }
        Ok(HumanReplay { frames, placement })
    }

    /// The placement.
    pub fn placement(&self) -> Placement {
        self.placement
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.frames.len()
    }

    /// Simulation time at which the last frame plays, s.
    pub fn end_time(&self) -> f64 {
        self.placement.time_offset + (self.frames.len() - 1) as f64 / FPS / self.placement.rate
    }

    /// The pose at simulation time `t` (linear interpolation between frames;
    /// the first frame before the start, the last after the end).
    pub fn pose_at(&self, t: f64) -> [Point3<f64>; 17] {
        let f = ((t - self.placement.time_offset) * self.placement.rate * FPS).max(0.0);
        let last = self.frames.len() - 1;
        let i = (f.floor() as usize).min(last);
        if i >= last {
            return self.frames[last];
        }
        let w = f - i as f64;
        let (p, q) = (&self.frames[i], &self.frames[i + 1]);
        std::array::from_fn(|j| p[j] + (q[j] - p[j]) * w)
    }

    /// Joint velocities at `t` (m/s, world), from the bracketing frames.
    pub fn velocity_at(&self, t: f64) -> [Vector3<f64>; 17] {
        let f = ((t - self.placement.time_offset) * self.placement.rate * FPS).max(0.0);
        let last = self.frames.len() - 1;
        let i = f.floor() as usize;
        if i >= last || t < self.placement.time_offset {
            return [Vector3::zeros(); 17];
        }
        let scale = FPS * self.placement.rate;
        let (p, q) = (&self.frames[i], &self.frames[i + 1]);
        std::array::from_fn(|j| (q[j] - p[j]) * scale)
    }

    /// The capsules at time `t`.
    pub fn capsules_at(&self, t: f64) -> [Capsule; 15] {
        capsules(&self.pose_at(t))
    }
}
