//! The node's `/rosout` writer, with the QoS rcl gives it.
//!
//! rcl (Jazzy, `rcl/logging_rosout.h`: `rcl_qos_profile_rosout_default`) publishes
//! `rcl_interfaces/msg/Log` reliable, transient local, keep last 1000, with a lifespan of
//! 10 s: a tool that starts later (`ros2 topic echo /rosout`, rqt_console, a recorder) still
//! gets the last 1000 lines of each node, as long as they are younger than 10 s. ros2-client
//! 0.12's own writer uses keep last 1 (its `builtin_topics::rosout::QOS`), so a late joiner
//! saw only the newest line; the node turns it off and publishes on this writer instead
//! (see [`crate::logging::Logger`]).

use cpr_msgs::rcl_interfaces::Log;
use ros2_client::qos::{Durability, History, Liveliness, WhenFull};
use ros2_client::{CreateError, MessageTypeName, Name, Node, Publisher, QosProfile};
use std::time::Duration;

/// rcl's `rcl_qos_profile_rosout_default`. A full send window drops the line on /rosout
/// (stderr still has it) instead of blocking the caller, as ros2-client's writer did: a
/// control loop that logs must never wait for a slow reader.
pub fn rosout_profile() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1000 })
        .deadline(None)
        .lifespan(Some(Duration::from_secs(10)))
        .liveliness(Liveliness::Automatic)
        .liveliness_lease(None)
}

/// A `/rosout` writer of `node` with [`rosout_profile`], listed among the node's writers in
/// the ROS graph (`ros2 node info`).
pub fn publisher(node: &mut Node) -> Result<Publisher<Log>, CreateError> {
    let profile = rosout_profile();
    let name = Name::new("/", "rosout").map_err(|e| CreateError::BadParameter {
        reason: format!("{e:?}"),
    })?;
    let topic = node.create_topic(
        &name,
        MessageTypeName::new("rcl_interfaces", "Log"),
        &profile,
    )?;
    node.create_publisher(&topic, Some(profile))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::dds::rustdds::policy;
    use ros2_client::dds::rustdds::QosPolicies;

    /// The DDS policies our writer offers are rcl's, field by field.
    #[test]
    fn rosout_qos_is_rcls_reliable_transient_local_keep_last_1000_lifespan_10_s() {
        let q = QosPolicies::from(&rosout_profile());
        assert!(matches!(
            q.reliability(),
            Some(policy::Reliability::Reliable { .. })
        ));
        assert_eq!(q.durability(), Some(policy::Durability::TransientLocal));
        assert_eq!(q.history(), Some(policy::History::KeepLast { depth: 1000 }));
        assert_eq!(
            q.lifespan(),
            Some(policy::Lifespan {
                duration: ros2_client::dds::rustdds::Duration::from_secs(10)
            })
        );
    }
}
