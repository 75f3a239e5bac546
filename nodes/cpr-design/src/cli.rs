//! The command line of `cpr-design` (ARCHITECTURE.md §7). Bad input gives one line on stderr naming
//! the argument, file or key, and exit code 2.

use crate::design::{Design, Evaluation};
use crate::export::{export, ExportRequest};
use crate::optimize::{optimize, DeSettings, GridSpec, Optimum};
use crate::workspace::{analyse, WorkspaceOptions};
use clap::{Parser, Subcommand};
use cpr_model::params::PARAMETER_NAMES;
use cpr_model::{RobotModel, RobotParams};
use cpr_params::{ParamValue, ParameterFile};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// Node name under which `cpr-design` reads parameter files.
pub const NODE_NAME: &str = "/cpr_design";

#[derive(Parser, Debug)]
#[command(
    name = "cpr-design",
    version,
    about = "Geometry design of the 3-PUU CPR robot (Li & Xu): workspace, optimisation, export"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Reachable workspace, usable cylinder (eq 18) and μ on planes of a parameter file.
    Workspace {
        /// ROS 2 parameter YAML (geometry.* under `/**: ros__parameters:`).
        #[arg(long)]
        params: PathBuf,
        /// Print JSON on stdout instead of text.
        #[arg(long)]
        json: bool,
        /// Write PNG and SVG figures into this folder.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Columns per side for the reachable volume.
        #[arg(long, default_value_t = 40)]
        columns: usize,
    },
    /// Grid search of eq 19 over a/S, b/S, l/S, α, refined by differential evolution.
    Optimize {
        /// paper (0.5, 0.5, 0.5, 15°), fine (0.1, 0.1, 0.1, 3°) or steps "da,db,dl,dalpha_deg".
        #[arg(long, default_value = "paper")]
        grid: String,
        /// Weight w_c of μ in eq 19, in [0, 1]; a comma list sweeps (e.g. 0,0.25,0.5,0.75,1).
        #[arg(long, default_value = "0.5")]
        wc: String,
        /// Print JSON on stdout (an array for a sweep).
        #[arg(long)]
        json: bool,
        /// Grid only: skip the differential evolution.
        #[arg(long)]
        no_refine: bool,
    },
    /// ROS 2 parameter YAML of a geometry sized for a required usable cylinder (stdout).
    #[command(allow_negative_numbers = true)]
    Export {
        /// Required usable height H (m).
        #[arg(long)]
        usable_height: f64,
        /// Required usable radius R (m).
        #[arg(long)]
        usable_radius: f64,
        /// Weight w_c of the optimum design.
        #[arg(long, default_value = "0.5")]
        wc: String,
        /// Fix the half stroke S (m) instead of deriving it from the optimum's R/S, H/S.
        #[arg(long)]
        half_stroke: Option<f64>,
        /// Grid of the optimisation (as for optimize).
        #[arg(long, default_value = "paper")]
        grid: String,
    },
}

/// A failure: message (one line) and exit code.
#[derive(Debug)]
pub struct CliError {
    pub message: String,
    pub code: i32,
}

impl CliError {
    pub fn usage(message: impl Into<String>) -> CliError {
        CliError {
            message: message.into(),
            code: 2,
        }
    }
    pub fn runtime(message: impl Into<String>) -> CliError {
        CliError {
            message: message.into(),
            code: 1,
        }
    }
}

/// Parses `--wc`: one or more comma-separated weights in [0, 1].
pub fn parse_weights(text: &str) -> Result<Vec<f64>, String> {
    let mut out = Vec::new();
    for part in text.split(',').map(str::trim) {
        let v: f64 = part
            .parse()
            .map_err(|_| format!("--wc '{text}': '{part}' is not a number"))?;
        if !(0.0..=1.0).contains(&v) {
            return Err(format!("--wc '{text}': weight {v} must lie in [0, 1]"));
        }
        out.push(v);
    }
    Ok(out)
}

fn parse_grid(text: &str) -> Result<GridSpec, CliError> {
    GridSpec::parse(text).map_err(|e| CliError::usage(format!("--grid: {e}")))
}

/// A progress bar on stderr when it is a terminal and `enabled`; hidden otherwise.
pub fn progress_factory(enabled: bool) -> impl Fn(&str) -> ProgressBar {
    let visible = enabled && std::io::stderr().is_terminal();
    move |label: &str| {
        if !visible {
            return ProgressBar::hidden();
        }
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{prefix:>10} [{bar:40}] {pos}/{len} ({per_sec}, eta {eta})",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(label.to_owned());
        bar
    }
}

/// Reads robot parameters from a ROS 2 parameter file (node `/cpr_design`).
pub fn load_params(path: &Path) -> Result<RobotParams, CliError> {
    let file = ParameterFile::load(path).map_err(|e| CliError::usage(e.to_string()))?;
    let values = file.parameters_for(NODE_NAME);
    for name in PARAMETER_NAMES {
        if let Some(v) = values.get(name) {
            if v.as_f64().is_none() {
                return Err(CliError::usage(format!(
                    "{}: key '{name}': expected a number, found {}",
                    path.display(),
                    describe(v)
                )));
            }
        }
    }
    RobotParams::from_lookup(|name| values.get(name).and_then(|v| v.as_f64()))
        .map_err(|e| CliError::usage(format!("{}: {e}", path.display())))
}

fn describe(v: &ParamValue) -> String {
    format!("{v:?}")
}

/// Runs a parsed command line; returns what to print on stdout.
pub fn run(cli: Cli) -> Result<String, CliError> {
    match cli.command {
        Command::Workspace {
            params,
            json,
            plot,
            columns,
        } => run_workspace(&params, json, plot.as_deref(), columns),
        Command::Optimize {
            grid,
            wc,
            json,
            no_refine,
        } => {
            let spec = parse_grid(&grid)?;
            let wcs = parse_weights(&wc).map_err(CliError::usage)?;
            run_optimize(spec, &wcs, json, !no_refine)
        }
        Command::Export {
            usable_height,
            usable_radius,
            wc,
            half_stroke,
            grid,
        } => {
            let spec = parse_grid(&grid)?;
            let wcs = parse_weights(&wc).map_err(CliError::usage)?;
            let [wc] = wcs[..] else {
                return Err(CliError::usage(format!(
                    "--wc '{wc}': export takes a single weight"
                )));
            };
            let request = ExportRequest {
                usable_height,
                usable_radius,
                wc,
                half_stroke,
                grid: spec,
            };
            let command_line = std::iter::once("cpr-design".to_owned())
                .chain(std::env::args().skip(1).map(|a| {
                    if a.contains(' ') {
                        format!("'{a}'")
                    } else {
                        a
                    }
                }))
                .collect::<Vec<_>>()
                .join(" ");
            export(&request, &command_line, &progress_factory(true))
                .map(|e| e.yaml)
                .map_err(CliError::usage)
        }
    }
}

fn run_workspace(
    path: &Path,
    json: bool,
    plot: Option<&Path>,
    columns: usize,
) -> Result<String, CliError> {
    let params = load_params(path)?;
    let model =
        RobotModel::new(params).map_err(|e| CliError::usage(format!("{}: {e}", path.display())))?;
    let options = WorkspaceOptions {
        columns: columns.clamp(4, 400),
        ..WorkspaceOptions::default()
    };
    let analysis = analyse(&model, &path.display().to_string(), &options)
        .map_err(|e| CliError::usage(format!("{}: {e}", path.display())))?;
    if let Some(dir) = plot {
        crate::plot::workspace_figures(&model, &analysis, dir)
            .map_err(|e| CliError::runtime(format!("--plot {}: {e}", dir.display())))?;
    }
    let j = &analysis.json;
    if json {
        return serde_json::to_string_pretty(j)
            .map(|s| s + "\n")
            .map_err(|e| CliError::runtime(e.to_string()));
    }
    let mm = 1e3;
    let mut out = format!(
        "geometry: a = {:.1} mm, b = {:.1} mm, l = {:.1} mm, alpha = {:.2} deg, S = {:.1} mm, phi = {:.2} deg (home z = {:.1} mm)\n",
        j.base_radius_m * mm, j.platform_radius_m * mm, j.leg_length_m * mm, j.rail_angle_deg,
        j.half_stroke_m * mm, j.ujoint_limit_deg, j.home_z_m * mm
    );
    out += &format!(
        "reachable workspace: height {:.2} mm (z {:.2} .. {:.2} mm), volume {:.1} cm^3\n",
        j.reachable_height_m * mm,
        j.reachable_z_min_m * mm,
        j.reachable_z_max_m * mm,
        j.reachable_volume_m3 * 1e6
    );
    if let Some(why) = &j.eq18_error {
        out += &format!("eq 18 does not apply ({why}): usable cylinder from the direct search\n");
    }
    out += &format!(
        "usable cylinder ({}): R = {:.2} mm, H = {:.2} mm (z {:.2} .. {:.2} mm), volume {:.1} cm^3\n",
        if j.eq18_error.is_some() { "search" } else { "eq 18" },
        j.usable_radius_m * mm, j.usable_height_m * mm, j.usable_z_bottom_m * mm,
        j.usable_z_top_m * mm, j.usable_volume_m3 * 1e6
    );
    let s = &j.usable_search;
    out += &format!(
        "usable cylinder (direct search, both limits): R = {:.2} mm, H = {:.2} mm (z {:.2} .. {:.2} mm)\n",
        s.radius_m * mm, s.height_m * mm, s.z_bottom_m * mm, s.z_top_m * mm
    );
    out += "cross-sections:\n";
    for c in &j.cross_sections {
        out += &format!(
            "  z = {:8.2} mm  area {:8.2} cm^2{}\n",
            c.z_m * mm,
            c.area_m2 * 1e4,
            c.inradius_m
                .map_or(String::new(), |r| format!("  inradius {:.2} mm", r * mm))
        );
    }
    out += "conditioning index mu on planes (reachable cells):\n";
    for p in &j.conditioning {
        out += &format!(
            "  z = {:8.2} mm  {:13}  min {}  mean {}  ({} cells)\n",
            p.z_m * mm,
            p.kind,
            p.min_mu.map_or("-".into(), |v| format!("{v:.4}")),
            p.mean_mu.map_or("-".into(), |v| format!("{v:.4}")),
            p.samples
        );
    }
    let d = &j.design;
    out += &format!(
        "design: a/S = {:.3}, b/S = {:.3}, l/S = {:.3}, alpha = {:.2} deg: {}\n",
        d.design.a_over_s,
        d.design.b_over_s,
        d.design.l_over_s,
        d.design.alpha_deg,
        match (d.objective_wc_0_5, &d.infeasible) {
            (Some(f), _) => format!(
                "eq 19 objective (wc = 0.5) {f:.4}, min mu {:.4}, GDI {:.4}",
                d.min_mu.unwrap_or(0.0),
                d.gdi.unwrap_or(0.0)
            ),
            (None, Some(why)) => format!("no eq 19 objective: {why}"),
            _ => String::new(),
        }
    );
    if let Some(dir) = plot {
        out += &format!("figures written to {}\n", dir.display());
    }
    Ok(out)
}

/// One design in the optimisation JSON.
#[derive(Debug, Clone, Serialize)]
pub struct DesignOut {
    pub a_over_s: f64,
    pub b_over_s: f64,
    pub l_over_s: f64,
    pub alpha_deg: f64,
    pub objective: f64,
    pub usable_radius_over_s: f64,
    pub usable_height_over_s: f64,
    pub min_mu: f64,
    pub gdi: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rank: Option<usize>,
}

impl DesignOut {
    pub fn new(objective: f64, e: &Evaluation, rank: Option<usize>) -> DesignOut {
        let Design {
            a_over_s,
            b_over_s,
            l_over_s,
            alpha_deg,
        } = e.design;
        DesignOut {
            a_over_s,
            b_over_s,
            l_over_s,
            alpha_deg,
            objective,
            usable_radius_over_s: e.radius_over_s(),
            usable_height_over_s: e.height_over_s(),
            min_mu: e.min_mu,
            gdi: e.gdi,
            rank,
        }
    }
}

/// Output of `cpr-design optimize --json` (one per weight).
#[derive(Debug, Clone, Serialize)]
pub struct OptimizeOut {
    pub wc: f64,
    pub grid: String,
    pub steps: [f64; 4],
    pub objective_definition: &'static str,
    /// Grid designs evaluated.
    pub designs_evaluated: usize,
    pub feasible_designs: usize,
    /// Designs evaluated by the differential evolution (0 with --no-refine).
    pub refinement_evaluations: usize,
    /// Wall time of the grid (shared by all weights of a sweep) plus this weight's DE.
    pub elapsed_s: f64,
    pub grid_elapsed_s: f64,
    /// Grid designs per second of wall time.
    pub designs_per_second: f64,
    pub threads: usize,
    /// Best design found (after refinement).
    pub best: Option<DesignOut>,
    /// Best node of the grid.
    pub grid_best: Option<DesignOut>,
    /// The paper's design (4.5, 0.5, 5.0, 30°) with its rank among the grid designs.
    pub paper_design: Option<DesignOut>,
}

/// Our reading of eq 19.
pub const OBJECTIVE_DEFINITION: &str = "f = min_i (wc*mu_i + (1-wc)*eps) = wc*min(mu) + (1-wc)*mean(mu), mu of J_oh (eq 16) at 62 samples: the two end planes of the eq 18 usable cylinder, r = kR/5 (k = 0..5), every 60 deg";

/// Builds the JSON records of an optimisation.
pub fn optimize_records(
    outcome: &crate::optimize::GridOutcome,
    optima: &[Optimum],
) -> Vec<OptimizeOut> {
    optima
        .iter()
        .map(|o| {
            let refinement = o.refined.map_or(0, |r| r.evaluations);
            let de_time = o.refined.map_or(0.0, |r| r.elapsed_s);
            OptimizeOut {
                wc: o.wc,
                grid: outcome.spec.to_string(),
                steps: outcome.spec.steps,
                objective_definition: OBJECTIVE_DEFINITION,
                designs_evaluated: outcome.designs_evaluated,
                feasible_designs: outcome.feasible,
                refinement_evaluations: refinement,
                elapsed_s: outcome.elapsed_s + de_time,
                grid_elapsed_s: outcome.elapsed_s,
                designs_per_second: outcome.designs_evaluated as f64 / outcome.elapsed_s.max(1e-9),
                threads: rayon::current_num_threads(),
                best: o.best().map(|(f, e)| DesignOut::new(f, &e, None)),
                grid_best: o
                    .grid_best
                    .map(|r| DesignOut::new(r.objective, &r.evaluation, None)),
                paper_design: o
                    .paper
                    .map(|e| DesignOut::new(e.objective(o.wc), &e, o.paper_rank)),
            }
        })
        .collect()
}

fn run_optimize(spec: GridSpec, wcs: &[f64], json: bool, refine: bool) -> Result<String, CliError> {
    let settings = DeSettings::default();
    let (outcome, optima) = optimize(
        spec,
        wcs,
        None,
        refine.then_some(&settings),
        &progress_factory(!json),
    );
    let records = optimize_records(&outcome, &optima);
    if json {
        let text = if records.len() == 1 {
            serde_json::to_string_pretty(&records[0])
        } else {
            serde_json::to_string_pretty(&records)
        };
        return text
            .map(|s| s + "\n")
            .map_err(|e| CliError::runtime(e.to_string()));
    }
    let mut out = format!(
        "grid {} (steps {:?}): {} designs, {} feasible, {:.3} s ({:.0} designs/s on {} threads)\n",
        outcome.spec,
        outcome.spec.steps,
        outcome.designs_evaluated,
        outcome.feasible,
        outcome.elapsed_s,
        outcome.designs_evaluated as f64 / outcome.elapsed_s.max(1e-9),
        rayon::current_num_threads()
    );
    out += &format!("objective: {OBJECTIVE_DEFINITION}\n");
    out += "    wc | source |   a/S   b/S   l/S  alpha | objective  min mu    GDI |  R/S    H/S | paper f  rank\n";
    let row = |label: &str, wc: f64, d: &DesignOut, paper: Option<&DesignOut>| {
        format!(
            "{wc:6.3} | {label:6} | {:5.3} {:5.3} {:5.3} {:6.2} |  {:7.4}  {:6.4} {:6.4} | {:5.3}  {:5.3} | {}\n",
            d.a_over_s,
            d.b_over_s,
            d.l_over_s,
            d.alpha_deg,
            d.objective,
            d.min_mu,
            d.gdi,
            d.usable_radius_over_s,
            d.usable_height_over_s,
            paper.map_or("-".to_owned(), |p| format!(
                "{:7.4}  {}",
                p.objective,
                p.rank.map_or("-".to_owned(), |r| r.to_string())
            ))
        )
    };
    for r in &records {
        match &r.grid_best {
            Some(g) => out += &row("grid", r.wc, g, r.paper_design.as_ref()),
            None => out += &format!("{:6.3} | no feasible grid design\n", r.wc),
        }
        if refine {
            if let Some(b) = &r.best {
                out += &row("DE", r.wc, b, None);
            }
        }
    }
    Ok(out)
}
