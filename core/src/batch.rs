//! [`BatchedEnv`]: N drawer environments stepped with one call, in parallel
//! over the machine's cores, with flat f32 buffers (what the trainer binds).

use std::sync::Arc;

use rayon::prelude::*;

use crate::config::TaskConfig;
use crate::env::{DrawerEnv, FaultPlan};
use crate::error::{CoreError, Result};
use crate::fault::{derive_seed, PRIVILEGED_FEATURES};
use crate::task::{ActionInterface, EpisodeStats, RewardTerms, ACTION_DIM, OBS_DIM};

/// Number of reward terms reported per environment and step: dist, rot,
/// handle, open, bonus, grasp, overspeed, total.
pub const REWARD_TERMS: usize = 8;

/// What one batched step wrote, per environment.
#[derive(Clone, Debug, Default)]
pub struct BatchStep {
    /// Policy inputs after the step (auto-reset ones are of the new
    /// episode), N × [`BatchedEnv::input_dim`]: the 23 observation values,
    /// or the policy's history ([`BatchedEnv::set_history_frames`]).
    pub obs: Vec<f32>,
    /// Critic-only privileged features after the step, N × 8.
    pub privileged: Vec<f32>,
    /// Rewards, N.
    pub reward: Vec<f32>,
    /// Reward terms, N × 8.
    pub terms: Vec<f32>,
    /// Episode ended by success (the trainer bootstraps the value there too), N.
    pub success: Vec<u8>,
    /// Episode ended by time-out, N.
    pub timeout: Vec<u8>,
    /// Episode ended as failed: by a reflex (the Franka stopped: a true
    /// terminal) or by a physics failure, N.
    pub failed: Vec<u8>,
    /// Policy input before the auto-reset for the ended episodes (else a
    /// copy), N × [`BatchedEnv::input_dim`].
    pub final_obs: Vec<f32>,
    /// [`AutoReset::NextStep`]: the environment was reset in this step
    /// instead of stepped (its action ignored), N.
    pub reset: Vec<u8>,
}

/// When an ended episode restarts (gymnasium 1.x's `AutoresetMode`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AutoReset {
    /// In the step that ended it: that step's observation is the new
    /// episode's first, and the ended episode's last is in
    /// [`BatchStep::final_obs`]. What the project's trainer uses: no step is
    /// spent on a reset.
    #[default]
    SameStep,
    /// In the next step: the ending step returns the ended episode's last
    /// observation; the next step ignores that environment's action, resets
    /// it and returns the new episode's first observation with reward 0 and
    /// no end flag ([`BatchStep::reset`] marks it). What gymnasium's vector
    /// wrappers (observation normalisation and the like) require.
    NextStep,
}

impl BatchStep {
    /// The project's episode rule, gymnasium's `terminated`: environment
    /// `i`'s episode ended where the value after is truly zero, by a reflex
    /// (the arm stopped) or a non-finite physics state.
    pub fn terminated(&self, i: usize) -> bool {
        self.failed[i] != 0
    }

    /// Gymnasium's `truncated`: the episode ended by success or by the time
    /// limit. A success is not a true terminal: its value is bootstrapped, or
    /// the agent learns to hover at the threshold and farm the opening reward.
    pub fn truncated(&self, i: usize) -> bool {
        self.success[i] != 0 || self.timeout[i] != 0
    }
}

/// N environments with automatic resets. Environment `i`'s `k`-th episode is
/// seeded with `derive_seed(derive_seed(seed, i), k)`, so results do not
/// depend on the number of threads or on the autoreset mode.
pub struct BatchedEnv {
    envs: Vec<DrawerEnv>,
    episode: Vec<u64>,
    seed: u64,
    finished: Vec<(usize, EpisodeStats)>,
    autoreset: AutoReset,
    /// [`AutoReset::NextStep`]: environments whose episode ended in the last step.
    pending_reset: Vec<bool>,
}

impl BatchedEnv {
    /// `n` environments of `cfg`, each with fault `plan`, reset from `seed`.
    pub fn new(cfg: Arc<TaskConfig>, n: usize, plan: FaultPlan, seed: u64) -> Result<Self> {
        let envs = (0..n)
            .into_par_iter()
            .map(|_| {
                let mut e = DrawerEnv::new(Arc::clone(&cfg))?;
                e.set_fault_plan(plan.clone());
                Ok(e)
            })
            .collect::<Result<Vec<_>>>()?;
        let mut b = Self {
            envs,
            episode: vec![0; n],
            seed,
            finished: Vec::new(),
            autoreset: AutoReset::default(),
            pending_reset: vec![false; n],
        };
        b.reset_all(seed);
        Ok(b)
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Resets every environment, episode counters from 0, seeds from `seed`.
    pub fn reset_all(&mut self, seed: u64) {
        self.seed = seed;
        let s = seed;
        self.envs
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, e)| e.reset(derive_seed(derive_seed(s, i as u64), 0)));
        self.episode.iter_mut().for_each(|k| *k = 0);
        self.pending_reset.iter_mut().for_each(|p| *p = false);
        self.finished.clear();
    }

    /// Sets every environment's action interface
    /// ([`DrawerEnv::set_action_interface`]), from the next step on.
    pub fn set_action_interface(&mut self, interface: ActionInterface) -> Result<()> {
        self.envs
            .par_iter_mut()
            .try_for_each(|e| e.set_action_interface(interface))
    }

    /// The action interface (every environment's).
    pub fn action_interface(&self) -> ActionInterface {
        self.envs
            .first()
            .map_or(ActionInterface::Increment, DrawerEnv::action_interface)
    }

    /// The autoreset mode (default [`AutoReset::SameStep`]).
    pub fn autoreset(&self) -> AutoReset {
        self.autoreset
    }

    /// Sets the autoreset mode. Switching from [`AutoReset::NextStep`] with
    /// episodes ended and not yet reset resets them now, as the next step would.
    pub fn set_autoreset(&mut self, mode: AutoReset) {
        if mode == AutoReset::SameStep {
            for i in 0..self.len() {
                if std::mem::take(&mut self.pending_reset[i]) {
                    self.reset_next_episode(i);
                }
            }
        }
        self.autoreset = mode;
    }

    /// Environment `i`'s next episode: its episode counter advanced, reset
    /// from the derived seed.
    fn reset_next_episode(&mut self, i: usize) {
        self.episode[i] += 1;
        let s = derive_seed(derive_seed(self.seed, i as u64), self.episode[i]);
        self.envs[i].reset(s);
    }

    /// Gives every environment's policy a memory of its last `frames`
    /// frames ([`crate::task::ObservationHistory`]; 0: none), from its
    /// current observation on.
    pub fn set_history_frames(&mut self, frames: usize) -> Result<()> {
        for e in &mut self.envs {
            e.set_history_frames(frames)?;
        }
        Ok(())
    }

    /// Frames of the policies' memory (0: none).
    pub fn history_frames(&self) -> usize {
        self.envs.first().map_or(0, DrawerEnv::history_frames)
    }

    /// Values of one environment's policy input: 23 (the observation), or
    /// the history's `frames × 32`.
    pub fn input_dim(&self) -> usize {
        self.envs
            .first()
            .map_or(OBS_DIM, DrawerEnv::policy_input_dim)
    }

    /// Writes every environment's policy input into `obs` (N × [`BatchedEnv::input_dim`]).
    pub fn observe(&self, obs: &mut [f32]) -> Result<()> {
        let dim = self.input_dim();
        check_len("obs", obs.len(), self.len() * dim)?;
        for (e, o) in self.envs.iter().zip(obs.chunks_exact_mut(dim)) {
            e.observe_policy_input(o);
        }
        Ok(())
    }

    /// Writes every environment's privileged features into `out` (N × 8).
    pub fn privileged(&self, out: &mut [f32]) -> Result<()> {
        check_len("privileged", out.len(), self.len() * PRIVILEGED_FEATURES)?;
        for (e, o) in self
            .envs
            .iter()
            .zip(out.chunks_exact_mut(PRIVILEGED_FEATURES))
        {
            o.copy_from_slice(&e.privileged());
        }
        Ok(())
    }

    /// Steps all environments with `actions` (N × 9), writing into `out`
    /// (buffers resized to fit). Ended episodes reset as [`AutoReset`] says;
    /// their statistics are kept for [`BatchedEnv::take_finished`].
    ///
    /// A non-finite action is refused ([`CoreError::NonFinite`], index into
    /// `actions`) and nothing steps: a trainer's NaN is a bug to report, not
    /// a command to hold. (The ROS node, by contrast, holds and says so.)
    pub fn step(&mut self, actions: &[f32], out: &mut BatchStep) -> Result<()> {
        let n = self.len();
        check_len("actions", actions.len(), n * ACTION_DIM)?;
        if let Some((index, &v)) = actions.iter().enumerate().find(|(_, a)| !a.is_finite()) {
            return Err(CoreError::NonFinite {
                what: "actions".into(),
                index,
                value: f64::from(v),
            });
        }
        let dim = self.input_dim();
        out.obs.resize(n * dim, 0.0);
        out.final_obs.resize(n * dim, 0.0);
        out.privileged.resize(n * PRIVILEGED_FEATURES, 0.0);
        out.reward.resize(n, 0.0);
        out.terms.resize(n * REWARD_TERMS, 0.0);
        out.success.resize(n, 0);
        out.timeout.resize(n, 0);
        out.failed.resize(n, 0);
        out.reset.resize(n, 0);
        let seed = self.seed;
        let next_step = self.autoreset == AutoReset::NextStep;
        let ended: Vec<Ended> = self
            .envs
            .par_iter_mut()
            .zip(self.episode.par_iter_mut())
            .zip(self.pending_reset.par_iter_mut())
            .zip(actions.par_chunks_exact(ACTION_DIM))
            .zip(out.obs.par_chunks_exact_mut(dim))
            .zip(out.final_obs.par_chunks_exact_mut(dim))
            .zip(out.privileged.par_chunks_exact_mut(PRIVILEGED_FEATURES))
            .zip(out.terms.par_chunks_exact_mut(REWARD_TERMS))
            .enumerate()
            .map(
                |(i, (((((((env, episode), pending), a), obs), final_obs), privileged), terms))| {
                    if std::mem::take(pending) {
                        *episode += 1;
                        env.reset(derive_seed(derive_seed(seed, i as u64), *episode));
                        env.observe_policy_input(obs);
                        final_obs.copy_from_slice(obs);
                        terms.fill(0.0);
                        privileged.copy_from_slice(&env.privileged());
                        return Ended {
                            reset: true,
                            ..Default::default()
                        };
                    }
                    let r = env.step_action(a.try_into().expect("chunk"));
                    write_terms(&r.reward, terms);
                    env.observe_policy_input(obs);
                    final_obs.copy_from_slice(obs);
                    let mut ended = Ended {
                        reward: r.reward.total as f32,
                        ..Default::default()
                    };
                    if r.done {
                        ended.stats = Some(*env.stats());
                        ended.flags = (
                            r.success,
                            r.timeout && !r.success && r.reflex.is_none(),
                            r.failed || r.reflex.is_some(),
                        );
                        if next_step {
                            *pending = true;
                        } else {
                            *episode += 1;
                            env.reset(derive_seed(derive_seed(seed, i as u64), *episode));
                            env.observe_policy_input(obs);
                        }
                    }
                    privileged.copy_from_slice(&env.privileged());
                    ended
                },
            )
            .collect();
        for (i, e) in ended.into_iter().enumerate() {
            out.reward[i] = e.reward;
            out.success[i] = u8::from(e.flags.0);
            out.timeout[i] = u8::from(e.flags.1);
            out.failed[i] = u8::from(e.flags.2);
            out.reset[i] = u8::from(e.reset);
            if let Some(stats) = e.stats {
                self.finished.push((i, stats));
            }
        }
        Ok(())
    }

    /// Statistics of the episodes that ended since the last call, with their environment index.
    pub fn take_finished(&mut self) -> Vec<(usize, EpisodeStats)> {
        std::mem::take(&mut self.finished)
    }

    /// Gives every environment fault `plan`; it applies from each one's next reset.
    pub fn set_fault_plan(&mut self, plan: &FaultPlan) {
        self.envs
            .iter_mut()
            .for_each(|e| e.set_fault_plan(plan.clone()));
    }

    /// Environment `i`.
    pub fn env(&self, i: usize) -> &DrawerEnv {
        &self.envs[i]
    }

    /// Environment `i`, mutable (e.g. to change its fault plan).
    pub fn env_mut(&mut self, i: usize) -> &mut DrawerEnv {
        &mut self.envs[i]
    }
}

/// One environment's outcome of a batched step.
#[derive(Default)]
struct Ended {
    reset: bool,
    reward: f32,
    flags: (bool, bool, bool),
    stats: Option<EpisodeStats>,
}

fn write_terms(t: &RewardTerms, out: &mut [f32]) {
    let v = [
        t.dist,
        t.rot,
        t.handle,
        t.open,
        t.bonus,
        t.grasp,
        t.overspeed,
        t.total,
    ];
    for (o, x) in out.iter_mut().zip(v) {
        *o = x as f32;
    }
}

fn check_len(what: &str, got: usize, expected: usize) -> Result<()> {
    if got != expected {
        return Err(CoreError::LengthMismatch {
            what: what.into(),
            expected,
            got,
        });
    }
    Ok(())
}
