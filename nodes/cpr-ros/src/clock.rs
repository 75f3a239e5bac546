//! A node's clock: node time in seconds (what the cores work in) and message stamps.
//!
//! Node time is the monotonic clock since the node started: loops pace themselves on it and a
//! step of the wall clock cannot move it. Stamps are wall clock (ROS time): node time plus
//! the offset of one tight paired reading of both clocks at start ([`crate::time::wall_clock_at`]).

use crate::time;
use cpr_msgs::builtin_interfaces::Time;
use std::time::Instant;

/// Node time and its conversions to and from stamps.
#[derive(Debug, Clone, Copy)]
pub struct NodeClock {
    epoch: Instant,
    /// Wall-clock seconds at the epoch.
    wall_at_epoch: f64,
}

impl NodeClock {
    /// Node time 0 is now.
    pub fn start() -> NodeClock {
        let epoch = Instant::now();
        let wall = time::from_system_time(time::wall_clock_at(epoch));
        NodeClock {
            epoch,
            wall_at_epoch: time::seconds(&wall),
        }
    }

    /// Node time now (s).
    pub fn now(&self) -> f64 {
        self.epoch.elapsed().as_secs_f64()
    }

    /// Node time of a monotonic instant (s).
    pub fn at(&self, instant: Instant) -> f64 {
        if instant >= self.epoch {
            instant.duration_since(self.epoch).as_secs_f64()
        } else {
            -self.epoch.duration_since(instant).as_secs_f64()
        }
    }

    /// The stamp of a node time.
    pub fn stamp(&self, t: f64) -> Time {
        time::from_seconds(self.wall_at_epoch + t)
    }

    /// The node time of a stamp (of this host's wall clock).
    pub fn time_of(&self, stamp: &Time) -> f64 {
        time::seconds(stamp) - self.wall_at_epoch
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_and_node_times_convert_both_ways() {
        let clock = NodeClock::start();
        let t = clock.now();
        let stamp = clock.stamp(t + 0.25);
        assert!((clock.time_of(&stamp) - (t + 0.25)).abs() < 1e-6);
        let wall = time::seconds(&time::now());
        assert!((time::seconds(&clock.stamp(clock.now())) - wall).abs() < 0.05);
    }
}
