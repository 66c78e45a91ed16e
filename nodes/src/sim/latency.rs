//! Sense→act latencies without allocation on the control path: a window of
//! the recent ones (for `/diagnostics`) and a histogram of all of them since
//! start (for the benchmark, `scripts/bench_latency.sh`), and the
//! [`CycleTiming`] that measures them and counts the missed cycles.

use std::{
    fmt,
    time::{Duration, Instant},
};

/// Capacity of [`LatencyWindow`].
pub const WINDOW: usize = 256;

/// The last `WINDOW` (256) latencies, in ms.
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

/// Width of a [`LatencyHistogram`] bin.
pub const BIN: Duration = Duration::from_micros(1);
/// Bins of a [`LatencyHistogram`]: 1 µs each up to 20 ms; longer ones are
/// counted as overflow (and still set the maximum).
pub const BINS: usize = 20_000;

/// Every latency since start, in 1 µs bins up to 20 ms. The bins are
/// allocated once, at construction; [`LatencyHistogram::push`] never allocates.
#[derive(Clone, Debug)]
pub struct LatencyHistogram {
    counts: Box<[u32]>,
    overflow: u64,
    total: u64,
    sum: Duration,
    max: Duration,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self {
            counts: vec![0; BINS].into_boxed_slice(),
            overflow: 0,
            total: 0,
            sum: Duration::ZERO,
            max: Duration::ZERO,
        }
    }
}

impl LatencyHistogram {
    /// Adds one latency.
    pub fn push(&mut self, d: Duration) {
        let bin = (d.as_nanos() / BIN.as_nanos()) as usize;
        match self.counts.get_mut(bin) {
            Some(c) => *c = c.saturating_add(1),
            None => self.overflow += 1,
        }
        self.total += 1;
        self.sum += d;
        self.max = self.max.max(d);
    }

    /// Number of latencies.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// Longest latency.
    pub fn max(&self) -> Duration {
        self.max
    }

    /// Mean latency (zero when empty).
    pub fn mean(&self) -> Duration {
        match u32::try_from(self.total) {
            Ok(0) => Duration::ZERO,
            Ok(n) => self.sum / n,
            Err(_) => Duration::from_secs_f64(self.sum.as_secs_f64() / self.total as f64),
        }
    }

    /// The `q`-quantile (`q` in [0, 1]): the upper edge of the bin holding
    /// it, so at most one bin (1 µs) above the true value; the maximum if it falls
    /// beyond the last bin; zero when empty.
    pub fn quantile(&self, q: f64) -> Duration {
        if self.total == 0 {
            return Duration::ZERO;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0_u64;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += u64::from(c);
            if seen >= rank {
                return (BIN * (i as u32 + 1)).min(self.max);
            }
        }
        self.max
    }

    /// How many latencies exceeded `limit` (to the bin: those in the bin
    /// holding `limit` count as within it).
    pub fn above(&self, limit: Duration) -> u64 {
        let first = (limit.as_nanos() / BIN.as_nanos()) as usize + 1;
        let counted: u64 = self.counts.iter().skip(first).map(|&c| u64::from(c)).sum();
        counted + self.overflow
    }
}

/// The keys of a whole run's `… latency:` line that
/// `scripts/bench_latency.sh` reads, shared by the node binaries: the
/// sense→act latencies (in µs, quantiles to 1 µs), the missed cycles and
/// their longest run, the steps the loop overran, and the achieved rate.
pub struct LatencyReport<'a> {
    /// Every timed command since start.
    pub sense_act: &'a LatencyHistogram,
    /// Cycles that went without a new command.
    pub missed_cycles: u64,
    /// The most of them in a row.
    pub most_missed_in_a_row: u64,
    /// Steps taken.
    pub steps: u64,
    /// Steps the loop itself overran (skipped ahead).
    pub overruns: u64,
    /// Wall-clock time of the run.
    pub elapsed: Duration,
}

/// A duration in µs.
pub fn micros(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

impl fmt::Display for LatencyReport<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let h = self.sense_act;
        write!(
            f,
            "commands {} p50_us {:.0} p90_us {:.0} p99_us {:.0} p999_us {:.0} max_us {:.0} \
             mean_us {:.1} over_500us {} missed_cycles {} most_missed_in_a_row {} steps {} \
             overruns {} seconds {:.1} rate_hz {:.1}",
            h.count(),
            micros(h.quantile(0.5)),
            micros(h.quantile(0.9)),
            micros(h.quantile(0.99)),
            micros(h.quantile(0.999)),
            micros(h.max()),
            micros(h.mean()),
            h.above(Duration::from_micros(500)),
            self.missed_cycles,
            self.most_missed_in_a_row,
            self.steps,
            self.overruns,
            self.elapsed.as_secs_f64(),
            self.steps as f64 / self.elapsed.as_secs_f64().max(1e-9),
        )
    }
}

/// The simulator's cycle timing: from publishing a state to the first
/// command after it (the sense→act latency), and the realtime cycles that
/// went without a command (missed deadlines).
#[derive(Clone, Debug, Default)]
pub struct CycleTiming {
    state_published_at: Option<Instant>,
    latency: LatencyWindow,
    /// Every sense→act latency since start (the benchmark's figures).
    histogram: LatencyHistogram,
    /// Realtime steps taken before any command came for the previous
    /// state, while a controller was commanding.
    missed_cycles: u64,
    /// The last cycle was missed: the next command may be the late answer
    /// to an older state, so its latency is not recorded.
    after_miss: bool,
    /// Missed cycles in a row now, and the longest such run (the real
    /// robot stops after more than 20).
    missed_in_a_row: u64,
    most_missed_in_a_row: u64,
}

impl CycleTiming {
    /// The state was published at `now`.
    pub fn state_published(&mut self, now: Instant) {
        self.state_published_at = Some(now);
    }

    /// A command was accepted at `now`. The first command after a state
    /// answers it (a command carries no stamp to match it exactly); after a
    /// missed cycle it may be a late answer, so it is not timed.
    pub fn command_accepted(&mut self, now: Instant) {
        if let Some(at) = self.state_published_at.take() {
            if !std::mem::take(&mut self.after_miss) {
                let latency = now.saturating_duration_since(at);
                self.latency.push(latency);
                self.histogram.push(latency);
            }
        }
    }

    /// A realtime step is taken; `commanding`: a controller drives the arm.
    /// No command since the last state means this step goes on with the
    /// previous targets: that cycle's deadline was missed.
    pub fn realtime_step(&mut self, commanding: bool) {
        if commanding && self.state_published_at.is_some() {
            self.missed_cycles += 1;
            self.after_miss = true;
            self.missed_in_a_row += 1;
            self.most_missed_in_a_row = self.most_missed_in_a_row.max(self.missed_in_a_row);
        } else {
            self.missed_in_a_row = 0;
        }
    }

    /// A new episode: no state waits for an answer.
    pub fn start_episode(&mut self) {
        self.state_published_at = None;
        self.after_miss = false;
    }

    /// The recent sense→act latencies.
    pub fn latency(&self) -> &LatencyWindow {
        &self.latency
    }

    /// Every timed sense→act latency since start.
    pub fn histogram(&self) -> &LatencyHistogram {
        &self.histogram
    }

    /// Realtime cycles missed since start.
    pub fn missed_cycles(&self) -> u64 {
        self.missed_cycles
    }

    /// The longest run of consecutive missed cycles.
    pub fn most_missed_in_a_row(&self) -> u64 {
        self.most_missed_in_a_row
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

    #[test]
    fn histogram_quantiles_are_within_a_bin() {
        let mut h = LatencyHistogram::default();
        assert_eq!(h.quantile(0.5), Duration::ZERO);
        // 1..=1000 µs, each once, plus one beyond the last bin.
        for us in 1..=1000 {
            h.push(Duration::from_micros(us) - Duration::from_nanos(500));
        }
        h.push(Duration::from_millis(50));
        assert_eq!(h.count(), 1001);
        assert_eq!(h.quantile(0.5), Duration::from_micros(501));
        assert_eq!(h.quantile(0.99), Duration::from_micros(991));
        assert_eq!(h.quantile(1.0), Duration::from_millis(50));
        assert_eq!(h.max(), Duration::from_millis(50));
        assert_eq!(h.above(Duration::from_micros(500)), 500);
        let mean = h.mean().as_secs_f64();
        assert!(
            (mean - (500.5e-6 * 1000.0 + 0.05) / 1001.0).abs() < 1e-6,
            "{mean}"
        );
    }

    #[test]
    fn the_report_line_has_the_benchmarks_keys() {
        let mut h = LatencyHistogram::default();
        h.push(Duration::from_micros(100));
        let line = LatencyReport {
            sense_act: &h,
            missed_cycles: 2,
            most_missed_in_a_row: 1,
            steps: 120,
            overruns: 0,
            elapsed: Duration::from_secs(2),
        }
        .to_string();
        assert!(line.starts_with("commands 1 p50_us "), "{line}");
        assert!(
            line.ends_with(
                "missed_cycles 2 most_missed_in_a_row 1 steps 120 overruns 0 seconds 2.0 rate_hz 60.0"
            ),
            "{line}"
        );
    }
}
