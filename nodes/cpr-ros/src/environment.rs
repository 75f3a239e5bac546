//! The ROS 2 environment variables that decide which DDS domain and which network a node uses.

use std::fmt;

/// Which networks DDS discovery may use (`ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_LOCALHOST_ONLY`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Every interface (`SUBNET`, `SYSTEM_DEFAULT`, or unset).
    Subnet,
    /// Loopback only: 127.0.0.1 (`LOCALHOST`, or `ROS_LOCALHOST_ONLY=1`).
    Localhost,
    /// No automatic discovery (`OFF`): we still restrict to loopback, the closest RustDDS offers.
    Off,
}

/// DDS settings taken from the environment, as rcl reads them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DdsEnvironment {
    /// `ROS_DOMAIN_ID`, 0 when unset.
    pub domain_id: u16,
    pub discovery_range: DiscoveryRange,
}

/// A variable with a value we cannot use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EnvironmentError {
    pub variable: &'static str,
    pub value: String,
    pub reason: &'static str,
}

impl fmt::Display for EnvironmentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "environment variable {}='{}': {}",
            self.variable, self.value, self.reason
        )
    }
}

impl std::error::Error for EnvironmentError {}

/// Largest domain id whose RTPS ports fit in 16 bits with the default port mapping
/// (rcl accepts 0–232 on Linux).
pub const MAX_DOMAIN_ID: u16 = 232;

impl DdsEnvironment {
    /// Reads the process environment.
    pub fn from_process() -> Result<Self, EnvironmentError> {
        Self::from_lookup(|name| std::env::var(name).ok())
    }

    /// Reads the variables through `lookup` (testable without touching the environment).
    pub fn from_lookup(lookup: impl Fn(&str) -> Option<String>) -> Result<Self, EnvironmentError> {
        let domain_id = match lookup("ROS_DOMAIN_ID").map(|v| v.trim().to_string()) {
            None => 0,
            Some(v) if v.is_empty() => 0,
            Some(v) => match v.parse::<u16>() {
                Ok(id) if id <= MAX_DOMAIN_ID => id,
                _ => {
                    return Err(EnvironmentError {
                        variable: "ROS_DOMAIN_ID",
                        value: v,
                        reason: "must be an integer from 0 to 232",
                    })
                }
            },
        };
        let localhost_only = match lookup("ROS_LOCALHOST_ONLY").as_deref().map(str::trim) {
            None | Some("") | Some("0") => false,
            Some("1") => true,
            Some(other) => {
                return Err(EnvironmentError {
                    variable: "ROS_LOCALHOST_ONLY",
                    value: other.to_string(),
                    reason: "must be 0 or 1",
                })
            }
        };
        let range = match lookup("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .as_deref()
            .map(str::trim)
        {
            None | Some("") | Some("SYSTEM_DEFAULT") | Some("SUBNET") => DiscoveryRange::Subnet,
            Some("LOCALHOST") => DiscoveryRange::Localhost,
            Some("OFF") => DiscoveryRange::Off,
            Some(other) => {
                return Err(EnvironmentError {
                    variable: "ROS_AUTOMATIC_DISCOVERY_RANGE",
                    value: other.to_string(),
                    reason: "must be one of SUBNET, LOCALHOST, OFF, SYSTEM_DEFAULT",
                })
            }
        };
        let discovery_range = if localhost_only && range == DiscoveryRange::Subnet {
            DiscoveryRange::Localhost
        } else {
            range
        };
        Ok(DdsEnvironment {
            domain_id,
            discovery_range,
        })
    }

    /// True when DDS must stay on 127.0.0.1.
    pub fn loopback_only(&self) -> bool {
        self.discovery_range != DiscoveryRange::Subnet
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> Result<DdsEnvironment, EnvironmentError> {
        let pairs: Vec<(String, String)> = pairs
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        DdsEnvironment::from_lookup(|name| {
            pairs
                .iter()
                .find(|(k, _)| k == name)
                .map(|(_, v)| v.clone())
        })
    }

    #[test]
    fn defaults_are_domain_zero_on_every_interface() {
        let e = env(&[]).unwrap();
        assert_eq!(e.domain_id, 0);
        assert!(!e.loopback_only());
    }

    #[test]
    fn domain_id_is_read_and_checked() {
        assert_eq!(env(&[("ROS_DOMAIN_ID", "42")]).unwrap().domain_id, 42);
        assert_eq!(env(&[("ROS_DOMAIN_ID", " 7 ")]).unwrap().domain_id, 7);
        for bad in ["-1", "233", "abc", "1.5", "70000"] {
            let e = env(&[("ROS_DOMAIN_ID", bad)]).unwrap_err();
            assert_eq!(e.variable, "ROS_DOMAIN_ID");
            assert!(e.to_string().contains(bad), "{e}");
        }
    }

    #[test]
    fn localhost_restrictions() {
        assert!(env(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap().loopback_only());
        assert!(!env(&[("ROS_LOCALHOST_ONLY", "0")]).unwrap().loopback_only());
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")])
            .unwrap()
            .loopback_only());
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")])
            .unwrap()
            .loopback_only());
        assert!(!env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")])
            .unwrap()
            .loopback_only());
        assert!(env(&[("ROS_LOCALHOST_ONLY", "yes")]).is_err());
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "everywhere")]).is_err());
    }
}
