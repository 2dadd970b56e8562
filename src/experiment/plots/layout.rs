//! What every plot shares: colours, the title and legend strip, and the
//! categorical row axis of the per-condition charts.

use plotters::coord::Shift;
use plotters::coord::combinators::WithKeyPoints;
use plotters::coord::types::{RangedCoordf64, RangedCoordi32};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::super::report::ConditionMap;

pub(super) const UNSAFE: RGBColor = RGBColor(200, 35, 35);
/// Any contact.
pub(super) const ANY: RGBColor = RGBColor(60, 110, 185);
/// Contact with a still robot.
pub(super) const STILL: RGBColor = RGBColor(155, 155, 155);
/// Contact by a moving robot below the permissible speed.
pub(super) const PFL_OK: RGBColor = RGBColor(240, 150, 40);
/// Reference conditions of the λ sweep.
pub(super) const NONE_C: RGBColor = RGBColor(20, 20, 20);
pub(super) const REACTIVE_C: RGBColor = RGBColor(230, 120, 20);
pub(super) const OMS_C: RGBColor = RGBColor(30, 150, 60);

/// An axis number without a negative zero.
pub(super) fn tick(v: f64, decimals: usize) -> String {
    let v = if v.abs() < 1e-9 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

/// Row labels: the condition and its distinct episodes.
pub(super) fn row_labels(c: &ConditionMap) -> Vec<String> {
    c.0.iter()
        .map(|(k, s)| {
            if s.distinct_episodes > 0 {
                format!("{k} (n={})", s.distinct_episodes)
            } else {
                format!("{k} ({} episodes)", s.episodes)
            }
        })
        .collect()
}

pub(super) fn font(size: u32) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", size).into_font())
}

/// Pixels needed left of a chart for the widest of `labels`.
pub(super) fn label_width<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    labels: &[String],
) -> Result<u32, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let style = font(15);
    let mut w = 0;
    for l in labels {
        w = w.max(root.estimate_text_size(l, &style)?.0);
    }
    Ok(w + 18)
}

/// A legend key.
pub(super) enum Key {
    /// A filled square.
    Square(RGBColor),
    /// A filled dot.
    Dot(RGBColor),
    /// A short line.
    Line(RGBColor),
    /// A triangle marker.
    Triangle(RGBColor),
    /// A cross marker.
    Cross(RGBColor),
}

/// A title line and a legend line at the top of `root`; returns the area below.
pub(super) fn header<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    keys: &[(Key, &str)],
) -> Result<DrawingArea<DB, Shift>, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let below = root.titled(title, ("sans-serif", 20))?;
    if keys.is_empty() {
        return Ok(below);
    }
    let (strip, rest) = below.split_vertically(34);
    let style = font(15).pos(Pos::new(HPos::Left, VPos::Center));
    let y = 16;
    let mut x = 24;
    for (key, label) in keys {
        match *key {
            Key::Square(c) => {
                let r = [(x, y - 7), (x + 14, y + 7)];
                strip.draw(&Rectangle::new(r, c.filled()))?;
                strip.draw(&Rectangle::new(r, RGBColor(150, 150, 150).stroke_width(1)))?
            }
            Key::Dot(c) => strip.draw(&Circle::new((x + 7, y), 5, c.filled()))?,
            Key::Line(c) => strip.draw(&PathElement::new(
                vec![(x, y), (x + 14, y)],
                c.stroke_width(3),
            ))?,
            Key::Triangle(c) => strip.draw(&TriangleMarker::new((x + 7, y), 7, c.filled()))?,
            Key::Cross(c) => strip.draw(&Cross::new((x + 7, y), 6, c.stroke_width(2)))?,
        }
        strip.draw(&Text::new(label.to_string(), (x + 20, y), style.clone()))?;
        x += 20 + strip.estimate_text_size(label, &style)?.0 as i32 + 30;
    }
    Ok(rest)
}

/// Height of one row on a categorical y axis (integer coordinates: the
/// key points of an integer axis take a label formatter).
pub(super) const ROW: i32 = 100;

/// Row `i` of `n` on a categorical y axis, the first row on top.
pub(super) fn row_y(i: usize, n: usize) -> i32 {
    (n - 1 - i) as i32 * ROW
}

/// The categorical y axis of `n` rows, a key point at each row's centre.
pub(super) fn rows(n: usize) -> WithKeyPoints<RangedCoordi32> {
    (-ROW / 2..n as i32 * ROW - ROW / 2).with_key_points((0..n as i32).map(|i| i * ROW).collect())
}

/// The label of the row at `y` (see [`row_y`]).
pub(super) fn row_label(labels: &[String], y: i32) -> String {
    let n = labels.len() as i32;
    let i = n - 1 - (y as f64 / ROW as f64).round() as i32;
    usize::try_from(i)
        .ok()
        .and_then(|i| labels.get(i).cloned())
        .unwrap_or_default()
}

/// A horizontal Wilson interval whisker at height `y`.
pub(super) fn whisker(lo: f64, hi: f64, y: i32, h: i32) -> [PathElement<(f64, i32)>; 3] {
    let style = BLACK.stroke_width(2);
    [
        PathElement::new(vec![(lo, y), (hi, y)], style),
        PathElement::new(vec![(lo, y - h), (lo, y + h)], style),
        PathElement::new(vec![(hi, y - h), (hi, y + h)], style),
    ]
}

/// A chart with one row per condition (labels from `labels`) and a
/// horizontal value axis over `x`, its mesh drawn: the frame every per-condition
/// chart shares.
pub(super) fn row_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    root: &DrawingArea<DB, Shift>,
    labels: &[String],
    x: std::ops::Range<f64>,
    decimals: usize,
    x_desc: &str,
) -> Result<RowChart<'a, DB>, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .margin_right(24)
        .x_label_area_size(50)
        .y_label_area_size(label_width(root, labels)?)
        .build_cartesian_2d(x, rows(labels.len()))?;
    chart
        .configure_mesh()
        .y_label_formatter(&|y| row_label(labels, *y))
        .label_style(("sans-serif", 15))
        .x_label_formatter(&|v| tick(*v, decimals))
        .x_max_light_lines(2)
        .x_desc(x_desc)
        .disable_y_mesh()
        .draw()?;
    Ok(chart)
}

/// The chart [`row_chart`] makes.
pub(super) type RowChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<RangedCoordf64, WithKeyPoints<RangedCoordi32>>>;
