//! [`ObservationHistory`]: the policy's memory, a stack of its last frames.
//!
//! The task is partially observable: one observation does not say which
//! joint has failed, but a few steps of commanded actions against the motion
//! that followed do. A policy with `history_frames: k` in its contract sees
//! the last `k` frames, newest first; a frame is one observation
//! ([`OBS_DIM`] values, [`super::OBS_TERMS`]) followed by the action that was
//! taken *before* it ([`ACTION_DIM`] values in ±clip), so that frame `j`
//! pairs what the policy did at step `t−j−1` with what it saw at `t−j`.
//!
//! At an episode's start there is no past: the first push after
//! [`ObservationHistory::clear`] fills every frame with the first
//! observation and a zero action. The trainer's environment and every runner
//! of a policy ([`crate::env::DrawerEnv`], ftc-policy's controller) keep
//! their history with this one type, so the layout is defined here only.

use crate::error::{CoreError, Result};
use crate::task::{ACTION_DIM, OBS_DIM};

/// Values of one frame: the observation, then the action before it.
pub const FRAME_DIM: usize = OBS_DIM + ACTION_DIM;

/// Most frames a history may hold (about 1 s at the 60 Hz control rate).
pub const MAX_HISTORY_FRAMES: usize = 64;

/// Length of the input of a policy with `frames` frames of memory: the
/// observation alone ([`OBS_DIM`]) for 0, else `frames · FRAME_DIM`.
pub const fn policy_input_dim(frames: usize) -> usize {
    if frames == 0 {
        OBS_DIM
    } else {
        frames * FRAME_DIM
    }
}

/// Says in words how a policy input of `frames` frames is laid out (the
/// policy contract's `history_layout`).
pub const HISTORY_LAYOUT: &str =
    "history_frames frames, newest first; a frame is the obs_layout values \
     then the action_dim actions taken before them (clamped to +-action_clip); after a reset every \
     frame holds the first observation and zero actions";

/// The last `frames` frames, newest first, in one flat buffer.
#[derive(Clone, Debug)]
pub struct ObservationHistory {
    frames: usize,
    action_clip: f32,
    input: Vec<f32>,
    empty: bool,
}

impl ObservationHistory {
    /// A history of `frames` frames (1 to [`MAX_HISTORY_FRAMES`]); actions
    /// are stored clamped to ±`action_clip` (the task's `action.clip`), as
    /// the action mapping reads them. The only allocation is here.
    pub fn new(frames: usize, action_clip: f64) -> Result<Self> {
        if !(1..=MAX_HISTORY_FRAMES).contains(&frames) {
            return Err(CoreError::InvalidValue {
                field: "history_frames".into(),
                value: frames.to_string(),
                reason: format!("a history holds 1 to {MAX_HISTORY_FRAMES} frames"),
            });
        }
        Ok(Self {
            frames,
            action_clip: action_clip as f32,
            input: vec![0.0; frames * FRAME_DIM],
            empty: true,
        })
    }

    /// Frames held.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Length of the policy input: `frames · FRAME_DIM`.
    pub fn input_dim(&self) -> usize {
        self.input.len()
    }

    /// Forgets the past (an episode reset, a new policy): the next push
    /// fills every frame.
    pub fn clear(&mut self) {
        self.empty = true;
    }

    /// Adds the newest frame: `obs`, seen after `previous_action` was taken.
    /// A non-finite action value is stored as 0 (the mapping reads it so);
    /// the observation is stored as given. Allocates nothing.
    pub fn push(&mut self, obs: &[f32; OBS_DIM], previous_action: &[f32; ACTION_DIM]) {
        if !self.empty {
            let len = self.input.len();
            self.input.copy_within(0..len - FRAME_DIM, FRAME_DIM);
        }
        let (o, a) = self.input[..FRAME_DIM].split_at_mut(OBS_DIM);
        o.copy_from_slice(obs);
        for (slot, &x) in a.iter_mut().zip(previous_action) {
            *slot = if x.is_finite() {
                x.clamp(-self.action_clip, self.action_clip)
            } else {
                0.0
            };
        }
        if std::mem::take(&mut self.empty) {
            // No past yet: the first observation with a zero action, in every frame.
            self.input[OBS_DIM..FRAME_DIM].fill(0.0);
            for f in 1..self.frames {
                self.input.copy_within(0..FRAME_DIM, f * FRAME_DIM);
            }
        }
    }

    /// The policy input, newest frame first (`input_dim` values).
    pub fn input(&self) -> &[f32] {
        &self.input
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(v: f32) -> [f32; OBS_DIM] {
        [v; OBS_DIM]
    }

    #[test]
    fn the_first_push_fills_every_frame_with_a_zero_action() {
        let mut h = ObservationHistory::new(3, 1.0).unwrap();
        h.push(&obs(0.5), &[0.7; ACTION_DIM]);
        for f in 0..3 {
            let frame = &h.input()[f * FRAME_DIM..(f + 1) * FRAME_DIM];
            assert!(frame[..OBS_DIM].iter().all(|&x| x == 0.5));
            assert!(frame[OBS_DIM..].iter().all(|&x| x == 0.0), "frame {f}");
        }
    }

    #[test]
    fn frames_are_newest_first_and_pair_an_observation_with_the_action_before_it() {
        let mut h = ObservationHistory::new(3, 1.0).unwrap();
        h.push(&obs(0.0), &[0.0; ACTION_DIM]);
        h.push(&obs(1.0), &[0.1; ACTION_DIM]);
        h.push(&obs(2.0), &[0.2; ACTION_DIM]);
        h.push(&obs(3.0), &[0.3; ACTION_DIM]);
        let frame = |h: &ObservationHistory, f: usize| {
            let start = f * FRAME_DIM;
            (h.input()[start], h.input()[start + OBS_DIM])
        };
        assert_eq!(frame(&h, 0), (3.0, 0.3));
        assert_eq!(frame(&h, 1), (2.0, 0.2));
        assert_eq!(frame(&h, 2), (1.0, 0.1));
        h.clear();
        h.push(&obs(9.0), &[0.5; ACTION_DIM]);
        assert_eq!(frame(&h, 2), (9.0, 0.0));
    }

    #[test]
    fn actions_are_stored_as_the_mapping_reads_them() {
        let mut h = ObservationHistory::new(1, 1.0).unwrap();
        h.push(&obs(0.0), &[0.0; ACTION_DIM]);
        let mut a = [2.0; ACTION_DIM];
        a[1] = f32::NAN;
        a[2] = -3.0;
        h.push(&obs(0.0), &a);
        assert_eq!(&h.input()[OBS_DIM..OBS_DIM + 3], &[1.0, 0.0, -1.0]);
    }

    #[test]
    fn a_history_of_no_frames_or_too_many_is_refused() {
        for k in [0, MAX_HISTORY_FRAMES + 1] {
            let e = ObservationHistory::new(k, 1.0).unwrap_err().to_string();
            assert!(e.contains("history_frames"), "{e}");
        }
    }
}
