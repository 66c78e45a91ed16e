//! `std_srvs`: the two generic services, `Trigger` and `SetBool`.

use serde::{Deserialize, Serialize};

use crate::ros_service;

/// Request of `std_srvs/Trigger`. It has no fields in ROS; on the wire an
/// empty message carries one dummy byte, as rosidl generates it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerRequest {
    /// rosidl's placeholder member of an empty message; always 0.
    pub structure_needs_at_least_one_member: u8,
}

/// Response of `std_srvs/Trigger`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// Whether the action succeeded.
    pub success: bool,
    /// Informational text, e.g. why it failed.
    pub message: String,
}

ros_service!(
    /// `std_srvs/Trigger`: do something, and say whether it worked.
    Trigger, TriggerRequest, TriggerResponse, "std_srvs", "Trigger"
);

/// Request of `std_srvs/SetBool`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetBoolRequest {
    /// The value to set (e.g. enable / disable).
    pub data: bool,
}

/// Response of `std_srvs/SetBool`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetBoolResponse {
    /// Whether the value was set.
    pub success: bool,
    /// Informational text, e.g. why it failed.
    pub message: String,
}

ros_service!(
    /// `std_srvs/SetBool`: switch something on or off.
    SetBool, SetBoolRequest, SetBoolResponse, "std_srvs", "SetBool"
);
