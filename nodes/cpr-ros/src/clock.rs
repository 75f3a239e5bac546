//! A node's clock: node time in seconds (what the cores work in) and message stamps.
//!
//! By default node time is the monotonic clock since the node started: loops pace themselves
//! on it and a step of the wall clock cannot move it. Stamps are wall clock (ROS time): node
//! time plus the offset of one tight paired reading of both clocks at start
//! ([`crate::time::wall_clock_at`]).
//!
//! With `use_sim_time` true, as with rcl's ROS time source, node time is the simulated time
//! of `/clock` (rosgraph_msgs/Clock) in seconds, 0 before the first, and stamps are that time
//! ([`SimTime`]: between two /clock messages it advances at /clock's rate). Loops still run
//! at their rate in wall time; the time they compute and stamp with is the simulation's.

use crate::time;
use cpr_msgs::builtin_interfaces::Time;
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The simulated time of `/clock`, shared between the node's /clock reader and its clocks.
///
/// rcl's ROS time is the last /clock, a step function. The loops here run at 1 kHz and stamp
/// measurements with sub-millisecond spacing, so between two /clock messages the time
/// advances at the rate /clock advanced (simulated per wall second, measured over up to 1 s),
/// for at most [`EXTRAPOLATION`] of wall time (or one step of /clock, if longer): a /clock
/// that comes late does not stall the loops. Node time never goes back (a /clock behind the
/// extrapolation, e.g. a bag played again or a restarted simulator, holds it until it
/// catches up).
///
/// Unlike rcl's, node time does not stop for good when /clock stops: after [`SILENCE`] of
/// wall time without a newer /clock it goes on at /clock's last rate. A simulator that died
/// or hangs would otherwise freeze every liveness and staleness rule of the stack; this way
/// they see what stopped and act (zero torque, the supervisor's e-stop). Before the first
/// /clock node time is 0, as rcl's: nothing moves on a clock that never started (the
/// trajectory's time stands still), and the bridge's and the drive's watchdogs run on wall
/// time regardless.
#[derive(Debug)]
pub struct SimTime {
    latest: Mutex<Option<Latest>>,
    /// The latest time handed out (ns): the floor of every later one.
    floor_ns: AtomicI64,
}

#[derive(Debug, Clone, Copy)]
struct Latest {
    clock_ns: i64,
    arrived: Instant,
    /// Simulated per wall nanosecond.
    rate: f64,
    /// The last step of /clock (ns).
    step_ns: i64,
    /// Where the rate is measured from.
    base: (i64, Instant),
}

/// How far beyond the last /clock the time is extrapolated (wall time).
pub const EXTRAPOLATION: Duration = Duration::from_millis(50);
/// After this much wall time without a newer /clock, node time goes on at /clock's last rate.
pub const SILENCE: Duration = Duration::from_millis(500);
/// The rate of /clock is measured over at least this much wall time.
const RATE_SPAN_MIN: Duration = Duration::from_millis(20);
/// ... and at most this much.
const RATE_SPAN_MAX: Duration = Duration::from_secs(1);

impl SimTime {
    pub fn new() -> Arc<SimTime> {
        Arc::new(SimTime {
            latest: Mutex::new(None),
            floor_ns: AtomicI64::new(0),
        })
    }

    /// A /clock message, arrived now.
    pub fn set(&self, clock: &Time) {
        self.set_at(clock, Instant::now());
    }

    /// A /clock message that arrived at `arrived`. An older or equal one (e.g. a second
    /// publisher behind the first) is ignored.
    pub fn set_at(&self, clock: &Time, arrived: Instant) {
        let clock_ns = clock.sec as i64 * 1_000_000_000 + clock.nanosec as i64;
        let Ok(mut latest) = self.latest.lock() else {
            return;
        };
        *latest = Some(match *latest {
            None => Latest {
                clock_ns,
                arrived,
                rate: 0.0,
                step_ns: 0,
                base: (clock_ns, arrived),
            },
            Some(l) if clock_ns <= l.clock_ns => l,
            Some(l) => {
                let span = arrived.saturating_duration_since(l.base.1);
                let rate = if span >= RATE_SPAN_MIN {
                    (clock_ns - l.base.0) as f64 / span.as_nanos() as f64
                } else {
                    l.rate
                };
                let base = if span >= RATE_SPAN_MAX {
                    (clock_ns, arrived)
                } else {
                    l.base
                };
                Latest {
                    clock_ns,
                    arrived,
                    rate,
                    step_ns: clock_ns - l.clock_ns,
                    base,
                }
            }
        });
    }

    /// The simulated time (ns) of a monotonic instant; 0 before the first /clock.
    pub fn nanos_at(&self, instant: Instant) -> i64 {
        let latest = self.latest.lock().ok().and_then(|l| *l);
        let t = match latest {
            None => 0,
            Some(l) => {
                let since = instant.saturating_duration_since(l.arrived);
                let rate = if l.rate > 0.0 { l.rate } else { 1.0 };
                let ahead = (since.as_nanos() as f64 * rate) as i64;
                if since > SILENCE {
                    l.clock_ns + ahead
                } else {
                    let limit = l
                        .step_ns
                        .max((EXTRAPOLATION.as_nanos() as f64 * l.rate) as i64);
                    l.clock_ns + ahead.clamp(0, limit)
                }
            }
        };
        self.floor_ns.fetch_max(t, Ordering::AcqRel).max(t)
    }

    /// Seconds of simulated time at `instant`.
    pub fn seconds_at(&self, instant: Instant) -> f64 {
        self.nanos_at(instant) as f64 * 1e-9
    }

    /// True once a /clock arrived.
    pub fn started(&self) -> bool {
        self.latest.lock().map(|l| l.is_some()).unwrap_or(false)
    }
}

/// Node time and its conversions to and from stamps.
#[derive(Debug, Clone)]
pub struct NodeClock {
    epoch: Instant,
    /// Wall-clock seconds at the epoch.
    wall_at_epoch: f64,
    /// `use_sim_time`: the /clock this clock follows.
    sim: Option<Arc<SimTime>>,
}

impl NodeClock {
    /// Node time 0 is now.
    pub fn start() -> NodeClock {
        let epoch = Instant::now();
        let wall = time::from_system_time(time::wall_clock_at(epoch));
        NodeClock {
            epoch,
            wall_at_epoch: time::seconds(&wall),
            sim: None,
        }
    }

    /// Node time is the simulated time of `/clock` (`use_sim_time`).
    pub fn following(sim: Arc<SimTime>) -> NodeClock {
        NodeClock {
            sim: Some(sim),
            ..NodeClock::start()
        }
    }

    /// The simulated time this clock follows, if it does.
    pub fn sim_time(&self) -> Option<&Arc<SimTime>> {
        self.sim.as_ref()
    }

    /// Node time now (s).
    pub fn now(&self) -> f64 {
        match &self.sim {
            Some(sim) => sim.seconds_at(Instant::now()),
            None => self.epoch.elapsed().as_secs_f64(),
        }
    }

    /// Node time of a monotonic instant (s); following /clock, as [`SimTime`] maps it.
    pub fn at(&self, instant: Instant) -> f64 {
        if let Some(sim) = &self.sim {
            return sim.seconds_at(instant);
        }
        if instant >= self.epoch {
            instant.duration_since(self.epoch).as_secs_f64()
        } else {
            -self.epoch.duration_since(instant).as_secs_f64()
        }
    }

    /// The time of a monotonic instant as a `SystemTime`: the wall clock's
    /// ([`crate::time::wall_clock_at`]), or following /clock the Unix epoch plus the simulated
    /// time.
    pub fn system_time_at(&self, instant: Instant) -> std::time::SystemTime {
        match &self.sim {
            Some(_) => {
                std::time::UNIX_EPOCH
                    + std::time::Duration::from_secs_f64(self.at(instant).max(0.0))
            }
            None => time::wall_clock_at(instant),
        }
    }

    /// The stamp of a node time.
    pub fn stamp(&self, t: f64) -> Time {
        match &self.sim {
            Some(_) => time::from_seconds(t.max(0.0)),
            None => time::from_seconds(self.wall_at_epoch + t),
        }
    }

    /// The node time of a stamp (of this host's wall clock, or of /clock).
    pub fn time_of(&self, stamp: &Time) -> f64 {
        match &self.sim {
            Some(_) => time::seconds(stamp),
            None => time::seconds(stamp) - self.wall_at_epoch,
        }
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

    #[test]
    fn following_clock_time_advances_at_the_clock_rate_within_one_step() {
        let sim = SimTime::new();
        let t0 = Instant::now();
        let ms = |n: u64| t0 + Duration::from_millis(n);
        assert_eq!(sim.nanos_at(ms(0)), 0);
        assert!(!sim.started());
        // /clock at half speed: 1 ms of simulated time every 2 ms of wall time.
        for k in 0..=50 {
            sim.set_at(&Time::new(10, k as u32 * 1_000_000), ms(2 * k));
        }
        assert!(sim.started());
        let last = 10_000_000_000 + 50_000_000;
        assert_eq!(sim.nanos_at(ms(100)), last);
        // Half a step later: half a millisecond of wall is a quarter of simulated.
        let half = sim.nanos_at(ms(100) + Duration::from_micros(500));
        assert!((half - (last + 250_000)).abs() < 1_000, "{half}");
        // /clock stops: time stops 50 ms of wall (25 ms simulated) after the last.
        let stopped = last + 25_000_000;
        assert!((sim.nanos_at(ms(500)) - stopped).abs() < 1_000);
        let held = sim.nanos_at(ms(600));
        assert!((held - stopped).abs() < 1_000);
        // Never back: an instant before the latest, or an older /clock.
        assert_eq!(sim.nanos_at(ms(90)), held);
        sim.set_at(&Time::new(3, 0), ms(600));
        assert_eq!(sim.nanos_at(ms(600)), held);
        // After 0.5 s of silence time goes on at the last rate (0.5): the liveness rules
        // see that /clock stopped.
        let on = sim.nanos_at(ms(1100));
        assert!((on - (last + 500_000_000)).abs() < 1_000, "{on}");
    }

    #[test]
    fn before_the_first_clock_time_is_zero_as_rcl() {
        let sim = SimTime::new();
        assert_eq!(sim.nanos_at(Instant::now() + Duration::from_secs(5)), 0);
    }

    #[test]
    fn a_clock_following_sim_time_stamps_in_it() {
        let sim = SimTime::new();
        let clock = NodeClock::following(Arc::clone(&sim));
        assert_eq!(clock.now(), 0.0);
        sim.set(&Time::new(12, 500_000_000));
        let t = clock.now();
        assert!((12.5..12.51).contains(&t), "{t}");
        assert_eq!(clock.stamp(12.5), Time::new(12, 500_000_000));
        assert_eq!(clock.time_of(&Time::new(13, 0)), 13.0);
        let copy = clock.clone();
        sim.set(&Time::new(14, 0));
        assert!(copy.now() >= 14.0);
    }
}
