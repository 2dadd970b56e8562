//! The cell's static obstacles (the table, any `[[environment]]` object) as
//! the planner sees them: exact signed-distance shapes, not covers.
//!
//! A cover (the sphere or capsule the arm's proxies use) would not do here:
//! the capsule around a 1.2 m × 0.8 m table top contains the arm mounted on
//! it. Each collider of an object becomes a [`StaticShape`] placed in the
//! world: boxes, cylinders, spheres and capsules exactly, any other shape
//! (a mesh) by its local bounding box, which contains it.
//!
//! # Distance to a proxy
//! A shape's signed distance function is convex (the shape is), so along a
//! proxy's segment `p(t) = a + t (b - a)` it is a convex function of `t`.
//! Its minimum is found in closed form for spheres, capsules and a segment
//! outside a box (piecewise quadratic), by golden-section search otherwise
//! (cylinders, a segment entering a box); the proxy's signed distance is
//! that minimum less its radius. The normal
//! is the function's gradient at the closest point, which gives the same
//! `nᵀ((1 - s) J_a + s J_b)` gradient as a human capsule's.
//!
//! # Clearance asked of the robot
//! A pair already closer than the required clearance at the current state
//! (a link mounted near the table top, an arm pushed there) is only asked
//! not to get closer ([`StaticObstacles::required`]), so a plan always
//! exists.

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::geometry::TypedShape;

use super::costs::NearPair;
use crate::robot::proxies::segment_parameter;
use crate::robot::{CapsuleDistance, closest_segment_params};
use crate::robot::{Kinematics, ProxyState, RobotModel};

/// A static shape in its own frame (cylinders along their local y axis, as
/// parry builds them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StaticShape {
    /// A box of these half extents, centred.
    Cuboid {
        /// Half extents, m.
        half: Vector3<f64>,
    },
    /// A cylinder along local y, centred.
    Cylinder {
        /// Half height, m.
        half_height: f64,
        /// Radius, m.
        radius: f64,
    },
    /// A sphere at the origin.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// All points within `radius` of the segment `a`-`b`.
    Capsule {
        /// Segment start.
        a: Point3<f64>,
        /// Segment end.
        b: Point3<f64>,
        /// Radius, m.
        radius: f64,
    },
}

/// Signed distance of a 2-D or 3-D "box" given the per-axis excesses
/// `q = |p| - half` and the signs of `p`: the value and its gradient.
fn box_sdf<const N: usize>(q: [f64; N], sign: [f64; N]) -> (f64, [f64; N]) {
    let outside: f64 = q.iter().map(|v| v.max(0.0).powi(2)).sum::<f64>().sqrt();
    let mut g = [0.0; N];
    if outside > 0.0 {
        for i in 0..N {
            g[i] = q[i].max(0.0) / outside * sign[i];
        }
        (outside, g)
    } else {
        let (i, m) = q
            .iter()
            .copied()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |b, (i, v)| if v > b.1 { (i, v) } else { b },
            );
        g[i] = sign[i];
        (m, g)
    }
}

fn signum(v: f64) -> f64 {
    if v < 0.0 { -1.0 } else { 1.0 }
}

impl StaticShape {
    /// Signed distance of `p` (shape frame) to the surface, negative inside,
    /// with its gradient (unit where defined).
    pub fn signed_distance(&self, p: &Point3<f64>) -> (f64, Vector3<f64>) {
        match *self {
            StaticShape::Cuboid { half } => {
                let q = [p.x.abs() - half.x, p.y.abs() - half.y, p.z.abs() - half.z];
                let (d, g) = box_sdf(q, [signum(p.x), signum(p.y), signum(p.z)]);
                (d, Vector3::new(g[0], g[1], g[2]))
            }
            StaticShape::Cylinder {
                half_height,
                radius,
            } => {
                let rho = (p.x * p.x + p.z * p.z).sqrt();
                let (d, g) = box_sdf([rho - radius, p.y.abs() - half_height], [1.0, signum(p.y)]);
                let radial = if rho > 1e-12 {
                    Vector3::new(p.x / rho, 0.0, p.z / rho)
                } else {
                    Vector3::x()
                };
                (d, radial * g[0] + Vector3::y() * g[1])
            }
            StaticShape::Sphere { radius } => {
                let r = p.coords.norm();
                let n = if r > 1e-12 {
                    p.coords / r
                } else {
                    Vector3::z()
                };
                (r - radius, n)
            }
            StaticShape::Capsule { a, b, radius } => {
                let v = p - (a + (b - a) * segment_parameter(p, &a, &b));
                let r = v.norm();
                let n = if r > 1e-12 { v / r } else { Vector3::z() };
                (r - radius, n)
            }
        }
    }

    /// A bounding sphere's radius about the frame origin.
    fn bounding_radius(&self) -> f64 {
        match *self {
            StaticShape::Cuboid { half } => half.norm(),
            StaticShape::Cylinder {
                half_height,
                radius,
            } => (half_height * half_height + radius * radius).sqrt(),
            StaticShape::Sphere { radius } => radius,
            StaticShape::Capsule { a, b, radius } => a.coords.norm().max(b.coords.norm()) + radius,
        }
    }
}

/// What a cheap lower bound must clear the cut by before it skips a pair,
/// m: more than its error (rounding, and at most about 1e-6 m where
/// [`closest_segment_params`] treats nearly parallel segments as parallel),
/// so that a skipped pair is one the exact distance would have dropped too.
const BOUND_SLACK: f64 = 1e-5;

/// One placed static shape.
#[derive(Clone, Debug, PartialEq)]
pub struct StaticObstacle {
    /// What it is, `object/link` (for reports).
    pub name: String,
    /// Its pose in the world.
    pub pose: Isometry3<f64>,
    /// The shape in that frame.
    pub shape: StaticShape,
}

impl StaticObstacle {
    /// A lower bound on the distance from proxy `s`'s axis to a cylinder,
    /// in closed form, where the exact one needs a search: the cylinder
    /// lies inside the capsule of its axis and radius, so no point is
    /// nearer the cylinder than that capsule. `None` for other shapes.
    fn axis_bound(&self, s: &ProxyState) -> Option<f64> {
        let StaticShape::Cylinder {
            half_height,
            radius,
        } = self.shape
        else {
            return None;
        };
        let (la, lb) = (
            self.pose.inverse_transform_point(&s.a),
            self.pose.inverse_transform_point(&s.b),
        );
        let (ca, cb) = (
            Point3::new(0.0, -half_height, 0.0),
            Point3::new(0.0, half_height, 0.0),
        );
        let (u, v) = closest_segment_params(&la, &lb, &ca, &cb);
        Some(((la + (lb - la) * u) - (ca + (cb - ca) * v)).norm() - radius)
    }
}

/// The closest point of segment `a`-`b` (world) to `o`: its parameter, and
/// the signed distance and world gradient there. Exact in closed form for
/// spheres, capsules and a segment outside a box (the arm above the table
/// top, nearly always); by [`golden_section_closest`] otherwise.
fn segment_closest(
    o: &StaticObstacle,
    a: &Point3<f64>,
    b: &Point3<f64>,
) -> (f64, f64, Vector3<f64>) {
    let (la, lb) = (
        o.pose.inverse_transform_point(a),
        o.pose.inverse_transform_point(b),
    );
    let t = match o.shape {
        StaticShape::Sphere { .. } => Some(segment_parameter(&Point3::origin(), &la, &lb)),
        StaticShape::Capsule { a: ca, b: cb, .. } => {
            Some(closest_segment_params(&la, &lb, &ca, &cb).0)
        }
        StaticShape::Cuboid { half } => segment_outside_box(&la, &(lb - la), &half).map(|(t, _)| t),
        StaticShape::Cylinder { .. } => None,
    }
    .unwrap_or_else(|| golden_section_closest(&o.shape, &la, &lb));
    let (d, g) = o.shape.signed_distance(&(la + (lb - la) * t));
    (t, d, o.pose.rotation * g)
}

/// The closest point to a box of half extents `half` (centred, its own
/// frame) of the segment `la + t u`, `t ∈ [0, 1]`, when the segment stays
/// outside the box: `(t, distance)`. `None` when it touches or enters it
/// (the signed distance is then an inside one, which
/// [`golden_section_closest`] finds).
///
/// Outside, the squared distance is `Σ_i max(0, |p_i(t)| - h_i)²`: on each
/// stretch between the parameters where a coordinate crosses a face plane
/// (at most six) the active terms are fixed, so it is a quadratic in `t`
/// whose minimum over the stretch is closed form.
fn segment_outside_box(
    la: &Point3<f64>,
    u: &Vector3<f64>,
    half: &Vector3<f64>,
) -> Option<(f64, f64)> {
    let mut cuts = [0.0f64; 8];
    cuts[1] = 1.0;
    let mut n = 2;
    for i in 0..3 {
        if u[i] != 0.0 {
            for face in [-half[i], half[i]] {
                let t = (face - la[i]) / u[i];
                if t > 0.0 && t < 1.0 {
                    cuts[n] = t;
                    n += 1;
                }
            }
        }
    }
    let cuts = &mut cuts[..n];
    cuts.sort_unstable_by(f64::total_cmp);
    let mut best = (0.0, f64::INFINITY);
    for w in cuts.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        if t1 <= t0 {
            continue;
        }
        // Which face plane each coordinate is beyond on this stretch.
        let tm = 0.5 * (t0 + t1);
        let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
        for i in 0..3 {
            let p = la[i] + u[i] * tm;
            let face = if p > half[i] {
                half[i]
            } else if p < -half[i] {
                -half[i]
            } else {
                continue;
            };
            let ci = la[i] - face;
            a += u[i] * u[i];
            b += 2.0 * ci * u[i];
            c += ci * ci;
        }
        let t = if a > 0.0 {
            (-0.5 * b / a).clamp(t0, t1)
        } else {
            tm
        };
        let f2 = ((a * t + b) * t + c).max(0.0);
        if f2 < best.1 {
            best = (t, f2);
        }
    }
    (best.1 > 0.0).then(|| (best.0, best.1.sqrt()))
}

/// The parameter of the point of segment `la`-`lb` (shape frame) with the
/// smallest signed distance to `shape`, by golden-section search on that
/// convex function of the parameter.
fn golden_section_closest(shape: &StaticShape, la: &Point3<f64>, lb: &Point3<f64>) -> f64 {
    let at = |t: f64| shape.signed_distance(&(la + (lb - la) * t)).0;
    // Golden-section search on the convex f(t) over [0, 1].
    const ITERATIONS: usize = 40;
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut lo, mut hi) = (0.0, 1.0);
    if (lb - la).norm_squared() > 1e-18 {
        let mut x1 = hi - phi * (hi - lo);
        let mut x2 = lo + phi * (hi - lo);
        let (mut f1, mut f2) = (at(x1), at(x2));
        for _ in 0..ITERATIONS {
            if f1 <= f2 {
                hi = x2;
                x2 = x1;
                f2 = f1;
                x1 = hi - phi * (hi - lo);
                f1 = at(x1);
            } else {
                lo = x1;
                x1 = x2;
                f1 = f2;
                x2 = lo + phi * (hi - lo);
                f2 = at(x2);
            }
        }
    }
    // The ends may beat the bracket's midpoint on a flat stretch.
    let mid = 0.5 * (lo + hi);
    [0.0, mid, 1.0]
        .into_iter()
        .map(|t| (t, at(t)))
        .fold((mid, f64::INFINITY), |b, c| if c.1 < b.1 { c } else { b })
        .0
}

/// The cell's static obstacles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StaticObstacles {
    /// The shapes.
    pub shapes: Vec<StaticObstacle>,
}

fn v64(v: rapier3d::math::Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

impl StaticObstacles {
    /// None: an empty cell.
    pub fn none() -> Self {
        Self::default()
    }

    /// Every collider of every object, each object at its pose (its joints,
    /// if any, at their neutral values).
    pub fn from_models(objects: &[(RobotModel, Isometry3<f64>)]) -> Self {
        let mut shapes = Vec::new();
        for (model, pose) in objects {
            let fk = Kinematics::new(model, *pose).forward(&model.neutral());
            for (li, link) in model.links.iter().enumerate() {
                for c in &link.colliders {
                    let (shape, offset) = match c.shape.as_typed_shape() {
                        TypedShape::Cuboid(b) => (
                            StaticShape::Cuboid {
                                half: v64(b.half_extents),
                            },
                            Vector3::zeros(),
                        ),
                        TypedShape::Cylinder(cy) => (
                            StaticShape::Cylinder {
                                half_height: cy.half_height as f64,
                                radius: cy.radius as f64,
                            },
                            Vector3::zeros(),
                        ),
                        TypedShape::Ball(b) => (
                            StaticShape::Sphere {
                                radius: b.radius as f64,
                            },
                            Vector3::zeros(),
                        ),
                        TypedShape::Capsule(cap) => (
                            StaticShape::Capsule {
                                a: Point3::from(v64(cap.segment.a)),
                                b: Point3::from(v64(cap.segment.b)),
                                radius: cap.radius as f64,
                            },
                            Vector3::zeros(),
                        ),
                        _ => {
                            // A mesh or anything else: its bounding box.
                            let aabb = c.shape.compute_local_aabb();
                            let (lo, hi) = (v64(aabb.mins), v64(aabb.maxs));
                            (
                                StaticShape::Cuboid {
                                    half: (hi - lo) * 0.5,
                                },
                                (hi + lo) * 0.5,
                            )
                        }
                    };
                    let placed = fk.links[li]
                        * c.local
                        * Isometry3::translation(offset.x, offset.y, offset.z);
                    shapes.push(StaticObstacle {
                        name: format!("{}/{}", model.name, link.name),
                        pose: placed,
                        shape,
                    });
                }
            }
        }
        StaticObstacles { shapes }
    }

    /// Whether there is nothing to avoid.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// Signed distance between proxy `s` and shape `o`, with the closest
    /// parameter on the proxy's segment and the normal.
    pub fn distance(&self, s: &ProxyState, o: usize) -> CapsuleDistance {
        let (t, d, normal) = segment_closest(&self.shapes[o], &s.a, &s.b);
        CapsuleDistance {
            distance: d - s.radius,
            s: t,
            t: 0.0,
            normal,
        }
    }

    /// Every pair of a moving proxy and a shape with signed distance below
    /// `within` (the `capsule` field of the pair is the shape's index).
    pub fn near_pairs(
        &self,
        states: &[ProxyState],
        moving: &[bool],
        within: f64,
        mut f: impl FnMut(NearPair),
    ) {
        for (u, s) in states.iter().enumerate() {
            if !moving[u] {
                continue;
            }
            let mid = Point3::from((s.a.coords + s.b.coords) * 0.5);
            let half = 0.5 * (s.b - s.a).norm();
            for (o, shape) in self.shapes.iter().enumerate() {
                // Cheap bound first: the centre's distance to the bounding
                // sphere, then (the SDF is 1-Lipschitz) at the centre.
                let centre = shape.pose.translation.vector;
                let far = (mid.coords - centre).norm() - shape.shape.bounding_radius();
                if far - half - s.radius >= within {
                    continue;
                }
                let local = shape.pose.inverse_transform_point(&mid);
                if shape.shape.signed_distance(&local).0 - half - s.radius >= within {
                    continue;
                }
                if shape
                    .axis_bound(s)
                    .is_some_and(|bound| bound - s.radius >= within + BOUND_SLACK)
                {
                    continue;
                }
                let d = self.distance(s, o);
                if d.distance < within {
                    f(NearPair {
                        proxy: u,
                        capsule: o,
                        distance: d,
                    });
                }
            }
        }
    }

    /// The clearance asked of pair (`proxy`, `shape`): `d_safe`, or less
    /// when the current state `now` is already closer (then: not closer
    /// than now).
    pub fn required(&self, now: &[ProxyState], proxy: usize, shape: usize, d_safe: f64) -> f64 {
        d_safe.min(self.distance(&now[proxy], shape).distance)
    }

    /// The largest shortfall `required - d` over moving proxies at
    /// waypoints `1..=upto` of `states` (index 0 is the current state);
    /// 0 when every pair has its clearance.
    pub fn shortfall(
        &self,
        states: &[Vec<ProxyState>],
        moving: &[bool],
        d_safe: f64,
        upto: usize,
    ) -> f64 {
        let Some(now) = states.first() else {
            return 0.0;
        };
        let mut worst: f64 = 0.0;
        for st in states.iter().take(upto + 1).skip(1) {
            self.near_pairs(st, moving, d_safe, |p| {
                let need = self.required(now, p.proxy, p.capsule, d_safe);
                worst = worst.max(need - p.distance.distance);
            });
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3xX;

    fn proxy(a: [f64; 3], b: [f64; 3], r: f64) -> ProxyState {
        ProxyState {
            a: Point3::from(a),
            b: Point3::from(b),
            radius: r,
            ja: Matrix3xX::zeros(1),
            jb: Matrix3xX::zeros(1),
        }
    }

    fn table_top() -> StaticObstacles {
        StaticObstacles {
            shapes: vec![StaticObstacle {
                name: "table/top".into(),
                pose: Isometry3::translation(0.0, 0.0, 0.73),
                shape: StaticShape::Cuboid {
                    half: Vector3::new(0.6, 0.4, 0.02),
                },
            }],
        }
    }

    #[test]
    fn capsule_over_a_box() {
        let env = table_top();
        // A tilted capsule whose low end is 0.1 m above the top (0.75).
        let d = env.distance(&proxy([0.1, 0.0, 0.9], [0.3, 0.0, 0.85], 0.0), 0);
        assert!((d.distance - 0.1).abs() < 1e-6, "{d:?}");
        assert!((d.s - 1.0).abs() < 1e-6);
        assert!((d.normal - Vector3::z()).norm() < 1e-9);
        // Radius counts; a capsule dipping into the top is negative.
        let d = env.distance(&proxy([0.0, 0.0, 0.9], [0.0, 0.0, 0.74], 0.03), 0);
        assert!((d.distance - (-0.04)).abs() < 1e-6, "{d:?}");
        // Beside the box: distance to its edge.
        let d = env.distance(&proxy([0.9, 0.0, 0.73], [0.9, 0.0, 0.73], 0.0), 0);
        assert!((d.distance - 0.3).abs() < 1e-9);
        assert!((d.normal - Vector3::x()).norm() < 1e-9);
    }

    /// A deterministic stream of numbers in [-1, 1) (a 64-bit LCG).
    fn uniform(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    #[test]
    fn closed_forms_agree_with_the_search_and_never_lose_to_it() {
        let shapes = [
            StaticShape::Cuboid {
                half: Vector3::new(0.6, 0.4, 0.02),
            },
            StaticShape::Sphere { radius: 0.2 },
            StaticShape::Capsule {
                a: Point3::new(-0.2, 0.1, 0.0),
                b: Point3::new(0.3, -0.1, 0.2),
                radius: 0.05,
            },
        ];
        let mut seed = 7;
        let (mut closed, mut outside) = (0, 0);
        for shape in shapes {
            for _ in 0..2000 {
                let mut p =
                    || Point3::new(uniform(&mut seed), uniform(&mut seed), uniform(&mut seed));
                let (la, lb) = (p(), p());
                let o = StaticObstacle {
                    name: "s".into(),
                    pose: Isometry3::identity(),
                    shape,
                };
                let (t, d, _) = segment_closest(&o, &la, &lb);
                let tg = golden_section_closest(&shape, &la, &lb);
                let dg = shape.signed_distance(&(la + (lb - la) * tg)).0;
                assert!(d <= dg + 1e-12, "{shape:?} {la} {lb}: {d} worse than {dg}");
                assert!((d - dg).abs() < 1e-7, "{shape:?} {la} {lb}: {d} vs {dg}");
                assert!((0.0..=1.0).contains(&t));
                if let StaticShape::Cuboid { half } = shape
                    && let Some((tb, db)) = segment_outside_box(&la, &(lb - la), &half)
                {
                    outside += 1;
                    assert!((db - d).abs() < 1e-12 && (tb - t).abs() < 1e-12);
                }
                closed += 1;
            }
        }
        // Both branches of the box were exercised.
        assert!(outside > 200 && outside < 1900, "{outside} of {closed}");
    }

    #[test]
    fn the_cylinder_bound_never_exceeds_the_distance_the_search_finds() {
        let o = StaticObstacle {
            name: "table/leg".into(),
            pose: Isometry3::translation(0.54, 0.34, 0.355)
                * nalgebra::UnitQuaternion::from_euler_angles(
                    std::f64::consts::FRAC_PI_2,
                    0.0,
                    0.0,
                ),
            shape: StaticShape::Cylinder {
                half_height: 0.355,
                radius: 0.025,
            },
        };
        let mut seed = 11;
        let (mut tight, mut far) = (0, 0);
        for k in 0..4000 {
            let mut p = || {
                Point3::new(
                    0.54 + uniform(&mut seed),
                    0.34 + uniform(&mut seed),
                    0.5 + uniform(&mut seed),
                )
            };
            let (a, mut b) = (p(), p());
            if k % 4 == 0 {
                // Parallel to the leg, the bound's degenerate case.
                b = Point3::new(a.x, a.y, b.z);
            }
            let s = proxy(a.into(), b.into(), 0.05);
            let exact = StaticObstacles {
                shapes: vec![o.clone()],
            }
            .distance(&s, 0)
            .distance;
            let bound = o.axis_bound(&s).unwrap() - s.radius;
            assert!(bound <= exact + 1e-9, "{a} {b}: bound {bound} over {exact}");
            tight += usize::from(exact - bound < 1e-3);
            far += usize::from(bound >= 0.18);
        }
        // The bound is tight where the segment faces the mantle, and skips most.
        assert!(tight > 400 && far > 2000, "{tight} tight, {far} far");
    }

    #[test]
    fn cylinder_distance_and_gradient() {
        let c = StaticShape::Cylinder {
            half_height: 0.3,
            radius: 0.1,
        };
        let (d, g) = c.signed_distance(&Point3::new(0.0, 0.0, 0.5));
        assert!((d - 0.4).abs() < 1e-12 && (g - Vector3::z()).norm() < 1e-12);
        let (d, g) = c.signed_distance(&Point3::new(0.0, 0.5, 0.0));
        assert!((d - 0.2).abs() < 1e-12 && (g - Vector3::y()).norm() < 1e-12);
        // Inside: the nearest face.
        let (d, _) = c.signed_distance(&Point3::new(0.0, 0.25, 0.0));
        assert!((d + 0.05).abs() < 1e-12);
        // The gradient matches finite differences outside the corner.
        let p = Point3::new(0.2, 0.35, 0.1);
        let (_, g) = c.signed_distance(&p);
        for k in 0..3 {
            let mut q = p;
            q[k] += 1e-6;
            let fd = (c.signed_distance(&q).0 - c.signed_distance(&p).0) / 1e-6;
            assert!((fd - g[k]).abs() < 1e-4, "axis {k}: {fd} vs {}", g[k]);
        }
    }

    #[test]
    fn near_pairs_skip_fixed_and_far_proxies() {
        let env = table_top();
        let states = vec![
            proxy([0.0, 0.0, 0.8], [0.0, 0.0, 0.9], 0.02), // close, moving
            proxy([0.0, 0.0, 0.8], [0.0, 0.0, 0.9], 0.02), // close, fixed
            proxy([0.0, 0.0, 2.0], [0.0, 0.0, 2.1], 0.02), // far
        ];
        let mut found = Vec::new();
        env.near_pairs(&states, &[true, false, true], 0.1, |p| found.push(p.proxy));
        assert_eq!(found, vec![0]);
    }

    #[test]
    fn an_already_close_pair_is_asked_not_to_get_closer() {
        let env = table_top();
        let now = vec![proxy([0.0, 0.0, 0.76], [0.0, 0.0, 0.9], 0.0)];
        assert!((env.required(&now, 0, 0, 0.02) - 0.01).abs() < 1e-6);
        let later = vec![
            now.clone(),
            vec![proxy([0.0, 0.0, 0.755], [0.0, 0.0, 0.9], 0.0)],
        ];
        assert!((env.shortfall(&later, &[true], 0.02, 1) - 0.005).abs() < 1e-6);
        let same = vec![now.clone(), now.clone()];
        assert!(env.shortfall(&same, &[true], 0.02, 1) < 1e-9);
    }
}
