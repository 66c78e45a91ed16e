//! The simulator's command input: the latest accepted joint targets, the
//! refusals with their reasons, and the watchdog that holds the arm when
//! commands stop (ros2_control's command interface, with its checks).

use std::{
    fmt::Write as _,
    time::{Duration, Instant},
};

use ftc_core::physics::NUM_JOINTS;
use ftc_ros::diagnostics::overwrite;

/// How long a rejected command keeps the command input's status at WARN, so
/// that a `/diagnostics` reader sees it even if good commands follow at once.
pub const REJECTION_WARN_HOLD: Duration = Duration::from_secs(1);

/// Commands in, targets out, refusals counted.
#[derive(Debug)]
pub struct CommandInput {
    /// Latest accepted targets of this episode (`None`: hold the start pose).
    latest: Option<[f64; NUM_JOINTS]>,
    last_command_at: Option<Instant>,
    held_by_watchdog: bool,
    watchdog_timeout: Duration,
    received: u64,
    rejected: u64,
    last_rejection: String,
    last_rejected_at: Option<Instant>,
}

impl CommandInput {
    /// An input with no command yet, holding the arm after `watchdog_timeout`
    /// without one.
    pub fn new(watchdog_timeout: Duration) -> Self {
        Self {
            latest: None,
            last_command_at: None,
            held_by_watchdog: false,
            watchdog_timeout,
            received: 0,
            rejected: 0,
            last_rejection: String::with_capacity(128),
            last_rejected_at: None,
        }
    }

    /// Takes checked `targets` that arrived at wall-clock `now`: they drive
    /// the arm from the next step on, and feed the watchdog.
    pub fn accept(&mut self, targets: [f64; NUM_JOINTS], now: Instant) {
        self.received += 1;
        self.latest = Some(targets);
        self.last_command_at = Some(now);
        self.held_by_watchdog = false;
    }

    /// Counts a refused command and keeps its reason (the previous targets
    /// hold).
    pub fn reject(&mut self, reason: std::fmt::Arguments<'_>, now: Instant) {
        self.rejected += 1;
        overwrite(&mut self.last_rejection, reason);
        self.last_rejected_at = Some(now);
    }

    /// Whether the watchdog trips at `now`: commands came, then none for
    /// longer than the timeout. It trips once; the arm then holds until the
    /// next accepted command. An episode that is over holds anyway.
    pub fn trip_watchdog(&mut self, now: Instant, episode_over: bool) -> bool {
        let stale = self
            .last_command_at
            .is_some_and(|t| now.saturating_duration_since(t) > self.watchdog_timeout);
        let trips = stale && !self.held_by_watchdog && !episode_over;
        if trips {
            self.held_by_watchdog = true;
        }
        trips
    }

    /// The targets to apply: the latest accepted ones, or `None` (hold)
    /// before the first command of an episode and while the watchdog holds.
    pub fn targets(&self) -> Option<[f64; NUM_JOINTS]> {
        if self.held_by_watchdog {
            None
        } else {
            self.latest
        }
    }

    /// The latest accepted targets, whatever the watchdog says (lockstep
    /// has no watchdog).
    pub fn latest(&self) -> Option<[f64; NUM_JOINTS]> {
        self.latest
    }

    /// Whether a controller is driving the arm now.
    pub fn commanding(&self) -> bool {
        self.latest.is_some() && !self.held_by_watchdog
    }

    /// A new episode: no command yet, the watchdog rearmed.
    pub fn start_episode(&mut self) {
        self.latest = None;
        self.last_command_at = None;
        self.held_by_watchdog = false;
    }

    /// Whether the watchdog holds the arm.
    pub fn held_by_watchdog(&self) -> bool {
        self.held_by_watchdog
    }

    /// The watchdog's timeout.
    pub fn watchdog_timeout(&self) -> Duration {
        self.watchdog_timeout
    }

    /// A new watchdog timeout (at once).
    pub fn set_watchdog_timeout(&mut self, timeout: Duration) {
        self.watchdog_timeout = timeout;
    }

    /// Commands accepted and rejected since start.
    pub fn counts(&self) -> (u64, u64) {
        (self.received, self.rejected)
    }

    /// Writes what a user should be warned of at `now` into `out` (a recent
    /// refusal, the watchdog holding); writes nothing when all is well.
    pub fn write_warnings(&self, now: Instant, out: &mut String) {
        let recent_rejection = self
            .last_rejected_at
            .filter(|&t| now.saturating_duration_since(t) <= REJECTION_WARN_HOLD);
        if let Some(t) = recent_rejection {
            let ago = now.saturating_duration_since(t).as_secs_f64();
            let _ = write!(
                out,
                "rejected a command {ago:.2} s ago: {}; the previous targets hold",
                self.last_rejection
            );
        }
        if self.held_by_watchdog {
            let silent = self
                .last_command_at
                .map_or(0.0, |t| now.saturating_duration_since(t).as_secs_f64());
            if !out.is_empty() {
                out.push_str("; ");
            }
            let _ = write!(
                out,
                "watchdog: no command for {silent:.2} s (timeout {:.3} s), every joint holds its position",
                self.watchdog_timeout.as_secs_f64()
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_watchdog_trips_once_after_commands_stop_and_rearms_on_a_command() {
        let t0 = Instant::now();
        let mut input = CommandInput::new(Duration::from_millis(100));
        assert!(!input.trip_watchdog(t0 + Duration::from_secs(5), false));
        input.accept([0.1; NUM_JOINTS], t0);
        assert!(!input.trip_watchdog(t0 + Duration::from_millis(50), false));
        assert!(input.trip_watchdog(t0 + Duration::from_millis(150), false));
        assert!(!input.trip_watchdog(t0 + Duration::from_millis(200), false));
        assert_eq!(input.targets(), None);
        assert_eq!(input.latest(), Some([0.1; NUM_JOINTS]));
        input.accept([0.2; NUM_JOINTS], t0 + Duration::from_millis(250));
        assert_eq!(input.targets(), Some([0.2; NUM_JOINTS]));
        assert!(!input.trip_watchdog(t0 + Duration::from_millis(300), false));
        // An episode that is over holds anyway: nothing to trip.
        assert!(!input.trip_watchdog(t0 + Duration::from_secs(9), true));
    }

    #[test]
    fn a_refusal_warns_for_a_while_then_goes_quiet() {
        let t0 = Instant::now();
        let mut input = CommandInput::new(Duration::from_millis(100));
        input.reject(format_args!("expected 9 values, got 3"), t0);
        let mut out = String::new();
        input.write_warnings(t0 + Duration::from_millis(500), &mut out);
        assert!(out.contains("expected 9 values, got 3"), "{out}");
        out.clear();
        input.write_warnings(t0 + REJECTION_WARN_HOLD * 2, &mut out);
        assert!(out.is_empty(), "{out}");
        assert_eq!(input.counts(), (0, 1));
    }
}
