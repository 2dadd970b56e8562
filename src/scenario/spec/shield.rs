//! A scenario's `[shield]` table: the person's speed bounds and travel
//! envelope, the read margin, the arm's braking and settling, and the rule.

use serde::{Deserialize, Serialize};

use super::SensingSpec;
use crate::shield::margin::joint_margin;
use crate::shield::reach::{MAX_TRAVEL_FRAMES, ReachBounds, SpeedBounds, TravelEnvelope};
use crate::shield::settling::{SettleAway, SettleModel, panda_away, staircase};
use crate::shield::{PANDA_SETTLE_GAIN, PANDA_SETTLE_S, SETTLE_FLOOR_M_S};
use crate::shield::{ShieldConfig, ShieldRule};

/// The safety shield's bounds on the person and on the arm's braking.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShieldSpec {
    /// Fastest a point of the person's upper body (arms, hands; and the
    /// trunk unless `trunk_speed_m_s` says otherwise) may move, m/s (SaRA's
    /// 2 m/s).
    #[serde(default = "default_human_speed")]
    pub human_speed_m_s: f64,
    /// Fastest a point of the head, torso and pelvis may move, m/s
    /// (default: `human_speed_m_s`).
    #[serde(default)]
    pub trunk_speed_m_s: Option<f64>,
    /// Fastest a point of the legs and feet may move, m/s (default: twice
    /// `human_speed_m_s`: a swinging foot moves about twice as fast as the
    /// walker).
    #[serde(default)]
    pub leg_speed_m_s: Option<f64>,
    /// How far a point of each body group may travel in 1, 2, ... frames
    /// (`[shield.travel]`; default none: the speed bounds alone).
    #[serde(default)]
    pub travel: Option<TravelSpec>,
    /// Age of the shield's observation, s (default: `sensing.latency_s`;
    /// never less).
    #[serde(default)]
    pub latency_s: Option<f64>,
    /// Error bound of a read joint position, m, added to every capsule
    /// (the hand and foot tips get more). Default: the bound that every read
    /// of an episode keeps to, except with probability `margin_probability`
    /// ([`crate::shield::margin`]: a union bound over the reads of the
    /// 3-D Gaussian `sensing.position_noise_m`).
    #[serde(default)]
    pub measurement_margin_m: Option<f64>,
    /// The chance per episode that some read of a person falls outside the
    /// default measurement margin (default 1e-6).
    #[serde(default = "default_margin_probability")]
    pub margin_probability: f64,
    /// Deceleration of every joint on the braking path, rad/s² (m/s² for a
    /// sliding joint).
    #[serde(default = "default_braking")]
    pub braking_rad_s2: f64,
    /// How far the arm may be from its command, m: added to every proxy.
    #[serde(default = "default_tracking_margin")]
    pub tracking_margin_m: f64,
    /// When the windows of the arm's settling after a commanded stop end,
    /// s after the stop (one number: one window); the failsafe counts as
    /// moving until the last. Default: the Panda-like arm's
    /// ([`crate::shield::PANDA_SETTLE_S`]); `safehri fit-settle` measures
    /// an arm's.
    #[serde(default = "default_settle", deserialize_with = "one_or_many")]
    pub settle_s: Vec<f64>,
    /// How fast the arm's points may move in each settling window, per m/s
    /// of the fastest point's speed when the arm started to brake (one per
    /// window of `settle_s`; default: the Panda-like arm's).
    #[serde(default = "default_settle_gain", deserialize_with = "one_or_many")]
    pub settle_gain: Vec<f64>,
    /// How fast the arm's points may move while it settles after braking
    /// from rest, m/s (default 0.005).
    #[serde(default = "default_settle_floor")]
    pub settle_floor_m_s: f64,
    /// A second settling staircase for brakings that start with one joint
    /// away from zero (`safehri fit-settle --split-joint`). Without the
    /// table, the Panda-like arm's applies where `settle_s` and
    /// `settle_gain` are its defaults, and none where they are given.
    #[serde(default)]
    pub settle_away: Option<SettleAwaySpec>,
    /// What a contact is certified to be.
    #[serde(default)]
    pub rule: ShieldRule,
    /// Slow shielded plans in advance where the forecast puts a person
    /// ([`crate::scenario::speed_profile`]; default false: with the reach
    /// grown over the whole check horizon it caps the arm far below what
    /// the shield itself certifies, see docs/shield.md).
    #[serde(default)]
    pub speed_profile: bool,
    /// Yield to the forecast: every command must also verify against each
    /// person's reachable set grown from where the forecast puts them this
    /// many seconds ahead, else the arm runs the slowest fraction the check
    /// passes (0: off; conditions without a forecast never yield). Safety
    /// rests on the check alone; this only slows the arm before the shield
    /// has to take over.
    #[serde(default)]
    pub lookahead_s: f64,
}

/// `[shield.travel]`: the farthest a point of each body group travels in
/// `[shield.settle_away]`: the staircase of brakings that start with joint
/// `joint` at |q| ≥ `min_abs_rad`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettleAwaySpec {
    /// The joint, an index among the arm's moving joints (0-based).
    pub joint: usize,
    /// Its |q| at the braking start from which this staircase applies, rad.
    pub min_abs_rad: f64,
    /// When its windows end, s after the stop.
    #[serde(deserialize_with = "one_or_many")]
    pub settle_s: Vec<f64>,
    /// Its windows' gains.
    #[serde(deserialize_with = "one_or_many")]
    pub settle_gain: Vec<f64>,
}

/// `k` frames of `step_s`, entry `k - 1` (`safehri fit-reach` writes it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TravelSpec {
    /// The frame period, s (default 0.04, 25 fps).
    #[serde(default = "default_travel_step")]
    pub step_s: f64,
    /// Head, torso and pelvis, m.
    pub trunk_m: Vec<f64>,
    /// Arms and hands, m.
    pub arms_m: Vec<f64>,
    /// Thighs, shins and feet, m.
    pub legs_m: Vec<f64>,
}

impl TravelSpec {
    /// The table of an envelope (its first `len` entries).
    pub fn of(e: &TravelEnvelope) -> Self {
        TravelSpec {
            step_s: e.step_s,
            trunk_m: e.trunk[..e.len].to_vec(),
            arms_m: e.upper_body[..e.len].to_vec(),
            legs_m: e.legs[..e.len].to_vec(),
        }
    }

    /// The groups with their keys.
    pub fn groups(&self) -> [(&'static str, &[f64]); 3] {
        [
            ("trunk_m", &self.trunk_m),
            ("arms_m", &self.arms_m),
            ("legs_m", &self.legs_m),
        ]
    }

    /// The envelope; the lengths are checked by the scenario's validation
    /// (at most [`MAX_TRAVEL_FRAMES`], the same for the three groups).
    pub fn envelope(&self) -> TravelEnvelope {
        let fill = |v: &[f64]| -> [f64; MAX_TRAVEL_FRAMES] {
            std::array::from_fn(|k| v.get(k).copied().unwrap_or(f64::INFINITY))
        };
        TravelEnvelope {
            step_s: self.step_s,
            len: self.trunk_m.len().min(MAX_TRAVEL_FRAMES),
            trunk: fill(&self.trunk_m),
            upper_body: fill(&self.arms_m),
            legs: fill(&self.legs_m),
        }
    }
}

fn default_travel_step() -> f64 {
    1.0 / crate::motion::FPS
}

impl ShieldSpec {
    /// The trunk's speed bound, m/s.
    pub fn trunk_speed(&self) -> f64 {
        self.trunk_speed_m_s.unwrap_or(self.human_speed_m_s)
    }

    /// The legs' speed bound, m/s.
    pub fn leg_speed(&self) -> f64 {
        self.leg_speed_m_s.unwrap_or(2.0 * self.human_speed_m_s)
    }

    /// The shield's settings for a sensor `sensing` read `reads` times an
    /// episode (control ticks × people × 17 joints), with the defaults that
    /// follow from it filled in.
    pub fn config(&self, sensing: &SensingSpec, reads: u64) -> ShieldConfig {
        ShieldConfig {
            reach: ReachBounds {
                speed: SpeedBounds {
                    trunk: self.trunk_speed(),
                    upper_body: self.human_speed_m_s,
                    legs: self.leg_speed(),
                },
                travel: self.travel.as_ref().map(TravelSpec::envelope),
            },
            latency_s: self.latency_s.unwrap_or(sensing.latency_s),
            measurement_margin_m: self.measurement_margin_m.unwrap_or_else(|| {
                joint_margin(sensing.position_noise_m, reads, self.margin_probability)
            }),
            braking_rad_s2: self.braking_rad_s2,
            tracking_margin_m: self.tracking_margin_m,
            settling: SettleModel {
                floor_m_s: self.settle_floor_m_s,
                steps: staircase(&self.settle_s, &self.settle_gain),
                away: match &self.settle_away {
                    Some(a) => Some(SettleAway {
                        joint: a.joint,
                        min_abs_rad: a.min_abs_rad,
                        steps: staircase(&a.settle_s, &a.settle_gain),
                    }),
                    None if self.settle_s == default_settle()
                        && self.settle_gain == default_settle_gain() =>
                    {
                        Some(panda_away())
                    }
                    None => None,
                },
            },
            catch_up: crate::shield::settling::ServoCatchUp::from_poles(
                crate::sim::WorldConfig::default().servo_poles(),
            ),
            rule: self.rule,
        }
    }
}

impl Default for ShieldSpec {
    fn default() -> Self {
        ShieldSpec {
            human_speed_m_s: default_human_speed(),
            trunk_speed_m_s: None,
            leg_speed_m_s: None,
            travel: None,
            latency_s: None,
            measurement_margin_m: None,
            margin_probability: default_margin_probability(),
            braking_rad_s2: default_braking(),
            tracking_margin_m: default_tracking_margin(),
            settle_s: default_settle(),
            settle_gain: default_settle_gain(),
            settle_floor_m_s: default_settle_floor(),
            settle_away: None,
            rule: ShieldRule::default(),
            speed_profile: false,
            lookahead_s: 0.0,
        }
    }
}

fn default_human_speed() -> f64 {
    ShieldConfig::default().reach.speed.upper_body
}
fn default_margin_probability() -> f64 {
    1e-6
}
fn default_braking() -> f64 {
    ShieldConfig::default().braking_rad_s2
}
fn default_tracking_margin() -> f64 {
    ShieldConfig::default().tracking_margin_m
}
fn default_settle() -> Vec<f64> {
    PANDA_SETTLE_S.to_vec()
}
fn default_settle_gain() -> Vec<f64> {
    PANDA_SETTLE_GAIN.to_vec()
}
fn default_settle_floor() -> f64 {
    SETTLE_FLOOR_M_S
}

/// A number or a list of numbers, read as a list.
fn one_or_many<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum OneOrMany {
        One(f64),
        Many(Vec<f64>),
    }
    Ok(match OneOrMany::deserialize(d)? {
        OneOrMany::One(v) => vec![v],
        OneOrMany::Many(v) => v,
    })
}
