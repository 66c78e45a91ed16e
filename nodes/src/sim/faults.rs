//! Faults between the ROS vocabulary (`InjectFault`, `FaultStatus`,
//! `/diagnostics` text) and `ftc_core::fault`.

use std::fmt;

use ftc_core::fault::{ActiveFault, FaultModel, FaultSchedule, JointFault};
use ftc_msgs::ftc_interfaces::{FaultStatus, InjectFaultRequest as Req};

use crate::faults::{FaultCommand, FaultModelSpec, FaultScheduleSpec};

/// The core fault of a checked `InjectFault` request.
pub fn joint_fault(cmd: &FaultCommand) -> JointFault {
    let model = match cmd.model {
        FaultModelSpec::Locked => FaultModel::Locked,
        FaultModelSpec::StuckAt(v) => FaultModel::StuckAt(v),
        FaultModelSpec::Limp => FaultModel::Limp,
        FaultModelSpec::Weak(k) => FaultModel::Weak(k),
    };
    let schedule = match cmd.schedule {
        FaultScheduleSpec::Always => FaultSchedule::Always,
        FaultScheduleSpec::FirstHalf { switch } => FaultSchedule::FirstHalf { switch },
        FaultScheduleSpec::SecondHalf { switch } => FaultSchedule::SecondHalf { switch },
        FaultScheduleSpec::Intermittent => FaultSchedule::Intermittent,
        FaultScheduleSpec::IntermittentDwell {
            min_on,
            max_on,
            min_off,
            max_off,
        } => FaultSchedule::IntermittentDwell {
            min_on,
            max_on,
            min_off,
            max_off,
        },
        FaultScheduleSpec::Window { start, end } => FaultSchedule::Window { start, end },
    };
    JointFault { model, schedule }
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

/// A fault as one line of text: `stuck_at 0.000 rad, schedule always`.
pub struct Configured<'a> {
    /// The fault.
    pub fault: &'a JointFault,
    /// Unit of the joint's position (`rad` or `m`).
    pub unit: &'a str,
}

impl fmt::Display for Configured<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.fault.model {
            FaultModel::StuckAt(v) => write!(f, "stuck_at {v:.3} {}", self.unit)?,
            FaultModel::Weak(k) => write!(f, "weak (effort x{k:.2})")?,
            FaultModel::Locked => f.write_str("locked")?,
            FaultModel::Limp => f.write_str("limp")?,
        }
        match self.fault.schedule {
            FaultSchedule::Always => f.write_str(", schedule always"),
            FaultSchedule::FirstHalf { switch } => {
                write!(f, ", schedule first_half (steps < {switch})")
            }
            FaultSchedule::SecondHalf { switch } => {
                write!(f, ", schedule second_half (steps >= {switch})")
            }
            FaultSchedule::Intermittent => f.write_str(", schedule intermittent"),
            FaultSchedule::IntermittentDwell {
                min_on,
                max_on,
                min_off,
                max_off,
            } => write!(
                f,
                ", schedule intermittent_dwell (on {min_on}-{max_on}, off {min_off}-{max_off} steps)"
            ),
            FaultSchedule::Window { start, end } => {
                write!(f, ", schedule window (steps {start}..{end})")
            }
        }
    }
}

/// An active fault as `/diagnostics` shows it: `stuck_at 0.00 rad since t=2.10 s`.
pub struct Active<'a> {
    /// The fault the driver reports.
    pub fault: &'a ActiveFault,
    /// Unit of the joint's position (`rad` or `m`).
    pub unit: &'a str,
}

impl fmt::Display for Active<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.fault;
        let unit = self.unit;
        match a.model {
            FaultModel::Locked => write!(f, "locked at {:.2} {unit}", a.held_position)?,
            FaultModel::StuckAt(_) => write!(f, "stuck_at {:.2} {unit}", a.held_position)?,
            FaultModel::Limp => f.write_str("limp (no torque)")?,
            FaultModel::Weak(k) => write!(f, "weak (effort x{k:.2})")?,
        }
        write!(f, " since t={:.2} s", a.since)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::parse_inject_fault;

    const JOINTS: [&str; 3] = ["panda_joint1", "panda_joint2", "panda_joint3"];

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
        let fault = joint_fault(&cmd);
        assert_eq!(fault.model, FaultModel::StuckAt(0.25));
        assert_eq!(fault.schedule, FaultSchedule::Window { start: 10, end: 20 });
        assert!(fault.validate().is_ok());
        assert_eq!(
            fault_status("panda_joint3", &fault, true),
            cmd.to_status(true)
        );
    }

    #[test]
    fn active_faults_read_like_the_brief_says() {
        let a = ActiveFault {
            model: FaultModel::StuckAt(0.0),
            held_position: 0.0,
            since: 2.1,
        };
        let text = Active {
            fault: &a,
            unit: "rad",
        }
        .to_string();
        assert_eq!(text, "stuck_at 0.00 rad since t=2.10 s");
        let f = JointFault {
            model: FaultModel::Weak(0.3),
            schedule: FaultSchedule::second_half(),
        };
        let text = Configured {
            fault: &f,
            unit: "rad",
        }
        .to_string();
        assert_eq!(
            text,
            "weak (effort x0.30), schedule second_half (steps >= 255)"
        );
    }
}
