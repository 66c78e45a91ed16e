//! QoS profiles matching ROS 2's (rmw) defaults, for ros2-client.
//!
//! ros2-client's own `QosProfile::publisher_default()` is keep-last **1**,
//! while ROS's default for topics is reliable, volatile, keep-last **10**;
//! with depth 1 a reliable reader loses samples in bursts. Use these instead.
//!
//! A reliable RustDDS writer applies back-pressure: once `depth` samples are
//! unacknowledged by some reliable reader, `publish` waits (ros2-client's
//! default: up to 100 ms) for acknowledgements. A control loop must not stall
//! because one subscriber hangs, so [`realtime_topic`] fails fast instead
//! (the sample is dropped and `publish` returns an error the caller counts).

use std::time::Duration;

use ros2_client::{
    qos::{Durability, History, Reliability, WhenFull},
    QosProfile, ServiceMapping,
};

/// Depth of ROS's default topic profile (`rmw_qos_profile_default`).
pub const DEFAULT_DEPTH: usize = 10;

/// Depth of ROS's sensor-data profile (`rmw_qos_profile_sensor_data`).
pub const SENSOR_DATA_DEPTH: usize = 5;

/// Service mapping that rmw_fastrtps (ROS's default middleware) speaks.
pub const SERVICE_MAPPING: ServiceMapping = ServiceMapping::Enhanced;

/// How long a reliable publish may wait for acknowledgements in the
/// non-realtime profiles (ros2-client's default).
pub const DEFAULT_BLOCKING: Duration = Duration::from_millis(100);

/// A reliable profile with the given depth, volatile, that waits
/// [`DEFAULT_BLOCKING`] when its send window is full.
pub fn reliable(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(DEFAULT_BLOCKING),
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// ROS's default topic profile: reliable, volatile, keep-last 10. What
/// `rclpy` / `rclcpp` use when given just a depth of 10.
pub fn topic_default() -> QosProfile {
    reliable(DEFAULT_DEPTH)
}

/// Like [`topic_default`] but a publish never blocks the caller: when a
/// reliable reader has [`DEFAULT_DEPTH`] samples unacknowledged, the new
/// sample is refused at once. For publishers in a control loop
/// (`/joint_states`, episode status). Readers see the same profile as
/// [`topic_default`] (matching does not involve the full-window behaviour).
pub fn realtime_topic() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Fail,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: DEFAULT_DEPTH,
        })
}

/// ROS's sensor-data profile: best-effort, volatile, keep-last 5. A
/// best-effort reader matches a reliable writer, not the other way round.
pub fn sensor_data() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: SENSOR_DATA_DEPTH,
        })
}

/// A latched topic: reliable, transient-local, keep-last 1; late joiners get
/// the last sample (e.g. the active policy). Readers must ask for
/// transient-local too to get it.
pub fn latched() -> QosProfile {
    reliable(1).durability(Durability::TransientLocal)
}

/// `/clock`: reliable, volatile, keep-last 1, never blocking. Reliable so
/// that both reliable readers and rclpy's best-effort clock subscription
/// match it.
pub fn clock() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Fail,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}

/// ROS's services profile (`rmw_qos_profile_services_default`): reliable,
/// volatile, keep-last 10. Use with [`SERVICE_MAPPING`].
pub fn services() -> QosProfile {
    reliable(DEFAULT_DEPTH)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topic_default_is_ros_default_not_ros2_client_default() {
        let q = topic_default();
        assert!(matches!(q.reliability, Reliability::Reliable { .. }));
        assert_eq!(q.durability, Durability::Volatile);
        assert_eq!(q.history, History::KeepLast { depth: 10 });
        assert_ne!(q.history, QosProfile::publisher_default().history);
    }

    #[test]
    fn realtime_topic_never_waits() {
        assert_eq!(
            realtime_topic().reliability,
            Reliability::Reliable {
                when_full: WhenFull::Fail
            }
        );
        assert_eq!(realtime_topic().history, topic_default().history);
    }

    #[test]
    fn sensor_data_is_best_effort_depth_5() {
        assert_eq!(sensor_data().reliability, Reliability::BestEffort);
        assert_eq!(sensor_data().history, History::KeepLast { depth: 5 });
    }

    #[test]
    fn services_are_reliable() {
        assert!(matches!(
            services().reliability,
            Reliability::Reliable { .. }
        ));
        assert_eq!(SERVICE_MAPPING, ServiceMapping::Enhanced);
        assert_eq!(latched().durability, Durability::TransientLocal);
    }
}
