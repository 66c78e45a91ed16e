//! [`ResidualBase`]: the classical controller under a residual policy. Each
//! control step it runs its IK mode on the measured state, and the policy's
//! action corrects those targets ([`apply_residual`]). The trainer's
//! environment and every runner of a residual policy use this one type, so
//! the base is the same controller everywhere.

use std::sync::Arc;

use crate::config::TaskConfig;
use crate::controller::{Controller, ControllerInput, IkBaseline, IkBaselineConfig};
use crate::driver::JointLimits;
use crate::error::Result;
use crate::physics::NUM_JOINTS;
use crate::task::{apply_residual, fnv1a64, ResidualAction, ACTION_DIM};

/// A residual policy's base controller, its last targets and the policy's
/// smoothed correction of them.
pub struct ResidualBase {
    action: ResidualAction,
    base: IkBaseline,
    base_targets: [f64; NUM_JOINTS],
    correction: [f64; NUM_JOINTS],
}

impl ResidualBase {
    /// The base of `action` with the IK settings `ik`, for the task `task`.
    pub fn new(
        action: ResidualAction,
        ik: IkBaselineConfig,
        task: Arc<TaskConfig>,
    ) -> Result<Self> {
        Ok(Self {
            base: IkBaseline::new(action.base, ik, task)?,
            action,
            base_targets: [0.0; NUM_JOINTS],
            correction: [0.0; NUM_JOINTS],
        })
    }

    /// The base with the shipped IK settings (`assets/controllers/ik_baseline.yaml`).
    pub fn shipped(action: ResidualAction, task: Arc<TaskConfig>) -> Result<Self> {
        Self::new(action, IkBaselineConfig::shipped()?, task)
    }

    /// The mapping.
    pub fn action(&self) -> &ResidualAction {
        &self.action
    }

    /// The base's targets of the last step (7 rad, 2 m).
    pub fn base_targets(&self) -> &[f64; NUM_JOINTS] {
        &self.base_targets
    }

    /// Starts an episode (or takes over mid-episode) from `start`.
    pub fn reset(&mut self, start: &[f64; NUM_JOINTS]) {
        self.base.reset(start);
        self.base_targets = *start;
        self.correction = [0.0; NUM_JOINTS];
    }

    /// One control step: the base's targets for `input`, corrected by
    /// `action`, into `out`. Returns the count of non-finite action values.
    pub fn targets(
        &mut self,
        input: &ControllerInput,
        action: &[f32; ACTION_DIM],
        limits: &[JointLimits; NUM_JOINTS],
        task: &TaskConfig,
        out: &mut [f64; NUM_JOINTS],
    ) -> usize {
        self.base.update(input, &mut self.base_targets);
        apply_residual(
            &self.base_targets,
            action,
            &self.action,
            &mut self.correction,
            limits,
            task,
            out,
        )
    }
}

/// The version of IK settings a residual policy was trained with:
/// `ik-config-fnv1a64:<hash>` of their canonical JSON. The base's settings
/// are not in the task version, so the policy contract carries this too.
pub fn ik_config_version(ik: &IkBaselineConfig) -> String {
    let json = serde_json::to_string(ik).expect("IK settings serialise");
    format!("ik-config-fnv1a64:{:016x}", fnv1a64(json.as_bytes()))
}
