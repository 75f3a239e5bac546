//! `cpr-recorder`: records the CPR stack's topics to a rosbag2 bag (MCAP, crate
//! `rosbag2-mcap`) and replays bags onto DDS ([`run_play`], program `cpr-play`, which
//! `cpr-bag play` runs), with the bag's time on /clock if asked.
//!
//! Recording: every `/cpr` topic, `/diagnostics` and `/rosout` by default (parameters
//! `include`/`exclude`), topics discovered while running picked up; the serialized bytes
//! are stored as received (log time = receive time, kept non-decreasing per topic; publish
//! time = the sender's DDS source timestamp); lost samples are counted from DDS sequence numbers and reported on
//! /diagnostics; the bag is written by its own thread, flushed about every second.

pub mod live;
pub mod play;
pub mod raw;
pub mod recorder;
pub mod stats;
pub mod topics;
pub mod writer;

pub use play::{run_play, PlayOptions, PlayReport};

use ros2_client::dds::rustdds::Timestamp;
use std::path::PathBuf;
use std::time::{SystemTime, UNIX_EPOCH};

/// Nanoseconds since the Unix epoch of a DDS timestamp; `None` for INVALID/INFINITE.
pub fn timestamp_ns(t: Timestamp) -> Option<u64> {
    if t == Timestamp::INVALID || t == Timestamp::INFINITE {
        return None;
    }
    let ticks = t.to_ticks();
    let seconds = ticks >> 32;
    let fraction = ticks & 0xFFFF_FFFF;
    Some(seconds * 1_000_000_000 + ((fraction * 1_000_000_000) >> 32))
}

/// `cpr_bag_YYYY_MM_DD-HH_MM_SS` (UTC), as `ros2 bag record` names its default.
pub fn default_output_dir(now: SystemTime) -> PathBuf {
    let secs = now
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let (days, rest) = ((secs / 86_400) as i64, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    PathBuf::from(format!(
        "cpr_bag_{year:04}_{month:02}_{day:02}-{:02}_{:02}_{:02}",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn default_directory_is_named_by_utc_time() {
        // 2026-12-14 04:20:05 UTC
        let t = UNIX_EPOCH + Duration::from_secs(1_797_222_005);
        assert_eq!(
            default_output_dir(t),
            PathBuf::from("cpr_bag_2026_12_14-04_20_05")
        );
        assert_eq!(
            default_output_dir(UNIX_EPOCH + Duration::from_secs(951_782_400)),
            PathBuf::from("cpr_bag_2000_02_29-00_00_00")
        );
    }

    #[test]
    fn dds_timestamps_convert_to_nanoseconds() {
        assert_eq!(timestamp_ns(Timestamp::ZERO), Some(0));
        assert_eq!(timestamp_ns(Timestamp::INVALID), None);
        let t = Timestamp::from_ticks((1_700_000_000u64 << 32) | (1u64 << 31));
        assert_eq!(timestamp_ns(t), Some(1_700_000_000_500_000_000));
    }
}
