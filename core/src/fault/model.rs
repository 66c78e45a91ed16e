//! What goes wrong with a faulty joint.

use serde::{Deserialize, Serialize};

/// How a faulty joint misbehaves while its fault is active.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum FaultModel {
    /// Frozen by its brake at the angle it had when the fault began; commands ignored.
    Locked,
    /// Driven to a fixed position (rad or m) whatever the command: the
    /// authors' fault, `stuck_at: 0.0`.
    StuckAt(f64),
    /// No torque at all (an unpowered joint: it sags under gravity).
    Limp,
    /// Effort limit scaled by this factor in [0, 1].
    Weak(f64),
}

/// A fault that is active now, as a driver reports it for `/diagnostics`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveFault {
    /// The fault model.
    pub model: FaultModel,
    /// For `Locked` and `StuckAt`: the position held (rad or m); else NaN.
    pub held_position: f64,
    /// Simulated time the fault became active, in s.
    pub since: f64,
}
