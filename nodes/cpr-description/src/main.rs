//! `cpr-description urdf [--params FILE]`: prints the URDF of the robot described by a ROS 2
//! parameter file (default: the prototype of Tables I and II).

use cpr_model::RobotParams;
use std::io::Write;
use std::process::ExitCode;

const USAGE: &str = "usage: cpr-description urdf [--params FILE]";

fn run(args: &[String]) -> Result<Option<String>, String> {
    let mut args = args.iter();
    match args.next().map(String::as_str) {
        Some("-h" | "--help") => return Ok(None),
        Some("urdf") => {}
        Some(other) => return Err(format!("unknown command '{other}' ({USAGE})")),
        None => return Err(format!("missing command ({USAGE})")),
    }
    let mut params = RobotParams::prototype();
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "-h" | "--help" => return Ok(None),
            "--params" => {
                let path = args
                    .next()
                    .ok_or_else(|| format!("--params needs a file ({USAGE})"))?;
                let text = std::fs::read_to_string(path)
                    .map_err(|e| format!("--params {path}: cannot read file: {e}"))?;
                params = cpr_description::params_from_yaml(&text, path)?;
            }
            other => return Err(format!("unknown argument '{other}' ({USAGE})")),
        }
    }
    cpr_description::urdf(&params)
        .map(Some)
        .map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(Some(text)) => {
            let mut stdout = std::io::stdout().lock();
            // A closed pipe (e.g. `| head`) is not worth a panic.
            let _ = stdout.write_all(text.as_bytes());
            let _ = stdout.flush();
            ExitCode::SUCCESS
        }
        Ok(None) => {
            println!("{USAGE}\n  Prints the URDF of the robot whose geometry.* and dynamics.* are in FILE\n  (ROS 2 parameter YAML; default: the prototype of Li & Xu, Tables I and II).");
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("cpr-description: {}", message.replace(['\n', '\r'], " "));
            ExitCode::from(cpr_params::cli::EXIT_BAD_INPUT)
        }
    }
}
