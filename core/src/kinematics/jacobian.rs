//! The geometric Jacobian at the tip, alone or with the tip pose in one pass.

use nalgebra::{Isometry3, Vector3};

use super::chain::{ArmKinematics, Jacobian, JointVector, DOF};

impl ArmKinematics {
    /// Geometric Jacobian at the tip at `q` (rad), in the base frame: rows
    /// 0..3 the tip's linear velocity (m/s per rad/s), rows 3..6 its angular
    /// velocity (rad/s per rad/s). Column k is [zₖ × (p_tip − pₖ); zₖ] for
    /// joint k's axis zₖ through the point pₖ.
    pub fn jacobian(&self, q: &JointVector) -> Jacobian {
        self.forward_and_jacobian(q).1
    }

    /// The tip pose (as [`ArmKinematics::forward`], translation in m) and the
    /// geometric Jacobian (as [`ArmKinematics::jacobian`]) at `q` (rad),
    /// computed in one pass over the chain.
    pub fn forward_and_jacobian(&self, q: &JointVector) -> (Isometry3<f64>, Jacobian) {
        let frames = self.chain_frames(q);
        let tip = frames[DOF - 1] * self.tip;
        let p = tip.translation.vector;
        let mut j = Jacobian::zeros();
        for (k, frame) in frames.iter().enumerate() {
            let z: Vector3<f64> = frame.rotation * self.axes[k].into_inner();
            let v = z.cross(&(p - frame.translation.vector));
            j[(0, k)] = v.x;
            j[(1, k)] = v.y;
            j[(2, k)] = v.z;
            j[(3, k)] = z.x;
            j[(4, k)] = z.y;
            j[(5, k)] = z.z;
        }
        (tip, j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::rotation::rotation_log;
    use crate::kinematics::test_util::{panda, rng};

    #[test]
    fn jacobian_matches_central_difference_of_forward() {
        let k = panda();
        let mut rng = rng(11);
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let q = k.random_configuration(&mut rng);
            let (pose, jac) = k.forward_and_jacobian(&q);
            assert!(
                (pose.to_homogeneous() - k.forward(&q).to_homogeneous())
                    .abs()
                    .max()
                    < 1e-15
            );
            assert_eq!(jac, k.jacobian(&q));
            for i in 0..DOF {
                let mut dq = JointVector::zeros();
                dq[i] = h;
                let plus = k.forward(&(q + dq));
                let minus = k.forward(&(q - dq));
                let dp = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
                let dw = rotation_log(&(plus.rotation * minus.rotation.inverse())) / (2.0 * h);
                let lin = jac.fixed_view::<3, 1>(0, i).into_owned();
                let ang = jac.fixed_view::<3, 1>(3, i).into_owned();
                worst = worst.max((lin - dp).amax()).max((ang - dw).amax());
            }
        }
        assert!(worst < 1e-6, "largest deviation {worst}");
    }
}
