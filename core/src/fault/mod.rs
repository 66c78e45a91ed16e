//! Joint faults: what goes wrong ([`FaultModel`]), when ([`FaultSchedule`]),
//! the driver wrapper that applies them ([`FaultyDriver`]), and scenario files.

mod model;

pub use model::{ActiveFault, FaultModel};
