//! A window of recent sense→act latencies, without allocation.

use std::time::Duration;

/// Capacity of [`LatencyWindow`].
pub const WINDOW: usize = 256;

/// The last [`WINDOW`] latencies, in ms.
#[derive(Clone, Debug)]
pub struct LatencyWindow {
    ms: [f64; WINDOW],
    len: usize,
    next: usize,
}

impl Default for LatencyWindow {
    fn default() -> Self {
        Self {
            ms: [0.0; WINDOW],
            len: 0,
            next: 0,
        }
    }
}

impl LatencyWindow {
    /// Adds one latency, dropping the oldest when full.
    pub fn push(&mut self, d: Duration) {
        self.ms[self.next] = d.as_secs_f64() * 1e3;
        self.next = (self.next + 1) % WINDOW;
        self.len = (self.len + 1).min(WINDOW);
    }

    /// Number of latencies held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether none is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Median and maximum in ms (0 when empty).
    pub fn p50_max_ms(&self) -> (f64, f64) {
        if self.len == 0 {
            return (0.0, 0.0);
        }
        let mut copy = self.ms;
        let held = &mut copy[..self.len];
        let mid = held.len() / 2;
        let (_, median, _) = held.select_nth_unstable_by(mid, f64::total_cmp);
        let median = *median;
        let max = held.iter().copied().fold(0.0, f64::max);
        (median, max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_max_of_the_recent_window() {
        let mut w = LatencyWindow::default();
        assert_eq!(w.p50_max_ms(), (0.0, 0.0));
        for ms in [3, 1, 2] {
            w.push(Duration::from_millis(ms));
        }
        assert_eq!(w.p50_max_ms(), (2.0, 3.0));
        for _ in 0..WINDOW {
            w.push(Duration::from_micros(500));
        }
        assert_eq!(w.len(), WINDOW);
        assert_eq!(w.p50_max_ms(), (0.5, 0.5));
    }
}
