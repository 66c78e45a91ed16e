//! An episode followed from its statuses (pure logic, no DDS), and the
//! one-line status a user reads.

use std::fmt::Write as _;

use ftc_msgs::ftc_interfaces::{EpisodeStatus, FaultStatus, InjectFaultRequest};

use crate::Outcome;

/// Follows the episode from its statuses (pure logic, no DDS).
#[derive(Clone, Debug)]
pub struct EpisodeWatch {
    episode_steps: u32,
    first_episode: u32,
    episode: Option<u32>,
    last: Option<EpisodeStatus>,
}

impl EpisodeWatch {
    /// A watch of episodes `episode_steps` long.
    pub fn new(episode_steps: u32) -> Self {
        Self::from_episode(episode_steps, 0)
    }

    /// A watch that ignores the episodes before `first_episode` (those
    /// before a reset the launcher asked for).
    pub fn from_episode(episode_steps: u32, first_episode: u32) -> Self {
        Self {
            episode_steps,
            first_episode,
            episode: None,
            last: None,
        }
    }

    /// Takes the next status; `Some` once the episode has ended. The first
    /// status (of an episode from `first_episode` on) names the episode
    /// followed; a status of another episode means the simulator has moved
    /// on, and the followed one ended as its last status said.
    pub fn feed(&mut self, status: EpisodeStatus) -> Option<Outcome> {
        if status.episode < self.first_episode {
            return None;
        }
        let episode = *self.episode.get_or_insert(status.episode);
        if status.episode != episode {
            return Some(self.outcome_of_last().unwrap_or(Outcome::NotOpened));
        }
        self.last = Some(status);
        self.outcome_of_last()
    }

    fn outcome_of_last(&self) -> Option<Outcome> {
        let s = self.last.as_ref()?;
        if s.success {
            Some(Outcome::Opened {
                completion_time_s: if s.completion_time_s >= 0.0 {
                    s.completion_time_s
                } else {
                    s.time_s
                },
            })
        } else if s.step >= self.episode_steps || !s.reflex.is_empty() {
            // Out of time, or stopped by a reflex (the arm is held).
            Some(Outcome::NotOpened)
        } else {
            None
        }
    }

    /// The episode followed, once a status of it came.
    pub fn episode(&self) -> Option<u32> {
        self.episode
    }

    /// The last status of the followed episode.
    pub fn last(&self) -> Option<&EpisodeStatus> {
        self.last.as_ref()
    }
}

/// The live status line: `t = 1.23 s  step 74/500  drawer 0.112 m  faults: ...`.
pub fn status_line(out: &mut String, s: &EpisodeStatus, episode_steps: u32) {
    out.clear();
    let _ = write!(
        out,
        "t = {:5.2} s  step {:3}/{episode_steps}  drawer {:.3} m",
        s.time_s,
        s.step,
        millimetres(s.drawer_opening_m)
    );
    if s.success {
        let _ = write!(out, " OPEN at {:.2} s", s.completion_time_s);
    }
    out.push_str("  faults: ");
    describe_faults(out, &s.faults);
    if s.held_by_watchdog {
        out.push_str("  [held by watchdog]");
    }
    if !s.reflex.is_empty() {
        let _ = write!(out, "  [{}]", s.reflex);
    }
}

/// `x` rounded to 0.1 mm, without the `-0.000` of a closed drawer resting a
/// hair inside its stop.
pub fn millimetres(x: f64) -> f64 {
    let r = (x * 1e4).round() / 1e4;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// `panda_joint3 stuck_at 0.00 (active)`, comma-separated, or `none`.
pub fn describe_faults(out: &mut String, faults: &[FaultStatus]) {
    if faults.is_empty() {
        out.push_str("none");
    }
    for (i, f) in faults.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let _ = write!(out, "{} {}", f.joint, f.model);
        // The models with a value (a stuck angle, an effort scale).
        if f.model == InjectFaultRequest::MODEL_STUCK_AT
            || f.model == InjectFaultRequest::MODEL_WEAK
        {
            let _ = write!(out, " {:.2}", f.value);
        }
        out.push_str(if f.active { " (active)" } else { " (inactive)" });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(episode: u32, step: u32, success: bool) -> EpisodeStatus {
        EpisodeStatus {
            episode,
            step,
            time_s: f64::from(step) / 60.0,
            success,
            completion_time_s: if success {
                f64::from(step) / 60.0
            } else {
                EpisodeStatus::NOT_COMPLETED
            },
            ..EpisodeStatus::default()
        }
    }

    #[test]
    fn an_episode_ends_on_success_on_timeout_or_when_the_sim_moves_on() {
        let mut w = EpisodeWatch::new(500);
        assert_eq!(w.feed(status(3, 0, false)), None);
        assert_eq!(w.feed(status(3, 100, false)), None);
        assert_eq!(
            w.feed(status(3, 212, true)),
            Some(Outcome::Opened {
                completion_time_s: 212.0 / 60.0
            })
        );

        let mut w = EpisodeWatch::new(500);
        w.feed(status(0, 499, false));
        assert_eq!(w.feed(status(0, 500, false)), Some(Outcome::NotOpened));

        let mut w = EpisodeWatch::new(500);
        w.feed(status(0, 300, false));
        assert_eq!(w.feed(status(1, 0, false)), Some(Outcome::NotOpened));
        assert_eq!(w.last().unwrap().step, 300);

        // After a reset the launcher asked for, earlier episodes do not count.
        let mut w = EpisodeWatch::from_episode(500, 1);
        assert_eq!(w.feed(status(0, 600, false)), None);
        assert_eq!(w.episode(), None);
        assert_eq!(w.feed(status(1, 3, false)), None);
        assert_eq!(w.episode(), Some(1));
    }

    #[test]
    fn an_episode_stopped_by_a_reflex_ends_there_not_opened() {
        let mut w = EpisodeWatch::new(500);
        assert_eq!(w.feed(status(0, 19, false)), None);
        let mut s = status(0, 20, false);
        s.reflex = "reflex: joint_velocity_violation panda_joint4 at 0.33 s".into();
        assert_eq!(w.feed(s), Some(Outcome::NotOpened));
    }

    #[test]
    fn the_status_line_shows_time_opening_and_faults() {
        let mut s = status(0, 74, false);
        s.drawer_opening_m = 0.1123;
        s.faults.push(FaultStatus {
            joint: "panda_joint3".into(),
            model: "stuck_at".into(),
            value: 0.0,
            schedule: "always".into(),
            active: true,
            ..FaultStatus::default()
        });
        let mut line = String::new();
        status_line(&mut line, &s, 500);
        assert!(line.contains("t =  1.23 s"), "{line}");
        assert!(line.contains("step  74/500"), "{line}");
        assert!(line.contains("drawer 0.112 m"), "{line}");
        assert!(
            line.contains("panda_joint3 stuck_at 0.00 (active)"),
            "{line}"
        );
        let mut closed = status(0, 0, false);
        closed.drawer_opening_m = -1e-6;
        status_line(&mut line, &closed, 500);
        assert!(line.ends_with("faults: none"), "{line}");
        assert!(line.contains("drawer 0.000 m"), "{line}");
    }
}
