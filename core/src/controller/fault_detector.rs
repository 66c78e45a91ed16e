//! Detects failed arm joints from the controller's own observations:
//! commanded versus measured motion, never the drivers' diagnostics.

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
        }
    }

    /// Forgets every detection.
    pub fn reset(&mut self) {
        *self = Self::new(self.threshold_rad, self.window, self.max_failed as u32);
    }

    /// Feeds one step: the targets commanded last step and the positions measured now (rad).
    pub fn update(&mut self, step: u32, commanded: &[f64; 7], measured: &[f64; 7]) {
        if self.all_declared() {
            return;
        }
        for i in 0..7 {
            if self.failed[i] {
                continue;
            }
            if (commanded[i] - measured[i]).abs() > self.threshold_rad {
                self.over[i] += 1;
                if self.over[i] >= self.window {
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
