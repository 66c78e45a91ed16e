//! `rosgraph_msgs`: the simulation clock.

use serde::{Deserialize, Serialize};

use crate::{builtin_interfaces::Time, ros_message};

/// `rosgraph_msgs/Clock`: the simulation time, published on `/clock`; nodes
/// with `use_sim_time` true take it as their time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    /// Current simulation time.
    pub clock: Time,
}
ros_message!(Clock, "rosgraph_msgs", "Clock");
