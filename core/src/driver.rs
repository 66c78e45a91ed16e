//! Simulated joint drivers: one per joint, between the command and the physics.
//!
//! A driver turns the commanded target into the drive the physics applies
//! during one control step, and reports its health. Faults are added by
//! wrapping: [`crate::fault::FaultyDriver`] wraps a healthy
//! [`SimulatedDriver`] and keeps the [`JointDriver`] interface.

use crate::fault::ActiveFault;

/// Position, velocity and effort limits of one joint, from the URDF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit in rad (revolute) or m (prismatic).
    pub lower: f64,
    /// Upper position limit in rad (revolute) or m (prismatic).
    pub upper: f64,
    /// Speed limit in rad/s or m/s.
    pub max_velocity: f64,
    /// Torque limit in N·m (revolute) or force limit in N (prismatic).
    pub max_effort: f64,
}

/// PD gains of a joint's position drive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveGains {
    /// Stiffness in N·m/rad (revolute) or N/m (prismatic).
    pub stiffness: f64,
    /// Damping in N·m·s/rad (revolute) or N·s/m (prismatic).
    pub damping: f64,
}

/// What a joint's encoder and torque sensor report.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointMeasurement {
    /// Position in rad or m.
    pub position: f64,
    /// Velocity in rad/s or m/s.
    pub velocity: f64,
    /// Drive effort in N·m or N (what the motor applied in the last substep).
    pub effort: f64,
}

/// The time of the control step being actuated.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepContext {
    /// Control step index in the episode, from 0.
    pub step: u32,
    /// Simulated time at the start of the step, in s.
    pub time: f64,
}

/// The drive a driver asks the physics to apply to its joint for one control step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Actuation {
    /// PD position drive toward `target`, its total effort (PD plus gravity
    /// compensation) clamped to `max_effort`.
    Drive {
        /// Target position in rad or m, already within the joint's limits.
        target: f64,
        /// Gains of the drive.
        gains: DriveGains,
        /// Effort limit in N·m or N.
        max_effort: f64,
        /// Whether the drive adds the model-based gravity torque, as the
        /// Franka controller does. An unpowered joint gets none.
        gravity_compensation: bool,
    },
    /// The joint's brake holds it at `position` (rad or m).
    Brake {
        /// Held position in rad or m.
        position: f64,
    },
    /// No torque at all: the joint moves under gravity and contact only.
    Limp,
}

/// Health of a driver, as `/diagnostics` reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DriverHealth {
    /// Working as commanded.
    Ok,
    /// A fault is active.
    Fault(ActiveFault),
}

/// One joint's driver.
pub trait JointDriver: Send {
    /// The joint's name (e.g. `panda_joint3`).
    fn name(&self) -> &str;
    /// The joint's limits.
    fn limits(&self) -> &JointLimits;
    /// Turns the commanded `target` (rad or m) into the drive for the
    /// control step `ctx`, given the joint's `measured` state at its start.
    fn actuate(&mut self, target: f64, measured: &JointMeasurement, ctx: &StepContext)
        -> Actuation;
    /// Whether the last [`JointDriver::actuate`] had to clamp the target
    /// into the joint's limits (so the clamp can be reported, never silent).
    fn target_was_clamped(&self) -> bool;
    /// Current health.
    fn health(&self) -> DriverHealth;
    /// Starts a new episode; `seed` seeds any randomness the driver uses.
    fn reset(&mut self, seed: u64);
}

/// A healthy simulated driver: clamps the target into the joint's limits and
/// drives it with PD gains and gravity compensation under the effort limit.
#[derive(Clone, Debug)]
pub struct SimulatedDriver {
    name: String,
    limits: JointLimits,
    gains: DriveGains,
    max_effort: f64,
    clamped: bool,
}

impl SimulatedDriver {
    /// A driver for joint `name` with its URDF `limits`, drive `gains`, and an
    /// actuator effort limit `max_effort` (N·m or N; the lower of this and the
    /// URDF limit applies).
    pub fn new(
        name: impl Into<String>,
        limits: JointLimits,
        gains: DriveGains,
        max_effort: f64,
    ) -> Self {
        Self {
            name: name.into(),
            limits,
            gains,
            max_effort: max_effort.min(limits.max_effort),
            clamped: false,
        }
    }

    /// The drive gains.
    pub fn gains(&self) -> DriveGains {
        self.gains
    }

    /// The effort limit in N·m or N.
    pub fn max_effort(&self) -> f64 {
        self.max_effort
    }
}

impl JointDriver for SimulatedDriver {
    fn name(&self) -> &str {
        &self.name
    }

    fn limits(&self) -> &JointLimits {
        &self.limits
    }

    fn actuate(
        &mut self,
        target: f64,
        _measured: &JointMeasurement,
        _ctx: &StepContext,
    ) -> Actuation {
        let clamped = target.clamp(self.limits.lower, self.limits.upper);
        self.clamped = clamped != target;
        Actuation::Drive {
            target: clamped,
            gains: self.gains,
            max_effort: self.max_effort,
            gravity_compensation: true,
        }
    }

    fn target_was_clamped(&self) -> bool {
        self.clamped
    }

    fn health(&self) -> DriverHealth {
        DriverHealth::Ok
    }

    fn reset(&mut self, _seed: u64) {
        self.clamped = false;
    }
}

/// A test fixture: panda_joint3's healthy driver with the shipped limits and
/// gains (docs/facts.md §2–3), shared by this module's and the fault wrappers' tests.
#[cfg(test)]
pub(crate) mod fixture {
    use super::*;

    /// The shipped arm drive gains: 80 N·m/rad, 4 N·m·s/rad.
    pub(crate) const GAINS: DriveGains = DriveGains {
        stiffness: 80.0,
        damping: 4.0,
    };

    /// panda_joint3: ±2.8973 rad, 2.175 rad/s, 87 N·m.
    pub(crate) fn j3() -> SimulatedDriver {
        SimulatedDriver::new(
            "panda_joint3",
            JointLimits {
                lower: -2.8973,
                upper: 2.8973,
                max_velocity: 2.175,
                max_effort: 87.0,
            },
            GAINS,
            87.0,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::fixture::j3;
    use super::*;

    #[test]
    fn target_beyond_limit_is_clamped_and_reported() {
        let mut d = j3();
        let a = d.actuate(4.0, &JointMeasurement::default(), &StepContext::default());
        assert!(matches!(a, Actuation::Drive { target, .. } if target == 2.8973));
        assert!(d.target_was_clamped());
        d.actuate(1.0, &JointMeasurement::default(), &StepContext::default());
        assert!(!d.target_was_clamped());
    }

    #[test]
    fn effort_limit_is_the_lower_of_actuator_and_urdf() {
        let d = SimulatedDriver::new(
            "panda_finger_joint1",
            JointLimits {
                lower: 0.0,
                upper: 0.04,
                max_velocity: 0.2,
                max_effort: 100.0,
            },
            DriveGains {
                stiffness: 2000.0,
                damping: 100.0,
            },
            200.0,
        );
        assert_eq!(d.max_effort(), 100.0);
    }
}
