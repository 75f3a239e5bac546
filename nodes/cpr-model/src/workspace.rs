//! Reachable workspace under both joint limits (Section III-C) and the usable cylinder
//! (Section IV-A, eq 18), in closed form and by direct numerical search.
//!
//! The reachable set is sampled column by column: along a vertical line every nut
//! displacement d_i(z) is monotone (∂d_i/∂z = l_i0,z / (l_i0·d_i0) > 0 in the assembly mode),
//! so the feasible part of a column is a union of few intervals; each is found by a coarse
//! scan and refined by bisection.

use crate::error::ModelError;
use crate::kinematics::inverse_kinematics;
use crate::limits::within_limits;
use crate::model::RobotModel;
use crate::params::Geometry;
use nalgebra::Vector3;
use std::f64::consts::PI;

/// True when p is reachable: eq 1 has a root for every limb and both limits hold.
pub fn is_reachable(model: &RobotModel, platform_position: &Vector3<f64>) -> bool {
    inverse_kinematics(model, platform_position)
        .map(|c| within_limits(model, &c))
        .unwrap_or(false)
}

/// Bisection between a reachable and an unreachable height on one column.
fn refine_edge(model: &RobotModel, x: f64, y: f64, mut inside: f64, mut outside: f64) -> f64 {
    for _ in 0..48 {
        let mid = 0.5 * (inside + outside);
        if is_reachable(model, &Vector3::new(x, y, mid)) {
            inside = mid;
        } else {
            outside = mid;
        }
        if (inside - outside).abs() < 1e-10 {
            break;
        }
    }
    inside
}

/// The feasible intervals [z_lo, z_hi] of the column at (x, y) within [z_min, z_max],
/// scanned with `steps` samples then refined to ~1e-10 m.
pub fn column_intervals(
    model: &RobotModel,
    x: f64,
    y: f64,
    z_min: f64,
    z_max: f64,
    steps: usize,
) -> Vec<(f64, f64)> {
    let steps = steps.max(2);
    let dz = (z_max - z_min) / (steps - 1) as f64;
    let mut intervals = Vec::new();
    let mut start: Option<f64> = None;
    let mut previous_z = z_min;
    let mut previous_in = false;
    for k in 0..steps {
        let z = z_min + dz * k as f64;
        let inside = is_reachable(model, &Vector3::new(x, y, z));
        if inside && !previous_in {
            start = Some(if k == 0 {
                z
            } else {
                refine_edge(model, x, y, z, previous_z)
            });
        } else if !inside && previous_in {
            let end = refine_edge(model, x, y, previous_z, z);
            intervals.push((start.unwrap_or(previous_z), end));
            start = None;
        }
        previous_in = inside;
        previous_z = z;
    }
    if let (Some(s), true) = (start, previous_in) {
        intervals.push((s, z_max));
    }
    intervals
}

/// Axis-aligned box around the reachable set, found from a bound on the leg swing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkspaceBounds {
    pub min: Vector3<f64>,
    pub max: Vector3<f64>,
}

/// A safe box: |p − p_home| ≤ S + 2 l sin φ' with φ' the largest leg swing the pyramid allows
/// (its diagonal, √2 φ, capped at π/2), intersected with the heights the nuts allow. It is then
/// shrunk to the sampled reachable set plus one coarse cell.
pub fn workspace_bounds(model: &RobotModel) -> WorkspaceBounds {
    let g = model.geometry();
    let swing = (std::f64::consts::SQRT_2 * g.ujoint_limit).min(PI / 2.0);
    let radius = g.half_stroke + 2.0 * g.leg_length * (swing / 2.0).sin();
    let home = model.home_position();
    let z_top = (home.z + radius).min(g.half_stroke * g.rail_angle.sin());
    let z_bottom = home.z - radius;
    let n = 40;
    let step = 2.0 * radius / n as f64;
    let z_step = (z_top - z_bottom) / n as f64;
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for ix in 0..=n {
        for iy in 0..=n {
            let x = -radius + step * ix as f64;
            let y = -radius + step * iy as f64;
            for iz in 0..=n {
                let p = Vector3::new(x, y, z_bottom + z_step * iz as f64);
                if is_reachable(model, &p) {
                    lo = lo.inf(&p);
                    hi = hi.sup(&p);
                }
            }
        }
    }
    if !lo.x.is_finite() {
        return WorkspaceBounds {
            min: home,
            max: home,
        };
    }
    let margin = Vector3::new(step, step, z_step);
    WorkspaceBounds {
        min: (lo - margin).sup(&Vector3::new(-radius, -radius, z_bottom)),
        max: (hi + margin).inf(&Vector3::new(radius, radius, z_top)),
    }
}

/// Size of the reachable workspace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachableWorkspace {
    /// Highest and lowest reachable platform heights (m).
    pub z_max: f64,
    pub z_min: f64,
    /// z_max − z_min (m). The paper: 152.1 mm for Table I.
    pub height: f64,
    /// Volume (m³), by column integration.
    pub volume: f64,
    pub bounds: WorkspaceBounds,
}

/// Reachable workspace sampled on `columns × columns` vertical lines.
pub fn reachable_workspace(model: &RobotModel, columns: usize) -> ReachableWorkspace {
    let bounds = workspace_bounds(model);
    let columns = columns.max(4);
    let dx = (bounds.max.x - bounds.min.x) / columns as f64;
    let dy = (bounds.max.y - bounds.min.y) / columns as f64;
    let z_steps = 4 * columns;
    let mut volume = 0.0;
    let mut z_max = f64::NEG_INFINITY;
    let mut z_min = f64::INFINITY;
    let mut best_top = (0.0, 0.0);
    let mut best_bottom = (0.0, 0.0);
    for ix in 0..columns {
        for iy in 0..columns {
            let x = bounds.min.x + dx * (ix as f64 + 0.5);
            let y = bounds.min.y + dy * (iy as f64 + 0.5);
            for (lo, hi) in column_intervals(model, x, y, bounds.min.z, bounds.max.z, z_steps) {
                volume += (hi - lo) * dx * dy;
                if hi > z_max {
                    z_max = hi;
                    best_top = (x, y);
                }
                if lo < z_min {
                    z_min = lo;
                    best_bottom = (x, y);
                }
            }
        }
    }
    // Polish the extreme heights around the best columns (the extremes are smooth maxima).
    let column_top = |x: f64, y: f64| {
        column_intervals(model, x, y, bounds.min.z, bounds.max.z, z_steps)
            .last()
            .map(|i| i.1)
    };
    let column_bottom = |x: f64, y: f64| {
        column_intervals(model, x, y, bounds.min.z, bounds.max.z, z_steps)
            .first()
            .map(|i| -i.0)
    };
    z_max = z_max.max(polish_maximum(column_top, best_top, dx));
    z_min = z_min.min(-polish_maximum(column_bottom, best_bottom, dx));
    ReachableWorkspace {
        z_max,
        z_min,
        height: z_max - z_min,
        volume,
        bounds,
    }
}

/// Pattern search for the maximum of f near `start`, starting with step `step`.
fn polish_maximum(f: impl Fn(f64, f64) -> Option<f64>, start: (f64, f64), step: f64) -> f64 {
    let (mut x, mut y) = start;
    let mut best = f(x, y).unwrap_or(f64::NEG_INFINITY);
    let mut h = step;
    while h > 1e-6 {
        let mut improved = false;
        for (ddx, ddy) in [(h, 0.0), (-h, 0.0), (0.0, h), (0.0, -h)] {
            if let Some(v) = f(x + ddx, y + ddy) {
                if v > best {
                    best = v;
                    x += ddx;
                    y += ddy;
                    improved = true;
                }
            }
        }
        if !improved {
            h *= 0.5;
        }
    }
    best
}

/// A horizontal cross-section sampled on a square grid (row-major, y outer).
#[derive(Debug, Clone, PartialEq)]
pub struct CrossSection {
    pub z: f64,
    /// Centre of cell (0, 0) and the cell size (m).
    pub origin: (f64, f64),
    pub cell: f64,
    pub cells_per_side: usize,
    pub reachable: Vec<bool>,
    /// Reachable area (m²).
    pub area: f64,
}

/// Cross-section of the reachable workspace at height z (Fig. 4b).
pub fn cross_section_grid(
    model: &RobotModel,
    z: f64,
    cells_per_side: usize,
    bounds: &WorkspaceBounds,
) -> CrossSection {
    let n = cells_per_side.max(2);
    let half = (bounds.max.x - bounds.min.x).max(bounds.max.y - bounds.min.y) / 2.0;
    let cx = (bounds.max.x + bounds.min.x) / 2.0;
    let cy = (bounds.max.y + bounds.min.y) / 2.0;
    let cell = 2.0 * half / n as f64;
    let origin = (cx - half + cell / 2.0, cy - half + cell / 2.0);
    let mut reachable = Vec::with_capacity(n * n);
    for iy in 0..n {
        for ix in 0..n {
            let p = Vector3::new(origin.0 + cell * ix as f64, origin.1 + cell * iy as f64, z);
            reachable.push(is_reachable(model, &p));
        }
    }
    let area = reachable.iter().filter(|r| **r).count() as f64 * cell * cell;
    CrossSection {
        z,
        origin,
        cell,
        cells_per_side: n,
        reachable,
        area,
    }
}

/// Boundary of the cross-section at height z as a polygon (x, y), one vertex per ray from
/// the z axis, found by bisection; `None` if the axis point itself is not reachable.
/// Exact for sections that are star-shaped about the axis, as the 3-PUU's are (Fig. 4b).
pub fn cross_section_polygon(
    model: &RobotModel,
    z: f64,
    rays: usize,
    max_radius: f64,
) -> Option<Vec<(f64, f64)>> {
    if !is_reachable(model, &Vector3::new(0.0, 0.0, z)) {
        return None;
    }
    let rays = rays.max(3);
    let polygon = (0..rays)
        .map(|k| {
            let angle = 2.0 * PI * k as f64 / rays as f64;
            let (s, c) = angle.sin_cos();
            let (mut inside, mut outside) = (0.0, max_radius);
            if is_reachable(model, &Vector3::new(c * outside, s * outside, z)) {
                return (c * outside, s * outside);
            }
            for _ in 0..50 {
                let mid = 0.5 * (inside + outside);
                if is_reachable(model, &Vector3::new(c * mid, s * mid, z)) {
                    inside = mid;
                } else {
                    outside = mid;
                }
            }
            (c * inside, s * inside)
        })
        .collect();
    Some(polygon)
}

/// Area of a simple polygon (shoelace formula, Green's theorem as the paper suggests).
pub fn polygon_area(polygon: &[(f64, f64)]) -> f64 {
    let n = polygon.len();
    let twice: f64 = (0..n)
        .map(|i| {
            let (x0, y0) = polygon[i];
            let (x1, y1) = polygon[(i + 1) % n];
            x0 * y1 - x1 * y0
        })
        .sum();
    twice.abs() / 2.0
}

/// A vertical cylinder on the z axis: the usable workspace U (Fig. 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UsableCylinder {
    pub radius: f64,
    pub height: f64,
    /// z_1 (top) and z_2 (bottom) of eq 18.
    pub z_top: f64,
    pub z_bottom: f64,
    /// π R² H.
    pub volume: f64,
}

/// Top and bottom of eq 18 at radius R: z_1 = S sα − √(l² − (R − a − S cα + b)²),
/// z_2 = −S sα − √(l² − (R + a − S cα − b)²). `None` where a root is imaginary.
fn eq18_heights(g: &Geometry, radius: f64) -> Option<(f64, f64)> {
    let (sa, ca) = g.rail_angle.sin_cos();
    let (a, b, l, s) = (
        g.base_radius,
        g.platform_radius,
        g.leg_length,
        g.half_stroke,
    );
    let top_arg = l * l - (radius - a - s * ca + b).powi(2);
    let bottom_arg = l * l - (radius + a - s * ca - b).powi(2);
    if top_arg < 0.0 || bottom_arg < 0.0 {
        return None;
    }
    Some((s * sa - top_arg.sqrt(), -s * sa - bottom_arg.sqrt()))
}

/// The usable cylinder of eq 18 with R maximising V_U = π R² (z_1 − z_2) (∂V_U/∂R = 0, solved
/// by golden-section search on the unimodal V_U). Prismatic limits only, as eq 18 assumes;
/// needs the twist angle θ = 0.
pub fn usable_cylinder_closed_form(geometry: &Geometry) -> Result<UsableCylinder, ModelError> {
    geometry.validate()?;
    if geometry.twist_angle != 0.0 {
        return Err(ModelError::Unsupported {
            reason: "eq 18 assumes a twist angle of 0",
        });
    }
    let height = |r: f64| eq18_heights(geometry, r).map(|(t, b)| t - b);
    match height(0.0) {
        Some(h) if h > 0.0 => {}
        _ => {
            return Err(ModelError::Unsupported {
                reason: "eq 18 gives no usable cylinder for this geometry",
            })
        }
    }
    // Largest radius with a non-negative height (height falls with R).
    let (mut lo, mut hi) = (0.0, geometry.leg_length + geometry.base_radius);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if height(mid).is_some_and(|h| h >= 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let volume = |r: f64| PI * r * r * height(r).unwrap_or(0.0).max(0.0);
    let radius = golden_section_maximum(volume, 0.0, lo, 1e-12);
    let (z_top, z_bottom) = eq18_heights(geometry, radius).ok_or(ModelError::Unsupported {
        reason: "eq 18 has no real solution at the optimum",
    })?;
    Ok(UsableCylinder {
        radius,
        height: z_top - z_bottom,
        z_top,
        z_bottom,
        volume: volume(radius),
    })
}

/// Maximiser of a unimodal f on [a, b].
fn golden_section_maximum(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, tolerance: f64) -> f64 {
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - ratio * (b - a);
    let mut d = a + ratio * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    while (b - a).abs() > tolerance {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - ratio * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + ratio * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

/// Sampling of the direct cylinder search: the disk of radius R is checked on `rings`
/// circles (R/rings … R) of `angles` points each, plus the axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderSearch {
    pub rings: usize,
    pub angles: usize,
}

impl Default for CylinderSearch {
    fn default() -> Self {
        CylinderSearch {
            rings: 5,
            angles: 72,
        }
    }
}

/// Largest reachable height step from `z_start` upward (`direction` = 1) or downward (−1)
/// on one column, assuming z_start is reachable.
fn column_extent(
    model: &RobotModel,
    x: f64,
    y: f64,
    z_start: f64,
    direction: f64,
    limit: f64,
) -> f64 {
    let step = 1e-3;
    let mut inside = z_start;
    let mut distance = 0.0;
    while distance < limit {
        let z = z_start + direction * (distance + step);
        if !is_reachable(model, &Vector3::new(x, y, z)) {
            return refine_edge(model, x, y, inside, z);
        }
        inside = z;
        distance += step;
    }
    inside
}

/// Heights [bottom, top] of the tallest cylinder of radius R around z_centre inside the
/// reachable workspace, or `None` if some column of the disk misses z_centre.
fn cylinder_heights_at(
    model: &RobotModel,
    radius: f64,
    z_centre: f64,
    search: &CylinderSearch,
    limit: f64,
) -> Option<(f64, f64)> {
    let mut top = f64::INFINITY;
    let mut bottom = f64::NEG_INFINITY;
    let mut visit = |x: f64, y: f64| -> bool {
        if !is_reachable(model, &Vector3::new(x, y, z_centre)) {
            return false;
        }
        top = top.min(column_extent(model, x, y, z_centre, 1.0, limit));
        bottom = bottom.max(column_extent(model, x, y, z_centre, -1.0, limit));
        true
    };
    if !visit(0.0, 0.0) {
        return None;
    }
    for ring in 1..=search.rings {
        let r = radius * ring as f64 / search.rings as f64;
        for k in 0..search.angles {
            let angle = 2.0 * PI * k as f64 / search.angles as f64;
            if !visit(r * angle.cos(), r * angle.sin()) {
                return None;
            }
        }
    }
    Some((bottom, top))
}

/// Direct numerical search of the largest-volume vertical cylinder on the z axis inscribed in
/// the reachable workspace under both limits: for each R the tallest cylinder through the
/// middle of the axis column, then golden-section search over R.
pub fn usable_cylinder_search(
    model: &RobotModel,
    search: &CylinderSearch,
) -> Result<UsableCylinder, ModelError> {
    let bounds = workspace_bounds(model);
    let limit = bounds.max.z - bounds.min.z;
    let axis = column_intervals(model, 0.0, 0.0, bounds.min.z, bounds.max.z, 400);
    let (lo, hi) = axis
        .iter()
        .copied()
        .max_by(|a, b| (a.1 - a.0).total_cmp(&(b.1 - b.0)))
        .ok_or(ModelError::Unsupported {
            reason: "the z axis does not cross the reachable workspace",
        })?;
    let z_centre = 0.5 * (lo + hi);
    let height_at = |r: f64| {
        cylinder_heights_at(model, r, z_centre, search, limit)
            .map(|(b, t)| (t - b).max(0.0))
            .unwrap_or(0.0)
    };
    let max_radius = (bounds.max.x - bounds.min.x).max(bounds.max.y - bounds.min.y);
    let (mut r_lo, mut r_hi) = (0.0, max_radius);
    for _ in 0..30 {
        let mid = 0.5 * (r_lo + r_hi);
        if height_at(mid) > 0.0 {
            r_lo = mid;
        } else {
            r_hi = mid;
        }
    }
    let radius = golden_section_maximum(|r| PI * r * r * height_at(r), 0.0, r_lo, 1e-6);
    let (z_bottom, z_top) = cylinder_heights_at(model, radius, z_centre, search, limit).ok_or(
        ModelError::Unsupported {
            reason: "no cylinder fits the reachable workspace",
        },
    )?;
    let height = z_top - z_bottom;
    Ok(UsableCylinder {
        radius,
        height,
        z_top,
        z_bottom,
        volume: PI * radius * radius * height,
    })
}
