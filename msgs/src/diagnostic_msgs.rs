//! `diagnostic_msgs`: hardware health, as published on `/diagnostics`.

use serde::{Deserialize, Serialize};

use crate::{ros_message, std_msgs::Header};

/// `diagnostic_msgs/KeyValue`: one named value of a status.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValue {
    /// What the value is, e.g. `"position_rad"`.
    pub key: String,
    /// The value, as text.
    pub value: String,
}
ros_message!(KeyValue, "diagnostic_msgs", "KeyValue");

/// `diagnostic_msgs/DiagnosticStatus`: the health of one component.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// One of [`OK`](Self::OK), [`WARN`](Self::WARN), [`ERROR`](Self::ERROR),
    /// [`STALE`](Self::STALE).
    pub level: u8,
    /// Name of the component, e.g. `"panda_sim: panda_joint3"`.
    pub name: String,
    /// Human-readable summary of its state.
    pub message: String,
    /// Hardware identifier of the component.
    pub hardware_id: String,
    /// Named values describing its state.
    pub values: Vec<KeyValue>,
}
ros_message!(DiagnosticStatus, "diagnostic_msgs", "DiagnosticStatus");

impl DiagnosticStatus {
    /// Level: the component works.
    pub const OK: u8 = 0;
    /// Level: the component works, with a problem worth knowing.
    pub const WARN: u8 = 1;
    /// Level: the component does not work.
    pub const ERROR: u8 = 2;
    /// Level: no recent information about the component.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/DiagnosticArray`: the health of a set of components.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// When the statuses were taken.
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}
ros_message!(DiagnosticArray, "diagnostic_msgs", "DiagnosticArray");
