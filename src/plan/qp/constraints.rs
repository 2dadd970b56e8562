//! The constraint rows of one SQP step: the context they are written from
//! ([`QpContext`]), the rows being assembled ([`QpBuilder`]) and each
//! constraint as a named object ([`Constraint`]).

use super::QpConfig;
use crate::plan::JointLimits;
use crate::plan::costs::{NearPair, TrajectoryShape, add_distance_gradient, near_pairs};
use crate::plan::environment::StaticObstacles;
use crate::plan::obstacles::PredictedObstacles;
use crate::plan::waypoints::WaypointStates;

/// The data a constraint writes rows from.
pub struct QpContext<'a> {
    /// Trajectory shape.
    pub shape: &'a TrajectoryShape<'a>,
    /// The linearisation point (`K · n`).
    pub x_lin: &'a [f64],
    /// Proxies at `q_0` and every waypoint of `x_lin`.
    pub states: &'a WaypointStates<'a>,
    /// Limits.
    pub limits: &'a JointLimits,
    /// The people's obstacles.
    pub obstacles: &'a PredictedObstacles,
    /// The cell's static shapes.
    pub environment: &'a StaticObstacles,
    /// Moving proxies.
    pub moving: &'a [bool],
    /// Parameters.
    pub config: &'a QpConfig,
    /// Waypoints `1..=certified` get clearance rows.
    pub certified: usize,
    /// Waypoints `1..=horizon` are variables; later ones stay at `x_lin`.
    pub horizon: usize,
}

impl QpContext<'_> {
    /// A row over waypoints (`-1..=K`) of joint `j`, as variable terms and a
    /// constant: waypoints `0..=horizon` are variables, `-1` is
    /// `q_0 - v_0 dt`, later ones are fixed at `x_lin`.
    fn row(&self, j: usize, terms: &[(i64, f64)]) -> (Vec<(usize, f64)>, f64) {
        let s = self.shape;
        let n = s.dof;
        let mut vars = Vec::with_capacity(terms.len());
        let mut constant = 0.0;
        for &(k, a) in terms {
            if k < 0 {
                constant += a * (s.q0[j] - s.v0[j] * s.dt);
            } else if (k as usize) <= self.horizon {
                vars.push((var(n, k as usize, j), a));
            } else {
                constant += a * self.x_lin[(k as usize - 1) * n + j];
            }
        }
        (vars, constant)
    }

    /// Adds `|row| ≤ limit` for a waypoint row of joint `j`.
    fn abs_at_most(&self, b: &mut QpBuilder, j: usize, terms: &[(i64, f64)], limit: f64) {
        let (vars, c) = self.row(j, terms);
        if vars.is_empty() {
            return;
        }
        let neg = vars.iter().map(|&(i, a)| (i, -a)).collect();
        b.at_most(vars, limit - c);
        b.at_most(neg, limit + c);
    }
}

/// Rows of a QP being assembled: equalities `a x = b`, inequalities
/// `a x ≤ b`, and a per-variable box.
pub struct QpBuilder {
    pub(super) vars: usize,
    pub(super) eq: Vec<(Vec<(usize, f64)>, f64)>,
    pub(super) ineq: Vec<(Vec<(usize, f64)>, f64)>,
    pub(super) lower: Vec<f64>,
    pub(super) upper: Vec<f64>,
    pub(super) clearance_rows: usize,
}

impl QpBuilder {
    /// No rows over `vars` unbounded variables.
    fn new(vars: usize) -> Self {
        QpBuilder {
            vars,
            eq: Vec::new(),
            ineq: Vec::new(),
            lower: vec![f64::NEG_INFINITY; vars],
            upper: vec![f64::INFINITY; vars],
            clearance_rows: 0,
        }
    }

    /// Adds `Σ a_i x_i = b`.
    pub fn equal(&mut self, row: Vec<(usize, f64)>, b: f64) {
        self.eq.push((row, b));
    }

    /// Adds `Σ a_i x_i ≤ b`.
    pub fn at_most(&mut self, row: Vec<(usize, f64)>, b: f64) {
        self.ineq.push((row, b));
    }

    /// Tightens variable `i`'s box to `[lo, hi]`.
    pub fn bound(&mut self, i: usize, lo: f64, hi: f64) {
        self.lower[i] = self.lower[i].max(lo);
        self.upper[i] = self.upper[i].min(hi);
    }

    /// Whether some variable's box is empty (a lower bound above its upper
    /// bound).
    pub(super) fn box_is_empty(&self) -> bool {
        self.lower.iter().zip(&self.upper).any(|(l, u)| l > u)
    }

    /// A new non-negative slack variable, penalised linearly; its index.
    pub fn slack(&mut self) -> usize {
        self.vars += 1;
        self.lower.push(0.0);
        self.upper.push(f64::INFINITY);
        self.vars - 1
    }
}

/// Index of joint `j` at waypoint `k` (`0..=K`) in the QP's variables.
pub(super) fn var(n: usize, k: usize, j: usize) -> usize {
    k * n + j
}

/// A constraint: writes its rows.
pub trait Constraint {
    /// Name used in reports.
    fn name(&self) -> &'static str;
    /// Adds the rows for the linearisation in `ctx`.
    fn add_rows(&self, ctx: &QpContext, b: &mut QpBuilder);
}

/// `q_0` equals the current state.
pub struct InitialState;
impl Constraint for InitialState {
    fn name(&self) -> &'static str {
        "initial-state"
    }
    fn add_rows(&self, ctx: &QpContext, b: &mut QpBuilder) {
        let n = ctx.shape.dof;
        for j in 0..n {
            b.equal(vec![(var(n, 0, j), 1.0)], ctx.shape.q0[j]);
        }
    }
}

/// Joint position limits at every waypoint.
pub struct PositionLimits;
impl Constraint for PositionLimits {
    fn name(&self) -> &'static str {
        "position-limits"
    }
    fn add_rows(&self, ctx: &QpContext, b: &mut QpBuilder) {
        let n = ctx.shape.dof;
        for k in 1..=ctx.horizon {
            for j in 0..n {
                b.bound(var(n, k, j), ctx.limits.lower[j], ctx.limits.upper[j]);
            }
        }
    }
}

/// The trust region `|x - x⁰|∞ ≤ Δ`.
pub struct TrustRegion;
impl Constraint for TrustRegion {
    fn name(&self) -> &'static str {
        "trust-region"
    }
    fn add_rows(&self, ctx: &QpContext, b: &mut QpBuilder) {
        let n = ctx.shape.dof;
        let d = ctx.config.trust_region;
        for k in 1..=ctx.horizon {
            for j in 0..n {
                let x = ctx.x_lin[(k - 1) * n + j];
                b.bound(var(n, k, j), x - d, x + d);
            }
        }
    }
}

/// `|q_k - q_{k-1}| ≤ v_max dt`.
pub struct VelocityLimits;
impl Constraint for VelocityLimits {
    fn name(&self) -> &'static str {
        "velocity-limits"
    }
    fn add_rows(&self, ctx: &QpContext, b: &mut QpBuilder) {
        let s = ctx.shape;
        // Rows up to the first fixed waypoint keep the junction continuous.
        for k in 1..=(ctx.horizon + 1).min(s.waypoints) as i64 {
            for j in 0..s.dof {
                let lim = ctx.limits.velocity[j] * s.dt;
                ctx.abs_at_most(b, j, &[(k, 1.0), (k - 1, -1.0)], lim);
            }
        }
    }
}

/// `|q_{k+1} - 2 q_k + q_{k-1}| ≤ a_max dt²`, with `q_{-1} = q_0 - v_0 dt`.
/// Rows up to the one centred on the first fixed waypoint (`horizon + 1`,
/// whose only variable is `q_horizon`) keep the junction with the fixed
/// tail within the limit, as [`super::limit_violation`] checks it.
pub struct AccelerationLimits;
impl Constraint for AccelerationLimits {
    fn name(&self) -> &'static str {
        "acceleration-limits"
    }
    fn add_rows(&self, ctx: &QpContext, b: &mut QpBuilder) {
        let s = ctx.shape;
        for k in 0..=(ctx.horizon as i64 + 1).min(s.waypoints as i64 - 1) {
            for j in 0..s.dof {
                let lim = ctx.limits.acceleration[j] * s.dt * s.dt;
                ctx.abs_at_most(b, j, &[(k + 1, 1.0), (k, -2.0), (k - 1, 1.0)], lim);
            }
        }
    }
}

/// Rows kept per proxy and waypoint: its closest obstacles. A proxy's
/// clearance is its smallest distance; the second row keeps a step from
/// trading one near obstacle for the next. Without the cap a grown
/// fallback volume gave thousands of rows (every proxy near every capsule
/// at every waypoint) and QP solves of 100-250 ms.
const ROWS_PER_PROXY: usize = 2;

/// Adds the soft rows `d + g·(q_k - q⁰_k) + slack_k ≥ required` of a
/// waypoint's pairs (`(pair, required)`), `g` the gradient of a pair's
/// distance: the [`ROWS_PER_PROXY`] closest pairs of each proxy, all
/// sharing one slack (an exact l1 penalty on the waypoint's worst
/// shortfall).
fn waypoint_rows(ctx: &QpContext, b: &mut QpBuilder, k: usize, mut pairs: Vec<(NearPair, f64)>) {
    if pairs.is_empty() {
        return;
    }
    let n = ctx.shape.dof;
    pairs.sort_by(|x, y| {
        (x.0.proxy, x.0.distance.distance - x.1)
            .partial_cmp(&(y.0.proxy, y.0.distance.distance - y.1))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut g = vec![0.0; n];
    let mut kept = 0;
    for (i, (p, required)) in pairs.iter().enumerate() {
        kept = if i > 0 && pairs[i - 1].0.proxy == p.proxy {
            kept + 1
        } else {
            1
        };
        if kept > ROWS_PER_PROXY {
            continue;
        }
        g.iter_mut().for_each(|v| *v = 0.0);
        add_distance_gradient(ctx.states.jacobians(k, p.proxy), p, 1.0, &mut g);
        // d + g·(q - q⁰) ≥ required  ⇔  -g·q ≤ d - required - g·q⁰.
        let x0 = &ctx.x_lin[(k - 1) * n..k * n];
        let gx0: f64 = g.iter().zip(x0).map(|(a, b)| a * b).sum();
        let slack = b.slack();
        let row = (0..n)
            .filter(|&j| g[j] != 0.0)
            .map(|j| (var(n, k, j), -g[j]))
            .chain(std::iter::once((slack, -1.0)))
            .collect();
        b.at_most(row, p.distance.distance - required - gx0);
        b.clearance_rows += 1;
    }
}

/// Linearised clearance of the critical (proxy, capsule, waypoint) triples.
pub struct Clearance;
impl Constraint for Clearance {
    fn name(&self) -> &'static str {
        "clearance"
    }
    fn add_rows(&self, ctx: &QpContext, b: &mut QpBuilder) {
        let cfg = ctx.config;
        for k in 1..=ctx.certified.min(ctx.horizon) {
            let Some(caps) = ctx
                .obstacles
                .frames
                .get(k.min(ctx.obstacles.frames.len().saturating_sub(1)))
            else {
                continue;
            };
            let mut pairs = Vec::new();
            near_pairs(
                &ctx.states[k],
                ctx.moving,
                caps,
                cfg.d_safe + cfg.activation,
                |p| {
                    pairs.push((p, cfg.d_safe));
                },
            );
            waypoint_rows(ctx, b, k, pairs);
        }
    }
}

/// Linearised clearance from the cell's static shapes at every certified
/// waypoint ([`StaticObstacles::required`]: `d_environment`, or not closer
/// than now for a pair already closer).
pub struct EnvironmentClearance;
impl Constraint for EnvironmentClearance {
    fn name(&self) -> &'static str {
        "environment-clearance"
    }
    fn add_rows(&self, ctx: &QpContext, b: &mut QpBuilder) {
        let cfg = ctx.config;
        let env = ctx.environment;
        if env.is_empty() {
            return;
        }
        let now = &ctx.states[0];
        for k in 1..=ctx.certified.min(ctx.horizon) {
            let mut pairs = Vec::new();
            env.near_pairs(
                &ctx.states[k],
                ctx.moving,
                cfg.d_environment + cfg.activation,
                |p| {
                    let required = env.required(now, p.proxy, p.capsule, cfg.d_environment);
                    pairs.push((p, required));
                },
            );
            waypoint_rows(ctx, b, k, pairs);
        }
    }
}

/// The default composition: every constraint above.
pub fn default_constraints() -> Vec<Box<dyn Constraint>> {
    vec![
        Box::new(InitialState),
        Box::new(PositionLimits),
        Box::new(TrustRegion),
        Box::new(VelocityLimits),
        Box::new(AccelerationLimits),
        Box::new(Clearance),
        Box::new(EnvironmentClearance),
    ]
}

/// The rows of every constraint for the linearisation in `ctx` (the
/// clearance rows only when there are obstacles), over `vars` variables.
pub(super) fn build_rows(
    ctx: &QpContext,
    constraints: &[Box<dyn Constraint>],
    vars: usize,
    has_obstacles: bool,
) -> QpBuilder {
    let mut b = QpBuilder::new(vars);
    for c in constraints {
        if c.name() == "clearance" && !has_obstacles {
            continue;
        }
        c.add_rows(ctx, &mut b);
    }
    b
}
