//! When a joint's fault is active, in control steps of the episode.
//!
//! Steps are policy (control) steps counted from 0 at the episode's reset:
//! 60 Hz, 500 steps per episode in the drawer task. [`FaultSchedule`] is the
//! data (as it appears in scenario files); [`ScheduleState`] evaluates it
//! for one episode, with the randomness seeded.

use std::fmt;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::de::{self, Deserializer};
use serde::{Deserialize, Serialize, Serializer};

use super::tagged::{self, Params, Tagged};

/// The authors' switch step for the half-episode schedules: the joint breaks
/// from control step 255 on (their `half_time` mode).
pub const DEFAULT_SWITCH_STEP: u32 = 255;

fn default_switch() -> u32 {
    DEFAULT_SWITCH_STEP
}

/// Earliest onset step of [`FaultSchedule::Onset`] when none is given: a
/// sixth of a second in, once the arm has started to move.
pub const DEFAULT_ONSET_MIN_STEP: u32 = 10;

/// Latest onset step of [`FaultSchedule::Onset`] when none is given: 2.5 s
/// in, while the fastest controllers are still reaching for the handle.
pub const DEFAULT_ONSET_MAX_STEP: u32 = 150;

fn default_onset_min() -> u32 {
    DEFAULT_ONSET_MIN_STEP
}

fn default_onset_max() -> u32 {
    DEFAULT_ONSET_MAX_STEP
}

/// When a fault is active, in control steps from the episode's start.
///
/// In YAML (snake_case), the parameterless forms are plain names and the others
/// one-key maps; unknown names and fields are refused:
///
/// ```yaml
/// schedule: always
/// schedule: first_half                      # switch defaults to 255
/// schedule: { second_half: { switch: 200 } }
/// schedule: intermittent
/// schedule: { intermittent_dwell: { min_on: 10, max_on: 40, min_off: 20, max_off: 80 } }
/// schedule: { window: { start: 100, end: 200 } }
/// schedule: onset                           # from a step drawn in [10, 150]
/// schedule: { onset: { min_step: 20, max_step: 60 } }
/// ```
///
/// **Naming against the paper.** The paper names its scenarios by when the
/// joint *works*: "joint works second half" means the fault is active in the
/// *first* half ([`FaultSchedule::FirstHalf`]), and "joint works first half"
/// means the fault is active in the *second* half
/// ([`FaultSchedule::SecondHalf`], the authors' `half_time` training mode).
/// Here the names always say when the **fault** is active.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultSchedule {
    /// Active at every step (the authors' `not_working` mode).
    Always,
    /// Active for `step < switch`: the paper's "joint works second half".
    FirstHalf {
        /// First step at which the joint works again (control steps; default 255).
        switch: u32,
    },
    /// Active for `step >= switch`: the paper's "joint works first half" and
    /// the authors' `half_time` mode.
    SecondHalf {
        /// First step at which the fault is active (control steps; default 255).
        switch: u32,
    },
    /// The authors' intermittent (`random`) mode: at every step `t`, fresh
    /// integers `r1 ∈ [0, 99]`, `r2 ∈ [200, 299]`, `r3 ∈ [400, 449]` are
    /// drawn uniformly and the fault is active when `r1 ≤ t ≤ r2` or `t ≥ r3`.
    Intermittent,
    /// Alternating active and inactive periods whose lengths (control steps)
    /// are drawn uniformly from `[min_on, max_on]` and `[min_off, max_off]`;
    /// the state at step 0 is drawn with probability 1/2.
    IntermittentDwell {
        /// Shortest active period, in control steps (≥ 1).
        min_on: u32,
        /// Longest active period, in control steps (≥ `min_on`).
        max_on: u32,
        /// Shortest inactive period, in control steps (≥ 1).
        min_off: u32,
        /// Longest inactive period, in control steps (≥ `min_off`).
        max_off: u32,
    },
    /// Active for `start <= step < end`.
    Window {
        /// First active step (control steps).
        start: u32,
        /// First step after the window (control steps; `> start`).
        end: u32,
    },
    /// A fault that strikes during the motion and stays: active from a step
    /// drawn uniformly from `[min_step, max_step]` (inclusive) at each
    /// episode's reset, from the episode's seed.
    Onset {
        /// Earliest onset, in control steps (default 10).
        min_step: u32,
        /// Latest onset, in control steps (`≥ min_step`; default 150).
        max_step: u32,
    },
}

impl FaultSchedule {
    /// The YAML names of the schedules.
    pub const NAMES: &'static [&'static str] = &[
        "always",
        "first_half",
        "second_half",
        "intermittent",
        "intermittent_dwell",
        "window",
        "onset",
    ];

    /// Its YAML name (one of [`FaultSchedule::NAMES`]).
    pub const fn name(&self) -> &'static str {
        match self {
            FaultSchedule::Always => "always",
            FaultSchedule::FirstHalf { .. } => "first_half",
            FaultSchedule::SecondHalf { .. } => "second_half",
            FaultSchedule::Intermittent => "intermittent",
            FaultSchedule::IntermittentDwell { .. } => "intermittent_dwell",
            FaultSchedule::Window { .. } => "window",
            FaultSchedule::Onset { .. } => "onset",
        }
    }

    /// [`FaultSchedule::FirstHalf`] with the authors' switch step 255.
    pub const fn first_half() -> Self {
        FaultSchedule::FirstHalf {
            switch: DEFAULT_SWITCH_STEP,
        }
    }

    /// [`FaultSchedule::SecondHalf`] with the authors' switch step 255.
    pub const fn second_half() -> Self {
        FaultSchedule::SecondHalf {
            switch: DEFAULT_SWITCH_STEP,
        }
    }

    /// [`FaultSchedule::Onset`] with the default bounds, steps 10 to 150.
    pub const fn onset() -> Self {
        FaultSchedule::Onset {
            min_step: DEFAULT_ONSET_MIN_STEP,
            max_step: DEFAULT_ONSET_MAX_STEP,
        }
    }

    /// Checks the parameters: a window needs `start < end`; dwell times need
    /// `1 ≤ min ≤ max`; an onset needs `min_step ≤ max_step`. Errors are
    /// [`crate::CoreError::InvalidValue`] naming the field under `schedule.`.
    pub fn validate(&self) -> crate::error::Result<()> {
        match *self {
            FaultSchedule::Window { start, end } if start >= end => Err(invalid(
                "schedule.window.end",
                end,
                format!("must be greater than start ({start})"),
            )),
            FaultSchedule::IntermittentDwell {
                min_on,
                max_on,
                min_off,
                max_off,
            } => {
                check_dwell("on", min_on, max_on)?;
                check_dwell("off", min_off, max_off)
            }
            FaultSchedule::Onset { min_step, max_step } if min_step > max_step => Err(invalid(
                "schedule.onset.max_step",
                max_step,
                format!("must be at least min_step ({min_step})"),
            )),
            _ => Ok(()),
        }
    }
}

fn invalid(field: &str, value: impl fmt::Display, reason: String) -> crate::CoreError {
    crate::CoreError::InvalidValue {
        field: field.to_owned(),
        value: value.to_string(),
        reason,
    }
}

fn check_dwell(which: &str, min: u32, max: u32) -> crate::error::Result<()> {
    if min < 1 {
        return Err(invalid(
            &format!("schedule.intermittent_dwell.min_{which}"),
            min,
            "must be at least 1 step".to_owned(),
        ));
    }
    if min > max {
        return Err(invalid(
            &format!("schedule.intermittent_dwell.max_{which}"),
            max,
            format!("must be at least min_{which} ({min})"),
        ));
    }
    Ok(())
}

// ----- YAML form: plain names for the parameterless schedules -----

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SwitchParams {
    #[serde(default = "default_switch")]
    switch: u32,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DwellParams {
    min_on: u32,
    max_on: u32,
    min_off: u32,
    max_off: u32,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct OnsetParams {
    #[serde(default = "default_onset_min")]
    min_step: u32,
    #[serde(default = "default_onset_max")]
    max_step: u32,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct WindowParams {
    start: u32,
    end: u32,
}

impl Tagged for FaultSchedule {
    const WHAT: &'static str = "a fault schedule";
    const NAMES: &'static [&'static str] = FaultSchedule::NAMES;

    fn from_parts<'de, P: Params<'de>>(name: &str, params: P) -> Result<Self, P::Error> {
        let switch = |p: Option<SwitchParams>| p.map_or(DEFAULT_SWITCH_STEP, |p| p.switch);
        Ok(match name {
            "always" => {
                params.none()?;
                FaultSchedule::Always
            }
            "intermittent" => {
                params.none()?;
                FaultSchedule::Intermittent
            }
            "first_half" => FaultSchedule::FirstHalf {
                switch: switch(params.read()?),
            },
            "second_half" => FaultSchedule::SecondHalf {
                switch: switch(params.read()?),
            },
            "intermittent_dwell" => {
                let p: DwellParams = params.read()?;
                FaultSchedule::IntermittentDwell {
                    min_on: p.min_on,
                    max_on: p.max_on,
                    min_off: p.min_off,
                    max_off: p.max_off,
                }
            }
            "window" => {
                let p: WindowParams = params.read()?;
                FaultSchedule::Window {
                    start: p.start,
                    end: p.end,
                }
            }
            "onset" => {
                let p: Option<OnsetParams> = params.read()?;
                p.map_or(FaultSchedule::onset(), |p| FaultSchedule::Onset {
                    min_step: p.min_step,
                    max_step: p.max_step,
                })
            }
            other => return Err(de::Error::unknown_variant(other, FaultSchedule::NAMES)),
        })
    }
}

impl<'de> Deserialize<'de> for FaultSchedule {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        tagged::deserialize(deserializer)
    }
}

impl Serialize for FaultSchedule {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            FaultSchedule::Always => tagged::serialize::<_, ()>(s, "always", None),
            FaultSchedule::Intermittent => tagged::serialize::<_, ()>(s, "intermittent", None),
            FaultSchedule::FirstHalf { switch } => {
                tagged::serialize(s, "first_half", Some(&SwitchParams { switch }))
            }
            FaultSchedule::SecondHalf { switch } => {
                tagged::serialize(s, "second_half", Some(&SwitchParams { switch }))
            }
            FaultSchedule::IntermittentDwell {
                min_on,
                max_on,
                min_off,
                max_off,
            } => tagged::serialize(
                s,
                "intermittent_dwell",
                Some(&DwellParams {
                    min_on,
                    max_on,
                    min_off,
                    max_off,
                }),
            ),
            FaultSchedule::Window { start, end } => {
                tagged::serialize(s, "window", Some(&WindowParams { start, end }))
            }
            FaultSchedule::Onset { min_step, max_step } => {
                tagged::serialize(s, "onset", Some(&OnsetParams { min_step, max_step }))
            }
        }
    }
}

// ----- evaluation -----

/// Evaluates a [`FaultSchedule`] over one episode.
///
/// Deterministic for a seed: whether the fault is active at step `t` depends
/// only on the schedule, the seed and `t`, not on which steps were queried
/// before (for [`FaultSchedule::IntermittentDwell`], steps must be queried in
/// non-decreasing order; an earlier step than the last restarts its draws
/// from the seed). Never allocates.
#[derive(Clone, Debug)]
pub struct ScheduleState {
    schedule: FaultSchedule,
    seed: u64,
    rng: ChaCha8Rng,
    /// The last step queried and its answer.
    last: Option<(u32, bool)>,
    /// Dwell schedule: whether active now, and the step at which that changes.
    dwell_on: bool,
    dwell_next_toggle: u32,
    /// Onset schedule: this episode's first active step.
    onset_step: u32,
}

impl ScheduleState {
    /// The evaluator of `schedule` for an episode seeded with `seed`.
    pub fn new(schedule: FaultSchedule, seed: u64) -> Self {
        let mut state = Self {
            schedule,
            seed,
            rng: ChaCha8Rng::seed_from_u64(seed),
            last: None,
            dwell_on: false,
            dwell_next_toggle: 0,
            onset_step: 0,
        };
        state.reset(seed);
        state
    }

    /// The schedule evaluated.
    pub fn schedule(&self) -> &FaultSchedule {
        &self.schedule
    }

    /// The seed of the current episode.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Starts a new episode seeded with `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.seed = seed;
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.last = None;
        match self.schedule {
            FaultSchedule::IntermittentDwell { .. } => {
                self.dwell_on = self.rng.random_bool(0.5);
                self.dwell_next_toggle = self.draw_dwell(self.dwell_on);
            }
            // Drawn once per episode from the seed's first words, so the
            // onset does not depend on which steps are queried.
            FaultSchedule::Onset { min_step, max_step } => {
                self.onset_step = self.rng.random_range(min_step..=max_step.max(min_step));
            }
            _ => {}
        }
    }

    /// The first active step of this episode for [`FaultSchedule::Onset`]
    /// (control steps), `None` for the other schedules.
    pub fn onset_step(&self) -> Option<u32> {
        matches!(self.schedule, FaultSchedule::Onset { .. }).then_some(self.onset_step)
    }

    /// The last control step in `0..steps` at which the fault's state
    /// differs from the step before (before step 0 it counts as inactive),
    /// for this episode's seed; `None` if it never changes, i.e. is never
    /// active in those steps. An episode that ends within this many steps
    /// saw the schedule in one state only: the same run as without the fault
    /// or with the fault at every step. Scans a copy; `self` is unchanged.
    pub fn last_change_before(&self, steps: u32) -> Option<u32> {
        let mut s = self.clone();
        s.reset(self.seed);
        let mut prev = false;
        let mut last = None;
        for t in 0..steps {
            let active = s.is_active(t);
            if active != prev {
                last = Some(t);
            }
            prev = active;
        }
        last
    }

    /// Whether the fault is active at control step `step` of the episode.
    pub fn is_active(&mut self, step: u32) -> bool {
        if let Some((last_step, active)) = self.last {
            if last_step == step {
                return active;
            }
        }
        let active = match self.schedule {
            FaultSchedule::Always => true,
            FaultSchedule::FirstHalf { switch } => step < switch,
            FaultSchedule::SecondHalf { switch } => step >= switch,
            FaultSchedule::Window { start, end } => start <= step && step < end,
            FaultSchedule::Intermittent => self.intermittent(step),
            FaultSchedule::IntermittentDwell { .. } => self.dwell(step),
            FaultSchedule::Onset { .. } => step >= self.onset_step,
        };
        self.last = Some((step, active));
        active
    }

    /// The authors' pattern, with the draws of step `t` taken from ChaCha
    /// stream `t + 1` so that they depend on the seed and `t` only.
    fn intermittent(&mut self, t: u32) -> bool {
        self.rng.set_stream(u64::from(t) + 1);
        self.rng.set_word_pos(0);
        let r1 = self.rng.random_range(0..=99u32);
        let r2 = self.rng.random_range(200..=299u32);
        let r3 = self.rng.random_range(400..=449u32);
        (r1 <= t && t <= r2) || t >= r3
    }

    fn dwell(&mut self, step: u32) -> bool {
        if matches!(self.last, Some((last, _)) if step < last) {
            self.reset(self.seed);
        }
        while step >= self.dwell_next_toggle {
            self.dwell_on = !self.dwell_on;
            let len = self.draw_dwell(self.dwell_on);
            self.dwell_next_toggle = self.dwell_next_toggle.saturating_add(len);
        }
        self.dwell_on
    }

    /// A period length for the `on` (or off) state, in steps; never 0, and
    /// never panics on unvalidated bounds.
    fn draw_dwell(&mut self, on: bool) -> u32 {
        let FaultSchedule::IntermittentDwell {
            min_on,
            max_on,
            min_off,
            max_off,
        } = self.schedule
        else {
            return u32::MAX;
        };
        let (min, max) = if on {
            (min_on, max_on)
        } else {
            (min_off, max_off)
        };
        let lo = min.max(1);
        self.rng.random_range(lo..=max.max(lo))
    }
}

/// Mixes a 64-bit `seed` with a `salt` (SplitMix64 finaliser), so that each
/// consumer of an episode seed (e.g. each joint's fault) gets its own stream.
pub fn derive_seed(seed: u64, salt: u64) -> u64 {
    let mut z = seed ^ salt.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPISODE: u32 = 500;

    fn pattern(schedule: FaultSchedule, seed: u64) -> Vec<bool> {
        let mut s = ScheduleState::new(schedule, seed);
        (0..EPISODE).map(|t| s.is_active(t)).collect()
    }

    fn parse(yaml: &str) -> Result<FaultSchedule, serde_yaml::Error> {
        serde_yaml::from_str(yaml)
    }

    #[test]
    fn always_is_active_at_every_step() {
        assert!(pattern(FaultSchedule::Always, 1).iter().all(|&a| a));
    }

    #[test]
    fn first_half_is_active_before_step_255_only() {
        let p = pattern(FaultSchedule::first_half(), 1);
        assert!(p[..255].iter().all(|&a| a));
        assert!(p[255..].iter().all(|&a| !a));
    }

    #[test]
    fn second_half_is_active_from_step_255_on() {
        let p = pattern(FaultSchedule::second_half(), 1);
        assert!(p[..255].iter().all(|&a| !a));
        assert!(p[255..].iter().all(|&a| a));
    }

    #[test]
    fn window_is_active_from_start_until_before_end() {
        let mut s = ScheduleState::new(
            FaultSchedule::Window {
                start: 100,
                end: 200,
            },
            0,
        );
        assert!(!s.is_active(99));
        assert!(s.is_active(100));
        assert!(s.is_active(199));
        assert!(!s.is_active(200));
    }

    #[test]
    fn intermittent_is_deterministic_per_seed_and_varies_between_seeds() {
        assert_eq!(
            pattern(FaultSchedule::Intermittent, 7),
            pattern(FaultSchedule::Intermittent, 7)
        );
        assert_ne!(
            pattern(FaultSchedule::Intermittent, 7),
            pattern(FaultSchedule::Intermittent, 8)
        );
    }

    #[test]
    fn intermittent_at_a_step_does_not_depend_on_earlier_queries() {
        let full = pattern(FaultSchedule::Intermittent, 3);
        let mut late = ScheduleState::new(FaultSchedule::Intermittent, 3);
        for t in [420, 50, 250, 250] {
            assert_eq!(late.is_active(t), full[t as usize], "step {t}");
        }
    }

    /// P(r1 ≤ t ≤ r2 or t ≥ r3) with r1 ~ U{0..99}, r2 ~ U{200..299}, r3 ~ U{400..449}.
    fn authors_probability(t: u32) -> f64 {
        let p_r1 = ((t + 1).min(100)) as f64 / 100.0; // P(r1 ≤ t)
        let p_r2 = (300u32.saturating_sub(t.max(200))).min(100) as f64 / 100.0; // P(r2 ≥ t)
        let p_r3 = ((t + 1).saturating_sub(400)).min(50) as f64 / 50.0; // P(r3 ≤ t)
        let a = p_r1 * p_r2;
        1.0 - (1.0 - a) * (1.0 - p_r3)
    }

    #[test]
    fn intermittent_frequency_matches_the_authors_pattern() {
        let steps = [0u32, 50, 99, 150, 250, 299, 350, 400, 425, 449, 499];
        let seeds = 4000;
        let mut counts = [0u32; 11];
        for seed in 0..seeds {
            let mut s = ScheduleState::new(FaultSchedule::Intermittent, seed);
            for (c, &t) in counts.iter_mut().zip(&steps) {
                *c += u32::from(s.is_active(t));
            }
        }
        for (c, &t) in counts.iter().zip(&steps) {
            let freq = *c as f64 / seeds as f64;
            let p = authors_probability(t);
            // 4000 draws: standard deviation ≤ 0.008, so 0.035 is > 4 sigma.
            assert!(
                (freq - p).abs() < 0.035,
                "step {t}: frequency {freq}, expected {p}"
            );
        }
        assert_eq!(authors_probability(150), 1.0);
        assert_eq!(authors_probability(350), 0.0);
        assert!((authors_probability(250) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn dwell_periods_stay_within_bounds() {
        let sched = FaultSchedule::IntermittentDwell {
            min_on: 5,
            max_on: 10,
            min_off: 20,
            max_off: 30,
        };
        for seed in 0..50 {
            let p = pattern(sched, seed);
            assert_eq!(p, pattern(sched, seed));
            // Lengths of the runs, the first and last of which may be cut.
            let mut runs: Vec<(bool, usize)> = Vec::new();
            for &a in &p {
                match runs.last_mut() {
                    Some((state, n)) if *state == a => *n += 1,
                    _ => runs.push((a, 1)),
                }
            }
            let interior = &runs[1..runs.len() - 1];
            assert!(!interior.is_empty());
            for &(on, n) in interior {
                let (lo, hi) = if on { (5, 10) } else { (20, 30) };
                assert!(
                    (lo..=hi).contains(&n),
                    "seed {seed}: {} run of {n}",
                    if on { "on" } else { "off" }
                );
            }
        }
    }

    #[test]
    fn dwell_starts_in_either_state() {
        let sched = FaultSchedule::IntermittentDwell {
            min_on: 1,
            max_on: 3,
            min_off: 1,
            max_off: 3,
        };
        let starts_on = (0..200)
            .filter(|&seed| ScheduleState::new(sched, seed).is_active(0))
            .count();
        assert!(
            (60..140).contains(&starts_on),
            "{starts_on} of 200 start active"
        );
    }

    #[test]
    fn dwell_restarts_when_a_step_goes_back() {
        let sched = FaultSchedule::IntermittentDwell {
            min_on: 2,
            max_on: 9,
            min_off: 2,
            max_off: 9,
        };
        let full = pattern(sched, 11);
        let mut s = ScheduleState::new(sched, 11);
        s.is_active(300);
        assert_eq!(s.is_active(10), full[10]);
        assert_eq!(s.is_active(400), full[400]);
    }

    #[test]
    fn onset_turns_on_once_within_its_bounds_and_stays_on() {
        let sched = FaultSchedule::Onset {
            min_step: 10,
            max_step: 150,
        };
        let mut onsets = Vec::new();
        for seed in 0..300 {
            let p = pattern(sched, seed);
            let first = p.iter().position(|&a| a).expect("turns on") as u32;
            assert!((10..=150).contains(&first), "seed {seed}: onset {first}");
            assert!(p[first as usize..].iter().all(|&a| a), "seed {seed}");
            assert_eq!(
                ScheduleState::new(sched, seed).onset_step(),
                Some(first),
                "seed {seed}"
            );
            onsets.push(first);
        }
        // Uniform over 141 steps: 300 draws cover both halves and vary.
        assert!(onsets.iter().any(|&t| t < 80) && onsets.iter().any(|&t| t > 80));
        assert_eq!(pattern(sched, 4), pattern(sched, 4));
    }

    #[test]
    fn onset_bounds_are_inclusive() {
        let exact = FaultSchedule::Onset {
            min_step: 42,
            max_step: 42,
        };
        let p = pattern(exact, 9);
        assert!(!p[41] && p[42]);
        let two = FaultSchedule::Onset {
            min_step: 3,
            max_step: 4,
        };
        let seen: Vec<u32> = (0..100)
            .map(|seed| ScheduleState::new(two, seed).onset_step().unwrap())
            .collect();
        assert!(seen.contains(&3) && seen.contains(&4), "{seen:?}");
    }

    #[test]
    fn onset_at_a_step_does_not_depend_on_earlier_queries() {
        let sched = FaultSchedule::onset();
        let full = pattern(sched, 21);
        let mut s = ScheduleState::new(sched, 21);
        for t in [400, 0, 149, 11, 150] {
            assert_eq!(s.is_active(t), full[t as usize], "step {t}");
        }
    }

    #[test]
    fn unvalidated_onset_bounds_do_not_panic() {
        let p = pattern(
            FaultSchedule::Onset {
                min_step: 90,
                max_step: 20,
            },
            0,
        );
        assert_eq!(p.iter().position(|&a| a), Some(90));
    }

    #[test]
    fn last_change_is_the_switch_the_onset_or_the_last_toggle() {
        let last = |s: FaultSchedule, seed| ScheduleState::new(s, seed).last_change_before(EPISODE);
        assert_eq!(last(FaultSchedule::Always, 0), Some(0));
        assert_eq!(last(FaultSchedule::first_half(), 0), Some(255));
        assert_eq!(last(FaultSchedule::second_half(), 0), Some(255));
        assert_eq!(
            last(FaultSchedule::Window { start: 10, end: 20 }, 0),
            Some(20)
        );
        assert_eq!(
            last(
                FaultSchedule::Window {
                    start: 10,
                    end: 900
                },
                0
            ),
            Some(10)
        );
        assert_eq!(
            last(
                FaultSchedule::Window {
                    start: 600,
                    end: 900
                },
                0
            ),
            None
        );
        let onset = FaultSchedule::onset();
        assert_eq!(last(onset, 5), ScheduleState::new(onset, 5).onset_step());
        for seed in 0..20 {
            let p = pattern(FaultSchedule::Intermittent, seed);
            let expected = (0..EPISODE as usize)
                .rev()
                .find(|&t| p[t] != (t > 0 && p[t - 1]))
                .map(|t| t as u32);
            assert_eq!(last(FaultSchedule::Intermittent, seed), expected);
        }
    }

    #[test]
    fn reset_with_the_same_seed_repeats_the_episode() {
        let mut s = ScheduleState::new(FaultSchedule::Intermittent, 5);
        let a: Vec<bool> = (0..EPISODE).map(|t| s.is_active(t)).collect();
        s.reset(5);
        let b: Vec<bool> = (0..EPISODE).map(|t| s.is_active(t)).collect();
        assert_eq!(a, b);
    }

    #[test]
    fn yaml_forms_parse() {
        assert_eq!(parse("always").unwrap(), FaultSchedule::Always);
        assert_eq!(
            parse("first_half").unwrap(),
            FaultSchedule::FirstHalf { switch: 255 }
        );
        assert_eq!(
            parse("second_half").unwrap(),
            FaultSchedule::SecondHalf { switch: 255 }
        );
        assert_eq!(
            parse("{ second_half: { switch: 200 } }").unwrap(),
            FaultSchedule::SecondHalf { switch: 200 }
        );
        assert_eq!(
            parse("{ first_half: {} }").unwrap(),
            FaultSchedule::FirstHalf { switch: 255 }
        );
        assert_eq!(parse("intermittent").unwrap(), FaultSchedule::Intermittent);
        assert_eq!(
            parse("{ window: { start: 1, end: 2 } }").unwrap(),
            FaultSchedule::Window { start: 1, end: 2 }
        );
        assert_eq!(
            parse("!window { start: 1, end: 2 }").unwrap(),
            FaultSchedule::Window { start: 1, end: 2 }
        );
        assert_eq!(
            parse("intermittent_dwell: { min_on: 1, max_on: 2, min_off: 3, max_off: 4 }").unwrap(),
            FaultSchedule::IntermittentDwell {
                min_on: 1,
                max_on: 2,
                min_off: 3,
                max_off: 4
            }
        );
        assert_eq!(
            parse("onset").unwrap(),
            FaultSchedule::Onset {
                min_step: 10,
                max_step: 150
            }
        );
        assert_eq!(
            parse("{ onset: { min_step: 10, max_step: 150 } }").unwrap(),
            FaultSchedule::onset()
        );
        assert_eq!(
            parse("{ onset: { max_step: 60 } }").unwrap(),
            FaultSchedule::Onset {
                min_step: 10,
                max_step: 60
            }
        );
        assert_eq!(parse("{ onset: {} }").unwrap(), FaultSchedule::onset());
    }

    #[test]
    fn yaml_round_trips() {
        for s in [
            FaultSchedule::Always,
            FaultSchedule::first_half(),
            FaultSchedule::SecondHalf { switch: 10 },
            FaultSchedule::Intermittent,
            FaultSchedule::IntermittentDwell {
                min_on: 1,
                max_on: 2,
                min_off: 3,
                max_off: 4,
            },
            FaultSchedule::Window { start: 5, end: 6 },
            FaultSchedule::onset(),
            FaultSchedule::Onset {
                min_step: 0,
                max_step: 7,
            },
        ] {
            let text = serde_yaml::to_string(&s).unwrap();
            assert_eq!(parse(&text).unwrap(), s, "{text}");
        }
    }

    #[test]
    fn yaml_refuses_unknown_names_fields_and_missing_parameters() {
        let e = parse("sometimes").unwrap_err().to_string();
        assert!(e.contains("sometimes") && e.contains("intermittent"), "{e}");
        let e = parse("{ window: { start: 1, end: 2, stop: 3 } }")
            .unwrap_err()
            .to_string();
        assert!(e.contains("stop"), "{e}");
        let e = parse("window").unwrap_err().to_string();
        assert!(e.contains("needs parameters"), "{e}");
        let e = parse("{ window: { start: 1 } }").unwrap_err().to_string();
        assert!(e.contains("end"), "{e}");
        let e = parse("{ always: ~, window: { start: 1, end: 2 } }")
            .unwrap_err()
            .to_string();
        assert!(e.contains("exactly one key"), "{e}");
    }

    #[test]
    fn validate_refuses_empty_windows_and_bad_dwell_bounds() {
        assert!(FaultSchedule::Window { start: 3, end: 4 }
            .validate()
            .is_ok());
        let e = FaultSchedule::Window { start: 4, end: 4 }
            .validate()
            .unwrap_err()
            .to_string();
        assert!(e.contains("schedule.window.end") && e.contains('4'), "{e}");
        let e = FaultSchedule::IntermittentDwell {
            min_on: 0,
            max_on: 2,
            min_off: 1,
            max_off: 1,
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("min_on"), "{e}");
        let e = FaultSchedule::IntermittentDwell {
            min_on: 1,
            max_on: 2,
            min_off: 5,
            max_off: 4,
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("max_off") && e.contains('4'), "{e}");
        assert!(FaultSchedule::Onset {
            min_step: 5,
            max_step: 5
        }
        .validate()
        .is_ok());
        let e = FaultSchedule::Onset {
            min_step: 50,
            max_step: 40,
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("schedule.onset.max_step") && e.contains("40") && e.contains("50"),
            "{e}"
        );
        let e = parse("{ onset: { min_step: 1, max_step: 2, at: 3 } }")
            .unwrap_err()
            .to_string();
        assert!(e.contains("at"), "{e}");
    }

    #[test]
    fn unvalidated_dwell_bounds_do_not_panic() {
        let sched = FaultSchedule::IntermittentDwell {
            min_on: 0,
            max_on: 0,
            min_off: 9,
            max_off: 3,
        };
        let p = pattern(sched, 0);
        assert_eq!(p.len(), EPISODE as usize);
    }

    #[test]
    fn derived_seeds_differ_by_salt() {
        assert_ne!(derive_seed(1, 2), derive_seed(1, 3));
        assert_eq!(derive_seed(1, 2), derive_seed(1, 2));
    }
}
