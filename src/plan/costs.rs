//! Cost terms, each a named object a planner composes into a [`CostSet`]:
//! [`Smoothness`] (finite differences, the matrix A of CHOMP), [`GoalCost`]
//! (the task term), [`ObstacleCost`] (a smooth hinge on the signed
//! distance between robot proxies and time-indexed human capsules, weighted
//! by proxy speed) and [`EnvironmentCost`] (the same hinge on the cell's
//! static shapes).
//!
//! # Trajectory layout
//! The variables are the `K` waypoints after the current state `q_0`,
//! waypoint-major: `x[(k - 1) · n + j]` is joint `j` at waypoint `k`
//! (`k = 1..=K`, time `k · dt`). `q_0` and the current velocity `v_0` are
//! constants; `q_{-1} = q_0 - v_0 dt` anchors the first acceleration.

use nalgebra::{Point3, Vector3};

use super::environment::StaticObstacles;
use super::obstacles::PredictedObstacles;
use super::waypoints::{ProxyJacobians, WaypointStates};
use crate::motion::body::Capsule;
use crate::robot::ProxyState;
use crate::robot::{CapsuleDistance, capsule_distance};

/// The fixed data of a trajectory optimisation.
#[derive(Clone, Debug)]
pub struct TrajectoryShape<'a> {
    /// Joint coordinates.
    pub dof: usize,
    /// Waypoints after the current state.
    pub waypoints: usize,
    /// Waypoint spacing, s.
    pub dt: f64,
    /// The current positions `q_0`.
    pub q0: &'a [f64],
    /// The current velocities `v_0`.
    pub v0: &'a [f64],
}

/// One evaluation point: the shape, the variables and (when a term needs
/// them) the proxies at every waypoint, index 0 being `q_0`.
#[derive(Clone, Debug)]
pub struct Evaluation<'a> {
    /// The fixed data.
    pub shape: &'a TrajectoryShape<'a>,
    /// The variables (see the module docs for the layout).
    pub x: &'a [f64],
    /// Proxies at waypoints `0..=K` (empty when no term needs kinematics).
    pub states: &'a WaypointStates<'a>,
}

/// A symmetric banded matrix `K × K` (lower bandwidth `p`), the Hessian
/// shared by every joint of a quadratic term.
#[derive(Clone, Debug, PartialEq)]
pub struct BandMatrix {
    n: usize,
    p: usize,
    /// `data[i * (p + 1) + d]` = `M[i][i - d]`.
    data: Vec<f64>,
}

impl BandMatrix {
    /// A zero `n × n` matrix with lower bandwidth `p`.
    pub fn zeros(n: usize, p: usize) -> Self {
        BandMatrix {
            n,
            p,
            data: vec![0.0; n * (p + 1)],
        }
    }

    /// Size.
    pub fn size(&self) -> usize {
        self.n
    }

    /// Lower bandwidth.
    pub fn bandwidth(&self) -> usize {
        self.p
    }

    /// `M[i][j]` (0 outside the band).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        let d = i - j;
        if d > self.p {
            0.0
        } else {
            self.data[i * (self.p + 1) + d]
        }
    }

    /// Adds `v` to `M[i][j]` (and `M[j][i]`); `|i - j|` must be within the band.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        let d = i - j;
        debug_assert!(d <= self.p);
        if d <= self.p {
            self.data[i * (self.p + 1) + d] += v;
        }
    }

    /// The banded Cholesky factor `L` (`M = L Lᵀ`), or `None` if `M` is not
    /// positive definite.
    pub fn cholesky(&self) -> Option<BandCholesky> {
        let (n, p) = (self.n, self.p);
        let w = p + 1;
        let mut l = vec![0.0; n * w];
        for i in 0..n {
            for d in (0..=p.min(i)).rev() {
                let j = i - d;
                let mut s = self.data[i * w + d];
                // Σ_k L[i][k] L[j][k] over k in the shared band, k < j.
                let kmin = i.saturating_sub(p);
                for k in kmin..j {
                    s -= l[i * w + (i - k)] * l[j * w + (j - k)];
                }
                if d == 0 {
                    // Not positive definite (or NaN): no factor.
                    if s.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !s.is_finite() {
                        return None;
                    }
                    l[i * w] = s.sqrt();
                } else {
                    l[i * w + d] = s / l[j * w];
                }
            }
        }
        Some(BandCholesky { n, p, l })
    }
}

/// A banded Cholesky factor, for the covariant update's `M⁻¹ g`.
#[derive(Clone, Debug)]
pub struct BandCholesky {
    n: usize,
    p: usize,
    l: Vec<f64>,
}

impl BandCholesky {
    /// Solves `M y = b` in place for the strided vector
    /// `b[offset + i · stride]`, `i = 0..n`.
    pub fn solve_strided(&self, b: &mut [f64], offset: usize, stride: usize) {
        let (n, p) = (self.n, self.p);
        let w = p + 1;
        let at = |i: usize| offset + i * stride;
        for i in 0..n {
            let mut s = b[at(i)];
            for k in i.saturating_sub(p)..i {
                s -= self.l[i * w + (i - k)] * b[at(k)];
            }
            b[at(i)] = s / self.l[i * w];
        }
        for i in (0..n).rev() {
            let mut s = b[at(i)];
            for k in (i + 1)..(i + 1 + p).min(n) {
                s -= self.l[k * w + (k - i)] * b[at(k)];
            }
            b[at(i)] = s / self.l[i * w];
        }
    }
}

/// A cost term.
pub trait Cost: Send + Sync {
    /// Name used in reports.
    fn name(&self) -> &'static str;
    /// Whether [`Evaluation::states`] must be filled.
    fn needs_kinematics(&self) -> bool {
        false
    }
    /// The value at `e`, adding its gradient (times `scale`) into `grad`.
    fn evaluate(&self, e: &Evaluation, scale: f64, grad: &mut [f64]) -> f64;
    /// Whether the term is quadratic in the variables with the same
    /// Hessian for every joint (then [`Cost::add_metric`] adds it).
    fn is_quadratic(&self) -> bool {
        false
    }
    /// For a quadratic term: adds `scale` times its Hessian into `m`.
    fn add_metric(&self, _shape: &TrajectoryShape, _scale: f64, _m: &mut BandMatrix) {}
}

/// Weighted cost terms, the composition a policy hands to the planner.
#[derive(Default)]
pub struct CostSet {
    /// `(weight, term)` pairs.
    pub terms: Vec<(f64, Box<dyn Cost>)>,
}

impl std::fmt::Debug for CostSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.terms.iter().map(|(w, t)| (t.name(), w)))
            .finish()
    }
}

impl CostSet {
    /// An empty set.
    pub fn new() -> Self {
        CostSet::default()
    }

    /// Adds a term with a weight.
    pub fn with(mut self, weight: f64, term: impl Cost + 'static) -> Self {
        self.terms.push((weight, Box::new(term)));
        self
    }

    /// Whether some term needs the proxies.
    pub fn needs_kinematics(&self) -> bool {
        self.terms.iter().any(|(_, t)| t.needs_kinematics())
    }

    /// Total value, writing the gradient into `grad` (overwritten).
    pub fn evaluate(&self, e: &Evaluation, grad: &mut [f64]) -> f64 {
        grad.iter_mut().for_each(|g| *g = 0.0);
        self.terms
            .iter()
            .map(|(w, t)| w * t.evaluate(e, *w, grad))
            .sum()
    }

    /// Value and gradient of the quadratic terms only (those with a metric).
    pub fn evaluate_quadratic(&self, e: &Evaluation, grad: &mut [f64]) -> f64 {
        grad.iter_mut().for_each(|g| *g = 0.0);
        self.terms
            .iter()
            .filter(|(_, t)| t.is_quadratic())
            .map(|(w, t)| w * t.evaluate(e, *w, grad))
            .sum()
    }

    /// Each term's weighted value, for reports.
    pub fn breakdown(&self, e: &Evaluation) -> Vec<(&'static str, f64)> {
        let mut scratch = vec![0.0; e.x.len()];
        self.terms
            .iter()
            .map(|(w, t)| (t.name(), w * t.evaluate(e, *w, &mut scratch)))
            .collect()
    }

    /// The metric: the sum of the quadratic terms' Hessians (banded, the
    /// same for every joint), plus `ridge` on the diagonal.
    pub fn metric(&self, shape: &TrajectoryShape, ridge: f64) -> BandMatrix {
        let mut m = BandMatrix::zeros(shape.waypoints, 2);
        for (w, t) in &self.terms {
            t.add_metric(shape, *w, &mut m);
        }
        for i in 0..shape.waypoints {
            m.add(i, i, ridge);
        }
        m
    }
}

/// Smoothness (CHOMP's prior): `½ w_v Σ_k ‖(q_k - q_{k-1})/dt‖² dt +
/// ½ w_a Σ_k ‖(q_{k+1} - 2 q_k + q_{k-1})/dt²‖² dt`, velocities over
/// `k = 1..=K` and accelerations over `k = 0..K-1` (with `q_{-1}` from the
/// current velocity). Its Hessian is the finite-difference matrix
/// `A = Kᵀ K`, pentadiagonal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Smoothness {
    /// Velocity weight `w_v`.
    pub velocity: f64,
    /// Acceleration weight `w_a`.
    pub acceleration: f64,
}

impl Default for Smoothness {
    fn default() -> Self {
        Smoothness {
            velocity: 1.0,
            acceleration: 0.01,
        }
    }
}

impl Smoothness {
    /// Visits every finite-difference row: `(c, [(waypoint, coefficient)])`
    /// with waypoints -1..=K as `i64`.
    fn rows(&self, shape: &TrajectoryShape, mut f: impl FnMut(f64, &[(i64, f64)])) {
        let dt = shape.dt;
        let kk = shape.waypoints as i64;
        let cv = self.velocity / dt;
        for k in 1..=kk {
            f(cv, &[(k - 1, -1.0), (k, 1.0)]);
        }
        let ca = self.acceleration / dt.powi(3);
        for k in 0..kk {
            f(ca, &[(k - 1, 1.0), (k, -2.0), (k + 1, 1.0)]);
        }
    }
}

fn waypoint_value(e: &Evaluation, k: i64, j: usize) -> f64 {
    let s = e.shape;
    match k {
        -1 => s.q0[j] - s.v0[j] * s.dt,
        0 => s.q0[j],
        k => e.x[(k as usize - 1) * s.dof + j],
    }
}

impl Cost for Smoothness {
    fn name(&self) -> &'static str {
        "smoothness"
    }

    fn evaluate(&self, e: &Evaluation, scale: f64, grad: &mut [f64]) -> f64 {
        let n = e.shape.dof;
        let mut value = 0.0;
        self.rows(e.shape, |c, row| {
            for j in 0..n {
                let r: f64 = row.iter().map(|&(k, a)| a * waypoint_value(e, k, j)).sum();
                value += 0.5 * c * r * r;
                for &(k, a) in row {
                    if k >= 1 {
                        grad[(k as usize - 1) * n + j] += scale * c * r * a;
                    }
                }
            }
        });
        value
    }

    fn is_quadratic(&self) -> bool {
        true
    }

    fn add_metric(&self, shape: &TrajectoryShape, scale: f64, m: &mut BandMatrix) {
        self.rows(shape, |c, row| {
            for &(k1, a1) in row {
                for &(k2, a2) in row {
                    if k1 >= 1 && k2 >= 1 && k1 >= k2 {
                        let v = scale * c * a1 * a2;
                        let (i, j) = (k1 as usize - 1, k2 as usize - 1);
                        // Symmetric storage: an off-diagonal pair once.
                        m.add(i, j, v);
                    }
                }
            }
        });
    }
}

/// The task term: `½ Σ_k (k/K) dt ‖q_k - g‖² + ½ t ‖q_K - g‖²`, pulling the
/// trajectory toward the goal `g`, harder later in the horizon.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalCost {
    /// The goal configuration.
    pub goal: Vec<f64>,
    /// Weight `t` of the final waypoint's extra term.
    pub terminal: f64,
}

impl GoalCost {
    fn weight(&self, shape: &TrajectoryShape, k: usize) -> f64 {
        let kk = shape.waypoints;
        let mut w = k as f64 / kk as f64 * shape.dt;
        if k == kk {
            w += self.terminal;
        }
        w
    }
}

impl Cost for GoalCost {
    fn name(&self) -> &'static str {
        "goal"
    }

    fn evaluate(&self, e: &Evaluation, scale: f64, grad: &mut [f64]) -> f64 {
        let n = e.shape.dof;
        let mut value = 0.0;
        for k in 1..=e.shape.waypoints {
            let w = self.weight(e.shape, k);
            for j in 0..n {
                let r = e.x[(k - 1) * n + j] - self.goal[j];
                value += 0.5 * w * r * r;
                grad[(k - 1) * n + j] += scale * w * r;
            }
        }
        value
    }

    fn is_quadratic(&self) -> bool {
        true
    }

    fn add_metric(&self, shape: &TrajectoryShape, scale: f64, m: &mut BandMatrix) {
        for k in 1..=shape.waypoints {
            m.add(k - 1, k - 1, scale * self.weight(shape, k));
        }
    }
}

/// CHOMP's smooth hinge on a distance `d` with influence `eps`: `-d + eps/2`
/// below 0, `(eps - d)² / (2 eps)` in `[0, eps)`, 0 beyond; returns the value
/// and the derivative.
pub fn hinge(d: f64, eps: f64) -> (f64, f64) {
    if d < 0.0 {
        (-d + 0.5 * eps, -1.0)
    } else if d < eps {
        let r = eps - d;
        (r * r / (2.0 * eps), -r / eps)
    } else {
        (0.0, 0.0)
    }
}

/// A (proxy, capsule) pair near enough to matter at one waypoint.
#[derive(Clone, Copy, Debug)]
pub struct NearPair {
    /// Proxy index.
    pub proxy: usize,
    /// Capsule index in the frame.
    pub capsule: usize,
    /// Distance and closest points.
    pub distance: CapsuleDistance,
}

/// Every pair of a moving proxy and a capsule with signed distance below
/// `within`, by a cheap bounding-sphere test first.
pub fn near_pairs(
    states: &[ProxyState],
    moving: &[bool],
    capsules: &[Capsule],
    within: f64,
    mut f: impl FnMut(NearPair),
) {
    // Each capsule's centre and half length, once for all proxies.
    let spheres: Vec<(Point3<f64>, f64)> = capsules
        .iter()
        .map(|c| {
            (
                Point3::from((c.a.coords + c.b.coords) * 0.5),
                0.5 * (c.b - c.a).norm(),
            )
        })
        .collect();
    for (u, s) in states.iter().enumerate() {
        if !moving[u] {
            continue;
        }
        let mu = Point3::from((s.a.coords + s.b.coords) * 0.5);
        let hu = 0.5 * (s.b - s.a).norm();
        for (h, (c, &(mc, hc))) in capsules.iter().zip(&spheres).enumerate() {
            let bound = (mu - mc).norm() - hu - hc - s.radius - c.radius;
            if bound >= within {
                continue;
            }
            let d = capsule_distance(&s.a, &s.b, s.radius, &c.a, &c.b, c.radius);
            if d.distance < within {
                f(NearPair {
                    proxy: u,
                    capsule: h,
                    distance: d,
                });
            }
        }
    }
}

/// Adds `scale · ∂d/∂q` of a pair's distance into `out` (length dof):
/// `nᵀ((1 - s) J_a + s J_b)`, with `jac` the proxy's Jacobians.
pub fn add_distance_gradient(jac: &ProxyJacobians, pair: &NearPair, scale: f64, out: &mut [f64]) {
    let n = pair.distance.normal;
    let s = pair.distance.s;
    let (ja, jb) = (&jac.ja, &jac.jb);
    for (j, o) in out.iter_mut().enumerate() {
        let ga = n.x * ja[(0, j)] + n.y * ja[(1, j)] + n.z * ja[(2, j)];
        let gb = n.x * jb[(0, j)] + n.y * jb[(1, j)] + n.z * jb[(2, j)];
        *o += scale * ((1.0 - s) * ga + s * gb);
    }
}

/// The obstacle term: `Σ_k Σ_u dt · w_uk · Σ_h c(d_uhk - margin)`, with `c`
/// the [`hinge`] of influence `epsilon`, `d_uhk` the signed distance between
/// proxy `u` at waypoint `k` and capsule `h` of frame `k`, and `w_uk =
/// sqrt(‖v_uk‖² + v_min²)` the speed of the proxy's centre (central
/// differences; a floor `v_min` keeps a robot at rest from being blind).
#[derive(Clone, Debug)]
pub struct ObstacleCost {
    /// Time-indexed capsules, frame `k` for waypoint `k`.
    pub obstacles: PredictedObstacles,
    /// Whether each proxy moves (fixed ones are skipped).
    pub moving: Vec<bool>,
    /// The hinge and its speed weighting.
    pub hinge: SpeedWeightedHinge,
}

fn centre(s: &ProxyState) -> Vector3<f64> {
    (s.a.coords + s.b.coords) * 0.5
}

impl ObstacleCost {
    fn frame(&self, k: usize) -> &[Capsule] {
        let last = self.obstacles.frames.len().saturating_sub(1);
        self.obstacles
            .frames
            .get(k.min(last))
            .map(|f| f.as_slice())
            .unwrap_or(&[])
    }
}

impl Cost for ObstacleCost {
    fn name(&self) -> &'static str {
        "obstacle"
    }

    fn needs_kinematics(&self) -> bool {
        true
    }

    fn evaluate(&self, e: &Evaluation, scale: f64, grad: &mut [f64]) -> f64 {
        self.hinge.evaluate(e, scale, grad, |k, states, within, f| {
            let caps = self.frame(k);
            if !caps.is_empty() {
                near_pairs(states, &self.moving, caps, within, f);
            }
        })
    }
}

/// The environment term: the obstacle term's speed-weighted hinge on the
/// signed distance between robot proxies and the cell's static shapes (the
/// table, `[[environment]]` objects), the same at every waypoint.
#[derive(Clone, Debug)]
pub struct EnvironmentCost {
    /// The static shapes.
    pub environment: StaticObstacles,
    /// Whether each proxy moves (fixed ones are skipped).
    pub moving: Vec<bool>,
    /// The hinge and its speed weighting.
    pub hinge: SpeedWeightedHinge,
}

impl Cost for EnvironmentCost {
    fn name(&self) -> &'static str {
        "environment"
    }

    fn needs_kinematics(&self) -> bool {
        true
    }

    fn evaluate(&self, e: &Evaluation, scale: f64, grad: &mut [f64]) -> f64 {
        self.hinge.evaluate(e, scale, grad, |_, states, within, f| {
            self.environment.near_pairs(states, &self.moving, within, f)
        })
    }
}

/// `Σ_k Σ_u dt · w_uk · Σ_pairs c(d - margin)` over the (proxy, obstacle)
/// pairs a finder gives at each waypoint, with `c` the [`hinge`] and `w_uk`
/// the proxy's speed with a floor: the shared body of the obstacle and
/// environment terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedWeightedHinge {
    /// Distance the hinge treats as contact, m.
    pub margin: f64,
    /// Hinge influence beyond the margin, m.
    pub epsilon: f64,
    /// Speed floor `v_min`, m/s.
    pub speed_floor: f64,
}

impl SpeedWeightedHinge {
    /// The value at `e`, adding `scale` times its gradient into `grad`;
    /// `pairs_at(k, states, within, f)` calls `f` for every pair of
    /// waypoint `k` closer than `within`.
    fn evaluate(
        &self,
        e: &Evaluation,
        scale: f64,
        grad: &mut [f64],
        pairs_at: impl Fn(usize, &[ProxyState], f64, &mut dyn FnMut(NearPair)),
    ) -> f64 {
        let shape = e.shape;
        let (n, kk, dt) = (shape.dof, shape.waypoints, shape.dt);
        let mut value = 0.0;
        let within = self.margin + self.epsilon;
        let mut dgrad = vec![0.0; n];
        let mut hinge_sum = vec![0.0; e.states.first().map_or(0, |s| s.len())];
        let mut pairs: Vec<(NearPair, f64)> = Vec::new();
        for k in 1..=kk {
            let states = &e.states[k];
            hinge_sum.iter_mut().for_each(|h| *h = 0.0);
            pairs.clear();
            // Pass 1: hinge sums per proxy.
            pairs_at(k, states, within, &mut |p| {
                let (c, dc) = hinge(p.distance.distance - self.margin, self.epsilon);
                hinge_sum[p.proxy] += c;
                pairs.push((p, dc));
            });
            if pairs.is_empty() {
                continue;
            }
            let (kp, km) = ((k + 1).min(kk), k - 1);
            let span = (kp - km) as f64 * dt;
            for (u, &c) in hinge_sum.iter().enumerate() {
                if c == 0.0 {
                    continue;
                }
                let v = (centre(&e.states[kp][u]) - centre(&e.states[km][u])) / span;
                let w = (v.norm_squared() + self.speed_floor * self.speed_floor).sqrt();
                value += dt * w * c;
                // Through the speed: ∂w/∂v = v / w, ∂v/∂q_kp = J_m(kp) / span.
                let f = scale * dt * c / (w * span);
                let jm = |s: &ProxyJacobians, j: usize| -> Vector3<f64> {
                    Vector3::new(
                        s.ja[(0, j)] + s.jb[(0, j)],
                        s.ja[(1, j)] + s.jb[(1, j)],
                        s.ja[(2, j)] + s.jb[(2, j)],
                    ) * 0.5
                };
                let (at_kp, at_km) = (
                    e.states.jacobians(kp, u),
                    (km >= 1).then(|| e.states.jacobians(km, u)),
                );
                for j in 0..n {
                    grad[(kp - 1) * n + j] += f * v.dot(&jm(at_kp, j));
                    if let Some(at_km) = at_km {
                        grad[(km - 1) * n + j] -= f * v.dot(&jm(at_km, j));
                    }
                }
                // Through the distances at waypoint k.
                dgrad.iter_mut().for_each(|g| *g = 0.0);
                let at_k = e.states.jacobians(k, u);
                for (p, dc) in pairs.iter().filter(|(p, _)| p.proxy == u) {
                    add_distance_gradient(at_k, p, *dc, &mut dgrad);
                }
                for j in 0..n {
                    grad[(k - 1) * n + j] += scale * dt * w * dgrad[j];
                }
            }
        }
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_cholesky_solves() {
        let mut m = BandMatrix::zeros(6, 2);
        for i in 0..6 {
            m.add(i, i, 6.0);
            if i >= 1 {
                m.add(i, i - 1, -2.0);
            }
            if i >= 2 {
                m.add(i, i - 2, 0.5);
            }
        }
        let x: Vec<f64> = (0..6).map(|i| i as f64 - 2.5).collect();
        let mut b: Vec<f64> = (0..6)
            .map(|i| (0..6).map(|j| m.get(i, j) * x[j]).sum())
            .collect();
        m.cholesky().unwrap().solve_strided(&mut b, 0, 1);
        for i in 0..6 {
            assert!((b[i] - x[i]).abs() < 1e-12, "{i}: {} vs {}", b[i], x[i]);
        }
    }

    #[test]
    fn hinge_is_continuous() {
        let eps = 0.1;
        for d in [-1e-9, 1e-9, eps - 1e-9, eps + 1e-9] {
            let (a, _) = hinge(d, eps);
            let (b, _) = hinge(d + 1e-9, eps);
            assert!((a - b).abs() < 1e-7);
        }
        assert_eq!(hinge(0.2, eps), (0.0, 0.0));
    }
}
