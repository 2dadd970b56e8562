//! The shield's premise watched at run time: between two reads of a
//! person, no capsule point may move further than its bounds allow plus the
//! two reads' margins. With the velocity model alone that is checked
//! against the last read; with a travel envelope, against every read of
//! the envelope's span (its bound is on travel over many frames). A read
//! that breaks it proves the person beyond the bounds (except with the
//! margins' probability), and the shield answers with its most
//! conservative action until the person is back under them.

use std::collections::VecDeque;

use crate::motion::body::Capsule;

use super::reach::ReachBounds;

/// One person's last read: its capsules, per-segment margins and time.
#[derive(Clone, Debug)]
struct LastRead {
    capsules: [Capsule; 15],
    margins: [f64; 15],
    at: f64,
}

/// Watches every person's reads against the speed bounds.
#[derive(Clone, Debug, Default)]
pub struct PremiseWatch {
    /// Each person's reads, newest last: the last one, or the envelope's span.
    history: Vec<VecDeque<LastRead>>,
    breaching: Vec<bool>,
    /// Times a person went over the bounds (onsets of a breach).
    pub breaches: usize,
    /// Reads over the bounds.
    pub breach_reads: usize,
}

impl PremiseWatch {
    /// Checks person `i`'s read (`capsules` with per-segment `margins`, true
    /// at `at`) against the last one; returns whether the person is over
    /// the bounds now.
    pub fn observe(
        &mut self,
        i: usize,
        capsules: &[Capsule; 15],
        margins: &[f64; 15],
        at: f64,
        bounds: &ReachBounds,
    ) -> bool {
        if self.history.len() <= i {
            self.history.resize(i + 1, VecDeque::new());
            self.breaching.resize(i + 1, false);
        }
        let over = self.history[i].iter().any(|prev| {
            let dt = (at - prev.at).max(0.0);
            (0..15).any(|s| {
                let allowed = bounds.travel(s, dt) + margins[s] + prev.margins[s];
                let (a, b) = (&capsules[s], &prev.capsules[s]);
                (a.a - b.a).norm() > allowed || (a.b - b.b).norm() > allowed
            })
        });
        if over {
            self.breach_reads += 1;
            if !self.breaching[i] {
                self.breaches += 1;
            }
        }
        self.breaching[i] = over;
        let history = &mut self.history[i];
        match bounds.travel {
            None => history.clear(),
            Some(e) => {
                while history.front().is_some_and(|r| at - r.at > e.span_s()) {
                    history.pop_front();
                }
            }
        }
        history.push_back(LastRead {
            capsules: *capsules,
            margins: *margins,
            at,
        });
        over
    }

    /// Whether anyone is over the bounds at their last read.
    pub fn breached(&self) -> bool {
        self.breaching.iter().any(|&b| b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::body::capsules;
    use crate::shield::reach::{MAX_TRAVEL_FRAMES, SpeedBounds, TravelEnvelope};
    use nalgebra::Point3;

    fn pose(shift: f64) -> [Point3<f64>; 17] {
        std::array::from_fn(|j| {
            Point3::new(0.1 * j as f64 + shift, (j % 3) as f64 * 0.2, 0.1 * j as f64)
        })
    }

    #[test]
    fn a_jump_beyond_the_bound_is_a_breach_and_ends_when_the_person_slows() {
        let bounds = &ReachBounds::speed_only(SpeedBounds {
            trunk: 2.0,
            upper_body: 2.0,
            legs: 4.0,
        });
        let m = [0.01; 15];
        let mut w = PremiseWatch::default();
        assert!(!w.observe(0, &capsules(&pose(0.0)), &m, 0.0, bounds));
        // 2 cm in 20 ms (1 m/s): within.
        assert!(!w.observe(0, &capsules(&pose(0.02)), &m, 0.02, bounds));
        // 20 cm in 20 ms (10 m/s): over, less the margins.
        assert!(w.observe(0, &capsules(&pose(0.22)), &m, 0.04, bounds));
        assert!(w.breached());
        assert!(w.observe(0, &capsules(&pose(0.42)), &m, 0.06, bounds));
        assert!(!w.observe(0, &capsules(&pose(0.43)), &m, 0.08, bounds));
        assert_eq!((w.breaches, w.breach_reads), (1, 2));
    }

    #[test]
    fn travel_beyond_the_envelope_over_many_reads_is_a_breach_though_each_step_is_slow_enough() {
        // 1.1 m/s at every step, but the envelope allows 5 cm per 40 ms frame
        // and only 10 cm in any 5 frames.
        let mut e = TravelEnvelope {
            step_s: 0.04,
            len: 5,
            trunk: [0.0; MAX_TRAVEL_FRAMES],
            upper_body: [0.0; MAX_TRAVEL_FRAMES],
            legs: [0.0; MAX_TRAVEL_FRAMES],
        };
        for g in [&mut e.trunk, &mut e.upper_body, &mut e.legs] {
            g[..5].copy_from_slice(&[0.05, 0.07, 0.08, 0.09, 0.10]);
        }
        let bounds = &ReachBounds {
            speed: SpeedBounds {
                trunk: 2.0,
                upper_body: 2.0,
                legs: 2.0,
            },
            travel: Some(e),
        };
        let m = [0.0; 15];
        let mut w = PremiseWatch::default();
        let mut over = Vec::new();
        for k in 0..6 {
            let t = 0.04 * k as f64;
            over.push(w.observe(0, &capsules(&pose(0.045 * k as f64)), &m, t, bounds));
        }
        assert_eq!(over, [false, false, true, true, true, true], "{over:?}");
        // The velocity model alone, the same reads: within.
        let mut w = PremiseWatch::default();
        let speed = &ReachBounds::speed_only(bounds.speed);
        assert!((0..6).all(|k| !w.observe(
            0,
            &capsules(&pose(0.045 * k as f64)),
            &m,
            0.04 * k as f64,
            speed
        )));
    }
}
