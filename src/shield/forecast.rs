//! The forecast seen through the shield's eyes: a person's reachable set
//! from a pose the forecast gives (the `shield.lookahead_s` yield) and the
//! speed the check would certify there (the optional speed profile).
//! Neither carries safety: the check against the read people does.

use nalgebra::Point3;

use super::reach::HumanReach;
use super::{SPEED_SCALES, STILL_PROXY_SPEED, Shield};
use crate::robot::capsule_distance;

impl Shield {
    /// The reachable set of a person in `pose` at `observed_at`, with the
    /// shield's bounds and read margin (no premise watch: for a pose that
    /// was not read, such as a forecast one).
    pub fn reach_of(&self, pose: &[Point3<f64>; 17], observed_at: f64) -> HumanReach {
        HumanReach::new(pose, observed_at, self.human_reach, self.measurement_margin)
    }

    /// The fraction of its speed, at least the smallest of [`SPEED_SCALES`],
    /// that the arm at `q` moving at `qd` may keep if the people stand in
    /// `poses` when it gets there: the speed the check would certify against
    /// their reachable sets grown over the check's horizon (the period, the
    /// braking, the settling). A planner that slows to it in advance yields
    /// before the shield has to stop it (the scenario's optional speed
    /// profile).
    pub fn forecast_speed_cap(&self, q: &[f64], qd: &[f64], poses: &[[Point3<f64>; 17]]) -> f64 {
        let fastest_joint = qd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        // The braking's end is not known here: the longer staircase.
        let settle = self.settling.longest_s();
        let horizon = self.period + fastest_joint / self.decel + settle;
        let floor = SPEED_SCALES[SPEED_SCALES.len() - 1];
        let mut cap = 1.0f64;
        let reaches: Vec<HumanReach> = poses.iter().map(|pose| self.reach_of(pose, 0.0)).collect();
        for a in self.arm.moving_proxies(q, &[qd]) {
            if a.speed < STILL_PROXY_SPEED {
                continue;
            }
            let r_robot = a.radius + self.tracking_margin;
            let to_fixed = self.fixed.clearance(&a.a, &a.b, r_robot);
            for reach in &reaches {
                for (s, c) in reach.capsules.iter().enumerate() {
                    if a.speed <= self.clamping[s] {
                        continue;
                    }
                    let grow = reach.growth(s, horizon);
                    let d = capsule_distance(&a.a, &a.b, r_robot, &c.a, &c.b, c.radius + grow);
                    if d.distance > 0.0 {
                        continue;
                    }
                    let allowed = if to_fixed <= 2.0 * c.radius {
                        self.clamping[s]
                    } else {
                        self.transient[s]
                    };
                    cap = cap.min(allowed / a.speed);
                }
            }
        }
        cap.clamp(floor, 1.0)
    }
}
