//! The QoS a topic's publisher offers, as rosbag2 records it.
//!
//! rosbag2 keeps, per topic, the offered QoS profiles of its publishers so
//! that `ros2 bag play` republishes with the same ones. In metadata version
//! 8 (Jazzy) and in the MCAP channel metadata they are a YAML list with
//! rmw's numeric enums: history 1 keep-last, reliability 1 reliable /
//! 2 best-effort, durability 1 transient-local / 2 volatile, liveliness 1
//! automatic; zero durations mean "the default".

use std::fmt::Write as _;

/// One publisher's offered QoS.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OfferedQos {
    /// Keep-last depth.
    pub depth: u32,
    /// Reliable, else best effort.
    pub reliable: bool,
    /// Transient local (latched), else volatile.
    pub transient_local: bool,
}

impl OfferedQos {
    /// ROS's default for topics: reliable, volatile, keep-last 10.
    pub const DEFAULT: Self = Self {
        depth: 10,
        reliable: true,
        transient_local: false,
    };
    /// A latched topic: reliable, transient-local, keep-last 1.
    pub const LATCHED: Self = Self {
        depth: 1,
        reliable: true,
        transient_local: true,
    };

    /// The YAML list rosbag2 stores for one publisher with this profile.
    pub fn to_yaml(self) -> String {
        let mut s = String::new();
        let zero = "{sec: 0, nsec: 0}";
        let _ = write!(
            s,
            "- history: 1\n  depth: {}\n  reliability: {}\n  durability: {}\n  deadline: {zero}\n  lifespan: {zero}\n  liveliness: 1\n  liveliness_lease_duration: {zero}\n  avoid_ros_namespace_conventions: false",
            self.depth,
            if self.reliable { 1 } else { 2 },
            if self.transient_local { 1 } else { 2 },
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_yaml_parses_as_rosbag2_expects() {
        let v: serde_yaml::Value = serde_yaml::from_str(&OfferedQos::LATCHED.to_yaml()).unwrap();
        let p = &v[0];
        assert_eq!(p["depth"], 1);
        assert_eq!(p["reliability"], 1);
        assert_eq!(p["durability"], 1);
        assert_eq!(p["deadline"]["nsec"], 0);
    }
}
