//! `cpr-design workspace`: reachable workspace (Section III-C, Fig. 4), usable cylinder
//! (Section IV-A, eq 18, Fig. 5) and the conditioning index on horizontal planes.

use crate::design::{evaluate_model, Design, Sampling};
use cpr_model::singularity::conditioning_index;
use cpr_model::workspace::{
    cross_section_grid, cross_section_polygon, polygon_area, reachable_workspace,
    usable_cylinder_closed_form, usable_cylinder_search, CrossSection, CylinderSearch,
    ReachableWorkspace, UsableCylinder, WorkspaceBounds,
};
use cpr_model::{inverse_kinematics, ModelError, RobotModel};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;

/// A cross-section boundary (x, y) in metres.
pub type Polygon = Vec<(f64, f64)>;

/// Sampling densities of the analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkspaceOptions {
    /// Columns per side for the reachable volume and height.
    pub columns: usize,
    /// Number of horizontal cross-sections, evenly spaced strictly inside the height range.
    pub sections: usize,
    /// Cells per side of each cross-section grid (area and pictures).
    pub section_cells: usize,
    /// Cells per side of each μ plane.
    pub mu_cells: usize,
    /// Rays of the section polygons (Green's theorem areas).
    pub polygon_rays: usize,
}

impl Default for WorkspaceOptions {
    fn default() -> Self {
        WorkspaceOptions {
            columns: 40,
            sections: 7,
            section_cells: 160,
            mu_cells: 81,
            polygon_rays: 360,
        }
    }
}

/// A cylinder in metres (JSON).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CylinderJson {
    pub radius_m: f64,
    pub height_m: f64,
    pub z_top_m: f64,
    pub z_bottom_m: f64,
    pub volume_m3: f64,
}

impl From<&UsableCylinder> for CylinderJson {
    fn from(c: &UsableCylinder) -> Self {
        CylinderJson {
            radius_m: c.radius,
            height_m: c.height,
            z_top_m: c.z_top,
            z_bottom_m: c.z_bottom,
            volume_m3: c.volume,
        }
    }
}

/// One horizontal cross-section (Fig. 4b).
#[derive(Debug, Clone, Serialize)]
pub struct SectionJson {
    pub z_m: f64,
    /// Area from the cell grid (m²).
    pub area_m2: f64,
    /// Area of the boundary polygon (Green's theorem, shoelace); null when the section does not
    /// contain the z axis (then it is not star-shaped about it).
    pub polygon_area_m2: Option<f64>,
    /// Largest disk about the z axis inside the section (m); null as above.
    pub inradius_m: Option<f64>,
}

/// μ statistics on one plane (reachable cells only).
#[derive(Debug, Clone, Serialize)]
pub struct MuPlaneJson {
    pub z_m: f64,
    /// Which plane: "section", "usable_top" or "usable_bottom".
    pub kind: &'static str,
    pub samples: usize,
    pub min_mu: Option<f64>,
    pub mean_mu: Option<f64>,
    pub max_mu: Option<f64>,
}

/// A μ map on a plane, for pictures: row-major (y outer), NaN where unreachable.
#[derive(Debug, Clone)]
pub struct MuMap {
    pub z: f64,
    pub kind: &'static str,
    pub origin: (f64, f64),
    pub cell: f64,
    pub cells_per_side: usize,
    pub mu: Vec<f64>,
}

/// The objective of eq 19 for the geometry of the file (its own φ and S).
#[derive(Debug, Clone, Serialize)]
pub struct DesignJson {
    #[serde(flatten)]
    pub design: Design,
    pub min_mu: Option<f64>,
    pub gdi: Option<f64>,
    pub objective_wc_0_5: Option<f64>,
    /// Why eq 19 gives no objective (null when it does).
    pub infeasible: Option<String>,
}

/// Output of `cpr-design workspace --json`.
#[derive(Debug, Clone, Serialize)]
pub struct WorkspaceJson {
    pub params_file: String,
    pub base_radius_m: f64,
    pub platform_radius_m: f64,
    pub leg_length_m: f64,
    pub rail_angle_deg: f64,
    pub half_stroke_m: f64,
    pub ujoint_limit_deg: f64,
    pub home_z_m: f64,
    pub reachable_height_m: f64,
    pub reachable_z_max_m: f64,
    pub reachable_z_min_m: f64,
    pub reachable_volume_m3: f64,
    /// Usable cylinder of eq 18 (prismatic limits only, as the paper).
    pub usable_radius_m: f64,
    pub usable_height_m: f64,
    pub usable_z_top_m: f64,
    pub usable_z_bottom_m: f64,
    pub usable_volume_m3: f64,
    /// "eq18", or "search" when eq 18 does not apply (then `eq18_error` says why and the
    /// usable_* values are the direct search's).
    pub usable_source: &'static str,
    pub eq18_error: Option<String>,
    /// Direct numerical search under both limits (prismatic and U joint), for comparison.
    pub usable_search: CylinderJson,
    pub cross_sections: Vec<SectionJson>,
    pub conditioning: Vec<MuPlaneJson>,
    pub design: DesignJson,
    pub elapsed_s: f64,
}

/// Everything computed, including what the pictures need.
pub struct WorkspaceAnalysis {
    pub json: WorkspaceJson,
    pub reachable: ReachableWorkspace,
    pub usable: UsableCylinder,
    pub usable_search: UsableCylinder,
    pub sections: Vec<CrossSection>,
    pub polygons: Vec<Option<Polygon>>,
    pub mu_maps: Vec<MuMap>,
}

/// μ on a square grid over the bounds at height z.
pub fn mu_map(
    model: &RobotModel,
    z: f64,
    kind: &'static str,
    cells: usize,
    bounds: &WorkspaceBounds,
) -> MuMap {
    let n = cells.max(2);
    let half = (bounds.max.x - bounds.min.x).max(bounds.max.y - bounds.min.y) / 2.0;
    let cx = (bounds.max.x + bounds.min.x) / 2.0;
    let cy = (bounds.max.y + bounds.min.y) / 2.0;
    let cell = 2.0 * half / n as f64;
    let origin = (cx - half + cell / 2.0, cy - half + cell / 2.0);
    let mu = (0..n * n)
        .map(|k| {
            let p = Vector3::new(
                origin.0 + cell * (k % n) as f64,
                origin.1 + cell * (k / n) as f64,
                z,
            );
            match inverse_kinematics(model, &p) {
                Ok(c) if cpr_model::limits::within_limits(model, &c) => {
                    conditioning_index(model, &c)
                }
                _ => f64::NAN,
            }
        })
        .collect();
    MuMap {
        z,
        kind,
        origin,
        cell,
        cells_per_side: n,
        mu,
    }
}

fn mu_stats(map: &MuMap) -> MuPlaneJson {
    let values: Vec<f64> = map.mu.iter().copied().filter(|m| m.is_finite()).collect();
    let n = values.len();
    let (min, max, sum) = values.iter().fold(
        (f64::INFINITY, f64::NEG_INFINITY, 0.0),
        |(lo, hi, s), &v| (lo.min(v), hi.max(v), s + v),
    );
    MuPlaneJson {
        z_m: map.z,
        kind: map.kind,
        samples: n,
        min_mu: (n > 0).then_some(min),
        mean_mu: (n > 0).then_some(sum / n as f64),
        max_mu: (n > 0).then_some(max),
    }
}

/// Runs the whole analysis for a model.
pub fn analyse(
    model: &RobotModel,
    params_file: &str,
    options: &WorkspaceOptions,
) -> Result<WorkspaceAnalysis, ModelError> {
    let start = std::time::Instant::now();
    let g = *model.geometry();
    let ((reachable, usable), usable_search) = rayon::join(
        || {
            rayon::join(
                || reachable_workspace(model, options.columns),
                || usable_cylinder_closed_form(&g),
            )
        },
        || usable_cylinder_search(model, &CylinderSearch::default()),
    );
    let usable_search = usable_search?;
    // Eq 18 needs θ = 0 and the top spheres reaching the axis; otherwise the direct search
    // stands in (and `usable_source` says so).
    let (usable, usable_source, eq18_error) = match usable {
        Ok(c) => (c, "eq18", None),
        Err(ModelError::Unsupported { reason }) => {
            (usable_search, "search", Some(reason.to_owned()))
        }
        Err(e) => return Err(e),
    };
    let bounds = reachable.bounds;
    let k = options.sections.max(1);
    let heights: Vec<f64> = (1..=k)
        .map(|i| reachable.z_min + reachable.height * i as f64 / (k + 1) as f64)
        .collect();
    let max_radius = 2.0 * (bounds.max.x - bounds.min.x).max(bounds.max.y - bounds.min.y);
    let sections: Vec<(CrossSection, Option<Polygon>)> = heights
        .par_iter()
        .map(|&z| {
            (
                cross_section_grid(model, z, options.section_cells, &bounds),
                cross_section_polygon(model, z, options.polygon_rays, max_radius),
            )
        })
        .collect();
    let mut planes: Vec<(f64, &'static str)> = heights.iter().map(|&z| (z, "section")).collect();
    planes.push((usable.z_top, "usable_top"));
    planes.push((usable.z_bottom, "usable_bottom"));
    let mu_maps: Vec<MuMap> = planes
        .par_iter()
        .map(|&(z, kind)| mu_map(model, z, kind, options.mu_cells, &bounds))
        .collect();
    let design = Design::from_geometry(&g);
    let design_json = match evaluate_model(model, Sampling::PAPER) {
        Ok((_, min_mu, gdi, _)) => DesignJson {
            design,
            min_mu: Some(min_mu),
            gdi: Some(gdi),
            objective_wc_0_5: Some(crate::design::mixed_index(min_mu, gdi, 0.5)),
            infeasible: None,
        },
        Err(e) => DesignJson {
            design,
            min_mu: None,
            gdi: None,
            objective_wc_0_5: None,
            infeasible: Some(e.to_string()),
        },
    };
    let section_json = sections
        .iter()
        .map(|(grid, polygon)| SectionJson {
            z_m: grid.z,
            area_m2: grid.area,
            polygon_area_m2: polygon.as_ref().map(|p| polygon_area(p)),
            inradius_m: polygon.as_ref().map(|p| {
                p.iter()
                    .map(|(x, y)| x.hypot(*y))
                    .fold(f64::INFINITY, f64::min)
            }),
        })
        .collect();
    let json = WorkspaceJson {
        params_file: params_file.to_owned(),
        base_radius_m: g.base_radius,
        platform_radius_m: g.platform_radius,
        leg_length_m: g.leg_length,
        rail_angle_deg: g.rail_angle.to_degrees(),
        half_stroke_m: g.half_stroke,
        ujoint_limit_deg: g.ujoint_limit.to_degrees(),
        home_z_m: model.home_position().z,
        reachable_height_m: reachable.height,
        reachable_z_max_m: reachable.z_max,
        reachable_z_min_m: reachable.z_min,
        reachable_volume_m3: reachable.volume,
        usable_radius_m: usable.radius,
        usable_height_m: usable.height,
        usable_z_top_m: usable.z_top,
        usable_z_bottom_m: usable.z_bottom,
        usable_volume_m3: usable.volume,
        usable_source,
        eq18_error,
        usable_search: CylinderJson::from(&usable_search),
        cross_sections: section_json,
        conditioning: mu_maps.iter().map(mu_stats).collect(),
        design: design_json,
        elapsed_s: start.elapsed().as_secs_f64(),
    };
    let (sections, polygons) = sections.into_iter().unzip();
    Ok(WorkspaceAnalysis {
        json,
        reachable,
        usable,
        usable_search,
        sections,
        polygons,
        mu_maps,
    })
}
