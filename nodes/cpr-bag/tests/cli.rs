//! The `cpr-bag` command line on synthetic bags with known truth (written with
//! rosbag2_mcap::BagWriter from the trajectory node's own compression plan).

use cpr_bag::synth::{write_bag, Profile, Truth};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn cpr_bag(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cpr-bag"))
        .args(args)
        .env("CPR_BAG_FONT", "none")
        .output()
        .expect("runs cpr-bag")
}

/// 102 /min, 53 mm, 30:2 with 3 s ventilation pauses, a 12 s pause at 30 s, a 200 ms gap
/// on the loop topics during it; 70 s at 1 kHz.
fn profile() -> Profile {
    Profile {
        duration_s: 70.0,
        manual_pause: Some((30.0, 12.0)),
        gap: Some((35.0, 35.2)),
        ..Profile::default()
    }
}

struct Fixture {
    _dir: tempfile::TempDir,
    bag: PathBuf,
    truth: Truth,
    messages: u64,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let bag = dir.path().join("session");
        let (truth, summary) = write_bag(&bag, &profile(), Default::default()).unwrap();
        Fixture {
            _dir: dir,
            bag,
            truth,
            messages: summary.message_count,
        }
    })
}

fn json(out: &Output) -> Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn report_json_matches_the_known_session() {
    let fx = fixture();
    let out = cpr_bag(&["report", "--json", fx.bag.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = json(&out);
    assert_eq!(r["bag"]["complete"], true);
    assert_eq!(r["messages"].as_u64().unwrap(), fx.messages);
    let c = &r["cpr"];
    assert_eq!(c["compressions"].as_u64().unwrap(), fx.truth.compressions);
    assert!((f(&c["rate_per_min"]["mean"]) - 102.0).abs() < 0.5);
    assert_eq!(f(&c["rate_per_min"]["in_guideline_percent"]), 100.0);
    assert!((f(&c["depth_m"]["mean"]) - 0.053).abs() < 0.0002);
    assert_eq!(f(&c["depth_m"]["in_guideline_percent"]), 100.0);
    assert!((f(&c["duty_cycle"]["mean"]) - 0.5).abs() < 0.01);
    assert!((f(&c["chest_compression_fraction"]) - fx.truth.ccf()).abs() < 0.002);
    let pauses = c["pauses"].as_array().unwrap();
    assert_eq!(pauses.len(), fx.truth.pauses.len());
    for (p, (t, len)) in pauses.iter().zip(&fx.truth.pauses) {
        assert!((f(&p["t_s"]) - t).abs() < 0.01, "{p} vs {t}");
        assert!((f(&p["duration_s"]) - len).abs() < 0.01, "{p} vs {len}");
    }
    let kinds: Vec<&str> = pauses.iter().map(|p| p["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["ventilation", "paused", "ventilation"]);
    let long = c["pauses_over_10s"].as_array().unwrap();
    assert_eq!(long.len(), 1);
    assert!((f(&long[0]["duration_s"]) - 12.0).abs() < 0.01);
    assert_eq!(c["ventilation_pauses"]["count"], 2);
    let k = &r["control"];
    assert_eq!(k["joints"].as_array().unwrap().len(), 3);
    assert!((f(&k["recorder_lag_s"]["mean"]) - 0.0003).abs() < 1e-6);
    assert!((f(&k["joints"][0]["saturation_time_s"]) - 0.05).abs() < 0.002);
    let gaps = k["gaps"].as_array().unwrap();
    assert!(gaps
        .iter()
        .any(|g| g["topic"] == "/cpr/joint_states" && (f(&g["duration_s"]) - 0.201).abs() < 0.002));
    assert_eq!(k["settling"].as_array().unwrap().len(), 1);
}

#[test]
fn report_text_names_the_long_pause() {
    let fx = fixture();
    let out = cpr_bag(&["report", fx.bag.to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("1 over 10 s"), "{text}");
    assert!(text.contains("> 10 s"), "{text}");
    assert!(text.contains(&format!("compressions:     {}", fx.truth.compressions)));
}

#[test]
fn truncated_bag_reports_the_prefix_and_where_it_stopped() {
    let fx = fixture();
    let dir = tempfile::tempdir().unwrap();
    let src = std::fs::read_dir(&fx.bag)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .unwrap();
    let bytes = std::fs::read(&src).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 55 / 100]).unwrap();
    let out = cpr_bag(&["report", "--json", cut.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8(out.stderr.clone()).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("damaged bag") && stderr.contains("cut.mcap"),
        "{stderr}"
    );
    let r = json(&out);
    assert_eq!(r["bag"]["complete"], false);
    assert!(r["bag"]["damage"]["offset"].as_u64().unwrap() > 0);
    let n = r["cpr"]["compressions"].as_u64().unwrap();
    let d = f(&r["duration_s"]);
    // About the first 55 % of the 70 s session, every stroke still measured correctly.
    assert!(d > 25.0 && d < 50.0, "{d}");
    assert!(n > 20 && n < fx.truth.compressions, "{n}");
    assert!((f(&r["cpr"]["depth_m"]["mean"]) - 0.053).abs() < 0.0002);
    // info says the same.
    let out = cpr_bag(&["info", "--json", cut.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(json(&out)["damage"]["reason"].is_string());
    // Text form: the damage is the last line.
    let out = cpr_bag(&["report", cut.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.lines().last().unwrap().starts_with("DAMAGED:"),
        "{text}"
    );
}

#[test]
fn plot_writes_png_and_svg() {
    let fx = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = cpr_bag(&[
        "plot",
        fx.bag.to_str().unwrap(),
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for name in ["tracking_error", "depth", "rate", "latency"] {
        let png = std::fs::read(dir.path().join(format!("{name}.png"))).unwrap();
        assert!(png.len() > 1000 && png.starts_with(b"\x89PNG"), "{name}");
        let svg = std::fs::read_to_string(dir.path().join(format!("{name}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.len() > 1000, "{name}");
    }
    // The rate figure has one dot per stroke with a rate.
    let svg = std::fs::read_to_string(dir.path().join("rate.svg")).unwrap();
    let dots = svg.matches("<circle").count() as u64;
    assert!(
        dots + 5 >= fx.truth.compressions && dots <= fx.truth.compressions,
        "{dots}"
    );
}

fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

#[test]
fn export_writes_one_csv_per_topic() {
    let fx = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = cpr_bag(&[
        "export",
        fx.bag.to_str().unwrap(),
        "--out",
        dir.path().to_str().unwrap(),
        "--topic",
        "/cpr/platform_position",
        "--topic",
        "/cpr/status",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut files: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    files.sort();
    assert_eq!(files, ["cpr_platform_position.csv", "cpr_status.csv"]);
    let (h, rows) = read_csv(&dir.path().join("cpr_platform_position.csv"));
    assert_eq!(
        h,
        [
            "log_time_ns",
            "publish_time_ns",
            "header.frame_id",
            "header.stamp.nanosec",
            "header.stamp.sec",
            "point.x",
            "point.y",
            "point.z"
        ]
    );
    // 70 s at 1 kHz minus the 200 ms gap.
    assert_eq!(rows.len(), 70_000 - 200);
    let zcol = h.iter().position(|c| c == "point.z").unwrap();
    let zmin = rows
        .iter()
        .map(|r| r[zcol].parse::<f64>().unwrap())
        .fold(f64::MAX, f64::min);
    assert!((zmin - (-0.128 - 0.053)).abs() < 1e-5, "{zmin}");
    let (h, rows) = read_csv(&dir.path().join("cpr_status.csv"));
    assert!(h.contains(&"compressions_done".to_string()) && h.contains(&"phase".to_string()));
    assert!((rows.len() as i64 - 700).abs() <= 1);
}

#[test]
fn info_lists_topics_and_counts() {
    let fx = fixture();
    let out = cpr_bag(&["info", "--json", fx.bag.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let i = json(&out);
    assert_eq!(i["messages"].as_u64().unwrap(), fx.messages);
    assert!((f(&i["duration_s"]) - 70.0).abs() < 0.01);
    let topics = i["topics"].as_array().unwrap();
    assert_eq!(topics.len(), 8);
    let js = topics
        .iter()
        .find(|t| t["name"] == "/cpr/joint_states")
        .unwrap();
    assert_eq!(js["type"], "sensor_msgs/msg/JointState");
    assert_eq!(js["count"], 70_000 - 200);
    let text = cpr_bag(&["info", fx.bag.to_str().unwrap()]);
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(
        text.contains("Topic: /cpr/controller_state") && text.contains("Duration:"),
        "{text}"
    );
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, b"this is not an MCAP file at all, just text\n").unwrap();
    let missing = dir.path().join("missing");
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let before: Vec<_> = std::fs::read_dir(".")
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    for cmd in ["info", "report", "plot", "export"] {
        for p in [&junk, &missing, &empty] {
            let out = cpr_bag(&[cmd, p.to_str().unwrap()]);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(2),
                "{cmd} {}: {stderr}",
                p.display()
            );
            assert_eq!(stderr.lines().count(), 1, "{stderr}");
            assert!(stderr.starts_with("cpr-bag: "), "{stderr}");
        }
    }
    // Nothing was created for bad input (plot and export default to ./cpr-bag-*).
    let after: Vec<_> = std::fs::read_dir(".")
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(before, after);
    let out = cpr_bag(&["report"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(String::from_utf8_lossy(&out.stderr).lines().count(), 1);
    let out = cpr_bag(&["frobnicate", "x"]);
    assert_eq!(out.status.code(), Some(2));
    // `plot --params`: a missing file and a geometry that is not a number, each one line
    // naming the file (and the key), before the bag is read.
    let bad_geometry = dir.path().join("bad.yaml");
    std::fs::write(
        &bad_geometry,
        "/**:\n  ros__parameters:\n    geometry:\n      leg_length: long\n",
    )
    .unwrap();
    for (params, names) in [
        (&missing, "missing"),
        (&bad_geometry, "geometry.leg_length"),
    ] {
        let out = cpr_bag(&[
            "plot",
            junk.to_str().unwrap(),
            "--params",
            params.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(
            stderr.contains("--params") && stderr.contains(names),
            "{stderr}"
        );
    }
}

/// `cpr-bag play` runs `cpr-play`: a copy of cpr-bag (hard link where possible) alone in a
/// directory `bin`, stand-in players that write their arguments to `<player>.args`, print
/// a line naming themselves and exit with a code of their own, and a PATH of our choosing.
struct PlayRig {
    dir: tempfile::TempDir,
}

impl PlayRig {
    fn new() -> PlayRig {
        let dir = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).unwrap();
        for d in ["bin", "path", "empty"] {
            std::fs::create_dir(dir.path().join(d)).unwrap();
        }
        let copy = dir.path().join("bin/cpr-bag");
        if std::fs::hard_link(env!("CARGO_BIN_EXE_cpr-bag"), &copy).is_err() {
            std::fs::copy(env!("CARGO_BIN_EXE_cpr-bag"), &copy).unwrap();
        }
        PlayRig { dir }
    }

    fn player(&self, sub: &str, label: &str, code: i32) -> PathBuf {
        use std::os::unix::fs::PermissionsExt;
        let p = self.dir.path().join(sub).join("cpr-play");
        let script = format!(
            "#!/bin/sh\nfor a in \"$@\"; do printf '%s\\n' \"$a\"; done > \"$0.args\"\n\
             echo '{{\"player\":\"{label}\"}}'\nexit {code}\n"
        );
        std::fs::write(&p, script).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
        p
    }

    fn run(&self, path_dir: &str, args: &[&str]) -> Output {
        Command::new(self.dir.path().join("bin/cpr-bag"))
            .args(args)
            .env("PATH", self.dir.path().join(path_dir))
            .output()
            .expect("runs cpr-bag")
    }
}

fn args_seen(player: &Path) -> Vec<String> {
    let mut file = player.as_os_str().to_owned();
    file.push(".args");
    std::fs::read_to_string(&file)
        .unwrap_or_else(|e| panic!("{}: {e}", player.display()))
        .lines()
        .map(String::from)
        .collect()
}

#[test]
fn play_runs_cpr_play_with_the_same_arguments_and_exit_code() {
    let rig = PlayRig::new();
    let next_to = rig.player("bin", "next to cpr-bag", 7);
    let on_path = rig.player("path", "on PATH", 5);
    let args = [
        "my bag",
        "--rate",
        "2",
        "--clock",
        "--topic",
        "/cpr/**",
        "--ros-args",
        "-r",
        "__node:=replay",
    ];
    let play: Vec<&str> = std::iter::once("play").chain(args).collect();
    // The one next to cpr-bag first, as cpr-launch finds its nodes.
    let out = rig.run("path", &play);
    assert_eq!(out.status.code(), Some(7), "{out:?}");
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        r#"{"player":"next to cpr-bag"}"#
    );
    assert_eq!(args_seen(&next_to), args);
    // Even --help is the player's.
    let out = rig.run("path", &["play", "--help"]);
    assert_eq!(out.status.code(), Some(7));
    assert_eq!(args_seen(&next_to), ["--help"]);
    // Else the one on PATH.
    std::fs::remove_file(&next_to).unwrap();
    let out = rig.run("path", &play);
    assert_eq!(out.status.code(), Some(5), "{out:?}");
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        r#"{"player":"on PATH"}"#
    );
    assert_eq!(args_seen(&on_path), args);
}

#[test]
fn play_without_cpr_play_is_one_line_naming_it_and_exit_2() {
    let rig = PlayRig::new();
    let out = rig.run("empty", &["play", "some-bag", "--rate", "2"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.starts_with("cpr-bag: "), "{stderr}");
    for part in ["cpr-play", "PATH", "cargo build", "-p cpr-recorder"] {
        assert!(stderr.contains(part), "{part}: {stderr}");
    }
    assert!(out.stdout.is_empty());
}

#[test]
fn export_keeps_the_fields_of_later_messages_that_the_first_lacks() {
    // /diagnostics with one value first and three later (as a controller reports more once
    // it has identified the chest): every value reaches the CSV.
    use cpr_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
    use cpr_msgs::RosMessage;
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("bag");
    let mut w = rosbag2_mcap::BagWriter::create(&bag, Default::default()).unwrap();
    let topic = w
        .add_topic(&rosbag2_mcap::TopicInfo {
            name: "/diagnostics".into(),
            type_name: DiagnosticArray::ROS_NAME.into(),
            definition: DiagnosticArray::definition(),
            offered_qos_profiles: String::new(),
            type_description_hash: String::new(),
        })
        .unwrap();
    for (k, keys) in [
        vec!["cycles"],
        vec!["cycles", "faults", "chest_force_at_bottom"],
    ]
    .into_iter()
    .enumerate()
    {
        let m = DiagnosticArray {
            header: Default::default(),
            status: vec![DiagnosticStatus {
                level: 0,
                name: "cpr_controller: control".into(),
                message: "tracking".into(),
                hardware_id: "cpr".into(),
                values: keys
                    .iter()
                    .map(|key| KeyValue::new(*key, format!("{k}")))
                    .collect(),
            }],
        };
        let t = 1_000_000_000 * (k as u64 + 1);
        w.write(
            topic,
            k as u32 + 1,
            t,
            t,
            &cpr_msgs::cdr::to_payload(&m).unwrap(),
        )
        .unwrap();
    }
    w.finish().unwrap();
    let out_dir = dir.path().join("csv");
    let out = cpr_bag(&[
        "export",
        bag.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (h, rows) = read_csv(&out_dir.join("diagnostics.csv"));
    let col = |name: &str| {
        h.iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("no column {name} in {h:?}"))
    };
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0][col("status.0.values.0.key")], "cycles");
    assert_eq!(
        rows[0][col("status.0.values.2.key")],
        "",
        "the first lacks it"
    );
    assert_eq!(
        rows[1][col("status.0.values.2.key")],
        "chest_force_at_bottom"
    );
    assert_eq!(rows[1][col("status.0.values.2.value")], "1");
    assert!(col("status.0.values.0.key") < col("status.0.values.2.key"));
}
