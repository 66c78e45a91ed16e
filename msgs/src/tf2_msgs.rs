//! `tf2_msgs`: the message of `/tf` and `/tf_static`.
//!
//! Not among the PyPI wheels of ROS 2 Jazzy: the `tf2_msgs` interface
//! package in `msgs/tf2_msgs` (this one message) is built for the tests as
//! `ftc_interfaces` is (`scripts/build-interfaces.sh`).

use serde::{Deserialize, Serialize};

use crate::{geometry_msgs::TransformStamped, ros_message};

/// `tf2_msgs/TFMessage`: transforms between frames, each stamped.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}
ros_message!(TFMessage, "tf2_msgs", "TFMessage");
