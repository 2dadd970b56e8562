//! Synthetic humans: deterministic, parameterised procedural motion in the
//! 32-joint Human3.6M skeleton with its exact bone lengths.
//!
//! A [`SynthScript`] is a list of [`SynthAction`]s played one after another:
//! walking along a polyline with a gait cycle (turning at its corners),
//! turning on the spot, reaching to a point with one arm, and standing with a
//! small sway. Every joint is placed at its parent plus the bone length along
//! a chosen unit direction, so bone lengths are exact by construction.
//! Synthetic humans are the embedded default on a machine without
//! Human3.6M, and fixtures for tests.

use std::f64::consts::{PI, TAU};

use nalgebra::{Rotation3, Unit, Vector3};
use serde::{Deserialize, Serialize};

pub mod bounds;

use self::bounds::{ANGLE_DEG, Bounds, COORDINATE_M, DURATION_S, MAX_SECONDS};
use super::dataset::MotionSource;
use super::skeleton::{JOINT_COUNT, PARENTS, bone_length_m};
use super::{FPS, FrameConvention, Motion, MotionError};

/// Which arm reaches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Arm {
    /// The left arm.
    Left,
    /// The right arm.
    Right,
}

/// One step of a synthetic script.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum SynthAction {
    /// Walk through `waypoints` (x, y on the floor, metres) at `speed` m/s,
    /// accelerating from and stopping at rest, turning at the corners.
    Walk {
        /// Floor points to walk through, in order.
        waypoints: Vec<[f64; 2]>,
        /// Cruise speed, m/s.
        speed: f64,
    },
    /// Turn on the spot by `degrees` (positive = counter-clockwise seen from above).
    Turn {
        /// Yaw change, degrees.
        degrees: f64,
        /// Duration, seconds.
        seconds: f64,
    },
    /// Reach with one arm to a world point and back.
    Reach {
        /// The arm.
        arm: Arm,
        /// Target point (x, y, z), metres; clamped to the arm's reach.
        target: [f64; 3],
        /// Duration of the whole reach (out, hold, back), seconds.
        seconds: f64,
    },
    /// Stand still with a small sway.
    Stand {
        /// Duration, seconds.
        seconds: f64,
        /// Sway amplitude of the hips, metres.
        sway: f64,
    },
}

/// A synthetic human: a start position and heading and a list of actions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthScript {
    /// Start position on the floor (x, y), metres.
    pub start: [f64; 2],
    /// Start heading, degrees from +X, counter-clockwise.
    pub heading_deg: f64,
    /// The actions, played in order.
    pub actions: Vec<SynthAction>,
}

impl SynthAction {
    /// The first parameter out of its range, as `key = value: expected …`.
    fn check(&self) -> Result<(), String> {
        let key = |k: &'static str| move |e: String| format!("{k} = {e}");
        match self {
            SynthAction::Walk { waypoints, speed } => {
                if waypoints.is_empty() {
                    return Err("waypoints: a walk needs at least one waypoint".into());
                }
                for (i, w) in waypoints.iter().enumerate() {
                    COORDINATE_M
                        .check_all(w)
                        .map_err(|(j, e)| format!("waypoints[{i}][{j}] = {e}"))?;
                }
                WALK_SPEED.check(*speed).map_err(key("speed"))
            }
            SynthAction::Turn { degrees, seconds } => {
                ANGLE_DEG.check(*degrees).map_err(key("degrees"))?;
                DURATION_S.check(*seconds).map_err(key("seconds"))
            }
            SynthAction::Reach {
                target, seconds, ..
            } => {
                COORDINATE_M
                    .check_all(target)
                    .map_err(|(i, e)| format!("target[{i}] = {e}"))?;
                DURATION_S.check(*seconds).map_err(key("seconds"))
            }
            SynthAction::Stand { seconds, sway } => {
                DURATION_S.check(*seconds).map_err(key("seconds"))?;
                SWAY_M.check(*sway).map_err(key("sway"))
            }
        }
    }
}

/// The state a script's generator carries from frame to frame.
#[derive(Clone, Copy, Debug)]
struct BodyState {
    position: [f64; 2],
    heading: f64,
    /// Gait phase, radians (0 = right heel strike).
    phase: f64,
    /// Gait amplitude in [0, 1]: 0 standing, 1 full stride.
    stride: f64,
    /// Hip sway offset along the body's left axis, metres.
    sway: f64,
    /// Reach blend in [0, 1] and its target.
    reach: Option<(Arm, Vector3<f64>, f64)>,
}

/// Stride length at full gait, metres (one full cycle = two steps).
const CYCLE_LENGTH: f64 = 1.3;
/// Largest turning rate while walking, rad/s.
const TURN_RATE: f64 = 2.0;

/// Cruise speed of a walk, m/s.
pub const WALK_SPEED: Bounds = Bounds::closed(0.1, 3.0, "m/s");

/// Sway amplitude of a stand, metres.
pub const SWAY_M: Bounds = Bounds::open(-0.2, 0.2, "metres");

impl SynthScript {
    /// Validates parameters: every number in its range (places within
    /// [`bounds::COORDINATE_M`], angles within [`bounds::ANGLE_DEG`],
    /// durations within [`bounds::DURATION_S`], speeds within
    /// [`WALK_SPEED`]), at least one action, and the whole script at most
    /// [`bounds::MAX_SECONDS`] long, so that generating it allocates a
    /// bounded number of frames.
    pub fn validate(&self) -> Result<(), MotionError> {
        self.check()
            .map_err(|what| MotionError::Request(format!("synthetic script: {what}")))
    }

    /// What [`SynthScript::validate`] checks, as `key = value: expected …`
    /// with the keys of a scenario file (`start[1]`, `actions[2].seconds`).
    pub fn check(&self) -> Result<(), String> {
        if self.actions.is_empty() {
            return Err("actions: no actions".into());
        }
        COORDINATE_M
            .check_all(&self.start)
            .map_err(|(i, e)| format!("start[{i}] = {e}"))?;
        ANGLE_DEG
            .check(self.heading_deg)
            .map_err(|e| format!("heading_deg = {e}"))?;
        for (k, a) in self.actions.iter().enumerate() {
            a.check().map_err(|e| format!("actions[{k}].{e}"))?;
        }
        let seconds = self.nominal_seconds();
        if seconds > MAX_SECONDS {
            return Err(format!(
                "actions: the script lasts about {} s; expected at most {MAX_SECONDS} s",
                bounds::short(seconds)
            ));
        }
        Ok(())
    }

    /// The script's length at the nominal speeds (walks along straight
    /// lines at their cruise speed), seconds.
    fn nominal_seconds(&self) -> f64 {
        let mut at = self.start;
        let mut total = 0.0;
        for action in &self.actions {
            match action {
                SynthAction::Walk { waypoints, speed } => {
                    for w in waypoints {
                        total += (w[0] - at[0]).hypot(w[1] - at[1]) / speed;
                        at = *w;
                    }
                }
                SynthAction::Turn { seconds, .. }
                | SynthAction::Reach { seconds, .. }
                | SynthAction::Stand { seconds, .. } => total += seconds,
            }
        }
        total
    }

    /// Generates the motion at 25 fps in the world frame.
    pub fn generate(&self) -> Result<Motion, MotionError> {
        self.validate()?;
        let dt = 1.0 / FPS;
        let mut s = BodyState {
            position: self.start,
            heading: self.heading_deg.to_radians(),
            phase: 0.0,
            stride: 0.0,
            sway: 0.0,
            reach: None,
        };
        let mut frames: Vec<BodyState> = vec![s];
        for action in &self.actions {
            match action {
                SynthAction::Walk { waypoints, speed } => {
                    walk(&mut s, waypoints, *speed, dt, &mut frames)
                }
                SynthAction::Turn { degrees, seconds } => {
                    let n = (seconds * FPS).round().max(1.0) as usize;
                    let h0 = s.heading;
                    for k in 1..=n {
                        s.heading = h0 + degrees.to_radians() * smoothstep(k as f64 / n as f64);
                        // Small stepping on the spot while turning.
                        s.stride = 0.25 * (PI * k as f64 / n as f64).sin();
                        s.phase += TAU * dt * 1.8;
                        frames.push(s);
                    }
                    s.stride = 0.0;
                }
                SynthAction::Reach {
                    arm,
                    target,
                    seconds,
                } => {
                    let n = (seconds * FPS).round().max(1.0) as usize;
                    for k in 1..=n {
                        let u = k as f64 / n as f64;
                        // Out over the first 40%, hold, back over the last 40%.
                        let blend =
                            smoothstep((u / 0.4).min(1.0)) * smoothstep(((1.0 - u) / 0.4).min(1.0));
                        s.reach = Some((*arm, Vector3::from(*target), blend));
                        frames.push(s);
                    }
                    s.reach = None;
                }
                SynthAction::Stand { seconds, sway } => {
                    let n = (seconds * FPS).round().max(1.0) as usize;
                    for k in 1..=n {
                        let t = k as f64 * dt;
                        s.sway = sway * (TAU * 0.25 * t).sin() * smoothstep((t / 1.0).min(1.0));
                        frames.push(s);
                    }
                    s.sway = 0.0;
                }
            }
        }
        let mut positions = Vec::with_capacity(frames.len() * JOINT_COUNT);
        for f in &frames {
            positions.extend_from_slice(&pose(f));
        }
        Ok(Motion::new(JOINT_COUNT, positions))
    }
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

fn wrap_angle(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

/// Walks through the waypoints: the speed ramps up over 1 s and down to a
/// stop at the last waypoint; the heading turns toward the next waypoint at
/// a bounded rate, so corners are rounded turns.
fn walk(
    s: &mut BodyState,
    waypoints: &[[f64; 2]],
    speed: f64,
    dt: f64,
    frames: &mut Vec<BodyState>,
) {
    let mut target = 0;
    let mut v = 0.0_f64;
    let total_len: f64 = std::iter::once(s.position)
        .chain(waypoints.iter().copied())
        .collect::<Vec<_>>()
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    let max_frames = ((total_len / speed + 10.0) * FPS * 4.0) as usize + 100;
    for _ in 0..max_frames {
        let goal = waypoints[target];
        let (dx, dy) = (goal[0] - s.position[0], goal[1] - s.position[1]);
        let dist = dx.hypot(dy);
        let last = target + 1 == waypoints.len();
        if dist < 0.05 || (!last && dist < 0.3) {
            if last {
                break;
            }
            target += 1;
            continue;
        }
        let desired = dy.atan2(dx);
        let turn = wrap_angle(desired - s.heading).clamp(-TURN_RATE * dt, TURN_RATE * dt);
        s.heading += turn;
        // Brake so as to stop at the last waypoint (v^2 = 2 a d with a = 0.8 m/s^2).
        let remaining: f64 = dist
            + waypoints[target..]
                .windows(2)
                .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                .sum::<f64>();
        let v_cap = (2.0 * 0.8 * remaining).sqrt();
        // Slow down in sharp turns.
        let turn_slow = 1.0 - 0.6 * (wrap_angle(desired - s.heading).abs() / PI);
        v = (v + speed * dt).min(speed * turn_slow).min(v_cap).max(0.05);
        s.position[0] += v * s.heading.cos() * dt;
        s.position[1] += v * s.heading.sin() * dt;
        s.stride = (v / 1.3).min(1.0);
        // Cadence: distance per cycle shrinks with speed, keeping stride length plausible.
        let cycle = CYCLE_LENGTH * (0.55 + 0.45 * s.stride);
        s.phase += TAU * v * dt / cycle;
        frames.push(*s);
    }
    s.stride = 0.0;
}

/// Places the 32 joints of one frame.
fn pose(s: &BodyState) -> [Vector3<f64>; JOINT_COUNT] {
    let up = Vector3::z();
    let fwd = Vector3::new(s.heading.cos(), s.heading.sin(), 0.0);
    let left = up.cross(&fwd);
    let a = s.stride;
    let ph = s.phase;
    // Pitch a direction `base` (in the sagittal plane) forward by `angle` about the left axis.
    let pitch = |dir: Vector3<f64>, angle: f64| {
        Rotation3::from_axis_angle(&Unit::new_normalize(-left), angle) * dir
    };
    let down = -up;

    let mut d = [Vector3::zeros(); JOINT_COUNT];
    // Legs: hip flexion, knee flexion (swing phase), foot pitch.
    for (side, hip, knee, ankle, toe, site) in [(0.0, 1, 2, 3, 4, 5), (PI, 6, 7, 8, 9, 10)] {
        let p = ph + side;
        let hip_angle = a * 0.45 * p.sin();
        let knee_bend = a * (0.15 + 0.55 * (0.5 + 0.5 * (p + 0.9).sin()).powi(3));
        let sign = if hip == 1 { -1.0 } else { 1.0 };
        d[hip] = left * sign;
        d[knee] = pitch(down, hip_angle);
        d[ankle] = pitch(down, hip_angle - knee_bend);
        let foot = pitch(fwd, hip_angle - knee_bend + 0.1 * a * p.cos());
        d[toe] = (foot - 0.3 * up).normalize();
        d[site] = d[toe];
    }
    // Torso: slight forward lean with speed, small twist with the gait.
    let torso = pitch(up, 0.06 * a);
    let twist = Rotation3::from_axis_angle(&Unit::new_normalize(up), 0.08 * a * ph.sin());
    d[11] = torso;
    d[12] = torso;
    d[13] = torso;
    d[14] = pitch(up, 0.1 + 0.06 * a);
    d[15] = d[14];
    d[16] = torso;
    d[24] = torso;
    let shoulder_dir = |sign: f64| (twist * (left * sign) - 0.15 * up).normalize();
    d[17] = shoulder_dir(1.0);
    d[25] = shoulder_dir(-1.0);
    // Arms swing opposite to the legs on the same side.
    for (sign, upper, fore, hand, thumb, tsite, wend, wsite, p) in [
        (1.0, 18, 19, 20, 21, 22, 23, 0, ph),
        (-1.0, 26, 27, 28, 29, 30, 31, 0, ph + PI),
    ] {
        let _ = wsite;
        let swing = a * 0.35 * p.sin();
        let out = left * sign * 0.08;
        d[upper] = (pitch(down, swing) + out).normalize();
        d[fore] = (pitch(down, swing + 0.25 + 0.2 * a) + out).normalize();
        d[hand] = d[fore];
        d[thumb] = d[fore];
        d[tsite] = (d[fore] + fwd * 0.3).normalize();
        d[wend] = d[tsite];
    }

    // Root: pelvis height so that the lowest foot touches the floor.
    let mut pos = [Vector3::zeros(); JOINT_COUNT];
    let sway = left * s.sway;
    let place =
        |d: &[Vector3<f64>; JOINT_COUNT], pos: &mut [Vector3<f64>; JOINT_COUNT], height: f64| {
            pos[0] = Vector3::new(s.position[0], s.position[1], height) + sway;
            for i in 1..JOINT_COUNT {
                pos[i] = pos[PARENTS[i] as usize] + d[i] * bone_length_m(i);
            }
        };
    place(&d, &mut pos, 0.0);
    // Stand on the floor before reaching, so that a reach target is in world coordinates.
    let height = -pos.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    place(&d, &mut pos, height);
    if let Some((arm, target, blend)) = s.reach
        && blend > 0.0
    {
        reach_arm(&mut d, &pos, arm, target, blend, fwd, up);
        place(&d, &mut pos, height);
    }
    let lowest = pos.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    for p in pos.iter_mut() {
        p.z -= lowest;
    }
    pos
}

/// Two-link inverse kinematics for a reaching arm: the wrist goes to the
/// target (clamped to the arm's reach), the elbow hangs down and out. The
/// arm's bone directions are slerped from the rest pose by `blend`, so the
/// reach starts and ends exactly at rest.
fn reach_arm(
    d: &mut [Vector3<f64>; JOINT_COUNT],
    pos: &[Vector3<f64>; JOINT_COUNT],
    arm: Arm,
    target: Vector3<f64>,
    blend: f64,
    fwd: Vector3<f64>,
    up: Vector3<f64>,
) {
    let (shoulder, upper, fore, hand, thumb, tsite, wend) = match arm {
        Arm::Left => (17, 18, 19, 20, 21, 22, 23),
        Arm::Right => (25, 26, 27, 28, 29, 30, 31),
    };
    let l1 = bone_length_m(upper);
    let l2 = bone_length_m(fore);
    let s = pos[shoulder];
    let to = target - s;
    let dist = to.norm().clamp(0.05, (l1 + l2) * 0.98);
    let dir = if to.norm() < 1e-9 {
        fwd
    } else {
        to.normalize()
    };
    // Law of cosines for the angle at the shoulder.
    let cos_a = ((l1 * l1 + dist * dist - l2 * l2) / (2.0 * l1 * dist)).clamp(-1.0, 1.0);
    let pole = -up - dir * (-up).dot(&dir);
    let pole = if pole.norm() < 1e-6 {
        fwd.cross(&dir)
    } else {
        pole
    }
    .normalize();
    let elbow = s + (dir * cos_a + pole * (1.0 - cos_a * cos_a).sqrt()) * l1;
    let wrist = s + dir * dist;
    let ik_upper = (elbow - s).normalize();
    let ik_fore = (wrist - elbow).normalize();
    let ik_hand = (ik_fore + fwd * 0.3).normalize();
    let slerp = |from: Vector3<f64>, to: Vector3<f64>| {
        let (a, b) = (Unit::new_normalize(from), Unit::new_normalize(to));
        a.try_slerp(&b, blend, 1e-9)
            .unwrap_or(if blend < 0.5 { a } else { b })
            .into_inner()
    };
    d[upper] = slerp(d[upper], ik_upper);
    d[fore] = slerp(d[fore], ik_fore);
    d[hand] = d[fore];
    d[thumb] = d[fore];
    d[tsite] = slerp(d[tsite], ik_hand);
    d[wend] = d[tsite];
}

/// Removes the root's position and heading from a motion whose root is
/// joint 0: the synthetic counterpart of the root-relative convention
/// (root at the origin, facing +X).
pub fn to_local(global: &Motion) -> Motion {
    let mut out = Vec::with_capacity(global.positions().len());
    for t in 0..global.frames() {
        let f = global.frame(t);
        // Heading from the hip axis (left hip minus right hip).
        let hips = f[6] - f[1];
        let yaw = hips.y.atan2(hips.x) - PI / 2.0;
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), -yaw);
        out.extend(f.iter().map(|p| r * (p - f[0])));
    }
    Motion::new(global.joints(), out)
}

/// The built-in synthetic set: four actions with two subactions each, long
/// enough for every protocol (over 40 s each).
#[derive(Clone, Debug, Default)]
pub struct SyntheticSet;

/// The actions of the built-in synthetic set.
pub const SYNTHETIC_ACTIONS: [&str; 4] = [
    "synth-walking",
    "synth-turning",
    "synth-reaching",
    "synth-standing",
];

impl SyntheticSet {
    /// The script of one synthetic sequence, or `None` if unknown.
    pub fn script(action: &str, subaction: u32) -> Option<SynthScript> {
        let v = if subaction == 1 { 1.0 } else { 1.15 };
        let script = match (action, subaction) {
            ("synth-walking", 1 | 2) => SynthScript {
                start: [0.0, 0.0],
                heading_deg: 0.0,
                actions: (0..4)
                    .flat_map(|k| {
                        let s = 4.0 * v;
                        [
                            SynthAction::Walk {
                                waypoints: vec![[s, 0.5 * k as f64], [s, s], [0.0, s], [0.0, 0.0]],
                                speed: 1.1 * v,
                            },
                            SynthAction::Stand {
                                seconds: 1.0,
                                sway: 0.01,
                            },
                        ]
                    })
                    .collect(),
            },
            ("synth-turning", 1 | 2) => SynthScript {
                start: [1.0, -1.0],
                heading_deg: 90.0,
                actions: (0..6)
                    .flat_map(|k| {
                        [
                            SynthAction::Walk {
                                waypoints: vec![[1.0 + 2.0 * v, 1.5 * (k % 2) as f64]],
                                speed: 0.9,
                            },
                            SynthAction::Turn {
                                degrees: 150.0 * v,
                                seconds: 1.6,
                            },
                            SynthAction::Walk {
                                waypoints: vec![[1.0, -1.0]],
                                speed: 1.0,
                            },
                            SynthAction::Turn {
                                degrees: -120.0,
                                seconds: 1.4,
                            },
                        ]
                    })
                    .collect(),
            },
            ("synth-reaching", 1 | 2) => SynthScript {
                start: [0.0, 0.0],
                heading_deg: 0.0,
                actions: (0..10)
                    .flat_map(|k| {
                        let side = if (k + subaction as usize).is_multiple_of(2) {
                            Arm::Right
                        } else {
                            Arm::Left
                        };
                        let y = if side == Arm::Right { -0.2 } else { 0.2 };
                        [
                            SynthAction::Stand {
                                seconds: 1.0,
                                sway: 0.01,
                            },
                            SynthAction::Reach {
                                arm: side,
                                target: [
                                    0.55 * v,
                                    y + 0.1 * (k % 3) as f64,
                                    0.9 + 0.1 * (k % 4) as f64,
                                ],
                                seconds: 2.5,
                            },
                        ]
                    })
                    .collect(),
            },
            ("synth-standing", 1 | 2) => SynthScript {
                start: [0.5, 0.5],
                heading_deg: 45.0 * subaction as f64,
                actions: vec![
                    SynthAction::Stand {
                        seconds: 20.0,
                        sway: 0.02 * v,
                    },
                    SynthAction::Turn {
                        degrees: 90.0,
                        seconds: 2.0,
                    },
                    SynthAction::Stand {
                        seconds: 20.0,
                        sway: 0.015,
                    },
                ],
            },
            _ => return None,
        };
        Some(script)
    }
}

impl MotionSource for SyntheticSet {
    fn describe(&self) -> String {
        "built-in synthetic set".into()
    }

    fn actions(&self) -> Vec<String> {
        SYNTHETIC_ACTIONS.iter().map(|s| s.to_string()).collect()
    }

    fn has(&self, _subject: &str, action: &str, subaction: u32) -> bool {
        Self::script(action, subaction).is_some()
    }

    fn load(
        &self,
        _subject: &str,
        action: &str,
        subaction: u32,
        frame: FrameConvention,
    ) -> Result<Motion, MotionError> {
        let script = Self::script(action, subaction).ok_or_else(|| {
            MotionError::Request(format!(
                "unknown synthetic sequence {action}_{subaction}: the synthetic set has {} with subactions 1 and 2",
                SYNTHETIC_ACTIONS.join(", ")
            ))
        })?;
        let global = script.generate()?;
        Ok(match frame {
            FrameConvention::Global => global,
            FrameConvention::Local => to_local(&global),
        })
    }
}
