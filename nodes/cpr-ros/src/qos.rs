//! The DDS profile of each topic role (`cpr_msgs::qos`, ARCHITECTURE.md "Topics").

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::QosProfile;

pub use cpr_msgs::qos::TopicRole;

/// The DDS profile of a role.
pub trait RoleProfile {
    fn profile(self) -> QosProfile;
}

impl RoleProfile for TopicRole {
    fn profile(self) -> QosProfile {
        let best_effort = |depth| {
            QosProfile::subscription_default()
                .reliability_best_effort()
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth })
        };
        let reliable = |durability, depth| {
            QosProfile::publisher_default()
                .reliability_reliable(WhenFull::Wait(std::time::Duration::from_millis(5)))
                .durability(durability)
                .history(History::KeepLast { depth })
        };
        let q = self.qos();
        let depth = q.depth as usize;
        match (q.reliable, q.transient_local) {
            (false, _) => best_effort(depth),
            (true, true) => reliable(Durability::TransientLocal, depth),
            (true, false) => reliable(Durability::Volatile, depth),
        }
    }
}

/// QoS of service requests and replies (rmw's default services profile).
pub fn service_profile() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}
