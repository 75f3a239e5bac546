//! Figures of `cpr-bag plot`, each as PNG and SVG in the output directory:
//!
//! | file | what |
//! | --- | --- |
//! | `tracking_error.*` | joint position tracking errors over time (min/max envelope per joint; the paper's Fig. 9) |
//! | `depth.*` | platform depth below the locked start over time, with the 50–60 mm guideline band |
//! | `rate.*` | compression rate of every stroke, with the 100–120 /min band |
//! | `latency.*` | histogram of the recorder-observed lag (controller_state log time − stamp) |
//! | `depth_per_stroke.*` | one point per stroke: its depth, with the 50–60 mm band |
//! | `rate_per_stroke.*` | one point per stroke with a period: its rate, with the 100–120 /min band |
//! | `stroke_overlay.*` | every stroke's depth over its cycle, aligned at the stroke's start |
//! | `latency_log.*` | the recorder-observed lag on logarithmic axes, its p50 and p99 marked (and the bridge's loop latency p50/p99 when the bag has them) |
//! | `robot.*` | the robot at the top and the bottom of the stroke of median depth, side (x–z) and top (x–y) views, from forward kinematics of the measured joints |
//!
//! The data of every figure is computed in [`crate::series`] and [`crate::analysis`]; this
//! module only draws it.
//!
//! Text needs a TrueType font: `$CPR_BAG_FONT`, else DejaVu Sans (`fonts-dejavu-core`) or
//! Liberation Sans; without one (or with `CPR_BAG_FONT=none`) the figures have no text.

use crate::analysis::{PlotData, RobotFigure, DEPTH_RANGE, RATE_RANGE};
use crate::series::{RobotDrawing, StrokePoint};
use crate::stats::LogHistogram;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

type Res = Result<(), String>;
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

const SIZE: (u32, u32) = (1000, 560);
const JOINT_COLOURS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
];

struct Frame<'a> {
    title: &'a str,
    x_desc: &'a str,
    y_desc: &'a str,
    x: (f64, f64),
    y: (f64, f64),
}

fn chart<DB: DrawingBackend + 'static>(
    root: &DrawingArea<DB, Shift>,
    frame: &Frame,
    body: impl FnOnce(&mut Chart<DB>, bool) -> Res,
) -> Res
where
    DB::ErrorType: 'static,
{
    let text = cpr_plot::font_available("CPR_BAG_FONT", "cpr-bag");
    let mut builder = ChartBuilder::on(root);
    builder.margin(15);
    if text {
        builder
            .caption(frame.title, ("sans-serif", 20))
            .x_label_area_size(45)
            .y_label_area_size(80);
    }
    let (x0, x1) = widen(frame.x);
    let (y0, y1) = widen(frame.y);
    let mut c = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?;
    if text {
        let integer_y = frame.y.1 - frame.y.0 >= 100.0;
        let fmt_y = move |v: &f64| {
            if integer_y {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            }
        };
        // Stroke numbers are whole numbers; other axes get the digits their span needs.
        let digits = if frame.x_desc == STROKE_AXIS {
            0
        } else {
            (1.0 - (x1 - x0).log10().floor()).clamp(0.0, 6.0) as usize
        };
        let fmt_x = move |v: &f64| format!("{v:.digits$}");
        c.configure_mesh()
            .x_desc(frame.x_desc)
            .y_desc(frame.y_desc)
            .x_label_formatter(&fmt_x)
            .y_label_formatter(&fmt_y)
            .light_line_style(WHITE.mix(0.0))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
    } else {
        c.configure_mesh()
            .x_labels(0)
            .y_labels(0)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
    }
    body(&mut c, text)
}

/// A non-empty, finite range.
fn widen((a, b): (f64, f64)) -> (f64, f64) {
    if !(a.is_finite() && b.is_finite()) {
        return (0.0, 1.0);
    }
    if b - a > 1e-12 {
        (a, b)
    } else {
        (a - 0.5, b + 0.5)
    }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
}

/// Writes `<dir>/<name>.png` and `.svg`; returns both paths.
fn both(
    dir: &Path,
    name: &str,
    draw_png: impl Fn(&DrawingArea<BitMapBackend<'static>, Shift>) -> Res,
    draw_svg: impl Fn(&DrawingArea<SVGBackend<'static>, Shift>) -> Res,
) -> Result<Vec<PathBuf>, String> {
    // plotters' legends want 'static backends, which borrow their paths: a few leaked
    // paths per run of a command-line tool are harmless.
    let png: &'static Path = Box::leak(dir.join(format!("{name}.png")).into_boxed_path());
    let svg: &'static Path = Box::leak(dir.join(format!("{name}.svg")).into_boxed_path());
    {
        let root = BitMapBackend::new(png, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw_png(&root)?;
        root.present()
            .map_err(|e| format!("{}: {e}", png.display()))?;
    }
    {
        let root = SVGBackend::new(svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw_svg(&root)?;
        root.present()
            .map_err(|e| format!("{}: {e}", svg.display()))?;
    }
    Ok(vec![png.to_path_buf(), svg.to_path_buf()])
}

fn tracking<DB: DrawingBackend + 'static>(root: &DrawingArea<DB, Shift>, d: &PlotData) -> Res
where
    DB::ErrorType: 'static,
{
    let pts = &d.tracking_error;
    let x = range(pts.iter().map(|p| p.0));
    let y = range(
        pts.iter()
            .flat_map(|p| p.1.iter().flat_map(|m| [m.0 * 1e3, m.1 * 1e3])),
    );
    let frame = Frame {
        title: "Joint tracking errors θd − θ",
        x_desc: "time since bag start (s)",
        y_desc: "position error (mrad)",
        x,
        y,
    };
    chart(root, &frame, |c, text| {
        for (j, &colour) in JOINT_COLOURS.iter().enumerate() {
            let upper: Vec<(f64, f64)> = pts
                .iter()
                .map(|p| (p.0, p.1[j].1 * 1e3))
                .filter(|p| p.1.is_finite())
                .collect();
            let lower: Vec<(f64, f64)> = pts
                .iter()
                .map(|p| (p.0, p.1[j].0 * 1e3))
                .filter(|p| p.1.is_finite())
                .collect();
            let series = c
                .draw_series(LineSeries::new(upper, colour.stroke_width(1)))
                .map_err(err)?;
            if text {
                series
                    .label(format!("screw_{}", j + 1))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
            }
            c.draw_series(LineSeries::new(lower, colour.stroke_width(1)))
                .map_err(err)?;
        }
        if text && !pts.is_empty() {
            c.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    })
}

fn depth<DB: DrawingBackend + 'static>(root: &DrawingArea<DB, Shift>, d: &PlotData) -> Res
where
    DB::ErrorType: 'static,
{
    let pts = &d.depth;
    let x = range(pts.iter().map(|p| p.0));
    let (lo, hi) = range(pts.iter().flat_map(|p| [p.1[0].0 * 1e3, p.1[0].1 * 1e3]));
    let y = (lo.min(-5.0), hi.max(DEPTH_RANGE.1 * 1e3 + 5.0));
    let frame = Frame {
        title: "Platform depth below the start position",
        x_desc: "time since bag start (s)",
        y_desc: "depth (mm)",
        x,
        y,
    };
    chart(root, &frame, |c, _| {
        let (x0, x1) = widen(x);
        c.draw_series(std::iter::once(Rectangle::new(
            [(x0, DEPTH_RANGE.0 * 1e3), (x1, DEPTH_RANGE.1 * 1e3)],
            RGBColor(44, 160, 44).mix(0.2).filled(),
        )))
        .map_err(err)?;
        let colour = RGBColor(31, 119, 180);
        // Each bin as a vertical bar from its shallowest to its deepest sample.
        c.draw_series(
            pts.iter().map(|p| {
                PathElement::new(vec![(p.0, p.1[0].0 * 1e3), (p.0, p.1[0].1 * 1e3)], colour)
            }),
        )
        .map_err(err)?;
        Ok(())
    })
}

fn rate<DB: DrawingBackend + 'static>(root: &DrawingArea<DB, Shift>, d: &PlotData) -> Res
where
    DB::ErrorType: 'static,
{
    let pts: Vec<(f64, f64)> = d
        .strokes
        .iter()
        .filter_map(|s| s.period.map(|p| (s.onset, 60.0 / p)))
        .collect();
    let x = range(pts.iter().map(|p| p.0));
    let (lo, hi) = range(pts.iter().map(|p| p.1));
    let y = (lo.min(RATE_RANGE.0 - 10.0), hi.max(RATE_RANGE.1 + 10.0));
    let frame = Frame {
        title: "Compression rate per stroke",
        x_desc: "time since bag start (s)",
        y_desc: "rate (1/min)",
        x,
        y,
    };
    chart(root, &frame, |c, _| {
        let (x0, x1) = widen(x);
        c.draw_series(std::iter::once(Rectangle::new(
            [(x0, RATE_RANGE.0), (x1, RATE_RANGE.1)],
            RGBColor(44, 160, 44).mix(0.2).filled(),
        )))
        .map_err(err)?;
        c.draw_series(
            pts.iter()
                .map(|&p| Circle::new(p, 2, RGBColor(31, 119, 180).filled())),
        )
        .map_err(err)?;
        Ok(())
    })
}

fn latency<DB: DrawingBackend + 'static>(root: &DrawingArea<DB, Shift>, d: &PlotData) -> Res
where
    DB::ErrorType: 'static,
{
    let h = &d.latency;
    // Up to the last filled bin, merged into at most 200 bars (ms).
    let last = h
        .counts
        .iter()
        .rposition(|&c| c > 0)
        .map(|i| i + 1)
        .unwrap_or(1);
    let group = last.div_ceil(200).max(1);
    let bars: Vec<(f64, f64, u64)> = h.counts[..last]
        .chunks(group)
        .enumerate()
        .map(|(k, c)| {
            let a = h.lo + (k * group) as f64 * h.width;
            (a * 1e3, (a + group as f64 * h.width) * 1e3, c.iter().sum())
        })
        .collect();
    let x = (h.lo * 1e3, bars.last().map(|b| b.1).unwrap_or(1.0));
    let ymax = bars.iter().map(|b| b.2).max().unwrap_or(1).max(1) as f64;
    let title = if h.over > 0 || h.under > 0 {
        format!(
            "Recorder-observed lag ({} below 0, {} above 100 ms not shown)",
            h.under, h.over
        )
    } else {
        "Recorder-observed lag (controller_state log time − joint state stamp)".to_string()
    };
    let frame = Frame {
        title: &title,
        x_desc: "latency (ms)",
        y_desc: "cycles",
        x,
        y: (0.0, ymax * 1.05),
    };
    chart(root, &frame, |c, _| {
        c.draw_series(bars.iter().map(|b| {
            Rectangle::new(
                [(b.0, 0.0), (b.1, b.2 as f64)],
                RGBColor(31, 119, 180).filled(),
            )
        }))
        .map_err(err)?;
        Ok(())
    })
}

const STROKE_AXIS: &str = "stroke number";
const BLUE: RGBColor = RGBColor(31, 119, 180);
const RED: RGBColor = RGBColor(214, 39, 40);
const BAND: RGBColor = RGBColor(44, 160, 44);

/// One point per stroke against a shaded guideline band.
fn per_stroke<DB: DrawingBackend + 'static>(
    root: &DrawingArea<DB, Shift>,
    pts: &[StrokePoint],
    scale: f64,
    band: (f64, f64),
    title: &str,
    y_desc: &str,
) -> Res
where
    DB::ErrorType: 'static,
{
    let x = (
        0.0,
        pts.last().map(|p| p.number as f64 + 1.0).unwrap_or(1.0),
    );
    let (lo, hi) = range(pts.iter().map(|p| p.value * scale));
    let margin = 0.5 * (band.1 - band.0);
    let y = (lo.min(band.0 - margin), hi.max(band.1 + margin));
    let frame = Frame {
        title,
        x_desc: STROKE_AXIS,
        y_desc,
        x,
        y,
    };
    chart(root, &frame, |c, _| {
        let (x0, x1) = widen(x);
        c.draw_series(std::iter::once(Rectangle::new(
            [(x0, band.0), (x1, band.1)],
            BAND.mix(0.2).filled(),
        )))
        .map_err(err)?;
        c.draw_series(pts.iter().map(|p| {
            let v = p.value * scale;
            let inside = v >= band.0 - 1e-9 && v <= band.1 + 1e-9;
            let colour = if inside { BLUE } else { RED };
            Circle::new((p.number as f64, v), 3, colour.filled())
        }))
        .map_err(err)?;
        Ok(())
    })
}

fn depth_per_stroke<DB: DrawingBackend + 'static>(
    root: &DrawingArea<DB, Shift>,
    d: &PlotData,
) -> Res
where
    DB::ErrorType: 'static,
{
    let title = format!("Depth of each of {} strokes", d.depth_per_stroke.len());
    let band = (DEPTH_RANGE.0 * 1e3, DEPTH_RANGE.1 * 1e3);
    per_stroke(root, &d.depth_per_stroke, 1e3, band, &title, "depth (mm)")
}

fn rate_per_stroke<DB: DrawingBackend + 'static>(root: &DrawingArea<DB, Shift>, d: &PlotData) -> Res
where
    DB::ErrorType: 'static,
{
    let title = format!(
        "Rate of each of {} strokes with a period",
        d.rate_per_stroke.len()
    );
    per_stroke(
        root,
        &d.rate_per_stroke,
        1.0,
        RATE_RANGE,
        &title,
        "rate (1/min)",
    )
}

fn overlay<DB: DrawingBackend + 'static>(root: &DrawingArea<DB, Shift>, d: &PlotData) -> Res
where
    DB::ErrorType: 'static,
{
    let x = (
        0.0,
        range(d.traces.iter().flat_map(|t| t.points.iter().map(|p| p.0))).1,
    );
    let (lo, hi) = range(
        d.traces
            .iter()
            .flat_map(|t| t.points.iter().map(|p| p.1 * 1e3)),
    );
    let y = (lo.min(-5.0), hi.max(DEPTH_RANGE.1 * 1e3 + 5.0));
    let title = format!(
        "Depth over one cycle, {} strokes aligned at their start",
        d.traces.len()
    );
    let frame = Frame {
        title: &title,
        x_desc: "time since the stroke's start (s)",
        y_desc: "depth below the stroke's start (mm)",
        x,
        y,
    };
    chart(root, &frame, |c, _| {
        let (x0, x1) = widen(x);
        c.draw_series(std::iter::once(Rectangle::new(
            [(x0, DEPTH_RANGE.0 * 1e3), (x1, DEPTH_RANGE.1 * 1e3)],
            BAND.mix(0.2).filled(),
        )))
        .map_err(err)?;
        // Depth grows downwards on the chest; drawn as positive values here like depth.png.
        let alpha = (8.0 / (d.traces.len().max(1) as f64)).clamp(0.05, 0.8);
        for t in &d.traces {
            c.draw_series(LineSeries::new(
                t.points.iter().map(|p| (p.0, p.1 * 1e3)),
                BLUE.mix(alpha).stroke_width(1),
            ))
            .map_err(err)?;
        }
        Ok(())
    })
}

/// The lag histogram on logarithmic axes (µs × cycles), with the p50/p99 lines.
fn latency_log<DB: DrawingBackend + 'static>(root: &DrawingArea<DB, Shift>, d: &PlotData) -> Res
where
    DB::ErrorType: 'static,
{
    let h: &LogHistogram = &d.latency_log;
    let filled: Vec<usize> = (0..h.counts.len()).filter(|&i| h.counts[i] > 0).collect();
    let (first, last) = match (filled.first(), filled.last()) {
        (Some(&a), Some(&b)) => (a, b),
        _ => (0, h.counts.len().min(60).saturating_sub(1)),
    };
    let us = |s: f64| s * 1e6;
    let mut x0 = us(h.edges(first.saturating_sub(2)).0);
    let mut x1 = us(h.edges((last + 2).min(h.counts.len() - 1)).1);
    for m in [
        d.recorder_lag_markers.p50,
        d.recorder_lag_markers.p99,
        d.loop_latency_markers.p50,
        d.loop_latency_markers.p99,
    ]
    .into_iter()
    .flatten()
    .filter(|m| *m > 0.0)
    {
        x0 = x0.min(us(m) / 1.5);
        x1 = x1.max(us(m) * 1.5);
    }
    // Whole decades, so that the logarithmic axis has labelled ticks.
    let x0 = 10f64.powf(x0.log10().floor());
    let x1 = 10f64.powf(x1.log10().ceil());
    let ymax = h.counts.iter().copied().max().unwrap_or(1).max(1) as f64;
    let ymax = 10f64.powf(ymax.log10().ceil() + 0.3);
    let text = cpr_plot::font_available("CPR_BAG_FONT", "cpr-bag");
    let mut builder = ChartBuilder::on(root);
    builder.margin(15);
    if text {
        builder
            .caption(
                "Recorder-observed lag, logarithmic axes (p50 and p99 marked)",
                ("sans-serif", 20),
            )
            .x_label_area_size(45)
            .y_label_area_size(80);
    }
    let mut c = builder
        .build_cartesian_2d((x0..x1).log_scale(), (0.5..ymax).log_scale())
        .map_err(err)?;
    if text {
        c.configure_mesh()
            .x_desc("lag (µs)")
            .y_desc("cycles")
            .x_label_formatter(&|v| format!("{v}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .light_line_style(WHITE.mix(0.0))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
    } else {
        c.configure_mesh()
            .x_labels(0)
            .y_labels(0)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
    }
    c.draw_series(filled.iter().map(|&i| {
        let (a, b) = h.edges(i);
        Rectangle::new([(us(a), 0.5), (us(b), h.counts[i] as f64)], BLUE.filled())
    }))
    .map_err(err)?;
    let marks = [
        (d.recorder_lag_markers.p50, "recorder lag p50", BLACK, false),
        (d.recorder_lag_markers.p99, "recorder lag p99", RED, false),
        (
            d.loop_latency_markers.p50,
            "bridge loop latency p50",
            BLACK,
            true,
        ),
        (
            d.loop_latency_markers.p99,
            "bridge loop latency p99",
            RED,
            true,
        ),
    ];
    for (value, label, colour, dashed) in marks {
        let Some(v) = value.filter(|v| *v > 0.0) else {
            continue;
        };
        let x = us(v);
        let style = colour.stroke_width(2);
        let series = if dashed {
            c.draw_series(DashedLineSeries::new(
                vec![(x, 0.5), (x, ymax)],
                6,
                4,
                style,
            ))
            .map_err(err)?
        } else {
            c.draw_series(LineSeries::new(vec![(x, 0.5), (x, ymax)], style))
                .map_err(err)?
        };
        if text {
            series
                .label(format!("{label} {x:.0} µs"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
    }
    if text {
        c.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Side (x–z) and top (x–y) views of the robot at a typical stroke's top and bottom.
fn robot<DB: DrawingBackend + 'static>(root: &DrawingArea<DB, Shift>, d: &PlotData) -> Res
where
    DB::ErrorType: 'static,
{
    let text = cpr_plot::font_available("CPR_BAG_FONT", "cpr-bag");
    let f: &RobotFigure = match &d.robot {
        Ok(f) => f,
        Err(why) => {
            if text {
                root.draw(&Text::new(
                    format!("No robot picture: {why}"),
                    (40, 40),
                    ("sans-serif", 20),
                ))
                .map_err(err)?;
            }
            return Ok(());
        }
    };
    let (left, right) = root.split_horizontally(SIZE.0 / 2);
    // Side view: x horizontal, z up; top view: x horizontal, y up.
    let views: [(&DrawingArea<DB, Shift>, &str, usize); 2] = [
        (&left, "Side view (x–z, m)", 2),
        (&right, "Top view (x–y, m)", 1),
    ];
    for (area, title, axis) in views {
        let proj = move |v: &nalgebra::Vector3<f64>| (v.x, v[axis]);
        let all = |r: &RobotDrawing| {
            let mut v = vec![r.platform];
            v.extend(r.rail_origins);
            v.extend(r.nuts);
            v.extend(r.platform_joints);
            for (a, b) in r.rails {
                v.push(a);
                v.push(b);
            }
            v
        };
        let pts: Vec<(f64, f64)> = all(&f.top)
            .iter()
            .chain(&all(&f.bottom))
            .map(proj)
            .collect();
        let (x0, x1) = range(pts.iter().map(|p| p.0));
        let (y0, y1) = range(pts.iter().map(|p| p.1));
        // Equal scales: the same span on both axes (the panel is about square).
        let span = (x1 - x0).max(y1 - y0) * 1.1;
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let mut builder = ChartBuilder::on(area);
        builder.margin(15);
        if text {
            builder
                .caption(title, ("sans-serif", 18))
                .x_label_area_size(35)
                .y_label_area_size(55);
        }
        let mut c = builder
            .build_cartesian_2d(
                cx - span / 2.0..cx + span / 2.0,
                cy - span / 2.0..cy + span / 2.0,
            )
            .map_err(err)?;
        if text {
            c.configure_mesh()
                .light_line_style(WHITE.mix(0.0))
                .label_style(("sans-serif", 12))
                .x_label_formatter(&|v| format!("{v:.2}"))
                .y_label_formatter(&|v| format!("{v:.2}"))
                .draw()
                .map_err(err)?;
        }
        // Base triangle and rails (the same in both poses).
        let base: Vec<(f64, f64)> = f
            .top
            .rail_origins
            .iter()
            .chain(std::iter::once(&f.top.rail_origins[0]))
            .map(proj)
            .collect();
        c.draw_series(std::iter::once(PathElement::new(
            base,
            BLACK.stroke_width(1),
        )))
        .map_err(err)?;
        c.draw_series(f.top.rails.iter().map(|(a, b)| {
            PathElement::new(
                vec![proj(a), proj(b)],
                RGBColor(120, 120, 120).stroke_width(4),
            )
        }))
        .map_err(err)?;
        let poses = [
            (&f.top, BLUE, "top of the stroke"),
            (&f.bottom, RED, "bottom of the stroke"),
        ];
        for (r, colour, label) in poses {
            c.draw_series((0..3).map(|i| {
                PathElement::new(
                    vec![proj(&r.nuts[i]), proj(&r.platform_joints[i])],
                    colour.stroke_width(2),
                )
            }))
            .map_err(err)?;
            let tri: Vec<(f64, f64)> = r.platform_joints.iter().map(proj).collect();
            c.draw_series(std::iter::once(Polygon::new(tri, colour.mix(0.4).filled())))
                .map_err(err)?;
            c.draw_series(r.nuts.iter().map(|n| {
                let (x, y) = proj(n);
                let h = span * 0.012;
                Rectangle::new([(x - h, y - h), (x + h, y + h)], colour.filled())
            }))
            .map_err(err)?;
            let s = c
                .draw_series(std::iter::once(Circle::new(
                    proj(&r.platform),
                    4,
                    colour.filled(),
                )))
                .map_err(err)?;
            if text && axis == 2 {
                let z = r.platform.z;
                s.label(format!("{label}: platform z = {:.1} mm", z * 1e3))
                    .legend(move |(x, y)| Circle::new((x + 10, y), 4, colour.filled()));
            }
        }
        if text && axis == 2 {
            c.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 12))
                .draw()
                .map_err(err)?;
        }
    }
    Ok(())
}

/// Draws the figures into `dir` (created if missing); returns the files written.
pub fn write_all(dir: &Path, d: &PlotData) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    let mut out = Vec::new();
    out.extend(both(
        dir,
        "tracking_error",
        |r| tracking(r, d),
        |r| tracking(r, d),
    )?);
    out.extend(both(dir, "depth", |r| depth(r, d), |r| depth(r, d))?);
    out.extend(both(dir, "rate", |r| rate(r, d), |r| rate(r, d))?);
    out.extend(both(dir, "latency", |r| latency(r, d), |r| latency(r, d))?);
    out.extend(both(
        dir,
        "depth_per_stroke",
        |r| depth_per_stroke(r, d),
        |r| depth_per_stroke(r, d),
    )?);
    out.extend(both(
        dir,
        "rate_per_stroke",
        |r| rate_per_stroke(r, d),
        |r| rate_per_stroke(r, d),
    )?);
    out.extend(both(
        dir,
        "stroke_overlay",
        |r| overlay(r, d),
        |r| overlay(r, d),
    )?);
    out.extend(both(
        dir,
        "latency_log",
        |r| latency_log(r, d),
        |r| latency_log(r, d),
    )?);
    out.extend(both(dir, "robot", |r| robot(r, d), |r| robot(r, d))?);
    Ok(out)
}
