//! Detects failed arm joints from the controller's own observations:
//! commanded versus measured motion, never the drivers' diagnostics.

/// Length of the detector's memory, control steps.
const WINDOW: usize = 16;

/// Declares a joint failed when, over the last [`WINDOW`] control steps,
/// it was commanded to move (the summed command offsets `c` exceed a
/// threshold) but moved less than a fifth of that in the commanded
/// direction, or when it moved far from where it was commanded (`m − c`
/// beyond three thresholds: pulled away, sagging). A healthy Panda joint
/// under gravity compensation follows its command with a short lag; a
/// stuck, locked, limp or weak joint does not.
#[derive(Clone, Debug)]
pub struct FaultDetector {
    threshold_rad: f64,
    window: u32,
    /// Per step: command offset `cmd − q` and measured motion `Δq`.
    history: [[(f64, f64); 7]; WINDOW],
    filled: usize,
    head: usize,
    over: [u32; 7],
    failed: [bool; 7],
    detected_at_step: [Option<u32>; 7],
}

impl FaultDetector {
    /// A detector with a motion `threshold_rad` (rad) that must hold for
    /// `window_steps` consecutive steps before a joint is declared failed.
    pub fn new(threshold_rad: f64, window_steps: u32) -> Self {
        Self {
            threshold_rad,
            window: window_steps.max(1),
            history: [[(0.0, 0.0); 7]; WINDOW],
            filled: 0,
            head: 0,
            over: [0; 7],
            failed: [false; 7],
            detected_at_step: [None; 7],
        }
    }

    /// Forgets every detection.
    pub fn reset(&mut self) {
        *self = Self::new(self.threshold_rad, self.window);
    }

    /// Feeds one step: the offsets commanded last step (`cmd − q` then, rad)
    /// and the motion measured since (`q_now − q_then`, rad).
    pub fn update(&mut self, step: u32, commanded_offset: &[f64; 7], measured_motion: &[f64; 7]) {
        for i in 0..7 {
            self.history[self.head][i] = (commanded_offset[i], measured_motion[i]);
        }
        self.head = (self.head + 1) % WINDOW;
        self.filled = (self.filled + 1).min(WINDOW);
        if self.filled < WINDOW {
            return;
        }
        for i in 0..7 {
            if self.failed[i] {
                continue;
            }
            let (c, m) = self
                .history
                .iter()
                .fold((0.0, 0.0), |(c, m), h| (c + h[i].0, m + h[i].1));
            let stalled = c.abs() > self.threshold_rad && m * c.signum() < 0.05 * c.abs();
            let dragged =
                (m - c).abs() > 4.0 * self.threshold_rad && m * c.signum() < 0.05 * c.abs();
            if stalled || dragged {
                self.over[i] += 1;
                if self.over[i] >= self.window {
                    self.failed[i] = true;
                    self.detected_at_step[i] = Some(step);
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
    fn a_joint_commanded_to_move_that_does_not_is_declared_failed() {
        let mut d = FaultDetector::new(0.05, 3);
        let mut offset = [0.01; 7];
        offset[2] = 0.01;
        let mut motion = [0.01; 7];
        motion[2] = 0.0;
        for k in 0..(WINDOW as u32 + 2) {
            d.update(k, &offset, &motion);
        }
        assert!(d.failed()[2]);
        assert_eq!(d.failed().iter().filter(|f| **f).count(), 1);
    }

    #[test]
    fn a_joint_that_follows_with_lag_is_healthy() {
        let mut d = FaultDetector::new(0.05, 3);
        for k in 0..100 {
            d.update(k, &[0.01; 7], &[0.006; 7]);
        }
        assert!(d.failed().iter().all(|f| !f));
    }
}
