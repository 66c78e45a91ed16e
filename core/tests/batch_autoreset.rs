//! The batch's two autoreset modes (gymnasium 1.x's SAME_STEP and NEXT_STEP)
//! run the same episodes, and a non-finite action is refused, not held.

use std::sync::Arc;

use ftc_core::batch::{AutoReset, BatchStep, BatchedEnv};
use ftc_core::config::TaskConfig;
use ftc_core::env::FaultPlan;
use ftc_core::fault::FaultRandomization;
use ftc_core::task::{ACTION_DIM, OBS_DIM};
use ftc_core::CoreError;

const ENVS: usize = 2;

fn short_task() -> Arc<TaskConfig> {
    let mut cfg = TaskConfig::shipped().expect("shipped task");
    cfg.timing.episode_steps = 12;
    Arc::new(cfg)
}

/// Per environment, the observations of every episode, first to last.
fn episodes(mode: AutoReset, calls: usize) -> Vec<Vec<Vec<Vec<f32>>>> {
    let plan = FaultPlan::Random(FaultRandomization::default());
    let mut b = BatchedEnv::new(short_task(), ENVS, plan, 7).expect("batch");
    b.set_autoreset(mode);
    let mut obs = vec![0.0; ENVS * OBS_DIM];
    b.observe(&mut obs).expect("observe");
    let mut eps: Vec<Vec<Vec<Vec<f32>>>> = (0..ENVS)
        .map(|i| vec![vec![obs[i * OBS_DIM..(i + 1) * OBS_DIM].to_vec()]])
        .collect();
    let actions = vec![0.3f32; ENVS * ACTION_DIM];
    let mut out = BatchStep::default();
    for _ in 0..calls {
        b.step(&actions, &mut out).expect("step");
        for (i, e) in eps.iter_mut().enumerate() {
            let row = |v: &[f32]| v[i * OBS_DIM..(i + 1) * OBS_DIM].to_vec();
            let ended = out.success[i] + out.timeout[i] + out.failed[i] > 0;
            if out.reset[i] == 1 {
                assert_eq!(
                    mode,
                    AutoReset::NextStep,
                    "only NEXT_STEP spends a step on a reset"
                );
                assert_eq!(out.reward[i], 0.0, "a reset step has no reward");
                assert!(!ended, "a reset step ends nothing");
                e.push(vec![row(&out.obs)]);
            } else if ended {
                e.last_mut().expect("episode").push(row(&out.final_obs));
                if mode == AutoReset::SameStep {
                    e.push(vec![row(&out.obs)]);
                } else {
                    assert_eq!(
                        row(&out.obs),
                        row(&out.final_obs),
                        "NEXT_STEP returns the last observation"
                    );
                }
            } else {
                e.last_mut().expect("episode").push(row(&out.obs));
            }
        }
    }
    eps
}

#[test]
fn next_step_autoreset_runs_the_same_episodes_as_same_step() {
    // 12-step episodes: 3 whole ones and the fourth one's start take 36 calls in
    // SAME_STEP, 39 in NEXT_STEP (a call per reset).
    let same = episodes(AutoReset::SameStep, 36);
    let next = episodes(AutoReset::NextStep, 39);
    for i in 0..ENVS {
        let lens = |e: &Vec<Vec<Vec<f32>>>| e.iter().map(Vec::len).collect::<Vec<_>>();
        assert_eq!(
            same[i].len(),
            4,
            "three ended episodes and a fresh one: {:?} {:?}",
            lens(&same[i]),
            lens(&next[i])
        );
        assert_eq!(next[i].len(), 4);
        for k in 0..3 {
            assert_eq!(same[i][k].len(), 13, "first observation and 12 steps");
            assert_eq!(same[i][k], next[i][k], "env {i}, episode {k}");
        }
        assert_eq!(
            same[i][3], next[i][3],
            "the fourth episode's first observation"
        );
    }
    assert_ne!(
        same[0][0][0], same[0][1][0],
        "episodes differ in their start pose"
    );
}

#[test]
fn nan_action_is_refused_and_nothing_steps() {
    let mut b = BatchedEnv::new(short_task(), ENVS, FaultPlan::None, 3).expect("batch");
    let mut before = vec![0.0; ENVS * OBS_DIM];
    b.observe(&mut before).expect("observe");
    let mut actions = vec![0.5f32; ENVS * ACTION_DIM];
    actions[ACTION_DIM + 4] = f32::NAN;
    let mut out = BatchStep::default();
    match b.step(&actions, &mut out) {
        Err(CoreError::NonFinite { what, index, .. }) => {
            assert_eq!(what, "actions");
            assert_eq!(index, ACTION_DIM + 4);
        }
        other => panic!("a NaN action must be refused, got {other:?}"),
    }
    let mut after = vec![0.0; ENVS * OBS_DIM];
    b.observe(&mut after).expect("observe");
    assert_eq!(before, after, "no environment stepped");
    assert_eq!(b.env(0).step_index(), 0);
}

#[test]
fn switching_to_same_step_resets_a_pending_episode() {
    let mut b = BatchedEnv::new(short_task(), 1, FaultPlan::None, 5).expect("batch");
    b.set_autoreset(AutoReset::NextStep);
    let actions = vec![0.0f32; ACTION_DIM];
    let mut out = BatchStep::default();
    for _ in 0..12 {
        b.step(&actions, &mut out).expect("step");
    }
    assert_eq!(out.timeout[0], 1, "the 12th step times out");
    assert_eq!(b.env(0).step_index(), 12, "NEXT_STEP has not reset yet");
    b.set_autoreset(AutoReset::SameStep);
    assert_eq!(
        b.env(0).step_index(),
        0,
        "the pending reset happened on the switch"
    );
}

#[test]
fn only_a_failure_is_terminated_success_and_time_out_are_truncated() {
    let mut s = BatchStep {
        success: vec![1, 0, 0, 0],
        timeout: vec![0, 1, 0, 0],
        failed: vec![0, 0, 1, 0],
        ..Default::default()
    };
    let rule = |s: &BatchStep| {
        (0..4)
            .map(|i| (s.terminated(i), s.truncated(i)))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        rule(&s),
        [(false, true), (false, true), (true, false), (false, false)]
    );
    s.timeout[2] = 0;
    assert!(
        s.terminated(2) && !s.truncated(2),
        "a reflex is a true terminal"
    );
}
