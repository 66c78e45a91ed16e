//! One joint's fault: what goes wrong and when.

use serde::{Deserialize, Serialize};

use super::{FaultModel, FaultSchedule};
use crate::error::Result;
use crate::CoreError;

/// A fault of one joint: its [`FaultModel`] while active, and the
/// [`FaultSchedule`] saying when it is active.
///
/// ```
/// use ftc_core::fault::{FaultModel, FaultSchedule, JointFault};
/// // The authors' fault: the joint is driven to 0 rad for the whole episode.
/// let f = JointFault { model: FaultModel::StuckAt(0.0), schedule: FaultSchedule::Always };
/// assert!(f.validate().is_ok());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFault {
    /// How the joint misbehaves while the fault is active.
    pub model: FaultModel,
    /// When the fault is active.
    pub schedule: FaultSchedule,
}

impl JointFault {
    /// The authors' fault (`stuck_at: 0.0`) with the given schedule.
    pub const fn authors(schedule: FaultSchedule) -> Self {
        Self {
            model: FaultModel::StuckAt(0.0),
            schedule,
        }
    }

    /// Checks the parameters: a `weak` scale within [0, 1], a finite
    /// `stuck_at` position, a window with `start < end`, dwell times with
    /// `1 ≤ min ≤ max`. Errors are [`CoreError::InvalidValue`] naming the
    /// field (`model.weak`, `schedule.window.end`, ...) and the value.
    pub fn validate(&self) -> Result<()> {
        validate_model(&self.model)?;
        self.schedule.validate()
    }
}

fn validate_model(model: &FaultModel) -> Result<()> {
    match *model {
        FaultModel::Weak(s) if !(0.0..=1.0).contains(&s) => Err(CoreError::InvalidValue {
            field: "model.weak".to_owned(),
            value: s.to_string(),
            reason: "the effort scale must be within [0, 1]".to_owned(),
        }),
        FaultModel::StuckAt(v) if !v.is_finite() => Err(CoreError::InvalidValue {
            field: "model.stuck_at".to_owned(),
            value: v.to_string(),
            reason: "the position (rad or m) must be finite".to_owned(),
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(e: CoreError) -> (String, String) {
        match e {
            CoreError::InvalidValue { field, value, .. } => (field, value),
            other => panic!("expected InvalidValue, got {other:?}"),
        }
    }

    #[test]
    fn valid_faults_pass() {
        for model in [
            FaultModel::Locked,
            FaultModel::Limp,
            FaultModel::StuckAt(-1.2),
            FaultModel::Weak(0.0),
            FaultModel::Weak(1.0),
        ] {
            assert!(JointFault {
                model,
                schedule: FaultSchedule::Intermittent
            }
            .validate()
            .is_ok());
        }
    }

    #[test]
    fn weak_scale_outside_unit_interval_is_refused_with_its_value() {
        for s in [2.0, -0.1, f64::NAN] {
            let e = JointFault {
                model: FaultModel::Weak(s),
                schedule: FaultSchedule::Always,
            }
            .validate()
            .unwrap_err();
            assert_eq!(field_of(e), ("model.weak".to_owned(), s.to_string()));
        }
    }

    #[test]
    fn non_finite_stuck_at_is_refused() {
        let e = JointFault {
            model: FaultModel::StuckAt(f64::INFINITY),
            schedule: FaultSchedule::Always,
        }
        .validate()
        .unwrap_err();
        assert_eq!(field_of(e), ("model.stuck_at".to_owned(), "inf".to_owned()));
    }

    #[test]
    fn schedule_errors_come_through() {
        let e = JointFault::authors(FaultSchedule::Window {
            start: 200,
            end: 100,
        })
        .validate()
        .unwrap_err();
        assert_eq!(
            field_of(e),
            ("schedule.window.end".to_owned(), "100".to_owned())
        );
    }

    #[test]
    fn yaml_form() {
        let f: JointFault =
            serde_yaml::from_str("model: { weak: 0.3 }\nschedule: second_half\n").unwrap();
        assert_eq!(
            f,
            JointFault {
                model: FaultModel::Weak(0.3),
                schedule: FaultSchedule::second_half()
            }
        );
        let f: JointFault = serde_yaml::from_str("model: locked\nschedule: always\n").unwrap();
        assert_eq!(f.model, FaultModel::Locked);
        assert!(
            serde_yaml::from_str::<JointFault>("model: limp\nschedule: always\njoint: x\n")
                .is_err()
        );
    }
}
