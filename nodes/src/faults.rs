//! Faults in the ROS vocabulary (`ftc_interfaces/InjectFault` requests,
//! `FaultStatus`) and in ftc-core's terms, both ways.
//!
//! [`parse_inject_fault`] turns a request into a [`FaultCommand`] (the joint
//! and its [`JointFault`]) or a [`FaultRequestError`] naming the bad field
//! and value; the service answers `success: false` with that message. The
//! rules are ftc-core's ([`JointFault::validate`]); the wording is the
//! request's (its field names, `start_step`, `min_on_steps`, ...), so a
//! caller sees what to change in what it sent. [`fault_status`] is the way
//! back, for `EpisodeStatus`.

use ftc_core::{
    fault::{FaultModel, FaultSchedule, JointFault, DEFAULT_SWITCH_STEP},
    CoreError,
};
use ftc_msgs::ftc_interfaces::{FaultStatus, InjectFaultRequest as Req, InjectFaultResponse};

/// A checked fault request.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultCommand {
    /// Joint name.
    pub joint: String,
    /// Index of the joint in the list it was checked against.
    pub joint_index: usize,
    /// What goes wrong, and when (validated by ftc-core).
    pub fault: JointFault,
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
    /// An `onset` whose latest step comes before its earliest.
    #[error(
        "an \"onset\" needs start_step <= end_step (earliest and latest onset step), got start_step={start_step} end_step={end_step}"
    )]
    BadOnset {
        /// Earliest onset step given.
        start_step: u32,
        /// Latest onset step given.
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
    /// Refused by one of ftc-core's rules this module has no wording of its
    /// own for (its message names the field and the value).
    #[error("{0}")]
    Invalid(String),
}

/// Checks a request against the joints `joints` (in driver order). The
/// joint is checked first, then the model, then the schedule; the first
/// bad one is reported.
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
    let model = model(req)?;
    let schedule = schedule(req)?;
    Ok(FaultCommand {
        joint: req.joint.clone(),
        joint_index,
        fault: JointFault { model, schedule },
    })
}

/// The request's `model` and `value`, checked by ftc-core's rules.
fn model(req: &Req) -> Result<FaultModel, FaultRequestError> {
    // Finite first, for every model that reads `value`: ftc-core would call
    // a NaN `weak` factor out of [0, 1], which hides what is wrong with it.
    let value = || {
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
        Req::MODEL_LOCKED => FaultModel::Locked,
        Req::MODEL_LIMP => FaultModel::Limp,
        Req::MODEL_STUCK_AT => FaultModel::StuckAt(value()?),
        Req::MODEL_WEAK => FaultModel::Weak(value()?),
        other => {
            return Err(FaultRequestError::UnknownModel {
                model: other.to_owned(),
            })
        }
    };
    // The model alone (with a schedule that has no rules), so that a bad
    // model is reported before the schedule is read.
    JointFault {
        model,
        schedule: FaultSchedule::Always,
    }
    .validate()
    .map_err(|e| match model {
        FaultModel::Weak(value) => FaultRequestError::WeakFactorOutOfRange { value },
        _ => FaultRequestError::Invalid(e.to_string()),
    })?;
    Ok(model)
}

/// The request's `schedule` and its step fields, checked by ftc-core's
/// rules ([`FaultSchedule::validate`]).
fn schedule(req: &Req) -> Result<FaultSchedule, FaultRequestError> {
    let switch = if req.start_step == 0 {
        DEFAULT_SWITCH_STEP
    } else {
        req.start_step
    };
    let schedule = match req.schedule.as_str() {
        Req::SCHEDULE_ALWAYS => FaultSchedule::Always,
        Req::SCHEDULE_FIRST_HALF => FaultSchedule::FirstHalf { switch },
        Req::SCHEDULE_SECOND_HALF => FaultSchedule::SecondHalf { switch },
        Req::SCHEDULE_INTERMITTENT => FaultSchedule::Intermittent,
        Req::SCHEDULE_INTERMITTENT_DWELL => FaultSchedule::IntermittentDwell {
            min_on: req.min_on_steps,
            max_on: req.max_on_steps,
            min_off: req.min_off_steps,
            max_off: req.max_off_steps,
        },
        Req::SCHEDULE_WINDOW => FaultSchedule::Window {
            start: req.start_step,
            end: req.end_step,
        },
        // Both 0 (the message's defaults): ftc-core's default bounds.
        Req::SCHEDULE_ONSET if req.start_step == 0 && req.end_step == 0 => FaultSchedule::onset(),
        Req::SCHEDULE_ONSET => FaultSchedule::Onset {
            min_step: req.start_step,
            max_step: req.end_step,
        },
        other => {
            return Err(FaultRequestError::UnknownSchedule {
                schedule: other.to_owned(),
            })
        }
    };
    schedule
        .validate()
        .map_err(|e| schedule_refused(req, &schedule, e))?;
    Ok(schedule)
}

/// ftc-core's refusal of `schedule` in the request's terms.
fn schedule_refused(req: &Req, schedule: &FaultSchedule, e: CoreError) -> FaultRequestError {
    match (schedule, &e) {
        (FaultSchedule::Window { start, end }, _) => FaultRequestError::EmptyWindow {
            start_step: *start,
            end_step: *end,
        },
        (FaultSchedule::Onset { min_step, max_step }, _) => FaultRequestError::BadOnset {
            start_step: *min_step,
            end_step: *max_step,
        },
        // ftc-core names the bound it refuses `schedule.intermittent_dwell.{min,max}_{on,off}`.
        (FaultSchedule::IntermittentDwell { .. }, CoreError::InvalidValue { field, .. }) => {
            if field.ends_with("_off") {
                FaultRequestError::BadDwell {
                    which: "off",
                    min: req.min_off_steps,
                    max: req.max_off_steps,
                }
            } else {
                FaultRequestError::BadDwell {
                    which: "on",
                    min: req.min_on_steps,
                    max: req.max_on_steps,
                }
            }
        }
        _ => FaultRequestError::Invalid(e.to_string()),
    }
}

impl FaultCommand {
    /// The fault as `EpisodeStatus` reports it.
    pub fn to_status(&self, active: bool) -> FaultStatus {
        fault_status(&self.joint, &self.fault, active)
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
                cmd.joint, cmd.fault.model, cmd.fault.schedule
            ),
        },
        Err(e) => InjectFaultResponse {
            success: false,
            message: e.to_string(),
        },
    }
}

/// The model's `InjectFault` name and parameter.
pub fn model_name(model: &FaultModel) -> (&'static str, f64) {
    match *model {
        FaultModel::Locked => (Req::MODEL_LOCKED, 0.0),
        FaultModel::StuckAt(v) => (Req::MODEL_STUCK_AT, v),
        FaultModel::Limp => (Req::MODEL_LIMP, 0.0),
        FaultModel::Weak(k) => (Req::MODEL_WEAK, k),
    }
}

/// The schedule's `InjectFault` name, `start_step` and `end_step`.
pub fn schedule_name(schedule: &FaultSchedule) -> (&'static str, u32, u32) {
    match *schedule {
        FaultSchedule::Always => (Req::SCHEDULE_ALWAYS, 0, 0),
        FaultSchedule::FirstHalf { switch } => (Req::SCHEDULE_FIRST_HALF, switch, 0),
        FaultSchedule::SecondHalf { switch } => (Req::SCHEDULE_SECOND_HALF, switch, 0),
        FaultSchedule::Intermittent => (Req::SCHEDULE_INTERMITTENT, 0, 0),
        FaultSchedule::IntermittentDwell { .. } => (Req::SCHEDULE_INTERMITTENT_DWELL, 0, 0),
        FaultSchedule::Window { start, end } => (Req::SCHEDULE_WINDOW, start, end),
        FaultSchedule::Onset { min_step, max_step } => (Req::SCHEDULE_ONSET, min_step, max_step),
    }
}

/// The `FaultStatus` of `fault` on `joint`.
pub fn fault_status(joint: &str, fault: &JointFault, active: bool) -> FaultStatus {
    let (model, value) = model_name(&fault.model);
    let (schedule, start_step, end_step) = schedule_name(&fault.schedule);
    FaultStatus {
        joint: joint.to_owned(),
        model: model.to_owned(),
        value,
        schedule: schedule.to_owned(),
        start_step,
        end_step,
        active,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_interface_names_the_faults_as_core_does() {
        // One vocabulary: the InjectFault constants (checked against the
        // .srv file by msgs/tests) are core's fault model and schedule names.
        assert_eq!(&Req::MODELS[..], FaultModel::NAMES);
        assert_eq!(&Req::SCHEDULES[..], FaultSchedule::NAMES);
        assert_eq!(Req::DEFAULT_SWITCH_STEP, DEFAULT_SWITCH_STEP);
    }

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
        assert_eq!(cmd.fault, JointFault::authors(FaultSchedule::Always));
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
        assert_eq!(
            cmd.fault.schedule,
            FaultSchedule::SecondHalf { switch: 255 }
        );
        let r = Req {
            start_step: 200,
            ..req("panda_joint3", "locked", 0.0, "first_half")
        };
        let cmd = parse_inject_fault(&r, &JOINTS).unwrap();
        assert_eq!(cmd.fault.schedule, FaultSchedule::FirstHalf { switch: 200 });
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
            cmd.fault.schedule,
            FaultSchedule::IntermittentDwell {
                min_on: 10,
                max_on: 40,
                min_off: 20,
                max_off: 80
            }
        );
        for (bad, needle) in [
            (
                Req {
                    min_off_steps: 0,
                    ..r.clone()
                },
                "min_off_steps <= max_off_steps, got 0 and 80",
            ),
            (
                Req {
                    max_off_steps: 19,
                    ..r.clone()
                },
                "min_off_steps <= max_off_steps, got 20 and 19",
            ),
            (
                Req {
                    max_on_steps: 9,
                    ..r.clone()
                },
                "min_on_steps <= max_on_steps, got 10 and 9",
            ),
        ] {
            let err = parse_inject_fault(&bad, &JOINTS).unwrap_err().to_string();
            assert!(err.contains(needle), "{err}");
        }
    }

    #[test]
    fn bad_requests_name_the_bad_value() {
        let cases = [
            (req("panda_joint9", "locked", 0.0, "always"), "panda_joint9"),
            (req("panda_joint1", "broken", 0.0, "always"), "broken"),
            (req("panda_joint1", "locked", 0.0, "sometimes"), "sometimes"),
            (req("panda_joint1", "stuck_at", f64::NAN, "always"), "NaN"),
            (
                req("panda_joint1", "weak", f64::NAN, "always"),
                "must be finite",
            ),
            (
                req("panda_joint1", "weak", 1.5, "always"),
                "must be in [0, 1], got 1.5",
            ),
            (req("panda_joint1", "weak", -0.1, "sometimes"), "-0.1"),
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
    fn onset_takes_its_bounds_from_start_and_end_step() {
        let r = req("panda_joint3", "stuck_at", 0.0, "onset");
        let cmd = parse_inject_fault(&r, &JOINTS).unwrap();
        assert_eq!(cmd.fault.schedule, FaultSchedule::onset());
        let status = cmd.to_status(false);
        assert_eq!(
            (status.schedule.as_str(), status.start_step, status.end_step),
            ("onset", 10, 150)
        );
        let r = Req {
            start_step: 30,
            end_step: 30,
            ..r
        };
        let cmd = parse_inject_fault(&r, &JOINTS).unwrap();
        assert_eq!(
            cmd.fault.schedule,
            FaultSchedule::Onset {
                min_step: 30,
                max_step: 30
            }
        );
        let bad = Req {
            start_step: 90,
            end_step: 20,
            ..r
        };
        let err = parse_inject_fault(&bad, &JOINTS).unwrap_err().to_string();
        assert!(
            err.contains("start_step <= end_step") && err.contains("start_step=90 end_step=20"),
            "{err}"
        );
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
            cmd.fault.schedule,
            FaultSchedule::Window {
                start: 100,
                end: 250
            }
        );
        assert_eq!(cmd.to_status(false).start_step, 100);
        let resp = inject_fault_response(&Ok(cmd));
        assert_eq!(
            resp.message,
            "panda_joint2: Limp fault, schedule Window { start: 100, end: 250 }"
        );
    }

    #[test]
    fn a_request_maps_onto_the_core_fault_and_back_to_its_status() {
        let req = Req {
            joint: "panda_joint3".into(),
            model: "stuck_at".into(),
            value: 0.25,
            schedule: "window".into(),
            start_step: 10,
            end_step: 20,
            ..Req::default()
        };
        let cmd = parse_inject_fault(&req, &JOINTS).unwrap();
        assert_eq!(cmd.fault.model, FaultModel::StuckAt(0.25));
        assert_eq!(
            cmd.fault.schedule,
            FaultSchedule::Window { start: 10, end: 20 }
        );
        let status = cmd.to_status(true);
        assert_eq!(
            (
                status.joint.as_str(),
                status.model.as_str(),
                status.value,
                status.schedule.as_str(),
                status.start_step,
                status.end_step,
                status.active
            ),
            ("panda_joint3", "stuck_at", 0.25, "window", 10, 20, true)
        );
    }
}
