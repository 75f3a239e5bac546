//! Patients that differ (Tsitlik's β, γ drawn with Gruben's damping and Tomlinson's
//! softening), lock-step, continuous CPR on the ideal plant: the stack compresses every
//! patient it can to the set depth at the set rate, and a patient it cannot is reported
//! (refused after a supervisor trip, or reduced), never counted as treated.

use cpr_sim::population::{run_patient, summary, Outcome, PatientResult};
use cpr_sim::SimOptions;
use dct0040_sim::chest::population;

/// The supervisor's force limit in params/sim.yaml (N).
const MAX_FORCE: f64 = 1000.0;

fn run_population(patients: usize, seconds: f64, seed: u64) -> Vec<PatientResult> {
    let base = SimOptions::new("cpr", seconds).unwrap();
    let height = base.chest().unwrap();
    population(patients, seed, height)
        .into_iter()
        .enumerate()
        .map(|(k, c)| run_patient(&base, k, c).expect("run"))
        .collect()
}

#[test]
fn twenty_patients_are_compressed_53mm_at_102_per_minute_or_reported() {
    // 20 patients × 12 s: ≈ 13 strokes each after the auto start and the chest probe, about
    // 25 s in the dev profile.
    let results = run_population(20, 12.0, 0);
    let s = summary(&results);
    println!("{s}");
    assert_eq!(s["patients"], 20);
    let counted = ["treated", "reduced", "refused"]
        .iter()
        .map(|k| s[k].as_u64().unwrap())
        .sum::<u64>();
    assert_eq!(counted, 20, "every patient has one outcome");
    assert_eq!(s["tripped"], 0, "the probe finds them before a stroke does");
    for r in &results {
        assert_eq!(
            (r.requested_depth_m, r.set_rate_per_min),
            (0.053, 102.0),
            "the sim preset"
        );
        // No supervisor trip in any stroke: a patient beyond the limits is found by the probe.
        assert!(r.trips.is_empty(), "patient {}: {:?}", r.index, r.trips);
        let probe = r.probe.as_deref().unwrap_or("");
        // What the chest needs at the set depth, elastic force alone.
        let need = r.chest.elastic_force(r.requested_depth_m);
        match r.outcome {
            Outcome::Refused => {
                assert!(
                    probe.contains("would need about") && probe.contains("compressions refused"),
                    "patient {} refused without the probe saying why: {probe:?}",
                    r.index
                );
                assert!(r.depths.is_empty());
            }
            outcome => {
                assert!(
                    r.depths.len() >= 12,
                    "patient {}: {} strokes",
                    r.index,
                    r.depths.len()
                );
                if outcome == Outcome::Reduced {
                    assert!(
                        probe.contains(&format!(
                            "reducing the depth to {:.1} mm",
                            r.set_depth_m * 1e3
                        )),
                        "patient {}: {probe:?}",
                        r.index
                    );
                    assert!((0.050..0.053).contains(&r.set_depth_m));
                } else {
                    assert_eq!(r.set_depth_m, 0.053);
                }
                // Every stroke at the depth compressed at, at the set rate.
                let within = r.depths_within_1mm() as f64 / r.depths.len() as f64;
                let rate = r.rates_within_1() as f64 / r.rates.len() as f64;
                assert!(within >= 0.99, "patient {}: {within} within 1 mm", r.index);
                assert!(
                    rate >= 0.99,
                    "patient {}: rate {rate} within 1 /min",
                    r.index
                );
                assert!(r.peak_force_n <= MAX_FORCE, "patient {}", r.index);
            }
        }
        if need < 0.8 * MAX_FORCE {
            // Soft to stiff, well within the force limit with the probe's margin: treated.
            assert_eq!(
                r.outcome,
                Outcome::Treated,
                "patient {} needs {need:.0} N",
                r.index
            );
        }
        if need > MAX_FORCE {
            assert_ne!(
                r.outcome,
                Outcome::Treated,
                "patient {} needs {need:.0} N",
                r.index
            );
        }
    }
    assert!(s["strokes_depth_within_1mm"].as_f64().unwrap() >= 0.99);
    assert!(s["strokes_rate_within_1"].as_f64().unwrap() >= 0.99);
}

#[test]
fn a_chest_beyond_the_torque_limit_is_refused_by_the_probe_before_the_first_stroke() {
    // β = 200 N/cm, γ = 40 N/cm²: 2183 N at 53 mm, ≈ 0.67 N·m a screw statically, beyond
    // the 0.5 N·m limit. With the force limits (supervisor's and probe's) raised out of the
    // way, only the screws' torque limit can refuse it.
    let mut base = SimOptions::new("cpr", 8.0).unwrap();
    base.params = (
        format!(
            "{}\n/cpr/cpr_supervisor:\n  ros__parameters:\n    max_force: 5000.0\n\
             /cpr/cpr_trajectory:\n  ros__parameters:\n    max_force: 5000.0\n",
            cpr_sim::options::SIM_PARAMS
        ),
        "test parameters".into(),
    );
    let chest = dct0040_sim::ChestModel::tsitlik(0.0).with_elastic(200e2, 40e4);
    assert!(
        1.2 * chest.elastic_force(0.06) < 5000.0,
        "the force limit cannot bind"
    );
    let r = run_patient(&base, 0, chest).unwrap();
    eprintln!(
        "{:?}, {} strokes, trips {:?}",
        r.probe,
        r.depths.len(),
        r.trips
    );
    assert_eq!(r.outcome, Outcome::Refused);
    assert!(r.trips.is_empty(), "{:?}", r.trips);
    assert!(r.depths.is_empty());
    let probe = r.probe.unwrap();
    assert!(probe.contains("compressions refused"), "{probe}");
    // "… would need about F N and T N·m per screw, beyond the robot's limits (5000 N, 0.5 N·m)"
    let torque: f64 = probe
        .split(" N·m per screw")
        .next()
        .and_then(|head| head.rsplit(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no torque named: {probe}"));
    assert!(torque > 0.5, "{probe}");
}

#[test]
fn a_softening_chest_is_compressed_to_depth_with_less_force_as_it_softens() {
    // Tomlinson's softening: the plant counts the compressions and the chest loses up to
    // 30 % of its elastic force (63 % of that after 60); the stack keeps the depth.
    let o = SimOptions::new("cpr", 20.0)
        .unwrap()
        .with_chest("softening")
        .unwrap();
    let mut world = cpr_sim::World::new(o).unwrap();
    world.run_until(20.0).unwrap();
    let counted = world.device().plant().chest_compressions();
    let done = world.compressions();
    assert!(
        counted.abs_diff(done) <= 1,
        "plant counted {counted}, trajectory {done}"
    );
    let trace = world.finish().unwrap();
    let (t0, z0) = cpr_sim::strokes::compressions_start(&trace).unwrap();
    let samples: Vec<_> = trace
        .samples
        .iter()
        .filter(|s| s.t >= t0)
        .copied()
        .collect();
    let strokes = cpr_sim::strokes::strokes(&samples, z0);
    assert!(strokes.len() >= 25, "{} strokes", strokes.len());
    for s in &strokes {
        assert!((s.depth - 0.053).abs() <= 1e-3, "{:.3} mm", s.depth * 1e3);
    }
    // Peak force of the first and last strokes (a window of ±0.1 s around each bottom).
    let peak = |t: f64| {
        samples
            .iter()
            .filter(|s| (s.t - t).abs() < 0.1)
            .map(|s| s.chest_force)
            .fold(0.0, f64::max)
    };
    let (first, last) = (
        peak(strokes[0].bottom_time),
        peak(strokes.last().unwrap().bottom_time),
    );
    // Elastic law after n compressions: s(n) = 1 − 0.3 (1 − e^(−n/60)).
    let n = strokes.len() as f64;
    let expected = 1.0 - 0.3 * (1.0 - (-(n - 1.0) / 60.0).exp());
    eprintln!(
        "peak force {first:.1} N → {last:.1} N after {n} strokes (elastic factor {expected:.3})"
    );
    assert!(last < first * (expected + 0.05) && last > first * (expected - 0.05));
}

fn cli(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_cpr-sim"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn population_prints_one_json_object_and_writes_a_row_per_patient() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("table");
    let o = cli(&[
        "population",
        "--patients",
        "3",
        "--seconds",
        "4",
        "--seed",
        "5",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    assert_eq!(text.trim().lines().count(), 1, "{text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in [
        "patients",
        "strokes",
        "strokes_depth_within_1mm",
        "strokes_rate_within_1",
        "treated",
        "reduced",
        "refused",
        "tracking_rms_rad",
        "peak_force_n",
    ] {
        assert!(!v[key].is_null(), "{key} missing: {v}");
    }
    assert_eq!(v["patients"], 3);
    let table = std::fs::read_to_string(out.join("patients.csv")).unwrap();
    let rows: Vec<&str> = table.lines().collect();
    assert_eq!(rows.len(), 4, "{table}");
    // The rows are the seed's patients, β in N/m.
    let chests = population(3, 5, -0.13);
    for (row, c) in rows[1..].iter().zip(&chests) {
        let beta: f64 = row.split(',').nth(1).unwrap().parse().unwrap();
        assert!((beta - c.linear_n_per_m).abs() < 0.06, "{row}");
    }
}

#[test]
fn population_bad_input_exits_2_with_one_line() {
    for (args, names) in [
        (
            &["population", "--patients", "0", "--seconds", "1"][..],
            "--patients",
        ),
        (
            &["population", "--patients", "2", "--seconds", "-1"][..],
            "--seconds",
        ),
        (
            &[
                "population",
                "--patients",
                "2",
                "--seconds",
                "1",
                "--plant",
                "wobbly",
            ][..],
            "--plant",
        ),
        (
            &["run", "--duration", "1", "--chest", "squishy"][..],
            "--chest",
        ),
    ] {
        let o = cli(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(names), "{args:?}: {err}");
    }
}

/// A robot parameter written as an integer is refused as the nodes refuse it (rcl's rule:
/// expected [double] got [integer]), not read as a double and not reported as missing.
#[test]
fn an_integer_for_a_double_robot_parameter_exits_2_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("params.yaml");
    let sim = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../params/sim.yaml"
    ))
    .unwrap();
    std::fs::write(&file, sim.replace("base_radius: 0.150", "base_radius: 1")).unwrap();
    let o = cli(&["run", "--duration", "1", "--params", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("base_radius'") && err.contains("expected [double] got [integer]"),
        "{err}"
    );
}
