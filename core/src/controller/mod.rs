//! Controllers: they read the arm's measured joint state and write nine
//! joint position targets, and never touch the simulated hardware (the
//! ros2_control line between controllers and hardware). The ROS nodes and
//! the in-process evaluation run these same types.

mod differential_ik_qp;
mod fault_detector;
mod grasp_plan;
mod ik_baseline;
mod residual;
mod trajectory;

pub use differential_ik_qp::{DifferentialIkQp, IkQpConfig, QpIkTask, QpSolveInfo};
pub use fault_detector::{
    FaultDetector, FrozenJointRule, MAX_FROZEN_AVERAGE_STEPS, MAX_FROZEN_WINDOW_STEPS,
};
pub(crate) use grasp_plan::{grasp_set_samples, pull_path};
pub use grasp_plan::{search_grasp, GraspGoal, GraspPlan, GraspSearch};
pub use ik_baseline::{IkBaseline, IkBaselineConfig, IkMode};
pub use residual::{ik_config_version, ResidualBase};
pub use trajectory::{DrawerTrajectory, Phase};

use crate::physics::NUM_JOINTS;

/// What a controller sees each control step.
#[derive(Clone, Copy, Debug)]
pub struct ControllerInput<'a> {
    /// Control step index in the episode.
    pub step: u32,
    /// Time since the episode start, s.
    pub time_s: f64,
    /// Measured joint positions (7 rad, 2 m).
    pub position: &'a [f64; NUM_JOINTS],
    /// Measured joint velocities (rad/s, m/s).
    pub velocity: &'a [f64; NUM_JOINTS],
    /// Measured drawer opening, m.
    pub drawer_position: f64,
    /// Measured drawer speed, m/s.
    pub drawer_velocity: f64,
    /// Which arm joints have an active fault, for the `oracle` analysis
    /// controller only (from `/diagnostics`); `None` for every real controller.
    pub oracle_faults: Option<&'a [bool; 7]>,
}

impl<'a> ControllerInput<'a> {
    /// The input of `env`'s current control step (its step index and time),
    /// measured as `state` (the env's own state, or a perturbed copy of it),
    /// with `oracle_faults` for an oracle controller only.
    pub fn measured(
        env: &crate::env::DrawerEnv,
        state: &'a crate::physics::SceneState,
        oracle_faults: Option<&'a [bool; 7]>,
    ) -> Self {
        Self {
            step: env.step_index(),
            time_s: env.time(),
            position: &state.position,
            velocity: &state.velocity,
            drawer_position: state.drawer_position,
            drawer_velocity: state.drawer_velocity,
            oracle_faults,
        }
    }
}

/// A controller of the arm.
pub trait Controller: Send {
    /// A short name (`ik`, `ik-closed-loop`, ...).
    fn name(&self) -> &str;
    /// Starts a new episode from the measured start configuration.
    fn reset(&mut self, start: &[f64; NUM_JOINTS]);
    /// Writes the nine joint position targets for this step into `out`.
    fn update(&mut self, input: &ControllerInput, out: &mut [f64; NUM_JOINTS]);
}

/// Runs `controller` for one episode on `env` (reset with `seed` beforehand
/// by the caller), returning the episode's statistics. The oracle controller
/// gets the drivers' fault state; every other gets none.
pub fn run_episode(
    env: &mut crate::env::DrawerEnv,
    controller: &mut dyn Controller,
    oracle: bool,
) -> crate::task::EpisodeStats {
    run_episode_observed(env, controller, oracle, |_, _| {})
}

/// [`run_episode`], calling `after_step` with the scene and the step's
/// result after every successful step (for traces; allocates nothing itself).
pub fn run_episode_observed(
    env: &mut crate::env::DrawerEnv,
    controller: &mut dyn Controller,
    oracle: bool,
    after_step: impl FnMut(&crate::env::DrawerEnv, &crate::env::StepResult),
) -> crate::task::EpisodeStats {
    run_episode_in(env, controller, oracle, None, after_step)
}

/// [`run_episode`] in a perturbed world's sensors and command path
/// ([`crate::perturb::Perturbation::episode`]): the controller measures
/// noisy arm positions, and its targets reach the drives late.
pub fn run_episode_perturbed(
    env: &mut crate::env::DrawerEnv,
    controller: &mut dyn Controller,
    oracle: bool,
    perturbation: &mut crate::perturb::EpisodePerturbation,
) -> crate::task::EpisodeStats {
    run_episode_in(env, controller, oracle, Some(perturbation), |_, _| {})
}

fn run_episode_in(
    env: &mut crate::env::DrawerEnv,
    controller: &mut dyn Controller,
    oracle: bool,
    mut perturbation: Option<&mut crate::perturb::EpisodePerturbation>,
    mut after_step: impl FnMut(&crate::env::DrawerEnv, &crate::env::StepResult),
) -> crate::task::EpisodeStats {
    let start = env.state().position;
    controller.reset(&start);
    let mut out = [0.0; NUM_JOINTS];
    loop {
        let faults: [bool; 7] =
            std::array::from_fn(|i| matches!(env.health(i), crate::driver::DriverHealth::Fault(_)));
        let mut state = *env.state();
        if let Some(p) = perturbation.as_deref_mut() {
            p.measure(&mut state.position);
        }
        let input = ControllerInput::measured(env, &state, oracle.then_some(&faults));
        controller.update(&input, &mut out);
        let command = match perturbation.as_deref_mut() {
            Some(p) => p.command(&out, &start),
            None => out,
        };
        match env.step_targets(&command) {
            Ok(r) => {
                after_step(env, &r);
                if r.done {
                    break;
                }
            }
            Err(_) => break,
        }
    }
    *env.stats()
}
