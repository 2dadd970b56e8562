//! Building an episode's scene from its scenario: the arm and its task
//! goals, the environment, the people and the physics world.

use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::error::{OrRunError, RunError, Source};
use super::spec::{HumanSource, HumanSpec, ScenarioSpec};
use crate::motion::dataset::H36mFolder;
use crate::motion::synth::SyntheticSet;
use crate::motion::{FPS, FrameConvention, Motion, MotionSource};
use crate::robot::ik::reach;
use crate::robot::{Kinematics, LoadOptions, RobotModel, load_urdf};
use crate::sim::{HumanReplay, Placement, World, WorldConfig};

/// The arm of a scenario, where it stands, and its task in joint space.
pub struct Arm {
    /// The arm.
    pub model: RobotModel,
    /// Its base pose in the world.
    pub base: Isometry3<f64>,
    /// Its kinematics at that base.
    pub kinematics: Kinematics,
    /// The task's goals in joint space (the arm starts at the first).
    pub goals: Vec<Vec<f64>>,
}

/// A pose on the floor plane: `xyz` and a yaw about z in degrees.
pub fn pose_iso(xyz: [f64; 3], yaw_deg: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians()),
    )
}

fn load_options(spec: &ScenarioSpec) -> LoadOptions {
    LoadOptions {
        package_paths: spec.robot.package_paths.clone(),
        tool_link: spec.robot.tool_link.clone(),
        tool_offset: spec.robot.tool_offset,
        ..Default::default()
    }
}

/// Loads the scenario's arm (`robot.*`) and solves its task goals.
pub fn load_arm(spec: &ScenarioSpec) -> Result<Arm, RunError> {
    let model = load_urdf(&spec.robot.urdf, &load_options(spec))
        .or_run_error(Source::Robot, &spec.label())?;
    let base = pose_iso(spec.robot.base, spec.robot.base_yaw_deg);
    let kinematics = Kinematics::new(&model, base);
    let goals = task_goals(spec, &model, &kinematics)?;
    Ok(Arm {
        model,
        base,
        kinematics,
        goals,
    })
}

/// Joint-space goals: joint goals as given (checked against the limits),
/// Cartesian ones by inverse kinematics of the tool point, each seeded by
/// the previous Cartesian solution.
fn task_goals(
    spec: &ScenarioSpec,
    model: &RobotModel,
    kin: &Kinematics,
) -> Result<Vec<Vec<f64>>, RunError> {
    let task_error = |problem: String| RunError::new(Source::Task, &spec.label(), problem);
    let n = model.dof();
    let limits = model.dof_limits();
    let mut seed = model.neutral();
    let mut goals = Vec::new();
    for (i, g) in spec.task.goals.iter().enumerate() {
        let q = match (&g.joints, &g.position) {
            (Some(q), _) => {
                if q.len() != n {
                    return Err(task_error(format!(
                        "task.goals[{i}] has {} joint values; {} has {n}",
                        q.len(),
                        model.name
                    )));
                }
                if let Some(j) =
                    (0..n).find(|&j| q[j] < limits[j].0 - 1e-9 || q[j] > limits[j].1 + 1e-9)
                {
                    return Err(task_error(format!(
                        "task.goals[{i}] joint {j} = {} is outside [{}, {}]",
                        q[j], limits[j].0, limits[j].1
                    )));
                }
                q.clone()
            }
            (None, Some(p)) => {
                let (q, miss) = reach(model, kin, Point3::from(*p), &seed);
                if miss > 0.01 {
                    return Err(task_error(format!(
                        "task.goals[{i}]: position {p:?} is out of reach of the arm at robot.base = {:?} (closest {miss:.3} m away)",
                        spec.robot.base
                    )));
                }
                seed = q.clone();
                q
            }
            _ => {
                return Err(task_error(format!(
                    "task.goals[{i}] has neither joints nor position"
                )));
            }
        };
        goals.push(q);
    }
    Ok(goals)
}

/// Loads the scenario's static objects (`environment`), each at its pose.
pub fn load_environment(
    spec: &ScenarioSpec,
) -> Result<Vec<(RobotModel, Isometry3<f64>)>, RunError> {
    let options = LoadOptions {
        require_movable_joint: false,
        tool_link: None,
        tool_offset: [0.0; 3],
        ..load_options(spec)
    };
    spec.environment
        .iter()
        .map(|o| {
            let m = load_urdf(&o.urdf, &options).or_run_error(Source::Robot, &spec.label())?;
            Ok((m, pose_iso([o.position[0], o.position[1], 0.0], o.yaw_deg)))
        })
        .collect()
}

/// The motion of one person as the scenario describes it (32 joints, or
/// the 17 body joints of a BVH or positions file; world frame, on the
/// floor), cut to `start_s` / `duration_s`.
pub fn human_motion(
    spec: &ScenarioSpec,
    h: &HumanSpec,
    data: Option<&Path>,
) -> Result<Motion, RunError> {
    let human_error = |problem: String| RunError::new(Source::Human, &spec.label(), problem);
    let full = source_motion(h, data).map_err(human_error)?;
    let first = (h.start_s * FPS).round() as usize;
    let last = match h.duration_s {
        Some(d) => first
            .saturating_add((d * FPS).round() as usize)
            .min(full.frames()),
        None => full.frames(),
    };
    if first.saturating_add(2) > last {
        return Err(human_error(format!(
            "the person's motion has {} frames; start_s leaves none",
            full.frames()
        )));
    }
    let clip = full.slice(first..last);
    if !h.placement.recentre {
        return Ok(clip);
    }
    let mean_root = (0..clip.frames())
        .map(|f| clip.frame(f)[0])
        .sum::<Vector3<f64>>()
        / clip.frames() as f64;
    let shift = Vector3::new(mean_root.x, mean_root.y, 0.0);
    let positions = clip.positions().iter().map(|p| p - shift).collect();
    Ok(Motion::new(clip.joints(), positions))
}

/// The whole motion of a person's source: a synthetic script or set
/// sequence, a Human3.6M sequence stood on the floor, or the 17 body joints
/// of a BVH or positions file (at 25 fps in the world frame, where the
/// file's floor is).
pub fn source_motion(h: &HumanSpec, data: Option<&Path>) -> Result<Motion, String> {
    let sub = h.subaction.unwrap_or(1);
    match h.source {
        HumanSource::Synthetic => match (&h.script, &h.action) {
            (Some(script), _) => script.generate().map_err(|e| e.to_string()),
            (None, Some(action)) => SyntheticSet
                .load("synthetic", action, sub, FrameConvention::Global)
                .map_err(|e| e.to_string()),
            (None, None) => Err("a synthetic person needs a script or an action".into()),
        },
        HumanSource::H36m => {
            let dir = data
                .map(Path::to_path_buf)
                .unwrap_or_else(H36mFolder::default_path);
            let folder = H36mFolder::open(&dir).map_err(|e| e.to_string())?;
            let (subject, action) = (
                h.subject.as_deref().unwrap_or(""),
                h.action.as_deref().unwrap_or(""),
            );
            let m = folder
                .load(subject, action, sub, FrameConvention::Global)
                .map_err(|e| e.to_string())?;
            // Human3.6M's integrated root drifts vertically; stand the person on the floor.
            Ok(m.grounded(FPS as usize))
        }
        HumanSource::Bvh | HumanSource::Positions => h
            .person_file()
            .ok_or_else(|| "a bvh or positions person needs `file`".to_string())?
            .load()
            .map_err(|e| e.to_string()),
    }
}

/// The seed's shift of a person's start time, uniform in ±`jitter` s. Its
/// own random stream, so every condition of a seed sees the same person.
fn time_jitter(jitter: f64, seed: u64) -> f64 {
    if jitter == 0.0 {
        return 0.0;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7143_e000_0000_0001);
    jitter * (2.0 * rng.random::<f64>() - 1.0)
}

/// The seed's extra skip into a person's clip, uniform in [0, `jitter`] s,
/// from its own random stream.
fn start_jitter(jitter: f64, seed: u64) -> f64 {
    if jitter == 0.0 {
        return 0.0;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5747_a400_0000_0002);
    jitter * rng.random::<f64>()
}

/// What a seed made of one person: the encounter an episode is one of.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Encounter {
    /// Shift of the person's start time, s.
    pub time_shift_s: f64,
    /// Extra seconds skipped into the clip, s.
    pub start_shift_s: f64,
}

/// The seed of person `index`'s own random streams (jitters, sensor) in an
/// episode seeded `seed`: the first person's is the episode seed itself.
pub fn person_seed(seed: u64, index: usize) -> u64 {
    if index == 0 {
        seed
    } else {
        seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
    }
}

/// Loads and places the scenario's people for `seed`, with the encounter
/// the seed made of each; two people whose bodies overlap at the start are
/// refused.
pub fn load_people(
    spec: &ScenarioSpec,
    seed: u64,
    data: Option<&Path>,
) -> Result<Vec<(HumanReplay, Encounter)>, RunError> {
    let people = spec
        .humans
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let own = person_seed(seed, i);
            let encounter = Encounter {
                time_shift_s: time_jitter(h.placement.time_jitter_s, own),
                start_shift_s: start_jitter(h.start_jitter_s, own),
            };
            let shifted = HumanSpec {
                start_s: h.start_s + encounter.start_shift_s,
                ..h.clone()
            };
            let motion = human_motion(spec, &shifted, data)?;
            let p = &h.placement;
            let placement = Placement {
                x: p.position[0],
                y: p.position[1],
                yaw: p.yaw_deg.to_radians(),
                time_offset: p.time_offset_s + encounter.time_shift_s,
                rate: p.rate,
            };
            let replay =
                HumanReplay::new(&motion, placement).or_run_error(Source::Human, &spec.label())?;
            Ok((replay, encounter))
        })
        .collect::<Result<Vec<_>, RunError>>()?;
    refuse_overlaps(spec, &people)?;
    Ok(people)
}

/// Refuses two people whose body capsules overlap at the episode's start.
fn refuse_overlaps(
    spec: &ScenarioSpec,
    people: &[(HumanReplay, Encounter)],
) -> Result<(), RunError> {
    let bodies: Vec<_> = people.iter().map(|(r, _)| r.capsules_at(0.0)).collect();
    for i in 0..bodies.len() {
        for j in i + 1..bodies.len() {
            let depth = bodies[i]
                .iter()
                .flat_map(|a| bodies[j].iter().map(move |b| (a, b)))
                .map(|(a, b)| {
                    crate::robot::capsule_distance(&a.a, &a.b, a.radius, &b.a, &b.b, b.radius)
                        .distance
                })
                .fold(f64::INFINITY, f64::min);
            if depth < 0.0 {
                return Err(RunError::new(
                    Source::Human,
                    &spec.label(),
                    format!(
                        "humans[{i}] and humans[{j}] are inside each other at the start (their bodies overlap by {:.3} m): \
                         move one (placement.position) or start it later (placement.time_offset_s)",
                        -depth
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The physics world of an episode: the arm at its first goal, the
/// environment and the people.
pub fn build_world(
    spec: &ScenarioSpec,
    arm: &Arm,
    people: Vec<HumanReplay>,
    environment: Vec<(RobotModel, Isometry3<f64>)>,
) -> Result<World, RunError> {
    let config = WorldConfig {
        dt: 1.0 / spec.timing.physics_hz as f64,
        base: arm.base,
        // A replayed person cannot react to a touch, and an infinitely heavy
        // kinematic body shoving a motor-driven arm into the table makes the
        // solver diverge; contacts are measured geometrically by the monitor
        // either way.
        solid_humans: false,
        ..Default::default()
    };
    World::new(&arm.model, &arm.goals[0], people, environment, config)
        .or_run_error(Source::World, &spec.label())
}
