//! The plant's mechanism (cpr-model's M, c, G of eq 20–26, integrated by `src/plant.rs`)
//! against MuJoCo, a simulator nobody here wrote: `mujoco/plant_check.py` builds the 3-PUU
//! robot in MJCF from params/prototype.yaml (rails, nuts on actuated slide joints, legs on
//! U-joints, the platform closed by welds, the screws through eq 20's f = τ/r) and runs the
//! same initial states and torque histories as the `plant_trace` example.
//!
//! - "lumped" (the paper's masses: half of each leg on its nut, half on the platform) must
//!   agree to numerical error: G, M and c by inverse dynamics at five poses, trajectories to
//!   0.05, 0.2 and 0.5 s.
//! - "rigid" (legs as uniform rods) is what the paper's simplification costs: printed, with
//!   the bounds that physics sets on it.
//!
//! Needs python3 with `pip install mujoco==4.1.0 numpy pyyaml`; fails naming it otherwise.

use cpr_model::params::PARAMETER_NAMES;
use cpr_model::RobotParams;
use cpr_params::ParameterFile;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const PIP: &str = "pip install mujoco==4.1.0 numpy pyyaml";
/// MuJoCo's step in the test (the plant's own step). Its soft welds make the error grow with
/// the step squared: screw-angle error to 0.05 s measured 1.6e-7 rad at 1e-5 s, 6.3e-7 at
/// 2e-5 s, 3.9e-6 at 5e-5 s, 1.6e-5 at 1e-4 s (README).
const MUJOCO_STEP: &str = "5e-5";

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn params_file() -> PathBuf {
    repo().join("params/prototype.yaml")
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("mujoco/plant_check.py")
}

/// Builds the `plant_trace` example in this test's profile and target directory (once); its
/// path. With the workspace's feature set, as `.ci/run` builds the examples (`--workspace
/// --all-features`): there this is a no-op, not a rebuild of the dependencies with the
/// features of this crate alone.
fn plant_trace() -> &'static Path {
    static BINARY: OnceLock<PathBuf> = OnceLock::new();
    BINARY.get_or_init(|| {
        let exe = std::env::current_exe().expect("test executable path");
        // <target>/<profile>/deps/mujoco-HASH
        let profile_dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("target/<profile>");
        let target_dir = profile_dir.parent().expect("target dir");
        let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
        cmd.args(["build", "--quiet", "--workspace", "--all-features"])
            .args(["--example", "plant_trace", "--target-dir"])
            .arg(target_dir)
            .current_dir(repo());
        if profile_dir.file_name().and_then(|n| n.to_str()) == Some("release") {
            cmd.arg("--release");
        }
        let status = cmd.status().expect("run cargo build");
        assert!(status.success(), "cargo build --example plant_trace failed");
        profile_dir.join("examples/plant_trace")
    })
}

/// Runs the script; panics with the install line if python3 or a package is missing.
fn python(args: &[&std::ffi::OsStr]) -> std::process::Output {
    let out = Command::new("python3")
        .arg(script())
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run python3 ({e}): install Python 3 and `{PIP}`"));
    if out.status.code() == Some(3) {
        panic!(
            "Python packages for the MuJoCo check are missing: `{PIP}`\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    out
}

/// The comparison report (run once for all tests of this file, ~10 s).
fn report() -> &'static Value {
    static REPORT: OnceLock<Value> = OnceLock::new();
    REPORT.get_or_init(|| {
        let out = python(&[
            "compare".as_ref(),
            "--params".as_ref(),
            params_file().as_os_str(),
            "--plant-trace".as_ref(),
            plant_trace().as_os_str(),
            "--timestep".as_ref(),
            MUJOCO_STEP.as_ref(),
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.success(),
            "plant_check.py compare failed:\n{stderr}"
        );
        eprintln!("{stderr}");
        serde_json::from_slice(&out.stdout).expect("plant_check.py prints JSON")
    })
}

fn num(v: &Value, path: &[&str]) -> f64 {
    let mut v = v;
    for key in path {
        v = &v[*key];
    }
    v.as_f64()
        .unwrap_or_else(|| panic!("report: {path:?} is not a number: {v}"))
}

fn prototype() -> RobotParams {
    let file = ParameterFile::load(&params_file()).unwrap();
    let values = file.parameters_for("/dct0040_sim");
    assert!(PARAMETER_NAMES.iter().all(|n| values.contains_key(*n)));
    RobotParams::from_lookup(|n| values.get(n).and_then(|v| v.as_f64())).unwrap()
}

#[test]
fn mujoco_holding_torques_equal_the_models_gravity_term() {
    let inv = &report()["inverse_dynamics"]["lumped"];
    // mj_inverse at rest, split into actuator and weld forces by one 21×21 solve: the model
    // and MuJoCo are the same mechanics, so only rounding separates them (measured 5e-13).
    let g = num(inv, &["G_rel"]);
    assert!(
        g < 1e-9,
        "G differs from MuJoCo's holding torques by {g:e} (relative)"
    );
    // The torques hold the platform in MuJoCo's forward simulation (10 ms). What drift is left
    // is the soft welds settling, falling with the step squared: measured 3.7e-6 rad at the
    // 5e-5 s step (1.5e-7 at 1e-5 s) against 0.70 rad of free fall.
    let held = num(inv, &["hold_drift_rad"]);
    let free = num(inv, &["free_drift_rad"]);
    assert!(held < 1e-4 * free, "held drift {held} rad, free {free} rad");
}

#[test]
fn mujoco_inertia_and_coriolis_terms_equal_the_models() {
    let inv = &report()["inverse_dynamics"]["lumped"];
    // M and c come from MuJoCo's Newton–Euler with joint velocities and accelerations by
    // central differences of the joint positions; those differences limit the agreement
    // (measured 1.9e-8 for M, 2.9e-8 for c).
    let m = num(inv, &["M_rel"]);
    let c = num(inv, &["c_rel"]);
    assert!(m < 1e-6, "M differs from MuJoCo's by {m:e} (relative)");
    assert!(c < 1e-6, "c θ̇ differs from MuJoCo's by {c:e} (relative)");
}

#[test]
fn plant_trajectories_follow_mujoco_for_the_papers_lumped_masses() {
    let traj = &report()["trajectories"]["lumped"];
    let cases = traj["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 5);
    let stroke = prototype().geometry.half_stroke;
    for case in cases {
        let name = case["case"].as_str().unwrap();
        // The comparison is of the free mechanism: no nut may reach its end stop.
        assert_eq!(
            case["end_stop"],
            Value::Bool(false),
            "{name}: plant end stop"
        );
        let largest = num(case, &["largest_nut_displacement_m"]);
        assert!(largest < stroke, "{name}: MuJoCo nut at {largest} m");
        for horizon in ["0.05", "0.2", "0.5"] {
            let h = &case["horizons"][horizon];
            let theta = num(h, &["theta_err_rad"]);
            let p = num(h, &["position_err_m"]);
            // MuJoCo's weld stabilisation error at a 5e-5 s step: measured 3.9e-6 rad to
            // 0.05 s and 1.5e-5 rad (7 nm of nut travel) to 0.5 s, growing with the step
            // squared; ×7 margin over the largest. 1 µrad is 0.48 nm of nut travel.
            assert!(
                theta < 1e-4,
                "{name}: screw angles differ by {theta} rad within {horizon} s"
            );
            // Platform positions: measured 5 nm to 0.5 s.
            assert!(
                p < 1e-7,
                "{name}: platform positions differ by {p} m within {horizon} s"
            );
        }
    }
    // The closed chains stay closed and the platform only translates (3-PUU): weld residual
    // measured 3e-11 m and 6e-8 rad, platform rotation 2e-7 rad.
    let pos = num(traj, &["weld_residual_m"]);
    let rot = num(traj, &["weld_residual_rad"]);
    let turn = num(traj, &["platform_rotation_rad"]);
    assert!(pos < 1e-9 && rot < 1e-5, "weld residual {pos} m, {rot} rad");
    assert!(turn < 1e-5, "the platform turned by {turn} rad");
}

#[test]
fn rigid_legs_keep_gravity_and_lose_inertia_within_the_lumping_bound() {
    let r = report();
    let inv = &r["inverse_dynamics"]["rigid"];
    // A uniform leg's centre of mass is its midpoint: its weight loads nut and platform
    // exactly as half its mass on each, so G is unchanged.
    let g = num(inv, &["G_rel"]);
    assert!(g < 1e-9, "rigid legs change G by {g:e} (relative)");
    // A point pair m_l/2 at both leg ends has m_l/12 |v_B − v_C|² more kinetic energy than a
    // uniform rod (less its radius term): the model's M is the larger, in every direction.
    // With |v_B − v_C|² ≤ 2 (|v_B|² + |v_C|²), the excess is at most (m_l/6)(|v_B|² + |v_C|²)
    // per leg against the model's ½ m̂_s |v_C|² per nut and ½ m̂_p |v_B|² for the platform:
    // at most max(m_l / (3 m̂_s), m_l / m̂_p) of the model's kinetic energy (28.6 % here).
    let d = prototype().dynamics;
    let bound = f64::max(
        d.leg_mass / (3.0 * (d.nut_mass + d.leg_mass / 2.0)),
        d.leg_mass / (d.platform_mass + 1.5 * d.leg_mass),
    );
    let (lo, hi) = (num(inv, &["M_deficit_min"]), num(inv, &["M_deficit_max"]));
    println!(
        "rigid legs: inertia {:.2} % to {:.2} % below the model's M (bound {:.1} %), G unchanged ({g:.1e})",
        lo * 100.0,
        hi * 100.0,
        bound * 100.0
    );
    assert!(
        lo > 0.0 && hi <= bound,
        "M_model − M_rigid relative to M_model spans {lo}..{hi}, outside (0, {bound}]"
    );
    let lift = &r["lift_1g_at_home"];
    let torque = |k: &str| lift[k][0].as_f64().unwrap();
    println!(
        "lift at 1 g from home: model {:.6} N·m, MuJoCo lumped {:.6}, rigid legs {:.6}",
        torque("model"),
        torque("lumped"),
        torque("rigid")
    );
    assert!((torque("lumped") - torque("model")).abs() < 1e-6 * torque("model"));
}

#[test]
fn rigid_leg_trajectories_diverge_from_the_lumped_model_as_reported() {
    let r = report();
    let rigid = &r["trajectories"]["rigid"]["summary"];
    let lumped = &r["trajectories"]["lumped"]["summary"];
    for horizon in ["0.05", "0.2", "0.5"] {
        let rel = num(rigid, &[horizon, "theta_err_rel"]);
        let rad = num(rigid, &[horizon, "theta_err_rad"]);
        let um = num(rigid, &[horizon, "position_err_m"]) * 1e6;
        println!(
            "rigid legs vs the plant to {horizon} s: screw angles {rad:.3} rad ({:.1} % of the motion), platform {um:.0} µm",
            rel * 100.0
        );
        // Sanity: the 3–7 % inertia difference shows far above the lumped variant's numerical
        // error, and stays a fraction of the motion (both models carry the same weight).
        let floor = num(lumped, &[horizon, "theta_err_rel"]);
        assert!(
            rel > 100.0 * floor && rel < 0.5,
            "rigid-leg divergence {rel} of the motion to {horizon} s (lumped error {floor})"
        );
    }
}

#[test]
fn committed_mjcf_is_what_the_generator_makes_of_the_parameters() {
    let out = python(&[
        "check-mjcf".as_ref(),
        "--params".as_ref(),
        params_file().as_os_str(),
        "--dir".as_ref(),
        script().parent().unwrap().as_os_str(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn plant_trace_rejects_bad_input_with_one_line_and_exit_code_2() {
    let binary = plant_trace();
    for (input, needle) in [
        (
            r#"{"dt": 0.00012, "cases": []}"#,
            "whole number of plant steps",
        ),
        (
            r#"{"dt": 0.001, "cases": [{"theta": [0, 0], "rate": [0, 0, 0], "torques": []}]}"#,
            "theta is not an array of 3 numbers",
        ),
        (
            r#"{"dt": 0.001, "cases": [{"theta": [900, 0, 0], "rate": [0, 0, 0], "torques": []}]}"#,
            "initial state",
        ),
        ("not json", "not JSON"),
    ] {
        let mut child = Command::new(binary)
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        use std::io::Write;
        child
            .stdin
            .take()
            .unwrap()
            .write_all(input.as_bytes())
            .unwrap();
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{input}: {err}");
        assert_eq!(err.lines().count(), 1, "{input}: {err}");
        assert!(err.contains(needle), "{input}: {err}");
    }
}
