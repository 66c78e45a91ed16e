//! Checking `ftc_interfaces/InjectFault` requests where they arrive.
//!
//! [`parse_inject_fault`] turns a request into a typed [`FaultCommand`] or a
//! [`FaultRequestError`] naming the bad field and value; the service answers
//! `success: false` with that message. The types mirror `ftc_core::fault`
//! (`FaultModel`, `FaultSchedule`), so the simulator node maps them one to
//! one.

use ftc_msgs::ftc_interfaces::{FaultStatus, InjectFaultRequest as Req, InjectFaultResponse};

/// How the joint misbehaves (mirrors `ftc_core::fault::FaultModel`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultModelSpec {
    /// Frozen at the angle it had when the fault began.
    Locked,
    /// Driven to this position (rad, m for a finger).
    StuckAt(f64),
    /// No torque.
    Limp,
    /// Effort limit scaled by this factor in [0, 1].
    Weak(f64),
}

/// When the fault acts (mirrors `ftc_core::fault::FaultSchedule`; steps are
/// policy steps from the episode's reset).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultScheduleSpec {
    /// Every step.
    Always,
    /// From the reset until `switch` (exclusive).
    FirstHalf {
        /// Step at which the fault stops.
        switch: u32,
    },
    /// From `switch` on (the authors' `half_time`).
    SecondHalf {
        /// Step at which the fault starts.
        switch: u32,
    },
    /// The authors' `random` mode.
    Intermittent,
    /// On and off at random, each state held for a number of steps drawn
    /// within its bounds.
    IntermittentDwell {
        /// Fewest steps on.
        min_on: u32,
        /// Most steps on.
        max_on: u32,
        /// Fewest steps off.
        min_off: u32,
        /// Most steps off.
        max_off: u32,
    },
    /// Steps `start..end`.
    Window {
        /// First step, inclusive.
        start: u32,
        /// Last step, exclusive.
        end: u32,
    },
}

/// A checked fault request.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultCommand {
    /// Joint name.
    pub joint: String,
    /// Index of the joint in the list it was checked against.
    pub joint_index: usize,
    /// What goes wrong.
    pub model: FaultModelSpec,
    /// When.
    pub schedule: FaultScheduleSpec,
}

/// Why a fault request was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FaultRequestError {
    /// No joint of that name.
    #[error("unknown joint {joint:?}; joints are {known:?}")]
    UnknownJoint {
        /// Name given.
        joint: String,
        /// Names accepted.
        known: Vec<String>,
    },
    /// No fault model of that name.
    #[error("unknown fault model {model:?}; models are {:?}", Req::MODELS)]
    UnknownModel {
        /// Model given.
        model: String,
    },
    /// No schedule of that name.
    #[error("unknown schedule {schedule:?}; schedules are {:?}", Req::SCHEDULES)]
    UnknownSchedule {
        /// Schedule given.
        schedule: String,
    },
    /// `value` is NaN or infinite.
    #[error("value must be finite for model {model:?}, got {value}")]
    NonFiniteValue {
        /// Model given.
        model: String,
        /// Value given.
        value: f64,
    },
    /// A `weak` factor outside [0, 1].
    #[error("a \"weak\" factor must be in [0, 1], got {value}")]
    WeakFactorOutOfRange {
        /// Value given.
        value: f64,
    },
    /// A `window` that holds no step.
    #[error(
        "a \"window\" needs end_step > start_step, got start_step={start_step} end_step={end_step}"
    )]
    EmptyWindow {
        /// First step given.
        start_step: u32,
        /// Last step given.
        end_step: u32,
    },
    /// Dwell bounds of `intermittent_dwell` that are not `1 <= min <= max`.
    #[error(
        "\"intermittent_dwell\" needs 1 <= min_{which}_steps <= max_{which}_steps, got {min} and {max}"
    )]
    BadDwell {
        /// `"on"` or `"off"`.
        which: &'static str,
        /// Minimum given.
        min: u32,
        /// Maximum given.
        max: u32,
    },
}

/// Checks a request against the joints `joints` (in driver order).
pub fn parse_inject_fault<S: AsRef<str>>(
    req: &Req,
    joints: &[S],
) -> Result<FaultCommand, FaultRequestError> {
    let joint_index = joints
        .iter()
        .position(|j| j.as_ref() == req.joint)
        .ok_or_else(|| FaultRequestError::UnknownJoint {
            joint: req.joint.clone(),
            known: joints.iter().map(|j| j.as_ref().to_owned()).collect(),
        })?;
    let finite = || {
        if req.value.is_finite() {
            Ok(req.value)
        } else {
            Err(FaultRequestError::NonFiniteValue {
                model: req.model.clone(),
                value: req.value,
            })
        }
    };
    let model = match req.model.as_str() {
        Req::MODEL_LOCKED => FaultModelSpec::Locked,
        Req::MODEL_LIMP => FaultModelSpec::Limp,
        Req::MODEL_STUCK_AT => FaultModelSpec::StuckAt(finite()?),
        Req::MODEL_WEAK => {
            let v = finite()?;
            if !(0.0..=1.0).contains(&v) {
                return Err(FaultRequestError::WeakFactorOutOfRange { value: v });
            }
            FaultModelSpec::Weak(v)
        }
        other => {
            return Err(FaultRequestError::UnknownModel {
                model: other.to_owned(),
            })
        }
    };
    let switch = if req.start_step == 0 {
        Req::DEFAULT_SWITCH_STEP
    } else {
        req.start_step
    };
    let dwell = |which: &'static str, min: u32, max: u32| {
        if 1 <= min && min <= max {
            Ok(())
        } else {
            Err(FaultRequestError::BadDwell { which, min, max })
        }
    };
    let schedule = match req.schedule.as_str() {
        Req::SCHEDULE_ALWAYS => FaultScheduleSpec::Always,
        Req::SCHEDULE_FIRST_HALF => FaultScheduleSpec::FirstHalf { switch },
        Req::SCHEDULE_SECOND_HALF => FaultScheduleSpec::SecondHalf { switch },
        Req::SCHEDULE_INTERMITTENT => FaultScheduleSpec::Intermittent,
        Req::SCHEDULE_INTERMITTENT_DWELL => {
            dwell("on", req.min_on_steps, req.max_on_steps)?;
            dwell("off", req.min_off_steps, req.max_off_steps)?;
            FaultScheduleSpec::IntermittentDwell {
                min_on: req.min_on_steps,
                max_on: req.max_on_steps,
                min_off: req.min_off_steps,
                max_off: req.max_off_steps,
            }
        }
        Req::SCHEDULE_WINDOW => {
            if req.end_step <= req.start_step {
                return Err(FaultRequestError::EmptyWindow {
                    start_step: req.start_step,
                    end_step: req.end_step,
                });
            }
            FaultScheduleSpec::Window {
                start: req.start_step,
                end: req.end_step,
            }
        }
        other => {
            return Err(FaultRequestError::UnknownSchedule {
                schedule: other.to_owned(),
            })
        }
    };
    Ok(FaultCommand {
        joint: req.joint.clone(),
        joint_index,
        model,
        schedule,
    })
}

impl FaultCommand {
    /// The fault as `EpisodeStatus` reports it.
    pub fn to_status(&self, active: bool) -> FaultStatus {
        let (model, value) = match self.model {
            FaultModelSpec::Locked => (Req::MODEL_LOCKED, 0.0),
            FaultModelSpec::StuckAt(v) => (Req::MODEL_STUCK_AT, v),
            FaultModelSpec::Limp => (Req::MODEL_LIMP, 0.0),
            FaultModelSpec::Weak(v) => (Req::MODEL_WEAK, v),
        };
        let (schedule, start_step, end_step) = match self.schedule {
            FaultScheduleSpec::Always => (Req::SCHEDULE_ALWAYS, 0, 0),
            FaultScheduleSpec::FirstHalf { switch } => (Req::SCHEDULE_FIRST_HALF, switch, 0),
            FaultScheduleSpec::SecondHalf { switch } => (Req::SCHEDULE_SECOND_HALF, switch, 0),
            FaultScheduleSpec::Intermittent => (Req::SCHEDULE_INTERMITTENT, 0, 0),
            FaultScheduleSpec::IntermittentDwell { .. } => (Req::SCHEDULE_INTERMITTENT_DWELL, 0, 0),
            FaultScheduleSpec::Window { start, end } => (Req::SCHEDULE_WINDOW, start, end),
        };
        FaultStatus {
            joint: self.joint.clone(),
            model: model.to_owned(),
            value,
            schedule: schedule.to_owned(),
            start_step,
            end_step,
            active,
        }
    }
}

/// The service answer for a parse result: `success` and a message saying
/// what was configured or why not.
pub fn inject_fault_response(
    result: &Result<FaultCommand, FaultRequestError>,
) -> InjectFaultResponse {
    match result {
        Ok(cmd) => InjectFaultResponse {
            success: true,
            message: format!(
                "{}: {:?} fault, schedule {:?}",
                cmd.joint, cmd.model, cmd.schedule
            ),
        },
        Err(e) => InjectFaultResponse {
            success: false,
            message: e.to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const JOINTS: [&str; 3] = ["panda_joint1", "panda_joint2", "panda_joint3"];

    fn req(joint: &str, model: &str, value: f64, schedule: &str) -> Req {
        Req {
            joint: joint.into(),
            model: model.into(),
            value,
            schedule: schedule.into(),
            ..Req::default()
        }
    }

    #[test]
    fn the_authors_fault_parses() {
        let cmd =
            parse_inject_fault(&req("panda_joint3", "stuck_at", 0.0, "always"), &JOINTS).unwrap();
        assert_eq!(cmd.joint_index, 2);
        assert_eq!(cmd.model, FaultModelSpec::StuckAt(0.0));
        assert_eq!(cmd.schedule, FaultScheduleSpec::Always);
        let status = cmd.to_status(true);
        assert_eq!(
            (
                status.model.as_str(),
                status.schedule.as_str(),
                status.active
            ),
            ("stuck_at", "always", true)
        );
    }

    #[test]
    fn half_schedules_switch_at_255_unless_told() {
        let r = req("panda_joint3", "stuck_at", 0.0, "second_half");
        let cmd = parse_inject_fault(&r, &JOINTS).unwrap();
        assert_eq!(cmd.schedule, FaultScheduleSpec::SecondHalf { switch: 255 });
        let r = Req {
            start_step: 200,
            ..req("panda_joint3", "locked", 0.0, "first_half")
        };
        let cmd = parse_inject_fault(&r, &JOINTS).unwrap();
        assert_eq!(cmd.schedule, FaultScheduleSpec::FirstHalf { switch: 200 });
        assert_eq!(cmd.to_status(false).start_step, 200);
    }

    #[test]
    fn dwell_bounds_are_carried_and_checked() {
        let r = Req {
            min_on_steps: 10,
            max_on_steps: 40,
            min_off_steps: 20,
            max_off_steps: 80,
            ..req("panda_joint1", "limp", 0.0, "intermittent_dwell")
        };
        let cmd = parse_inject_fault(&r, &JOINTS).unwrap();
        assert_eq!(
            cmd.schedule,
            FaultScheduleSpec::IntermittentDwell {
                min_on: 10,
                max_on: 40,
                min_off: 20,
                max_off: 80
            }
        );
        let bad = Req {
            min_off_steps: 0,
            ..r
        };
        let err = parse_inject_fault(&bad, &JOINTS).unwrap_err().to_string();
        assert!(err.contains("min_off_steps"), "{err}");
    }

    #[test]
    fn bad_requests_name_the_bad_value() {
        let cases = [
            (req("panda_joint9", "locked", 0.0, "always"), "panda_joint9"),
            (req("panda_joint1", "broken", 0.0, "always"), "broken"),
            (req("panda_joint1", "locked", 0.0, "sometimes"), "sometimes"),
            (req("panda_joint1", "stuck_at", f64::NAN, "always"), "NaN"),
            (req("panda_joint1", "weak", 1.5, "always"), "1.5"),
            (req("panda_joint1", "locked", 0.0, "window"), "end_step=0"),
            (
                req("panda_joint1", "locked", 0.0, "intermittent_dwell"),
                "min_on_steps",
            ),
        ];
        for (r, needle) in cases {
            let err = parse_inject_fault(&r, &JOINTS).unwrap_err().to_string();
            assert!(err.contains(needle), "{err}");
            let resp = inject_fault_response(&Err(parse_inject_fault(&r, &JOINTS).unwrap_err()));
            assert!(!resp.success && resp.message.contains(needle));
        }
    }

    #[test]
    fn a_window_keeps_its_steps() {
        let r = Req {
            start_step: 100,
            end_step: 250,
            ..req("panda_joint2", "limp", f64::NAN, "window")
        };
        let cmd = parse_inject_fault(&r, &JOINTS).unwrap();
        assert_eq!(
            cmd.schedule,
            FaultScheduleSpec::Window {
                start: 100,
                end: 250
            }
        );
        assert_eq!(cmd.to_status(false).start_step, 100);
    }
}
