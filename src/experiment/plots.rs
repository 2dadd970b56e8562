//! Report plots (PNG and SVG, with plotters), each drawn only when the
//! report has data for it:
//!
//! - `collision_rate`: per condition (one row each, horizontal bars) the
//!   unsafe-contact rate and the any-contact rate with Wilson 95% intervals;
//! - `clearance`: per condition every episode's minimum clearance and the
//!   median;
//! - `contacts_by_class`: per condition the contact events stacked by class
//!   (robot still, PFL below the permissible speed, PFL violation);
//! - `contacts_by_region`: conditions by ISO/TS 15066 body regions, each
//!   cell "violations/contacts";
//! - `lambda_pareto`: the λ sweep against mean task time beside `none`,
//!   `reactive` and `bnn-oms` on the sweep's own encounters
//!   ([`Report::sweep`]), unsafe-contact and any-contact rate side by side.
//!
//! Row labels carry each condition's number of distinct episodes (`n=`), on
//! which every rate rests.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::combinators::WithKeyPoints;
use plotters::coord::types::RangedCoordi32;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::report::{ConditionMap, ConditionSummary, Report, SWEEP_REFERENCES, is_sweep_label};
use crate::scenario::metrics::ClassCounts;
use crate::sim::pfl::BodyRegion;

/// Places searched for a TrueType font (text in plots needs one);
/// `$SAFEHRI_FONT` comes first.
const FONT_CANDIDATES: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// The file stems of the plots, in the order [`write_plots`] draws them
/// (each as `<stem>.svg` and `<stem>.png`).
pub const STEMS: [&str; 5] = [
    "collision_rate",
    "clearance",
    "contacts_by_class",
    "contacts_by_region",
    "lambda_pareto",
];

/// Unsafe contact (PFL violation).
const UNSAFE: RGBColor = RGBColor(200, 35, 35);
/// Any contact.
const ANY: RGBColor = RGBColor(60, 110, 185);
/// Contact with a still robot.
const STILL: RGBColor = RGBColor(155, 155, 155);
/// Contact by a moving robot below the permissible speed.
const PFL_OK: RGBColor = RGBColor(240, 150, 40);
/// Reference conditions of the λ sweep.
const NONE_C: RGBColor = RGBColor(20, 20, 20);
const REACTIVE_C: RGBColor = RGBColor(230, 120, 20);
const OMS_C: RGBColor = RGBColor(30, 150, 60);

/// Registers a system font with plotters once; `Err` says why plots cannot be drawn.
fn ensure_font() -> Result<(), String> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let candidates: Vec<PathBuf> = std::env::var_os("SAFEHRI_FONT")
            .map(PathBuf::from)
            .into_iter()
            .chain(FONT_CANDIDATES.iter().map(PathBuf::from))
            .collect();
        for c in &candidates {
            if let Ok(bytes) = std::fs::read(c) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                    .map_err(|_| format!("{}: not a usable TrueType font", c.display()));
            }
        }
        Err(format!(
            "no TrueType font found (looked at $SAFEHRI_FONT and {}); install fonts-dejavu-core or set SAFEHRI_FONT",
            FONT_CANDIDATES.join(", ")
        ))
    })
    .clone()
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Draws every plot of `report` that it has data for into `dir` as SVG and
/// PNG (stems in [`STEMS`]); returns the files written.
pub fn write_plots(report: &Report, dir: &Path) -> Result<Vec<PathBuf>, String> {
    ensure_font()?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut written = Vec::new();
    for stem in STEMS {
        let Some(size) = plot_size(stem, report) else {
            continue;
        };
        let svg = dir.join(format!("{stem}.svg"));
        let png = dir.join(format!("{stem}.png"));
        {
            let root = SVGBackend::new(&svg, size).into_drawing_area();
            draw(stem, report, &root).map_err(|e| format!("{}: {e}", svg.display()))?;
            root.present()
                .map_err(|e| format!("{}: {e}", svg.display()))?;
        }
        {
            let root = BitMapBackend::new(&png, size).into_drawing_area();
            draw(stem, report, &root).map_err(|e| format!("{}: {e}", png.display()))?;
            root.present()
                .map_err(|e| format!("{}: {e}", png.display()))?;
        }
        written.push(svg);
        written.push(png);
    }
    Ok(written)
}

/// Contact events of all classes.
fn total(k: &ClassCounts) -> usize {
    k.robot_still + k.pfl_ok + k.pfl_violation
}

/// The body regions of the columns of `contacts_by_region`: the standard's
/// regions in [`BodyRegion`] order, then any other name found, by name.
fn regions(c: &ConditionMap) -> Vec<String> {
    let mut names: Vec<String> = [
        BodyRegion::Face,
        BodyRegion::Chest,
        BodyRegion::Pelvis,
        BodyRegion::UpperArm,
        BodyRegion::LowerArm,
        BodyRegion::Hand,
        BodyRegion::Thigh,
        BodyRegion::LowerLeg,
    ]
    .iter()
    .map(|r| r.as_str().to_string())
    .collect();
    let mut extra: Vec<String> =
        c.0.iter()
            .flat_map(|(_, s)| s.contacts_by_region.keys())
            .filter(|k| !names.contains(k))
            .cloned()
            .collect();
    extra.sort();
    extra.dedup();
    names.extend(extra);
    names
}

/// The size of plot `stem` in pixels, or `None` where the report has no
/// data for it.
fn plot_size(stem: &str, report: &Report) -> Option<(u32, u32)> {
    let c = &report.conditions;
    let n = c.0.len() as u32;
    if n == 0 {
        return None;
    }
    match stem {
        "collision_rate" => Some((1000, 170 + 46 * n)),
        "clearance" => {
            c.0.iter()
                .any(|(_, s)| s.min_clearances_m.iter().any(|v| v.is_finite()))
                .then_some((1000, 170 + 36 * n))
        }
        "contacts_by_class" => {
            c.0.iter()
                .any(|(_, s)| total(&s.contacts_by_class) > 0)
                .then_some((1000, 170 + 36 * n))
        }
        "contacts_by_region" => {
            c.0.iter()
                .any(|(_, s)| s.contacts_by_region.values().any(|k| total(k) > 0))
                .then(|| (280 + 100 * regions(c).len() as u32, 190 + 32 * n))
        }
        "lambda_pareto" => report
            .sweep
            .as_ref()
            .is_some_and(|s| s.0.iter().any(|(k, _)| is_sweep_label(k)))
            .then_some((1200, 620)),
        _ => None,
    }
}

fn draw<DB: DrawingBackend>(
    stem: &str,
    report: &Report,
    root: &DrawingArea<DB, Shift>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    match stem {
        "collision_rate" => collision_rate(&report.conditions, root),
        "clearance" => clearance(&report.conditions, root),
        "contacts_by_class" => contacts_by_class(&report.conditions, root),
        "contacts_by_region" => contacts_by_region(&report.conditions, root),
        _ => match &report.sweep {
            Some(sweep) => pareto(sweep, root),
            None => Ok(()),
        },
    }
}

/// The distinct episodes a summary rests on (reports written before they
/// were counted: the episodes).
fn distinct(s: &ConditionSummary) -> usize {
    if s.distinct_episodes > 0 {
        s.distinct_episodes
    } else {
        s.episodes
    }
}

/// Whether the report classed its contacts (reports written before the
/// ISO/TS 15066 classes have contacts but no classes, and no unsafe-contact
/// rate to show).
fn classes_recorded(c: &ConditionMap) -> bool {
    c.0.iter()
        .all(|(_, s)| s.collisions == 0 || total(&s.contacts_by_class) > 0)
}

/// An axis number without a negative zero.
fn tick(v: f64, decimals: usize) -> String {
    let v = if v.abs() < 1e-9 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

/// Row labels: the condition and its distinct episodes.
fn row_labels(c: &ConditionMap) -> Vec<String> {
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

fn font(size: u32) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", size).into_font())
}

/// Pixels needed left of a chart for the widest of `labels`.
fn label_width<DB: DrawingBackend>(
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
enum Key {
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
fn header<DB: DrawingBackend>(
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
const ROW: i32 = 100;

/// Row `i` of `n` on a categorical y axis, the first row on top.
fn row_y(i: usize, n: usize) -> i32 {
    (n - 1 - i) as i32 * ROW
}

/// The categorical y axis of `n` rows, a key point at each row's centre.
fn rows(n: usize) -> WithKeyPoints<RangedCoordi32> {
    (-ROW / 2..n as i32 * ROW - ROW / 2).with_key_points((0..n as i32).map(|i| i * ROW).collect())
}

/// The label of the row at `y` (see [`row_y`]).
fn row_label(labels: &[String], y: i32) -> String {
    let n = labels.len() as i32;
    let i = n - 1 - (y as f64 / ROW as f64).round() as i32;
    usize::try_from(i)
        .ok()
        .and_then(|i| labels.get(i).cloned())
        .unwrap_or_default()
}

/// A horizontal Wilson interval whisker at height `y`.
fn whisker(lo: f64, hi: f64, y: i32, h: i32) -> [PathElement<(f64, i32)>; 3] {
    let style = BLACK.stroke_width(2);
    [
        PathElement::new(vec![(lo, y), (hi, y)], style),
        PathElement::new(vec![(lo, y - h), (lo, y + h)], style),
        PathElement::new(vec![(hi, y - h), (hi, y + h)], style),
    ]
}

fn collision_rate<DB: DrawingBackend>(c: &ConditionMap, root: &DrawingArea<DB, Shift>) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let n = c.0.len();
    let labels = row_labels(c);
    let classed = classes_recorded(c);
    let title = if classed {
        "Contact rates per condition (Wilson 95% intervals; n = distinct episodes)"
    } else {
        "Contact rate per condition (Wilson 95% intervals; this report has no contact classes)"
    };
    let mut keys = vec![(Key::Square(ANY), "any robot-human contact")];
    if classed {
        keys.insert(
            0,
            (
                Key::Square(UNSAFE),
                "unsafe contact (ISO/TS 15066 PFL violation)",
            ),
        );
    }
    let area = header(root, title, &keys)?;
    let mut chart = ChartBuilder::on(&area)
        .margin(12)
        .margin_right(24)
        .x_label_area_size(50)
        .y_label_area_size(label_width(root, &labels)?)
        .build_cartesian_2d(0f64..1.12f64, rows(n))?;
    chart
        .configure_mesh()
        .y_label_formatter(&|y| row_label(&labels, *y))
        .label_style(("sans-serif", 15))
        .x_label_formatter(&|v| tick(*v, 1))
        .x_max_light_lines(2)
        .x_desc(if c.0.iter().any(|(_, s)| s.distinct_episodes > 0) {
            "fraction of distinct episodes"
        } else {
            "fraction of episodes"
        })
        .disable_y_mesh()
        .draw()?;
    let bars = if classed {
        vec![(18, UNSAFE, true), (-18, ANY, false)]
    } else {
        vec![(0, ANY, false)]
    };
    for (dy, colour, is_unsafe) in bars {
        let rate = |s: &ConditionSummary| {
            if is_unsafe {
                (s.unsafe_contact_rate, s.unsafe_contact_rate_ci95)
            } else {
                (s.collision_rate, s.collision_rate_ci95)
            }
        };
        chart.draw_series(c.0.iter().enumerate().map(|(i, (_, s))| {
            let y = row_y(i, n) + dy;
            Rectangle::new([(0.0, y - 16), (rate(s).0, y + 16)], colour.filled())
        }))?;
        for (i, (_, s)) in c.0.iter().enumerate() {
            let (r, ci) = rate(s);
            let y = row_y(i, n) + dy;
            chart.draw_series(whisker(ci.lower, ci.upper, y, 10))?;
            chart.draw_series(std::iter::once(Text::new(
                format!("{r:.2}"),
                (ci.upper.max(r) + 0.01, y),
                font(13).pos(Pos::new(HPos::Left, VPos::Center)),
            )))?;
        }
    }
    Ok(())
}

fn clearance<DB: DrawingBackend>(c: &ConditionMap, root: &DrawingArea<DB, Shift>) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let n = c.0.len();
    let labels = row_labels(c);
    let all: Vec<f64> =
        c.0.iter()
            .flat_map(|(_, s)| s.min_clearances_m.iter().copied())
            .filter(|v| v.is_finite())
            .collect();
    let lo = all.iter().copied().fold(0.0f64, f64::min) - 0.05;
    let hi = all.iter().copied().fold(0.1f64, f64::max) + 0.05;
    let area = header(
        root,
        "Minimum robot-human clearance per episode (n = distinct episodes)",
        &[
            (Key::Dot(ANY), "one episode"),
            (Key::Line(BLACK), "median"),
            (Key::Line(UNSAFE), "0 m (below: contact)"),
        ],
    )?;
    let mut chart = ChartBuilder::on(&area)
        .margin(12)
        .margin_right(24)
        .x_label_area_size(50)
        .y_label_area_size(label_width(root, &labels)?)
        .build_cartesian_2d(lo..hi, rows(n))?;
    chart
        .configure_mesh()
        .y_label_formatter(&|y| row_label(&labels, *y))
        .label_style(("sans-serif", 15))
        .x_label_formatter(&|v| tick(*v, 2))
        .x_max_light_lines(2)
        .x_desc("minimum clearance over the episode (m; below 0: contact)")
        .disable_y_mesh()
        .draw()?;
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(0.0, -ROW / 2), (0.0, n as i32 * ROW - ROW / 2)],
        UNSAFE.stroke_width(1),
    )))?;
    for (i, (_, s)) in c.0.iter().enumerate() {
        let y0 = row_y(i, n);
        let k = s.min_clearances_m.len().max(1) as f64;
        chart.draw_series(
            s.min_clearances_m
                .iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite())
                .map(|(j, &v)| {
                    // Spread the points vertically so that equal values stay visible.
                    let y = y0 + (60.0 * ((j as f64 + 0.5) / k - 0.5)).round() as i32;
                    Circle::new((v, y), 3, ANY.mix(0.55).filled())
                }),
        )?;
        let m = s.median_min_clearance_m;
        if m.is_finite() {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(m, y0 - 40), (m, y0 + 40)],
                BLACK.stroke_width(3),
            )))?;
        }
    }
    Ok(())
}

fn contacts_by_class<DB: DrawingBackend>(
    c: &ConditionMap,
    root: &DrawingArea<DB, Shift>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let n = c.0.len();
    let labels = row_labels(c);
    let most =
        c.0.iter()
            .map(|(_, s)| total(&s.contacts_by_class))
            .max()
            .unwrap_or(0)
            .max(1);
    let area = header(
        root,
        "Contact events by class per condition (all distinct episodes; n = distinct episodes)",
        &[
            (Key::Square(STILL), "robot still"),
            (Key::Square(PFL_OK), "moving, below permissible speed"),
            (Key::Square(UNSAFE), "PFL violation"),
        ],
    )?;
    let mut chart = ChartBuilder::on(&area)
        .margin(12)
        .margin_right(24)
        .x_label_area_size(50)
        .y_label_area_size(label_width(root, &labels)?)
        .build_cartesian_2d(0f64..(most as f64 * 1.3), rows(n))?;
    chart
        .configure_mesh()
        .y_label_formatter(&|y| row_label(&labels, *y))
        .label_style(("sans-serif", 15))
        .x_label_formatter(&|v| tick(*v, 0))
        .x_max_light_lines(2)
        .x_desc("contact events (label: still / ok / violation)")
        .disable_y_mesh()
        .draw()?;
    for (i, (_, s)) in c.0.iter().enumerate() {
        let y = row_y(i, n);
        let k = &s.contacts_by_class;
        let mut x = 0.0;
        for (count, colour) in [
            (k.robot_still, STILL),
            (k.pfl_ok, PFL_OK),
            (k.pfl_violation, UNSAFE),
        ] {
            let w = count as f64;
            if count > 0 {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x, y - 32), (x + w, y + 32)],
                    colour.filled(),
                )))?;
            }
            x += w;
        }
        chart.draw_series(std::iter::once(Text::new(
            format!("{} / {} / {}", k.robot_still, k.pfl_ok, k.pfl_violation),
            (x + most as f64 * 0.01, y),
            font(13).pos(Pos::new(HPos::Left, VPos::Center)),
        )))?;
    }
    Ok(())
}

fn contacts_by_region<DB: DrawingBackend>(
    c: &ConditionMap,
    root: &DrawingArea<DB, Shift>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let labels = row_labels(c);
    let regions = regions(c);
    let area = header(
        root,
        "Contact events by ISO/TS 15066 body region: PFL violations / contacts",
        &[
            (
                Key::Square(RGBColor(235, 235, 235)),
                "contacts, no violation",
            ),
            (Key::Square(UNSAFE), "darker: larger share of violations"),
            (Key::Square(WHITE), "blank: no contact"),
        ],
    )?;
    let (w, h) = area.dim_in_pixel();
    let left = label_width(root, &labels)? as i32 + 12;
    let top = 44;
    let cell_w = ((w as i32 - left - 16) / regions.len().max(1) as i32).max(40);
    let cell_h = ((h as i32 - top - 12) / labels.len().max(1) as i32).clamp(16, 40);
    let head = font(14).pos(Pos::new(HPos::Center, VPos::Bottom));
    for (j, r) in regions.iter().enumerate() {
        let x = left + j as i32 * cell_w + cell_w / 2;
        area.draw(&Text::new(r.replace('_', " "), (x, top - 8), head.clone()))?;
    }
    let row = font(15).pos(Pos::new(HPos::Right, VPos::Center));
    for (i, ((_, s), label)) in c.0.iter().zip(&labels).enumerate() {
        let y0 = top + i as i32 * cell_h;
        area.draw(&Text::new(
            label.clone(),
            (left - 10, y0 + cell_h / 2),
            row.clone(),
        ))?;
        for (j, r) in regions.iter().enumerate() {
            let x0 = left + j as i32 * cell_w;
            let k = s.contacts_by_region.get(r).cloned().unwrap_or_default();
            let t = total(&k);
            let share = if t > 0 {
                k.pfl_violation as f64 / t as f64
            } else {
                0.0
            };
            let fill: RGBAColor = if t == 0 {
                WHITE.to_rgba()
            } else if k.pfl_violation == 0 {
                RGBColor(235, 235, 235).to_rgba()
            } else {
                UNSAFE.mix(0.2 + 0.8 * share)
            };
            let rect = [(x0, y0), (x0 + cell_w, y0 + cell_h)];
            area.draw(&Rectangle::new(rect, fill.filled()))?;
            area.draw(&Rectangle::new(
                rect,
                RGBColor(190, 190, 190).stroke_width(1),
            ))?;
            if t > 0 {
                let ink: &RGBColor = if share > 0.55 { &WHITE } else { &BLACK };
                area.draw(&Text::new(
                    format!("{}/{t}", k.pfl_violation),
                    (x0 + cell_w / 2, y0 + cell_h / 2),
                    font(14)
                        .color(ink)
                        .pos(Pos::new(HPos::Center, VPos::Center)),
                ))?;
            }
        }
    }
    Ok(())
}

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

fn pareto<DB: DrawingBackend>(sweep: &ConditionMap, root: &DrawingArea<DB, Shift>) -> DrawResult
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
