//! The σ-aware planner: obstacle-cost gradients, avoidance of static and
//! moving obstacles, limits, the QP's repair, fallbacks and finite commands.

use std::path::PathBuf;

use nalgebra::{Isometry3, Point3, Vector3};

use safehri::motion::synth::{SynthAction, SynthScript};
use safehri::motion::{JointSet, Motion};
use safehri::plan::chomp::{ChompConfig, optimise};
use safehri::plan::costs::{
    CostSet, EnvironmentCost, Evaluation, GoalCost, ObstacleCost, Smoothness, SpeedWeightedHinge,
    TrajectoryShape,
};
use safehri::plan::qp::{
    QpConfig, QpObstacles, QpOutcome, QpReport, default_constraints, limit_violation,
    min_clearance, refine,
};
use safehri::plan::waypoints::WaypointStates;
use safehri::plan::{
    DT, MotorGuard, PlanInput, PlanSource, Planner, PlannerConfig, PredictedObstacles, ProxyArm,
    RobotState, StaticObstacle, StaticObstacles, StaticShape,
};
use safehri::predict::Prediction;
use safehri::scenario::condition::Condition;

use super::conditions::condition_input;
use safehri::motion::body::{Capsule, capsules};
use safehri::robot::{LoadOptions, load_urdf};

pub(crate) fn panda() -> ProxyArm {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/panda_like.urdf");
    let model = load_urdf(&path, &LoadOptions::default()).expect("panda loads");
    ProxyArm::new(&model, Isometry3::identity()).expect("plan robot")
}

/// Start and goal: the base turned -0.9 and +0.9 rad, shoulder forward,
/// elbow bent (the arm sweeps in front of its base).
pub(crate) fn start_goal() -> (Vec<f64>, Vec<f64>) {
    let a = vec![-0.9, 0.5, 0.0, -1.6, 0.0, 1.8, 0.8];
    let mut b = a.clone();
    b[0] = 0.9;
    (a, b)
}

fn tip(robot: &ProxyArm, q: &[f64]) -> Point3<f64> {
    // The last proxy's centre is on the hand.
    let s = robot.proxy_states(q);
    let last = s.last().unwrap();
    Point3::from((last.a.coords + last.b.coords) * 0.5)
}

fn pole(at: Point3<f64>, radius: f64) -> Capsule {
    Capsule {
        a: Point3::new(at.x, at.y, 0.0),
        b: Point3::new(at.x, at.y, 2.0),
        radius,
    }
}

/// A short vertical capsule centred at `at` (an object the arm can pass
/// over or beside).
fn blob(at: Point3<f64>, radius: f64) -> Capsule {
    Capsule {
        a: at - Vector3::new(0.0, 0.0, 0.05),
        b: at + Vector3::new(0.0, 0.0, 0.05),
        radius,
    }
}

fn static_obstacles(c: Capsule, k: usize) -> PredictedObstacles {
    PredictedObstacles {
        frames: vec![vec![c]; k + 1],
        dt: DT,
        trusted: k,
    }
}

fn costs_for(
    robot: &ProxyArm,
    goal: &[f64],
    obstacles: &PredictedObstacles,
    margin: f64,
) -> CostSet {
    CostSet::new()
        .with(1.0, Smoothness::default())
        .with(
            20.0,
            GoalCost {
                goal: goal.to_vec(),
                terminal: 1.0,
            },
        )
        .with(
            200.0,
            ObstacleCost {
                obstacles: obstacles.clone(),
                moving: robot.moving.clone(),
                hinge: SpeedWeightedHinge {
                    margin,
                    epsilon: 0.15,
                    speed_floor: 0.2,
                },
            },
        )
}

/// Clearance of a whole trajectory (q0 then x) against per-waypoint capsules.
fn trajectory_clearance(
    robot: &ProxyArm,
    q0: &[f64],
    x: &[f64],
    obstacles: &PredictedObstacles,
) -> f64 {
    let states = WaypointStates::of(robot, q0, x);
    min_clearance(&states, &robot.moving, obstacles, x.len() / robot.dof())
}

#[test]
fn obstacle_cost_gradient_matches_finite_differences() {
    let robot = panda();
    let n = robot.dof();
    let k = 12;
    let (a, b) = start_goal();
    let mid: Vec<f64> = a.iter().zip(&b).map(|(x, y)| 0.5 * (x + y)).collect();
    let obstacles = static_obstacles(
        pole(tip(&robot, &mid) + Vector3::new(0.12, 0.0, 0.0), 0.1),
        k,
    );
    let v0 = vec![0.1; n];
    let shape = TrajectoryShape {
        dof: n,
        waypoints: k,
        dt: DT,
        q0: &a,
        v0: &v0,
    };
    // A curved trajectory from a toward b.
    let x: Vec<f64> = (1..=k)
        .flat_map(|i| {
            let s = i as f64 / k as f64;
            let b = &b;
            a.iter()
                .enumerate()
                .map(move |(j, qa)| qa + s * (b[j] - qa) + 0.05 * (3.0 * s + j as f64).sin())
        })
        .collect();
    let hinge = SpeedWeightedHinge {
        margin: 0.05,
        epsilon: 0.15,
        speed_floor: 0.2,
    };
    let obstacle = ObstacleCost {
        obstacles: obstacles.clone(),
        moving: robot.moving.clone(),
        hinge,
    };
    // A box beside the tip's mid-trajectory position, tilted.
    let boxed = EnvironmentCost {
        environment: StaticObstacles {
            shapes: vec![StaticObstacle {
                name: "box".into(),
                pose: Isometry3::new(
                    tip(&robot, &mid).coords + Vector3::new(0.0, 0.1, -0.12),
                    Vector3::new(0.3, -0.2, 0.5),
                ),
                shape: StaticShape::Cuboid {
                    half: Vector3::new(0.05, 0.08, 0.04),
                },
            }],
        },
        moving: robot.moving.clone(),
        hinge,
    };
    for (label, set) in [
        ("obstacle", CostSet::new().with(1.0, obstacle)),
        ("environment", CostSet::new().with(1.0, boxed)),
        ("all terms", costs_for(&robot, &b, &obstacles, 0.05)),
    ] {
        let eval = |x: &[f64], g: &mut [f64]| {
            let states = WaypointStates::of(&robot, &a, x);
            set.evaluate(
                &Evaluation {
                    shape: &shape,
                    x,
                    states: &states,
                },
                g,
            )
        };
        let mut grad = vec![0.0; x.len()];
        let value = eval(&x, &mut grad);
        assert!(
            value > 0.0,
            "{label}: the hinge must be active, cost {value}"
        );
        let mut scratch = vec![0.0; x.len()];
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        let scale = grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        assert!(scale > 0.0, "{label}: zero gradient");
        for i in 0..x.len() {
            let mut xp = x.clone();
            xp[i] += h;
            let mut xm = x.clone();
            xm[i] -= h;
            let fd = (eval(&xp, &mut scratch) - eval(&xm, &mut scratch)) / (2.0 * h);
            worst = worst.max((fd - grad[i]).abs() / scale);
        }
        assert!(
            worst < 1e-5,
            "{label}: gradient vs finite differences: worst relative error {worst:e}"
        );
    }
}

/// CHOMP then the QP for one plan against fixed obstacles.
fn plan_once(
    robot: &ProxyArm,
    q0: &[f64],
    goal: &[f64],
    obstacles: &PredictedObstacles,
    k: usize,
) -> (Vec<f64>, Vec<f64>, safehri::plan::QpReport) {
    let v0 = vec![0.0; robot.dof()];
    let shape = TrajectoryShape {
        dof: robot.dof(),
        waypoints: k,
        dt: DT,
        q0,
        v0: &v0,
    };
    let costs = costs_for(robot, goal, obstacles, 0.08);
    let init: Vec<f64> = (0..k).flat_map(|_| q0.iter().copied()).collect();
    let config = ChompConfig {
        max_iterations: 200,
        time_budget: Some(std::time::Duration::from_secs(5)),
        ..Default::default()
    };
    let (x_chomp, _) = optimise(robot, &costs, &shape, &robot.limits, &init, &config).unwrap();
    let (x, report) = refine(
        robot,
        &costs,
        &shape,
        &robot.limits,
        QpObstacles {
            humans: obstacles,
            environment: &StaticObstacles::none(),
        },
        &x_chomp,
        &default_constraints(),
        &QpConfig::default(),
    )
    .unwrap();
    (x_chomp, x, report)
}

#[test]
fn static_obstacle_on_the_straight_path_is_avoided_with_clearance_at_least_the_margin() {
    let robot = panda();
    let k = 50;
    let (a, b) = start_goal();
    let mid: Vec<f64> = a.iter().zip(&b).map(|(x, y)| 0.5 * (x + y)).collect();
    let obstacles = static_obstacles(blob(tip(&robot, &mid), 0.08), k);
    // The straight joint-space path hits the obstacle.
    let straight: Vec<f64> = (1..=k)
        .flat_map(|i| {
            let s = i as f64 / k as f64;
            a.iter()
                .zip(&b)
                .map(move |(x, y)| x + s * (y - x))
                .collect::<Vec<_>>()
        })
        .collect();
    let hit = trajectory_clearance(&robot, &a, &straight, &obstacles);
    assert!(hit < 0.0, "the straight path must collide, clearance {hit}");
    let (_, x, report) = plan_once(&robot, &a, &b, &obstacles, k);
    assert_eq!(report.outcome, QpOutcome::Feasible, "{report:?}");
    let clearance = trajectory_clearance(&robot, &a, &x, &obstacles);
    let d_safe = QpConfig::default().d_safe;
    let tol = QpConfig::default().tolerance;
    assert!(
        clearance >= d_safe - tol,
        "clearance {clearance} below the margin {d_safe}"
    );
    // And it got past the pole toward the goal.
    let last = &x[(k - 1) * robot.dof()..];
    assert!(
        last[0] > 0.6,
        "base joint only reached {} (goal {})",
        last[0],
        b[0]
    );
}

#[test]
fn limits_hold_when_the_goal_is_far() {
    let robot = panda();
    let k = 50;
    let lim = &robot.limits;
    let a = vec![-2.5, -1.5, -2.5, -2.9, -2.5, 0.1, -2.5];
    let b: Vec<f64> = (0..7).map(|j| lim.upper[j] - 0.01).collect();
    let obstacles = PredictedObstacles::empty(k);
    let v0 = vec![0.0; 7];
    let shape = TrajectoryShape {
        dof: 7,
        waypoints: k,
        dt: DT,
        q0: &a,
        v0: &v0,
    };
    let (x_chomp, x, report) = plan_once(&robot, &a, &b, &obstacles, k);
    let before = limit_violation(&shape, lim, &x_chomp);
    assert!(
        before > 0.1,
        "CHOMP alone should exceed a velocity or acceleration limit ({before})"
    );
    assert_eq!(report.outcome, QpOutcome::Feasible, "{report:?}");
    let after = limit_violation(&shape, lim, &x);
    assert!(after <= 1e-6, "limits violated by {after}");
    // Positions, velocities and accelerations, checked directly.
    let mut prev2 = a.clone();
    let mut prev = a.clone();
    for (i, q) in x.chunks(7).enumerate() {
        for j in 0..7 {
            assert!(q[j] >= lim.lower[j] - 1e-9 && q[j] <= lim.upper[j] + 1e-9);
            let v = (q[j] - prev[j]) / DT;
            assert!(
                v.abs() <= lim.velocity[j] + 1e-6,
                "waypoint {i} joint {j}: v {v}"
            );
            if i >= 1 {
                let acc = (q[j] - 2.0 * prev[j] + prev2[j]) / (DT * DT);
                assert!(
                    acc.abs() <= lim.acceleration[j] + 1e-4,
                    "waypoint {i} joint {j}: a {acc}"
                );
            }
        }
        prev2 = prev;
        prev = q.to_vec();
    }
}

#[test]
fn the_qp_restores_feasibility_of_a_slightly_infeasible_chomp_result() {
    let robot = panda();
    let k = 50;
    let (a, b) = start_goal();
    let mid: Vec<f64> = a.iter().zip(&b).map(|(x, y)| 0.5 * (x + y)).collect();
    let obstacles = static_obstacles(blob(tip(&robot, &mid), 0.08), k);
    let (_, x, report) = plan_once(&robot, &a, &b, &obstacles, k);
    assert_eq!(report.outcome, QpOutcome::Feasible);
    // Make it slightly infeasible: grow the obstacle by 4 cm.
    let bigger = static_obstacles(blob(tip(&robot, &mid), 0.12), k);
    let d_safe = QpConfig::default().d_safe;
    let tol = QpConfig::default().tolerance;
    let before = trajectory_clearance(&robot, &a, &x, &bigger);
    assert!(
        before < d_safe - tol && before > d_safe - 0.08,
        "expected a slight violation, clearance {before}"
    );
    let (fixed, report, violation) = repair_from_rest(&robot, &a, &b, &x, &bigger);
    assert_eq!(report.outcome, QpOutcome::Feasible, "{report:?}");
    let after = trajectory_clearance(&robot, &a, &fixed, &bigger);
    assert!(after >= d_safe - tol, "clearance after the QP {after}");
    assert!(violation <= 1e-6);
}

/// The QP's repair, with the default configuration, of the plan `x` from
/// `a` at rest toward `b` around `obstacles`: the repaired plan, the QP's
/// report and how far the result exceeds the joint limits.
fn repair_from_rest(
    robot: &ProxyArm,
    a: &[f64],
    b: &[f64],
    x: &[f64],
    obstacles: &PredictedObstacles,
) -> (Vec<f64>, QpReport, f64) {
    let n = robot.dof();
    let v0 = vec![0.0; n];
    let shape = TrajectoryShape {
        dof: n,
        waypoints: x.len() / n,
        dt: DT,
        q0: a,
        v0: &v0,
    };
    let costs = costs_for(robot, b, obstacles, 0.08);
    let (fixed, report) = refine(
        robot,
        &costs,
        &shape,
        &robot.limits,
        QpObstacles {
            humans: obstacles,
            environment: &StaticObstacles::none(),
        },
        x,
        &default_constraints(),
        // The first 25 waypoints are variables, the rest fixed: the
        // junction is exercised.
        &QpConfig {
            max_certified: Some(25),
            ..Default::default()
        },
    )
    .unwrap();
    let violation = limit_violation(&shape, &robot.limits, &fixed);
    (fixed, report, violation)
}

/// The QP's variables end at `max_certified` (here 25); the waypoints after it stay
/// CHOMP's. A repair of the head must keep the acceleration at the first
/// fixed waypoint within the limit (its row's only variable is the last
/// variable waypoint), or the result fails the limit check and the planner
/// falls back although the clearance holds.
#[test]
fn a_repair_of_the_head_keeps_the_junction_with_the_fixed_tail_within_the_limits() {
    let robot = panda();
    let k = 50;
    let (a, b) = start_goal();
    let free = PredictedObstacles::empty(k);
    let (_, x, report) = plan_once(&robot, &a, &b, &free, k);
    assert_eq!(report.outcome, QpOutcome::Feasible, "{report:?}");
    let n = robot.dof();
    // A small object just beside the tool at waypoint 12 (of 25 certified):
    // the plan passes 2 cm from it, inside d_safe (5 cm).
    let at = tip(&robot, &x[11 * n..12 * n]);
    let obstacles = static_obstacles(blob(at + Vector3::new(0.0, 0.0, 0.1), 0.02), k);
    let d_safe = QpConfig::default().d_safe;
    let tol = QpConfig::default().tolerance;
    let before = trajectory_clearance(&robot, &a, &x[..25 * n], &obstacles);
    assert!(
        before < d_safe - tol,
        "expected a violation, clearance {before}"
    );
    let (_, report, violation) = repair_from_rest(&robot, &a, &b, &x, &obstacles);
    assert_eq!(report.outcome, QpOutcome::Feasible, "{report:?}");
    assert!(report.min_clearance >= d_safe - tol, "{report:?}");
    assert!(violation <= 1e-5, "limits violated by {violation}");
}

/// A 17-joint walker: along +y at `x`, starting at `y0` at time 0.
fn walker(x: f64, y0: f64, seconds: f64) -> Motion {
    SynthScript {
        start: [x, y0],
        heading_deg: 90.0,
        actions: vec![
            SynthAction::Walk {
                waypoints: vec![[x, y0 + 1.2 * seconds]],
                speed: 1.2,
            },
            SynthAction::Stand {
                seconds: 3.0,
                sway: 0.0,
            },
        ],
    }
    .generate()
    .unwrap()
    .select(JointSet::J17)
}

fn pose(m: &Motion, f: usize) -> [Point3<f64>; 17] {
    let fr = m.frame(f.min(m.frames() - 1));
    std::array::from_fn(|j| Point3::from(fr[j]))
}

/// Runs `condition` closed loop (replanning every 0.12 s, executing exactly)
/// for `seconds` against `human` (frame f at time (f - 10) · dt: 10 frames
/// already observed at t = 0); returns the smallest true clearance.
fn closed_loop(robot: &ProxyArm, condition: Condition, human: &Motion, seconds: f64) -> f64 {
    let (a, b) = start_goal();
    let mut planner = Planner::new(robot.clone(), PlannerConfig::default()).unwrap();
    let k = planner.config().waypoints;
    let mut state = RobotState {
        q: a,
        qd: vec![0.0; 7],
        time: 0.0,
    };
    let mut min_clear = f64::INFINITY;
    let replan = 3; // frames
    let steps = (seconds / DT) as usize;
    let mut plan = None;
    for step in 0..steps {
        let f = 10 + step;
        if step % replan == 0 {
            let observed = human.slice(f - 9..f + 1);
            let truth = human.slice(f + 1..(f + 1 + k).min(human.frames()));
            let fallback = planner.config().fallback;
            let input = condition_input(condition, &observed, None, Some(&truth), true, fallback);
            let out = planner.plan(&state, &b, &input);
            if std::env::var_os("SAFEHRI_PLAN_DEBUG").is_some() {
                eprintln!(
                    "{condition} t={:.2} q0={:.2} {:?} {:?} clear {:?} chomp {:?}",
                    state.time,
                    state.q[0],
                    out.plan.source,
                    out.fallback_reason,
                    out.qp.as_ref().map(|q| q.min_clearance),
                    out.chomp
                        .as_ref()
                        .map(|c| (c.iterations, c.stop, c.terms.clone()))
                );
            }
            plan = Some(out.plan);
        }
        let p = plan.as_ref().unwrap();
        let t = state.time + DT;
        let (q, qd) = p.sample(t);
        state = RobotState { q, qd, time: t };
        let caps = capsules(&pose(human, f + 1));
        let obstacles = PredictedObstacles {
            frames: vec![caps.to_vec(); 2],
            dt: DT,
            trusted: 1,
        };
        let states = vec![robot.proxy_states(&state.q), robot.proxy_states(&state.q)];
        min_clear = min_clear.min(min_clearance(&states, &robot.moving, &obstacles, 1));
    }
    min_clear
}

#[test]
fn a_moving_obstacle_crossing_the_path_is_avoided_when_predicted_and_hit_by_none() {
    let robot = panda();
    let (a, b) = start_goal();
    let mid: Vec<f64> = a.iter().zip(&b).map(|(x, y)| 0.5 * (x + y)).collect();
    let t = tip(&robot, &mid);
    // When does `none` pass the middle of its sweep?
    let mut planner = Planner::new(robot.clone(), PlannerConfig::default()).unwrap();
    let state = RobotState {
        q: a.clone(),
        qd: vec![0.0; 7],
        time: 0.0,
    };
    let nominal = planner.plan(&state, &b, &PlanInput::blind());
    let k_mid = nominal
        .plan
        .q
        .iter()
        .position(|q| q[0] >= 0.0)
        .expect("`none` reaches the middle within the horizon");
    // A person walks in toward the base along the middle of the sweep,
    // stops just beyond the tip's path (arriving before `none` passes),
    // stands, and walks back out.
    let (x_in, y) = (t.x + 0.05, t.y);
    let long = SynthScript {
        start: [x_in + 1.6, y],
        heading_deg: 180.0,
        actions: vec![
            SynthAction::Walk {
                waypoints: vec![[x_in, y]],
                speed: 1.2,
            },
            SynthAction::Stand {
                seconds: 1.2,
                sway: 0.0,
            },
            SynthAction::Turn {
                degrees: 180.0,
                seconds: 0.6,
            },
            SynthAction::Walk {
                waypoints: vec![[x_in + 1.6, y]],
                speed: 1.2,
            },
            SynthAction::Stand {
                seconds: 3.0,
                sway: 0.0,
            },
        ],
    }
    .generate()
    .unwrap()
    .select(JointSet::J17);
    let arrive = (0..long.frames())
        .find(|&f| long.frame(f)[0].x <= x_in + 0.05)
        .expect("the walker arrives");
    let start = arrive.saturating_sub(10 + k_mid.saturating_sub(3));
    let human = long.slice(start..long.frames());
    let none = closed_loop(&robot, Condition::None, &human, 3.0);
    let oracle = closed_loop(&robot, Condition::Oracle, &human, 3.0);
    eprintln!("none {none:.3} m, oracle {oracle:.3} m");
    assert!(none < 0.0, "`none` should hit the walker, clearance {none}");
    assert!(
        oracle > 0.0,
        "`oracle` should avoid the walker, clearance {oracle}"
    );
}

pub(crate) fn standing(x: f64, y: f64, frames: usize) -> Motion {
    let m = walker(x, y, 0.0);
    let f = m.frame(m.frames() - 1).to_vec();
    Motion::new(17, (0..frames).flat_map(|_| f.iter().copied()).collect())
}

#[test]
fn nan_and_infinity_never_reach_the_motors() {
    let robot = panda();
    let (a, b) = start_goal();
    let mut planner = Planner::new(robot.clone(), PlannerConfig::default()).unwrap();
    let observed = standing(1.2, 0.0, 10);
    let mut future = standing(1.2, 0.0, 50);
    let mut positions = future.positions().to_vec();
    positions[17 * 5 + 3].x = f64::NAN;
    positions[17 * 9 + 1].y = f64::INFINITY;
    future = Motion::new(17, positions);
    let prediction = Prediction {
        samples: vec![future],
        sigma: Some(vec![vec![Vector3::new(0.01, 0.01, f64::NAN); 50 * 17]]),
    };
    let state = RobotState {
        q: a.clone(),
        qd: vec![0.0; 7],
        time: 0.0,
    };
    let mut guard = MotorGuard::new(&a);
    let check = |plan: &safehri::plan::Plan, guard: &mut MotorGuard| {
        assert!(plan.is_finite());
        for i in 0..60 {
            let c = guard.command(plan, i as f64 * 0.04);
            assert!(c.q.iter().chain(&c.qd).all(|v| v.is_finite()));
        }
    };
    for condition in [Condition::BnnOms, Condition::BnnMean, Condition::Seq2seq] {
        let fallback = planner.config().fallback;
        let input = condition_input(
            condition,
            &observed,
            Some(&prediction),
            None,
            true,
            fallback,
        );
        let out = planner.plan(&state, &b, &input);
        assert!(
            out.fallback_reason.is_some(),
            "{condition}: a NaN prediction must trigger the fallback"
        );
        check(&out.plan, &mut guard);
    }
    // A NaN robot state, a NaN goal, an infinite observation.
    let bad_state = RobotState {
        q: vec![f64::NAN; 7],
        qd: vec![0.0; 7],
        time: 0.1,
    };
    let fallback = planner.config().fallback;
    let input = condition_input(
        Condition::ZeroVelocity,
        &observed,
        None,
        None,
        true,
        fallback,
    );
    let out = planner.plan(&bad_state, &b, &input);
    assert_eq!(out.plan.source, PlanSource::ProtectiveStop);
    check(&out.plan, &mut guard);
    let out = planner.plan(&state, &[f64::NAN; 7], &input);
    assert_eq!(out.plan.source, PlanSource::ProtectiveStop);
    check(&out.plan, &mut guard);
    let mut obs = observed.positions().to_vec();
    obs[17 * 9].z = f64::NEG_INFINITY;
    let inf_obs = Motion::new(17, obs);
    let input = condition_input(
        Condition::ZeroVelocity,
        &inf_obs,
        None,
        None,
        true,
        fallback,
    );
    let out = planner.plan(&state, &b, &input);
    assert!(out.fallback_reason.is_some());
    check(&out.plan, &mut guard);
    // The guard itself.
    let before = guard.rejected();
    let c = guard.filter(&[f64::NAN; 7], &[0.0; 7]);
    assert!(c.q.iter().all(|v| v.is_finite()) && c.qd.iter().all(|v| *v == 0.0));
    assert_eq!(guard.rejected(), before + 1);
}

#[test]
fn without_the_qp_the_planner_returns_chomps_plan() {
    let robot = panda();
    let (a, b) = start_goal();
    let state = RobotState {
        q: a.clone(),
        qd: vec![0.0; 7],
        time: 0.0,
    };
    let human = standing(1.2, 0.0, 10);
    let config = PlannerConfig {
        refine_with_qp: false,
        ..Default::default()
    };
    let fallback = config.fallback;
    let input = condition_input(Condition::ZeroVelocity, &human, None, None, true, fallback);
    let mut alone = Planner::new(robot.clone(), config).unwrap();
    let out = alone.plan(&state, &b, &input);
    assert_eq!(
        out.plan.source,
        PlanSource::Optimised,
        "{:?}",
        out.fallback_reason
    );
    assert!(out.qp.is_none() && out.qp_ms == 0.0 && out.chomp.is_some());
    let mut refined = Planner::new(robot, PlannerConfig::default()).unwrap();
    let with_qp = refined.plan(&state, &b, &input);
    assert!(with_qp.qp.is_some());
}

/// The Panda-like arm on the demo's table (base on the top, 0.752 m) and
/// the table as the planner's static obstacles.
fn panda_on_table() -> (ProxyArm, StaticObstacles) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let model = load_urdf(
        &root.join("robots/panda_like.urdf"),
        &LoadOptions::default(),
    )
    .unwrap();
    let table = load_urdf(
        &root.join("robots/table.urdf"),
        &LoadOptions {
            require_movable_joint: false,
            ..Default::default()
        },
    )
    .unwrap();
    let robot = ProxyArm::new(&model, Isometry3::translation(0.0, 0.0, 0.752)).unwrap();
    let env = StaticObstacles::from_models(&[(table, Isometry3::translation(0.45, 0.0, 0.0))]);
    (robot, env)
}

/// Smallest signed distance of the moving proxies at `q` to the table.
fn table_distance(robot: &ProxyArm, env: &StaticObstacles, q: &[f64]) -> f64 {
    let states = robot.proxy_states(q);
    let mut best = f64::INFINITY;
    env.near_pairs(&states, &robot.moving, f64::INFINITY, |p| {
        best = best.min(p.distance.distance)
    });
    best
}

/// A goal whose hand is inside the table top: the planner, closed loop,
/// never plans a waypoint closer to the table than `d_environment` (less
/// the QP's tolerance), while the same planner blind to the table drives
/// into it.
#[test]
fn the_table_is_an_obstacle_to_chomp_and_the_qp() {
    let (robot, env) = panda_on_table();
    let start = vec![-0.9, 0.3, 0.0, -1.8, 0.0, 2.0, 0.8];
    let goal = vec![0.6, 1.7, 0.0, -0.4, 0.0, 2.0, 0.8];
    assert!(
        table_distance(&robot, &env, &start) > 0.1,
        "premise: the start is clear of the table"
    );
    assert!(
        table_distance(&robot, &env, &goal) < -0.02,
        "premise: the goal is inside the table ({})",
        table_distance(&robot, &env, &goal)
    );
    let qp = QpConfig::default();
    let run = |with_table: bool| -> (f64, usize) {
        let mut planner = Planner::new(robot.clone(), PlannerConfig::default()).unwrap();
        if with_table {
            planner = planner.with_environment(env.clone());
        }
        let mut state = RobotState {
            q: start.clone(),
            qd: vec![0.0; 7],
            time: 0.0,
        };
        let mut closest = f64::INFINITY;
        let mut fallbacks = 0;
        for _ in 0..40 {
            let out = planner.plan(&state, &goal, &PlanInput::blind());
            fallbacks += usize::from(out.fallback_reason.is_some());
            let certified = out.qp.as_ref().map_or(0, |r| r.certified);
            for q in out.plan.q.iter().take(certified + 1) {
                closest = closest.min(table_distance(&robot, &env, q));
            }
            let t = state.time + 0.12;
            let (q, qd) = out.plan.sample(t);
            state = RobotState { q, qd, time: t };
        }
        (closest, fallbacks)
    };
    let (blind, _) = run(false);
    assert!(
        blind < 0.0,
        "premise: blind to the table, the plan enters it ({blind})"
    );
    let (clear, fallbacks) = run(true);
    assert!(
        clear >= qp.d_environment - qp.tolerance,
        "planned {clear} m from the table (needs {})",
        qp.d_environment - qp.tolerance
    );
    assert_eq!(
        fallbacks, 0,
        "the table alone never makes the QP infeasible"
    );
}

#[test]
fn a_shared_memo_answers_only_the_planner_that_asked_before() {
    use safehri::plan::memo::PlanMemo;
    use std::sync::Arc;
    let robot = panda();
    let (a, b) = start_goal();
    let state = RobotState {
        q: a,
        qd: vec![0.0; 7],
        time: 0.0,
    };
    let table = StaticObstacles {
        shapes: vec![StaticObstacle {
            name: "table/top".into(),
            pose: Isometry3::translation(0.0, 0.0, -0.02),
            shape: StaticShape::Cuboid {
                half: Vector3::new(0.6, 0.4, 0.02),
            },
        }],
    };
    let memo = Arc::new(PlanMemo::default());
    let fresh = || Planner::new(robot.clone(), PlannerConfig::default()).unwrap();
    // The cell given after the memo: the planner is known by it all the same.
    let mut first = fresh()
        .with_memo(memo.clone())
        .with_environment(table.clone());
    let asked = first.plan(&state, &b, &PlanInput::blind());
    assert_eq!(memo.counts(), (0, 1));
    let mut same = fresh().with_environment(table).with_memo(memo.clone());
    let answered = same.plan(&state, &b, &PlanInput::blind());
    assert_eq!(memo.counts(), (1, 1));
    assert_eq!(answered.plan, asked.plan);
    // Without the table it is another planner, and plans for itself.
    let mut other = fresh().with_memo(memo.clone());
    other.plan(&state, &b, &PlanInput::blind());
    assert_eq!(memo.counts(), (1, 2));
    // Its next question starts from its own warm start: a miss again.
    let later = RobotState {
        time: 0.2,
        ..state.clone()
    };
    other.plan(&later, &b, &PlanInput::blind());
    assert_eq!(memo.counts(), (1, 3));
}
