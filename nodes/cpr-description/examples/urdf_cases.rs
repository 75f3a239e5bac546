//! Prints, as JSON, reachable configurations of a robot with the URDF joint values and link
//! poses this crate computes for them, for `tests/support/urdf_check.py`:
//!
//! ```sh
//! cargo run -p cpr-description --example urdf_cases -- [--params FILE] [--count N] > cases.json
//! cargo run -p cpr-description -- urdf [--params FILE] > robot.urdf
//! python3 tests/support/urdf_check.py robot.urdf cases.json
//! ```

#[path = "support/cases.rs"]
mod cases;

use cpr_description::Description;
use cpr_model::{RobotModel, RobotParams};
use std::process::ExitCode;

fn run() -> Result<String, String> {
    let mut params = RobotParams::prototype();
    let mut count = 8usize;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{arg} needs a value"));
        match arg.as_str() {
            "--params" => {
                let path = value()?;
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| format!("--params {path}: cannot read file: {e}"))?;
                params = cpr_description::params_from_yaml(&text, &path)?;
            }
            "--count" => {
                let text = value()?;
                count = text
                    .parse()
                    .map_err(|_| format!("--count {text}: not a count"))?;
            }
            other => return Err(format!("unknown argument '{other}'")),
        }
    }
    let model = RobotModel::new(params).map_err(|e| e.to_string())?;
    let description = Description::new(model).map_err(|e| e.to_string())?;
    let angles = cases::reachable_screw_angles(&description, 1, count);
    Ok(cases::cases_json(&description, &angles).to_string())
}

fn main() -> ExitCode {
    match run() {
        Ok(json) => {
            println!("{json}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("urdf_cases: {e}");
            ExitCode::from(2)
        }
    }
}
