//! The scene's frames as ROS's TF sees them (the job robot_state_publisher
//! does): every joint of both URDFs as a parent → child transform, the
//! robot's and the cabinet's bases on a `world` frame, and the scene's URDF
//! as one robot description.
//!
//! The joint transforms are the kinematic tree's ([`crate::kinematics::tree`]:
//! origin times the joint's motion), so TF shows what the kinematics and the
//! physics use; the positions come from the measured [`SceneState`].

use nalgebra::Isometry3;

use crate::config::TaskConfig;
use crate::error::{CoreError, Result};
use crate::kinematics::tree::{LinkTree, Motion};
use crate::physics::{SceneState, NUM_JOINTS};

/// The fixed frame both bases hang from.
pub const WORLD_FRAME: &str = "world";

/// What moves a joint of the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameSource {
    /// Nothing: a fixed joint (or a base on the world).
    Fixed,
    /// Position `i` of the robot's nine joints (the task's joint order).
    Joint(usize),
    /// The drawer's joint.
    Drawer,
}

/// One parent → child transform of the scene.
#[derive(Clone, Debug)]
pub struct SceneJoint {
    /// The URDF joint's name (`world_to_…` for a base).
    pub name: String,
    /// Parent frame (a link name, or [`WORLD_FRAME`]).
    pub parent: String,
    /// Child frame (a link name).
    pub child: String,
    /// What moves it.
    pub source: FrameSource,
    origin: Isometry3<f64>,
    axis: nalgebra::Unit<nalgebra::Vector3<f64>>,
    motion: Motion,
}

impl SceneJoint {
    /// The child frame in the parent frame at `position` (rad or m; ignored
    /// for a fixed joint).
    pub fn transform_at(&self, position: f64) -> Isometry3<f64> {
        match self.motion {
            Motion::Fixed => self.origin,
            Motion::Revolute => {
                self.origin * nalgebra::UnitQuaternion::from_axis_angle(&self.axis, position)
            }
            Motion::Prismatic => {
                self.origin * nalgebra::Translation3::from(self.axis.into_inner() * position)
            }
        }
    }

    /// The transform in `state` (the measured positions).
    pub fn transform_in(&self, state: &SceneState) -> Isometry3<f64> {
        match self.source {
            FrameSource::Fixed => self.origin,
            FrameSource::Joint(i) => self.transform_at(state.position[i]),
            FrameSource::Drawer => self.transform_at(state.drawer_position),
        }
    }
}

/// Every transform of the scene, and its URDF as one document.
#[derive(Clone, Debug)]
pub struct SceneFrames {
    joints: Vec<SceneJoint>,
    description: String,
}

impl SceneFrames {
    /// The frames of task `cfg`'s scene: its robot and cabinet URDFs, at
    /// their bases on [`WORLD_FRAME`].
    pub fn new(cfg: &TaskConfig) -> Result<Self> {
        let robot_path = cfg.robot_urdf_path();
        let cabinet_path = cfg.cabinet_urdf_path();
        let robot = crate::urdf::load(&robot_path)?;
        let cabinet = crate::urdf::load(&cabinet_path)?;
        let names = cfg.joint_names();
        let mut joints = Vec::new();
        for (urdf, base, base_name) in [
            (&robot, cfg.scene.robot_base.isometry(), "world_to_robot"),
            (
                &cabinet,
                cfg.scene.cabinet_base.isometry(),
                "world_to_cabinet",
            ),
        ] {
            let tree = LinkTree::new(urdf)?;
            let roots: Vec<usize> = (0..tree.links.len())
                .filter(|&l| tree.parent_joint[l].is_none())
                .collect();
            let [root] = roots[..] else {
                return Err(CoreError::Urdf {
                    path: tree.source.clone(),
                    message: format!("expected one root link, found {}", roots.len()),
                });
            };
            joints.push(SceneJoint {
                name: base_name.to_owned(),
                parent: WORLD_FRAME.to_owned(),
                child: tree.links[root].name.clone(),
                source: FrameSource::Fixed,
                origin: base,
                axis: nalgebra::Vector3::z_axis(),
                motion: Motion::Fixed,
            });
            for j in &tree.joints {
                let source = if j.motion == Motion::Fixed {
                    FrameSource::Fixed
                } else if let Some(i) = names.iter().position(|n| *n == j.name) {
                    FrameSource::Joint(i)
                } else if j.name == cfg.drawer.joint {
                    FrameSource::Drawer
                } else {
                    // A moving joint the state does not measure: shown at 0.
                    FrameSource::Fixed
                };
                joints.push(SceneJoint {
                    name: j.name.clone(),
                    parent: tree.links[j.parent].name.clone(),
                    child: tree.links[j.child].name.clone(),
                    source,
                    origin: j.origin,
                    axis: j.axis,
                    motion: if source == FrameSource::Fixed {
                        Motion::Fixed
                    } else {
                        j.motion
                    },
                });
            }
        }
        let measured = joints
            .iter()
            .filter(|j| matches!(j.source, FrameSource::Joint(_)))
            .count();
        if measured != NUM_JOINTS {
            return Err(CoreError::Urdf {
                path: robot_path,
                message: format!(
                    "{measured} of the task's {NUM_JOINTS} joints are moving joints of the URDF"
                ),
            });
        }
        let description = combined_urdf(cfg, &robot_path, &cabinet_path)?;
        Ok(Self {
            joints,
            description,
        })
    }

    /// Every joint, bases first, in URDF order.
    pub fn joints(&self) -> &[SceneJoint] {
        &self.joints
    }

    /// The transforms that never change (`/tf_static`).
    pub fn fixed(&self) -> impl Iterator<Item = &SceneJoint> {
        self.joints
            .iter()
            .filter(|j| j.source == FrameSource::Fixed)
    }

    /// The transforms the state moves (`/tf`).
    pub fn moving(&self) -> impl Iterator<Item = &SceneJoint> {
        self.joints
            .iter()
            .filter(|j| j.source != FrameSource::Fixed)
    }

    /// The pose of frame `frame` in the world in `state`, composed along the
    /// tree (for checks; TF clients compose the same).
    pub fn world_pose(&self, frame: &str, state: &SceneState) -> Option<Isometry3<f64>> {
        if frame == WORLD_FRAME {
            return Some(Isometry3::identity());
        }
        let j = self.joints.iter().find(|j| j.child == frame)?;
        Some(self.world_pose(&j.parent, state)? * j.transform_in(state))
    }

    /// The scene as one URDF (`/robot_description`): a `world` link, the
    /// robot and the cabinet on it at their bases, each file's links and
    /// joints as loaded.
    pub fn robot_description(&self) -> &str {
        &self.description
    }
}

/// The robot and cabinet URDF files as one `<robot>`, joined on `world`.
fn combined_urdf(
    cfg: &TaskConfig,
    robot: &std::path::Path,
    cabinet: &std::path::Path,
) -> Result<String> {
    let body = |path: &std::path::Path| -> Result<(String, String)> {
        let text = std::fs::read_to_string(path).map_err(|source| CoreError::Io {
            path: path.to_owned(),
            source,
        })?;
        let bad = |message: &str| CoreError::Urdf {
            path: path.to_owned(),
            message: message.to_owned(),
        };
        let open = text
            .find("<robot")
            .ok_or_else(|| bad("no <robot> element"))?;
        let start = open
            + text[open..]
                .find('>')
                .ok_or_else(|| bad("unclosed <robot>"))?
            + 1;
        let end = text.rfind("</robot>").ok_or_else(|| bad("no </robot>"))?;
        let root = crate::urdf::parse(&text, path)?;
        let tree = LinkTree::new(&root)?;
        let root_link = (0..tree.links.len())
            .find(|&l| tree.parent_joint[l].is_none())
            .map(|l| tree.links[l].name.clone())
            .ok_or_else(|| bad("no root link"))?;
        Ok((text[start..end].to_owned(), root_link))
    };
    let origin = |p: &crate::config::PoseConfig| {
        format!(
            r#"<origin xyz="{} {} {}" rpy="{} {} {}"/>"#,
            p.xyz[0], p.xyz[1], p.xyz[2], p.rpy[0], p.rpy[1], p.rpy[2]
        )
    };
    let (robot_body, robot_root) = body(robot)?;
    let (cabinet_body, cabinet_root) = body(cabinet)?;
    Ok(format!(
        "<?xml version=\"1.0\"?>\n<!-- The ftc scene: {} and {} on a world frame, as the task places them. -->\n\
         <robot name=\"ftc_scene\">\n  <link name=\"{WORLD_FRAME}\"/>\n  \
         <joint name=\"world_to_robot\" type=\"fixed\"><parent link=\"{WORLD_FRAME}\"/><child link=\"{robot_root}\"/>{}</joint>\n  \
         <joint name=\"world_to_cabinet\" type=\"fixed\"><parent link=\"{WORLD_FRAME}\"/><child link=\"{cabinet_root}\"/>{}</joint>\n\
         {robot_body}\n{cabinet_body}\n</robot>\n",
        robot.display(),
        cabinet.display(),
        origin(&cfg.scene.robot_base),
        origin(&cfg.scene.cabinet_base),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{ArmKinematics, JointVector};

    #[test]
    fn every_joint_is_a_frame_and_the_task_joints_move() {
        let cfg = TaskConfig::shipped().unwrap();
        let f = SceneFrames::new(&cfg).unwrap();
        let moving: Vec<&str> = f.moving().map(|j| j.name.as_str()).collect();
        let mut expected: Vec<&str> = cfg.joint_names().to_vec();
        expected.push(&cfg.drawer.joint);
        assert_eq!(moving, expected);
        assert!(f.fixed().any(|j| j.parent == WORLD_FRAME));
        let children: std::collections::HashSet<&str> =
            f.joints().iter().map(|j| j.child.as_str()).collect();
        assert_eq!(children.len(), f.joints().len(), "one parent per frame");
    }

    #[test]
    fn chained_transforms_equal_forward_kinematics() {
        let cfg = TaskConfig::shipped().unwrap();
        let f = SceneFrames::new(&cfg).unwrap();
        let kin = ArmKinematics::panda().unwrap();
        let mut state = SceneState::default();
        let q = [0.3, -0.5, 0.2, -2.0, 0.1, 1.7, 0.6];
        state.position[..7].copy_from_slice(&q);
        state.position[7] = 0.02;
        state.position[8] = 0.03;
        state.drawer_position = 0.12;
        let base = cfg.scene.robot_base.isometry();
        for link in ["panda_link7", "panda_hand", "panda_leftfinger"] {
            let fk = base
                * kin
                    .link_pose(&JointVector::from_column_slice(&q), link)
                    .unwrap();
            let tf = f.world_pose(link, &state).unwrap();
            let err = (fk.translation.vector - tf.translation.vector).norm();
            if link != "panda_leftfinger" {
                assert!(err < 1e-12, "{link}: {err}");
                assert!(fk.rotation.angle_to(&tf.rotation) < 1e-12, "{link}");
            } else {
                // The kinematics holds off-chain joints at their set position (0).
                assert!(err < 0.031, "{link}: {err}");
            }
        }
        let drawer = f.world_pose("drawer_top", &state).unwrap();
        let closed = f.world_pose("drawer_top", &SceneState::default()).unwrap();
        assert!((drawer.translation.x - closed.translation.x - 0.12).abs() < 1e-12);
    }

    #[test]
    fn the_description_is_one_urdf_of_both_files() {
        let cfg = TaskConfig::shipped().unwrap();
        let f = SceneFrames::new(&cfg).unwrap();
        let robot =
            crate::urdf::parse(f.robot_description(), std::path::Path::new("<scene>")).unwrap();
        assert_eq!(robot.name, "ftc_scene");
        let joints: std::collections::HashSet<&str> =
            robot.joints.iter().map(|j| j.name.as_str()).collect();
        for j in f.joints() {
            assert!(joints.contains(j.name.as_str()), "{}", j.name);
        }
        assert_eq!(joints.len(), f.joints().len());
    }
}
