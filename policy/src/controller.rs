//! [`PolicyController`]: a trained policy as a [`Controller`] of the arm.
//!
//! Each control step: the observation from the measured joint and drawer
//! state (ftc-core's [`ObservationModel`], the one the trainer saw), the
//! network's action, and the task's action mapping
//! ([`apply_action`]: `target += speed_scale · dt · a · action_scale`,
//! clamped to the joint limits) on the controller's own targets, which it
//! writes out. The targets start at the measured configuration on `reset`.
//! A residual policy (`action_interface` `residual:<ik mode>:…` in its
//! contract) wraps that IK controller instead ([`ResidualBase`]): each step
//! the base's targets, corrected by the action. A policy with memory
//! (`history_frames` in its contract) sees its last frames
//! ([`ObservationHistory`], the trainer's layout), which start afresh at
//! every reset; a new controller (a swapped-in policy) starts with none.
//!
//! A refused step (a non-finite measurement, a non-finite action, an
//! inference error) holds the targets where they were and is counted.

use std::sync::Arc;

use ftc_core::config::TaskConfig;
use ftc_core::controller::{Controller, ControllerInput, ResidualBase};
use ftc_core::physics::{SceneState, NUM_JOINTS};
use ftc_core::task::{
    apply_action, ActionInterface, ObservationHistory, ObservationModel, ACTION_DIM, OBS_DIM,
};

use crate::error::{PolicyError, Result};
use crate::onnx_policy::OnnxPolicy;

/// What the last control step did.
#[derive(Clone, Debug, Default)]
pub enum StepOutcome {
    /// No step yet since the last reset.
    #[default]
    NotStarted,
    /// The action was applied to the targets.
    Applied,
    /// The step was refused and the targets held; why.
    Held(Arc<PolicyError>),
}

/// A trained policy driving the arm's joint position targets.
pub struct PolicyController {
    name: String,
    policy: OnnxPolicy,
    /// The IK controller a residual policy corrects.
    residual: Option<Box<ResidualBase>>,
    observer: ObservationModel,
    /// The policy's memory, when its contract gives it one.
    history: Option<ObservationHistory>,
    task: Arc<TaskConfig>,
    targets: [f64; NUM_JOINTS],
    obs: [f32; OBS_DIM],
    action: [f32; ACTION_DIM],
    last: StepOutcome,
    refused_steps: u64,
}

impl PolicyController {
    /// A controller running `policy` (loaded for `task`) on the task `task`.
    ///
    /// Also checks the joint limits the policy's observation was scaled with
    /// against the robot's (the URDF is not covered by the task version).
    /// A residual policy's base controller is built here (off any control
    /// loop: it loads the URDF).
    pub fn new(policy: OnnxPolicy, task: Arc<TaskConfig>) -> Result<Self> {
        let observer = ObservationModel::new(&task)?;
        let residual = match policy.contract().action_interface {
            ActionInterface::Increment => None,
            ActionInterface::Residual(r) => {
                Some(Box::new(ResidualBase::shipped(r, Arc::clone(&task))?))
            }
        };
        policy
            .contract()
            .check_joint_limits(&task.joint_names(), observer.limits())?;
        let name = format!(
            "policy:{}",
            policy
                .path()
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        );
        let history = match policy.contract().history_frames {
            0 => None,
            k => Some(ObservationHistory::new(k, task.action.clip)?),
        };
        Ok(Self {
            name,
            policy,
            residual,
            observer,
            history,
            task,
            targets: [0.0; NUM_JOINTS],
            obs: [0.0; OBS_DIM],
            action: [0.0; ACTION_DIM],
            last: StepOutcome::NotStarted,
            refused_steps: 0,
        })
    }

    /// The policy.
    pub fn policy(&self) -> &OnnxPolicy {
        &self.policy
    }

    /// The task it runs.
    pub fn task(&self) -> Arc<TaskConfig> {
        Arc::clone(&self.task)
    }

    /// The current joint position targets (7 rad, 2 m).
    pub fn targets(&self) -> &[f64; NUM_JOINTS] {
        &self.targets
    }

    /// The last step's observation.
    pub fn last_observation(&self) -> &[f32; OBS_DIM] {
        &self.obs
    }

    /// The last applied action (in [-1, 1]).
    pub fn last_action(&self) -> &[f32; ACTION_DIM] {
        &self.action
    }

    /// What the last step did.
    pub fn last_outcome(&self) -> &StepOutcome {
        &self.last
    }

    /// Steps refused (targets held) since the controller was made.
    pub fn refused_steps(&self) -> u64 {
        self.refused_steps
    }

    /// Runs the network `runs` times on `obs` (to warm it up off the control
    /// loop; a policy with memory sees `obs` in every frame); the targets,
    /// the base, the history and the last action are untouched.
    pub fn warm_up(&mut self, obs: &[f32; OBS_DIM], runs: usize) -> Result<()> {
        let mut action = [0.0f32; ACTION_DIM];
        let mut scratch = self.history.clone();
        let input: &[f32] = match &mut scratch {
            None => obs,
            Some(h) => {
                h.clear();
                h.push(obs, &action);
                h.input()
            }
        };
        for _ in 0..runs {
            self.policy.act(input, &mut action)?;
        }
        Ok(())
    }

    /// The policy's input of the last step: the observation, or the history
    /// ending with it.
    pub fn last_input(&self) -> &[f32] {
        match &self.history {
            None => &self.obs,
            Some(h) => h.input(),
        }
    }

    /// How the policy's action becomes targets (its contract's).
    pub fn action_interface(&self) -> ActionInterface {
        self.policy.contract().action_interface
    }

    /// A residual policy's base controller.
    pub fn residual_base(&self) -> Option<&ResidualBase> {
        self.residual.as_deref()
    }

    /// One step from the observation already built of `input` (and pushed
    /// into the history): act, then map the action onto the targets. On an
    /// error the targets are unchanged (a residual base has still stepped,
    /// so it keeps its own time).
    fn step_observation(&mut self, input: &ControllerInput) -> Result<()> {
        let mut action = [0.0f32; ACTION_DIM];
        let acted = match &self.history {
            None => self.policy.act(&self.obs, &mut action),
            Some(h) => self.policy.act(h.input(), &mut action),
        };
        let limits = self.observer.limits();
        match &mut self.residual {
            None => {
                acted?;
                apply_action(&mut self.targets, &action, limits, &self.task);
            }
            Some(base) => {
                let mut targets = self.targets;
                // The base steps either way (it keeps the episode's time,
                // and its correction filter takes a refused step as a zero
                // action); a refused step keeps the old targets.
                let taken = if acted.is_ok() {
                    action
                } else {
                    [0.0; ACTION_DIM]
                };
                base.targets(input, &taken, limits, &self.task, &mut targets);
                acted?;
                self.targets = targets;
            }
        }
        self.action = action;
        Ok(())
    }
}

impl Controller for PolicyController {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, start: &[f64; NUM_JOINTS]) {
        self.targets = *start;
        if let Some(base) = &mut self.residual {
            base.reset(start);
        }
        self.action = [0.0; ACTION_DIM];
        if let Some(h) = &mut self.history {
            h.clear();
        }
        self.last = StepOutcome::NotStarted;
    }

    fn update(&mut self, input: &ControllerInput, out: &mut [f64; NUM_JOINTS]) {
        let state = SceneState {
            position: *input.position,
            velocity: *input.velocity,
            effort: [0.0; NUM_JOINTS],
            drawer_position: input.drawer_position,
            drawer_velocity: input.drawer_velocity,
        };
        // ObservationModel::observe clamps with f32::clamp, which keeps NaN
        // as NaN, so a non-finite measurement reaches `act`'s check.
        self.observer.observe(&state, &mut self.obs);
        if let Some(h) = &mut self.history {
            // The frame pairs this observation with the action before it,
            // as the trainer's environment does.
            h.push(&self.obs, &self.action);
        }
        self.last = match self.step_observation(input) {
            Ok(()) => StepOutcome::Applied,
            Err(e) => {
                self.refused_steps += 1;
                StepOutcome::Held(Arc::new(e))
            }
        };
        *out = self.targets;
    }
}
