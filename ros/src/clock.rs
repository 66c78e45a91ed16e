//! Simulation time and its `/clock` topic.
//!
//! A simulator that owns time publishes it on `/clock` (`rosgraph_msgs/Clock`);
//! nodes started with `use_sim_time:=true` take it as their clock. ROS
//! expects that time never runs backwards, so [`SimClock`] counts steps since
//! the node started, not since the episode began: a reset does not rewind it.

use ftc_msgs::{builtin_interfaces::Time, rosgraph_msgs::Clock};

use crate::{qos, RosError, RosNode, RosPublisher};

/// Name of the clock topic.
pub const CLOCK_TOPIC: &str = "/clock";

/// Simulation time advanced in fixed steps.
#[derive(Clone, Debug, PartialEq)]
pub struct SimClock {
    step_s: f64,
    steps: u64,
}

impl SimClock {
    /// A clock at 0 advancing `step_s` seconds per step (e.g. 1/60).
    ///
    /// # Panics
    /// If `step_s` is not finite and positive.
    pub fn new(step_s: f64) -> Self {
        assert!(
            step_s.is_finite() && step_s > 0.0,
            "step must be positive, got {step_s}"
        );
        Self { step_s, steps: 0 }
    }

    /// Advances by one step and returns the new time.
    pub fn advance(&mut self) -> Time {
        self.steps += 1;
        self.now()
    }

    /// Changes the step length from now on (e.g. a new control rate); the
    /// time reached so far is kept.
    pub fn set_step(&mut self, step_s: f64) {
        assert!(
            step_s.is_finite() && step_s > 0.0,
            "step must be positive, got {step_s}"
        );
        let now = self.now_s();
        self.step_s = step_s;
        // Continue from the current time: express it in the new step length.
        self.steps = (now / step_s).round() as u64;
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Current time, in s.
    pub fn now_s(&self) -> f64 {
        self.steps as f64 * self.step_s
    }

    /// Current time. Computed from the step count (not summed), so it does
    /// not drift over long runs.
    pub fn now(&self) -> Time {
        Time::from_secs_f64(self.now_s())
    }
}

/// Publisher of `/clock`.
pub struct ClockPublisher {
    publisher: RosPublisher<Clock>,
}

impl ClockPublisher {
    /// A `/clock` publisher on `node`, with [`qos::clock`].
    pub fn new(node: &mut RosNode) -> Result<Self, RosError> {
        Ok(Self {
            publisher: node.publisher::<Clock>(CLOCK_TOPIC, &qos::clock())?,
        })
    }

    /// Publishes `time`; `Ok(false)` if a reader's window was full.
    pub fn publish(&mut self, time: Time) -> Result<bool, RosError> {
        self.publisher.publish_value(Clock { clock: time })
    }

    /// The underlying publisher (counters).
    pub fn publisher(&self) -> &RosPublisher<Clock> {
        &self.publisher
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_follows_the_step_count_without_drift() {
        let mut c = SimClock::new(1.0 / 60.0);
        for _ in 0..600_000 {
            c.advance();
        }
        assert_eq!(
            c.now(),
            Time {
                sec: 10_000,
                nanosec: 0
            }
        );
    }

    #[test]
    fn time_is_monotonic_across_a_rate_change() {
        let mut c = SimClock::new(1.0 / 60.0);
        for _ in 0..61 {
            c.advance();
        }
        let before = c.now();
        c.set_step(1.0 / 120.0);
        assert!(c.now() >= before);
        let next = c.advance();
        assert!(next > before);
    }

    #[test]
    #[should_panic(expected = "positive")]
    fn a_zero_step_is_refused() {
        SimClock::new(0.0);
    }
}
