//! [`ObservationModel`]: the task frames and the observation computed from
//! joint measurements alone (forward kinematics of the URDF and the drawer's
//! joint), exactly what a ROS node sees on `/joint_states`. The simulation,
//! the policy node and the trainer all observe through this one type.

use nalgebra::{Isometry3, Translation3, Vector3};

use crate::config::TaskConfig;
use crate::driver::JointLimits;
use crate::error::{CoreError, Result};
use crate::kinematics::{ArmKinematics, JointVector, LinkId};
use crate::physics::{SceneState, NUM_JOINTS};
use crate::urdf;

use super::observation::{build_observation, TaskFrames};
use super::OBS_DIM;

/// A prismatic joint's frame: origin in its parent link and unit axis.
#[derive(Clone, Copy, Debug)]
struct Slide {
    origin: Isometry3<f64>,
    axis: Vector3<f64>,
}

impl Slide {
    fn at(&self, q: f64) -> Isometry3<f64> {
        self.origin * Translation3::from(self.axis * q)
    }
}

/// Computes [`TaskFrames`] and the 23-value observation from a [`SceneState`].
#[derive(Clone, Debug)]
pub struct ObservationModel {
    kin: ArmKinematics,
    hand: LinkId,
    base: Isometry3<f64>,
    fingers: [Slide; 2],
    drawer: Slide,
    limits: [JointLimits; NUM_JOINTS],
    grasp_offset_in_hand: Vector3<f64>,
    drawer_grasp_offset: Vector3<f64>,
    cfg: TaskConfig,
}

fn slide(
    robot: &urdf_rs::Robot,
    name: &str,
    path: &std::path::Path,
) -> Result<(Slide, urdf_rs::JointLimit)> {
    let j = robot
        .joints
        .iter()
        .find(|j| j.name == name)
        .ok_or_else(|| CoreError::Urdf {
            path: path.to_path_buf(),
            message: format!("no joint {name:?}"),
        })?;
    Ok((
        Slide {
            origin: urdf::pose_to_isometry(&j.origin),
            axis: urdf::axis_to_unit(&j.axis),
        },
        j.limit.clone(),
    ))
}

impl ObservationModel {
    /// The model of the task `cfg` (its robot and cabinet URDFs and scene poses).
    pub fn new(cfg: &TaskConfig) -> Result<Self> {
        let robot_path = cfg.robot_urdf_path();
        let robot = urdf::load(&robot_path)?;
        let kin = ArmKinematics::from_urdf(&robot, &cfg.robot.base_link, &cfg.robot.tcp_link)?;
        let hand = kin.link_id(&cfg.robot.hand_link)?;
        let (left, left_lim) = slide(&robot, &cfg.robot.finger_joints[0], &robot_path)?;
        let (right, right_lim) = slide(&robot, &cfg.robot.finger_joints[1], &robot_path)?;
        let cabinet_path = cfg.cabinet_urdf_path();
        let cabinet = urdf::load(&cabinet_path)?;
        let (mut drawer, _) = slide(&cabinet, &cfg.drawer.joint, &cabinet_path)?;
        // The drawer joint hangs off the cabinet's root link, placed in the world.
        drawer.origin = cfg.scene.cabinet_base.isometry() * drawer.origin;
        let mut limits = [JointLimits {
            lower: 0.0,
            upper: 0.0,
            max_velocity: 0.0,
            max_effort: 0.0,
        }; NUM_JOINTS];
        limits[..7].copy_from_slice(kin.limits());
        for (i, l) in [(7, left_lim), (8, right_lim)] {
            limits[i] = JointLimits {
                lower: l.lower,
                upper: l.upper,
                max_velocity: l.velocity,
                max_effort: l.effort,
            };
        }
        Ok(Self {
            hand,
            base: cfg.scene.robot_base.isometry(),
            fingers: [left, right],
            drawer,
            limits,
            grasp_offset_in_hand: Vector3::from(cfg.robot.grasp_offset_in_hand),
            drawer_grasp_offset: Vector3::from(cfg.drawer.grasp_offset),
            cfg: cfg.clone(),
            kin,
        })
    }

    /// The joints' position limits the observation scales with.
    pub fn limits(&self) -> &[JointLimits; NUM_JOINTS] {
        &self.limits
    }

    /// The task frames of `state`, in the world frame.
    pub fn frames(&self, state: &SceneState) -> TaskFrames {
        let q = JointVector::from_column_slice(&state.position[..7]);
        let hand = self.base * self.kin.link_pose_by_id(&q, self.hand);
        let left = hand * self.fingers[0].at(state.position[7]);
        let right = hand * self.fingers[1].at(state.position[8]);
        let mid = (left.translation.vector + right.translation.vector) * 0.5;
        let drawer = self.drawer.at(state.drawer_position);
        TaskFrames {
            robot_grasp: mid + hand.rotation * self.grasp_offset_in_hand,
            drawer_grasp: drawer
                .transform_point(&self.drawer_grasp_offset.into())
                .coords,
            hand,
            drawer,
            left_finger: left.translation.vector,
            right_finger: right.translation.vector,
        }
    }

    /// Writes the observation of `state` into `out`.
    pub fn observe(&self, state: &SceneState, out: &mut [f32; OBS_DIM]) {
        let frames = self.frames(state);
        build_observation(state, &frames, &self.limits, &self.cfg, out);
    }
}
