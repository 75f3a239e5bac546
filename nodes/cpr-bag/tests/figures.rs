//! The data of `cpr-bag plot`'s per-stroke figures agrees with the report on a synthetic
//! bag of known truth (`cpr_bag::synth`), and the figures are written as valid PNG and SVG.

use cpr_bag::analysis::{Analyzer, PlotData, Report};
use cpr_bag::synth::{write_bag, Profile, Truth};
use cpr_bag::{bag, plot};
use cpr_model::kinematics::forward_kinematics_from_screw_angles;
use cpr_model::RobotModel;
use nalgebra::Vector3;
use std::sync::OnceLock;

struct Fixture {
    _dir: tempfile::TempDir,
    truth: Truth,
    profile: Profile,
    report: Report,
    data: PlotData,
}

/// 25 s of 30:2 at 102 /min and 53 mm with 3 s ventilation pauses, analysed for plots.
fn fixture() -> &'static Fixture {
    static FX: OnceLock<Fixture> = OnceLock::new();
    FX.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let bag = dir.path().join("bag");
        let profile = Profile {
            duration_s: 25.0,
            ..Profile::default()
        };
        let (truth, _) = write_bag(&bag, &profile, Default::default()).unwrap();
        let (a, pass) = bag::analyse_with(&bag, Analyzer::for_plots()).unwrap();
        assert!(pass.damage.is_none());
        Fixture {
            _dir: dir,
            truth,
            profile,
            report: a.report(),
            data: a.plot_data(),
        }
    })
}

#[test]
fn depth_per_stroke_has_one_point_per_counted_stroke_with_its_depth() {
    let fx = fixture();
    let d = &fx.data.depth_per_stroke;
    assert_eq!(d.len() as u64, fx.report.cpr.compressions);
    assert_eq!(d.len() as u64, fx.truth.compressions);
    let mean = d.iter().map(|p| p.value).sum::<f64>() / d.len() as f64;
    let depth = &fx.report.cpr.depth_m;
    assert!((mean - depth.mean.unwrap()).abs() < 1e-12);
    let min = d.iter().map(|p| p.value).fold(f64::INFINITY, f64::min);
    let max = d.iter().map(|p| p.value).fold(f64::NEG_INFINITY, f64::max);
    assert_eq!((min, max), (depth.min.unwrap(), depth.max.unwrap()));
    for (k, p) in d.iter().enumerate() {
        assert_eq!(p.number, k + 1);
        assert!((p.value - fx.profile.settings.depth).abs() < 2e-4, "{p:?}");
    }
}

#[test]
fn rate_per_stroke_is_the_reports_rate_of_every_stroke_with_a_period() {
    let fx = fixture();
    let r = &fx.data.rate_per_stroke;
    let rate = &fx.report.cpr.rate_per_min;
    assert_eq!(r.len() as u64, rate.strokes_with_rate);
    // The first stroke of the run and the first after each ventilation have no period.
    let cycles = fx.truth.pauses.len() as u64 + 1;
    assert_eq!(r.len() as u64, fx.truth.compressions - cycles);
    let mean = r.iter().map(|p| p.value).sum::<f64>() / r.len() as f64;
    assert!((mean - rate.mean.unwrap()).abs() < 1e-9);
    for p in r {
        assert!((p.value - 102.0).abs() < 0.5, "{p:?}");
    }
}

#[test]
fn overlay_traces_start_at_zero_and_span_one_stroke() {
    let fx = fixture();
    let traces = &fx.data.traces;
    assert_eq!(traces.len() as u64, fx.report.cpr.compressions);
    let period = 60.0 / 102.0;
    let mut full_cycles = 0;
    for t in traces {
        assert_eq!(t.points[0], (0.0, 0.0), "stroke {}", t.stroke);
        // The synthetic platform starts every stroke from the locked start (full recoil).
        assert!(t.depth0.abs() < 1e-5, "{}", t.depth0);
        let s = fx.data.depth_per_stroke[t.stroke];
        let deepest = t.points.iter().map(|p| p.1).fold(0.0, f64::max);
        assert!(
            (deepest + t.depth0 - s.value).abs() < 1e-4,
            "{deepest} vs {s:?}"
        );
        let length = t.points.last().unwrap().0;
        assert!(length <= 1.5 * period + 1e-9, "{length}");
        // Strokes followed by the next of their cycle: exactly one period.
        if (length - period).abs() < 0.003 {
            full_cycles += 1;
        }
    }
    assert!(
        full_cycles as u64 >= fx.truth.compressions - fx.truth.pauses.len() as u64 - 1,
        "{full_cycles} traces of one period"
    );
}

#[test]
fn latency_markers_are_the_reports_percentiles() {
    let fx = fixture();
    let lag = &fx.report.control.recorder_lag_s;
    assert_eq!(fx.data.recorder_lag_markers.p50, lag.p50);
    assert_eq!(fx.data.recorder_lag_markers.p99, lag.p99);
    assert!((lag.p50.unwrap() - fx.profile.latency_s).abs() < 20e-6);
    let h = &fx.data.latency_log;
    assert_eq!(h.total(), lag.count);
    // The constant synthetic lag falls in one logarithmic bin, the one holding p50.
    let filled: Vec<usize> = (0..h.counts.len()).filter(|&i| h.counts[i] > 0).collect();
    assert_eq!(filled.len(), 1, "{filled:?}");
    let (a, b) = h.edges(filled[0]);
    assert!(a <= fx.profile.latency_s && fx.profile.latency_s < b);
    // No bridge in this bag: no bridge markers, and the report says so.
    assert_eq!(fx.report.control.loop_latency_s.source, "none");
    assert_eq!(fx.data.loop_latency_markers.p50, None);
}

#[test]
fn robot_picture_is_the_forward_kinematics_of_the_measured_joints() {
    let fx = fixture();
    let f = fx
        .data
        .robot
        .as_ref()
        .expect("a typical stroke with joints");
    let model = RobotModel::prototype();
    for ((_, q), drawn) in [(f.pose.top, &f.top), (f.pose.bottom, &f.bottom)] {
        let fk = forward_kinematics_from_screw_angles(&model, &Vector3::from(q)).unwrap();
        assert!((drawn.platform - fk.platform_position).norm() < 1e-9);
        for i in 0..3 {
            let c = model.limbs[i].rail_origin
                + fk.nut_displacements[i] * model.limbs[i].rail_direction;
            assert!((drawn.nuts[i] - c).norm() < 1e-9);
        }
    }
    // The measured joints give back the measured platform heights: the locked start at the
    // top, the start minus the stroke's depth at the bottom (synthetic joints are the
    // prototype's IK of the platform position).
    assert!((f.top.platform.z - f.measured_z.0).abs() < 1e-6, "{f:?}");
    assert!((f.bottom.platform.z - f.measured_z.1).abs() < 1e-6, "{f:?}");
    assert!((f.measured_z.0 - fx.profile.start_z).abs() < 1e-5);
    assert!((f.top.platform.z - f.bottom.platform.z - fx.profile.settings.depth).abs() < 2e-4);
    assert!(f.top.platform.xy().norm() < 1e-9 && f.bottom.platform.xy().norm() < 1e-9);
}

/// The PNG signature and the IHDR chunk's width and height.
fn png_size(bytes: &[u8]) -> Option<(u32, u32)> {
    if !bytes.starts_with(b"\x89PNG\r\n\x1a\n") || &bytes[12..16] != b"IHDR" {
        return None;
    }
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    Some((be(16), be(20)))
}

#[test]
fn every_figure_is_written_as_valid_png_and_svg() {
    let fx = fixture();
    let dir = tempfile::tempdir().unwrap();
    let files = plot::write_all(dir.path(), &fx.data).unwrap();
    for name in [
        "tracking_error",
        "depth",
        "rate",
        "latency",
        "depth_per_stroke",
        "rate_per_stroke",
        "stroke_overlay",
        "latency_log",
        "robot",
    ] {
        let png_path = dir.path().join(format!("{name}.png"));
        assert!(files.contains(&png_path), "{name}");
        let png = std::fs::read(&png_path).unwrap();
        assert_eq!(png_size(&png), Some((1000, 560)), "{name}");
        assert!(png.len() > 1000);
        let svg = std::fs::read_to_string(dir.path().join(format!("{name}.svg"))).unwrap();
        let root = svg.find("<svg").expect("an svg element");
        assert!(svg[root..].contains("width=\"1000\""), "{name}");
        assert!(svg.trim_end().ends_with("</svg>"), "{name}");
    }
    // One dot per stroke in the depth-per-stroke figure.
    let svg = std::fs::read_to_string(dir.path().join("depth_per_stroke.svg")).unwrap();
    assert_eq!(svg.matches("<circle").count() as u64, fx.truth.compressions);
}

#[test]
fn the_robot_figure_of_another_robot_is_that_robots_forward_kinematics() {
    // Legs 10 % longer than the prototype's: the same measured joints put its platform
    // elsewhere, and the figure follows the robot it is given (`cpr-bag plot --params`).
    let mut params = cpr_model::RobotParams::prototype();
    params.geometry.leg_length *= 1.1;
    let robot = RobotModel::new(params).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bag_dir = dir.path().join("bag");
    let profile = Profile {
        duration_s: 10.0,
        ..Profile::default()
    };
    write_bag(&bag_dir, &profile, Default::default()).unwrap();
    let (a, _) = bag::analyse_with(&bag_dir, Analyzer::for_plots_of(robot)).unwrap();
    let data = a.plot_data();
    let f = data.robot.as_ref().expect("a typical stroke with joints");
    let (_, q) = f.pose.bottom;
    let fk = forward_kinematics_from_screw_angles(&robot, &Vector3::from(q)).unwrap();
    let prototype =
        forward_kinematics_from_screw_angles(&RobotModel::prototype(), &Vector3::from(q)).unwrap();
    assert!((f.bottom.platform - fk.platform_position).norm() < 1e-9);
    assert!(
        (fk.platform_position - prototype.platform_position).norm() > 1e-3,
        "the longer legs move the platform: {:?} vs {:?}",
        fk.platform_position,
        prototype.platform_position
    );
}
