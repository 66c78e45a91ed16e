//! Detects failed arm joints from the controller's own observations:
//! commanded versus measured motion, never the drivers' diagnostics.

use serde::{Deserialize, Serialize};

/// Most control steps a [`FrozenJointRule`] may look back over.
pub const MAX_FROZEN_WINDOW_STEPS: u32 = 31;

/// Most samples a [`FrozenJointRule`] may average at each end of its window.
pub const MAX_FROZEN_AVERAGE_STEPS: u32 = 8;

/// A joint that does not move while it is commanded to, declared failed at
/// once: over the last `window_steps` control steps its command moved at
/// least `min_command_rad` and the joint less than `max_motion_share` of
/// that, while every other arm joint tracked its command within the
/// detector's threshold.
///
/// Why: a joint locked mid-pull lags its command at the pull's speed
/// (~0.4 rad/s), so the tracking error takes ~0.3 s to reach the threshold,
/// and the bar pushes the hand past the 40 N collision threshold first. A
/// healthy joint jerked by another one's fault moves; a stuck joint driven
/// elsewhere leaves the others off their commands too.
///
/// Both ends of the window may be means of `average_steps` samples: with
/// measurement noise σ, the motion seen over the window then has a spread of
/// σ·√(2/k) instead of σ·√2, and so has a command computed from the noisy
/// measurement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrozenJointRule {
    /// Control steps looked back over (1 to [`MAX_FROZEN_WINDOW_STEPS`]).
    pub window_steps: u32,
    /// The least the command moved over the window, rad.
    pub min_command_rad: f64,
    /// The joint's own motion over the window, as a share of its command's, below which it is frozen.
    pub max_motion_share: f64,
    /// Samples averaged at each end of the window (1 to
    /// [`MAX_FROZEN_AVERAGE_STEPS`]); absent: 1, the samples themselves.
    #[serde(default = "one_sample", skip_serializing_if = "is_one_sample")]
    pub average_steps: u32,
}

fn one_sample() -> u32 {
    1
}

fn is_one_sample(n: &u32) -> bool {
    *n == 1
}

/// Ring of the last commanded and measured arm positions (rad).
const HISTORY: usize = (MAX_FROZEN_WINDOW_STEPS + MAX_FROZEN_AVERAGE_STEPS) as usize;

/// Declares a joint failed when its measured angle stays farther than a
/// threshold from the angle it was commanded to for a number of consecutive
/// control steps. The fault-aware IK commands a smooth reference that a
/// healthy Panda joint under gravity compensation follows within a few
/// hundredths of a radian; a stuck, locked, limp or weak joint does not.
///
/// At most `max_failed` joints are declared failed in an episode (the task's
/// faults strike one joint): when a joint fails, the arm it jerks drags
/// healthy joints off their commands for a moment too, and a tight
/// threshold would declare them failed as well.
#[derive(Clone, Debug)]
pub struct FaultDetector {
    threshold_rad: f64,
    window: u32,
    max_failed: usize,
    over: [u32; 7],
    failed: [bool; 7],
    detected_at_step: [Option<u32>; 7],
    frozen: Option<FrozenJointRule>,
    commanded_history: [[f64; 7]; HISTORY],
    measured_history: [[f64; 7]; HISTORY],
    /// Steps fed since the last reset.
    steps_seen: usize,
}

impl FaultDetector {
    /// A detector with a tracking-error `threshold_rad` (rad) held for
    /// `window_steps` steps, declaring at most `max_failed` joints failed.
    pub fn new(threshold_rad: f64, window_steps: u32, max_failed: u32) -> Self {
        Self {
            threshold_rad,
            window: window_steps.max(1),
            max_failed: max_failed as usize,
            over: [0; 7],
            failed: [false; 7],
            detected_at_step: [None; 7],
            frozen: None,
            commanded_history: [[0.0; 7]; HISTORY],
            measured_history: [[0.0; 7]; HISTORY],
            steps_seen: 0,
        }
    }

    /// The same detector that also declares a frozen joint at once
    /// ([`FrozenJointRule`]; its window is capped at [`MAX_FROZEN_WINDOW_STEPS`]).
    pub fn with_frozen_rule(mut self, rule: Option<FrozenJointRule>) -> Self {
        self.frozen = rule.map(|r| FrozenJointRule {
            window_steps: r.window_steps.clamp(1, MAX_FROZEN_WINDOW_STEPS),
            average_steps: r.average_steps.clamp(1, MAX_FROZEN_AVERAGE_STEPS),
            ..r
        });
        self
    }

    /// Forgets every detection.
    pub fn reset(&mut self) {
        *self = Self::new(self.threshold_rad, self.window, self.max_failed as u32)
            .with_frozen_rule(self.frozen);
    }

    /// Joint `i`'s mean commanded and measured angle (rad) over the `n`
    /// samples recorded `ago` steps before the last one and earlier.
    fn mean_at(&self, i: usize, ago: usize, n: usize) -> (f64, f64) {
        let (mut c, mut m) = (0.0, 0.0);
        for back in ago..ago + n {
            let slot = (self.steps_seen - 1 - back) % HISTORY;
            c += self.commanded_history[slot][i];
            m += self.measured_history[slot][i];
        }
        let n = n as f64;
        (c / n, m / n)
    }

    /// Whether joint `i` is frozen by the rule, at the step just recorded.
    fn is_frozen(&self, i: usize, commanded: &[f64; 7], measured: &[f64; 7]) -> bool {
        let Some(rule) = self.frozen else {
            return false;
        };
        let (w, n) = (rule.window_steps as usize, rule.average_steps as usize);
        if self.steps_seen < w + n {
            return false;
        }
        let others_track =
            (0..7).all(|k| k == i || (commanded[k] - measured[k]).abs() <= self.threshold_rad);
        if !others_track {
            return false;
        }
        let (c_now, m_now) = self.mean_at(i, 0, n);
        let (c_then, m_then) = self.mean_at(i, w, n);
        let command_moved = (c_now - c_then).abs();
        let joint_moved = (m_now - m_then).abs();
        command_moved >= rule.min_command_rad
            && joint_moved <= rule.max_motion_share * command_moved
            && (c_now - m_now).abs() >= 0.5 * rule.min_command_rad
    }

    /// Feeds one step: the targets commanded last step and the positions measured now (rad).
    pub fn update(&mut self, step: u32, commanded: &[f64; 7], measured: &[f64; 7]) {
        if self.all_declared() {
            return;
        }
        let slot = self.steps_seen % HISTORY;
        self.commanded_history[slot] = *commanded;
        self.measured_history[slot] = *measured;
        self.steps_seen += 1;
        for i in 0..7 {
            if self.failed[i] {
                continue;
            }
            let frozen = self.is_frozen(i, commanded, measured);
            if frozen || (commanded[i] - measured[i]).abs() > self.threshold_rad {
                self.over[i] += 1;
                if frozen || self.over[i] >= self.window {
                    self.failed[i] = true;
                    self.detected_at_step[i] = Some(step);
                    // The controller re-plans around the failed joint; give
                    // the others a fresh window to follow the new reference.
                    self.over = [0; 7];
                    if self.all_declared() {
                        return;
                    }
                }
            } else {
                self.over[i] = 0;
            }
        }
    }

    /// Whether `max_failed` joints are declared: no other will be.
    fn all_declared(&self) -> bool {
        self.failed.iter().filter(|f| **f).count() >= self.max_failed
    }

    /// Which joints are declared failed.
    pub fn failed(&self) -> &[bool; 7] {
        &self.failed
    }

    /// The step at which joint `i` was declared failed.
    pub fn detected_at_step(&self, i: usize) -> Option<u32> {
        self.detected_at_step.get(i).copied().flatten()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joint_that_stays_off_its_command_for_the_window_is_declared_failed() {
        let mut d = FaultDetector::new(0.08, 3, 7);
        let cmd = [0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0];
        let meas = [0.0; 7];
        d.update(0, &cmd, &meas);
        d.update(1, &cmd, &meas);
        assert!(!d.failed()[2]);
        d.update(2, &cmd, &meas);
        assert!(d.failed()[2]);
        assert_eq!(d.detected_at_step(2), Some(2));
        assert_eq!(d.failed().iter().filter(|f| **f).count(), 1);
    }

    const FROZEN: FrozenJointRule = FrozenJointRule {
        window_steps: 6,
        min_command_rad: 0.02,
        max_motion_share: 0.2,
        average_steps: 1,
    };

    /// The step at which panda_joint5 is declared failed while its command
    /// ramps away at 0.4 rad/s (60 Hz) and the joint moves `joint_share` of
    /// that; the other joints track theirs, or (`others_off`) panda_joint3 is
    /// 0.3 rad off its command throughout.
    fn declared_at(
        rule: Option<FrozenJointRule>,
        joint_share: f64,
        others_off: bool,
    ) -> Option<u32> {
        let mut d = FaultDetector::new(0.12, 15, 1).with_frozen_rule(rule);
        for step in 0..60 {
            let c = 0.4 / 60.0 * f64::from(step);
            let mut cmd = [0.0; 7];
            let mut meas = [0.0; 7];
            cmd[4] = c;
            meas[4] = joint_share * c;
            if others_off {
                cmd[2] = 0.3;
            }
            d.update(step, &cmd, &meas);
        }
        d.detected_at_step(4)
    }

    #[test]
    fn a_joint_that_stays_put_while_its_command_moves_is_declared_within_the_frozen_window() {
        // Without the rule: once 0.12 rad behind (step 19) and 15 steps more.
        assert_eq!(declared_at(None, 0.0, false), Some(32));
        assert_eq!(declared_at(Some(FROZEN), 0.0, false), Some(6));
        // Moving a tenth of its command is frozen too; half of it is not, and
        // is left to the tracking-error window (0.12 rad behind at step 36).
        assert_eq!(declared_at(Some(FROZEN), 0.1, false), Some(6));
        assert_eq!(declared_at(Some(FROZEN), 0.5, false), Some(50));
        assert_eq!(declared_at(None, 0.5, false), Some(50));
        // After a reset the rule still holds.
        let mut d = FaultDetector::new(0.12, 15, 1).with_frozen_rule(Some(FROZEN));
        d.reset();
        assert_eq!(d.frozen, Some(FROZEN));
    }

    /// Gaussian samples of standard deviation `sigma` from a fixed seed
    /// (xorshift64 and Box–Muller), for the noise tests.
    struct Noise(u64);

    impl Noise {
        fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }

        fn gauss(&mut self, sigma: f64) -> f64 {
            let (u, v) = (self.uniform(), self.uniform());
            sigma * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
    }

    /// Over `episodes` runs of 300 steps with measurement noise σ 0.005 rad,
    /// in how many panda_joint5 was declared failed, and the latest step it
    /// was. Its command ramps at 0.24 rad/s, computed from the noisy
    /// measurement as a closed-loop IK's is; the joint follows it one step
    /// late, or (`locked_at`) stops there.
    fn noisy_declarations(rule: FrozenJointRule, locked_at: Option<u32>) -> (usize, u32) {
        let (mut declared, mut latest) = (0, 0);
        for seed in 1..=40_u64 {
            let mut noise = Noise(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let mut d = FaultDetector::new(0.12, 15, 1).with_frozen_rule(Some(rule));
            let mut joint = [0.0; 7];
            // What was seen a step ago: the command fed now was computed from it.
            let mut seen_before = [0.0; 7];
            for step in 0..300 {
                let ramp = 0.24 / 60.0 * f64::from(step);
                // The others hold still, commanded where they were seen.
                let mut cmd = seen_before;
                cmd[4] = ramp + (seen_before[4] - joint[4]);
                if locked_at.is_none_or(|s| step < s) {
                    joint[4] = ramp;
                }
                let mut meas = joint;
                meas.iter_mut().for_each(|q| *q += noise.gauss(0.005));
                d.update(step, &cmd, &meas);
                seen_before = meas;
            }
            if let Some(at) = d.detected_at_step(4) {
                declared += 1;
                latest = latest.max(at);
            }
        }
        (declared, latest)
    }

    #[test]
    fn observation_noise_trips_the_frozen_rule_on_a_healthy_joint_unless_it_averages() {
        // The bug: with σ 0.005 rad of observation noise the rule over single
        // samples named healthy joints (ftc eval --perturb obs_noise=0.005:
        // no_fault 100 -> 78 %). Averaging two samples at each end of a
        // longer window tells the noise from a frozen joint.
        let averaged = FrozenJointRule {
            window_steps: 8,
            min_command_rad: 0.02,
            max_motion_share: 0.2,
            average_steps: 2,
        };
        let (false_alarms, _) = noisy_declarations(FROZEN, None);
        assert!(false_alarms >= 5, "{false_alarms} of 40");
        assert_eq!(noisy_declarations(averaged, None), (0, 0));
        // A joint locked at step 100 is still named within 10 steps (0.17 s).
        let (declared, latest) = noisy_declarations(averaged, Some(100));
        assert_eq!(declared, 40);
        assert!((100..=110).contains(&latest), "{latest}");
    }

    #[test]
    fn a_still_joint_while_another_is_off_its_command_is_left_to_the_tracking_window() {
        // A stuck joint driven elsewhere jerks the arm: the still joint may be
        // held by it, so only the tracking-error window may name it (here the
        // off joint panda_joint3 is named first, by the window).
        assert_eq!(declared_at(Some(FROZEN), 0.0, true), None);
    }

    #[test]
    fn a_brief_lag_is_not_a_fault() {
        let mut d = FaultDetector::new(0.08, 3, 7);
        let cmd = [0.2; 7];
        d.update(0, &cmd, &[0.0; 7]);
        d.update(1, &cmd, &[0.0; 7]);
        d.update(2, &cmd, &[0.2; 7]);
        d.update(3, &cmd, &[0.0; 7]);
        assert!(d.failed().iter().all(|f| !f));
    }

    #[test]
    fn a_healthy_joint_dragged_off_its_command_by_a_failed_one_is_not_declared_failed_too() {
        // The bug: at 0.10 rad, panda_joint3 stuck at 0 rad jerked the arm and
        // panda_joint2 lagged past the threshold for the window as well; the
        // QP then stopped commanding a healthy shoulder.
        let cmd = [0.0, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0];
        let mut meas = [0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0];
        for max_failed in [1, 7] {
            let mut d = FaultDetector::new(0.1, 3, max_failed);
            for step in 0..20 {
                // panda_joint2 lags 0.15 rad from the step after panda_joint3 stuck.
                meas[1] = if step >= 1 { 0.35 } else { 0.5 };
                d.update(step, &cmd, &meas);
            }
            assert_eq!(d.detected_at_step(2), Some(2));
            if max_failed == 1 {
                assert_eq!(
                    d.failed(),
                    &[false, false, true, false, false, false, false]
                );
            } else {
                // Without the bound the lagging shoulder is declared failed too.
                assert_eq!(d.detected_at_step(1), Some(5));
            }
            d.reset();
            assert!(d.failed().iter().all(|f| !f));
        }
    }
}
