//! rosbag2 bags in MCAP (see Cargo.toml description).
