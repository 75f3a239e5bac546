//! Offline analysis of rosbag2 MCAP bags of the CPR robot (no DDS).
//!
//! ```text
//! cpr-bag info   BAG [--json]            files, duration, topics, types, counts, sizes
//! cpr-bag report BAG [--json]            CPR review and control view
//! cpr-bag plot   BAG [--out DIR]         figures (.png + .svg), see [`plot`]
//! cpr-bag export BAG [--out DIR] [--topic T]...   one CSV per topic
//! cpr-bag recover BAG [--json]           rewrites a bag whose recorder died
//! cpr-bag play   BAG [--rate R] [--loop] [--topic T]... [--delay S] [--clock [HZ]] [--ros-args ...]
//! ```
//! `play` runs the player `cpr-play` (crate `cpr-recorder`, the only part that needs DDS)
//! with the same arguments, found next to `cpr-bag` or on PATH ([`player`]); this crate
//! links no DDS (`tests/offline.rs` checks it).
//! `BAG` is a bag directory or one `.mcap` file. Every pass streams the bag once; memory is
//! O(strokes + pauses + events), not O(messages).
//!
//! # Exit codes
//! 0 done; 1 the output could not be written; 2 bad input (missing path, not a bag, bad
//! arguments: one line on stderr); 3 damaged or truncated bag: the output covers the
//! readable prefix, `bag.complete` is false, `bag.damage` says where reading stopped, and
//! one line on stderr says the same.
//!
//! # `report --json` keys (a contract)
//! Times `t_s` are seconds since the bag's first message; SI units (m, s, rad, 1/min for
//! rates, fractions 0–1 unless the key ends in `_percent`). `null` where nothing was measured.
//! - `bag`: `path`, `complete` (bool), `damage` (`null` or `{file, offset, reason}`), `bytes_read`
//! - `duration_s`, `messages`
//! - `topics[]`: `name`, `type`, `count`, `bytes`, `rate_hz`, `decode_errors`, `first_decode_error`
//! - `cpr`:
//!   - `compressions`; `sessions[]`: `t_s`, `end_t_s`, `start_z_m` (locked start position),
//!     `start_source` (`task_setpoint`: z of the first ACTIVE setpoint; `status`: measured z
//!     when /cpr/status turned ACTIVE; `inferred_recoil`: highest z of the last 0.8 s), `compressions`
//!   - `rate_per_min`: `mean`, `sd`, `min`, `max`, `strokes_with_rate`, `in_guideline_percent`
//!     (100–120 /min), `delivered_per_min` (compressions per minute of CPR time, pauses included)
//!   - `depth_m`: `mean`, `sd`, `min`, `max`, `in_guideline_percent` (50–60 mm)
//!   - `duty_cycle`: `count`, `mean`, `sd`, `min`, `max` (fraction of the stroke period below
//!     half the stroke's depth; 0.5 for the trajectory node's symmetric stroke)
//!   - `recoil`: `mean_residual_m`, `max_residual_m` (start z − highest z before the next
//!     stroke), `full_recoil_percent` (residual ≤ 1 mm), `strokes_measured`
//!   - `cpr_time_s` (first stroke's start to last stroke's end), `chest_compression_fraction`
//!     (1 − hands-off time / CPR time)
//!   - `pauses[]` (hands-off intervals ≥ 1 s between strokes): `t_s`, `duration_s`,
//!     `after_compression`, `kind` (`ventilation`: after a full 30 or 15 cycle of the mode;
//!     `paused`: the trajectory was PAUSED; `stopped`: a new session followed; `interruption`)
//!   - `pauses_over_10s[]` (same objects), `ventilation_pauses`: `count`, `mean_s`, `max_s`
//!   - `last_status` (`null` or `/cpr/status` as last seen: `mode`, `phase`,
//!     `compressions_done`, `rate_per_min`, `depth_m`, `set_rate_per_min`, `set_depth_m`)
//! - `control`:
//!   - `controller_cycles`, `loop_rate_hz`
//!   - `joints[]`: `name`, `rms_error_rad`, `max_abs_error_rad`, `rms_velocity_error_rad_s`,
//!     `saturation_time_s`
//!   - `settling[]` (one per start of compressions): `t_s`, `window_s`, `settling_time_s`
//!     `[3]`, `band_rad` `[3]` — the time after the start until |θd − θ| stays within the
//!     band 1.2 × its maximum over the second half of a 2 s window
//!   - `saturation_time_s` (any joint)
//!   - `loop_latency_s`: the bridge's loop latency, joint state published → the effort
//!     command computed from it received by the bridge (the figure of its `loop over …`
//!     line and /diagnostics, [`bridge`]): `source` (`bridge_summary`, `bridge_diagnostics`,
//!     `none`), `count` (samples, from the summary line), `windows`, `p50`, `p99`, `max`
//!   - `recorder_lag_s`: recorder-observed lag, joint state stamp → the controller's answer
//!     (/cpr/controller_state, published with the effort command) arriving at the recorder
//!     (log time − header stamp; includes the recorder's own delay): `source`, `count`,
//!     `mean`, `p50`, `p99`, `min`, `max`
//!   - `measurement_age_s`: `count`, `mean`, `sd`, `min`, `max` (as the controller reports it)
//!   - `gaps[]`: `topic`, `t_s`, `duration_s` (loop topics; an interval over 5× the topic's
//!     median interval, at least 5 ms), `gaps_not_listed`
//!   - `faults[]`, `warnings[]`, `info[]`: `t_s`, `source` (`controller_state`, `status`,
//!     `diagnostics`, `rosout`), `level`, `message`, `duration_s`, `note`; `info[]` holds
//!     the bridge errors that are how a run starts and ends (the wait for the drive's first
//!     reply, when the drive did reply; stale effort commands after the controller's
//!     orderly stop), `note` says which; `events_not_listed`,
//!     `diagnostics_problem_statuses`, `rosout_warnings`
//!
//! # Modules
//! [`analysis`] (streaming accumulators, the report), [`bridge`] (the bridge's loop
//! latency and start/stop events), [`series`] (the figures' data), [`strokes`] (stroke timing around
//! `cpr_model`'s `StrokeMeter`), [`stats`], [`bag`] (one pass over a bag with a progress
//! bar), [`plot`], [`export`], [`player`] (where `cpr-play` is), [`synth`] (synthetic sessions with known truth, for tests
//! and benchmarks).

pub mod analysis;
pub mod bag;
pub mod bridge;
pub mod export;
pub mod player;
pub mod plot;
pub mod series;
pub mod stats;
pub mod strokes;
pub mod synth;

use serde::Serialize;
use std::path::Path;

/// Exit code: the output could not be written.
pub const EXIT_OUTPUT: u8 = 1;
/// Exit code: bad input (missing path, not a bag, bad arguments).
pub use cpr_params::cli::EXIT_BAD_INPUT;
/// Exit code: damaged or truncated bag; the output covers the readable prefix.
pub const EXIT_DAMAGED: u8 = 3;

/// What was read of the bag.
#[derive(Debug, Clone, Serialize)]
pub struct BagSection {
    pub path: String,
    pub complete: bool,
    pub damage: Option<bag::DamageReport>,
    pub bytes_read: u64,
}

/// `report --json`: the bag section and the report.
#[derive(Debug, Clone, Serialize)]
pub struct BagReport {
    pub bag: BagSection,
    #[serde(flatten)]
    pub report: analysis::Report,
}

impl BagReport {
    pub fn new(path: &Path, pass: &bag::Pass, report: analysis::Report) -> Self {
        BagReport {
            bag: BagSection {
                path: path.display().to_string(),
                complete: pass.damage.is_none(),
                damage: pass.damage.clone(),
                bytes_read: pass.bytes,
            },
            report,
        }
    }
}
