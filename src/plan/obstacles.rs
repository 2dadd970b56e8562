//! Predicted obstacles: the human's 15 capsules at every future frame, with
//! radii inflated by λσ of their end joints.
//!
//! The input is a [`HumanForecast`], plain data: the current (last
//! observed) 17-joint pose, the predicted poses of the following frames
//! (25 fps), one σ per joint and frame, and the trusted length T*. It is
//! built from a predictor's [`Prediction`] and the selector's choice
//! (sample i*, T*) by [`HumanForecast::from_prediction`], from the true
//! future by [`HumanForecast::from_motion`] (σ = 0, everything trusted), or
//! from the current pose held still by [`HumanForecast::holding`].
//!
//! # σ per joint
//! A predictor gives σ per coordinate; a joint's σ is the norm of its three
//! coordinates' σ (the reduction the selector uses for σ_t), which makes a
//! ball of radius λσ contain the λσ ellipsoid.
//!
//! # Inflation
//! A capsule's radius at a trusted frame is its body radius plus
//! λ · max(σ of its end joints) (for a hand, its elbow and wrist; for a
//! foot, its ankle) plus an optional extra margin. A forecast with conformal
//! factors ([`HumanForecast::with_radius_factors`]) takes its frame's
//! factor in place of λ.
//!
//! # Frames past T* (and past the forecast)
//! See [`PastTrust`]; the default holds the last trusted frame's inflated
//! capsules and grows their radii at a bounded human speed (1.6 m/s, the
//! walking approach speed of ISO 13855), capped (0.3 m), because a replan
//! every 0.1–0.2 s revisits those frames long before the robot gets there
//! and an unbounded volume would cover the whole workspace. With T* = 0 the
//! last trusted frame is the current pose.

use nalgebra::{Point3, Vector3};

use super::{DT, PlanError};
use crate::motion::body::{Capsule, SEGMENTS, SegmentEnds, capsules};
use crate::motion::{JointSet, Motion, skeleton};
use crate::predict::Prediction;

/// A forecast of one person, plain data (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct HumanForecast {
    /// The last observed pose (time 0), world frame.
    pub current: [Point3<f64>; 17],
    /// Predicted poses; `poses[f]` is at time `(f + 1) · dt`.
    pub poses: Vec<[Point3<f64>; 17]>,
    /// σ per joint for each predicted frame (m), same indexing as `poses`.
    pub sigma: Vec<[f64; 17]>,
    /// T*: the first `trusted` predicted frames are trusted.
    pub trusted: usize,
    /// Frame spacing, s.
    pub dt: f64,
    /// Per predicted frame (indexed like `poses`), the factor on σ that
    /// replaces λ: a conformal calibration's ([`crate::predict::conformal`]);
    /// `None`: λ.
    pub radius_factors: Option<std::sync::Arc<[f64]>>,
}

fn pose17(frame: &[Vector3<f64>]) -> [Point3<f64>; 17] {
    std::array::from_fn(|j| Point3::from(frame[j]))
}

/// `motion` with the 17 joints of [`JointSet::J17`] (a 32-joint motion is
/// reduced; 17 is taken as is).
fn to_j17(what: &'static str, motion: &Motion) -> Result<Motion, PlanError> {
    match motion.joints() {
        17 => Ok(motion.clone()),
        skeleton::JOINT_COUNT => Ok(motion.select(JointSet::J17)),
        n => Err(PlanError::Shape {
            what,
            problem: format!("{n} joints; expected 17 (JointSet::J17) or 32 (Human3.6M)"),
        }),
    }
}

fn check_pose(what: &'static str, frame: usize, pose: &[Point3<f64>; 17]) -> Result<(), PlanError> {
    for (j, p) in pose.iter().enumerate() {
        if !p.coords.iter().all(|v| v.is_finite()) {
            return Err(PlanError::NotFinite {
                what,
                place: format!("frame {frame}, joint {j}"),
            });
        }
    }
    Ok(())
}

impl HumanForecast {
    /// The selected sample `sample` (i*) of `prediction` with its σ and
    /// trusted length `trusted` (T*, clamped to the forecast's length);
    /// `observed` is the observation the prediction was made from (its last
    /// frame is the current pose). A prediction without σ gives σ = 0.
    pub fn from_prediction(
        observed: &Motion,
        prediction: &Prediction,
        sample: usize,
        trusted: usize,
    ) -> Result<Self, PlanError> {
        let Some(chosen) = prediction.samples.get(sample) else {
            return Err(PlanError::Shape {
                what: "selection",
                problem: format!(
                    "sample {sample} chosen but the prediction has {} samples",
                    prediction.samples.len()
                ),
            });
        };
        let future = to_j17("prediction", chosen)?;
        let mut f = Self::from_motion(observed, &future)?;
        if let Some(all) = &prediction.sigma {
            let Some(sig) = all.get(sample) else {
                return Err(PlanError::Shape {
                    what: "prediction σ",
                    problem: format!("no σ for sample {sample} ({} given)", all.len()),
                });
            };
            let idx: Vec<usize> = match chosen.joints() {
                17 => (0..17).collect(),
                _ => JointSet::J17.indices().to_vec(),
            };
            let joints = chosen.joints();
            if sig.len() != chosen.positions().len() {
                return Err(PlanError::Shape {
                    what: "prediction σ",
                    problem: format!(
                        "{} values for {} frames × {joints} joints",
                        sig.len(),
                        chosen.frames()
                    ),
                });
            }
            for (t, row) in f.sigma.iter_mut().enumerate() {
                for (k, &j) in idx.iter().enumerate() {
                    let s = sig[t * joints + j].norm();
                    if !s.is_finite() || s < 0.0 {
                        return Err(PlanError::NotFinite {
                            what: "prediction σ",
                            place: format!("frame {t}, joint {k}"),
                        });
                    }
                    row[k] = s;
                }
            }
        }
        f.trusted = trusted.min(f.poses.len());
        Ok(f)
    }

    /// A deterministic future (the true future for the oracle, a sample
    /// mean, a baseline's extrapolation): σ = 0, every frame trusted.
    pub fn from_motion(observed: &Motion, future: &Motion) -> Result<Self, PlanError> {
        let obs = to_j17("observation", observed)?;
        if obs.frames() == 0 {
            return Err(PlanError::Shape {
                what: "observation",
                problem: "no frames".into(),
            });
        }
        let fut = to_j17("future", future)?;
        let current = pose17(obs.frame(obs.frames() - 1));
        check_pose("observation", obs.frames() - 1, &current)?;
        let mut poses = Vec::with_capacity(fut.frames());
        for t in 0..fut.frames() {
            let p = pose17(fut.frame(t));
            check_pose("future", t, &p)?;
            poses.push(p);
        }
        let n = poses.len();
        Ok(HumanForecast {
            current,
            poses,
            sigma: vec![[0.0; 17]; n],
            trusted: n,
            dt: DT,
            radius_factors: None,
        })
    }

    /// The current pose held still for `frames` frames (the reactive
    /// condition), σ = 0.
    pub fn holding(current: [Point3<f64>; 17], frames: usize) -> Result<Self, PlanError> {
        check_pose("current pose", 0, &current)?;
        Ok(HumanForecast {
            current,
            poses: vec![current; frames],
            sigma: vec![[0.0; 17]; frames],
            trusted: frames,
            dt: DT,
            radius_factors: None,
        })
    }

    /// The forecast from its frame `lag` on: frame `lag − 1` becomes the
    /// current pose and T* shrinks by `lag` (a forecast made from an
    /// observation `lag` frames old, re-indexed from now). `lag` must leave
    /// at least one frame.
    pub fn advanced(mut self, lag: usize) -> Self {
        if lag == 0 || lag >= self.poses.len() {
            return self;
        }
        self.current = self.poses[lag - 1];
        self.poses.drain(..lag);
        self.sigma.drain(..lag);
        if let Some(r) = &self.radius_factors {
            self.radius_factors = Some(r[lag.min(r.len())..].into());
        }
        self.trusted = self.trusted.saturating_sub(lag);
        self
    }

    /// The forecast inflated by `factors[f]` · σ at predicted frame `f`
    /// instead of λσ (a conformal calibration's factors, indexed like
    /// `poses`); refuses fewer factors than frames.
    pub fn with_radius_factors(
        mut self,
        factors: std::sync::Arc<[f64]>,
    ) -> Result<Self, PlanError> {
        if factors.len() < self.poses.len() {
            return Err(PlanError::Shape {
                what: "conformal factors",
                problem: format!(
                    "{} factors for a forecast of {} frames",
                    factors.len(),
                    self.poses.len()
                ),
            });
        }
        self.radius_factors = Some(factors);
        Ok(self)
    }

    /// The last pose of an observation (17 or 32 joints).
    pub fn last_pose(observed: &Motion) -> Result<[Point3<f64>; 17], PlanError> {
        let obs = to_j17("observation", observed)?;
        if obs.frames() == 0 {
            return Err(PlanError::Shape {
                what: "observation",
                problem: "no frames".into(),
            });
        }
        let p = pose17(obs.frame(obs.frames() - 1));
        check_pose("observation", obs.frames() - 1, &p)?;
        Ok(p)
    }
}

/// How frames past T* (or past the end of the forecast) are handled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PastTrust {
    /// The last trusted frame's capsules held as they are.
    Hold,
    /// The last trusted frame's capsules, radii growing by `speed` m/s per
    /// second past T*, by at most `cap` m.
    Grow {
        /// Bounded human speed, m/s.
        speed: f64,
        /// Largest growth, m.
        cap: f64,
    },
}

impl Default for PastTrust {
    fn default() -> Self {
        PastTrust::Grow {
            speed: 1.6,
            cap: 0.3,
        }
    }
}

/// How a forecast becomes obstacles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleConfig {
    /// λ: radius inflation per metre of σ (1.28: a one-sided 90% bound).
    pub lambda: f64,
    /// Added to every radius, m (0 by default; the reactive fallback uses a
    /// large one).
    pub extra: f64,
    /// The rule past T*.
    pub past_trust: PastTrust,
}

impl Default for ObstacleConfig {
    fn default() -> Self {
        ObstacleConfig {
            lambda: 1.28,
            extra: 0.0,
            past_trust: PastTrust::default(),
        }
    }
}

impl ObstacleConfig {
    fn validate(&self) -> Result<(), PlanError> {
        let bad = |name, v: f64| {
            Err(PlanError::Parameter {
                name,
                problem: format!("must be finite and non-negative, got {v}"),
            })
        };
        if !(self.lambda.is_finite() && self.lambda >= 0.0) {
            return bad("lambda", self.lambda);
        }
        if !(self.extra.is_finite() && self.extra >= 0.0) {
            return bad("extra inflation", self.extra);
        }
        if let PastTrust::Grow { speed, cap } = self.past_trust {
            if !(speed.is_finite() && speed >= 0.0) {
                return bad("past-trust speed", speed);
            }
            if !(cap.is_finite() && cap >= 0.0) {
                return bad("past-trust cap", cap);
            }
        }
        Ok(())
    }
}

/// The σ of a segment's end joints (the larger one).
fn segment_sigma(k: usize, sigma: &[f64; 17]) -> f64 {
    match SEGMENTS[k].ends {
        SegmentEnds::Bone(i, j) => sigma[i].max(sigma[j]),
        SegmentEnds::Hand { elbow, wrist, .. } => sigma[elbow].max(sigma[wrist]),
        SegmentEnds::Foot { ankle, .. } => sigma[ankle],
    }
}

/// Time-indexed capsules of every person: `frames[k]` at time `k · dt`
/// (frame 0 = now), aligned with the plan's waypoints.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PredictedObstacles {
    /// Capsules per frame (all people together).
    pub frames: Vec<Vec<Capsule>>,
    /// Frame spacing, s.
    pub dt: f64,
    /// Frames `1..=trusted` are within every forecast's T* (the QP
    /// certifies clearance there; later frames enter the cost only).
    pub trusted: usize,
}

impl PredictedObstacles {
    /// No obstacles (the `none` condition), for `waypoints` waypoints.
    pub fn empty(waypoints: usize) -> Self {
        PredictedObstacles {
            frames: vec![Vec::new(); waypoints + 1],
            dt: DT,
            trusted: waypoints,
        }
    }

    /// The obstacles of `forecasts` for frames `0..=waypoints`.
    pub fn build(
        forecasts: &[HumanForecast],
        config: &ObstacleConfig,
        waypoints: usize,
    ) -> Result<Self, PlanError> {
        config.validate()?;
        let mut frames = vec![Vec::with_capacity(15 * forecasts.len()); waypoints + 1];
        let mut all_trusted = waypoints;
        for f in forecasts {
            if f.poses.len() != f.sigma.len() {
                return Err(PlanError::Shape {
                    what: "forecast",
                    problem: format!("{} poses but {} σ rows", f.poses.len(), f.sigma.len()),
                });
            }
            if f.sigma
                .iter()
                .flatten()
                .any(|s| !(s.is_finite() && *s >= 0.0))
            {
                return Err(PlanError::NotFinite {
                    what: "forecast σ",
                    place: "a σ is negative or not finite".into(),
                });
            }
            check_pose("forecast current pose", 0, &f.current)?;
            for (t, p) in f.poses.iter().enumerate() {
                check_pose("forecast", t, p)?;
            }
            let trusted = f.trusted.min(f.poses.len());
            all_trusted = all_trusted.min(trusted);
            // Trusted frames: 0 (now) ..= trusted.
            let inflated = |frame: usize| -> [Capsule; 15] {
                let (pose, sigma, factor) = if frame == 0 {
                    (&f.current, [0.0; 17], config.lambda)
                } else {
                    let factor = f
                        .radius_factors
                        .as_ref()
                        .map_or(config.lambda, |r| r[frame - 1]);
                    (&f.poses[frame - 1], f.sigma[frame - 1], factor)
                };
                let mut caps = capsules(pose);
                for (k, c) in caps.iter_mut().enumerate() {
                    c.radius += factor * segment_sigma(k, &sigma) + config.extra;
                }
                caps
            };
            let last = inflated(trusted);
            for (k, out) in frames.iter_mut().enumerate() {
                if k <= trusted {
                    out.extend(inflated(k));
                } else {
                    let past = (k - trusted) as f64 * f.dt;
                    let grow = match config.past_trust {
                        PastTrust::Hold => 0.0,
                        PastTrust::Grow { speed, cap } => (speed * past).min(cap),
                    };
                    out.extend(last.iter().map(|c| Capsule {
                        radius: c.radius + grow,
                        ..*c
                    }));
                }
            }
        }
        Ok(PredictedObstacles {
            frames,
            dt: DT,
            trusted: all_trusted,
        })
    }

    /// Number of frames (waypoints + 1).
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Whether no frame holds a capsule.
    pub fn has_no_capsules(&self) -> bool {
        self.frames.iter().all(|f| f.is_empty())
    }
}
