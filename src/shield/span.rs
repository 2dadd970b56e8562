//! One span of a checked path against the people's reachable sets: where
//! a proxy may meet a person, the speed the touched region permits there
//! (transient, or clamping where the part could be pinned against a fixed
//! object or between two links).

use super::Shield;
use super::reach::HumanReach;
use crate::motion::body::Capsule;
use crate::robot::{MovingProxy, capsule_distance};

/// The arm's proxies over one span of a checked path: where they are at
/// its start, and how fast and how far each may move in it.
pub(super) struct SpanProxies<'a> {
    /// Where each proxy is at the span's start.
    pub(super) at_start: &'a [MovingProxy],
    /// (speed bound m/s, travel m) per proxy.
    pub(super) motion: &'a [(f64, f64)],
}

impl SpanProxies<'_> {
    /// Proxy `p`'s radius grown by its travel in the span and `margin`.
    pub(super) fn swept_radius(&self, p: usize, margin: f64) -> f64 {
        self.at_start[p].radius + self.motion[p].1 + margin
    }
}

impl Shield {
    /// Whether proxy `p` of `proxies`, during a span that ends at `t_end`,
    /// meets no person's reach where its speed is over the segment's
    /// certified one: the transient limit, or the clamping limit where the
    /// segment could be pinned (within its thickness of a fixed object, or
    /// touching another link at the same time).
    pub(super) fn span_is_safe(
        &self,
        p: usize,
        proxies: &SpanProxies,
        t_end: f64,
        people: &[HumanReach],
    ) -> bool {
        let a = &proxies.at_start[p];
        let speed = proxies.motion[p].0;
        let r_robot = proxies.swept_radius(p, self.tracking_margin);
        // The distance to the fixed objects, computed once and only if some
        // segment needs it.
        let mut to_fixed = None;
        for person in people {
            for (s, c) in person.capsules.iter().enumerate() {
                if speed <= self.clamping[s] {
                    continue;
                }
                let reach = c.radius + person.growth(s, t_end);
                let d = capsule_distance(&a.a, &a.b, r_robot, &c.a, &c.b, reach);
                if d.distance > 0.0 {
                    continue;
                }
                if speed > self.transient[s] {
                    return false;
                }
                // Under the transient limit: unsafe only where the segment
                // could be pinned.
                let near_fixed = *to_fixed
                    .get_or_insert_with(|| self.fixed.clearance(&a.a, &a.b, r_robot))
                    <= 2.0 * c.radius;
                if near_fixed || self.between_links(p, proxies, c, reach) {
                    return false;
                }
            }
        }
        true
    }

    /// Whether segment capsule `c`, grown to `reach`, could touch proxy `p`
    /// and a proxy of another link at once: one within the segment's extent
    /// of `p` that the grown segment also meets (the monitor's "caught
    /// between two links").
    fn between_links(&self, p: usize, proxies: &SpanProxies, c: &Capsule, reach: f64) -> bool {
        let link = self.arm.proxies[p].link;
        let a = &proxies.at_start[p];
        let r_a = proxies.swept_radius(p, self.tracking_margin);
        let extent = (c.b - c.a).norm() + 2.0 * c.radius;
        proxies.at_start.iter().enumerate().any(|(o, b)| {
            if self.arm.proxies[o].link == link {
                return false;
            }
            let r_b = proxies.swept_radius(o, self.tracking_margin);
            capsule_distance(&b.a, &b.b, r_b, &c.a, &c.b, reach).distance <= 0.0
                && capsule_distance(&a.a, &a.b, r_a, &b.a, &b.b, r_b).distance <= extent
        })
    }
}
