//! Forward kinematics: the tip pose, the pose of every chain frame, and the
//! pose of any link below the base (on or off the chain).

use nalgebra::{Isometry3, Quaternion, UnitQuaternion};

use crate::error::{CoreError, Result};

use super::chain::{ArmKinematics, JointVector, DOF};
use super::tree::LinkId;

impl ArmKinematics {
    /// Poses in the base frame of chain frames 1..=`n` (the child links of
    /// joints 1..=n) at `q` (rad); entries past `n` are left as identity.
    #[inline]
    pub(crate) fn chain_frames_upto(&self, q: &JointVector, n: usize) -> [Isometry3<f64>; DOF] {
        let mut frames = [Isometry3::identity(); DOF];
        let mut t = Isometry3::identity();
        for k in 0..n {
            t *= self.origins[k];
            let (s, c) = (0.5 * q[k]).sin_cos();
            let axis = self.axes[k];
            let turn = UnitQuaternion::new_unchecked(Quaternion::new(
                c,
                axis.x * s,
                axis.y * s,
                axis.z * s,
            ));
            t.rotation *= turn;
            frames[k] = t;
        }
        frames
    }

    /// Poses in the base frame of chain frames 1..=7 at `q` (rad).
    #[inline]
    pub(crate) fn chain_frames(&self, q: &JointVector) -> [Isometry3<f64>; DOF] {
        self.chain_frames_upto(q, DOF)
    }

    /// Pose of the tip link (for the Panda: the TCP, `panda_hand_tcp`) in the
    /// base frame at joint positions `q` (rad); translation in m.
    pub fn forward(&self, q: &JointVector) -> Isometry3<f64> {
        self.chain_frames(q)[DOF - 1] * self.tip
    }

    /// Poses in the base frame at `q` (rad), translations in m: entries 0..7
    /// are the child links of joints 1..7 (`panda_link1`..`panda_link7`;
    /// each origin lies on its joint's axis), entry 7 is the tip.
    pub fn link_poses(&self, q: &JointVector) -> [Isometry3<f64>; DOF + 1] {
        let frames = self.chain_frames(q);
        let mut out = [Isometry3::identity(); DOF + 1];
        out[..DOF].copy_from_slice(&frames);
        out[DOF] = frames[DOF - 1] * self.tip;
        out
    }

    /// Resolves the link `link` once for [`ArmKinematics::link_pose_by_id`].
    ///
    /// Errors: [`CoreError::InvalidValue`] naming a link the robot lacks or
    /// one that is not below the base link.
    pub fn link_id(&self, link: &str) -> Result<LinkId> {
        let index = self.tree.link_index("link", link)?;
        if self.tree.attach[index].is_none() {
            return Err(CoreError::InvalidValue {
                field: "link".into(),
                value: link.to_string(),
                reason: format!("not below the base link {}", self.base_name),
            });
        }
        Ok(LinkId(index))
    }

    /// Pose in the base frame (translation in m) of the link `id` at chain
    /// positions `q` (rad), off-chain joints at their set positions.
    pub fn link_pose_by_id(&self, q: &JointVector, id: LinkId) -> Isometry3<f64> {
        let a = self.tree.attach[id.0].expect("LinkId comes from link_id");
        if a.frame == 0 {
            return a.offset;
        }
        self.chain_frames_upto(q, a.frame)[a.frame - 1] * a.offset
    }

    /// Pose in the base frame (translation in m) of any link below the base
    /// at chain positions `q` (rad) — chain links, the tip, and links off the
    /// chain (`panda_link8`, `panda_hand`, `panda_leftfinger`, …) with their
    /// off-chain joints at the positions set by
    /// [`ArmKinematics::set_off_chain_position`] (0 unless set).
    ///
    /// Errors: as [`ArmKinematics::link_id`].
    pub fn link_pose(&self, q: &JointVector, link: &str) -> Result<Isometry3<f64>> {
        Ok(self.link_pose_by_id(q, self.link_id(link)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::test_util::{panda, panda_flange_from_dh, rng};
    use nalgebra::{Translation3, Vector3};

    fn close(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
        let dp = (a.translation.vector - b.translation.vector).norm();
        let dr = (a.rotation.to_rotation_matrix().matrix()
            - b.rotation.to_rotation_matrix().matrix())
        .abs()
        .max();
        dp.max(dr)
    }

    #[test]
    fn flange_matches_modified_dh_table() {
        let k = panda();
        let flange = k.link_id("panda_link8").unwrap();
        let mut rng = rng(7);
        for _ in 0..1000 {
            let q = k.random_configuration(&mut rng);
            let fk = k.link_pose_by_id(&q, flange);
            let dh = panda_flange_from_dh(&q);
            assert!(close(&fk, &dh) < 1e-9, "q = {q:?}: {fk} vs {dh}");
        }
    }

    #[test]
    fn tip_is_hand_offset_from_flange() {
        let k = panda();
        let mut rng = rng(8);
        let hand = UnitQuaternion::from_euler_angles(0.0, 0.0, -std::f64::consts::FRAC_PI_4);
        for _ in 0..100 {
            let q = k.random_configuration(&mut rng);
            let expected = panda_flange_from_dh(&q) * hand * Translation3::new(0.0, 0.0, 0.1034);
            assert!(close(&k.forward(&q), &expected) < 1e-9);
            assert!(close(&k.link_pose(&q, "panda_hand_tcp").unwrap(), &expected) < 1e-9);
            let poses = k.link_poses(&q);
            assert!(close(&poses[7], &expected) < 1e-12);
            assert!(close(&poses[6], &k.link_pose(&q, "panda_link7").unwrap()) < 1e-12);
        }
    }

    #[test]
    fn off_chain_links_and_base() {
        let mut k = panda();
        let q = k.mid_configuration();
        assert!(
            close(
                &k.link_pose(&q, "panda_link0").unwrap(),
                &Isometry3::identity()
            ) < 1e-15
        );
        let hand = k.link_pose(&q, "panda_hand").unwrap();
        let left = k.link_pose(&q, "panda_leftfinger").unwrap();
        let right = k.link_pose(&q, "panda_rightfinger").unwrap();
        let at_zero = hand * Translation3::new(0.0, 0.0, 0.0584);
        assert!(close(&left, &at_zero) < 1e-12 && close(&right, &at_zero) < 1e-12);
        k.set_off_chain_position("panda_finger_joint1", 0.03)
            .unwrap();
        let left = k.link_pose(&q, "panda_leftfinger").unwrap();
        let expected = hand * Translation3::new(0.0, 0.03, 0.0584);
        assert!(close(&left, &expected) < 1e-12);
        let err = k.link_pose(&q, "panda_link9").unwrap_err();
        assert!(err.to_string().contains("panda_link9"));
    }

    #[test]
    fn zero_configuration_reaches_known_tcp() {
        // At q = 0 the Panda is stretched up with the elbow offsets:
        // x = 0.0825 − 0.0825 + 0.088 = 0.088, z = 0.333 + 0.316 + 0.384 − 0.2104.
        let k = panda();
        let p = k.forward(&JointVector::zeros()).translation.vector;
        let expected = Vector3::new(0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107 - 0.1034);
        assert!((p - expected).norm() < 1e-12, "{p}");
    }
}
