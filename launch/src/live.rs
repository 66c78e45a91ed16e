//! The terminal's live status line.

use std::{
    io::{IsTerminal as _, Write as _},
    time::{Duration, Instant},
};

use ftc_msgs::ftc_interfaces::EpisodeStatus;

use crate::status_line;

/// The terminal's live line (stderr), drawn at most every 50 ms.
pub(crate) struct LiveLine {
    enabled: bool,
    drawn: bool,
    last: Option<Instant>,
    text: String,
}

impl LiveLine {
    pub(crate) fn new(enabled: bool) -> Self {
        Self {
            enabled: enabled && std::io::stderr().is_terminal(),
            drawn: false,
            last: None,
            text: String::with_capacity(160),
        }
    }

    pub(crate) fn draw(&mut self, s: &EpisodeStatus, episode_steps: u32, force: bool) {
        if !self.enabled {
            return;
        }
        let now = Instant::now();
        if !force
            && self
                .last
                .is_some_and(|t| now - t < Duration::from_millis(50))
        {
            return;
        }
        self.last = Some(now);
        status_line(&mut self.text, s, episode_steps);
        let mut err = std::io::stderr().lock();
        let _ = write!(err, "\r{}\x1b[K", self.text);
        let _ = err.flush();
        self.drawn = true;
    }

    pub(crate) fn finish(&mut self) {
        if self.drawn {
            let _ = writeln!(std::io::stderr());
            self.drawn = false;
        }
    }
}
