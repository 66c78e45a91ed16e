//! The action mapping: 9 values in [-1, 1] become increments of the joint
//! position targets, as in the authors' environment.

use crate::config::TaskConfig;
use crate::driver::JointLimits;
use crate::physics::NUM_JOINTS;

/// Length of the action: 7 arm joints, 2 fingers.
pub const ACTION_DIM: usize = NUM_JOINTS;

/// `targets += speed_scale · dt · clamp(a, ±clip) · action_scale`, then each
/// target clamped to its joint's limits. Returns how many action values were
/// non-finite (those are treated as 0: the joint's target holds).
pub fn apply_action(
    targets: &mut [f64; NUM_JOINTS],
    action: &[f32; ACTION_DIM],
    limits: &[JointLimits; NUM_JOINTS],
    cfg: &TaskConfig,
) -> usize {
    let a = &cfg.action;
    let dt = cfg.timing.control_dt_s();
    let from = *targets;
    offset_within_limits(&from, action, a.clip, limits, targets, |i, x| {
        let speed = if i < 7 {
            a.arm_speed_scale
        } else {
            a.finger_speed_scale
        };
        speed * dt * x * a.action_scale
    })
}

/// `out[i] = clamp(from[i] + offset(i, clamp(action[i], ±clip)))` to joint
/// `i`'s limits, a non-finite action entry read as 0; returns how many
/// were non-finite. The one per-joint rule of both action interfaces.
fn offset_within_limits(
    from: &[f64; NUM_JOINTS],
    action: &[f32; ACTION_DIM],
    clip: f64,
    limits: &[JointLimits; NUM_JOINTS],
    out: &mut [f64; NUM_JOINTS],
    offset: impl Fn(usize, f64) -> f64,
) -> usize {
    let mut non_finite = 0;
    for i in 0..NUM_JOINTS {
        let mut x = action[i] as f64;
        if !x.is_finite() {
            non_finite += 1;
            x = 0.0;
        }
        let t = from[i] + offset(i, x.clamp(-clip, clip));
        out[i] = t.clamp(limits[i].lower, limits[i].upper);
    }
    non_finite
}

/// How a policy's action becomes joint position targets: the one vocabulary
/// of the trainer (`--action-interface`), the policy contract
/// (`action_interface` in the ONNX metadata) and every runner of a policy.
///
/// Written as `increment` or `residual:<ik mode>:<arm rad>:<finger m>`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum ActionInterface {
    /// [`apply_action`]: the action moves the policy's own targets (the
    /// authors' mapping).
    #[default]
    Increment,
    /// The action corrects a classical controller's targets (residual RL).
    Residual(ResidualAction),
}

/// `targets = base controller's targets + scale · clamp(a, ±clip)`, then
/// each target clamped to its joint's limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResidualAction {
    /// The controller whose targets the action corrects (a non-oracle IK mode).
    pub base: crate::controller::IkMode,
    /// Largest correction of an arm joint's target, rad.
    pub arm_scale_rad: f64,
    /// Largest correction of a finger's target, m.
    pub finger_scale_m: f64,
}

impl ActionInterface {
    /// Parses `increment` or `residual:<ik mode>:<arm rad>:<finger m>`.
    pub fn parse(spec: &str) -> crate::error::Result<Self> {
        let bad = |reason: String| crate::error::CoreError::InvalidValue {
            field: "action interface".into(),
            value: spec.into(),
            reason,
        };
        if spec == "increment" {
            return Ok(Self::Increment);
        }
        let parts: Vec<&str> = spec.split(':').collect();
        let ["residual", base, arm, finger] = parts[..] else {
            return Err(bad(
                "expected `increment` or `residual:<ik mode>:<arm rad>:<finger m>`".into(),
            ));
        };
        let base = crate::controller::IkMode::from_name(base).map_err(|e| bad(e.to_string()))?;
        if base.is_oracle() {
            return Err(bad(format!(
                "`{}` needs the fault state, which a policy never sees",
                base.name()
            )));
        }
        let scale = |s: &str, what: &str| -> crate::error::Result<f64> {
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
                _ => Err(bad(format!("{what} scale `{s}` is not a positive number"))),
            }
        };
        Ok(Self::Residual(ResidualAction {
            base,
            arm_scale_rad: scale(arm, "the arm")?,
            finger_scale_m: scale(finger, "the finger")?,
        }))
    }

    /// The written form that [`ActionInterface::parse`] reads.
    pub fn spec(&self) -> String {
        match self {
            Self::Increment => "increment".into(),
            Self::Residual(r) => format!(
                "residual:{}:{}:{}",
                r.base.name(),
                r.arm_scale_rad,
                r.finger_scale_m
            ),
        }
    }
}

/// [`ResidualAction`]'s mapping: `out = base + scale · clamp(a, ±clip)`,
/// clamped to the limits. Returns how many action values were non-finite
/// (those are treated as 0: the base's target stands).
pub fn apply_residual(
    base: &[f64; NUM_JOINTS],
    action: &[f32; ACTION_DIM],
    residual: &ResidualAction,
    limits: &[JointLimits; NUM_JOINTS],
    cfg: &TaskConfig,
    out: &mut [f64; NUM_JOINTS],
) -> usize {
    offset_within_limits(base, action, cfg.action.clip, limits, out, |i, x| {
        let scale = if i < 7 {
            residual.arm_scale_rad
        } else {
            residual.finger_scale_m
        };
        scale * x
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_interface_reads_back_what_it_writes() {
        for spec in ["increment", "residual:ik-fault-aware:0.1:0.01"] {
            assert_eq!(ActionInterface::parse(spec).unwrap().spec(), spec);
        }
    }

    #[test]
    fn oracle_bases_unknown_modes_and_bad_scales_are_refused() {
        for (spec, says) in [
            ("residual:ik-fault-aware-oracle:0.1:0.01", "fault state"),
            ("residual:ik-teleport:0.1:0.01", "ik-teleport"),
            ("residual:ik:-1:0.01", "not a positive number"),
            ("residual:ik:0.1", "expected"),
            ("delta", "expected"),
        ] {
            let e = ActionInterface::parse(spec).unwrap_err().to_string();
            assert!(e.contains(says), "{spec}: {e}");
        }
    }
}
