//! Figures of `cpr-bag plot`, each as PNG and SVG in the output directory:
//!
//! | file | what |
//! | --- | --- |
//! | `tracking_error.*` | joint position tracking errors over time (min/max envelope per joint; the paper's Fig. 9) |
//! | `depth.*` | platform depth below the locked start over time, with the 50–60 mm guideline band |
//! | `rate.*` | compression rate of every stroke, with the 100–120 /min band |
//! | `latency.*` | histogram of the loop latency (controller_state log time − stamp) |
//!
//! Text needs a TrueType font: `$CPR_BAG_FONT`, else DejaVu Sans (`fonts-dejavu-core`) or
//! Liberation Sans; without one (or with `CPR_BAG_FONT=none`) the figures have no text.

use crate::analysis::{PlotData, DEPTH_RANGE, RATE_RANGE};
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
        c.configure_mesh()
            .x_desc(frame.x_desc)
            .y_desc(frame.y_desc)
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
            "Loop latency ({} below 0, {} above 100 ms not shown)",
            h.under, h.over
        )
    } else {
        "Loop latency (controller_state log time − measurement stamp)".to_string()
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

/// Draws the four figures into `dir` (created if missing); returns the files written.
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
    Ok(out)
}
