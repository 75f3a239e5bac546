//! Runs the simulator's plant as the bare mechanism (back-drivable screws: `LockingMode::Off`,
//! no chest, no mismatch, no friction) from given initial states under given torque histories
//! and prints the screw angles, rates and the platform motion (FK) over time as JSON.
//!
//! This is what `nodes/dct0040-sim/mujoco/plant_check.py` compares with MuJoCo.
//!
//! ```text
//! cargo run --release -p dct0040-sim --example plant_trace -- [--params FILE] [--input FILE]
//! ```
//!
//! Input (stdin unless `--input`), torques held over each `dt` (a whole number of plant steps):
//!
//! ```json
//! {"dt": 0.001,
//!  "cases": [{"name": "home", "theta": [0, 0, 0], "rate": [0, 0, 0],
//!             "torques": [[0.005, 0.005, 0.005], ...]}]}
//! ```
//!
//! Output: per case the sample times t_k = k·dt (k = 0..=len(torques)) and at each the screw
//! angles θ (rad), rates θ̇ (rad/s), platform position p and velocity ṗ (m, m/s, FK in
//! `cpr_base`), the model's gravity torques G(θ) (eq 26 as `cpr_model::dynamics` corrects it,
//! N·m), and whether a nut touched an end stop |d_i| = S; and at t = 0 the model's M(θ) and
//! c(θ, θ̇) (eq 24, 25), so inverse dynamics τ = M θ̈ + c θ̇ + G can be compared without
//! integrating. A case with no torques gives the state at t = 0 only. Bad input: one line on stderr, exit code 2.

use clap::Parser;
use cpr_model::dynamics::dynamics_at_screw_state;
use cpr_model::params::PARAMETER_NAMES;
use cpr_model::RobotParams;
use cpr_params::ParameterFile;
use dct0040_sim::{LockingMode, Plant, PlantConfig, PLANT_DT};
use nalgebra::Vector3;
use serde_json::{json, Value};
use std::io::Read;
use std::path::PathBuf;
use std::process::ExitCode;

/// Node whose parameters are read from --params (the simulator's, so the same file applies).
const NODE_NAME: &str = "/dct0040_sim";

#[derive(Parser, Debug)]
#[command(
    name = "plant_trace",
    about = "Trace the bare 3-PUU plant (no lock, chest, mismatch) under torque histories, as JSON"
)]
struct Cli {
    /// ROS 2 parameter YAML (geometry.*, dynamics.*). Default: the prototype (Tables I/II).
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// Input JSON (default: stdin).
    #[arg(long, value_name = "FILE")]
    input: Option<PathBuf>,
}

/// One initial state with its torque history.
struct Case {
    name: String,
    theta: Vector3<f64>,
    rate: Vector3<f64>,
    torques: Vec<Vector3<f64>>,
}

fn load_params(path: &Option<PathBuf>) -> Result<RobotParams, String> {
    let Some(path) = path else {
        return Ok(RobotParams::prototype());
    };
    let file = ParameterFile::load(path).map_err(|e| format!("--params: {e}"))?;
    let values = file.parameters_for(NODE_NAME);
    let src = path.display();
    for name in PARAMETER_NAMES {
        if let Some(v) = values.get(name) {
            if v.as_f64().is_none() {
                return Err(format!("--params {src}: {name} = {v} is not a number"));
            }
        }
    }
    RobotParams::from_lookup(|name| values.get(name).and_then(|v| v.as_f64()))
        .map_err(|e| format!("--params {src}: {e}"))
}

fn vector3(value: &Value, what: &str) -> Result<Vector3<f64>, String> {
    let items = value
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| format!("{what} is not an array of 3 numbers"))?;
    let mut v = Vector3::zeros();
    for (i, item) in items.iter().enumerate() {
        v[i] = item
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{what}[{i}] = {item} is not a finite number"))?;
    }
    Ok(v)
}

/// Parses the input document: the torque period (as a number of plant steps) and the cases.
fn parse_input(text: &str) -> Result<(f64, usize, Vec<Case>), String> {
    let doc: Value = serde_json::from_str(text).map_err(|e| format!("input is not JSON: {e}"))?;
    let dt = doc
        .get("dt")
        .and_then(Value::as_f64)
        .filter(|d| d.is_finite() && *d > 0.0)
        .ok_or("input: `dt` must be a number > 0 (s)")?;
    let steps = (dt / PLANT_DT).round();
    if steps < 1.0 || (steps * PLANT_DT - dt).abs() > 1e-9 * dt {
        return Err(format!(
            "input: dt = {dt} s is not a whole number of plant steps of {PLANT_DT} s"
        ));
    }
    let cases = doc
        .get("cases")
        .and_then(Value::as_array)
        .ok_or("input: `cases` must be an array")?;
    let mut out = Vec::with_capacity(cases.len());
    for (n, case) in cases.iter().enumerate() {
        let name = match case.get("name") {
            None => format!("case {n}"),
            Some(v) => v
                .as_str()
                .ok_or_else(|| format!("cases[{n}].name is not a string"))?
                .to_string(),
        };
        let field = |key: &str| {
            case.get(key)
                .ok_or_else(|| format!("case `{name}`: `{key}` is missing"))
        };
        let theta = vector3(field("theta")?, &format!("case `{name}`: theta"))?;
        let rate = vector3(field("rate")?, &format!("case `{name}`: rate"))?;
        let torques = field("torques")?
            .as_array()
            .ok_or_else(|| format!("case `{name}`: torques is not an array"))?
            .iter()
            .enumerate()
            .map(|(k, t)| vector3(t, &format!("case `{name}`: torques[{k}]")))
            .collect::<Result<Vec<_>, _>>()?;
        out.push(Case {
            name,
            theta,
            rate,
            torques,
        });
    }
    Ok((dt, steps as usize, out))
}

fn row(v: Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

/// Runs one case on a fresh plant; a plant fault ends the trace (reported, not an error).
fn trace(params: RobotParams, dt: f64, steps: usize, case: &Case) -> Result<Value, String> {
    let mut plant = Plant::new(PlantConfig {
        params,
        locking: LockingMode::Off,
        chest: None,
        ..PlantConfig::default()
    })
    .map_err(|e| format!("parameters: {e}"))?;
    plant
        .set_state(case.theta, case.rate)
        .map_err(|e| format!("case `{}`: initial state: {e}", case.name))?;
    let (mut t, mut theta, mut rate, mut position, mut velocity, mut gravity) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let initial = dynamics_at_screw_state(plant.model(), &case.theta, &case.rate)
        .map_err(|e| format!("case `{}`: initial state: {e}", case.name))?;
    let matrix = |m: &nalgebra::Matrix3<f64>| {
        json!([
            [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            [m[(2, 0)], m[(2, 1)], m[(2, 2)]]
        ])
    };
    let stroke_end = params.geometry.half_stroke * (1.0 - 1e-9);
    let travel = plant.model().nut_travel_per_radian;
    let mut end_stop = false;
    let mut fault = Value::Null;
    for k in 0..=case.torques.len() {
        let state =
            dynamics_at_screw_state(plant.model(), &plant.screw_angles(), &plant.screw_rates());
        let Ok(d) = state else {
            fault = json!(format!("{:?}", state.err()));
            break;
        };
        t.push(json!(k as f64 * dt));
        theta.push(row(plant.screw_angles()));
        rate.push(row(plant.screw_rates()));
        position.push(row(d.configuration.platform_position));
        velocity.push(row(d.platform_velocity));
        gravity.push(row(d.gravity));
        let Some(tau) = case.torques.get(k) else {
            break;
        };
        plant.set_torque(*tau);
        for _ in 0..steps {
            plant.step();
            end_stop |= plant.at_end_stop().iter().any(|s| *s)
                || plant
                    .screw_angles()
                    .iter()
                    .any(|th| (th * travel).abs() >= stroke_end);
        }
        if let Some(e) = plant.fault() {
            fault = json!(e.to_string());
            break;
        }
    }
    Ok(json!({
        "name": case.name,
        "t": t,
        "theta": theta,
        "rate": rate,
        "position": position,
        "velocity": velocity,
        "gravity": gravity,
        "mass": matrix(&initial.mass),
        "coriolis": matrix(&initial.coriolis),
        "end_stop": end_stop,
        "fault": fault,
    }))
}

fn run(cli: &Cli) -> Result<Value, String> {
    let params = load_params(&cli.params)?;
    let text = match &cli.input {
        Some(path) => {
            std::fs::read_to_string(path).map_err(|e| format!("--input {}: {e}", path.display()))?
        }
        None => {
            let mut s = String::new();
            std::io::stdin()
                .read_to_string(&mut s)
                .map_err(|e| format!("stdin: {e}"))?;
            s
        }
    };
    let (dt, steps, cases) = parse_input(&text)?;
    let traces = cases
        .iter()
        .map(|c| trace(params, dt, steps, c))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(json!({ "plant_dt": PLANT_DT, "dt": dt, "cases": traces }))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(doc) => {
            println!("{doc}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("plant_trace: {e}");
            ExitCode::from(2)
        }
    }
}
