//! Detects failed arm joints from the controller's own observations:
//! commanded versus measured motion, never the drivers' diagnostics.

/// Declares a joint failed when its measured angle stays farther than a
/// threshold from the angle it was commanded to for a number of consecutive
/// control steps. The fault-aware IK commands a smooth reference that a
/// healthy Panda joint under gravity compensation follows within a few
/// hundredths of a radian; a stuck, locked, limp or weak joint does not.
#[derive(Clone, Debug)]
pub struct FaultDetector {
    threshold_rad: f64,
    window: u32,
    over: [u32; 7],
    failed: [bool; 7],
    detected_at_step: [Option<u32>; 7],
}

impl FaultDetector {
    /// A detector with a tracking-error `threshold_rad` (rad) held for `window_steps` steps.
    pub fn new(threshold_rad: f64, window_steps: u32) -> Self {
        Self {
            threshold_rad,
            window: window_steps.max(1),
            over: [0; 7],
            failed: [false; 7],
            detected_at_step: [None; 7],
        }
    }

    /// Forgets every detection.
    pub fn reset(&mut self) {
        *self = Self::new(self.threshold_rad, self.window);
    }

    /// Feeds one step: the targets commanded last step and the positions measured now (rad).
    pub fn update(&mut self, step: u32, commanded: &[f64; 7], measured: &[f64; 7]) {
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
                }
            } else {
                self.over[i] = 0;
            }
        }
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
        let mut d = FaultDetector::new(0.08, 3);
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
        let mut d = FaultDetector::new(0.08, 3);
        let cmd = [0.2; 7];
        d.update(0, &cmd, &[0.0; 7]);
        d.update(1, &cmd, &[0.0; 7]);
        d.update(2, &cmd, &[0.2; 7]);
        d.update(3, &cmd, &[0.0; 7]);
        assert!(d.failed().iter().all(|f| !f));
    }
}
