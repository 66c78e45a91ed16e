//! [`ArmKinematics`]: the 7-joint serial chain between a base link and a tip
//! link of a URDF, with the fixed transforms folded in.

use nalgebra::{Isometry3, SMatrix, SVector, Unit, Vector3};
use rand::Rng;

use crate::driver::JointLimits;
use crate::error::{CoreError, Result};

use super::tree::{LinkTree, Motion};

/// Number of joints of the chain.
pub const DOF: usize = 7;

/// Joint positions (rad), velocities (rad/s) or torques (N·m), base to tip.
pub type JointVector = SVector<f64, DOF>;

/// Geometric Jacobian at the tip: rows 0..3 linear velocity (m/s per rad/s),
/// rows 3..6 angular velocity (rad/s per rad/s), in the base frame.
pub type Jacobian = SMatrix<f64, 6, DOF>;

/// The 7-revolute-joint chain of a URDF from `base` to `tip`.
///
/// Built once ([`ArmKinematics::from_urdf`], [`ArmKinematics::panda`]); its
/// hot functions ([`ArmKinematics::forward`],
/// [`ArmKinematics::forward_and_jacobian`], [`ArmKinematics::ik_step`],
/// [`ArmKinematics::gravity_compensation`]) allocate nothing and look up no
/// names. Frame k (k = 1..7) is the frame of the child link of chain joint k;
/// frame 0 is the base link.
#[derive(Clone, Debug)]
pub struct ArmKinematics {
    pub(crate) joint_names: [String; DOF],
    pub(crate) limits: [JointLimits; DOF],
    /// `origins[k]`: joint k+1's frame at q = 0 in frame k (fixed joints
    /// between the two folded in).
    pub(crate) origins: [Isometry3<f64>; DOF],
    /// Joint axes, unit, each in its own joint frame.
    pub(crate) axes: [Unit<Vector3<f64>>; DOF],
    /// The tip link's frame in frame 7.
    pub(crate) tip: Isometry3<f64>,
    pub(crate) base_name: String,
    pub(crate) tip_name: String,
    pub(crate) base_index: usize,
    pub(crate) tree: LinkTree,
}

impl ArmKinematics {
    /// Reads the chain of `robot` from link `base` down to link `tip`.
    ///
    /// Errors: [`CoreError::InvalidValue`] naming an unknown `base` or `tip`;
    /// [`CoreError::Urdf`] when a joint names a missing link, when `tip` is
    /// not below `base` (naming the link whose parent joint is missing), or
    /// when the chain does not have exactly 7 revolute (or continuous) joints
    /// besides fixed ones (naming the chain's moving joints).
    pub fn from_urdf(robot: &urdf_rs::Robot, base: &str, tip: &str) -> Result<Self> {
        let mut tree = LinkTree::new(robot)?;
        let base_index = tree.link_index("base", base)?;
        let tip_index = tree.link_index("tip", tip)?;
        let path = tree.path(base_index, tip_index)?;
        let urdf_err = |message: String| CoreError::Urdf {
            path: tree.source.clone(),
            message,
        };
        let moving: Vec<usize> = path
            .iter()
            .copied()
            .filter(|&j| tree.joints[j].urdf_type != urdf_rs::JointType::Fixed)
            .collect();
        let describe = || {
            moving
                .iter()
                .map(|&j| format!("{} ({:?})", tree.joints[j].name, tree.joints[j].urdf_type))
                .collect::<Vec<_>>()
                .join(", ")
        };
        if let Some(&bad) = moving
            .iter()
            .find(|&&j| tree.joints[j].motion != Motion::Revolute)
        {
            return Err(urdf_err(format!(
                "chain {base} → {tip}: joint {:?} is {:?}; only revolute, continuous and \
                 fixed joints are supported on the chain (moving joints: {})",
                tree.joints[bad].name,
                tree.joints[bad].urdf_type,
                describe()
            )));
        }
        if moving.len() != DOF {
            return Err(urdf_err(format!(
                "chain {base} → {tip} has {} revolute joints, expected {DOF} (moving joints: {})",
                moving.len(),
                describe()
            )));
        }

        let mut origins = [Isometry3::identity(); DOF];
        let mut axes = [Vector3::z_axis(); DOF];
        let mut limits = [JointLimits {
            lower: 0.0,
            upper: 0.0,
            max_velocity: 0.0,
            max_effort: 0.0,
        }; DOF];
        let mut names: [String; DOF] = Default::default();
        let mut pending = Isometry3::identity();
        let mut k = 0;
        for &j in &path {
            let urdf_joint = &robot.joints[j];
            let joint = &mut tree.joints[j];
            if joint.motion == Motion::Fixed {
                pending *= joint.origin;
                continue;
            }
            if joint.lower > joint.upper || joint.lower.is_nan() || joint.upper.is_nan() {
                return Err(CoreError::InvalidValue {
                    field: format!("joint {} limit", joint.name),
                    value: format!("[{}, {}]", joint.lower, joint.upper),
                    reason: "lower must not exceed upper".into(),
                });
            }
            origins[k] = pending * joint.origin;
            axes[k] = joint.axis;
            limits[k] = JointLimits {
                lower: joint.lower,
                upper: joint.upper,
                max_velocity: urdf_joint.limit.velocity,
                max_effort: urdf_joint.limit.effort,
            };
            names[k] = joint.name.clone();
            joint.chain_index = Some(k);
            pending = Isometry3::identity();
            k += 1;
        }
        tree.attach_all(base_index);
        Ok(Self {
            joint_names: names,
            limits,
            origins,
            axes,
            tip: pending,
            base_name: base.to_string(),
            tip_name: tip.to_string(),
            base_index,
            tree,
        })
    }

    /// The Franka Panda of `assets/panda.urdf`, from `panda_link0` to
    /// `panda_hand_tcp` (the tool centre point, 0.2104 m beyond the flange
    /// of link 7 along its z axis).
    pub fn panda() -> Result<Self> {
        let robot = crate::urdf::load(&crate::assets::asset("panda.urdf"))?;
        Self::from_urdf(&robot, "panda_link0", "panda_hand_tcp")
    }

    /// Names of the 7 chain joints, base to tip.
    pub fn joint_names(&self) -> &[String; DOF] {
        &self.joint_names
    }

    /// Limits of the 7 chain joints from the URDF `<limit>`: positions in
    /// rad (±∞ for continuous joints), speeds in rad/s, torques in N·m.
    pub fn limits(&self) -> &[JointLimits; DOF] {
        &self.limits
    }

    /// Name of the base link (frame 0; every pose is expressed in it).
    pub fn base_link(&self) -> &str {
        &self.base_name
    }

    /// Name of the tip link (the pose [`ArmKinematics::forward`] returns).
    pub fn tip_link(&self) -> &str {
        &self.tip_name
    }

    /// `q` (rad) with each joint clamped into its position limits.
    pub fn clamp_to_limits(&self, q: &JointVector) -> JointVector {
        let mut out = *q;
        for (qi, l) in out.iter_mut().zip(&self.limits) {
            *qi = qi.clamp(l.lower, l.upper);
        }
        out
    }

    /// Whether every joint of `q` (rad) is within its position limits.
    pub fn within_limits(&self, q: &JointVector) -> bool {
        q.iter()
            .zip(&self.limits)
            .all(|(qi, l)| *qi >= l.lower && *qi <= l.upper)
    }

    /// The middle of each joint's position range (rad; 0 for a continuous
    /// joint) — the "nominal" seed of TRAC-IK's benchmark.
    pub fn mid_configuration(&self) -> JointVector {
        JointVector::from_fn(|i, _| {
            let l = &self.limits[i];
            if l.lower.is_finite() && l.upper.is_finite() {
                0.5 * (l.lower + l.upper)
            } else {
                0.0
            }
        })
    }

    /// A configuration (rad) drawn uniformly within the position limits
    /// (within [−π, π] for a continuous joint).
    pub fn random_configuration<R: Rng + ?Sized>(&self, rng: &mut R) -> JointVector {
        JointVector::from_fn(|i, _| {
            let l = &self.limits[i];
            let (lo, hi) = if l.lower.is_finite() && l.upper.is_finite() {
                (l.lower, l.upper)
            } else {
                (-std::f64::consts::PI, std::f64::consts::PI)
            };
            lo + (hi - lo) * rng.random::<f64>()
        })
    }

    /// Sets the position (rad or m) at which the off-chain joint `joint`
    /// (e.g. `panda_finger_joint1`) is held for [`ArmKinematics::link_pose`]
    /// and [`ArmKinematics::gravity_compensation`]; all are 0 until set.
    ///
    /// Errors: [`CoreError::UnknownJoint`] for a name the robot lacks;
    /// [`CoreError::InvalidValue`] for a chain joint, a non-finite position
    /// or one outside the joint's limits.
    pub fn set_off_chain_position(&mut self, joint: &str, position: f64) -> Result<()> {
        let Some(j) = self.tree.joints.iter().position(|t| t.name == joint) else {
            return Err(CoreError::UnknownJoint {
                name: joint.to_string(),
                known: self.tree.joint_list(),
            });
        };
        let tj = &mut self.tree.joints[j];
        let invalid = |reason: String| CoreError::InvalidValue {
            field: format!("off-chain position of {joint}"),
            value: position.to_string(),
            reason,
        };
        if tj.chain_index.is_some() {
            return Err(invalid("the joint is on the chain; pass it in q".into()));
        }
        if !position.is_finite() {
            return Err(invalid("not finite".into()));
        }
        if tj.motion != Motion::Fixed && !(tj.lower..=tj.upper).contains(&position) {
            return Err(invalid(format!(
                "outside the limits [{}, {}]",
                tj.lower, tj.upper
            )));
        }
        tj.position = position;
        self.tree.attach_all(self.base_index);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::test_util::{panda, panda_urdf_text};
    use std::path::Path;

    #[test]
    fn panda_chain_names_and_limits() {
        let k = panda();
        let names: Vec<&str> = k.joint_names().iter().map(String::as_str).collect();
        assert_eq!(
            names,
            [
                "panda_joint1",
                "panda_joint2",
                "panda_joint3",
                "panda_joint4",
                "panda_joint5",
                "panda_joint6",
                "panda_joint7"
            ]
        );
        let l = k.limits();
        assert_eq!((l[3].lower, l[3].upper), (-3.0718, -0.0698));
        assert_eq!((l[5].lower, l[5].upper), (-0.0175, 3.7525));
        assert_eq!(l[0].max_effort, 87.0);
        assert_eq!(l[6].max_velocity, 2.61);
        // Flange (0.107) and hand (rpy 0 0 −π/4) and TCP (0.1034) folded into the tip.
        assert!((k.tip.translation.vector - Vector3::new(0.0, 0.0, 0.2104)).norm() < 1e-12);
    }

    #[test]
    fn unknown_tip_link_is_named() {
        let robot = crate::urdf::parse(&panda_urdf_text(), Path::new("panda.urdf")).unwrap();
        let err = ArmKinematics::from_urdf(&robot, "panda_link0", "panda_gripper_tip").unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, CoreError::InvalidValue { .. }), "{msg}");
        assert!(
            msg.contains("panda_gripper_tip") && msg.contains("tip"),
            "{msg}"
        );
        let err = ArmKinematics::from_urdf(&robot, "world", "panda_hand_tcp").unwrap_err();
        assert!(err.to_string().contains("world"), "{err}");
    }

    #[test]
    fn missing_joint_names_the_orphan_link() {
        let text = panda_urdf_text();
        let start = text.find(r#"<joint name="panda_joint4""#).unwrap();
        let end = start + text[start..].find("</joint>").unwrap() + "</joint>".len();
        let cut = format!("{}{}", &text[..start], &text[end..]);
        let robot = crate::urdf::parse(&cut, Path::new("panda.urdf")).unwrap();
        let err = ArmKinematics::from_urdf(&robot, "panda_link0", "panda_hand_tcp").unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, CoreError::Urdf { .. }), "{msg}");
        assert!(
            msg.contains("panda_link4") && msg.contains("missing"),
            "{msg}"
        );
    }

    #[test]
    fn joint_naming_a_missing_link_is_named() {
        let text = panda_urdf_text().replacen(
            r#"<child link="panda_link5"/>"#,
            r#"<child link="panda_link5b"/>"#,
            1,
        );
        let robot = crate::urdf::parse(&text, Path::new("panda.urdf")).unwrap();
        let err = ArmKinematics::from_urdf(&robot, "panda_link0", "panda_hand_tcp").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("panda_joint5") && msg.contains("panda_link5b"),
            "{msg}"
        );
    }

    #[test]
    fn chain_without_seven_revolute_joints_is_refused() {
        let robot = crate::urdf::parse(&panda_urdf_text(), Path::new("panda.urdf")).unwrap();
        let err = ArmKinematics::from_urdf(&robot, "panda_link0", "panda_link6").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("6 revolute joints") && msg.contains("panda_joint6"),
            "{msg}"
        );
        let err = ArmKinematics::from_urdf(&robot, "panda_link0", "panda_leftfinger").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("panda_finger_joint1") && msg.contains("Prismatic"),
            "{msg}"
        );
    }

    #[test]
    fn off_chain_position_is_validated() {
        let mut k = panda();
        assert!(matches!(
            k.set_off_chain_position("panda_finger_joint9", 0.0),
            Err(CoreError::UnknownJoint { .. })
        ));
        let err = k
            .set_off_chain_position("panda_finger_joint1", 0.05)
            .unwrap_err();
        assert!(err.to_string().contains("0.05"), "{err}");
        assert!(k.set_off_chain_position("panda_joint3", 0.0).is_err());
        k.set_off_chain_position("panda_finger_joint1", 0.035)
            .unwrap();
    }

    #[test]
    fn random_configurations_are_within_limits() {
        let k = panda();
        let mut rng = crate::kinematics::test_util::rng(1);
        for _ in 0..1000 {
            assert!(k.within_limits(&k.random_configuration(&mut rng)));
        }
        assert!(k.within_limits(&k.mid_configuration()));
        let far = JointVector::repeat(10.0);
        assert!(k.within_limits(&k.clamp_to_limits(&far)));
    }
}
