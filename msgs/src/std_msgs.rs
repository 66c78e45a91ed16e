//! `std_msgs`: header, string and the multi-array used for forward commands.

use serde::{Deserialize, Serialize};

use crate::{builtin_interfaces::Time, ros_message};

/// `std_msgs/Header`: time stamp and coordinate frame of a message.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    /// When the data was measured (or the simulation time of the step).
    pub stamp: Time,
    /// Coordinate frame the data is expressed in; empty when none applies.
    pub frame_id: String,
}
ros_message!(Header, "std_msgs", "Header");

/// `std_msgs/String`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}
ros_message!(StringMsg, "std_msgs", "String");

/// `std_msgs/MultiArrayDimension`: one dimension of a multi-array layout.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Label of the dimension, e.g. `"joints"`.
    pub label: String,
    /// Number of elements along this dimension.
    pub size: u32,
    /// Stride of this dimension (elements in it and all inner dimensions).
    pub stride: u32,
}
ros_message!(MultiArrayDimension, "std_msgs", "MultiArrayDimension");

/// `std_msgs/MultiArrayLayout`: how `data` of a multi-array is arranged.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// The dimensions, outermost first; empty for a plain vector.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front of `data`.
    pub data_offset: u32,
}
ros_message!(MultiArrayLayout, "std_msgs", "MultiArrayLayout");

/// `std_msgs/Float64MultiArray`: what ros2_control's forward command
/// controllers take (one value per joint, in the controller's joint order).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// Layout of `data`; usually empty for a plain vector.
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f64>,
}
ros_message!(Float64MultiArray, "std_msgs", "Float64MultiArray");

impl Float64MultiArray {
    /// A plain vector (empty layout) holding `data`.
    pub fn from_slice(data: &[f64]) -> Self {
        Self {
            layout: MultiArrayLayout::default(),
            data: data.to_vec(),
        }
    }
}
