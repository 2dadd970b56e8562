//! Rerun recordings (rerun 0.36.3) of a simulated episode.
//!
//! Layout of a recording (timelines `tick`, the physics step count, and
//! `sim_time`, seconds):
//!
//! - `world/robot/<link>`: a Transform3D per recorded tick; its collision
//!   shapes as primitives (capsules, boxes, cylinders, spheres, meshes) in
//!   `world/robot/<link>/geometry`, logged at the first tick and again,
//!   highlighted red, while the link touches a human;
//! - `world/human<i>`: the 15 body capsules per recorded tick, touched
//!   segments in red;
//! - `world/env/<object>/<link>`: the static world (logged static);
//! - `metrics/clearance`, `metrics/ssm_margin`,
//!   `metrics/protective_distance`, `metrics/speed_toward_human`: scalars;
//! - `events`: contact starts and ends as text log entries;
//! - with a planner in the loop, what each replan decided (see
//!   [`ReplanRecord`]): predicted futures, the selected sample's λσ
//!   volumes, T*, the UMD decision, the planned path, CHOMP cost and QP status.
//!
//! The file is complete when the [`Recorder`] is dropped or
//! [`Recorder::finish`] is called.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d::geometry::{SharedShape, TypedShape};

use crate::motion::body::SEGMENTS;
use crate::robot::urdf::ColliderInfo;
use crate::sim::{Monitor, TickSink, World};

pub mod readback;
mod replan;
pub use replan::{MAX_DRAWN_SAMPLES, ReplanRecord};

/// Why a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// Rerun could not open or write the file.
    #[error("{}: cannot write the Rerun recording: {problem}", file.display())]
    Rerun {
        /// The .rrd file.
        file: PathBuf,
        /// What rerun said.
        problem: String,
    },
}

const ROBOT_COLOR: [u8; 4] = [190, 190, 200, 255];
const HUMAN_COLOR: [u8; 4] = [90, 160, 230, 255];
const TOUCH_COLOR: [u8; 4] = [230, 40, 40, 255];
const ENV_COLOR: [u8; 4] = [180, 140, 90, 255];

/// Writes an episode to a .rrd file.
pub struct Recorder {
    rec: rerun::RecordingStream,
    file: PathBuf,
    every: u64,
    recorded: u64,
    touched_links: HashSet<String>,
    link_names: Vec<String>,
}

fn quat(q: &UnitQuaternion<f64>) -> rerun::Quaternion {
    let c = q.quaternion();
    rerun::Quaternion::from_xyzw([c.i as f32, c.j as f32, c.k as f32, c.w as f32])
}

fn arr(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Rotation taking +Z to `d` (identity for a zero vector).
fn z_to(d: &Vector3<f64>) -> UnitQuaternion<f64> {
    match d.try_normalize(1e-12) {
        Some(u) => UnitQuaternion::rotation_between(&Vector3::z(), &u).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        }),
        None => UnitQuaternion::identity(),
    }
}

impl Recorder {
    /// Creates `file` and logs the static world of `world`. Every `every`-th
    /// tick (at least 1) is recorded.
    pub fn create(file: &Path, world: &World, every: u64) -> Result<Recorder, RecordError> {
        let err = |e: &dyn std::fmt::Display| RecordError::Rerun {
            file: file.to_path_buf(),
            problem: e.to_string(),
        };
        if let Some(dir) = file.parent()
            && !dir.as_os_str().is_empty()
        {
            std::fs::create_dir_all(dir).map_err(|e| err(&e))?;
        }
        let rec = rerun::RecordingStreamBuilder::new("safehri")
            .save(file)
            .map_err(|e| err(&e))?;
        let link_names = world.model().links.iter().map(|l| l.name.clone()).collect();
        let mut r = Recorder {
            rec,
            file: file.to_path_buf(),
            every: every.max(1),
            recorded: 0,
            touched_links: HashSet::new(),
            link_names,
        };
        r.log_static_world(world)?;
        Ok(r)
    }

    /// Puts the timelines at `world`'s current tick and time.
    fn set_time(&self, world: &World) {
        self.rec.set_time_sequence("tick", world.tick() as i64);
        self.rec.set_duration_secs("sim_time", world.time());
    }

    fn err(&self, e: &dyn std::fmt::Display) -> RecordError {
        RecordError::Rerun {
            file: self.file.clone(),
            problem: e.to_string(),
        }
    }

    fn log_static_world(&mut self, world: &World) -> Result<(), RecordError> {
        self.rec
            .log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())
            .map_err(|e| self.err(&e))?;
        for obj in world.env() {
            for (li, link) in obj.model.links.iter().enumerate() {
                if link.colliders.is_empty() {
                    continue;
                }
                let path = format!("world/env/{}/{}", obj.model.name, link.name);
                let pose = obj.link_poses[li];
                self.rec
                    .log_static(
                        path.as_str(),
                        &rerun::Transform3D::from_translation_rotation(
                            arr(&pose.translation.vector),
                            quat(&pose.rotation),
                        ),
                    )
                    .map_err(|e| self.err(&e))?;
                for (ci, c) in link.colliders.iter().enumerate() {
                    self.log_shape(&format!("{path}/geometry/{ci}"), c, ENV_COLOR, true)?;
                }
            }
        }
        Ok(())
    }

    /// Logs one collider as a rerun primitive at `path` (link frame).
    fn log_shape(
        &self,
        path: &str,
        c: &ColliderInfo,
        color: [u8; 4],
        stat: bool,
    ) -> Result<(), RecordError> {
        let local = c.local;
        match c.shape.as_typed_shape() {
            TypedShape::Ball(b) => {
                let a = rerun::Capsules3D::from_lengths_and_radii([0.0f32], [b.radius])
                    .with_translations([arr(&local.translation.vector)])
                    .with_colors([color]);
                self.send(path, &a, stat)
            }
            TypedShape::Capsule(cap) => {
                let a = local
                    * nalgebra::Point3::new(
                        cap.segment.a.x as f64,
                        cap.segment.a.y as f64,
                        cap.segment.a.z as f64,
                    );
                let b = local
                    * nalgebra::Point3::new(
                        cap.segment.b.x as f64,
                        cap.segment.b.y as f64,
                        cap.segment.b.z as f64,
                    );
                let d = b - a;
                let arch =
                    rerun::Capsules3D::from_lengths_and_radii([d.norm() as f32], [cap.radius])
                        .with_translations([arr(&a.coords)])
                        .with_quaternions([quat(&z_to(&d))])
                        .with_colors([color]);
                self.send(path, &arch, stat)
            }
            TypedShape::Cuboid(b) => {
                let h = b.half_extents;
                let arch = rerun::Boxes3D::from_centers_and_half_sizes(
                    [arr(&local.translation.vector)],
                    [[h.x, h.y, h.z]],
                )
                .with_quaternions([quat(&local.rotation)])
                .with_colors([color])
                .with_fill_mode(rerun::FillMode::Solid);
                self.send(path, &arch, stat)
            }
            TypedShape::Cylinder(cy) => {
                // parry cylinders are along y; rerun's along z.
                let rot = local.rotation
                    * UnitQuaternion::from_axis_angle(
                        &Vector3::x_axis(),
                        -std::f64::consts::FRAC_PI_2,
                    );
                let arch =
                    rerun::Cylinders3D::from_lengths_and_radii([2.0 * cy.half_height], [cy.radius])
                        .with_centers([arr(&local.translation.vector)])
                        .with_quaternions([quat(&rot)])
                        .with_colors([color])
                        .with_fill_mode(rerun::FillMode::Solid);
                self.send(path, &arch, stat)
            }
            TypedShape::TriMesh(m) => {
                let verts: Vec<[f32; 3]> =
                    m.vertices()
                        .iter()
                        .map(|v| {
                            arr(&(local
                                * nalgebra::Point3::new(v.x as f64, v.y as f64, v.z as f64))
                            .coords)
                        })
                        .collect();
                let tris: Vec<[u32; 3]> = m.indices().to_vec();
                let arch = rerun::Mesh3D::new(verts)
                    .with_triangle_indices(tris)
                    .with_albedo_factor(rerun::Rgba32::from_unmultiplied_rgba(
                        color[0], color[1], color[2], color[3],
                    ));
                self.send(path, &arch, stat)
            }
            _ => Ok(()),
        }
    }

    fn send(
        &self,
        path: &str,
        a: &impl rerun::AsComponents,
        stat: bool,
    ) -> Result<(), RecordError> {
        let r = if stat {
            self.rec.log_static(path, a)
        } else {
            self.rec.log(path, a)
        };
        r.map_err(|e| self.err(&e))
    }

    fn log_link_geometry(
        &self,
        world: &World,
        li: usize,
        color: [u8; 4],
    ) -> Result<(), RecordError> {
        let link = &world.model().links[li];
        for (ci, c) in link.colliders.iter().enumerate() {
            self.log_shape(
                &format!("world/robot/{}/geometry/{ci}", link.name),
                c,
                color,
                false,
            )?;
        }
        Ok(())
    }

    /// Records the current tick of `world` (if it is one of every `every`).
    pub fn record(&mut self, world: &World, monitor: &Monitor) -> Result<(), RecordError> {
        let tick = world.tick();
        let first = self.recorded == 0;
        let events_now = monitor.started().next().is_some() || monitor.ended().next().is_some();
        if !first && !tick.is_multiple_of(self.every) && !events_now {
            return Ok(());
        }
        self.set_time(world);
        let poses: Vec<Isometry3<f64>> = world.link_poses();
        for (li, pose) in poses.iter().enumerate() {
            let path = format!("world/robot/{}", self.link_names[li]);
            self.rec
                .log(
                    path.as_str(),
                    &rerun::Transform3D::from_translation_rotation(
                        arr(&pose.translation.vector),
                        quat(&pose.rotation),
                    ),
                )
                .map_err(|e| self.err(&e))?;
        }
        if first {
            for li in 0..poses.len() {
                self.log_link_geometry(world, li, ROBOT_COLOR)?;
            }
        }
        let metrics = monitor.last();
        // Touching parts.
        let mut touched_links = HashSet::new();
        let mut touched_segments: HashSet<String> = HashSet::new();
        if let Some(m) = metrics {
            for c in &m.contacts {
                touched_links.insert(c.a.clone());
                touched_segments.insert(c.b.clone());
            }
        }
        for name in touched_links.symmetric_difference(&self.touched_links) {
            if let Some(li) = self.link_names.iter().position(|n| n == name) {
                let color = if touched_links.contains(name) {
                    TOUCH_COLOR
                } else {
                    ROBOT_COLOR
                };
                self.log_link_geometry(world, li, color)?;
            }
        }
        self.touched_links = touched_links;
        for h in 0..world.human_count() {
            let caps = world.human_capsules(h);
            let lengths: Vec<f32> = caps.iter().map(|c| (c.b - c.a).norm() as f32).collect();
            let radii: Vec<f32> = caps.iter().map(|c| c.radius as f32).collect();
            let trans: Vec<[f32; 3]> = caps.iter().map(|c| arr(&c.a.coords)).collect();
            let rots: Vec<rerun::Quaternion> =
                caps.iter().map(|c| quat(&z_to(&(c.b - c.a)))).collect();
            let colors: Vec<[u8; 4]> = SEGMENTS
                .iter()
                .map(|s| {
                    if touched_segments.contains(&format!("human{h}/{}", s.name)) {
                        TOUCH_COLOR
                    } else {
                        HUMAN_COLOR
                    }
                })
                .collect();
            let labels: Vec<&str> = SEGMENTS.iter().map(|s| s.name).collect();
            let arch = rerun::Capsules3D::from_lengths_and_radii(lengths, radii)
                .with_translations(trans)
                .with_quaternions(rots)
                .with_colors(colors)
                .with_labels(labels)
                .with_show_labels(false);
            self.rec
                .log(format!("world/human{h}"), &arch)
                .map_err(|e| self.err(&e))?;
        }
        if let Some(m) = metrics {
            if m.clearance.is_finite() {
                self.rec
                    .log("metrics/clearance", &rerun::Scalars::new([m.clearance]))
                    .map_err(|e| self.err(&e))?;
                self.rec
                    .log("metrics/ssm_margin", &rerun::Scalars::new([m.ssm.margin]))
                    .map_err(|e| self.err(&e))?;
            }
            self.rec
                .log(
                    "metrics/protective_distance",
                    &rerun::Scalars::new([m.ssm.protective_distance]),
                )
                .map_err(|e| self.err(&e))?;
            self.rec
                .log(
                    "metrics/speed_toward_human",
                    &rerun::Scalars::new([m.speed_toward_human]),
                )
                .map_err(|e| self.err(&e))?;
        }
        for e in monitor.started() {
            let text = format!(
                "contact start ({}): {} touches {} at t = {:.3} s, depth {:.1} mm",
                e.kind.as_str(),
                e.a,
                e.b,
                e.start,
                e.max_depth * 1e3
            );
            self.rec
                .log(
                    "events",
                    &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::WARN),
                )
                .map_err(|e| self.err(&e))?;
        }
        for e in monitor.ended() {
            let text = format!(
                "contact end ({}): {} and {} after {:.3} s, max depth {:.1} mm",
                e.kind.as_str(),
                e.a,
                e.b,
                e.duration,
                e.max_depth * 1e3
            );
            self.rec
                .log(
                    "events",
                    &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::INFO),
                )
                .map_err(|e| self.err(&e))?;
        }
        self.recorded += 1;
        Ok(())
    }

    /// Ticks written so far.
    pub fn recorded_ticks(&self) -> u64 {
        self.recorded
    }

    /// Flushes and closes the file.
    pub fn finish(self) -> Result<u64, RecordError> {
        self.rec.flush_blocking().map_err(|e| self.err(&e))?;
        Ok(self.recorded)
    }
}

impl TickSink for Recorder {
    fn tick(
        &mut self,
        world: &World,
        monitor: &Monitor,
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        self.record(world, monitor).map_err(|e| Box::new(e) as _)
    }
}

/// Whether a shape kind can be drawn by [`Recorder`].
pub fn drawable(shape: &SharedShape) -> bool {
    matches!(
        shape.as_typed_shape(),
        TypedShape::Ball(_)
            | TypedShape::Capsule(_)
            | TypedShape::Cuboid(_)
            | TypedShape::Cylinder(_)
            | TypedShape::TriMesh(_)
    )
}
