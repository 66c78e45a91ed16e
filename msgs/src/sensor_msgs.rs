//! `sensor_msgs`: joint states.

use serde::{Deserialize, Serialize};

use crate::{ros_message, std_msgs::Header};

/// `sensor_msgs/JointState`: measured state of a set of joints, as
/// ros2_control publishes it on `/joint_states`.
///
/// `position`, `velocity` and `effort` are each either empty or as long as
/// `name`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Time of the measurement.
    pub header: Header,
    /// Joint names, e.g. `panda_joint1`.
    pub name: Vec<String>,
    /// Positions, in rad (revolute) or m (prismatic).
    pub position: Vec<f64>,
    /// Velocities, in rad/s or m/s.
    pub velocity: Vec<f64>,
    /// Efforts, in N·m or N.
    pub effort: Vec<f64>,
}
ros_message!(JointState, "sensor_msgs", "JointState");

impl JointState {
    /// A message for `names` with position, velocity and effort sized to
    /// match (all zero), to be filled in place every cycle.
    pub fn with_names<S: AsRef<str>>(names: &[S]) -> Self {
        let n = names.len();
        Self {
            header: Header::default(),
            name: names.iter().map(|s| s.as_ref().to_owned()).collect(),
            position: vec![0.0; n],
            velocity: vec![0.0; n],
            effort: vec![0.0; n],
        }
    }
}
