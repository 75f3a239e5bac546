//! `cpr-design export`: a geometry sized for a required usable cylinder, as ROS 2 parameter
//! YAML in the layout of `params/prototype.yaml`.
//!
//! Without a given half stroke (the paper's closing remark): the optimum design for w_c has
//! ratios r = R/S, h = H/S; S = max(R_req / r, H_req / h) is the smallest half stroke meeting
//! both requirements, then a, b, l follow from the design's ratios. Lengths are rounded to
//! 0.1 mm (S upward) and S is raised in 0.1 mm steps until eq 18 of the rounded geometry still
//! meets the requirement.
//!
//! With `--half-stroke S` (an actuator already chosen): the best-conditioned design whose
//! usable cylinder is at least R_req/S × H_req/S is searched (the same grid and DE with that
//! requirement), and lengths are rounded to 1 µm.

use crate::design::{evaluate_with, Design, Evaluation, Sampling};
use crate::optimize::{optimize, DeSettings, GridSpec, Requirement};
use cpr_model::workspace::{usable_cylinder_closed_form, UsableCylinder};
use cpr_model::{DynamicParams, Geometry};
use indicatif::ProgressBar;

/// What the user asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExportRequest {
    pub usable_height: f64,
    pub usable_radius: f64,
    pub wc: f64,
    pub half_stroke: Option<f64>,
    pub grid: GridSpec,
}

/// The exported geometry and how it was obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct Exported {
    pub request: ExportRequest,
    /// The optimum design (before rounding) and its objective.
    pub optimum: Evaluation,
    pub optimum_objective: f64,
    /// The written geometry, its eq 18 cylinder and its objective.
    pub geometry: Geometry,
    pub cylinder: UsableCylinder,
    pub objective: Option<f64>,
    pub yaml: String,
}

fn round_to(value: f64, step: f64) -> f64 {
    (value / step).round() * step
}

/// `value` rounded to `decimals` decimals, exactly as it will be written and read back.
fn quantize(value: f64, decimals: usize) -> f64 {
    format!("{value:.decimals$}").parse().unwrap_or(value)
}

/// A YAML double that rcl reads as a double (always with a decimal point).
pub fn yaml_double(v: f64) -> String {
    let s = format!("{v}");
    if s.contains(['.', 'e', 'E']) {
        s
    } else {
        format!("{s}.0")
    }
}

/// The geometry with lengths rounded to `decimals` decimals (metres) and α to 0.01°
/// (`alpha_nudge` hundredths of a degree added, to step off an infeasible edge).
fn rounded_geometry(
    design: &Design,
    half_stroke: f64,
    decimals: usize,
    alpha_nudge: i32,
) -> Geometry {
    let mut g = design.geometry(half_stroke);
    g.base_radius = quantize(g.base_radius, decimals);
    g.platform_radius = quantize(g.platform_radius, decimals);
    g.leg_length = quantize(g.leg_length, decimals);
    g.half_stroke = quantize(g.half_stroke, decimals);
    g.rail_angle = (round_to(design.alpha_deg, 0.01) + 0.01 * alpha_nudge as f64).to_radians();
    g
}

/// The eq 18 cylinder of a rounded geometry if it meets the request and eq 19 is defined
/// for it (every sample inside the joint limits).
fn meets(g: &Geometry, request: &ExportRequest) -> Option<UsableCylinder> {
    let c = usable_cylinder_closed_form(g).ok()?;
    evaluate_with(&Design::from_geometry(g), g.half_stroke, Sampling::PAPER).ok()?;
    (c.radius >= request.usable_radius && c.height >= request.usable_height).then_some(c)
}

/// Tries α as rounded, then nudged by ±0.01°, ±0.02°, … (the optimum may lie on the edge of
/// eq 18's domain).
fn first_rounding(
    design: &Design,
    half_stroke: f64,
    decimals: usize,
    request: &ExportRequest,
) -> Option<(Geometry, UsableCylinder)> {
    [0, 1, -1, 2, -2, 3, -3, 5, -5, 10, -10]
        .into_iter()
        .find_map(|nudge| {
            let g = rounded_geometry(design, half_stroke, decimals, nudge);
            meets(&g, request).map(|c| (g, c))
        })
}

/// Validates the request's numbers; the error names the argument.
pub fn check_request(request: &ExportRequest) -> Result<(), String> {
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 && v < 10.0 {
            Ok(())
        } else {
            Err(format!(
                "{name} {v}: must be a length in metres, > 0 and < 10"
            ))
        }
    };
    positive("--usable-height", request.usable_height)?;
    positive("--usable-radius", request.usable_radius)?;
    if let Some(s) = request.half_stroke {
        positive("--half-stroke", s)?;
    }
    Ok(())
}

/// Finds and sizes the geometry; errors are one line.
pub fn export(
    request: &ExportRequest,
    command_line: &str,
    progress: &dyn Fn(&str) -> ProgressBar,
) -> Result<Exported, String> {
    check_request(request)?;
    let requirement = request.half_stroke.map(|s| Requirement {
        // A hair above the requirement so that rounding to 1 µm cannot break it.
        min_radius_over_s: request.usable_radius / s * (1.0 + 1e-5),
        min_height_over_s: request.usable_height / s * (1.0 + 1e-5),
    });
    let (_, optima) = optimize(
        request.grid,
        &[request.wc],
        requirement.as_ref(),
        Some(&DeSettings::default()),
        progress,
    );
    let Some((optimum_objective, optimum)) = optima.first().and_then(|o| o.best()) else {
        return Err(match request.half_stroke {
            Some(s) => format!(
                "--half-stroke {s}: no design within the bounds has a usable cylinder of R ≥ {} m and H ≥ {} m; use a longer stroke",
                request.usable_radius, request.usable_height
            ),
            None => "no feasible design found".to_owned(),
        });
    };
    let design = optimum.design;
    let (geometry, cylinder) = match request.half_stroke {
        Some(s) => first_rounding(&design, s, 6, request).ok_or_else(|| {
            format!("--half-stroke {s}: the rounded geometry misses the requirement")
        })?,
        None => {
            let s_exact = (request.usable_radius / optimum.radius_over_s())
                .max(request.usable_height / optimum.height_over_s());
            let mut s = (s_exact / 1e-4).ceil() * 1e-4;
            let mut found = None;
            for _ in 0..1000 {
                found = first_rounding(&design, s, 4, request);
                if found.is_some() {
                    break;
                }
                s += 1e-4;
            }
            found.ok_or("no rounded geometry meets the requirement")?
        }
    };
    let exported_design = Design::from_geometry(&geometry);
    let objective = evaluate_with(&exported_design, geometry.half_stroke, Sampling::PAPER)
        .ok()
        .map(|e| e.objective(request.wc));
    let yaml = render_yaml(
        &geometry,
        &DynamicParams::prototype(),
        &header(
            request,
            command_line,
            &optimum,
            optimum_objective,
            &cylinder,
            objective,
        ),
    );
    Ok(Exported {
        request: *request,
        optimum,
        optimum_objective,
        geometry,
        cylinder,
        objective,
        yaml,
    })
}

fn header(
    request: &ExportRequest,
    command_line: &str,
    optimum: &Evaluation,
    optimum_objective: f64,
    cylinder: &UsableCylinder,
    objective: Option<f64>,
) -> Vec<String> {
    let d = optimum.design;
    let mut lines = vec![
        format!("Generated by: {command_line}"),
        format!(
            "Requirement: usable cylinder (eq 18) of height >= {} m and radius >= {} m.",
            request.usable_height, request.usable_radius
        ),
        format!(
            "Method: optimum of eq 19 (Li & Xu, Section IV) for w_c = {} on the {} grid, refined by differential evolution:",
            request.wc, request.grid
        ),
        format!(
            "  a/S = {:.4}, b/S = {:.4}, l/S = {:.4}, alpha = {:.2} deg, objective {:.4}, R = {:.4} S, H = {:.4} S.",
            d.a_over_s,
            d.b_over_s,
            d.l_over_s,
            d.alpha_deg,
            optimum_objective,
            optimum.radius_over_s(),
            optimum.height_over_s()
        ),
    ];
    lines.push(match request.half_stroke {
        Some(_) => "Half stroke S given; the design is the best one whose R/S and H/S meet the requirement; lengths rounded to 1 um.".to_owned(),
        None => "S = max(R_req / (R/S), H_req / (H/S)), then a, b, l from the ratios; lengths rounded to 0.1 mm (S upward).".to_owned(),
    });
    lines.push(format!(
        "Result (eq 18 of the rounded geometry): R = {:.2} mm, H = {:.2} mm (z {:.2} .. {:.2} mm); objective {}.",
        cylinder.radius * 1e3,
        cylinder.height * 1e3,
        cylinder.z_bottom * 1e3,
        cylinder.z_top * 1e3,
        objective.map_or("infeasible".to_owned(), |o| format!("{o:.4}"))
    ));
    lines.push(
        "Check: cpr-design workspace --params THIS_FILE --json. Dynamics: Table II (prototype)."
            .to_owned(),
    );
    lines
}

/// ROS 2 parameter YAML in the layout of `params/prototype.yaml`.
pub fn render_yaml(g: &Geometry, d: &DynamicParams, header: &[String]) -> String {
    let mut out = String::new();
    for line in header {
        out.push_str(&format!("# {line}\n"));
    }
    out.push_str(
        "# SI units: metres, radians, kilograms.\n/**:\n  ros__parameters:\n    geometry:\n",
    );
    let entry = |name: &str, value: f64, comment: &str| {
        let v = yaml_double(value);
        let width = (28 - name.len().min(26)).max(v.len() + 1);
        format!("      {name}: {v:<width$}# {comment}\n")
    };
    out.push_str(&entry("base_radius", g.base_radius, "a"));
    out.push_str(&entry("platform_radius", g.platform_radius, "b"));
    out.push_str(&entry("leg_length", g.leg_length, "l"));
    out.push_str(&entry(
        "rail_angle",
        g.rail_angle,
        &format!("alpha = {} deg", round_to(g.rail_angle.to_degrees(), 1e-6)),
    ));
    out.push_str(&entry(
        "twist_angle",
        g.twist_angle,
        "theta (must be 0 for the translational design)",
    ));
    out.push_str(&entry(
        "half_stroke",
        g.half_stroke,
        "S: prismatic limit |d_i| <= S",
    ));
    out.push_str(&entry(
        "ujoint_limit",
        g.ujoint_limit,
        &format!("phi = {} deg", round_to(g.ujoint_limit.to_degrees(), 1e-6)),
    ));
    out.push_str("    dynamics:\n");
    out.push_str(&entry("platform_mass", d.platform_mass, "m_p"));
    out.push_str(&entry("nut_mass", d.nut_mass, "m_s"));
    out.push_str(&entry("leg_mass", d.leg_mass, "m_l"));
    out.push_str(&entry("screw_lead", d.screw_lead, "p"));
    out.push_str(&entry(
        "screw_pitch_diameter",
        d.screw_pitch_diameter,
        "d_s",
    ));
    out.push_str(&entry(
        "screw_friction_coefficient",
        d.screw_friction_coefficient,
        "mu_c",
    ));
    out.push_str(&entry("gravity", d.gravity, "g (m/s^2)"));
    out
}
