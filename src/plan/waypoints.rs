//! The arm's proxies at every waypoint of a trajectory, their Jacobians
//! computed only where a cost or constraint asks for them.
//!
//! CHOMP and the QP place every proxy at every waypoint for each
//! evaluation, but a Jacobian is needed only where a proxy is near a person
//! or a static shape (and at the waypoints beside, for its speed): most are
//! never read. Computing them on first use gives the same numbers as
//! computing them all, with a fraction of the work.

use std::cell::OnceCell;
use std::ops::Deref;

use nalgebra::Matrix3xX;

use crate::robot::{FkResult, ProxyArm, ProxyState};

/// The Jacobians (3 × dof) of a proxy's two points.
#[derive(Clone, Debug)]
pub struct ProxyJacobians {
    /// Of its first point `a`.
    pub ja: Matrix3xX<f64>,
    /// Of its second point `b` (equal to `ja` for a sphere).
    pub jb: Matrix3xX<f64>,
}

/// Proxies at waypoints `0..=K` (index 0: the current state), as a slice of
/// rows of [`ProxyState`] whose `ja`/`jb` are left empty: ask
/// [`WaypointStates::jacobians`].
#[derive(Debug, Default)]
pub struct WaypointStates<'r> {
    arm: Option<&'r ProxyArm>,
    rows: Vec<Vec<ProxyState>>,
    fk: Vec<FkResult>,
    jacobians: Vec<OnceCell<ProxyJacobians>>,
}

impl<'r> WaypointStates<'r> {
    /// No waypoints (for evaluations that need no kinematics).
    pub fn empty() -> Self {
        WaypointStates::default()
    }

    /// The proxies of `arm` at `q0` and every waypoint of `x` (waypoint-major,
    /// `arm.dof()` values each).
    pub fn of(arm: &'r ProxyArm, q0: &[f64], x: &[f64]) -> Self {
        let mut states = WaypointStates::empty();
        states.place(arm, q0, x);
        states
    }

    /// Places the proxies of `arm` at `q0` and every waypoint of `x`,
    /// reusing this value's storage; every Jacobian is forgotten.
    pub fn place(&mut self, arm: &'r ProxyArm, q0: &[f64], x: &[f64]) {
        let n = arm.dof();
        let rows = 1 + x.len() / n.max(1);
        self.arm = Some(arm);
        self.rows.truncate(rows);
        self.rows.resize_with(rows, Vec::new);
        self.fk.resize_with(rows, || FkResult {
            links: Vec::new(),
            joint_origins: Vec::new(),
            joint_axes: Vec::new(),
        });
        let k = &arm.kinematics;
        for ((q, row), fk) in std::iter::once(q0)
            .chain(x.chunks(n))
            .zip(self.rows.iter_mut())
            .zip(self.fk.iter_mut())
        {
            k.forward_into(q, fk);
            k.place_proxies_into(fk, &arm.proxies, row);
        }
        let cells = rows * arm.proxies.len();
        self.jacobians.iter_mut().for_each(|c| {
            c.take();
        });
        self.jacobians.resize_with(cells, OnceCell::new);
    }

    /// Forgets every waypoint.
    pub fn clear(&mut self) {
        self.rows.clear();
    }

    /// The Jacobians of proxy `u` at waypoint `k`, computed on first use.
    ///
    /// # Panics
    /// Outside the placed waypoints and proxies (a programming error).
    pub fn jacobians(&self, k: usize, u: usize) -> &ProxyJacobians {
        let arm = self.arm.expect("waypoint states were placed");
        let per_row = arm.proxies.len();
        self.jacobians[k * per_row + u].get_or_init(|| {
            let s = &self.rows[k][u];
            let mut j = ProxyJacobians {
                ja: Matrix3xX::zeros(0),
                jb: Matrix3xX::zeros(0),
            };
            arm.kinematics.proxy_jacobians_into(
                &self.fk[k],
                &arm.proxies[u],
                (&s.a, &s.b),
                (&mut j.ja, &mut j.jb),
            );
            j
        })
    }
}

impl Deref for WaypointStates<'_> {
    type Target = [Vec<ProxyState>];

    fn deref(&self) -> &Self::Target {
        &self.rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::load_urdf;
    use nalgebra::Isometry3;

    #[test]
    fn placed_proxies_and_their_jacobians_are_those_computed_all_at_once() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let model = load_urdf(&root.join("robots/panda_like.urdf"), &Default::default()).unwrap();
        let arm = ProxyArm::new(&model, Isometry3::translation(0.0, 0.0, 0.752)).unwrap();
        let n = arm.dof();
        let q0 = model.neutral();
        let x: Vec<f64> = (0..3 * n).map(|i| 0.1 * (i as f64).sin()).collect();
        let mut lazy = WaypointStates::of(&arm, &q0, &x);
        for round in 0..2 {
            for (k, q) in std::iter::once(q0.as_slice())
                .chain(x.chunks(n))
                .enumerate()
            {
                let full = arm.proxy_states(q);
                assert_eq!(lazy[k].len(), full.len());
                for (u, f) in full.iter().enumerate() {
                    let s = &lazy[k][u];
                    assert_eq!((s.a, s.b, s.radius), (f.a, f.b, f.radius));
                    assert_eq!(s.ja.ncols(), 0, "rows carry no Jacobians");
                    let j = lazy.jacobians(k, u);
                    assert_eq!(
                        (&j.ja, &j.jb),
                        (&f.ja, &f.jb),
                        "round {round}, waypoint {k}, proxy {u}"
                    );
                }
            }
            // Placed again (storage reused), the old Jacobians are forgotten.
            let x2: Vec<f64> = x.iter().map(|v| v + 0.05).collect();
            lazy.place(&arm, &q0, &x2);
            let moved = arm.proxy_states(&x2[..n]);
            assert_eq!(lazy.jacobians(1, 3).ja, moved[3].ja);
            lazy.place(&arm, &q0, &x);
        }
    }
}
