//! The λ sweep against mean task time, beside its reference conditions on
//! the sweep's own encounters.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::layout::{ANY, Key, NONE_C, OMS_C, REACTIVE_C, font, header};
use super::{DrawResult, distinct};
use crate::experiment::report::{ConditionMap, ConditionSummary, SWEEP_REFERENCES, is_sweep_label};

/// The colour of sweep point `i` of `n`: light to dark blue with λ.
fn sweep_shade(i: usize, n: usize) -> RGBColor {
    let t = if n > 1 {
        i as f64 / (n - 1) as f64
    } else {
        1.0
    };
    let mix = |a: u8, b: u8| (a as f64 + t * (b as f64 - a as f64)).round() as u8;
    RGBColor(mix(120, 15), mix(175, 45), mix(235, 120))
}

/// One point of the λ-sweep plot: label, task time, rate and its interval.
type SweepPoint<'a> = (&'a str, f64, f64, f64, f64);

pub(super) fn pareto<DB: DrawingBackend>(
    sweep: &ConditionMap,
    root: &DrawingArea<DB, Shift>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut ns: Vec<usize> = sweep.0.iter().map(|(_, s)| distinct(s)).collect();
    ns.sort_unstable();
    ns.dedup();
    let n_text = match (ns.first(), ns.last()) {
        (Some(a), Some(b)) if a == b => format!("{a}"),
        (Some(a), Some(b)) => format!("{a}–{b}"),
        _ => "0".to_string(),
    };
    let title = format!(
        "λ sweep beside {} on the sweep's encounters: n = {n_text} distinct episodes per condition",
        SWEEP_REFERENCES.join(", ")
    );
    let lambdas: Vec<(&str, String)> = sweep
        .0
        .iter()
        .filter(|(k, _)| is_sweep_label(k))
        .map(|(k, _)| {
            let l = k.split("lambda=").nth(1).unwrap_or(k);
            (k.as_str(), format!("bnn-oms λ={l}"))
        })
        .collect();
    let shade = |k: &str| {
        let i = lambdas.iter().position(|(l, _)| *l == k).unwrap_or(0);
        sweep_shade(i, lambdas.len())
    };
    let mut keys: Vec<(Key, &str)> = lambdas
        .iter()
        .map(|(k, name)| (Key::Dot(shade(k)), name.as_str()))
        .collect();
    keys.extend([
        (Key::Triangle(NONE_C), "none"),
        (Key::Cross(REACTIVE_C), "reactive"),
        (Key::Square(OMS_C), "bnn-oms"),
        (Key::Line(BLACK), "Wilson 95% interval"),
    ]);
    let area = header(root, &title, &keys)?;
    let tmin = sweep
        .0
        .iter()
        .map(|(_, s)| s.task_time_s)
        .fold(f64::INFINITY, f64::min);
    let tmax = sweep
        .0
        .iter()
        .map(|(_, s)| s.task_time_s)
        .fold(f64::NEG_INFINITY, f64::max);
    let pad = ((tmax - tmin) * 0.15).max(0.5);
    let panels = area.split_evenly((1, 2));
    type Pick = fn(&ConditionSummary) -> (f64, f64, f64);
    let picks: [(&str, Pick); 2] = [
        ("unsafe-contact rate (PFL violation)", |s| {
            (
                s.unsafe_contact_rate,
                s.unsafe_contact_rate_ci95.lower,
                s.unsafe_contact_rate_ci95.upper,
            )
        }),
        ("any-contact rate", |s| {
            (
                s.collision_rate,
                s.collision_rate_ci95.lower,
                s.collision_rate_ci95.upper,
            )
        }),
    ];
    for (panel, (name, pick)) in panels.iter().zip(picks) {
        let points: Vec<SweepPoint> = sweep
            .0
            .iter()
            .map(|(k, s)| {
                let (r, lo, hi) = pick(s);
                (k.as_str(), s.task_time_s, r, lo, hi)
            })
            .collect();
        let ymax = points.iter().map(|p| p.4).fold(0.0f64, f64::max);
        let ymax = (ymax * 1.15 + 0.05).min(1.05);
        // A little below 0 so that points at 0 are not cut by the axis.
        let mut chart = ChartBuilder::on(panel)
            .caption(name, ("sans-serif", 17))
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(56)
            .build_cartesian_2d((tmin - pad)..(tmax + pad), (-0.03 * ymax)..ymax)?;
        chart
            .configure_mesh()
            .label_style(("sans-serif", 14))
            .max_light_lines(2)
            .x_desc("mean task time (s)")
            .y_desc("fraction of distinct episodes")
            .draw()?;
        for p in &points {
            let w = (tmax - tmin + 2.0 * pad) * 0.006;
            chart.draw_series([
                PathElement::new(vec![(p.1, p.3), (p.1, p.4)], BLACK.mix(0.6).stroke_width(1)),
                PathElement::new(
                    vec![(p.1 - w, p.3), (p.1 + w, p.3)],
                    BLACK.mix(0.6).stroke_width(1),
                ),
                PathElement::new(
                    vec![(p.1 - w, p.4), (p.1 + w, p.4)],
                    BLACK.mix(0.6).stroke_width(1),
                ),
            ])?;
        }
        // The sweep in λ order (the report's order).
        let swept: Vec<&SweepPoint> = points.iter().filter(|p| is_sweep_label(p.0)).collect();
        chart.draw_series(LineSeries::new(
            swept.iter().map(|p| (p.1, p.2)),
            ANY.stroke_width(2),
        ))?;
        // Shades name the sweep's points in the legend: they often coincide,
        // so labels beside them would overlap.
        chart.draw_series(
            swept
                .iter()
                .map(|p| Circle::new((p.1, p.2), 6, shade(p.0).filled())),
        )?;
        for p in points.iter().filter(|p| !is_sweep_label(p.0)) {
            let at = (p.1, p.2);
            let label = Text::new(
                p.0.to_string(),
                (-9, 0),
                font(13).pos(Pos::new(HPos::Right, VPos::Center)),
            );
            match p.0 {
                "none" => chart.draw_series(std::iter::once(
                    EmptyElement::at(at) + TriangleMarker::new((0, 0), 7, NONE_C.filled()) + label,
                ))?,
                "reactive" => chart.draw_series(std::iter::once(
                    EmptyElement::at(at)
                        + Cross::new((0, 0), 6, REACTIVE_C.stroke_width(2))
                        + label,
                ))?,
                _ => chart.draw_series(std::iter::once(
                    EmptyElement::at(at)
                        + Rectangle::new([(-5, -5), (5, 5)], OMS_C.filled())
                        + label,
                ))?,
            };
        }
    }
    Ok(())
}
