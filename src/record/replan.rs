//! What a replan decided, drawn into the episode's recording, so a person
//! can see why the robot moved:
//!
//! - `world/prediction/samples`: up to [`MAX_DRAWN_SAMPLES`] sampled futures
//!   as thin lines (one per drawn joint: hip, head, both wrists);
//! - `world/prediction/selected`: the selected sample's 17 joints at every
//!   5th frame up to T*, as spheres of radius λσ (the inflation the planner
//!   adds to the body capsules);
//! - `world/plan/tool_path`: the planned path of the tool point;
//! - `plan/t_star_s`, `plan/umd_accepted` (1 or 0), `plan/chomp_cost`,
//!   `plan/qp_feasible` (1 or 0): scalars;
//! - `plan/events`: a text entry at every UMD rejection and fallback.

use nalgebra::Vector3;

use super::{RecordError, Recorder, arr};
use crate::predict::Prediction;
use crate::predict::Selection;
use crate::sim::World;

/// Sampled futures drawn per replan (more add size, not insight).
pub const MAX_DRAWN_SAMPLES: usize = 8;
/// Joints (of the 17) whose sampled futures are drawn as lines.
const DRAWN_JOINTS: [usize; 4] = [0, 10, 13, 16];
const SAMPLE_COLOR: [u8; 4] = [120, 200, 255, 90];
const SELECTED_COLOR: [u8; 4] = [255, 170, 40, 110];
const PATH_COLOR: [u8; 4] = [60, 220, 120, 255];

/// One replan, as plain data.
#[derive(Clone, Copy, Debug)]
pub struct ReplanRecord<'a> {
    /// Per person in the scene, what the condition's model made of them.
    pub people: &'a [PersonRecord<'a>],
    /// The inflation factor λ.
    pub lambda: f64,
    /// The planned tool-point path, one point per waypoint.
    pub tool_path: &'a [Vector3<f64>],
    /// CHOMP's final cost (absent when CHOMP did not run).
    pub chomp_cost: Option<f64>,
    /// Whether the QP certified the plan (absent when it did not run).
    pub qp_feasible: Option<bool>,
    /// Why the plan was replaced by the fallback, if it was.
    pub fallback: Option<&'a str>,
}

/// What a replan's condition made of one person.
#[derive(Clone, Copy, Debug, Default)]
pub struct PersonRecord<'a> {
    /// The learned model's forecast (absent for `none`, `reactive`, `oracle`, ...).
    pub prediction: Option<&'a Prediction>,
    /// The UMD/OMS decision (`bnn-oms` only).
    pub selection: Option<Selection>,
}

/// The entity path of person `i`'s part of `base` (`world/prediction/samples`):
/// the first person's is `base` itself, person i's puts `person<i>/` before
/// the last part.
fn person_path(base: &str, i: usize) -> String {
    if i == 0 {
        return base.to_string();
    }
    match base.rsplit_once('/') {
        Some((head, last)) => format!("{head}/person{i}/{last}"),
        None => format!("person{i}/{base}"),
    }
}

impl Recorder {
    /// Logs `r` at the current tick and time of `world`.
    pub fn record_replan(&mut self, world: &World, r: &ReplanRecord) -> Result<(), RecordError> {
        self.set_time(world);
        for (i, person) in r.people.iter().enumerate() {
            self.record_person(i, person, r.lambda)?;
        }
        self.record_plan(r)
    }

    /// One person's samples, selected tube and UMD/OMS decision.
    fn record_person(
        &mut self,
        i: usize,
        r: &PersonRecord,
        lambda: f64,
    ) -> Result<(), RecordError> {
        if let Some(p) = r.prediction {
            let strips: Vec<Vec<[f32; 3]>> = p
                .samples
                .iter()
                .take(MAX_DRAWN_SAMPLES)
                .flat_map(|m| {
                    DRAWN_JOINTS
                        .iter()
                        .filter(|&&j| j < m.joints())
                        .map(move |&j| (0..m.frames()).map(|f| arr(&m.frame(f)[j])).collect())
                })
                .collect();
            self.send(
                &person_path("world/prediction/samples", i),
                &rerun::LineStrips3D::new(strips)
                    .with_radii([0.003])
                    .with_colors([SAMPLE_COLOR]),
                false,
            )?;
            if let (Some(sel), Some(sigma)) = (r.selection, p.sigma.as_ref())
                && let (Some(m), Some(s)) =
                    (p.samples.get(sel.pick.index), sigma.get(sel.pick.index))
            {
                let mut centres = Vec::new();
                let mut radii = Vec::new();
                for f in (0..sel.pick.trustworthy_frames.min(m.frames())).step_by(5) {
                    for j in 0..m.joints() {
                        centres.push(arr(&m.frame(f)[j]));
                        let sd = s[f * m.joints() + j];
                        radii.push((lambda * (sd.x + sd.y + sd.z) / 3.0) as f32);
                    }
                }
                self.send(
                    &person_path("world/prediction/selected", i),
                    &rerun::Points3D::new(centres)
                        .with_radii(radii)
                        .with_colors([SELECTED_COLOR]),
                    false,
                )?;
            }
        }
        if let Some(sel) = r.selection {
            self.send(
                &person_path("plan/t_star_s", i),
                &rerun::Scalars::new([sel.pick.trustworthy_frames as f64 / crate::motion::FPS]),
                false,
            )?;
            self.send(
                &person_path("plan/umd_accepted", i),
                &rerun::Scalars::new([f64::from(u8::from(sel.accepted))]),
                false,
            )?;
            if !sel.accepted {
                let who = if i == 0 {
                    String::new()
                } else {
                    format!(" of person {i}")
                };
                self.send(
                    "plan/events",
                    &rerun::TextLog::new(format!(
                        "UMD rejected the observation{who} (unseen motion)"
                    ))
                    .with_level(rerun::TextLogLevel::WARN),
                    false,
                )?;
            }
        }
        Ok(())
    }

    /// The plan: tool path, CHOMP cost, QP verdict and any fallback.
    fn record_plan(&mut self, r: &ReplanRecord) -> Result<(), RecordError> {
        if !r.tool_path.is_empty() {
            let path: Vec<[f32; 3]> = r.tool_path.iter().map(arr).collect();
            self.send(
                "world/plan/tool_path",
                &rerun::LineStrips3D::new([path])
                    .with_radii([0.004])
                    .with_colors([PATH_COLOR]),
                false,
            )?;
        }
        if let Some(c) = r.chomp_cost {
            self.send("plan/chomp_cost", &rerun::Scalars::new([c]), false)?;
        }
        if let Some(ok) = r.qp_feasible {
            self.send(
                "plan/qp_feasible",
                &rerun::Scalars::new([f64::from(u8::from(ok))]),
                false,
            )?;
        }
        if let Some(why) = r.fallback {
            self.send(
                "plan/events",
                &rerun::TextLog::new(format!("fallback: {why}"))
                    .with_level(rerun::TextLogLevel::WARN),
                false,
            )?;
        }
        Ok(())
    }
}
