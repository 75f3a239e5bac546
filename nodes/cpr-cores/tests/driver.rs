//! The node's logic without DDS: the driver fed with positions, forces, requests, teleop.

use cpr_cores::trajectory::compression::{CompressionMode, CompressionSettings};
use cpr_cores::trajectory::phase::{Phase, Request};
use cpr_cores::trajectory::{Config, Driver, Mode};
use cpr_model::RobotModel;
use nalgebra::Vector3;

const DT: f64 = 0.001;

fn driver(mode: Mode, config: Config) -> Driver {
    Driver::new(
        RobotModel::prototype(),
        config,
        mode,
        CompressionSettings::default(),
    )
}

/// Runs the driver from t for `seconds` with a platform that tracks perfectly and a chest
/// (stiffness 5490 N/m) whose surface is at `chest_z`; returns the samples' z and the end time.
fn run(d: &mut Driver, t: &mut f64, seconds: f64, chest_z: f64) -> Vec<f64> {
    let mut zs = Vec::new();
    let end = *t + seconds;
    while *t < end {
        if let Some(s) = d.tick(*t) {
            zs.push(s.position.z);
            d.platform_position(*t, s.position);
            let force = if s.position.z < chest_z {
                5490.0 * (chest_z - s.position.z)
            } else {
                0.0
            };
            d.force(*t, force);
        }
        *t += DT;
    }
    zs
}

fn home() -> Vector3<f64> {
    RobotModel::prototype().home_position()
}

#[test]
fn nothing_is_commanded_until_the_platform_position_is_known() {
    let mut d = driver(Mode::Cpr(CompressionMode::Continuous), Config::default());
    assert!(d.tick(0.0).is_none());
    assert!(d
        .request(0.0, Request::Adjust)
        .unwrap_err()
        .contains("unknown"));
    d.platform_position(0.0, home());
    assert_eq!(d.tick(0.001).unwrap().position, home());
}

#[test]
fn run_time_depth_and_rate_changes_apply_at_the_next_stroke_and_infeasible_depths_are_refused() {
    let mut d = driver(Mode::Cpr(CompressionMode::Continuous), Config::default());
    let start = Vector3::new(0.0, 0.0, -0.100);
    d.platform_position(0.0, start);
    let mut t = 0.0;
    run(&mut d, &mut t, 0.01, f64::NEG_INFINITY);
    d.request(t, Request::Adjust).unwrap();
    d.request(t, Request::LockStart).unwrap();
    d.request(t, Request::Start).unwrap();
    let first = run(&mut d, &mut t, 0.3, f64::NEG_INFINITY);
    let settings = CompressionSettings {
        depth: 0.058,
        rate_per_min: 110.0,
        ..d.settings()
    };
    assert!(d.set_settings(settings).unwrap().contains("next stroke"));
    let rest_of_first = run(&mut d, &mut t, 60.0 / 102.0 - 0.31, f64::NEG_INFINITY);
    let min_first = first
        .iter()
        .chain(&rest_of_first)
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!((min_first - (start.z - 0.053)).abs() < 1e-6, "{min_first}");
    let second = run(&mut d, &mut t, 60.0 / 110.0, f64::NEG_INFINITY);
    let min_second = second.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        (min_second - (start.z - 0.058)).abs() < 1e-6,
        "{min_second}"
    );
    // Out of the guideline range or too deep for the geometry: refused, old value kept.
    let bad = CompressionSettings {
        depth: 0.08,
        ..d.settings()
    };
    assert!(d.set_settings(bad).is_err());
    assert_eq!(d.settings().depth, 0.058);
    // A high conditioning threshold makes the new depth infeasible from the start position.
    d.set_min_conditioning_index(0.99);
    let deeper = CompressionSettings {
        depth: 0.059,
        ..d.settings()
    };
    let e = d.set_settings(deeper).unwrap_err();
    assert!(e.contains("largest feasible depth"), "{e}");
}

#[test]
fn status_counts_strokes_and_reports_the_ventilation_pause_as_paused() {
    let mut d = driver(Mode::Cpr(CompressionMode::FifteenTwo), Config::default());
    d.platform_position(0.0, home());
    let mut t = 0.0;
    run(&mut d, &mut t, 0.01, f64::NEG_INFINITY);
    d.request(t, Request::Adjust).unwrap();
    d.request(t, Request::LockStart).unwrap();
    d.request(t, Request::Start).unwrap();
    run(&mut d, &mut t, 0.1, f64::NEG_INFINITY);
    let s = d.status();
    assert_eq!((s.mode.as_str(), s.phase), ("15:2", "ACTIVE"));
    assert_eq!(s.compressions_until_pause, 15);
    run(&mut d, &mut t, 15.0 * 60.0 / 102.0, f64::NEG_INFINITY);
    let s = d.status();
    assert_eq!(s.phase, "PAUSED", "{s:?}");
    assert_eq!(s.compressions_done, 15);
    assert!((s.rate_per_min - 102.0).abs() < 0.5, "{s:?}");
    assert!((s.depth_m - 0.053).abs() < 1e-5, "{s:?}");
    run(&mut d, &mut t, 3.0, f64::NEG_INFINITY);
    assert_eq!(d.status().phase, "ACTIVE");
}

#[test]
fn auto_start_finds_the_chest_and_no_contact_is_a_fault() {
    let config = Config {
        auto_start: true,
        ..Config::default()
    };
    let mut d = driver(Mode::Cpr(CompressionMode::Continuous), config.clone());
    d.platform_position(0.0, home());
    let mut t = 0.0;
    run(&mut d, &mut t, 3.0, -0.128);
    assert_eq!(d.phase(), Phase::Active);
    let zs = run(&mut d, &mut t, 1.0, -0.128);
    let top = zs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // Contact (10 N) 1.8 mm into the chest, + 20 ms at 10 mm/s, + the 1 mm stopping ramp.
    assert!(top < -0.128 - 0.0018 && top > -0.128 - 0.0035, "{top}");
    // No chest: descend to the bottom of the usable cylinder, then STOPPED with a reason.
    let mut d = driver(Mode::Cpr(CompressionMode::Continuous), config);
    d.platform_position(0.0, home());
    let mut t = 0.0;
    run(&mut d, &mut t, 4.0, f64::NEG_INFINITY);
    assert_eq!(d.phase(), Phase::Stopped);
    assert!(d.status().stop_reason.unwrap().contains("no contact"));
}

#[test]
fn estop_holds_and_stop_retracts_to_park() {
    let park = Vector3::new(0.0, 0.0, -0.110);
    let config = Config {
        park_position: Some(park),
        ..Config::default()
    };
    let mut d = driver(Mode::Cpr(CompressionMode::Continuous), config);
    d.platform_position(0.0, home());
    let mut t = 0.0;
    run(&mut d, &mut t, 0.01, f64::NEG_INFINITY);
    for r in [Request::Adjust, Request::LockStart, Request::Start] {
        d.request(t, r).unwrap();
    }
    run(&mut d, &mut t, 0.2, f64::NEG_INFINITY);
    d.request(t, Request::Stop).unwrap();
    let zs = run(&mut d, &mut t, 4.0, f64::NEG_INFINITY);
    assert!((zs.last().unwrap() - park.z).abs() < 1e-9);
    assert_eq!(d.phase(), Phase::Stopped);
    d.request(t, Request::Reset).unwrap();
    assert_eq!(d.phase(), Phase::Idle);
    for r in [Request::Adjust, Request::LockStart, Request::Start] {
        d.request(t, r).unwrap();
    }
    let zs = run(&mut d, &mut t, 0.2, f64::NEG_INFINITY);
    let z_at = *zs.last().unwrap();
    d.estop(t, true);
    let held = run(&mut d, &mut t, 0.5, f64::NEG_INFINITY);
    assert!(
        held.iter().all(|z| (z - z_at).abs() < 0.0005),
        "holds (within one tick)"
    );
    assert!(d.status().estop);
    assert!(d.request(t, Request::Reset).is_err());
    d.estop(t, false);
    assert!(d.request(t, Request::Start).is_err());
    d.request(t, Request::Reset).unwrap();
    assert!(!d.status().estop);
}

#[test]
fn teleop_is_accepted_in_idle_and_adjust_only_and_clamped() {
    let mut d = driver(Mode::Cpr(CompressionMode::Continuous), Config::default());
    d.platform_position(0.0, home());
    let mut t = 0.0;
    run(&mut d, &mut t, 0.01, f64::NEG_INFINITY);
    assert!(d
        .teleop_target(t, Vector3::new(f64::NAN, 0.0, -0.1))
        .is_err());
    assert!(d
        .teleop_velocity(t, Vector3::new(0.0, f64::INFINITY, 0.0))
        .is_err());
    // A target outside the usable cylinder is clamped.
    let clamped = d.teleop_target(t, Vector3::new(0.0, 0.0, -0.3)).unwrap();
    assert!(clamped);
    let zs = run(&mut d, &mut t, 5.0, f64::NEG_INFINITY);
    let bottom = d.usable_cylinder().unwrap().z_bottom;
    assert!((zs.last().unwrap() - bottom).abs() < 1e-9);
    d.teleop_target(t, Vector3::new(0.0, 0.0, -0.110)).unwrap();
    run(&mut d, &mut t, 5.0, f64::NEG_INFINITY);
    // Jog in ADJUST: 10 mm/s up, one command, which goes stale after 200 ms: the jog stops.
    d.request(t, Request::Adjust).unwrap();
    d.teleop_velocity(t, Vector3::new(0.0, 0.0, 0.01)).unwrap();
    let zs = run(&mut d, &mut t, 1.5, f64::NEG_INFINITY);
    let moved = zs.last().unwrap() + 0.110;
    assert!(
        moved > 0.0005 && moved < 0.004,
        "stopped ~200 ms after the last command: {moved}"
    );
    assert!(
        (zs[zs.len() - 1] - zs[zs.len() - 2]).abs() < 1e-9,
        "at rest"
    );
    d.request(t, Request::LockStart).unwrap();
    d.request(t, Request::Start).unwrap();
    let e = d
        .teleop_velocity(t, Vector3::new(0.0, 0.0, 0.01))
        .unwrap_err();
    assert!(e.contains("IDLE and ADJUST"), "{e}");
}

#[test]
fn paper_mode_pauses_on_the_path_and_stops() {
    let mut d = driver(Mode::Paper, Config::default());
    d.platform_position(0.0, home());
    let mut t = 0.0;
    run(&mut d, &mut t, 0.01, f64::NEG_INFINITY);
    d.request(t, Request::Start).unwrap();
    run(&mut d, &mut t, 3.0, f64::NEG_INFINITY);
    d.request(t, Request::Pause).unwrap();
    let zs = run(&mut d, &mut t, 1.0, f64::NEG_INFINITY);
    assert!(
        (zs[zs.len() - 1] - zs[zs.len() - 100]).abs() < 1e-12,
        "at rest"
    );
    d.request(t, Request::Resume).unwrap();
    run(&mut d, &mut t, 1.0, f64::NEG_INFINITY);
    assert_eq!(d.status().mode, "paper-trajectory");
    assert!(d.set_mode(t, "continuous").is_err());
    d.request(t, Request::Stop).unwrap();
    let zs = run(&mut d, &mut t, 5.0, f64::NEG_INFINITY);
    assert!((zs.last().unwrap() - home().z).abs() < 1e-9);
    d.request(t, Request::Reset).unwrap();
    assert!(d.set_mode(t, "continuous").is_ok());
}

#[test]
fn a_lost_control_loop_stops_compressions_without_setpoints_until_reset() {
    let mut d = driver(Mode::Cpr(CompressionMode::Continuous), Config::default());
    let start = Vector3::new(0.0, 0.0, -0.130);
    d.platform_position(0.0, start);
    let mut t = 0.0;
    run(&mut d, &mut t, 0.01, f64::NEG_INFINITY);
    assert!(!d.loop_lost(t, "test"), "nothing to stop in IDLE");
    d.request(t, Request::Adjust).unwrap();
    d.request(t, Request::LockStart).unwrap();
    d.request(t, Request::Start).unwrap();
    run(&mut d, &mut t, 0.2, f64::NEG_INFINITY);
    assert!(d.loop_lost(t, "control loop lost"));
    assert_eq!(d.status().phase, "STOPPED");
    // No setpoints while stopped: the controller holds where the screws stopped the platform.
    assert!(d.tick(t + 0.001).is_none());
    let stopped_at = Vector3::new(0.0, 0.0, -0.150);
    d.platform_position(t, stopped_at);
    assert!(d.tick(t + 0.002).is_none(), "no motion, no retract");
    assert!(d.request(t, Request::Start).is_err(), "latched until reset");
    d.request(t, Request::Reset).unwrap();
    assert_eq!(d.status().phase, "IDLE");
    // Reset holds the freshly measured position, not a setpoint from before the loss.
    assert_eq!(d.tick(t + 0.003).unwrap().position, stopped_at);
}
