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
    mut offset: impl FnMut(usize, f64) -> f64,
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
/// Written as `increment` or `residual:<ik mode>:<arm rad>:<finger m>[:<smoothing>]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum ActionInterface {
    /// [`apply_action`]: the action moves the policy's own targets (the
    /// authors' mapping).
    #[default]
    Increment,
    /// The action corrects a classical controller's targets (residual RL).
    Residual(ResidualAction),
}

/// `targets = base controller's targets + c`, each target clamped to its
/// joint's limits, where the correction `c` follows `scale · clamp(a, ±clip)`
/// through a first-order low-pass: `c += smoothing · (scale · clamp(a) − c)`
/// each control step (`smoothing` 1: `c` is the action's correction itself).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResidualAction {
    /// The controller whose targets the action corrects (a non-oracle IK mode).
    pub base: crate::controller::IkMode,
    /// Largest correction of an arm joint's target, rad.
    pub arm_scale_rad: f64,
    /// Largest correction of a finger's target, m.
    pub finger_scale_m: f64,
    /// The low-pass factor per control step, in (0, 1]. Why: a network's
    /// mean action jitters from step to step while the hand presses the bar;
    /// passed straight to the targets, that jitter makes the rate limiter's
    /// command switch between its acceleration bounds, and the arm's measured
    /// acceleration overshoots them under the contact (docs/policy.md).
    pub smoothing: f64,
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
        let (base, arm, finger, smoothing) = match parts[..] {
            ["residual", base, arm, finger] => (base, arm, finger, None),
            ["residual", base, arm, finger, smoothing] => (base, arm, finger, Some(smoothing)),
            _ => return Err(bad(
                "expected `increment` or `residual:<ik mode>:<arm rad>:<finger m>[:<smoothing>]`"
                    .into(),
            )),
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
        let smoothing = match smoothing {
            None => 1.0,
            Some(s) => match s.parse::<f64>() {
                Ok(v) if v > 0.0 && v <= 1.0 => v,
                _ => return Err(bad(format!("the smoothing `{s}` is not in (0, 1]"))),
            },
        };
        Ok(Self::Residual(ResidualAction {
            base,
            arm_scale_rad: scale(arm, "the arm")?,
            finger_scale_m: scale(finger, "the finger")?,
            smoothing,
        }))
    }

    /// The written form that [`ActionInterface::parse`] reads.
    pub fn spec(&self) -> String {
        match self {
            Self::Increment => "increment".into(),
            Self::Residual(r) if r.smoothing == 1.0 => format!(
                "residual:{}:{}:{}",
                r.base.name(),
                r.arm_scale_rad,
                r.finger_scale_m
            ),
            Self::Residual(r) => format!(
                "residual:{}:{}:{}:{}",
                r.base.name(),
                r.arm_scale_rad,
                r.finger_scale_m,
                r.smoothing
            ),
        }
    }
}

/// [`ResidualAction`]'s mapping: the correction `correction` (rad, m; zero
/// at an episode's start) moves toward `scale · clamp(a, ±clip)` by the
/// smoothing factor, and `out = base + correction`, clamped to the limits.
/// Returns how many action values were non-finite (those are treated as 0:
/// the correction decays toward the base's target).
pub fn apply_residual(
    base: &[f64; NUM_JOINTS],
    action: &[f32; ACTION_DIM],
    residual: &ResidualAction,
    correction: &mut [f64; NUM_JOINTS],
    limits: &[JointLimits; NUM_JOINTS],
    cfg: &TaskConfig,
    out: &mut [f64; NUM_JOINTS],
) -> usize {
    let alpha = residual.smoothing;
    offset_within_limits(base, action, cfg.action.clip, limits, out, |i, x| {
        let scale = if i < 7 {
            residual.arm_scale_rad
        } else {
            residual.finger_scale_m
        };
        correction[i] += alpha * (scale * x - correction[i]);
        correction[i]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_interface_reads_back_what_it_writes() {
        for spec in [
            "increment",
            "residual:ik-fault-aware:0.1:0.01",
            "residual:ik-qp-fault-aware:0.05:0.005:0.25",
        ] {
            assert_eq!(ActionInterface::parse(spec).unwrap().spec(), spec);
        }
    }

    fn residual(smoothing: f64) -> ResidualAction {
        ResidualAction {
            base: crate::controller::IkMode::QpFaultAware,
            arm_scale_rad: 0.05,
            finger_scale_m: 0.005,
            smoothing,
        }
    }

    /// The regression behind the smoothing: the shipped policy's mean action
    /// alternated from step to step while the hand pressed the bar, and the
    /// arm's measured acceleration overshot panda_joint2's 7.5 rad/s² in 4
    /// of 40 fault-free episodes. Through the low-pass an alternating action
    /// moves the target by α/(2 − α) of its amplitude; a held one is reached
    /// geometrically.
    #[test]
    fn a_jittering_residual_is_attenuated_and_a_held_one_is_reached() {
        let cfg = TaskConfig::shipped().unwrap();
        let limits = [JointLimits {
            lower: -3.0,
            upper: 3.0,
            max_velocity: 2.0,
            max_effort: 80.0,
        }; NUM_JOINTS];
        let base = [0.0, 0.0, 0.0, -2.0, 0.0, 2.0, 0.8, 0.02, 0.02];
        let r = residual(0.5);
        let mut c = [0.0; NUM_JOINTS];
        let mut out = [0.0; NUM_JOINTS];
        let mut last = 0.0;
        for step in 0..200 {
            let sign = if step % 2 == 0 { 1.0 } else { -1.0 };
            apply_residual(
                &base,
                &[sign; ACTION_DIM],
                &r,
                &mut c,
                &limits,
                &cfg,
                &mut out,
            );
            last = out[1] - base[1];
        }
        let attenuated = 0.05 * 0.5 / 1.5;
        assert!((last.abs() - attenuated).abs() < 1e-9, "{last}");
        for _ in 0..60 {
            apply_residual(
                &base,
                &[1.0; ACTION_DIM],
                &r,
                &mut c,
                &limits,
                &cfg,
                &mut out,
            );
        }
        assert!((out[1] - base[1] - 0.05).abs() < 1e-9);
        // Without smoothing the correction is the action's, at once.
        let mut c = [0.0; NUM_JOINTS];
        apply_residual(
            &base,
            &[-1.0; ACTION_DIM],
            &residual(1.0),
            &mut c,
            &limits,
            &cfg,
            &mut out,
        );
        assert!((out[1] - base[1] + 0.05).abs() < 1e-12);
    }

    #[test]
    fn oracle_bases_unknown_modes_and_bad_scales_are_refused() {
        for (spec, says) in [
            ("residual:ik-fault-aware-oracle:0.1:0.01", "fault state"),
            ("residual:ik-teleport:0.1:0.01", "ik-teleport"),
            ("residual:ik:-1:0.01", "not a positive number"),
            ("residual:ik:0.1", "expected"),
            ("residual:ik:0.1:0.01:0", "not in (0, 1]"),
            ("residual:ik:0.1:0.01:1.5", "not in (0, 1]"),
            ("residual:ik:0.1:0.01:0.5:1", "expected"),
            ("delta", "expected"),
        ] {
            let e = ActionInterface::parse(spec).unwrap_err().to_string();
            assert!(e.contains(says), "{spec}: {e}");
        }
    }
}
