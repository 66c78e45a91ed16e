//! The simulator's robot_state_publisher: `/robot_description` (the scene's
//! URDF), `/tf_static` (the fixed joints and the bases on `world`) and `/tf`
//! (every moving joint: the arm, the fingers, the drawer), from ftc-core's
//! [`SceneFrames`], stamped with simulation time and filled in place.

use ftc_core::{config::TaskConfig, frames::SceneFrames, physics::SceneState, CoreError};
use ftc_msgs::{
    builtin_interfaces::Time,
    geometry_msgs::{Quaternion, Transform, TransformStamped, Vector3},
    std_msgs::{Header, StringMsg},
    tf2_msgs::TFMessage,
};
use ftc_ros::SharedBuffer;
use nalgebra::Isometry3;

/// The three messages, each in a [`SharedBuffer`] its publisher reads.
pub struct TfBroadcaster {
    frames: SceneFrames,
    /// `/tf`: one entry per moving joint, in [`SceneFrames::moving`] order.
    dynamic: SharedBuffer<TFMessage>,
    /// `/tf_static`.
    fixed: SharedBuffer<TFMessage>,
    description: SharedBuffer<StringMsg>,
}

/// A transform as the message carries it.
fn transform(pose: &Isometry3<f64>) -> Transform {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    Transform {
        translation: Vector3 {
            x: t.x,
            y: t.y,
            z: t.z,
        },
        rotation: Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        },
    }
}

impl TfBroadcaster {
    /// The frames of task `cfg`'s scene; `/tf_static` and `/tf` at `state`.
    pub fn new(cfg: &TaskConfig, state: &SceneState) -> Result<Self, CoreError> {
        let frames = SceneFrames::new(cfg)?;
        let stamped = |j: &ftc_core::frames::SceneJoint| TransformStamped {
            header: Header {
                stamp: Time::default(),
                frame_id: j.parent.clone(),
            },
            child_frame_id: j.child.clone(),
            transform: transform(&j.transform_in(state)),
        };
        let fixed = TFMessage {
            transforms: frames.fixed().map(stamped).collect(),
        };
        let dynamic = TFMessage {
            transforms: frames.moving().map(stamped).collect(),
        };
        let description = StringMsg {
            data: frames.robot_description().to_owned(),
        };
        Ok(Self {
            frames,
            dynamic: SharedBuffer::new(dynamic),
            fixed: SharedBuffer::new(fixed),
            description: SharedBuffer::new(description),
        })
    }

    /// `/tf` for `state` at `stamp` (no allocation once warm).
    pub fn fill(&mut self, state: &SceneState, stamp: Time) {
        let msg = self.dynamic.get_mut();
        for (entry, joint) in msg.transforms.iter_mut().zip(self.frames.moving()) {
            entry.header.stamp = stamp;
            entry.transform = transform(&joint.transform_in(state));
        }
    }

    /// `/tf`.
    pub fn dynamic(&self) -> &SharedBuffer<TFMessage> {
        &self.dynamic
    }

    /// `/tf_static` (stamped 0: static transforms hold at all times).
    pub fn fixed(&self) -> &SharedBuffer<TFMessage> {
        &self.fixed
    }

    /// `/robot_description`.
    pub fn description(&self) -> &SharedBuffer<StringMsg> {
        &self.description
    }

    /// The frames behind the messages.
    pub fn frames(&self) -> &SceneFrames {
        &self.frames
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tf_follows_the_state_and_static_holds_the_rest() {
        let cfg = TaskConfig::shipped().unwrap();
        let mut state = SceneState::default();
        let mut tf = TfBroadcaster::new(&cfg, &state).unwrap();
        let n = tf.dynamic().get().transforms.len();
        assert_eq!(n, 10, "seven arm joints, two fingers, the drawer");
        assert!(tf
            .fixed()
            .get()
            .transforms
            .iter()
            .any(|t| t.header.frame_id == "world" && t.child_frame_id == "panda_link0"));
        state.drawer_position = 0.2;
        tf.fill(&state, Time::from_nanos(5));
        let drawer = tf
            .dynamic()
            .get()
            .transforms
            .iter()
            .find(|t| t.child_frame_id == "drawer_top")
            .unwrap()
            .clone();
        assert_eq!(drawer.header.stamp, Time::from_nanos(5));
        let closed = SceneFrames::new(&cfg).unwrap();
        let j = closed.moving().find(|j| j.child == "drawer_top").unwrap();
        let open = j.transform_at(0.2).translation.vector;
        assert!((drawer.transform.translation.x - open.x).abs() < 1e-12);
        assert!(tf
            .description()
            .get()
            .data
            .contains("<robot name=\"ftc_scene\">"));
    }
}
