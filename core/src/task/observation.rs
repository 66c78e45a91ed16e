//! The 23-value observation. It holds no fault information: the fault is hidden.

use nalgebra::{Isometry3, Vector3};

use crate::config::TaskConfig;
use crate::driver::JointLimits;
use crate::physics::{SceneState, NUM_JOINTS};

/// One term of the observation: its name (as the policy contract's
/// `obs_layout` names it), its offset and its length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ObservationTerm {
    /// Term name.
    pub name: &'static str,
    /// Index of its first value.
    pub offset: usize,
    /// Number of values.
    pub size: usize,
}

impl ObservationTerm {
    /// The indices of its values.
    pub const fn range(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.size
    }
}

/// The terms in order, each offset derived from the ones before: the
/// observation's one layout, which the builder below, the policy contract
/// and the trainer's metadata all take from here.
pub const OBS_TERMS: [ObservationTerm; 5] = {
    let names_sizes: [(&str, usize); 5] = [
        // Joint positions scaled to [-1, 1] over their limits.
        ("joint_pos", NUM_JOINTS),
        // Joint velocities × `observation.velocity_scale`.
        ("joint_vel", NUM_JOINTS),
        // Drawer grasp point − robot grasp point, world frame, m.
        ("to_target", 3),
        // Drawer joint position, m.
        ("drawer_pos", 1),
        // Drawer joint velocity, m/s.
        ("drawer_vel", 1),
    ];
    let mut terms = [ObservationTerm {
        name: "",
        offset: 0,
        size: 0,
    }; 5];
    let mut offset = 0;
    let mut i = 0;
    while i < terms.len() {
        terms[i] = ObservationTerm {
            name: names_sizes[i].0,
            offset,
            size: names_sizes[i].1,
        };
        offset += names_sizes[i].1;
        i += 1;
    }
    terms
};

/// Length of the observation: the sum of [`OBS_TERMS`] (23: 9 scaled joint
/// positions, 9 scaled joint velocities, the 3-D vector from the robot grasp
/// point to the drawer grasp point, the drawer's opening and its speed).
pub const OBS_DIM: usize = {
    let last = OBS_TERMS[OBS_TERMS.len() - 1];
    last.offset + last.size
};

const JOINT_POS: ObservationTerm = OBS_TERMS[0];
const JOINT_VEL: ObservationTerm = OBS_TERMS[1];
const TO_TARGET: ObservationTerm = OBS_TERMS[2];
const DRAWER_POS: ObservationTerm = OBS_TERMS[3];
const DRAWER_VEL: ObservationTerm = OBS_TERMS[4];

/// The frames the observation and the reward are built from, in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskFrames {
    /// Robot grasp point (between the finger pads), m.
    pub robot_grasp: Vector3<f64>,
    /// Drawer grasp point (the handle bar's centre), m.
    pub drawer_grasp: Vector3<f64>,
    /// The hand's pose.
    pub hand: Isometry3<f64>,
    /// The drawer link's pose.
    pub drawer: Isometry3<f64>,
    /// Left finger link position, m.
    pub left_finger: Vector3<f64>,
    /// Right finger link position, m.
    pub right_finger: Vector3<f64>,
}

/// Writes the observation of `state` and `frames` into `out` (values clamped to ±clip).
pub fn build_observation(
    state: &SceneState,
    frames: &TaskFrames,
    limits: &[JointLimits; NUM_JOINTS],
    cfg: &TaskConfig,
    out: &mut [f32; OBS_DIM],
) {
    let vs = cfg.observation.velocity_scale;
    for i in 0..NUM_JOINTS {
        let l = &limits[i];
        out[JOINT_POS.offset + i] =
            (2.0 * (state.position[i] - l.lower) / (l.upper - l.lower) - 1.0) as f32;
        out[JOINT_VEL.offset + i] = (state.velocity[i] * vs) as f32;
    }
    let to_target = frames.drawer_grasp - frames.robot_grasp;
    for k in 0..TO_TARGET.size {
        out[TO_TARGET.offset + k] = to_target[k] as f32;
    }
    out[DRAWER_POS.offset] = state.drawer_position as f32;
    out[DRAWER_VEL.offset] = state.drawer_velocity as f32;
    let clip = cfg.observation.clip as f32;
    for v in out.iter_mut() {
        *v = v.clamp(-clip, clip);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_terms_tile_the_observation_in_order() {
        let names: Vec<&str> = OBS_TERMS.iter().map(|t| t.name).collect();
        assert_eq!(
            names,
            [
                "joint_pos",
                "joint_vel",
                "to_target",
                "drawer_pos",
                "drawer_vel"
            ]
        );
        assert_eq!(OBS_DIM, 23);
        let mut next = 0;
        for t in OBS_TERMS {
            assert_eq!(t.offset, next, "{t:?}");
            next = t.range().end;
        }
        assert_eq!(next, OBS_DIM);
    }
}
