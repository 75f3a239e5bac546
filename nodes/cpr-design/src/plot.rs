//! Figures of `cpr-design workspace --plot DIR`, each as PNG and SVG:
//!
//! | file | paper |
//! | --- | --- |
//! | `sections.*` | Fig. 4b: cross-sections of the reachable workspace at several heights |
//! | `top_view.*` | Fig. 4c: top view (projection on x–y), with the usable cylinder's circle |
//! | `xz_section.*` | Fig. 5b: x–z section (y = 0) with the usable cylinder (eq 18 and search) |
//! | `mu_<kind>_<z>mm.*` | μ maps on planes (sections, usable top and bottom) |
//!
//! Text needs a TrueType font: `$CPR_DESIGN_FONT`, else DejaVu Sans (Debian package
//! `fonts-dejavu-core`) or Liberation Sans. Without one (or with `CPR_DESIGN_FONT=none`) the
//! figures are drawn without text (a warning says so); the JSON output has all the numbers.

use crate::workspace::{MuMap, WorkspaceAnalysis};
use cpr_model::workspace::column_intervals;
use cpr_model::RobotModel;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

type Res = Result<(), String>;

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Draws one figure into PNG and SVG files `<dir>/<name>.png|svg`.
fn both(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    draw: impl Fn(&DrawingArea<BitMapBackend<'static>, Shift>) -> Res,
    draw_svg: impl Fn(&DrawingArea<SVGBackend<'static>, Shift>) -> Res,
) -> Res {
    // The backends borrow their paths; plotters' legends want 'static backends. A few
    // leaked paths per run of a command-line tool are harmless.
    let png: &'static Path = Box::leak(dir.join(format!("{name}.png")).into_boxed_path());
    let svg: &'static Path = Box::leak(dir.join(format!("{name}.svg")).into_boxed_path());
    {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw(&root)?;
        root.present().map_err(err)?;
    }
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw_svg(&root)?;
        root.present().map_err(err)?;
    }
    Ok(())
}

/// A colour for t ∈ [0, 1] (viridis-like, five stops).
pub fn colour(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Series colours for the sections.
fn palette(i: usize, n: usize) -> RGBColor {
    colour(if n > 1 {
        i as f64 / (n - 1) as f64 * 0.9
    } else {
        0.0
    })
}

const MM: f64 = 1e3;

struct Frame<'a> {
    title: &'a str,
    x_desc: &'a str,
    y_desc: &'a str,
    x: (f64, f64),
    y: (f64, f64),
}

/// A chart with axes (and text when a font is available); `body` draws into it.
fn chart<DB: DrawingBackend + 'static>(
    root: &DrawingArea<DB, Shift>,
    frame: &Frame,
    body: impl FnOnce(
        &mut ChartContext<
            DB,
            Cartesian2d<
                plotters::coord::types::RangedCoordf64,
                plotters::coord::types::RangedCoordf64,
            >,
        >,
        bool,
    ) -> Res,
) -> Res
where
    DB::ErrorType: 'static,
{
    let text = cpr_plot::font_available("CPR_DESIGN_FONT", "cpr-design");
    let mut builder = ChartBuilder::on(root);
    builder.margin(15);
    if text {
        builder
            .caption(frame.title, ("sans-serif", 20))
            .x_label_area_size(45)
            .y_label_area_size(60);
    }
    let mut c = builder
        .build_cartesian_2d(frame.x.0..frame.x.1, frame.y.0..frame.y.1)
        .map_err(err)?;
    if text {
        c.configure_mesh()
            .x_desc(frame.x_desc)
            .y_desc(frame.y_desc)
            .light_line_style(WHITE)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
    } else {
        c.configure_mesh()
            .x_labels(0)
            .y_labels(0)
            .light_line_style(WHITE)
            .draw()
            .map_err(err)?;
    }
    body(&mut c, text)
}

fn square_range(analysis: &WorkspaceAnalysis) -> ((f64, f64), (f64, f64)) {
    let b = &analysis.reachable.bounds;
    let half = (b.max.x - b.min.x).max(b.max.y - b.min.y) / 2.0 * MM;
    let cx = (b.max.x + b.min.x) / 2.0 * MM;
    let cy = (b.max.y + b.min.y) / 2.0 * MM;
    ((cx - half, cx + half), (cy - half, cy + half))
}

fn circle_points(radius: f64) -> Vec<(f64, f64)> {
    (0..=180)
        .map(|k| {
            let t = 2.0 * std::f64::consts::PI * k as f64 / 180.0;
            (radius * t.cos() * MM, radius * t.sin() * MM)
        })
        .collect()
}

fn draw_sections<DB: DrawingBackend + 'static>(
    root: &DrawingArea<DB, Shift>,
    a: &WorkspaceAnalysis,
) -> Res
where
    DB::ErrorType: 'static,
{
    let (x, y) = square_range(a);
    let frame = Frame {
        title: "Reachable workspace: cross-sections (Fig. 4b)",
        x_desc: "x (mm)",
        y_desc: "y (mm)",
        x,
        y,
    };
    chart(root, &frame, |c, text| {
        let n = a.sections.len();
        for (i, (section, polygon)) in a.sections.iter().zip(&a.polygons).enumerate() {
            let col = palette(i, n);
            let series = match polygon {
                Some(p) => {
                    let mut pts: Vec<(f64, f64)> =
                        p.iter().map(|(x, y)| (x * MM, y * MM)).collect();
                    pts.push(pts[0]);
                    c.draw_series(LineSeries::new(pts, col.stroke_width(2)))
                        .map_err(err)?
                }
                None => {
                    // Not star-shaped about the axis: the reachable cells.
                    let k = section.cells_per_side;
                    let h = section.cell * MM / 2.0;
                    c.draw_series(
                        section
                            .reachable
                            .iter()
                            .enumerate()
                            .filter(|(_, r)| **r)
                            .map(|(j, _)| {
                                let cx = (section.origin.0 + section.cell * (j % k) as f64) * MM;
                                let cy = (section.origin.1 + section.cell * (j / k) as f64) * MM;
                                Rectangle::new(
                                    [(cx - h, cy - h), (cx + h, cy + h)],
                                    col.mix(0.25).filled(),
                                )
                            }),
                    )
                    .map_err(err)?
                }
            };
            if text {
                series
                    .label(format!(
                        "z = {:.1} mm, {:.1} cm²",
                        section.z * MM,
                        section.area * 1e4
                    ))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                    });
            }
        }
        if text {
            c.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    })
}

/// Reachable columns on a grid (top view): for each cell, whether any height is reachable.
fn top_view_cells(
    model: &RobotModel,
    a: &WorkspaceAnalysis,
    n: usize,
) -> (Vec<bool>, f64, (f64, f64)) {
    use rayon::prelude::*;
    let b = &a.reachable.bounds;
    let half = (b.max.x - b.min.x).max(b.max.y - b.min.y) / 2.0;
    let cx = (b.max.x + b.min.x) / 2.0;
    let cy = (b.max.y + b.min.y) / 2.0;
    let cell = 2.0 * half / n as f64;
    let origin = (cx - half + cell / 2.0, cy - half + cell / 2.0);
    let cells = (0..n * n)
        .into_par_iter()
        .map(|k| {
            let x = origin.0 + cell * (k % n) as f64;
            let y = origin.1 + cell * (k / n) as f64;
            !column_intervals(model, x, y, b.min.z, b.max.z, 120).is_empty()
        })
        .collect();
    (cells, cell, origin)
}

fn draw_top_view<DB: DrawingBackend + 'static>(
    root: &DrawingArea<DB, Shift>,
    a: &WorkspaceAnalysis,
    cells: &(Vec<bool>, f64, (f64, f64)),
) -> Res
where
    DB::ErrorType: 'static,
{
    let (x, y) = square_range(a);
    let frame = Frame {
        title: "Reachable workspace: top view (Fig. 4c)",
        x_desc: "x (mm)",
        y_desc: "y (mm)",
        x,
        y,
    };
    let (reachable, cell, origin) = cells;
    let n = (reachable.len() as f64).sqrt().round() as usize;
    chart(root, &frame, |c, text| {
        let h = cell * MM / 2.0;
        c.draw_series(
            reachable
                .iter()
                .enumerate()
                .filter(|(_, r)| **r)
                .map(|(j, _)| {
                    let cx = (origin.0 + cell * (j % n) as f64) * MM;
                    let cy = (origin.1 + cell * (j / n) as f64) * MM;
                    Rectangle::new(
                        [(cx - h, cy - h), (cx + h, cy + h)],
                        RGBColor(150, 180, 220).filled(),
                    )
                }),
        )
        .map_err(err)?;
        for (i, s) in a.polygons.iter().enumerate() {
            if let Some(p) = s {
                let mut pts: Vec<(f64, f64)> = p.iter().map(|(x, y)| (x * MM, y * MM)).collect();
                pts.push(pts[0]);
                c.draw_series(LineSeries::new(pts, palette(i, a.polygons.len()).mix(0.6)))
                    .map_err(err)?;
            }
        }
        let s = c
            .draw_series(LineSeries::new(
                circle_points(a.usable.radius),
                RED.stroke_width(3),
            ))
            .map_err(err)?;
        if text {
            s.label(format!(
                "usable cylinder R = {:.1} mm",
                a.usable.radius * MM
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(3)));
            c.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    })
}

/// The x–z section (y = 0) on a grid: (reachable cells, cell sizes, origin, counts).
struct XzGrid {
    reachable: Vec<bool>,
    nx: usize,
    nz: usize,
    dx: f64,
    dz: f64,
    x0: f64,
    z0: f64,
}

fn xz_grid(model: &RobotModel, a: &WorkspaceAnalysis) -> XzGrid {
    use rayon::prelude::*;
    let b = &a.reachable.bounds;
    let (nx, nz) = (200, 200);
    let dx = (b.max.x - b.min.x) / nx as f64;
    let dz = (b.max.z - b.min.z) / nz as f64;
    let (x0, z0) = (b.min.x + dx / 2.0, b.min.z + dz / 2.0);
    let reachable = (0..nx * nz)
        .into_par_iter()
        .map(|k| {
            let p =
                nalgebra::Vector3::new(x0 + dx * (k % nx) as f64, 0.0, z0 + dz * (k / nx) as f64);
            cpr_model::workspace::is_reachable(model, &p)
        })
        .collect();
    XzGrid {
        reachable,
        nx,
        nz,
        dx,
        dz,
        x0,
        z0,
    }
}

fn rectangle(c: &cpr_model::workspace::UsableCylinder) -> Vec<(f64, f64)> {
    let (r, t, b) = (c.radius * MM, c.z_top * MM, c.z_bottom * MM);
    vec![(-r, b), (r, b), (r, t), (-r, t), (-r, b)]
}

fn draw_xz<DB: DrawingBackend + 'static>(
    root: &DrawingArea<DB, Shift>,
    a: &WorkspaceAnalysis,
    g: &XzGrid,
) -> Res
where
    DB::ErrorType: 'static,
{
    let b = &a.reachable.bounds;
    let frame = Frame {
        title: "x-z section (y = 0) and usable cylinder (Fig. 5b)",
        x_desc: "x (mm)",
        y_desc: "z (mm)",
        x: (b.min.x * MM, b.max.x * MM),
        y: (b.min.z * MM, b.max.z * MM),
    };
    let _ = g.nz;
    chart(root, &frame, |c, text| {
        let (hx, hz) = (g.dx * MM / 2.0, g.dz * MM / 2.0);
        c.draw_series(
            g.reachable
                .iter()
                .enumerate()
                .filter(|(_, r)| **r)
                .map(|(k, _)| {
                    let x = (g.x0 + g.dx * (k % g.nx) as f64) * MM;
                    let z = (g.z0 + g.dz * (k / g.nx) as f64) * MM;
                    Rectangle::new(
                        [(x - hx, z - hz), (x + hx, z + hz)],
                        RGBColor(150, 180, 220).filled(),
                    )
                }),
        )
        .map_err(err)?;
        let eq18 = c
            .draw_series(LineSeries::new(rectangle(&a.usable), RED.stroke_width(3)))
            .map_err(err)?;
        if text {
            eq18.label(format!(
                "eq 18: R = {:.1} mm, H = {:.1} mm",
                a.usable.radius * MM,
                a.usable.height * MM
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(3)));
        }
        let search = c
            .draw_series(LineSeries::new(
                rectangle(&a.usable_search),
                BLACK.stroke_width(1),
            ))
            .map_err(err)?;
        if text {
            search
                .label(format!(
                    "search (both limits): R = {:.1} mm, H = {:.1} mm",
                    a.usable_search.radius * MM,
                    a.usable_search.height * MM
                ))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
            c.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    })
}

fn draw_mu<DB: DrawingBackend + 'static>(
    root: &DrawingArea<DB, Shift>,
    a: &WorkspaceAnalysis,
    map: &MuMap,
    range: (f64, f64),
) -> Res
where
    DB::ErrorType: 'static,
{
    let (x, y) = square_range(a);
    let title = format!(
        "conditioning index on the plane z = {:.1} mm ({})",
        map.z * MM,
        map.kind
    );
    let frame = Frame {
        title: &title,
        x_desc: "x (mm)",
        y_desc: "y (mm)",
        x,
        y,
    };
    let (lo, hi) = range;
    let scale = |m: f64| (m - lo) / (hi - lo).max(1e-12);
    chart(root, &frame, |c, text| {
        let n = map.cells_per_side;
        let h = map.cell * MM / 2.0;
        c.draw_series(
            map.mu
                .iter()
                .enumerate()
                .filter(|(_, m)| m.is_finite())
                .map(|(k, m)| {
                    let cx = (map.origin.0 + map.cell * (k % n) as f64) * MM;
                    let cy = (map.origin.1 + map.cell * (k / n) as f64) * MM;
                    Rectangle::new(
                        [(cx - h, cy - h), (cx + h, cy + h)],
                        colour(scale(*m)).filled(),
                    )
                }),
        )
        .map_err(err)?;
        c.draw_series(LineSeries::new(
            circle_points(a.usable.radius),
            RED.stroke_width(2),
        ))
        .map_err(err)?;
        if text {
            // Colour bar as a legend: five swatches.
            for k in 0..5 {
                let v = lo + (hi - lo) * k as f64 / 4.0;
                let col = colour(k as f64 / 4.0);
                c.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .map_err(err)?
                    .label(format!("mu = {v:.3}"))
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 18, y + 5)], col.filled())
                    });
            }
            c.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    })
}

/// Writes all workspace figures into `dir` (created if needed).
pub fn workspace_figures(model: &RobotModel, analysis: &WorkspaceAnalysis, dir: &Path) -> Res {
    std::fs::create_dir_all(dir).map_err(err)?;
    let size = (900, 800);
    both(
        dir,
        "sections",
        size,
        |r| draw_sections(r, analysis),
        |r| draw_sections(r, analysis),
    )?;
    let cells = top_view_cells(model, analysis, 120);
    both(
        dir,
        "top_view",
        size,
        |r| draw_top_view(r, analysis, &cells),
        |r| draw_top_view(r, analysis, &cells),
    )?;
    let xz = xz_grid(model, analysis);
    both(
        dir,
        "xz_section",
        (900, 800),
        |r| draw_xz(r, analysis, &xz),
        |r| draw_xz(r, analysis, &xz),
    )?;
    // One colour scale for all μ maps, so that planes compare.
    let (lo, hi) = analysis
        .mu_maps
        .iter()
        .flat_map(|m| m.mu.iter().copied().filter(|v| v.is_finite()))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    let range = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    for map in &analysis.mu_maps {
        let name = format!("mu_{}_{:.0}mm", map.kind, map.z * MM);
        both(
            dir,
            &name,
            size,
            |r| draw_mu(r, analysis, map, range),
            |r| draw_mu(r, analysis, map, range),
        )?;
    }
    Ok(())
}
